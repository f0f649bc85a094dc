"""What a large sweep costs: per-run wall time, disk per bag and the report's memory, measured.

``python -m neony_ros.experiments.sweep_cost --out runs/sweep-cost`` runs the robot protocol at
``make run``'s settings (30 epochs of 10 trials, onset after epoch 15), one run at a time
(``--jobs 1``), for each condition and seed given, then prints per run its wall time, the
experiment's own wall time and its bag's size; then ``neony_report``'s peak resident memory
on N run folders (the measured folders repeated to reach N: the report holds every run it
reads, so its memory grows with N whatever the runs are); then, on paper, a sweep of
``--runs`` runs on N machines: runs x mean wall time / (N x jobs per machine).
``--reuse`` measures folders already there instead of running them again.

In ``make bench`` it records two targets of issue 26 in the table
(:mod:`neony_ros.bench.figures`): the largest elation bag <= :data:`BAG_TARGET_MB` MB, and the
report over 1,000 run folders, each a grid point of its own, in <= :data:`REPORT_TARGET_S` s
(when 1000 is among ``--report-n``).
"""

import argparse
import json
from pathlib import Path
import statistics
import subprocess
import sys
import tempfile
import time

from neony_ros.analysis.runs import RUN_RECORD
from neony_ros.bench.figures import record
from neony_ros.launch import DOMAIN_RANGE, executable_path

BAG_TARGET_MB = 10.0     # a 30-epoch elation run's bag, with the default throttle and zstd
REPORT_TARGET_S = 60.0   # neony_report over 1,000 run folders on one core

SETTINGS = ('--protocol', 'robot', '--epochs', '30', '--onset-epoch', '15',
            '--trials-per-epoch', '10', '--jobs', '1', '--no-report')


def folder_size(path: Path) -> int:
    """Bytes of every file under ``path``."""
    return sum(f.stat().st_size for f in path.rglob('*') if f.is_file())


def swept_copies(folders, n: int, where: Path) -> list:
    """``n`` run folders, each its own grid point: the measured runs' bags, linked, not copied.

    The report then has a pool per folder, as a sweep of ``n`` grid points would.
    """
    out = []
    for k in range(n):
        source = folders[k % len(folders)]
        folder = where / f'{source.name}-point{k}'
        folder.mkdir()
        summary = json.loads((source / 'summary.json').read_text())
        summary['grid'] = {'decision.tau_min': 0.5 + k}
        (folder / 'summary.json').write_text(json.dumps(summary))
        (folder / 'params.yaml').write_text((source / 'params.yaml').read_text())
        (folder / 'bag').symlink_to((source / 'bag').resolve())
        if (source / RUN_RECORD).exists():  # what the report reads of the bag
            (folder / RUN_RECORD).write_text((source / RUN_RECORD).read_text())
        out.append(folder)
    return out


def report_run(paths) -> tuple:
    """Return (peak resident memory in MB, wall s) of ``neony_report`` on ``paths``.

    Run under ``/usr/bin/time``-like accounting: a child of its own whose ``ru_maxrss`` is read
    from ``wait4``.
    """
    import os
    with tempfile.TemporaryDirectory() as out:
        t0 = time.monotonic()
        proc = subprocess.Popen([executable_path('neony_report'), *map(str, paths), '--out',
                                 out], stdout=subprocess.DEVNULL)
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        if proc.returncode:
            raise SystemExit(f'sweep_cost: neony_report exited with {proc.returncode}.')
        return usage.ru_maxrss / 1024.0, time.monotonic() - t0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--out', type=Path, default=Path('runs/sweep-cost'))
    parser.add_argument('--condition', action='append', help='default: elation, no_elation')
    parser.add_argument('--seeds', type=int, default=2, help='seeds per condition (default 2)')
    parser.add_argument('--reuse', action='store_true', help='measure the folders in --out')
    parser.add_argument('--runs', type=int, default=1000, help='the sweep on paper (1000)')
    parser.add_argument('--report-n', default='1,16,64',
                        help='run folders the report reads, comma-separated, ascending, at '
                             'least two (default 1,16,64)')
    args = parser.parse_args(argv)
    conditions = args.condition or ['elation', 'no_elation']
    if not args.reuse:
        cmd = [executable_path('neony_launch'), *SETTINGS, '--seeds', str(args.seeds),
               '--out', str(args.out), '--force']
        for c in conditions:
            cmd += ['--condition', c]
        print('sweep_cost: ' + ' '.join(cmd), flush=True)
        t0 = time.monotonic()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        print(f'sweep_cost: {time.monotonic() - t0:.0f} s for the runs', flush=True)
    folders = sorted(p.parent for p in args.out.glob('robot-*/summary.json'))
    if not folders:
        parser.error(f'no run folders in {args.out}.')
    print(f'{"run":<28} {"wall s":>7} {"experiment s":>12} {"trials":>6} {"bag MB":>7}')
    walls, bags = [], []
    for folder in folders:
        s = json.loads((folder / 'summary.json').read_text())
        mb = folder_size(folder / 'bag') / 1e6
        walls.append(s['wall_time_s'])
        bags.append(mb)
        print(f'{folder.name:<28} {s["wall_time_s"]:7.1f} {s["experiment_wall_time_s"]:12.1f} '
              f'{s["trials"]:6d} {mb:7.2f}')
    wall, bag = statistics.mean(walls), statistics.mean(bags)
    print(f'{"mean":<28} {wall:7.1f} {"":>12} {"":>6} {bag:7.2f}')
    elation = [mb for folder, mb in zip(folders, bags) if '-elation-' in folder.name]
    if elation:
        record("a 30-epoch elation run's bag (largest)", max(elation), f'<= {BAG_TARGET_MB:g} MB',
               max(elation) <= BAG_TARGET_MB, 'MB')
    sizes = sorted(int(v) for v in args.report_n.split(','))
    for kind in ('one pool', 'a grid point each'):
        rss, walls_s = [], []
        for n in sizes:
            with tempfile.TemporaryDirectory() as where:
                paths = ([folders[k % len(folders)] for k in range(n)] if kind == 'one pool'
                         else swept_copies(folders, n, Path(where)))
                mb, wall_s = report_run(paths)
            rss.append((n, mb))
            walls_s.append(wall_s)
            print(f'neony_report on {n:4d} run folders ({kind}): peak RSS {mb:6.0f} MB, '
                  f'{wall_s:5.1f} s', flush=True)
            if n == 1000 and kind == 'a grid point each':
                record('neony_report on 1,000 run folders (a grid point each)', wall_s,
                       f'<= {REPORT_TARGET_S:g} s', wall_s <= REPORT_TARGET_S, 's')
        # The slope of the two largest: below MAX_POINTS_SHOWN grid points the side-by-side
        # figures still grow; beyond it only the runs held and the tables do.
        (n0, m0), (n1, m1) = rss[-2], rss[-1]
        slope = (m1 - m0) / (n1 - n0)
        per_run_s = (walls_s[-1] - walls_s[-2]) / (n1 - n0)
        print(f'report ({kind}): {slope:.2f} MB and {per_run_s:.2f} s per further run folder; '
              f'{args.runs} runs: about {m1 + slope * (args.runs - n1):.0f} MB, '
              f'{(walls_s[-1] + per_run_s * (args.runs - n1)) / 60:.0f} min')
    print(f'{args.runs} runs: {args.runs * bag / 1e3:.1f} GB of bags; wall time with J runs '
          'at once per machine (a run is ~7 processes: J up to the cores):')
    for machines in (1, 4, 16, 64):
        cells = [f'J={j}: {args.runs * wall / (machines * j) / 3600:6.2f} h' for j in (1, 2, 4)]
        print(f'  N={machines:3d} machines  ' + '  '.join(cells))
    print(f'domain ids: at most {len(DOMAIN_RANGE)} runs at once per host '
          f'({DOMAIN_RANGE.start}-{DOMAIN_RANGE.stop - 1})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
