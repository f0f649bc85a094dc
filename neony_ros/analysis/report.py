"""neony_report: the paper's figures from the bags of experiment runs.

``neony_report RUN_OR_BAG... --out DIR`` reads each run's bag with the project's reader
(:class:`neony_ros.bag.BagReader`), rebuilds the trials from the recorded topics and writes:

- ``choices_<condition>.png``: the share of each choice per epoch for one condition, mean over
  seeds with 95 % bands, walking onset marked (no_elation is the paper's Fig. 6, elation its
  Fig. 7), and ``conditions.png`` with every condition side by side;
- ``affect.png``: frustration and the share of elated seeds over trials, and the share of
  each epoch's trials decided while elated;
- ``walking_success.png``: per epoch, the share of ``walk`` trials that succeeded (the walk
  reached its goal and the reach after it touched the ball);
- ``q_values.png``: the decision Q-values at the end of the runs, per visited state (in cm);
- ``q_far_walk.png``: Q(far, walk) after each trial, per condition (mean, 95 % band);
- ``fig2_infant.png``: the infant protocol's reach rates per distance and time (Fig. 2);
- the paper's own forms and the claims' statistics (:mod:`neony_ros.analysis.paper`):
  ``choices_after_onset.png`` (Fig. 6/7 after the onset, with the switch epoch),
  ``fig2_paper.png`` (Fig. 2: time 1-3 at 60 cm, one line per group), and over a sweep's grid
  ``sensitivity_robot.png`` / ``sensitivity_infant.png``; ``claims`` in ``summary.json``;
- ``summary.csv`` (one row per run) and ``summary.json`` (runs, per-condition figures, the
  claims and the verdict: :mod:`neony_ros.analysis.verdict`);
- ``parameters.csv``: per run, the value each node parameter ran with (file or default);
- ``index.html`` (:mod:`neony_ros.analysis.page`): one self-contained page of it all, printed
  last: titled by what ran, opening with the verdict (each of the paper's claims, the paper's
  value, ours with its interval and seeds, held or not), then the claims with their 95 %
  intervals, every figure with its caption, each pool's parameter set, the runs tables.

Every run is read and checked before ``--out`` is created: a bag that cannot be read, or one
without an experiment (no ``/experiment/protocol`` and no ``/experiment/trial`` message, as a
quick look records), refuses the whole report in one sentence (exit 2) and leaves no folder.

The figure logic is pure (numpy, matplotlib; no rclpy): :class:`RunData` and :class:`Run` (in
:mod:`neony_ros.analysis.runs`) take messages as ``(topic, msg, t_ns)`` from a bag or a live
subscription alike, and the plots take RunData.
"""

import argparse
import csv
import json
import math
from pathlib import Path
import shlex
import shutil
import sys
from typing import Dict, List, Optional, Sequence

import numpy as np

from neony_ros.analysis.page import write_page
from neony_ros.analysis.paper import (
    chain_facts,
    claims_summary,
    far_state,
    q_far_walk_history,
    write_paper_figures,
)
from neony_ros.analysis.plots import (
    COLOURS,
    percent_axis,
    percent_band,
    pool_style,
    pyplot,
    seeds_said,
)
from neony_ros.analysis.runs import (
    after_onset_shares,
    elated_in_test,
    elated_per_epoch,
    group_runs,
    infant_reach_rates,
    read_run,
    Run,
    run_summary,
)
from neony_ros.analysis.stats import mean_band, mean_ci, nanmean, rounded
from neony_ros.analysis.verdict import verdict_rows
from neony_ros.config.registry import node_parameters
from neony_ros.names import CONDITIONS, OPTIONS
from neony_ros.params import CommandLine, UsageError

# ------------------------------------------------------------------------------- statistics


# ------------------------------------------------------------------------------- runs


# ------------------------------------------------------------------------------- figures


# A figure with a panel per pool stays readable (and within what Agg draws) up to this many
# grid points of a sweep.
MAX_POINTS_SHOWN = 12
#: A pool's own choices_*.png is drawn for at most this many pools (each costs ~0.3 s); every
#: pool has its rows in summary.csv and summary.json.
MAX_POOL_FIGURES = 48


def _choices_axes(ax, runs: List[Run], title: str) -> None:
    epochs = max(r.epochs for r in runs)
    mean, lo, hi, _ = mean_band([r.data.choice_shares(epochs) for r in runs])
    x = np.arange(1, epochs + 1)
    for j, option in enumerate(OPTIONS):
        ax.plot(x, 100 * mean[:, j], color=COLOURS[option], label=option)
        ax.fill_between(x, *percent_band(lo[:, j], hi[:, j]), color=COLOURS[option], alpha=0.2,
                        linewidth=0)
    onset = runs[0].onset_epoch
    if onset < epochs:
        ax.axvline(onset + 0.5, color='k', linestyle='--', linewidth=1)
        ax.text(onset + 1, 101, 'walking onset', fontsize=8, va='bottom')
    percent_axis(ax, '% of trials')
    ax.set_xlim(1, max(epochs, 2))
    ax.set_xlabel('epoch')
    ax.set_title(f'{title} ({seeds_said(len(runs))}, 95% band)')
    ax.legend(loc='center right', fontsize=8)


def plot_choices(runs: List[Run], title: str, path: Path) -> Path:
    """Fig. 6/7: % of each choice per epoch, mean over seeds with 95 % bands, onset marked."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    _choices_axes(ax, runs, title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_conditions(groups: Dict[str, List[Run]], path: Path) -> Path:
    """Every condition's choice figure side by side, same axes (a sweep: one row per point)."""
    if any(runs[0].grid for runs in groups.values()):
        return plot_conditions_grid(groups, path)
    plt = pyplot()
    fig, axes = plt.subplots(1, len(groups), figsize=(5.5 * len(groups), 4), squeeze=False)
    for ax, (name, runs) in zip(axes[0], groups.items()):
        _choices_axes(ax, runs, name)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_conditions_grid(groups: Dict[str, List[Run]], path: Path) -> Path:
    """Plot a sweep's choice figures: one row per grid point, one column per condition."""
    plt = pyplot()
    rows = list(dict.fromkeys(runs[0].grid_label for runs in groups.values()))
    cols = list(dict.fromkeys(runs[0].condition_group for runs in groups.values()))
    fig, axes = plt.subplots(len(rows), len(cols), figsize=(5.5 * len(cols), 3.6 * len(rows)),
                             squeeze=False)
    for ax in axes.flat:
        ax.set_visible(False)
    for runs in groups.values():
        ax = axes[rows.index(runs[0].grid_label)][cols.index(runs[0].condition_group)]
        ax.set_visible(True)
        _choices_axes(ax, runs, f'{runs[0].condition_group}\n{runs[0].grid_label}')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_affect(groups: Dict[str, List[Run]], path: Path) -> Path:
    """Frustration (mean, 95 % band), the share of elated seeds over trials, elation per epoch.

    Each pool has its own colour, line style and marker (:func:`pool_style`): two pools with
    the same values, as no_elation and dynamic before any elation, both stay visible. The
    bands are clipped to what the quantity can be: frustration >= 0, shares 0-100 %.
    """
    plt = pyplot()
    fig = plt.figure(figsize=(8, 8))
    top = fig.add_subplot(3, 1, 1)
    bottom = fig.add_subplot(3, 1, 2, sharex=top)
    epochs_ax = fig.add_subplot(3, 1, 3)
    for k, (name, runs) in enumerate(groups.items()):
        n = min(r.data.n_trials for r in runs)
        if n == 0:
            continue
        x = np.arange(1, n + 1)
        style = pool_style(k, n)
        mean, lo, hi, _ = mean_band([r.data.frustration()[:n] for r in runs])
        top.plot(x, mean, label=name, **style)
        top.fill_between(x, np.maximum(lo, 0.0), hi, color=style['color'], alpha=0.15,
                         linewidth=0)
        elated, _, _, _ = mean_band([r.data.elated()[:n] for r in runs])
        bottom.plot(x, 100 * elated, label=name, **style)
        epochs = min(r.epochs for r in runs)
        per_epoch, lo, hi, _ = mean_band([elated_per_epoch(r)[:epochs] for r in runs])
        ex = np.arange(1, epochs + 1)
        epochs_ax.plot(ex, 100 * per_epoch, label=name, **pool_style(k, epochs))
        epochs_ax.fill_between(ex, *percent_band(lo, hi), color=style['color'], alpha=0.15,
                               linewidth=0)
        epochs_ax.axvline(runs[0].onset_epoch + 0.5, color='grey', linestyle=':', linewidth=0.8)
    top.set_ylabel('frustration (>= 0)')
    top.set_ylim(bottom=0)
    top.legend(fontsize=8)
    percent_axis(bottom, '% of seeds elated')
    bottom.set_xlabel('trial')
    percent_axis(epochs_ax, '% of trials decided elated')
    epochs_ax.set_xlabel('epoch (dotted: walking onset)')
    epochs_ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_walking_success(groups: Dict[str, List[Run]], path: Path) -> Path:
    """Per epoch, the share of walk trials that succeeded; mean over seeds that walked."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    onset = None
    for k, (name, runs) in enumerate(groups.items()):
        epochs = max(r.epochs for r in runs)
        mean, lo, hi, _ = mean_band([r.data.walking_success(epochs) for r in runs])
        x = np.arange(1, epochs + 1)
        style = pool_style(k, epochs)
        ax.plot(x, 100 * mean, label=name, **style)
        ax.fill_between(x, *percent_band(lo, hi), color=style['color'], alpha=0.15, linewidth=0)
        onset = runs[0].onset_epoch
    if onset is not None:
        ax.axvline(onset + 0.5, color='k', linestyle='--', linewidth=1)
    percent_axis(ax, '% of walk trials that succeeded')
    ax.set_xlabel('epoch')
    ax.set_title('walking module success (epochs without a walk are gaps)')
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def state_label(state: int, edges: Sequence[float]) -> str:
    """Say a decision state as the torso-object distances it covers, in cm."""
    cm = [round(100 * e, 1) for e in edges]
    if state == 0:
        return f'< {cm[0]:g} cm'
    if state >= len(cm):
        return f'>= {cm[-1]:g} cm'
    return f'{cm[state - 1]:g}-{cm[state]:g} cm'


def visited_states(runs: Sequence[Run]) -> List[int]:
    """Return the decision states the runs decided in (from /decision/outcome), in order."""
    return sorted({s for r in runs for s in r.data.states.values()})


def plot_q_values(groups: Dict[str, List[Run]], path: Path) -> Path:
    """Plot the decision Q-values at the end: per pool, each visited state's three options.

    The states are labelled by the distances they cover (the runs' decision bin edges); only
    states the runs decided in are drawn (every state when the bags carry none).
    """
    plt = pyplot()
    with_q = {k: [r for r in v if r.data.q_values is not None] for k, v in groups.items()}
    with_q = {k: v for k, v in with_q.items() if v}
    fig, axes = plt.subplots(1, max(len(with_q), 1), figsize=(5 * max(len(with_q), 1), 3.6),
                             squeeze=False)
    for ax, (name, runs) in zip(axes[0], with_q.items()):
        mean, lo, hi, _ = mean_band([r.data.q_values for r in runs])
        edges = runs[0].param('decision', 'distance_bin_edges_m')
        states = [s for s in visited_states(runs) if s < mean.shape[0]]
        shown = states or list(range(mean.shape[0]))
        x = np.arange(len(shown))
        width = 0.8 / mean.shape[1]
        for j in range(mean.shape[1]):
            option = OPTIONS[j] if j < len(OPTIONS) else str(j)
            m, low, high = mean[shown, j], lo[shown, j], hi[shown, j]
            ax.bar(x + (j - 1) * width, m, width, color=COLOURS.get(option),
                   yerr=[m - low, high - m], capsize=2, label=option)
        ax.axhline(0, color='k', linewidth=0.5)
        ax.set_xticks(x)
        ax.set_xticklabels([state_label(s, edges) for s in shown])
        ax.set_xlabel('torso-object distance (decision state)' if states else
                      'torso-object distance (every state: the bags record none visited)')
        ax.set_ylabel('Q at the end')
        ax.set_title(f'{name} ({seeds_said(len(runs))}, 95% interval)')
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_q_far_walk(groups: Dict[str, List[Run]], path: Path) -> Optional[Path]:
    """Q(far, walk) after each trial, per pool: mean over seeds with its 95 % band.

    Far is the decision state of the after-onset trials
    (:func:`neony_ros.analysis.paper.far_state`). None (no file) when no run recorded it.
    """
    curves = {}
    for name, runs in groups.items():
        histories = [q_far_walk_history(r) for r in runs]
        histories = [h for h in histories if len(h) and np.any(np.isfinite(h))]
        if histories:
            n = min(len(h) for h in histories)
            curves[name] = (runs, [h[:n] for h in histories])
    if not curves:
        return None
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4))
    onset, far = None, None
    for k, (name, (runs, histories)) in enumerate(curves.items()):
        mean, lo, hi, _ = mean_band(histories)
        x = np.arange(1, len(mean) + 1)
        style = pool_style(k, len(mean))
        ax.plot(x, mean, label=f'{name} ({seeds_said(len(histories))})', **style)
        ax.fill_between(x, lo, hi, color=style['color'], alpha=0.15, linewidth=0)
        young = int(np.sum(runs[0].data.trial_epochs() <= runs[0].onset_epoch))
        onset = young if onset is None else onset
        state = next(s for s in map(far_state, runs) if s is not None)
        far = far or state_label(state, runs[0].param('decision', 'distance_bin_edges_m'))
    if onset:
        ax.axvline(onset + 0.5, color='k', linestyle='--', linewidth=1)
        ax.text(onset + 1, ax.get_ylim()[1], 'walking onset', fontsize=8, va='top')
    ax.axhline(0, color='k', linewidth=0.5)
    ax.set_xlabel('trial')
    ax.set_ylabel('Q(far, walk)')
    ax.set_title(f'Q of walking in the far state ({far}) after each trial, 95% band')
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_infant(groups: Dict[str, List[Run]], path: Path) -> Path:
    """Fig. 2: % of presentations with a reach per distance, one line per time (1-3)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, len(groups), figsize=(4.2 * len(groups), 3.6), squeeze=False,
                             sharey=True)
    for ax, (name, runs) in zip(axes[0], groups.items()):
        rates = [infant_reach_rates(r) for r in runs]
        distances = sorted({d for rate in rates for d, _ in rate})
        times = sorted({t for rate in rates for _, t in rate})
        for t in times:
            rows = [[rate.get((d, t), math.nan) for d in distances] for rate in rates]
            mean, lo, hi, _ = mean_band(rows)
            low, high = percent_band(lo, hi)
            ax.errorbar(distances, 100 * mean, yerr=[100 * mean - low, high - 100 * mean],
                        marker='o', capsize=3, label=f'time {t}')
        ax.set_title(f'{name} ({seeds_said(len(runs))})')
        ax.set_xlabel('ball distance (cm)')
        percent_axis(ax, '% of presentations with a reach' if ax is axes[0][0] else '')
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


# ------------------------------------------------------------------------------- tables


def summary_rows(runs: Sequence[Run]) -> List[dict]:
    """One row per run: who it was, what it chose before and after onset, the bag's state.

    Runs of a sweep also say their grid point (column ``grid``). A robot row has its
    condition, epochs and the choices around the onset; an infant row has what an infant run
    is: its group, its trials and how many of them were the history before the test (it has
    no condition of the robot protocol, no epochs of ten trials and no onset).
    """
    swept = any(r.grid for r in runs)
    rows = []
    for r in runs:
        robot = r.protocol == 'robot'
        row = {'run': r.data.name or r.source, 'finished': r.finished,
               'protocol': r.protocol, 'group': r.group}
        if robot:
            row['condition'] = r.condition
        row.update({**({'grid': r.grid_label} if swept else {}), 'seed': r.seed})
        if robot:
            row['epochs'] = r.epochs
        row.update({'trials': r.data.n_trials, 'bag_complete': r.complete})
        row.update(_robot_columns(r) if robot else {
            'history_trials': int(np.sum(r.data.trial_epochs() == 0)),
            'elated_at_presentations': elated_in_test(r)})
        row.update({'wall_time_s': r.extra.get('wall_time_s'),
                    'real_time_factor': r.extra.get('real_time_factor')})
        rows.append(row)
    return rows


def _robot_columns(r: Run) -> dict:
    """Return a robot row's choices before and after the onset and its chain's facts."""
    epochs = r.epochs
    shares = r.data.choice_shares(epochs)
    before = shares[:min(r.onset_epoch, epochs)]
    after = after_onset_shares(r)
    walk = r.data.walking_success(epochs)[r.onset_epoch:]
    with np.errstate(invalid='ignore'):
        return {
            'before_onset_reach': rounded(nanmean(before[:, 0])) if len(before) else None,
            'before_onset_walk': rounded(nanmean(before[:, 1])) if len(before) else None,
            'before_onset_none': rounded(nanmean(before[:, 2])) if len(before) else None,
            'after_onset_reach': rounded(after.get('reach')),
            'after_onset_walk': rounded(after.get('walk')),
            'after_onset_none': rounded(after.get('none')),
            'after_onset_walk_success': rounded(nanmean(walk)) if len(walk) and
            np.any(~np.isnan(walk)) else None,
            **chain_facts(r),
        }


def parameter_rows(runs: Sequence[Run]) -> List[dict]:
    """One row per run: the value every node parameter of the package ran with.

    A column ``node.param`` per parameter of the registry's nodes (those a run configures), in
    the registry's order: the run's params file's value, else the code default; ``finished``
    says whether the run's summary.json says it finished.
    """
    table = node_parameters()
    rows = []
    for r in runs:
        row = {'run': r.data.name or r.source, 'finished': r.finished}
        for node, specs in table.items():
            for name in specs:
                value = r.param(node, name)
                row[f'{node}.{name}'] = (' '.join(str(v) for v in value)
                                         if isinstance(value, (list, tuple)) else value)
        rows.append(row)
    return rows


def write_parameters(runs: Sequence[Run], path: Path) -> Path:
    """Write :func:`parameter_rows` as a CSV file; return its path."""
    rows = parameter_rows(runs)
    with open(path, 'w', newline='') as stream:
        writer = csv.DictWriter(stream, fieldnames=list(rows[0]) if rows else ['run'])
        writer.writeheader()
        writer.writerows(rows)
    return path


def _json_number(value):
    """JSON for what json cannot write itself: numpy numbers."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f'{type(value).__name__} is not JSON serialisable')


def group_summary(groups: Dict[str, List[Run]]) -> dict:
    """Per pooled condition: after-onset shares (mean and 95 % interval over seeds)."""
    out = {}
    for name, runs in groups.items():
        if runs[0].grid:  # a sweep's pool: which condition, at which grid point
            out[name] = {'condition': runs[0].condition_group, 'grid': runs[0].grid}
        if runs[0].protocol == 'infant':
            rates = [infant_reach_rates(r) for r in runs]
            keys = sorted({k for rate in rates for k in rate})
            out[name] = {**out.get(name, {}), 'seeds': len(runs), 'reach_rate': {
                f'{d}cm time {t}': rounded(nanmean([rate.get((d, t), math.nan)
                                                    for rate in rates]))
                for d, t in keys}}
            continue
        entry = {**out.get(name, {}), 'seeds': len(runs), 'onset_epoch': runs[0].onset_epoch}
        for option in OPTIONS:
            stats = mean_ci([after_onset_shares(r)[option] for r in runs])
            entry[f'after_onset_{option}'] = {'mean': stats['mean'], 'ci95': stats['ci95']}
        out[name] = entry
    return out


# ------------------------------------------------------------------------------- bags


def read_runs(paths: Sequence[Path], log=print) -> List[Run]:
    """Read every run given and check it is one the report can show; write nothing.

    A bag that cannot be read (:class:`neony_ros.bag.BagError`) and a bag without an
    experiment (:attr:`Run.has_experiment` false: no ``/experiment/protocol`` and no
    ``/experiment/trial`` message, as a quick look records) refuse the whole report:
    :class:`neony_ros.params.UsageError`, one sentence naming the path(s). An unfinished bag
    is read as far as it goes, with one line through ``log``.
    """
    from neony_ros.bag import BagError

    runs, without = [], []
    for path in paths:
        try:
            run = read_run(path)
        except BagError as exc:
            said = str(exc)
            raise UsageError(said if str(path) in said else f'{path}: {said}') from None
        if not run.has_experiment:
            without.append(run)
            continue
        if not run.complete:
            log(f'neony_report: {path}: the bag is unfinished (not finalised'
                f'{": " + run.notice if run.notice else ""}); read what it holds.')
        runs.append(run)
    if without:
        raise UsageError(no_experiment_sentence(without))
    from_bags = [r for r in runs if r.from_bag]
    if from_bags and len(runs) > 1:
        log(f'neony_report: {len(from_bags)} of {len(runs)} run(s) read from their bags (no '
            'run.json written from the bag they hold); the rest from their run.json.')
    return runs


def no_experiment_sentence(runs: Sequence[Run]) -> str:
    """Say in one sentence which runs hold no experiment and what to do instead."""
    one = len(runs) == 1
    where = ', '.join(r.source for r in runs)
    holds, bags = ('holds', 'its bag has') if one else ('hold', 'their bags have')
    cut = ' (cut short before any)' if all(not r.complete for r in runs) else ''
    rest = '' if one else ', or leave these out'
    return (f'{where} {holds} no experiment: {bags} no /experiment/protocol or '
            f'/experiment/trial message{cut}, as a quick look (neony_launch --trials N) '
            'records, so there is nothing to report; run an experiment (neony_launch --protocol '
            'robot --condition elation --out DIR, or --protocol infant) and report its run '
            f'folders{rest}.')


def leave_out_unfinished(paths: Sequence[Path], include: bool = False, log=print) -> tuple:
    """Return ``(the runs to read, the lines said)``: those that did not finish left out.

    A run whose summary.json says it did not finish is left out before its bag is read, each
    with one line through ``log`` (the page shows them too); ``include`` keeps them, said in
    one line (every table then marks them, ``finished``). UsageError, one sentence, when no
    run finished.
    """
    said = {path: run_summary(path) for path in paths}
    unfinished = [p for p in paths if said[p].get('finished') is False]
    if not unfinished:
        return list(paths), []
    names = ', '.join(said[p].get('run', Path(p).name) for p in unfinished)
    if include:
        lines = [f'neony_report: {len(unfinished)} unfinished run(s) reported '
                 f'(--include-unfinished), each marked finished=False in every table: {names}.']
    elif len(unfinished) == len(paths):
        one = len(unfinished) == 1
        them = 'it' if one else 'them'
        raise UsageError(f'no finished run to report: {names} did not finish ('
                         f'{"its" if one else "their"} summary.json says so); run {them} '
                         f'again (neony_launch ... --resume) or pass --include-unfinished to '
                         f'report {them}, marked.')
    else:
        lines = [f'neony_report: left out {said[p].get("run", Path(p).name)}: its summary.json '
                 f'says it did not finish ({_how_far(said[p])}); --include-unfinished keeps '
                 'it, marked.' for p in unfinished]
    for line in lines:
        log(line)
    kept = paths if include else [p for p in paths if said[p].get('finished') is not False]
    return list(kept), lines


def _name(run: Run) -> str:
    return run.data.name or run.source


def _how_far(summary: dict) -> str:
    """Say how far an unfinished run went, from its summary.json."""
    if summary.get('ended') is False:
        return 'it has not ended: it still runs, or its launcher was stopped or killed'
    planned = (summary.get('spec') or {}).get('epochs')
    epoch = summary.get('epochs_run')
    if epoch is None:
        return 'how far it went is not recorded'
    if epoch == 0:
        return 'it stopped before its first epoch'
    return f'it stopped during epoch {epoch}' + (f' of {planned}' if planned else '')


def write_report(paths: Sequence[Path], out: Path, log=print,
                 command: Optional[str] = None, include_unfinished: bool = False) -> List[Path]:
    """Read the runs, write the figures, tables and page into ``out``; return the files written.

    Every run is read and checked (:func:`read_runs`) before ``out`` is created, so a refused
    report (UsageError) leaves no folder behind; a folder this call created is removed again
    if writing fails. ``command``: the command line to show on the page (None: not shown).
    A run whose summary.json says it did not finish is left out, in one line each
    (:func:`leave_out_unfinished`; ``include_unfinished`` keeps them, marked).
    """
    paths, notes = leave_out_unfinished(paths, include_unfinished, log)
    runs = read_runs(paths, log=log)
    out = Path(out)
    created = not out.exists()
    try:
        return write_figures(runs, out, log=log, command=command, notes=notes)
    except BaseException:
        if created and out.is_dir():
            shutil.rmtree(out, ignore_errors=True)
        raise


def write_figures(runs: Sequence[Run], out: Path, log=print,
                  command: Optional[str] = None, notes: Sequence[str] = ()) -> List[Path]:
    """Write the figures, tables and page of runs already read (the pure part).

    A sweep of more than :data:`MAX_POINTS_SHOWN` grid points shows the first ones in the
    figures that put every pool side by side (and says so); every pool still gets its own
    ``choices_*.png`` and its rows in the tables. The page, ``index.html``
    (:func:`neony_ros.analysis.page.write_page`, showing ``command`` if given, and ``notes``,
    the lines said while reading the runs), is written last and is the last path returned.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written, notes = [], list(notes)

    def say(line: str) -> None:
        notes.append(line)
        log(line)
    robot = group_runs(r for r in runs if r.protocol == 'robot' and r.data.n_trials)
    order = CONDITIONS  # the paper's order, then the variants
    points = list(dict.fromkeys(r.grid_label for r in runs))  # a sweep's grid points, in order
    robot = dict(sorted(robot.items(), key=lambda kv: (
        points.index(kv[1][0].grid_label), order.index(kv[1][0].condition_group)
        if kv[1][0].condition_group in order else len(order), kv[1][0].condition_group)))
    infant = group_runs(r for r in runs if r.protocol == 'infant' and r.data.n_trials)
    robot_shown, infant_shown = robot, infant
    if len(points) > MAX_POINTS_SHOWN:
        keep = set(points[:MAX_POINTS_SHOWN])
        robot_shown = {k: v for k, v in robot.items() if v[0].grid_label in keep}
        infant_shown = {k: v for k, v in infant.items() if v[0].grid_label in keep}
        say(f'neony_report: {len(points)} grid points: the side-by-side figures show the first '
            f'{MAX_POINTS_SHOWN}; every point has its choices_*.png and its rows in '
            'summary.csv and summary.json.')
    if len(robot) > MAX_POOL_FIGURES:
        say(f'neony_report: {len(robot)} pools: the first {MAX_POOL_FIGURES} have their '
            'choices_*.png; every pool has its rows in summary.csv and summary.json.')
    for name, group in list(robot.items())[:MAX_POOL_FIGURES]:
        slug = name.replace(' ', '_')
        figure = {'no_elation': 'Fig. 6: without elation', 'elation': 'Fig. 7: with elation'}
        written.append(plot_choices(group, figure.get(name, name), out / f'choices_{slug}.png'))
    if robot:
        written.append(plot_conditions(robot_shown, out / 'conditions.png'))
        written.append(plot_affect(robot_shown, out / 'affect.png'))
        written.append(plot_walking_success(robot_shown, out / 'walking_success.png'))
        written.append(plot_q_values(robot_shown, out / 'q_values.png'))
        q_far = plot_q_far_walk(robot_shown, out / 'q_far_walk.png')
        if q_far is not None:
            written.append(q_far)
    if infant:
        written.append(plot_infant(infant_shown, out / 'fig2_infant.png'))
    written.extend(write_paper_figures(robot, infant, out))
    rows = summary_rows(runs)
    with open(out / 'summary.csv', 'w', newline='') as stream:
        # robot and infant rows have columns of their own: every column, in first-seen order
        writer = csv.DictWriter(stream, fieldnames=list(dict.fromkeys(
            k for row in rows for k in row)) or ['run'])
        writer.writeheader()
        writer.writerows(rows)
    written.append(out / 'summary.csv')
    written.append(write_parameters(runs, out / 'parameters.csv'))
    claims = json.loads(json.dumps(claims_summary(robot, infant), default=_json_number))
    verdict = verdict_rows(claims)
    (out / 'summary.json').write_text(json.dumps(
        {'runs': rows, 'groups': group_summary({**robot, **infant}),
         'claims': claims, 'verdict': verdict}, indent=1, default=_json_number) + '\n')
    written.append(out / 'summary.json')
    written.append(write_page(out, written, rows, claims, robot, command=command, notes=notes,
                              unfinished=unfinished_pools(robot, infant), verdict=verdict))
    return written


def unfinished_pools(robot: Dict[str, List[Run]], infant: Dict[str, List[Run]]) -> dict:
    """``{pool of the claims: [unfinished run, ...]}`` of the pools that count unfinished runs.

    The robot pools by name, the infant ones by grid point (``all`` without a sweep), as the
    claims name them.
    """
    marked: Dict[str, List[str]] = {}
    for name, runs in robot.items():
        marked[name] = [_name(r) for r in runs if r.finished is False]
    for runs in infant.values():
        point = runs[0].grid_label or 'all'
        marked[f'infant {point}'] = marked.get(f'infant {point}', []) + [
            _name(r) for r in runs if r.finished is False]
    return {k: v for k, v in marked.items() if v}


def main(argv=None) -> int:
    """Console script ``neony_report``."""
    parser = CommandLine(prog='neony_report', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('runs', nargs='+', type=Path, metavar='RUN_OR_BAG',
                        help='run folders (with bag/) or bag folders')
    parser.add_argument('--out', type=Path, required=True, help='folder for PNGs and tables')
    parser.add_argument('--include-unfinished', action='store_true',
                        help='report the runs whose summary.json says they did not finish too '
                             '(default: left out, one line each), marked in every table')
    args = parser.parse_args(argv)
    missing = [str(p) for p in args.runs if not p.exists()]
    if missing:
        parser.error(f'{", ".join(missing)} does not exist.')
    if args.out.exists() and not args.out.is_dir():
        parser.error(f'--out {args.out} is a file; give a folder for the figures and tables.')
    try:
        written = write_report(args.runs, args.out, command=shlex.join(
            ['neony_report', *(sys.argv[1:] if argv is None else [str(a) for a in argv])]),
            include_unfinished=args.include_unfinished)
    except UsageError as exc:
        print(f'neony_report: {exc}', file=sys.stderr)
        return 2
    except Exception as exc:
        from neony_ros.bag import BagError
        if isinstance(exc, BagError):
            print(f'neony_report: {exc}', file=sys.stderr)
            return 2
        raise
    for path in written:
        print(f'neony_report: wrote {path}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
