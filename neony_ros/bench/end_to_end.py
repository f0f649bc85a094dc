"""Benchmark: one run of the robot protocol against its physical floor, in four forms.

``python -m neony_ros.bench.end_to_end [--epochs 8] [--trials 10] [--onset 4] [--rounds 2]
[--forms b0,c0,c,d]`` runs the same fixed-seed run of each condition (no_elation, elation), in
interleaved rounds:

(a) the physical floor: as many raw ``mj_step`` calls as the run took physics steps (its sim
    time over the timestep), on the same model, walking the gait: nothing but physics;
(b) the six nodes on one executor in this process (``protocol_study.run_one``), the package's
    :class:`neony_ros.ros.executor.LeanExecutor`, and as (b0) on rclpy's own
    SingleThreadedExecutor, for the comparison;
(c) the multi-process graph through ``neony_launch``'s ``run_one``: one process per node, the
    recorder writing the bag, ``use_sim_time`` everywhere; timed from the first trial to
    ``/experiment/done`` (the start-up before it is printed apart); and as (c0) with every
    node process on rclpy's executor (``NEONY_EXECUTOR=rclpy``), for the comparison;
(d) the same run composed: every node, the recorder too, in one process
    (``neony_launch --compose``, ``neony_container``), timed as (c).

It prints wall time, trials per second and the real-time factor of each form, the ratios
(b)/(a) and (c)/(a) (targets 1.5 and 2.0), whether every form made the same choices trial for
trial, the CPU seconds each node process of (c) used, and the graph's peak message rate
during (c) from its bag (the recorder must keep up with it). ``--profile`` adds where the time
of (b), of (c) and of (d) goes (cProfile grouped into physics, publishing, taking messages,
executor, ...; for (c) and (d) every node process profiles itself, see ``ros/process.py``
NEONY_PROFILE_DIR), and the recorder's share of (d)'s busy time. ``--forms`` runs only some
of the forms besides (a) and (b), which every round runs (the floor is (b)'s step count).
Everything runs in a ROS domain of its own (loopback only) unless ``ROS_DOMAIN_ID`` is set.
"""

import argparse
import cProfile
import os
from pathlib import Path
import pstats
import re
import statistics
import sys
import tempfile
import time

from neony_ros import names
from neony_ros.bench.figures import record
from neony_ros.physics.robot import raw_steps_s as physics_floor_s

CONDITIONS = names.CONDITIONS[:2]  # no_elation and elation: the two the paper compares
OPTIONAL_FORMS = ('b0', 'c0', 'c', 'd')
#: The recorder's timer callbacks (their cumulative time is its share of a composed run).
RECORDER_CALLBACKS = ('_drain_tick', 'flush_due', '_poll')


def _experimenter(a, condition: str) -> dict:
    return {'protocol': 'robot', 'condition': condition, 'seed': a.seed, 'epochs': a.epochs,
            'trials_per_epoch': a.trials, 'onset_epoch': a.onset}


def in_process(a, condition: str, profile: cProfile.Profile = None,
               executor_class=None) -> dict:
    """(b): the run on one executor in this process (rclpy's own with ``executor_class``)."""
    from neony_ros.experiments.protocol_study import run_one
    if profile is not None:
        profile.enable()
    try:
        r = run_one(_experimenter(a, condition), {}, a.timeout, executor_class=executor_class)
    finally:
        if profile is not None:
            profile.disable()
    return {'wall_s': r['wall_s'], 'steps': r['sim_steps'], 'dt': r['timestep_s'],
            'choices': [ch for _, ch, _ in r['records']]}


def multi_process(a, condition: str, out: Path, k, executor: str = 'lean',
                  compose: bool = False) -> dict:
    """(c): the run through neony_launch (a process per node, recording), on ``executor``.

    ``compose``: (d), the same run with every node in one process (``--compose``).
    """
    import json

    from neony_ros.analysis.runs import read_run
    from neony_ros.launch import run_one, RunSpec
    from neony_ros.paths import default_params_file
    from neony_ros.ros.process import EXECUTOR_ENV
    spec = RunSpec(protocol='robot', condition=condition, seed=a.seed, epochs=a.epochs,
                   out=str(out / f'r{k}'), params_file=str(default_params_file()),
                   record=True, experimenter={'trials_per_epoch': a.trials,
                                              'onset_epoch': a.onset}, compose=compose)
    before = os.environ.get(EXECUTOR_ENV)
    os.environ[EXECUTOR_ENV] = executor  # the node processes inherit it
    start = time.perf_counter()
    try:
        folder = run_one(spec)
    finally:
        if before is None:
            del os.environ[EXECUTOR_ENV]
        else:
            os.environ[EXECUTOR_ENV] = before
    wall = time.perf_counter() - start
    summary = json.loads((folder / 'summary.json').read_text())
    run = read_run(folder)
    log = (folder / 'logs' / ('container.log' if compose else 'recorder.log')).read_text(
        errors='replace')
    peak = re.search(r'at most (\d+) in one second of wall time', log)
    drains = re.search(r'([\d.]+) s in its drains', log)
    if not summary.get('experiment_wall_time_s'):
        raise RuntimeError(f'{folder}: neony_launch did not time the experiment (it heard no '
                           '/experiment/trial before /experiment/done).')
    return {'wall_s': summary['experiment_wall_time_s'], 'total_s': wall,
            'startup_s': summary.get('startup_s'),
            'peak': int(peak.group(1)) if peak else None,
            'drain_s': float(drains.group(1)) if drains else None,
            'sim_s': summary.get('sim_time_s'), 'choices': list(run.data.choices),
            'cpu_s': summary.get('cpu_s', {}), 'folder': folder, 'bag': folder / 'bag'}


def bag_messages(bag: Path) -> int:
    """Messages a bag holds (its metadata's count)."""
    from neony_ros.bag.reader import BagReader
    with BagReader(bag) as reader:
        return reader.message_count


def _group(filename: str, func: str) -> str:
    """Name the share of a trial a profiled function belongs to."""
    if 'mj_step' in func:
        return 'physics (mj_step)'
    if 'mj_reset' in func or 'mj_forward' in func:
        return 'resets (mj_resetData, mj_forward)'
    if func.startswith('<built-in method rclpy'):
        if 'publish' in func:
            return 'publishing (rclpy C: convert, serialise, send)'
        if 'take' in func:
            return 'taking messages (rclpy C: receive, deserialise)'
        if func.endswith('.wait>'):
            return 'waiting in rcl_wait (idle or between processes)'
        return 'executor (wait sets, timers, dispatch)'
    if '/rclpy/' in filename or filename.endswith('contextlib.py'):
        return 'executor (wait sets, timers, dispatch)'
    if '/msg/_' in filename or '/srv/_' in filename:
        return 'message objects (rclpy generated Python)'
    if '/neony_ros/' in filename:
        return "the nodes' and models' own Python"
    return 'everything else (numpy, Python built-ins)'


def profile_table(profile) -> list:
    """Group a cProfile (or saved profiles) into what a trial's time is spent on.

    Returns (label, seconds, share) rows, largest first.
    """
    stats = pstats.Stats(*profile) if isinstance(profile, list) else pstats.Stats(profile)
    groups: dict = {}
    for (filename, _line, func), (_cc, _nc, tottime, _ct, _callers) in stats.stats.items():
        label = _group(filename, func)
        groups[label] = groups.get(label, 0.0) + tottime
    total = sum(groups.values()) or 1.0
    return [(k, v, v / total) for k, v in sorted(groups.items(), key=lambda kv: -kv[1])]


def _profiled_run(a, tmp: Path, k: str, compose: bool = False) -> list:
    """Run (c) (or (d)) once with every node process profiling itself; return the .prof files."""
    from neony_ros.ros.process import PROFILE_DIR_ENV
    folder = tmp / f'profiles-{k}'
    os.environ[PROFILE_DIR_ENV] = str(folder)
    try:
        multi_process(a, a.conditions[-1], tmp, k, compose=compose)
    finally:
        del os.environ[PROFILE_DIR_ENV]
    return sorted(str(f) for f in folder.glob('*.prof'))


def recorder_share(profiles: list) -> tuple:
    """Return (recorder s, busy s) of saved profiles.

    The recorder's: its timer callbacks' cumulative time; busy: every function's own time
    except waiting in rcl_wait.
    """
    stats = pstats.Stats(*profiles)
    recorder = busy = 0.0
    for (filename, _line, func), (_cc, _nc, tottime, cumtime, _callers) in stats.stats.items():
        if filename.endswith('nodes/recorder.py') and func in RECORDER_CALLBACKS:
            recorder += cumtime
        if not _group(filename, func).startswith('waiting'):
            busy += tottime
    return recorder, busy


def _parse(argv):
    """Parse the command line; a parser error for values the runs cannot take."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--epochs', type=int, default=8)
    p.add_argument('--trials', type=int, default=10, help='trials per epoch')
    p.add_argument('--onset', type=int, default=4, help='walking onset epoch')
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--rounds', type=int, default=2, help='interleaved rounds (median taken)')
    p.add_argument('--conditions', nargs='+', choices=CONDITIONS, default=list(CONDITIONS))
    p.add_argument('--timeout', type=float, default=1800.0, help='limit per run (s)')
    p.add_argument('--profile', action='store_true',
                   help='also profile forms (b), (c) and (d) (extra runs)')
    p.add_argument('--forms', default=','.join(OPTIONAL_FORMS),
                   help='comma-separated forms to run besides (a) and (b): '
                   f'{",".join(OPTIONAL_FORMS)} (default: all)')
    a = p.parse_args(argv)
    a.forms = [f for f in a.forms.split(',') if f]
    if any(f not in OPTIONAL_FORMS for f in a.forms):
        p.error(f'--forms takes some of {",".join(OPTIONAL_FORMS)}.')
    for name in ('epochs', 'trials', 'rounds'):
        if getattr(a, name) < 1:
            p.error(f'--{name} must be at least 1.')
    if not 0 <= a.onset <= a.epochs:
        p.error('--onset must be between 0 and --epochs.')
    return a


def _measure(a):
    """Run the interleaved rounds (and the profiled runs); return what the tables print."""
    from rclpy.executors import SingleThreadedExecutor
    results = {c: {'a': [], 'b0': [], 'b': [], 'c0': [], 'c': [], 'd': []}
               for c in a.conditions}
    same = {c: [] for c in a.conditions}
    profile = cProfile.Profile() if a.profile else None
    with tempfile.TemporaryDirectory(prefix='neony-e2e-') as tmp:
        for k in range(a.rounds):
            for condition in a.conditions:
                rec = results[condition]
                runs = {}
                if 'b0' in a.forms:
                    runs['b0'] = in_process(a, condition, executor_class=SingleThreadedExecutor)
                runs['b'] = in_process(a, condition)
                rec['a'].append(physics_floor_s(runs['b']['steps']))
                if 'c0' in a.forms:
                    runs['c0'] = multi_process(a, condition, Path(tmp), f'{k}-rclpy',
                                               executor='rclpy')
                if 'c' in a.forms:
                    runs['c'] = multi_process(a, condition, Path(tmp), k)
                if 'd' in a.forms:
                    runs['d'] = multi_process(a, condition, Path(tmp), f'{k}-composed',
                                              compose=True)
                for form, run in runs.items():
                    rec[form].append(run)
                same[condition].append(
                    all(r['choices'] == runs['b']['choices'] for r in runs.values()))
                print(f'round {k + 1}/{a.rounds} {condition}: (a) {rec["a"][-1]:.2f} s, '
                      + ', '.join(f'({f}) {r["wall_s"]:.2f} s' for f, r in runs.items()),
                      flush=True)
        node_profiles, node_table, composed = [], [], None
        if profile is not None:  # extra runs: the profiler's overhead stays out of the table
            in_process(a, a.conditions[-1], profile)
            if 'c' in a.forms:
                node_profiles = _profiled_run(a, Path(tmp), 'profiled')
                node_table = profile_table(node_profiles) if node_profiles else []
            if 'd' in a.forms:
                composed = _profiled_run(a, Path(tmp), 'profiled-composed', compose=True)
        last = (results[a.conditions[-1]]['c'] or results[a.conditions[-1]]['d'] or [None])[-1]
        n_bag = bag_messages(last['bag']) if last else 0
        composed = (profile_table(composed), recorder_share(composed)) if composed else None

    return results, same, profile, node_profiles, node_table, last, n_bag, composed


def _print_forms(a, results, same) -> None:
    """Print each condition's forms against the floor, with the targets recorded."""
    trials = a.epochs * a.trials
    print(f'\nrobot protocol, seed {a.seed}, {a.epochs} epochs x {a.trials} trials '
          f'(onset {a.onset}); median of {a.rounds} interleaved rounds')
    print(f'{"condition":<11} {"form":<32} {"wall s":>8} {"trials/s":>9} {"RTF":>7} '
          f'{"/ (a)":>6}')
    for condition, rec in results.items():
        first = rec['b'][0]
        sim_s = first['steps'] * first['dt']
        floor = statistics.median(rec['a'])
        forms = [('(a) raw mj_step, same steps', rec['a']),
                 ('(b0) one process, rclpy executor', [r['wall_s'] for r in rec['b0']]),
                 ('(b) one process, LeanExecutor', [r['wall_s'] for r in rec['b']]),
                 ('(c0) process per node, rclpy exec.', [r['wall_s'] for r in rec['c0']]),
                 ('(c) process per node + recorder', [r['wall_s'] for r in rec['c']]),
                 ('(d) composed (one process) + rec.', [r['wall_s'] for r in rec['d']])]
        for label, walls in forms:
            if not walls:
                continue  # a form not run (--forms)
            w = statistics.median(walls)
            ratios = sorted(x / y for x, y in zip(walls, rec['a']))
            print(f'{condition:<11} {label:<32} {w:8.2f} {trials / w:9.1f} {sim_s / w:7.1f} '
                  f'{statistics.median(ratios):6.2f}')
            target = {'(b) ': 1.5, '(c) ': 2.0, '(d) ': 2.0}.get(label[:4])
            if target is not None:
                ratio = statistics.median(ratios)
                record(f'{label[:3]} / (a), {condition}', ratio, f'<= {target:g}',
                       ratio <= target)
        if rec['c0'] and rec['c']:
            gain = statistics.median(x['wall_s'] / y['wall_s']
                                     for x, y in zip(rec['c0'], rec['c']))
            print(f'{condition:<11} (c0) / (c): {gain:.2f} (what LeanExecutor saves per process)')
        run = ', '.join(f'({f})' for f in ('b0', 'b', 'c0', 'c', 'd') if rec[f])
        print(f'{condition:<11} sim time {sim_s:.1f} s = {first["steps"]} steps; {run} '
              f'chose alike in {sum(same[condition])} of {len(same[condition])} rounds; '
              f'floor median {floor:.2f} s')
        startups = [r['startup_s'] for r in rec['c'] if r['startup_s'] is not None]
        if startups:
            print(f'{condition:<11} (c) before its first trial (processes, discovery, the '
                  f'experimenter waiting for services): median {statistics.median(startups):.2f}'
                  f' s; the whole neony_launch run: median '
                  f'{statistics.median(r["total_s"] for r in rec["c"]):.2f} s')
        drains = [(r['drain_s'], r['wall_s']) for r in rec['d'] if r['drain_s'] is not None]
        if drains:
            median_s = statistics.median(d for d, _ in drains)
            share = statistics.median(100 * d / w for d, w in drains)
            print(f"{condition:<11} (d) the recorder's drains (taking and writing, its whole "
                  f"run): median {median_s:.3f} s, {share:.1f} % of the experiment's wall time")
        d_start = [r['startup_s'] for r in rec['d'] if r['startup_s'] is not None]
        if d_start:
            print(f'{condition:<11} (d) before its first trial: median '
                  f'{statistics.median(d_start):.2f} s; the whole run: median '
                  f'{statistics.median(r["total_s"] for r in rec["d"]):.2f} s')
        cpu = rec['c'][-1]['cpu_s'] if rec['c'] else None
        if cpu:
            print(f'{condition:<11} (c) CPU s per node: '
                  + ', '.join(f'{n} {s:.1f}' for n, s in sorted(cpu.items(), key=lambda x: -x[1]))
                  + f' (sum {sum(cpu.values()):.1f} s in {rec["c"][-1]["wall_s"]:.1f} s wall)')


def _print_profiles(a, results, profile, node_profiles, node_table, last, n_bag,
                    composed) -> None:
    """Print the recorder's load and, with --profile, where (b), (c) and (d) spend their time."""
    peaks = [r['peak'] for rec in results.values() for r in rec['c'] + rec['d']
             if r['peak'] is not None]
    if last is not None:
        print(f'recorder: {n_bag} messages in the last recorded bag ({a.conditions[-1]}), '
              f'{n_bag / last["wall_s"]:.0f} msg/s over its wall time; the graph\'s peak '
              f'{max(peaks) if peaks else "?"} msg/s (most the recorder took in one wall '
              'second, all (c) and (d) runs); recorder_throughput measures what it sustains '
              'with zero loss')
    if profile is not None:
        print(f'\nwhere (b) spends its time ({a.conditions[-1]}, an extra run under cProfile, '
              'whose overhead inflates the Python shares):')
        for label, secs, share in profile_table(profile):
            print(f'  {label:<44} {secs:7.2f} s  {100 * share:5.1f} %')
        if node_profiles:
            print(f'\nwhere (c) spends its time ({a.conditions[-1]}, an extra run, every node '
                  f'process under cProfile while it spins, {len(node_profiles)} processes '
                  'summed; the recorder included):')
            waiting = [r for r in node_table if r[0].startswith('waiting')]
            busy = [r for r in node_table if not r[0].startswith('waiting')]
            total = sum(secs for _, secs, _ in busy) or 1.0
            for label, secs, _ in busy:  # shares of the processes' busy (not waiting) time
                print(f'  {label:<44} {secs:7.2f} s  {100 * secs / total:5.1f} % of busy')
            for label, secs, _ in waiting:
                print(f'  {label:<44} {secs:7.2f} s  (summed over the processes)')
        if composed:
            table, (rec_s, busy_s) = composed
            print(f'\nwhere (d) spends its time ({a.conditions[-1]}, an extra composed run under '
                  'cProfile):')
            for label, secs, _ in table:
                if not label.startswith('waiting'):
                    print(f'  {label:<44} {secs:7.2f} s  {100 * secs / (busy_s or 1):5.1f} % '
                          'of busy')
            print(f'  the recorder (its timers: {", ".join(RECORDER_CALLBACKS)}, cumulative): '
                  f'{rec_s:.2f} s of {busy_s:.2f} s busy = {100 * rec_s / (busy_s or 1):.1f} %')


def main(argv=None) -> int:
    """Run (a), (b), (c) in interleaved rounds for both conditions; print the table."""
    a = _parse(argv)
    from neony_ros.ros.env import apply_ros_defaults
    apply_ros_defaults(own_domain=True)
    results, same, profile, node_profiles, node_table, last, n_bag, composed = _measure(a)
    _print_forms(a, results, same)
    _print_profiles(a, results, profile, node_profiles, node_table, last, n_bag, composed)
    if not all(all(v) for v in same.values()):
        print('error: the forms made different choices for the same seed.',
              file=sys.stderr)
        return 1
    return 0



if __name__ == '__main__':
    raise SystemExit(main())
