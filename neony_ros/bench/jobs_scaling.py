"""Benchmark: seeds in parallel, ``neony_launch --jobs 2`` against ``--jobs 1`` on one run set.

``python -m neony_ros.bench.jobs_scaling [--seeds 2] [--epochs 6] [--rounds 2]`` runs the
same run set (both conditions x seeds, short robot protocol, recording on) through the real
``neony_launch`` command with one run at a time and two at a time, alternating, and prints
the wall time of each, the speed-up (target >= 1.7 on 2 cores) and whether every run chose
the same as its twin of the other form (each run is its own graph in a ROS domain of its own:
parallel runs must not change a result). It does so for both ways of running a run's nodes: a
process per node, and composed (``--compose``: one process per run), and prints what the
composed runs two at a time gain over a process per node one at a time.
"""

import argparse
import json
import os
from pathlib import Path
import statistics
import subprocess
import sys
import tempfile
import time

from neony_ros.bench.figures import record

FORMS = {'processes': [], 'composed': ['--compose']}


def launch(out: Path, a, jobs: int, form: str = 'processes') -> float:
    """Run the set once with ``--jobs`` in ``form`` (:data:`FORMS`); return its wall time (s)."""
    exe = os.path.join(os.path.dirname(sys.executable), 'neony_launch')
    argv = [exe, '--protocol', 'robot', '--condition', 'elation', '--condition', 'no_elation',
            '--seeds', str(a.seeds), '--epochs', str(a.epochs), '--trials-per-epoch',
            str(a.trials), '--onset-epoch', str(a.onset), '--jobs', str(jobs), '--no-report',
            '--out', str(out), *FORMS[form]]
    start = time.perf_counter()
    proc = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f'error: neony_launch --jobs {jobs} ({form}) failed (exit '
                         f'{proc.returncode}):\n'
                         + proc.stdout[-2000:])
    return wall


def choices(out: Path) -> dict:
    """Each run's choice counts per epoch, from its summary.json."""
    return {p.parent.name: [e['choices'] for e in json.loads(p.read_text())['per_epoch']]
            for p in sorted(out.glob('*/summary.json'))}


def main(argv=None) -> int:
    """Alternate --jobs 1 and --jobs 2 on the same run set; print times and the speed-up."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--seeds', type=int, default=2, help='seeds per condition (2 conditions)')
    p.add_argument('--epochs', type=int, default=6)
    p.add_argument('--trials', type=int, default=10, help='trials per epoch')
    p.add_argument('--onset', type=int, default=3)
    p.add_argument('--rounds', type=int, default=2)
    a = p.parse_args(argv)
    if min(a.seeds, a.epochs, a.trials, a.rounds) < 1 or not 0 <= a.onset <= a.epochs:
        p.error('--seeds, --epochs, --trials and --rounds must be at least 1, --onset within '
                '0..--epochs.')
    from neony_ros.ros.env import apply_ros_defaults
    apply_ros_defaults()  # the launcher picks a free domain per run itself
    walls = {(form, jobs): [] for form in FORMS for jobs in (1, 2)}
    same = True
    with tempfile.TemporaryDirectory(prefix='neony-jobs-') as tmp:
        for k in range(a.rounds):
            seen = {}
            order = [(form, jobs) for form in FORMS for jobs in (1, 2)]
            for form, jobs in order if k % 2 == 0 else order[::-1]:
                out = Path(tmp) / f'round{k}-{form}-jobs{jobs}'
                walls[form, jobs].append(launch(out, a, jobs, form))
                seen[form, jobs] = choices(out)
                print(f'round {k + 1}/{a.rounds}: {form}, --jobs {jobs}: '
                      f'{walls[form, jobs][-1]:.1f} s', flush=True)
            first = seen[order[0]]
            for key, runs in seen.items():
                for name in sorted(set(first) | set(runs)):
                    if first.get(name) != runs.get(name):
                        same = False
                        print(f'  {name} differs: {order[0]} {first.get(name)}; {key} '
                              f'{runs.get(name)}', flush=True)
                same = same and len(runs) == 2 * a.seeds
    print(f'\n{2 * a.seeds} runs (elation and no_elation x {a.seeds} seeds, {a.epochs} epochs x '
          f'{a.trials} trials, recording), {os.cpu_count()} CPUs')
    for form in FORMS:
        one, two = walls[form, 1], walls[form, 2]
        speedups = sorted(x / y for x, y in zip(one, two))
        speedup = statistics.median(speedups)
        print(f'{form:<9} --jobs 1: {statistics.median(one):.1f} s   --jobs 2: '
              f'{statistics.median(two):.1f} s   speed-up {speedup:.2f} '
              f'(rounds {speedups[0]:.2f}-{speedups[-1]:.2f}; target >= 1.7)')
        label = '--jobs 2 / --jobs 1 (speed-up)' + ('' if form == 'processes' else f', {form}')
        record(label, speedup, '>= 1.7', speedup >= 1.7)
    gain = statistics.median(x / y for x, y in zip(walls['processes', 1], walls['composed', 2]))
    print(f'composed --jobs 2 against a process per node, --jobs 1: {gain:.2f} times as fast')
    print(f'every run chose alike in every form: {"yes" if same else "NO"}')
    return 0 if same else 1


if __name__ == '__main__':
    raise SystemExit(main())
