"""Benchmark: a run's start-up, from ``neony_launch`` starting it to its first trial.

``python -m neony_ros.bench.startup [--runs 10] [--no-record]`` runs the shortest robot run
(one epoch of one trial, recording on, as ``make run``'s runs) ``--runs`` times through the
launcher's ``run_one``, one after the other, and prints each run's ``startup_s`` (its
summary.json: the busy-domain look, the processes' start-up and DDS discovery, the
experimenter's wait for its services and readers) and whole wall time, then the median
against the target of 2.5 s. It also prints the CPU seconds the node processes used in all
(the start-up is CPU-bound on 2 cores: 7 processes). Each run is made twice, interleaved: with a
process per node and composed (``--compose``: every node in one process, one interpreter's
start-up instead of seven).
"""

import argparse
import json
from pathlib import Path
import statistics
import tempfile
import time

from neony_ros.bench.figures import record

TARGET_S = 2.5


FORMS = ('processes', 'composed')


def one_run(out: Path, k: int, record: bool, compose: bool = False) -> dict:
    """Run the one-trial robot run once; return its start-up, wall time and node CPU."""
    from neony_ros.launch import run_one, RunSpec
    from neony_ros.paths import default_params_file
    spec = RunSpec(protocol='robot', condition='no_elation', seed=k, epochs=1,
                   out=str(out / f'r{k}'), params_file=str(default_params_file()),
                   record=record, experimenter={'trials_per_epoch': 1, 'onset_epoch': 1},
                   compose=compose)
    start = time.perf_counter()
    folder = run_one(spec)
    wall = time.perf_counter() - start
    summary = json.loads((folder / 'summary.json').read_text())
    if summary.get('startup_s') is None:
        raise SystemExit(f'error: {folder}: the run has no startup_s (no trial was heard).')
    return {'startup_s': summary['startup_s'], 'wall_s': wall,
            'cpu_s': sum(summary.get('cpu_s', {}).values())}


def main(argv=None) -> int:
    """Run the short run ``--runs`` times; print each start-up and the median."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--runs', type=int, default=10)
    p.add_argument('--no-record', action='store_true', help='without the recorder')
    a = p.parse_args(argv)
    if a.runs < 1:
        p.error('--runs must be at least 1.')
    from neony_ros.ros.env import apply_ros_defaults
    apply_ros_defaults()  # the launcher picks a free domain per run itself
    rows = {form: [] for form in FORMS}
    with tempfile.TemporaryDirectory(prefix='neony-startup-') as tmp:
        for k in range(a.runs):
            for form in FORMS if k % 2 == 0 else FORMS[::-1]:
                rows[form].append(one_run(Path(tmp) / form, k, not a.no_record,
                                          compose=form == 'composed'))
                r = rows[form][-1]
                print(f'run {k + 1}/{a.runs}, {form}: start-up {r["startup_s"]:.2f} s, whole '
                      f'run {r["wall_s"]:.2f} s, node CPU {r["cpu_s"]:.1f} s', flush=True)
    print(f'\nstart-up before the first trial ({"no recorder" if a.no_record else "recording"},'
          f' {a.runs} runs of each form, interleaved):')
    for form in FORMS:
        startups = sorted(r['startup_s'] for r in rows[form])
        median = statistics.median(startups)
        label = f'start-up before the first trial, median of {a.runs}' + (
            '' if form == 'processes' else f', {form}')
        record(label, median, f'<= {TARGET_S:g} s', median <= TARGET_S, 's')
        print(f'{form:<9} median {median:.2f} s, min {startups[0]:.2f} s, max '
              f'{startups[-1]:.2f} s (target <= {TARGET_S:g} s: '
              f'{"met" if median <= TARGET_S else "not met"}); whole run median '
              f'{statistics.median(r["wall_s"] for r in rows[form]):.2f} s, node CPU per run '
              f'median {statistics.median(r["cpu_s"] for r in rows[form]):.1f} s')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
