"""neony_launch: run the paper's experiments as whole node graphs (no ``launch``/``ros2`` CLI).

``neony_launch --protocol robot --condition no_elation --condition elation --seeds 3
--epochs 20 --out runs`` runs every (condition, seed) as one run of the whole graph: each node
its own process (``--compose``: all in one), ``use_sim_time``, the recorder on; with ``--jobs``
above 1 each run in a DDS domain of its own, with ``--jobs 1`` in the caller's
``ROS_DOMAIN_ID``. Each run writes
``OUT/<protocol>-<condition>-seed<k>/`` with its bag (``bag/``), the effective params file
(``params.yaml``), the nodes' output (``logs/``) and ``summary.json``; at the end the launcher
writes the report (``OUT/report/``, see ``neony_report``).

``--sweep NODE.PARAM=V1,V2,...`` (repeatable) runs every condition and seed at every point of
the grid (the product of the sweeps); a run's folder names its point
(``robot-elation-tau_min=0.5,tau_gain=10-seed0``). ``--engine ray`` runs each run as a Ray task
calling the same :func:`run_one` (a local instance on loopback, or ``--ray-address``).

With ``--trials N`` it starts the graph without the experimenter instead and drives N decision
trials itself (a quick look). With neither it starts every node and supervises them until
Ctrl-C.

A run ends in order: the recorder first (its bag is finalised), then every other node. A node
that dies stops the run the same way and is named; the set goes on with the other runs and its
last line lists the failed ones (exit 1; ``--fail-fast`` stops the set at the first). The same
command with ``--resume`` keeps the runs that finished and runs the others again. Ctrl-C stops
everything within 5 s, says so in one line and exits with 130.
"""

import argparse
from dataclasses import replace
import itertools
import os
from pathlib import Path
import signal
import sys
from typing import Sequence

from neony_ros.config.files import given, read_params_file
from neony_ros.config.registry import parameter_default
from neony_ros.launch.domains import lock_domains
from neony_ros.launch.pool import run_all
from neony_ros.launch.processes import interrupted_inside_rclpy, on_stop_signal, say_interrupted
from neony_ros.launch.quicklook import run_graph
from neony_ros.launch.ray_engine import import_ray, on_loopback, RAY_INSTALL, run_ray
from neony_ros.launch.resume import plan_resume, why_not_kept
from neony_ros.launch.spec import ENGINES, RunFailed, RunSpec, set_end_line
from neony_ros.names import CONDITIONS, DEFAULT_ONSET_EPOCH, GROUP_NAMES, PROTOCOLS, SEED_MAX
from neony_ros.params import CommandLine, UsageError
from neony_ros.paths import default_params_file
from neony_ros.ros.env import apply_ros_defaults, caller_domain


def _parse_set(values: Sequence[str], parser) -> dict:
    """``--set node.param=value`` (YAML value) into ``{node: {param: value}}``, each checked."""
    from neony_ros.config.overrides import parse_set
    try:
        return parse_set(values)
    except ValueError as exc:
        parser.error(str(exc))


def _parse_sweeps(values: Sequence[str], fixed: dict, parser) -> list:
    """``--sweep node.param=v1,v2`` into the grid points, in run order (none: ``[{}]``)."""
    from neony_ros.config.overrides import grid_points, parse_sweeps
    try:
        return grid_points(parse_sweeps(values, fixed)) or [{}]
    except ValueError as exc:
        parser.error(str(exc))


def _refuse_run_owned(protocol: str, overrides: dict, grid: list, parser) -> None:
    """Refuse (parser error) a --set or --sweep of a parameter the run sets itself."""
    from neony_ros.config.overrides import refuse_run_owned
    try:
        refuse_run_owned(protocol, [f'{node}.{name}' for node, values in overrides.items()
                                    for name in values], '--set')
        refuse_run_owned(protocol, list(grid[0]), '--sweep')
    except ValueError as exc:
        parser.error(str(exc))


def _refuse_driven_in_supervision(args, overrides: dict, parser) -> None:
    """Refuse a --set the experimenter would overwrite when supervision starts it.

    Without --trials and --protocol the launcher starts the graph's nodes, the experimenter
    among them (unless --nodes leaves it out), which runs the params file's protocol.
    """
    if args.trials or (args.nodes is not None and 'experimenter_node' not in
                       [n.strip() for n in args.nodes.split(',')]):
        return
    from neony_ros.config.overrides import refuse_run_owned
    own = given(read_params_file(args.params_file or default_params_file()), 'experimenter')
    protocol = overrides.get('experimenter', {}).get(
        'protocol', own.get('protocol', parameter_default('experimenter', 'protocol')))
    try:
        refuse_run_owned(protocol, [f'{node}.{name}' for node, values in overrides.items()
                                    for name in values], '--set', runs=False)
    except ValueError as exc:
        parser.error(str(exc))


def _check_experimenter(values: dict, parser) -> None:
    """Refuse (parser error) an experimenter value from the options the node would refuse."""
    from neony_ros.config.overrides import check
    for name, value in values.items():
        try:
            check('experimenter', name, value, 'the experimenter would refuse',
                  f'{name}={value}')
        except ValueError as exc:
            parser.error(str(exc))

def _check_out(out: Path, parser) -> None:
    """Refuse (parser error) an ``--out`` that cannot be made a folder we write in; leave none.

    The folders it would create are created to find out, and removed again.
    """
    out = Path(out)
    missing = [p for p in (out, *out.parents) if not p.exists()]
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        parser.error(f'--out {out} cannot be created ({(exc.strerror or str(exc)).lower()}); '
                     'choose a folder where you can write.')
    writable = out.is_dir() and os.access(out, os.W_OK)
    for folder in missing:  # deepest first
        folder.rmdir()
    if not writable:
        parser.error(f'--out {out} is not a folder you can write in; choose one where you can.')


RUNS, QUICK = 'runs', 'quick'
#: The mode each option of one mode belongs to: experiment runs (``--protocol``) or the quick
#: look (``--trials N``, or supervision without either). Given in the other mode an option
#: would be ignored, so it is refused; every option not named here applies in both. The parser's
#: help and the tests read this table.
OPTION_MODES = {
    'condition': RUNS, 'group': RUNS, 'seeds': RUNS, 'seed0': RUNS, 'epochs': RUNS,
    'trials_per_epoch': RUNS, 'onset_epoch': RUNS, 'elation_from_epoch': RUNS, 'sweep': RUNS,
    'jobs': RUNS, 'engine': RUNS, 'ray_address': RUNS, 'compose': RUNS, 'no_report': RUNS,
    'resume': RUNS, 'fail_fast': RUNS,
    'trials': QUICK, 'seed': QUICK, 'nodes': QUICK,
}
#: Where an option of the runs mode is not given: its value (the parser's defaults are None,
#: so that a given option is told from a default one).
RUN_DEFAULTS = {'seeds': 1, 'seed0': 0, 'jobs': 1, 'engine': 'local'}
MODE_HELP = {RUNS: ' [experiment runs]', QUICK: ' [quick look]'}
# Options of the robot protocol only: refused with --protocol infant.
ROBOT_ONLY = ('condition', 'trials_per_epoch', 'onset_epoch', 'elation_from_epoch')


def refuse_other_mode(args, parser) -> None:
    """Refuse (parser error) every option given that belongs to the other mode."""
    mode = RUNS if args.protocol is not None else QUICK
    wrong = _given(args, [name for name, m in OPTION_MODES.items() if m != mode])
    if wrong and mode == RUNS:
        parser.error(f'{_belong(wrong)} to the quick look without --protocol; '
                     'experiment runs take --seeds and --seed0.')
    if wrong:
        parser.error(f'{_belong(wrong)} to experiment runs (--protocol robot or '
                     'infant); the quick look (--trials) takes --seed and --nodes.')


def fill_run_defaults(args) -> None:
    """Give the runs mode's options not given their defaults (:data:`RUN_DEFAULTS`)."""
    for name, value in RUN_DEFAULTS.items():
        if getattr(args, name, None) is None:
            setattr(args, name, value)


def _belong(options) -> str:
    return f'{options[0]} belongs' if len(options) == 1 else f'{", ".join(options)} belong'


def _option(name: str) -> str:
    return '--' + name.replace('_', '-')


def _given(args, names) -> list:
    """Return the options among ``names`` that were given (not None, False or empty)."""
    return [_option(n) for n in names if getattr(args, n, None) not in (None, False, [])]


def _check_onset(args, epochs: int, overrides: dict, params_file: Path, parser) -> None:
    """Refuse a walking onset after the last epoch; say so when one from elsewhere is."""
    for name in ('onset_epoch', 'elation_from_epoch'):
        value = getattr(args, name)
        if value is not None and value > epochs:
            parser.error(f'{_option(name)} {value} comes after the last epoch (--epochs '
                         f'{epochs}), so it would never take effect; allowed: 0 to {epochs}.')
    if args.onset_epoch is not None:
        return
    section = given(read_params_file(params_file), 'experimenter')
    onset, where = section.get('onset_epoch', DEFAULT_ONSET_EPOCH), 'the default'
    if 'onset_epoch' in section:
        where = f'from {params_file}'
    if 'onset_epoch' in overrides.get('experimenter', {}):
        onset, where = overrides['experimenter']['onset_epoch'], 'from --set'
    if isinstance(onset, int) and onset > epochs:
        print(f'neony_launch: note: the walking onset (after epoch {onset}, {where}) comes '
              f'after the last epoch ({epochs}): the robot never walks in these runs; '
              '--onset-epoch sets it.', flush=True)


def build_specs(args, parser) -> list:
    """Return the run specs of the command line in run order (bad values: a parser error)."""
    if args.protocol not in PROTOCOLS:
        parser.error(f"--protocol is '{args.protocol}'; allowed: {', '.join(PROTOCOLS)}.")
    refuse_other_mode(args, parser)
    fill_run_defaults(args)
    wrong = _given(args, ROBOT_ONLY) if args.protocol == 'infant' else []
    if wrong:
        parser.error(f'{_belong(wrong)} to the robot protocol; the infant '
                     'protocol takes --group and --epochs (its repetitions).')
    # The experimenter's default condition is the launcher's (one default per parameter).
    conditions = args.condition or [parameter_default('experimenter', 'condition')]
    bad = [c for c in conditions if c not in CONDITIONS]
    if bad:
        parser.error(f"--condition '{bad[0]}' is not a condition; allowed: "
                     f"{', '.join(CONDITIONS)}.")
    for name in ('seeds', 'epochs', 'jobs'):
        value = getattr(args, name)
        if value is not None and value < 1:
            parser.error(f'{_option(name)} must be at least 1, got {value}.')
    if args.seed0 < 0 or args.seed0 + args.seeds - 1 > SEED_MAX:
        parser.error(f'seeds {args.seed0}..{args.seed0 + args.seeds - 1} are outside '
                     f'[0, {SEED_MAX}] (--seed0 and --seeds).')
    if not args.timeout > 0:
        parser.error(f'--timeout must be a positive number of seconds, got {args.timeout:g}.')
    params_file = Path(args.params_file or default_params_file())
    if not params_file.is_file():
        parser.error(f'params file {params_file} does not exist.')
    experimenter = {}
    if args.trials_per_epoch is not None:
        experimenter['trials_per_epoch'] = args.trials_per_epoch
    for name in ('onset_epoch', 'elation_from_epoch'):
        if getattr(args, name) is not None:
            experimenter[name] = getattr(args, name)
    overrides = _parse_set(args.set or [], parser)
    grid = _parse_sweeps(args.sweep or [], overrides, parser)
    _refuse_run_owned(args.protocol, overrides, grid, parser)
    groups = args.group or [None]
    if args.protocol == 'robot' and args.group:
        parser.error('--group belongs to the infant protocol (--protocol infant).')
    bad = [g for g in args.group or [] if g not in GROUP_NAMES]
    if bad:
        parser.error(f"--group '{bad[0]}' is not a group; allowed: {', '.join(GROUP_NAMES)}.")
    epochs = args.epochs if args.epochs is not None else (3 if args.protocol == 'infant'
                                                          else 100)
    _check_experimenter({**experimenter, ('epochs' if args.protocol == 'robot'
                                          else 'infant_repetitions'): epochs}, parser)
    if args.protocol == 'robot':
        _check_onset(args, epochs, overrides, params_file, parser)
    specs = []
    # In the order given: with --jobs, name the slowest condition first (e.g. elation, whose
    # robot keeps walking) so that the short runs fill the gaps at the end. A sweep's grid
    # points vary within each condition, before the seeds.
    for condition, group, point, k in itertools.product(
            conditions, groups, grid, range(args.seed0, args.seed0 + args.seeds)):
        specs.append(RunSpec(protocol=args.protocol, condition=condition, seed=k,
                             epochs=epochs, out=str(args.out), params_file=str(params_file),
                             record=not args.no_record, experimenter=experimenter,
                             overrides=overrides, group=group, timeout_s=args.timeout,
                             force=args.force, grid=point, view=args.view,
                             compose=args.compose))
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        parser.error('two runs would share a folder; give each condition or group once.')
    if args.resume and args.force:
        parser.error('--resume keeps the finished runs and --force replaces every run; give '
                     'one of the two.')
    taken = [str(Path(s.out) / s.name) for s in specs if (Path(s.out) / s.name).exists()]
    if taken and not (args.force or args.resume):  # before any run: not half-way through
        more = f' (and {len(taken) - 1} more)' if len(taken) > 1 else ''
        parser.error(f'{taken[0]} already exists{more}; remove it, choose another --out, or '
                     'pass --force to replace it.')
    return specs


def make_parser() -> argparse.ArgumentParser:
    """Return the command line of ``neony_launch`` (tests build run specs from it)."""
    parser = CommandLine(prog='neony_launch', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--protocol', default=None,
                        help='run experiments: robot (paper Sec. V) or infant (Sec. II)')
    parser.add_argument('--condition', action='append',
                        help='no_elation, elation, dynamic or any_spell; repeat for several')
    parser.add_argument('--group', action='append',
                        help='infant protocol: the simulated group; repeat for several')
    parser.add_argument('--seeds', type=int, default=None, help='seeds per condition (default 1)')
    parser.add_argument('--seed0', type=int, default=None, help='first seed (default 0)')
    parser.add_argument('--epochs', type=int, default=None,
                        help='epochs per run (default: 100 robot, 3 infant)')
    parser.add_argument('--trials-per-epoch', type=int, default=None,
                        help="trials per epoch (default: the experimenter's)")
    parser.add_argument('--onset-epoch', type=int, default=None, help='walking onset epoch')
    parser.add_argument('--elation-from-epoch', type=int, default=None,
                        help='condition elation: ignore failures from this epoch on')
    parser.add_argument('--set', action='append', metavar='NODE.PARAM=VALUE',
                        help='override a parameter of one node in every run (and in the '
                             'quick look)')
    parser.add_argument('--sweep', action='append', metavar='NODE.PARAM=V1,V2,...',
                        help='run every condition and seed at each of these values; repeat '
                             'for a grid (the product)')
    parser.add_argument('--jobs', type=int, default=None,
                        help='runs at once (default 1; a run whose experiment is over and '
                             "that is stopping does not count; --engine ray: the local "
                             "instance's CPUs)")
    parser.add_argument('--engine', default=None,
                        help="local (a process pool, default) or ray (Ray tasks; pip install "
                             "'.[ray]')")
    parser.add_argument('--ray-address', default=None, metavar='ADDR',
                        help='--engine ray: the Ray cluster to use (default: start a local '
                             'instance on loopback)')
    parser.add_argument('--out', type=Path, default=None,
                        help='folder of the run folders and the report (default runs); '
                             '--trials mode: record the trials into OUT/trials-seed<k>/bag')
    parser.add_argument('--force', action='store_true', help='replace existing run folders')
    parser.add_argument('--resume', action='store_true',
                        help='finish a set cut short: keep the runs that finished (summary and '
                             'bag checked), run the others again from scratch')
    parser.add_argument('--fail-fast', action='store_true',
                        help='stop the set at its first failed run (default: the set goes on '
                             'and its last line lists the failed runs)')
    parser.add_argument('--no-record', action='store_true', help='do not start the recorder')
    parser.add_argument('--view', action='store_true',
                        help='start viewer_node with each run: the graph live in Foxglove or '
                             'Lichtblick at ws://127.0.0.1:8765 (--set viewer.port=N; with '
                             '--jobs, each run the next free port; docs/viewer.md)')
    parser.add_argument('--compose', action='store_true',
                        help="run each run's nodes in one process (neony_container: ROS 2 "
                             'composition, the same nodes, topics and bag; faster, and runs '
                             'scale with --jobs; docs/launch.md)')
    parser.add_argument('--no-report', action='store_true', help='do not write the report')
    parser.add_argument('--params-file', type=Path, default=None,
                        help='ROS params file for every node (default: the shipped '
                             'config/neony.yaml)')
    parser.add_argument('--seed', type=int, default=None,
                        help='--trials mode: seed for every seeded node')
    parser.add_argument('--nodes', default=None,
                        help='--trials mode: comma-separated executables to start')
    parser.add_argument('--trials', type=int, default=None,
                        help='start the graph without the experimenter, run this many '
                             '(at least 1) /decision/act trials, then stop')
    parser.add_argument('--timeout', type=float, default=60.0,
                        help='seconds to wait for a node, a service or a trial (default 60)')
    for action in parser._actions:  # the mode of each option, from the one table
        if action.dest in OPTION_MODES and action.help:
            action.help += MODE_HELP[OPTION_MODES[action.dest]]
    return parser


def main(argv=None) -> int:
    """Console script ``neony_launch``."""
    parser = make_parser()
    args, extra = parser.parse_known_args(argv)
    apply_ros_defaults()
    # Ctrl-C and SIGTERM both stop the runs in order (a shell's '&' starts us with SIGINT
    # ignored: take it back, the launcher must be stoppable).
    signal.signal(signal.SIGINT, on_stop_signal)
    signal.signal(signal.SIGTERM, on_stop_signal)
    if args.params_file is not None and not args.params_file.is_file():
        parser.error(f'params file {args.params_file} does not exist.')
    try:  # its form, before any folder or process exists
        read_params_file(args.params_file or default_params_file())
    except ValueError as exc:
        parser.error(str(exc))
    if args.out is not None:
        _check_out(args.out, parser)
    if args.trials is not None and args.trials < 1:
        parser.error(f'--trials must be at least 1, got {args.trials}; without --trials the '
                     'launcher starts the graph and supervises it until Ctrl-C.')
    refuse_other_mode(args, parser)
    if args.protocol is None:
        if not args.timeout > 0:
            parser.error(f'--timeout must be a positive number of seconds, got '
                         f'{args.timeout:g}.')
        if args.seed is not None and not 0 <= args.seed <= SEED_MAX:
            parser.error(f'--seed must be in [0, {SEED_MAX}], got {args.seed}.')
        overrides = _parse_set(args.set or [], parser)
        _refuse_driven_in_supervision(args, overrides, parser)
        try:
            return run_graph(args, extra, overrides)
        except UsageError as exc:
            parser.error(str(exc))
    fill_run_defaults(args)
    if args.engine not in ENGINES:
        parser.error(f"--engine is '{args.engine}'; allowed: {', '.join(ENGINES)}.")
    if args.ray_address and args.engine != 'ray':
        parser.error('--ray-address belongs to --engine ray.')
    if args.engine == 'ray' and import_ray(local=on_loopback(args.ray_address)) is None:
        parser.error(f'--engine ray needs Ray, which is not installed: {RAY_INSTALL}.')
    if extra:
        parser.error(f'unknown argument(s) {" ".join(extra)}; use --set NODE.PARAM=VALUE for '
                     'node parameters.')
    args.out = args.out or Path('runs')
    specs = build_specs(args, parser)
    to_run = specs
    if args.resume:
        try:
            kept, again = plan_resume(specs)
        except UsageError as exc:
            parser.error(str(exc))
        say_resume(kept, again)
        to_run = [spec for spec, _ in again]
    failures = []
    code = 0
    if to_run:
        code, go_on = _run_set(args, to_run, failures)
        if not go_on:
            return code
    done = [Path(s.out) / s.name for s in specs if (Path(s.out) / s.name / 'summary.json')
            .exists()]
    if not args.no_report and not args.no_record and done:
        from neony_ros.analysis.report import write_report
        report_dir = Path(args.out) / 'report'
        try:
            written = write_report(done, report_dir)
            print(f'neony_launch: report: {report_dir} ({len(written)} files)', flush=True)
        except UsageError as exc:  # e.g. no run finished: nothing to report
            print(f'neony_launch: no report: {exc}', file=sys.stderr, flush=True)
        except Exception as exc:
            print(f'neony_launch: the report failed: {exc}', file=sys.stderr)
            code = code or 1
    if failures:  # the set's last line: every failed run and why
        failed = {f.run for f in failures}
        left = [s for s in to_run if args.fail_fast and s.name not in failed
                and why_not_kept(s) is not None]  # --fail-fast: stopped or never started
        print(set_end_line(failures, len(specs), len(left)), file=sys.stderr, flush=True)
        code = code or 1
    return code


def say_resume(kept, again) -> None:
    """Say what ``--resume`` keeps and what it runs again (one line each run again)."""
    print(f'neony_launch: --resume: {len(kept)} of {len(kept) + len(again)} run(s) finished '
          f'and kept (summary.json and bag checked); {len(again)} to run again.', flush=True)
    for spec, why in again:
        print(f'neony_launch: --resume: {spec.name} runs again: {why}.', flush=True)


def _run_set(args, specs, failures) -> tuple:
    """Run the specs with the chosen engine; ``(exit code, whether the set went its way)``.

    False: the set was interrupted (Ctrl-C) or could not start; the code is the command's.
    Each failed run is appended to ``failures``.
    """
    caller = caller_domain()
    try:
        if args.engine == 'ray':  # a worker elsewhere has another working directory
            specs = [replace(s, out=str(Path(s.out).resolve()),
                             params_file=str(Path(s.params_file).resolve())) for s in specs]
            where = args.ray_address or f'a local Ray instance (127.0.0.1, {args.jobs} CPUs)'
            print(f'neony_launch: {len(specs)} run(s) as Ray tasks on {where}, each in a ROS '
                  'domain free on its host', flush=True)
        elif args.jobs == 1:
            specs = [replace(s, domain_id=caller) for s in specs]
            print(f'neony_launch: {len(specs)} run(s) in ROS_DOMAIN_ID={caller}, one at a time',
                  flush=True)
        else:
            # Twice as many domains as jobs: a run starts in one while the run before stops
            # in another (pool.run_all).
            domains = lock_domains(min(2 * args.jobs, len(specs)), avoid=caller)
            print(f'neony_launch: {len(specs)} run(s), {args.jobs} at a time, in ROS domains '
                  f'{", ".join(map(str, domains))} (one each while it runs)', flush=True)
        for s in specs:
            where = f' (ROS_DOMAIN_ID={s.domain_id})' if s.domain_id is not None else ''
            print(f'neony_launch: {s.name} -> {Path(s.out) / s.name}{where}', flush=True)
        if args.engine == 'ray':
            return run_ray(specs, args.jobs, args.ray_address, fail_fast=args.fail_fast,
                           failures=failures), True
        return run_all(specs, args.jobs, domains if args.jobs > 1 else (),
                       fail_fast=args.fail_fast, failures=failures), True
    except RunFailed as exc:
        if not interrupted_inside_rclpy():
            print(f'neony_launch: {exc}', file=sys.stderr)
            return 1, False
        return say_interrupted(specs), False
    except Exception:
        if not interrupted_inside_rclpy():
            raise
        return say_interrupted(specs), False
    except KeyboardInterrupt:
        return say_interrupted(specs), False
