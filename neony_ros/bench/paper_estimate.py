"""Benchmark: what ``make paper`` will take here, from measured runs of each of its kinds.

``python -m neony_ros.bench.paper_estimate [--seeds 1] [--speedup S]`` reads the run sets
``make paper`` launches from the Makefile itself (``make -n paper``: its conditions, infant
groups and sensitivity grids, each command through neony_launch's own parser), so the count
follows the Makefile. It names each run's kind (robot condition, elation from an epoch, infant
group, at its epochs; a grid point is priced as its kind at the defaults), runs ``--seeds``
runs of every kind one at a time exactly as ``make paper`` runs them (composed, recorded,
the paper's size) and takes their mean wall time as the kind's cost, with the launcher's own
time per set beside it; then the report's time per run folder (neony_report over the measured
folders), and the physics alone: the runs' steps at the raw ``mj_step`` price measured
then (the floor).

The estimate: each set as its ``--jobs`` pool runs it (the runs in their order, each started
on the first free slot, each taking its cost times jobs / speed-up while the slots are shared),
the sets and reports one after the other. The speed-up is ``--speedup``, or else the composed
``--jobs 2 / --jobs 1`` that ``bench/jobs_scaling`` recorded last in this ``make bench``'s
figures (:mod:`neony_ros.bench.figures`), or else 1 (said so). It prints the table and
records the estimate against the 45 minutes of issue 32.
"""

import argparse
import json
import os
from pathlib import Path
import shlex
import statistics
import subprocess
import sys
import tempfile
import time

from neony_ros.analysis import timings
from neony_ros.bench.figures import FIGURES_ENV, record

TARGET_MIN = 45.0
#: The speed-up figure of bench/jobs_scaling this estimate divides by (composed runs).
SPEEDUP_FIGURE = '--jobs 2 / --jobs 1 (speed-up), composed'
MAKEFILE_DIR = Path(__file__).resolve().parents[2]


def make_commands(target: str = 'paper', where: Path = MAKEFILE_DIR) -> list:
    """Return the commands ``make -n target`` prints (continued lines joined), or SystemExit."""
    if not (where / 'Makefile').is_file():
        raise SystemExit(f'error: no Makefile in {where} (the estimate counts its runs).')
    with tempfile.TemporaryDirectory(prefix='neony-paper-n-') as tmp:
        proc = subprocess.run(['make', '-n', '--no-print-directory', '-C', str(where), target,
                               f'PAPER_OUT={tmp}/paper'], capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f'error: make -n {target} failed: {proc.stderr.strip()[-500:]}')
    return proc.stdout.replace('\\\n', ' ').splitlines()


def launch_sets(commands: list) -> list:
    """Every neony_launch command among ``commands``: (its argv, its parsed args, its specs)."""
    from neony_ros.launch.cli import build_specs, make_parser
    sets = []
    for line in commands:
        words = shlex.split(line)
        at = next((i for i, w in enumerate(words) if Path(w).name == 'neony_launch'), None)
        if at is None:
            continue
        argv = words[at + 1:]
        parser = make_parser()
        args, _ = parser.parse_known_args(argv + ['--force'])  # a folder there changes no count
        sets.append((argv, args, build_specs(args, parser)))
    return sets


def kind_of(spec) -> tuple:
    """Return a run's kind: what decides its cost (a grid point is priced at the defaults)."""
    start = spec.experimenter.get('elation_from_epoch')
    if spec.protocol == 'infant':
        return ('infant', spec.group, spec.epochs, None)
    return ('robot', spec.condition, spec.epochs, start)


def kind_name(kind: tuple) -> str:
    protocol, who, epochs, start = kind
    name = f'{protocol} {who}, {epochs} epochs' if protocol == 'robot' else f'infant {who}'
    return name + (f', elation from {start}' if start else '')


def kind_argv(kind: tuple, compose: bool) -> list:
    """Return the neony_launch options of a run of ``kind`` (the caller adds seeds, --out)."""
    protocol, who, epochs, start = kind
    argv = ['--protocol', protocol, '--group' if protocol == 'infant' else '--condition', who]
    if protocol == 'robot':
        argv += ['--epochs', str(epochs)]
        if start:
            argv += ['--elation-from-epoch', str(start)]
    return argv + (['--compose'] if compose else [])


def set_name(args) -> str:
    """Name a run set in a few words: protocol, who, the grid, seeds, jobs."""
    who = ','.join(args.condition or args.group or [])
    if args.protocol == 'infant' and args.group and len(args.group) > 1:
        who = f'{len(args.group)} groups'
    if args.elation_from_epoch:
        who += f' from {args.elation_from_epoch}'
    grid = 'x'.join(str(len(s.split('=', 1)[1].split(','))) for s in args.sweep or [])
    return (f'{args.protocol} {who}' + (f', grid {grid}' if grid else '')
            + f', {args.seeds} seeds, --jobs {args.jobs}')


def measure_kind(kind: tuple, compose: bool, seeds: int, out: Path) -> tuple:
    """Run ``seeds`` runs of ``kind`` one at a time: (run s, steps: means; launcher s, folders)."""
    from neony_ros.launch import executable_path
    argv = [executable_path('neony_launch'), *kind_argv(kind, compose), '--seeds', str(seeds),
            '--jobs', '1', '--no-report', '--out', str(out)]
    t0 = time.monotonic()
    proc = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.monotonic() - t0
    if proc.returncode != 0:
        raise SystemExit(f'error: {" ".join(argv)} failed (exit {proc.returncode}):\n'
                         + proc.stdout[-2000:])
    runs = timings.read_runs(out)
    walls = [r['wall_s'] for r in runs]
    return (statistics.mean(walls), statistics.mean(r['steps'] for r in runs),
            max(0.0, wall - sum(walls)), sorted(p.parent for p in out.glob('*/summary.json')))


def report_s_per_folder(folders: list, out: Path) -> float:
    """Wall seconds per run folder of one neony_report over ``folders``."""
    from neony_ros.launch import executable_path
    t0 = time.monotonic()
    subprocess.run([executable_path('neony_report'), *map(str, folders), '--out', str(out)],
                   check=True, stdout=subprocess.DEVNULL)
    return (time.monotonic() - t0) / len(folders)


def pool_s(costs: list, jobs: int, speedup: float) -> float:
    """Wall time of a ``--jobs`` pool over runs of ``costs`` (s each, alone), in their order.

    Each run starts on the first free slot; while the slots are shared a run takes its cost
    times jobs / speed-up (speed-up: what ``jobs`` at once do against one at a time).
    """
    slow = jobs / speedup if jobs > 1 else 1.0
    slots = [0.0] * max(1, jobs)
    for cost in costs:
        k = slots.index(min(slots))
        slots[k] += cost * slow
    return max(slots)


def figures_speedup() -> float:
    """Return the last composed jobs speed-up this make bench recorded, or None."""
    path = os.environ.get(FIGURES_ENV)
    if not path or not Path(path).is_file():
        return None
    rows = [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]
    found = [r['value'] for r in rows if r['figure'].startswith(SPEEDUP_FIGURE)]
    return found[-1] if found else None


def main(argv=None) -> int:
    """Count make paper's runs, measure each kind, print and record the estimate."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--seeds', type=int, default=1, help='runs measured per kind (default 1)')
    p.add_argument('--speedup', type=float, default=None,
                   help='the --jobs 2 / --jobs 1 speed-up (default: the one make bench '
                   'recorded, else 1)')
    a = p.parse_args(argv)
    if a.seeds < 1 or (a.speedup is not None and a.speedup <= 0):
        p.error('--seeds must be at least 1 and --speedup positive.')
    commands = make_commands()
    sets = launch_sets(commands)
    reports = sum(1 for line in commands if 'neony_report' in line)
    kinds = {}
    for _, args, specs in sets:
        for spec in specs:
            kinds.setdefault(kind_of(spec), [0, spec.compose])[0] += 1
    speedup, where = a.speedup, '--speedup'
    if speedup is None:
        speedup, where = figures_speedup(), f'{SPEEDUP_FIGURE} (bench/jobs_scaling, this run)'
    if speedup is None:
        speedup, where = 1.0, 'none measured: --jobs 2 priced as --jobs 1'
    from neony_ros.ros.env import apply_ros_defaults
    apply_ros_defaults()
    cost, steps, launcher, folders = {}, {}, [], []
    with tempfile.TemporaryDirectory(prefix='neony-paper-estimate-') as tmp:
        for i, (kind, (n, compose)) in enumerate(kinds.items()):
            cost[kind], steps[kind], own, made = measure_kind(kind, compose, a.seeds,
                                                              Path(tmp) / f'k{i}')
            launcher.append(own)
            folders += made
            print(f'paper_estimate: {kind_name(kind)}: {cost[kind]:.1f} s a run '
                  f'({a.seeds} measured), {n} in make paper', flush=True)
        report_per_run = report_s_per_folder(folders, Path(tmp) / 'report')
    own = statistics.median(launcher)
    price = timings.step_price_s()
    total = 0.0
    print(f'\nmake paper, estimated from one-at-a-time runs of each kind and a speed-up of '
          f'{speedup:.2f} ({where})')
    print(f'  {"run set (make -n paper)":<58} {"runs":>5} {"run s":>8} {"wall s":>8}')
    for argv, args, specs in sets:
        costs = [cost[kind_of(s)] for s in specs]
        wall = pool_s(costs, args.jobs, speedup) + own
        total += wall
        what = set_name(args)
        print(f'  {what:<58} {len(specs):5d} {sum(costs):8.0f} {wall:8.0f}')
    n_runs = sum(len(specs) for _, _, specs in sets)
    report_s = report_per_run * n_runs
    total += report_s
    print(f'  {f"{reports} reports (measured: {report_per_run:.2f} s per run folder)":<58} '
          f'{"":>5} {"":>8} {report_s:8.0f}')
    print(f'  {"make paper":<58} {n_runs:5d} {"":>8} {total:8.0f} = {total / 60:.1f} min '
          f'(target <= {TARGET_MIN:g} min)')
    print(f'  {"kind":<44} {"runs":>4} {"s a run":>8} {"run-s":>7} {"physics run-s":>14}')
    for kind, (n, _) in sorted(kinds.items(), key=lambda kv: -kv[1][0] * cost[kv[0]]):
        print(f'  {kind_name(kind):<44} {n:4d} {cost[kind]:8.1f} {n * cost[kind]:7.0f} '
              f'{n * steps[kind] * price:14.0f}')
    physics = sum(n * steps[kind] * price for kind, (n, _) in kinds.items())
    print(f'  physics alone (raw mj_step at {price * 1e6:.1f} us a step, measured now, the same '
          f'steps): {physics:.0f} run-s, {physics / 120:.1f} min on 2 cores at a speed-up of 2: '
          'the floor')
    record('make paper, estimated', total / 60, f'<= {TARGET_MIN:g} min',
           total / 60 <= TARGET_MIN, 'min')
    return 0


if __name__ == '__main__':
    sys.exit(main())
