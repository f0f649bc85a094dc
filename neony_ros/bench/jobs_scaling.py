"""Benchmark: seeds in parallel, ``neony_launch --jobs J`` against ``--jobs 1`` on one run set.

``python -m neony_ros.bench.jobs_scaling [--seeds 2] [--epochs 6] [--rounds 2]`` runs the
same run set (both conditions x seeds, short robot protocol, recording on) through the real
``neony_launch`` command with one run at a time and J at a time (J = 2 and, on a machine with
more cores, its core count: the speed-up curve), alternating, and prints the wall time of
each, its CPU time (the launcher and every process under it), the cores it kept busy, the
speed-up (target >= 1.8 at J = 2, composed) and whether every run chose the same as its twin
of the other form (each run is its own graph in a ROS domain of its own: parallel runs must
not change a result). It does so for both ways of running a run's nodes (``--forms``): a
process per node, and composed (``--compose``: one process per run), and prints what the
composed runs J at a time gain over a process per node one at a time. ``--label`` names the
set in ``make bench``'s table (it runs a short set and one of make run's size).
"""

import argparse
import json
import os
from pathlib import Path
import resource
import statistics
import subprocess
import sys
import tempfile
import time

from neony_ros.bench.figures import record

FORMS = {'processes': [], 'composed': ['--compose']}


TARGET = 1.8  # the speed-up --jobs 2 / --jobs 1 a run set should reach on 2 cores, composed


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def launch(out: Path, a, jobs: int, form: str = 'processes') -> tuple:
    """Run the set once with ``--jobs`` in ``form`` (:data:`FORMS`): (wall s, CPU s)."""
    exe = os.path.join(os.path.dirname(sys.executable), 'neony_launch')
    argv = [exe, '--protocol', 'robot', '--condition', 'elation', '--condition', 'no_elation',
            '--seeds', str(a.seeds), '--epochs', str(a.epochs), '--trials-per-epoch',
            str(a.trials), '--onset-epoch', str(a.onset), '--jobs', str(jobs), '--no-report',
            '--out', str(out), *FORMS[form]]
    cpu0, start = _children_cpu_s(), time.perf_counter()
    proc = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.perf_counter() - start
    cpu = _children_cpu_s() - cpu0  # the launcher and every process it waited for
    if proc.returncode != 0:
        raise SystemExit(f'error: neony_launch --jobs {jobs} ({form}) failed (exit '
                         f'{proc.returncode}):\n'
                         + proc.stdout[-2000:])
    return wall, cpu


_RAW_LOOP = ('from neony_ros.physics.robot import raw_steps_s; raw_steps_s(2000); '
             'print(raw_steps_s({steps}))')


def machine_speedup(jobs: int, steps: int = 100_000) -> float:
    """Return what ``jobs`` raw mj_step loops at once do, in units of one loop alone.

    The sum of their rates over the rate of one alone: ``jobs`` on idle cores. A shared VM's
    cores slow each other (a host's hyper-threads, neighbours): a run set cannot beat this, so
    it is measured beside each round.
    """
    def loops(n):
        procs = [subprocess.Popen([sys.executable, '-c', _RAW_LOOP.format(steps=steps)],
                                  stdout=subprocess.PIPE, text=True) for _ in range(n)]
        return [float(proc.communicate()[0]) for proc in procs]

    alone = loops(1)[0]
    return sum(alone / t for t in loops(jobs))


def choices(out: Path) -> dict:
    """Each run's choice counts per epoch, from its summary.json."""
    return {p.parent.name: [e['choices'] for e in json.loads(p.read_text())['per_epoch']]
            for p in sorted(out.glob('*/summary.json'))}


def main(argv=None) -> int:
    """Alternate --jobs 1 and --jobs J on the same run set; print times and the speed-ups."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--seeds', type=int, default=2, help='seeds per condition (2 conditions)')
    p.add_argument('--epochs', type=int, default=6)
    p.add_argument('--trials', type=int, default=10, help='trials per epoch')
    p.add_argument('--onset', type=int, default=3)
    p.add_argument('--rounds', type=int, default=2)
    p.add_argument('--forms', default=','.join(FORMS),
                   help=f'comma-separated forms to measure, of {", ".join(FORMS)}')
    p.add_argument('--label', default='', help="the set's name in make bench's table")
    a = p.parse_args(argv)
    if min(a.seeds, a.epochs, a.trials, a.rounds) < 1 or not 0 <= a.onset <= a.epochs:
        p.error('--seeds, --epochs, --trials and --rounds must be at least 1, --onset within '
                '0..--epochs.')
    forms = [f for f in a.forms.split(',') if f]
    if not forms or set(forms) - set(FORMS):
        p.error(f"--forms is '{a.forms}'; allowed: a comma-separated list of "
                f"{', '.join(FORMS)}.")
    from neony_ros.ros.env import apply_ros_defaults
    apply_ros_defaults()  # the launcher picks a free domain per run itself
    cores = os.cpu_count() or 1
    levels = sorted({1, 2, cores})
    walls = {(form, jobs): [] for form in forms for jobs in levels}
    cpus = {key: [] for key in walls}
    machine = {jobs: [] for jobs in levels if jobs > 1}
    same = True
    with tempfile.TemporaryDirectory(prefix='neony-jobs-') as tmp:
        for k in range(a.rounds):
            seen = {}
            for jobs in machine:
                machine[jobs].append(machine_speedup(min(jobs, cores)))
                print(f'round {k + 1}/{a.rounds}: the machine: {min(jobs, cores)} raw mj_step '
                      f'loops at once give {machine[jobs][-1]:.2f} loops alone', flush=True)
            order = [(form, jobs) for form in forms for jobs in levels]
            for form, jobs in order if k % 2 == 0 else order[::-1]:
                out = Path(tmp) / f'round{k}-{form}-jobs{jobs}'
                wall, cpu = launch(out, a, jobs, form)
                walls[form, jobs].append(wall)
                cpus[form, jobs].append(cpu)
                seen[form, jobs] = choices(out)
                print(f'round {k + 1}/{a.rounds}: {form}, --jobs {jobs}: {wall:.1f} s, '
                      f'CPU {cpu:.1f} s', flush=True)
            first = seen[order[0]]
            for key, runs in seen.items():
                for name in sorted(set(first) | set(runs)):
                    if first.get(name) != runs.get(name):
                        same = False
                        print(f'  {name} differs: {order[0]} {first.get(name)}; {key} '
                              f'{runs.get(name)}', flush=True)
                same = same and len(runs) == 2 * a.seeds
    print(f'\n{2 * a.seeds} runs (elation and no_elation x {a.seeds} seeds, {a.epochs} epochs x '
          f'{a.trials} trials, recording), {cores} CPUs; median of {a.rounds} rounds')
    label = f', {a.label}' if a.label else ''
    for jobs, values in machine.items():
        print(f'the machine: {min(jobs, cores)} CPU-bound processes at once (raw mj_step) run '
              f'{statistics.median(values):.2f} times one alone (rounds '
              f'{min(values):.2f}-{max(values):.2f}): no run set can beat it')
    for form in forms:
        _print_form(form, levels, walls, cpus, label)
    if 'processes' in forms and 'composed' in forms:
        gain = statistics.median(x / y for x, y in zip(walls['processes', 1],
                                                       walls['composed', 2]))
        print(f'composed --jobs 2 against a process per node, --jobs 1: {gain:.2f} times as '
              'fast')
    print(f'every run chose alike in every form: {"yes" if same else "NO"}')
    return 0 if same else 1


def _print_form(form, levels, walls, cpus, label) -> None:
    """One form's line per --jobs: wall, CPU, busy cores, speed-up; record J = 2's."""
    one = walls[form, 1]
    for jobs in levels:
        wall, cpu = statistics.median(walls[form, jobs]), statistics.median(cpus[form, jobs])
        line = (f'{form:<9} --jobs {jobs}: {wall:6.1f} s, CPU {cpu:6.1f} s, '
                f'{cpu / wall:.2f} cores busy')
        if jobs > 1:
            usable = min(jobs, os.cpu_count() or 1)
            speedups = sorted(x / y for x, y in zip(one, walls[form, jobs]))
            speedup = statistics.median(speedups)
            grown = cpu / statistics.median(cpus[form, 1])
            line += (f'; speed-up {speedup:.2f} (rounds {speedups[0]:.2f}-{speedups[-1]:.2f}'
                     f'{f"; target >= {TARGET:g}" if jobs == 2 else ""}); CPU x{grown:.2f} '
                     f'of --jobs 1, {usable - cpu / wall:.2f} of {usable} cores idle')
            if jobs == 2:
                name = '--jobs 2 / --jobs 1 (speed-up)' + (
                    '' if form == 'processes' else f', {form}') + label
                record(name, speedup, f'>= {TARGET:g}', speedup >= TARGET)
        print(line, flush=True)


if __name__ == '__main__':
    raise SystemExit(main())
