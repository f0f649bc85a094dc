"""The paper's figures in the paper's own form, the claims' statistics, and their sensitivity.

Pure (numpy, matplotlib; no rclpy): everything takes :class:`neony_ros.analysis.runs.Run`
objects already read from bags, so :func:`neony_ros.analysis.report.write_figures` calls it for
every report.

- **Fig. 6/7 after the onset** (``choices_after_onset.png``): the share of each choice per
  epoch from the first mature epoch on, as the paper plots them, one panel per condition.
- **The switch** (:func:`overtake_epoch`): the number of epochs after the onset until ``walk``
  is chosen more often than ``none`` in an epoch and in the two that follow (three in a row,
  so a single lucky epoch does not count; the paper: about 13 epochs); per condition its
  mean and 95 % t-interval over the seeds that switched, and how many did.
- **Fig. 2 as the paper draws it** (``fig2_paper.png``): x time 1, 2, 3; y % of
  presentations with a reach to the 60 cm ball; one line per group with 95 % intervals; a
  second panel with the far distances (47, 60, 70 cm) pooled.
- **The infant claims** (:func:`infant_claims`): at time 1 the 12-month-old groups' reach rate
  at 60 cm against the 9-month-olds'; at times 2-3 the walkers' (with and without help) against
  the non-walkers' (the ratio of their means).
- **Sensitivity** (``sensitivity_robot.png``, ``sensitivity_infant.png``): over a
  ``neony_launch --sweep`` grid of one or two parameters, a heat map per condition of the
  after-onset walk share (robot), and of the walker / non-walker ratio at times 2-3 (infant),
  each cell annotated with its value and seeds.
"""

import math
from typing import Dict, List, Optional, Sequence

import numpy as np

from neony_ros.analysis.plots import COLOURS, percent_axis, percent_band, pyplot, seeds_said
from neony_ros.analysis.runs import after_onset_shares, decided_elated, infant_reach_rates
from neony_ros.analysis.stats import mean_band, mean_ci, SHARE
from neony_ros.analysis.verdict import (
    NONE_AT_LEAST,
    PAPER_SWITCH_EPOCHS,
    RATIO_12_TO_9_AT_LEAST,
    RATIO_WALKERS_AT_LEAST,
    WALK_AT_LEAST,
)
from neony_ros.config.files import given
from neony_ros.names import OPTIONS, OUTCOME_SUCCESS

FIG2_CM = 60
FAR_CM = (47, 60, 70)
WALKERS = ('walker_with_help', 'walker_without_help')
TWELVE_MONTHS = ('non_walker', *WALKERS)
# Epochs in a row with walk chosen more than none that make the switch.
SWITCH_RUN = 3


def after_onset(run) -> np.ndarray:
    """[epochs after onset, 3] choice shares of a robot run (reach, walk, none)."""
    return run.data.choice_shares(run.epochs)[run.onset_epoch:]


def overtake_epoch(run) -> Optional[int]:
    """Epochs after the onset until walk leads none for :data:`SWITCH_RUN` epochs in a row.

    1 is the first mature epoch. None when it never happens (or the run ends first).
    """
    shares = after_onset(run)
    lead = [bool(row[1] > row[2]) if np.all(np.isfinite(row)) else False for row in shares]
    for k in range(len(lead) - SWITCH_RUN + 1):
        if all(lead[k:k + SWITCH_RUN]):
            return k + 1
    return None


def far_state(run) -> Optional[int]:
    """Return the decision state of the far object: the most common state of the mature trials.

    After the onset the robot protocol shows only the far object. None when the run has no
    mature trial with a recorded state (bags before 2026-12-23 carry no state).
    """
    tags = run.data.trial_epochs()
    states = [run.data.states[k + 1] for k in np.flatnonzero(tags > run.onset_epoch)
              if k + 1 in run.data.states]
    return max(set(states), key=states.count) if states else None


def q_far_walk_history(run) -> np.ndarray:
    """Q(far, walk) after each trial 1..n of a robot run (NaN where not recorded)."""
    far, n = far_state(run), run.data.n_trials
    if far is None:
        return np.full(n, math.nan)
    walk = OPTIONS.index('walk')
    values = []
    for k in range(1, n + 1):
        q = run.data.q_after(k)
        values.append(float(q[far, walk]) if q is not None and q.ndim == 2 and
                      far < q.shape[0] else math.nan)
    return np.array(values)


def elated_share(run, after: bool) -> float:
    """Share of a robot run's trials decided while elated, before or after the onset."""
    tags = run.data.trial_epochs()
    elated = decided_elated(run)[:len(tags)]
    mask = tags > run.onset_epoch if after else tags <= run.onset_epoch
    return float(elated[mask].mean()) if mask.any() else math.nan


def chain_facts(run) -> dict:
    """Return what the chain of one robot run (one seed) did around the onset, from its bag.

    ``elated_before_onset`` / ``elated_after_onset``: shares of trials decided while elated;
    ``walks_after_onset``; ``first_walk_success``: the first mature trial (1 = the onset's
    first) whose walk succeeded, None if none did; ``q_far_walk_at_onset``: Q(far, walk) after
    the last young trial (far = the state of the mature trials); ``elation_rises``: how often
    the elation flag rose (a renewal while elated is not seen); ``switch_epoch``: the
    epochs after the onset until walk leads none (:func:`overtake_epoch`), None if never.
    """
    tags = run.data.trial_epochs()
    mature = np.flatnonzero(tags > run.onset_epoch)
    choices = run.data.choices
    outcomes = run.data.trial_outcomes()
    walks = [k for k in mature if choices[k] == 'walk']
    first = next((k for k in walks if outcomes[k] == OUTCOME_SUCCESS), None)
    q_far_walk = None
    far = far_state(run)
    q = run.data.q_after(int(mature[0])) if len(mature) else None
    if far is not None and q is not None:
        q_far_walk = round(float(q[far, OPTIONS.index('walk')]), 3)
    elated = run.data.elated()
    rises = int(np.sum(np.diff(np.concatenate([[0.0], elated])) > 0))
    return {
        'elated_before_onset': round(elated_share(run, after=False), 4),
        'elated_after_onset': round(elated_share(run, after=True), 4),
        'walks_after_onset': len(walks),
        'first_walk_success': None if first is None else int(first - mature[0] + 1),
        'q_far_walk_at_onset': q_far_walk,
        'elation_rises': rises,
        'switch_epoch': overtake_epoch(run),
    }


# What a claim's parameter set leaves out: what identifies a run, not how the model behaves.
_RUN_IDENTITY = {'seed', 'condition', 'group', 'protocol', 'output', 'exit_when_done',
                 'place_subscribers', 'trial_subscribers', 'use_sim_time', 'elation_mode',
                 'mature', 'interest'}


def parameter_set(runs) -> dict:
    """Return the model parameters where the pool's first run differs from the code defaults.

    ``{'node.param': value}`` from the run's effective params file ({} = every default);
    seeds, the condition and what the experimenter sets per trial are not parameters of it.
    Every ``neony_launch --set`` the run was given (its summary.json's spec) is there too,
    even one equal to the default.
    """
    from neony_ros.config.registry import node_parameters
    if not runs:
        return {}
    given_set = ((runs[0].extra.get('spec') or {}).get('overrides') or {})
    changed = {f'{node}.{name}': value for node, values in given_set.items()
               for name, value in values.items()}
    if not runs[0].params:
        return changed
    for node, table in node_parameters().items():
        values = given(runs[0].params, node)
        for name, (default, _spec) in table.items():
            if name in _RUN_IDENTITY or name not in values:
                continue
            value = values[name]
            same = value == default or (isinstance(default, (list, tuple)) and
                                        list(value) == list(default))
            if not same:
                changed[f'{node}.{name}'] = value
    return changed


def _seeds(runs) -> list:
    return sorted(r.seed for r in runs if r.seed is not None)


def robot_claims(runs) -> dict:
    """Return a condition's after-onset walk and none shares per seed and its switch epoch."""
    shares = [after_onset_shares(r) for r in runs]
    switch = [overtake_epoch(r) for r in runs]
    return {
        'condition': runs[0].condition_group, 'grid': runs[0].grid_label,
        'seeds': len(runs), 'seed_list': _seeds(runs), 'epochs': runs[0].epochs,
        'onset_epoch': runs[0].onset_epoch, 'parameters': parameter_set(runs),
        'walk': mean_ci([s['walk'] for s in shares], SHARE),
        'none': mean_ci([s['none'] for s in shares], SHARE),
        'elated_before_onset': mean_ci([elated_share(r, False) for r in runs], SHARE),
        'elated_after_onset': mean_ci([elated_share(r, True) for r in runs], SHARE),
        'walk_per_seed': [round(s['walk'], 3) for s in shares],
        'none_per_seed': [round(s['none'], 3) for s in shares],
        f'seeds_walk_at_least_{WALK_AT_LEAST}': sum(s['walk'] >= WALK_AT_LEAST for s in shares),
        f'seeds_none_at_least_{NONE_AT_LEAST}': sum(s['none'] >= NONE_AT_LEAST for s in shares),
        'walk_overtakes_none_after_epochs': {
            **mean_ci([float(k) for k in switch if k is not None]),
            'seeds_switched': sum(k is not None for k in switch)},
    }


def _group_name(run) -> str:
    return run.experimenter('group', run.condition)


def infant_values(run, distances_cm: Sequence[int], time: int) -> float:
    """Return a run's share of presentations with a reach at ``distances_cm`` at ``time``."""
    rates = infant_reach_rates(run)
    values = [rates[(d, time)] for d in distances_cm if (d, time) in rates]
    return float(np.mean(values)) if values else math.nan


def infant_claims(pools: Dict[str, list]) -> dict:
    """Fig. 2's two claims from the pools of one grid point (keyed by infant group).

    ``time1``: per group the 60 cm reach rate at time 1 (mean, 95 % interval, seeds);
    ``ratio_12_to_9_time1``: the 12-month-old groups' mean over the 9-month-olds';
    ``later``: per group the 60 cm rate pooled over times 2-3 (each seed's mean of the two);
    ``ratio_walkers_to_non_walkers``: the walkers' mean (both groups) over the non-walkers'.
    """
    def per_seed(runs, times, distances=(FIG2_CM,)):
        return [float(np.nanmean([infant_values(r, distances, t) for t in times]))
                for r in runs]

    time1 = {g: mean_ci(per_seed(runs, (1,)), SHARE) for g, runs in pools.items()}
    later = {g: mean_ci(per_seed(runs, (2, 3)), SHARE) for g, runs in pools.items()}

    def pooled(stats, groups):
        values = [stats[g]['mean'] for g in groups if g in stats and stats[g]['mean'] is not None]
        return float(np.mean(values)) if values else None

    def ratio(a, b):
        if a is None or b is None:
            return None
        return round(a / b, 3) if b > 0 else ('inf' if a > 0 else None)

    return {'time1_60cm': time1, 'times2_3_60cm': later,
            'ratio_12_to_9_time1': ratio(pooled(time1, TWELVE_MONTHS),
                                         pooled(time1, ('nine_month',))),
            'ratio_walkers_to_non_walkers': ratio(pooled(later, WALKERS),
                                                  pooled(later, ('non_walker',)))}


# ------------------------------------------------------------------------------- figures

def plot_after_onset(groups: Dict[str, list], path) -> object:
    """Fig. 6/7 as the paper shows them: choice shares from the first mature epoch on."""
    plt = pyplot()
    fig, axes = plt.subplots(1, len(groups), figsize=(5.2 * len(groups), 3.8), squeeze=False,
                             sharey=True)
    for ax, (name, runs) in zip(axes[0], groups.items()):
        n = min(len(after_onset(r)) for r in runs)
        mean, lo, hi, _ = mean_band([after_onset(r)[:n] for r in runs])
        x = np.arange(1, n + 1)
        for j, option in enumerate(OPTIONS):
            ax.plot(x, 100 * mean[:, j], color=COLOURS[option], label=option)
            ax.fill_between(x, *percent_band(lo[:, j], hi[:, j]), color=COLOURS[option], alpha=0.2,
                            linewidth=0)
        switch = robot_claims(runs)['walk_overtakes_none_after_epochs']
        if switch['mean'] is not None:
            ax.axvline(switch['mean'], color='k', linestyle=':', linewidth=1)
            ax.text(switch['mean'] + 0.5, 101, f"walk > none after {switch['mean']:.1f} "
                    f"epochs ({switch['seeds_switched']}/{len(runs)})", fontsize=7)
        if runs[0].condition_group == 'elation' and PAPER_SWITCH_EPOCHS <= n:
            ax.axvline(PAPER_SWITCH_EPOCHS, color='grey', linestyle='-.', linewidth=1)
            ax.text(PAPER_SWITCH_EPOCHS + 0.5, 93, f'the paper: about {PAPER_SWITCH_EPOCHS}',
                    fontsize=7, color='grey')
        ax.set_title(f'{name} ({seeds_said(len(runs))}, 95% band)', fontsize=9)
        ax.set_xlabel('epochs after the walking onset')
        percent_axis(ax, '% of trials' if ax is axes[0][0] else '')
        ax.set_xlim(1, max(n, 2))
        ax.legend(loc='center right', fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


# Two groups with the same rates (the two walker groups are one model) stay told apart.
_LINESTYLES, _MARKERS = ('-', '--', ':', '-.'), ('o', 's', '^', 'D')
GROUP_COLOURS = {'non_walker': '#1f3a93', 'walker_with_help': '#5dade2',
                 'walker_without_help': '#f1c40f', 'nine_month': '#c0392b'}


def plot_fig2_paper(pools: Dict[str, list], path) -> object:
    """Fig. 2: % reaches to the 60 cm ball at time 1-3, one line per group; far pooled beside."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, distances, title in ((axes[0], (FIG2_CM,), f"{FIG2_CM} cm (the paper's Fig. 2)"),
                                 (axes[1], FAR_CM, 'far distances pooled (47, 60, 70 cm)')):
        for k, (group, runs) in enumerate(pools.items()):
            times = sorted({t for r in runs for (_, t) in _rates(r)})
            stats = [mean_ci([infant_values(r, distances, t) for r in runs], SHARE)
                     for t in times]
            mean = np.array([100 * (s['mean'] if s['mean'] is not None else math.nan)
                             for s in stats])
            lo = np.array([100 * (s['ci95'][0] if s['mean'] is not None else math.nan)
                           for s in stats])
            hi = np.array([100 * (s['ci95'][1] if s['mean'] is not None else math.nan)
                           for s in stats])
            x = np.array(times, dtype=float) + (k - 1.5) * 0.04  # bars side by side
            ax.errorbar(x, mean, yerr=[mean - np.clip(lo, 0, 100), np.clip(hi, 0, 100) - mean],
                        marker=_MARKERS[k % len(_MARKERS)], capsize=3,
                        linestyle=_LINESTYLES[k % len(_LINESTYLES)], zorder=2 + k,
                        linewidth=max(1.0, 3.0 - 0.6 * k), markersize=max(4, 9 - k),
                        color=GROUP_COLOURS.get(group),
                        label=f'{group} ({seeds_said(len(runs))})')
        ax.set_xticks([1, 2, 3])
        ax.set_xlabel('time (presentation of the distance)')
        ax.set_title(title, fontsize=10)
        percent_axis(ax, '% of presentations with a reach (95% interval)' if ax is axes[0]
                     else '')
    axes[1].legend(fontsize=8, loc='upper right')
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _rates(run) -> dict:
    return infant_reach_rates(run)


def _grid_axes(points: List[dict]):
    """Rows and columns of a sweep grid: the last swept parameter across, the rest down."""
    keys = list(points[0])
    col_key = keys[-1]
    cols = list(dict.fromkeys(p[col_key] for p in points))
    if all(isinstance(c, (int, float)) for c in cols):
        cols.sort()  # a numeric axis reads in order, whatever order the runs came in
    order = sorted(range(len(points)), key=lambda i: [points[i][k] for k in keys[:-1]])
    row_label = [','.join(f'{k.split(".")[-1]}={p[k]}' for k in keys[:-1]) for p in points]
    rows = list(dict.fromkeys(row_label[i] for i in order))
    return col_key, cols, rows, row_label


def plot_heatmaps(panels: Dict[str, Dict[tuple, tuple]], col_key: str, cols, rows, title: str,
                  path, vmax: float = 1.0) -> object:
    """One heat map per panel; a cell is ``(value, label)`` at ``(row, col)``."""
    plt = pyplot()
    fig, axes = plt.subplots(1, len(panels), figsize=(1.6 + 1.5 * len(cols) * len(panels),
                                                      1.2 + 0.8 * len(rows)), squeeze=False)
    for ax, (name, cells) in zip(axes[0], panels.items()):
        grid = np.full((len(rows), len(cols)), math.nan)
        for (r, c), (value, label) in cells.items():
            grid[rows.index(r), cols.index(c)] = value if value is not None else math.nan
            ax.text(cols.index(c), rows.index(r), label, ha='center', va='center', fontsize=7)
        image = ax.imshow(np.clip(grid, 0, vmax), vmin=0, vmax=vmax, cmap='viridis_r',
                          aspect='auto', alpha=0.75)
        ax.set_xticks(range(len(cols)))
        ax.set_xticklabels([str(c) for c in cols])
        ax.set_xlabel(col_key)
        ax.set_yticks(range(len(rows)))
        ax.set_yticklabels(rows if any(rows) else [''], fontsize=8)
        ax.set_title(name, fontsize=9)
        fig.colorbar(image, ax=ax, fraction=0.05)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def sensitivity_robot(groups: Dict[str, list], path) -> Optional[object]:
    """Heat maps of the after-onset walk share per condition over a sweep's grid."""
    pools = [runs for runs in groups.values() if runs[0].grid]
    if len({runs[0].grid_label for runs in pools}) < 2:
        return None
    col_key, cols, rows, _ = _grid_axes([runs[0].grid for runs in pools])
    panels: Dict[str, Dict[tuple, tuple]] = {}
    for runs in pools:
        point = runs[0].grid
        _, _, _, row_label = _grid_axes([point])
        claims = robot_claims(runs)
        walk = claims['walk']
        label = (f"{walk['mean']:.2f}\n{claims[f'seeds_walk_at_least_{WALK_AT_LEAST}']}/"
                 f"{len(runs)} >={WALK_AT_LEAST:g}" if runs[0].condition != 'no_elation' else
                 f"{walk['mean']:.2f}\n{claims[f'seeds_none_at_least_{NONE_AT_LEAST}']}/"
                 f"{len(runs)} none>={NONE_AT_LEAST:g}")
        panels.setdefault(runs[0].condition_group, {})[(row_label[0], point[col_key])] = (
            walk['mean'], label)
    return plot_heatmaps(panels, col_key, cols, rows, 'after-onset walk share (mean over seeds); '
                         'seeds meeting the claim', path)


def sensitivity_infant(groups: Dict[str, list], path) -> Optional[object]:
    """Heat maps over a sweep's grid of Fig. 2's two ratios.

    Time 1: 12- to 9-month-olds; times 2-3: walkers to non-walkers (both at 60 cm).
    """
    by_point: Dict[str, Dict[str, list]] = {}
    points: Dict[str, dict] = {}
    for runs in groups.values():
        if runs[0].grid:
            by_point.setdefault(runs[0].grid_label, {})[_group_name(runs[0])] = runs
            points[runs[0].grid_label] = runs[0].grid
    if len(by_point) < 2:
        return None
    col_key, cols, rows, _ = _grid_axes(list(points.values()))
    panels: Dict[str, Dict[tuple, tuple]] = {'walkers / non-walkers, 60 cm, times 2-3': {},
                                             '12- / 9-month-olds, 60 cm, time 1': {}}
    for label, pools in by_point.items():
        point = points[label]
        _, _, _, row_label = _grid_axes([point])
        claims = infant_claims(pools)
        seeds = min(len(v) for v in pools.values())
        for name, key in zip(panels, ('ratio_walkers_to_non_walkers', 'ratio_12_to_9_time1')):
            value = claims[key]
            text = 'n/a' if value is None else ('inf' if value == 'inf' else f'{value:.2f}')
            shown = None if value is None else (4.0 if value == 'inf' else min(value, 4.0))
            panels[name][(row_label[0], point[col_key])] = (shown, f'{text}\n{seeds} seeds')
    return plot_heatmaps(panels, col_key, cols, rows, 'Fig. 2 ratios (held when walkers reach '
                         f'>= {RATIO_WALKERS_AT_LEAST:g}x as often as non-walkers, 12-month-olds '
                         f'>= {RATIO_12_TO_9_AT_LEAST:g}x as often as 9-month-olds); colour '
                         'capped at 4', path, vmax=4.0)


def write_paper_figures(robot: Dict[str, list], infant: Dict[str, list], out) -> list:
    """Write the paper-form figures and sensitivity maps that the runs allow; return paths."""
    from pathlib import Path
    out = Path(out)
    written = []
    plain = {k: v for k, v in robot.items() if not v[0].grid}
    if plain:
        written.append(plot_after_onset(plain, out / 'choices_after_onset.png'))
    plain_infant = {_group_name(v[0]): v for v in infant.values() if not v[0].grid}
    if plain_infant:
        order = [g for g in ('nine_month', *TWELVE_MONTHS) if g in plain_infant]
        written.append(plot_fig2_paper({g: plain_infant[g] for g in order},
                                       out / 'fig2_paper.png'))
    for made in (sensitivity_robot(robot, out / 'sensitivity_robot.png'),
                 sensitivity_infant(infant, out / 'sensitivity_infant.png')):
        if made is not None:
            written.append(made)
    return written


def claims_summary(robot: Dict[str, list], infant: Dict[str, list]) -> dict:
    """Return the claims' statistics for summary.json: per robot pool, per infant point."""
    out = {'robot': {name: robot_claims(runs) for name, runs in robot.items()}, 'infant': {}}
    by_point: Dict[str, Dict[str, list]] = {}
    for runs in infant.values():
        by_point.setdefault(runs[0].grid_label, {})[_group_name(runs[0])] = runs
    for label, pools in by_point.items():
        everyone = [r for runs in pools.values() for r in runs]
        out['infant'][label or 'all'] = {
            'seeds': {g: _seeds(runs) for g, runs in pools.items()},
            'parameters': parameter_set(everyone), **infant_claims(pools)}
    return out
