"""The full chain in the graph: whether detected elation (`dynamic`) gives Fig. 6/7's contrast.

The grid and the targets are fixed here, before any run (docs/mechanism.md reports every
point). At the paper's size (100 epochs of 10 trials, onset after 40, switch probability 0.4),
seeds 0..9, every other parameter at its default, each point runs condition ``dynamic`` and,
where its temperature or walking module differs from a point already run, ``no_elation``.
A point **holds** when, with the same parameters in both conditions,

- ``no_elation`` chooses ``none`` in >= 80 % of the after-onset trials in >= 8 of 10 seeds,
- ``dynamic`` walks in >= 60 % of them in >= 8 of 10 seeds, and
- ``dynamic`` is elated in <= 5 % of the pre-onset trials (mean over seeds).

Each point is one ``neony_launch --compose`` run set and one ``neony_report``; the table
printed at the end comes from the reports' ``summary.json``, per point and per seed (walks
after the onset, the first walking success, Q(far, walk) at the onset)::

    python -m neony_ros.experiments.chain_study --out runs/chain          # `make chain`
    python -m neony_ros.experiments.chain_study --out runs/chain --table  # only the table
    python -m neony_ros.experiments.chain_study --grid v1 --out runs/chain-v1  # the first grid
"""

import argparse
import json
from pathlib import Path
import subprocess
import sys
from typing import Dict, List

import numpy as np

from neony_ros.analysis import verdict

#: The first grid of 2026-12-25 (issue 31), fixed before any of its runs (832ddf1): a centre
#: point, one parameter at a time around it, two pairs, and two controls. Its walking skill is
#: the first practised one: execution error 1.5 deg halving hyperbolically over 200 walks, the
#: stepping order learned from nothing (0 of 10 points held; docs/mechanism.md section 4).
_V1_SKILL = {'walking.practice_walks': 200.0, 'walking.practice_exponent': 1.0,
             'walking.stepping_prior': 0.0, 'walking.learning_rate': 0.2}
#: The second grid of 2026-12-25, fixed before any of its runs (7467481): the same centre and
#: changes on the skill with the stepping cycle known before the onset (stepping_prior 20) and
#: an error falling slowly, then fast around 150 walks (practice_exponent 2), walking learning
#: rate 0.2; the practice parameter at 100 and 250 walks, a weaker prior (10). Its centre: 6 of
#: 10 seeds; the two that fail never got a walk right.
_V2_SKILL = {'walking.stepping_prior': 20.0, 'walking.learning_rate': 0.2,
             'walking.practice_walks': 150.0, 'walking.practice_exponent': 2.0}
#: The third grid of 2026-12-25, fixed before any of its runs: v2's on today's defaults, the
#: skill whose early successes survive the first falls (stepping_prior 30, walking learning
#: rate 0.1: in-process every one of 6 seeds gets 2-7 of its first 20 walks right, against
#: 0-6 with v2's), and the prior varied to 15.
_CENTRE = {'decision.tau_gain': 8.0, 'affect.spell_scope': 'per_object',
           'affect.duration_trials': 150}


def _changes(skill: Dict[str, Dict[str, object]], exact: Dict[str, object]) -> Dict[str, dict]:
    """Return a grid's points as changes to its centre, in the order they run.

    ``skill`` holds the grid's own changes of the walking skill, ``exact`` the control of the
    module learned in one jump; the other changes are every grid's.
    """
    return {'centre': {},
            'tau_gain=6': {'decision.tau_gain': 6.0},
            **skill,
            'spell_scope=global': {'affect.spell_scope': 'global'},
            'duration_trials=50': {'affect.duration_trials': 50},
            'tau_gain=6,duration_trials=50': {'decision.tau_gain': 6.0,
                                              'affect.duration_trials': 50},
            'spell_scope=global,duration_trials=50': {'affect.spell_scope': 'global',
                                                      'affect.duration_trials': 50},
            # Controls: the module learned in one jump, and the temperature of before.
            'exact_walking': exact,
            'tau_gain=4': {'decision.tau_gain': 4.0}}


_EXACT = {'walking.execution_noise_deg': 0.0, 'walking.learning_rate': 0.5,
          'walking.stepping_prior': 0.0}
#: Each grid: (centre, {point: change}).
GRIDS: Dict[str, tuple] = {
    'v1': ({**_CENTRE, **_V1_SKILL}, _changes(
        {'practice_walks=100': {'walking.practice_walks': 100.0},
         'practice_walks=400': {'walking.practice_walks': 400.0}},
        {'walking.execution_noise_deg': 0.0, 'walking.learning_rate': 0.5})),
    'v2': ({**_CENTRE, **_V2_SKILL}, _changes(
        {'practice_walks=100': {'walking.practice_walks': 100.0},
         'practice_walks=250': {'walking.practice_walks': 250.0},
         'stepping_prior=10': {'walking.stepping_prior': 10.0}}, _EXACT)),
    'v3': (dict(_CENTRE), _changes(
        {'practice_walks=100': {'walking.practice_walks': 100.0},
         'practice_walks=250': {'walking.practice_walks': 250.0},
         'stepping_prior=15': {'walking.stepping_prior': 15.0}}, _EXACT)),
}
#: The grid `make chain` runs.
GRID = 'v3'


def points(grid: str = GRID) -> Dict[str, Dict[str, object]]:
    """Return the grid's points: each the centre with its changes."""
    centre, variations = GRIDS[grid]
    return {name: {**centre, **change} for name, change in variations.items()}


#: no_elation does not read the detector's parameters: these set which no_elation a point uses.
NO_ELATION_KEYS = ('decision.tau_gain', 'walking.learning_rate', 'walking.practice_walks',
                   'walking.execution_noise_deg', 'walking.practice_exponent',
                   'walking.stepping_prior')
SEEDS = 10
#: The targets are the report's verdict's (:mod:`neony_ros.analysis.verdict`): 8 of 10 seeds.
TARGET_NONE, TARGET_WALK = verdict.NONE_AT_LEAST, verdict.WALK_AT_LEAST
TARGET_SEEDS = round(verdict.SEEDS_AT_LEAST * SEEDS)
TARGET_ELATED_BEFORE = verdict.ELATED_BEFORE_AT_MOST


def no_elation_key(point: Dict[str, object]) -> tuple:
    """Return the parameters of a point that no_elation reads (points sharing them share runs)."""
    return tuple(sorted((k, v) for k, v in point.items() if k in NO_ELATION_KEYS))


def plan(grid: str = GRID) -> List[tuple]:
    """Return (folder, conditions, parameters) per run set, no_elation run once per key."""
    sets, seen = [], {}
    for name, point in points(grid).items():
        key = no_elation_key(point)
        conditions = ['dynamic'] if key in seen else ['dynamic', 'no_elation']
        seen.setdefault(key, name)
        sets.append((name, conditions, point))
    return sets


def no_elation_owners(grid: str = GRID) -> Dict[tuple, str]:
    """Return, per no_elation key, the point whose folder holds those no_elation runs."""
    owners: Dict[tuple, str] = {}
    for name, _, point in plan(grid):
        owners.setdefault(no_elation_key(point), name)
    return owners


def run_point(out: Path, name: str, conditions, point, seeds: int, jobs: int) -> None:
    """Run one grid point's run sets through neony_launch, then its report."""
    bindir = Path(sys.executable).parent
    folder = out / name
    argv = [str(bindir / 'neony_launch'), '--compose', '--protocol', 'robot',
            *[a for c in conditions for a in ('--condition', c)],
            '--seeds', str(seeds), '--epochs', '100', '--onset-epoch', '40',
            '--jobs', str(jobs), '--no-report', '--out', str(folder)]
    for key, value in point.items():
        argv += ['--set', f'{key}={value}']
    print(f'chain_study: point {name}: {" ".join(conditions)}, {seeds} seeds', flush=True)
    subprocess.run(argv, check=True)
    runs = sorted(str(p) for p in folder.glob('robot-*'))
    subprocess.run([str(bindir / 'neony_report'), *runs, '--out', str(folder / 'report')],
                   check=True, stdout=subprocess.DEVNULL)


def _rows(out: Path, name: str, condition: str) -> List[dict]:
    path = out / name / 'report' / 'summary.json'
    if not path.exists():
        return []
    return [r for r in json.loads(path.read_text())['runs'] if r.get('condition') == condition]


def table(out: Path, grid: str = GRID) -> List[dict]:
    """Print the per-point verdicts and per-seed facts; return one verdict dict per point."""
    owner = no_elation_owners(grid)
    verdicts = []
    for name, point in points(grid).items():
        dyn = _rows(out, name, 'dynamic')
        ne = _rows(out, owner[no_elation_key(point)], 'no_elation')
        if not dyn or not ne:
            print(f'{name}: not run')
            continue
        ne_ok = sum((r['after_onset_none'] or 0) >= TARGET_NONE for r in ne)
        dyn_ok = sum((r['after_onset_walk'] or 0) >= TARGET_WALK for r in dyn)
        elated = sum(r['elated_before_onset'] for r in dyn) / len(dyn)
        holds = ne_ok >= TARGET_SEEDS and dyn_ok >= TARGET_SEEDS and elated <= TARGET_ELATED_BEFORE
        verdicts.append({'point': name, 'no_elation_seeds': ne_ok, 'dynamic_seeds': dyn_ok,
                         'elated_before_onset': elated, 'holds': holds, 'seeds': len(dyn)})
        print(f'\n{name}: no_elation none >= {TARGET_NONE} in {ne_ok} of {len(ne)}; dynamic '
              f'walk >= {TARGET_WALK} in {dyn_ok} of {len(dyn)}; dynamic elated before onset '
              f'{elated:.3f}: {"HOLDS" if holds else "fails"}')
        print('  condition   seed  none   walk   walks  first_success  Q(far,walk)@onset  '
              'elated_before  elated_after  switch_epoch')
        for r in sorted(ne, key=lambda r: r['seed']) + sorted(dyn, key=lambda r: r['seed']):
            print(f'  {r["condition"]:<11} {r["seed"]:>4}  {r["after_onset_none"]:.3f}  '
                  f'{r["after_onset_walk"]:.3f}  {r["walks_after_onset"]:>5}  '
                  f'{str(r["first_walk_success"]):>13}  {r["q_far_walk_at_onset"]:>17}  '
                  f'{r["elated_before_onset"]:>13.3f}  {r["elated_after_onset"]:>12.3f}  '
                  f'{str(r.get("switch_epoch")):>12}')
    return verdicts


def _span(values, fmt='{:.2f}') -> str:
    values = [v for v in values if v is not None]
    return '-' if not values else f'{fmt.format(min(values))}-{fmt.format(max(values))}'


def markdown(out: Path, grid: str = GRID) -> str:
    """Return docs/mechanism.md's table of the grid's points (one row per point run)."""
    owner = no_elation_owners(grid)
    lines = ['| point | `no_elation`: none >= 0.8 | `dynamic`: walk >= 0.6 | `dynamic` elated, '
             'before / after the onset | walks after the onset, `no_elation` / `dynamic` | '
             '`dynamic` seeds with a walking success (its mature trial) | switch epoch '
             '(`dynamic`, median and range) | holds |',
             '|---|---|---|---|---|---|---|---|']
    for name, point in points(grid).items():
        dyn = _rows(out, name, 'dynamic')
        ne = _rows(out, owner[no_elation_key(point)], 'no_elation')
        if not dyn or not ne:
            lines.append(f'| `{name}` | not run | | | | | | |')
            continue
        ne_ok = sum((r['after_onset_none'] or 0) >= TARGET_NONE for r in ne)
        dyn_ok = sum((r['after_onset_walk'] or 0) >= TARGET_WALK for r in dyn)
        firsts = [r['first_walk_success'] for r in dyn if r['first_walk_success'] is not None]
        switches = [r.get('switch_epoch') for r in dyn if r.get('switch_epoch') is not None]
        before = sum(r['elated_before_onset'] for r in dyn) / len(dyn)
        after = sum(r['elated_after_onset'] for r in dyn) / len(dyn)
        holds = (ne_ok >= TARGET_SEEDS and dyn_ok >= TARGET_SEEDS
                 and before <= TARGET_ELATED_BEFORE)
        switch = (f'{float(np.median(switches)):g} ({_span(switches, "{:g}")}), '
                  f'{len(switches)} seeds' if switches else '-')
        lines.append(
            f'| `{name}` | {ne_ok} of {len(ne)} ({_span([r["after_onset_none"] for r in ne])}) '
            f'| {dyn_ok} of {len(dyn)} ({_span([r["after_onset_walk"] for r in dyn])}) '
            f'| {before:.3f} / {after:.3f} '
            f'| {_span([r["walks_after_onset"] for r in ne], "{:g}")} / '
            f'{_span([r["walks_after_onset"] for r in dyn], "{:g}")} '
            f'| {len(firsts)} of {len(dyn)} ({_span(firsts, "{:g}")}) | {switch} '
            f'| {"**yes**" if holds else "no"} |')
    return '\n'.join(lines)


def plot(out: Path, path: Path, grid: str = GRID) -> Path:
    """Draw every seed of every point against the two targets: ``path`` (a PNG)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    owner = no_elation_owners(grid)
    grid_points = points(grid)
    names = [n for n in grid_points if _rows(out, n, 'dynamic')]
    fig, ax = plt.subplots(figsize=(max(9.0, 1.2 * len(names)), 4.6))
    for i, name in enumerate(names):
        ne = [r['after_onset_none'] for r in _rows(out, owner[no_elation_key(grid_points[name])],
                                                     'no_elation')]
        dyn = [r['after_onset_walk'] for r in _rows(out, name, 'dynamic')]
        jitter = (np.arange(len(ne)) - len(ne) / 2) * 0.015
        ax.scatter(i - 0.15 + jitter, ne, s=14, color='tab:blue',
                   label='no_elation: none' if i == 0 else None)
        jitter = (np.arange(len(dyn)) - len(dyn) / 2) * 0.015
        ax.scatter(i + 0.15 + jitter, dyn, s=14, color='tab:orange',
                   label='dynamic: walk' if i == 0 else None)
    ax.axhline(TARGET_NONE, color='tab:blue', linestyle='--', linewidth=0.8)
    ax.axhline(TARGET_WALK, color='tab:orange', linestyle='--', linewidth=0.8)
    ax.set_xlim(-0.5, len(names) - 0.5)
    ax.set_xticks(range(len(names)))
    ax.set_xticklabels([n.replace(',', ',\n') for n in names], fontsize=8, rotation=25,
                       ha='right')
    ax.set_ylabel('share of the after-onset trials')
    ax.set_ylim(-0.03, 1.03)
    ax.set_title(f"The chain at the paper's size, grid {grid}, one dot per seed (dashed: the "
                 "targets)",
                 fontsize=10)
    ax.legend(fontsize=8, loc='center right')
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    """Run the grid (or only print its table) and print the verdicts."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--out', type=Path, required=True, help='folder of the run sets')
    parser.add_argument('--seeds', type=int, default=SEEDS)
    parser.add_argument('--jobs', type=int, default=2)
    parser.add_argument('--grid', choices=list(GRIDS), default=GRID,
                        help=f'which fixed grid (default {GRID}; v1 is the first mapping)')
    parser.add_argument('--points', nargs='*', default=None,
                        help='run only these points (default: every one not run yet)')
    parser.add_argument('--table', action='store_true', help='print the table, run nothing')
    parser.add_argument('--markdown', action='store_true',
                        help="with --table: also print docs/mechanism.md's table of the points")
    args = parser.parse_args(argv)
    unknown = sorted(set(args.points or ()) - set(points(args.grid)))
    if unknown:
        parser.exit(2, f'chain_study: no point {", ".join(unknown)} in grid {args.grid}; its '
                    f'points are {", ".join(points(args.grid))}.\n')
    if not args.table:
        for name, conditions, point in plan(args.grid):
            if args.points is not None and name not in args.points:
                continue
            if (args.out / name / 'report' / 'summary.json').exists():
                continue
            run_point(args.out, name, conditions, point, args.seeds, args.jobs)
    verdicts = table(args.out, args.grid)
    if args.markdown:
        print('\n' + markdown(args.out, args.grid))
    if verdicts:
        print(f'chain_study: wrote {plot(args.out, args.out / "chain.png", args.grid)}')
    held = [v['point'] for v in verdicts if v['holds']]
    print(f'\nchain_study: {len(held)} of {len(verdicts)} points hold'
          f'{": " + ", ".join(held) if held else ""}.')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
