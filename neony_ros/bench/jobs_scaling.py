"""Benchmark: seeds in parallel, ``neony_launch --jobs 2`` against ``--jobs 1`` on one run set.

``python -m neony_ros.bench.jobs_scaling [--seeds 2] [--epochs 6] [--rounds 2]`` runs the
same run set (both conditions x seeds, short robot protocol, recording on) through the real
``neony_launch`` command with one run at a time and two at a time, alternating, and prints
the wall time of each, the speed-up (target >= 1.7 on 2 cores) and whether every run chose
the same as its twin of the other form (each run is its own graph in a ROS domain of its own:
parallel runs must not change a result).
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


def launch(out: Path, a, jobs: int) -> float:
    """Run the set once with ``--jobs``; return its wall time (s)."""
    exe = os.path.join(os.path.dirname(sys.executable), 'neony_launch')
    argv = [exe, '--protocol', 'robot', '--condition', 'elation', '--condition', 'no_elation',
            '--seeds', str(a.seeds), '--epochs', str(a.epochs), '--trials-per-epoch',
            str(a.trials), '--onset-epoch', str(a.onset), '--jobs', str(jobs), '--no-report',
            '--out', str(out)]
    start = time.perf_counter()
    proc = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f'error: neony_launch --jobs {jobs} failed (exit {proc.returncode}):\n'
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
    from neony_ros.rosenv import apply_ros_defaults
    apply_ros_defaults()  # the launcher picks a free domain per run itself
    walls = {1: [], 2: []}
    same = True
    with tempfile.TemporaryDirectory(prefix='neony-jobs-') as tmp:
        for k in range(a.rounds):
            seen = {}
            for jobs in (1, 2) if k % 2 == 0 else (2, 1):
                out = Path(tmp) / f'round{k}-jobs{jobs}'
                walls[jobs].append(launch(out, a, jobs))
                seen[jobs] = choices(out)
                print(f'round {k + 1}/{a.rounds}: --jobs {jobs}: {walls[jobs][-1]:.1f} s',
                      flush=True)
            for name in sorted(set(seen[1]) | set(seen[2])):
                one, two = seen[1].get(name), seen[2].get(name)
                if one != two:
                    same = False
                    print(f'  {name} differs: --jobs 1 {one}; --jobs 2 {two}', flush=True)
            same = same and len(seen[1]) == len(seen[2]) == 2 * a.seeds
    runs = 2 * a.seeds
    speedups = sorted(one / two for one, two in zip(walls[1], walls[2]))
    print(f'\n{runs} runs (elation and no_elation x {a.seeds} seeds, {a.epochs} epochs x '
          f'{a.trials} trials, recording), {os.cpu_count()} CPUs')
    print(f'--jobs 1: {statistics.median(walls[1]):.1f} s   --jobs 2: '
          f'{statistics.median(walls[2]):.1f} s   speed-up {statistics.median(speedups):.2f} '
          f'(rounds {speedups[0]:.2f}-{speedups[-1]:.2f}; target >= 1.7)')
    print(f'every run chose alike with --jobs 1 and 2: {"yes" if same else "NO"}')
    speedup = statistics.median(speedups)
    record('--jobs 2 / --jobs 1 (speed-up)', speedup, '>= 1.7', speedup >= 1.7)
    return 0 if same else 1


if __name__ == '__main__':
    raise SystemExit(main())
