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
- ``q_values.png``: the decision Q-values at the end of the runs;
- ``fig2_infant.png``: the infant protocol's reach rates per distance and time (Fig. 2);
- the paper's own forms and the claims' statistics (:mod:`neony_ros.paper_figures`):
  ``choices_after_onset.png`` (Fig. 6/7 after the onset, with the switch epoch),
  ``fig2_paper.png`` (Fig. 2: time 1-3 at 60 cm, one line per group), and over a sweep's grid
  ``sensitivity_robot.png`` / ``sensitivity_infant.png``; ``claims`` in ``summary.json``;
- ``summary.csv`` (one row per run) and ``summary.json`` (runs and per-condition figures).

The figure logic is pure (numpy, matplotlib; no rclpy): :class:`RunData` (in
:mod:`neony_ros.run_data`) takes messages as ``(topic, msg, t_ns)`` from a bag or a live
subscription alike, and the plots take RunData.
"""

import argparse
import csv
import json
import math
from pathlib import Path
import sys
from typing import Dict, Iterable, List, Optional, Sequence
import warnings

import numpy as np

from neony_ros import names

# Importable from here as before (tests and paper_figures read them from the report).
from neony_ros.names import (  # noqa: F401
    DEFAULT_ONSET_EPOCH,
    OPTIONS,
    OUTCOME_FAILURE,
    OUTCOME_NONE,
    OUTCOME_SUCCESS,
)
from neony_ros.run_data import RunData

# The topics a run's trials are rebuilt from (read from a bag, or subscribed to live).
TOPICS = names.RUN_TOPICS

# Two-sided 95 % quantiles of Student's t for 1..30 degrees of freedom (beyond: normal).
_T95 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
        2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
        2.060, 2.056, 2.052, 2.048, 2.045, 2.042)


# ------------------------------------------------------------------------------- statistics

def t95(n: int) -> float:
    """Return the 95 % two-sided Student t quantile for a mean of n values."""
    if n < 2:
        return math.nan
    return _T95[n - 2] if n - 1 <= len(_T95) else 1.96


def _nanmean(values) -> float:
    """Mean ignoring NaN; NaN (quietly) when nothing is left."""
    values = np.asarray(values, dtype=float)
    values = values[~np.isnan(values)]
    return float(values.mean()) if values.size else math.nan


def mean_band(rows: Sequence[np.ndarray]):
    """Mean over runs and its 95 % confidence band (t interval), ignoring NaN entries.

    Returns (mean, low, high, n) arrays; with one run the band is the mean itself.
    """
    stack = np.asarray(rows, dtype=float)
    n = np.sum(~np.isnan(stack), axis=0)
    with warnings.catch_warnings(), np.errstate(invalid='ignore', divide='ignore'):
        warnings.simplefilter('ignore', RuntimeWarning)  # all-NaN columns: no seed had it
        mean = np.nanmean(stack, axis=0) if stack.size else stack
        sd = np.nanstd(stack, axis=0, ddof=1) if stack.shape[0] > 1 else np.zeros_like(mean)
        half = np.vectorize(t95)(np.maximum(n, 1)) * sd / np.sqrt(np.maximum(n, 1))
    half = np.where(n > 1, half, 0.0)
    return mean, mean - half, mean + half, n


# ------------------------------------------------------------------------------- runs

class Run:
    """One run of the report: its data plus what the run folder says (seed, params)."""

    def __init__(self, data: RunData, protocol: str, condition: str, seed, params: dict,
                 complete: bool = True, notice: str = '', source: str = '', extra=None):
        self.data, self.protocol, self.condition, self.seed = data, protocol, condition, seed
        self.params, self.complete, self.notice, self.source = params, complete, notice, source
        self.extra = extra or {}

    def experimenter(self, name: str, default=None):
        """Return a parameter of the run's experimenter (from its effective params file)."""
        return self.params.get('experimenter', {}).get('ros__parameters', {}).get(name, default)

    @property
    def grid(self) -> dict:
        """The run's ``neony_launch --sweep`` grid point, ``{'node.param': value}`` ({}: none)."""
        return dict(self.extra.get('grid') or {})

    @property
    def grid_label(self) -> str:
        """The grid point as the run's folder name has it (``tau_min=0.5,tau_gain=10``)."""
        from neony_ros.sweep import point_label
        return point_label(self.grid) if self.grid else ''

    @property
    def condition_group(self) -> str:
        """The pool without the grid point: condition (or infant group), elation start."""
        if self.protocol == 'infant':
            return f'infant {self.experimenter("group", self.condition)}'
        start = self.experimenter('elation_from_epoch', 0) or 0
        if self.condition == 'elation' and start:
            return f'elation from epoch {start}'
        return self.condition

    @property
    def group(self) -> str:
        """How runs are pooled: condition (or infant group), elation start, grid point."""
        if self.grid:
            return f'{self.condition_group} {self.grid_label}'
        return self.condition_group

    @property
    def onset_epoch(self) -> int:
        """The walking onset epoch of the run."""
        return int(self.experimenter('onset_epoch', DEFAULT_ONSET_EPOCH))

    @property
    def epochs(self) -> int:
        """Epochs the run was meant to have (those it ran, if not said)."""
        return int(self.experimenter('epochs', 0) or self.data.summary()['epochs_run'])


def group_runs(runs: Iterable[Run]) -> Dict[str, List[Run]]:
    """Return the runs pooled by :attr:`Run.group`, in first-seen order."""
    groups: Dict[str, List[Run]] = {}
    for run in runs:
        groups.setdefault(run.group, []).append(run)
    return groups


def after_onset_shares(run: Run) -> Dict[str, float]:
    """Share of each choice over the epochs after onset (the paper's epochs 41-100)."""
    shares = run.data.choice_shares(run.epochs)[run.onset_epoch:]
    mean = mean_band(shares)[0] if len(shares) else np.full(3, math.nan)
    return {o: float(v) for o, v in zip(OPTIONS, mean)}


# ------------------------------------------------------------------------------- figures

def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _pct(lo, hi):
    """Return a band of shares in percent, clipped to 0-100 (a t-interval can leave it)."""
    return np.clip(100 * lo, 0, 100), np.clip(100 * hi, 0, 100)


COLOURS = {'reach': '#1f77b4', 'walk': '#2ca02c', 'none': '#d62728'}
# A figure with a panel per pool stays readable (and within what Agg draws) up to this many
# grid points of a sweep.
MAX_POINTS_SHOWN = 12


def _choices_axes(ax, runs: List[Run], title: str) -> None:
    epochs = max(r.epochs for r in runs)
    mean, lo, hi, _ = mean_band([r.data.choice_shares(epochs) for r in runs])
    x = np.arange(1, epochs + 1)
    for j, option in enumerate(OPTIONS):
        ax.plot(x, 100 * mean[:, j], color=COLOURS[option], label=option)
        ax.fill_between(x, *_pct(lo[:, j], hi[:, j]), color=COLOURS[option], alpha=0.2,
                        linewidth=0)
    onset = runs[0].onset_epoch
    if onset < epochs:
        ax.axvline(onset + 0.5, color='k', linestyle='--', linewidth=1)
        ax.text(onset + 1, 102, 'walking onset', fontsize=8, va='bottom')
    ax.set_ylim(0, 110)
    ax.set_xlim(1, max(epochs, 2))
    ax.set_xlabel('epoch')
    ax.set_ylabel('% of trials')
    ax.set_title(f'{title} ({len(runs)} seed{"s" if len(runs) != 1 else ""}, 95% band)')
    ax.legend(loc='center right', fontsize=8)


def plot_choices(runs: List[Run], title: str, path: Path) -> Path:
    """Fig. 6/7: % of each choice per epoch, mean over seeds with 95 % bands, onset marked."""
    plt = _plt()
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
    plt = _plt()
    fig, axes = plt.subplots(1, len(groups), figsize=(5.5 * len(groups), 4), squeeze=False)
    for ax, (name, runs) in zip(axes[0], groups.items()):
        _choices_axes(ax, runs, name)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_conditions_grid(groups: Dict[str, List[Run]], path: Path) -> Path:
    """Plot a sweep's choice figures: one row per grid point, one column per condition."""
    plt = _plt()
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


def decided_elated(run: Run) -> np.ndarray:
    """Whether each trial was decided (and learned) elated: the state after the trial before."""
    return np.concatenate([[0.0], run.data.elated()])[:run.data.n_trials]


def elated_per_epoch(run: Run) -> np.ndarray:
    """[epochs] share of each epoch's trials decided while elated (NaN: no trial)."""
    tags, elated = run.data.trial_epochs(), decided_elated(run)
    return np.array([float(elated[tags == e].mean()) if np.any(tags == e) else math.nan
                     for e in range(1, run.epochs + 1)])


def plot_affect(groups: Dict[str, List[Run]], path: Path) -> Path:
    """Frustration (mean, 95 % band), the share of elated seeds over trials, elation per epoch."""
    plt = _plt()
    fig = plt.figure(figsize=(8, 8))
    top = fig.add_subplot(3, 1, 1)
    bottom = fig.add_subplot(3, 1, 2, sharex=top)
    epochs_ax = fig.add_subplot(3, 1, 3)
    for name, runs in groups.items():
        n = min(r.data.n_trials for r in runs)
        if n == 0:
            continue
        x = np.arange(1, n + 1)
        mean, lo, hi, _ = mean_band([r.data.frustration()[:n] for r in runs])
        line, = top.plot(x, mean, label=name, linewidth=0.8)
        top.fill_between(x, lo, hi, color=line.get_color(), alpha=0.2, linewidth=0)
        elated, _, _, _ = mean_band([r.data.elated()[:n] for r in runs])
        bottom.plot(x, 100 * elated, color=line.get_color(), label=name, linewidth=0.8)
        epochs = min(r.epochs for r in runs)
        per_epoch, lo, hi, _ = mean_band([elated_per_epoch(r)[:epochs] for r in runs])
        ex = np.arange(1, epochs + 1)
        epochs_ax.plot(ex, 100 * per_epoch, color=line.get_color(), label=name, linewidth=1.0)
        epochs_ax.fill_between(ex, 100 * lo, 100 * hi, color=line.get_color(), alpha=0.15,
                               linewidth=0)
        epochs_ax.axvline(runs[0].onset_epoch + 0.5, color='grey', linestyle=':', linewidth=0.8)
    top.set_ylabel('frustration')
    top.legend(fontsize=8)
    bottom.set_ylabel('% of seeds elated')
    bottom.set_xlabel('trial')
    bottom.set_ylim(-5, 105)
    epochs_ax.set_ylabel('% of trials decided elated')
    epochs_ax.set_xlabel('epoch (dotted: walking onset)')
    epochs_ax.set_ylim(-5, 105)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_walking_success(groups: Dict[str, List[Run]], path: Path) -> Path:
    """Per epoch, the share of walk trials that succeeded; mean over seeds that walked."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    onset = None
    for name, runs in groups.items():
        epochs = max(r.epochs for r in runs)
        mean, lo, hi, _ = mean_band([r.data.walking_success(epochs) for r in runs])
        x = np.arange(1, epochs + 1)
        line, = ax.plot(x, 100 * mean, marker='.', label=name)
        ax.fill_between(x, *_pct(lo, hi), color=line.get_color(), alpha=0.2, linewidth=0)
        onset = runs[0].onset_epoch
    if onset is not None:
        ax.axvline(onset + 0.5, color='k', linestyle='--', linewidth=1)
    ax.set_ylim(-5, 105)
    ax.set_xlabel('epoch')
    ax.set_ylabel('% of walk trials that succeeded')
    ax.set_title('walking module success (epochs without a walk are gaps)')
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_q_values(groups: Dict[str, List[Run]], path: Path) -> Path:
    """Plot the decision Q-values at the end: per condition, each state's three options."""
    plt = _plt()
    with_q = {k: [r for r in v if r.data.q_values is not None] for k, v in groups.items()}
    with_q = {k: v for k, v in with_q.items() if v}
    fig, axes = plt.subplots(1, max(len(with_q), 1), figsize=(5 * max(len(with_q), 1), 3.6),
                             squeeze=False)
    for ax, (name, runs) in zip(axes[0], with_q.items()):
        mean, lo, hi, _ = mean_band([r.data.q_values for r in runs])
        states = np.arange(mean.shape[0])
        width = 0.8 / mean.shape[1]
        for j in range(mean.shape[1]):
            option = OPTIONS[j] if j < len(OPTIONS) else str(j)
            ax.bar(states + (j - 1) * width, mean[:, j], width, color=COLOURS.get(option),
                   yerr=[mean[:, j] - lo[:, j], hi[:, j] - mean[:, j]], capsize=2,
                   label=option)
        ax.axhline(0, color='k', linewidth=0.5)
        ax.set_xticks(states)
        ax.set_xticklabels([f's{i}' for i in states])
        ax.set_xlabel('distance state (near to far)')
        ax.set_ylabel('Q at the end')
        ax.set_title(f'{name} ({len(runs)} seeds)')
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def infant_reach_rates(run: Run) -> Dict[tuple, float]:
    """{(distance cm, time): share of presentations with a reach} of one infant run.

    From the experimenter's ``/experiment/reach_rates`` (percent, distance x time): it knows
    each presentation's nominal distance; a distance not shown at a time is NaN and left out.
    """
    rates = run.data.reach_rates
    if rates is None:
        return {}
    distances = run.data.reach_distances_cm or list(range(rates.shape[0]))
    return {(d, t + 1): float(rates[i, t]) / 100.0 for i, d in enumerate(distances)
            for t in range(rates.shape[1]) if not math.isnan(rates[i, t])}


def plot_infant(groups: Dict[str, List[Run]], path: Path) -> Path:
    """Fig. 2: % of presentations with a reach per distance, one line per time (1-3)."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(groups), figsize=(4.2 * len(groups), 3.6), squeeze=False,
                             sharey=True)
    for ax, (name, runs) in zip(axes[0], groups.items()):
        rates = [infant_reach_rates(r) for r in runs]
        distances = sorted({d for rate in rates for d, _ in rate})
        times = sorted({t for rate in rates for _, t in rate})
        for t in times:
            rows = [[rate.get((d, t), math.nan) for d in distances] for rate in rates]
            mean, lo, hi, _ = mean_band(rows)
            low, high = _pct(lo, hi)
            ax.errorbar(distances, 100 * mean, yerr=[100 * mean - low, high - 100 * mean],
                        marker='o', capsize=3, label=f'time {t}')
        ax.set_title(f'{name} ({len(runs)} seeds)')
        ax.set_xlabel('ball distance (cm)')
        ax.set_ylim(-5, 105)
        ax.legend(fontsize=8)
    axes[0][0].set_ylabel('% of presentations with a reach')
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


# ------------------------------------------------------------------------------- tables

def _elated_in_test(run: Run) -> Optional[float]:
    """Share of an infant run's test presentations (epochs 1..) decided while elated."""
    tags = run.data.trial_epochs()
    test = decided_elated(run)[:len(tags)][tags >= 1]
    return _num(test.mean()) if len(test) else None


def summary_rows(runs: Sequence[Run]) -> List[dict]:
    """One row per run: who it was, what it chose before and after onset, the bag's state.

    Runs of a sweep also say their grid point (column ``grid``).
    """
    from neony_ros.paper_figures import chain_facts
    swept = any(r.grid for r in runs)
    rows = []
    for r in runs:
        epochs = r.epochs
        shares = r.data.choice_shares(epochs)
        robot = r.protocol == 'robot'  # the infant protocol has no onset: no split
        before = shares[:min(r.onset_epoch, epochs)] if robot else shares[:0]
        after = after_onset_shares(r) if robot else {}
        walk = r.data.walking_success(epochs)[r.onset_epoch:] if robot else np.zeros(0)
        with np.errstate(invalid='ignore'):
            row = {
                'run': r.data.name or r.source, 'protocol': r.protocol, 'group': r.group,
                'condition': r.condition, **({'grid': r.grid_label} if swept else {}),
                'seed': r.seed, 'epochs': epochs,
                'trials': r.data.n_trials, 'bag_complete': r.complete,
                'before_onset_reach': _num(_nanmean(before[:, 0])) if len(before) else None,
                'before_onset_walk': _num(_nanmean(before[:, 1])) if len(before) else None,
                'before_onset_none': _num(_nanmean(before[:, 2])) if len(before) else None,
                'after_onset_reach': _num(after.get('reach')),
                'after_onset_walk': _num(after.get('walk')),
                'after_onset_none': _num(after.get('none')),
                'after_onset_walk_success': _num(_nanmean(walk)) if len(walk) and
                np.any(~np.isnan(walk)) else None,
                **(chain_facts(r) if robot else {
                    'elated_at_presentations': _elated_in_test(r)}),
                'wall_time_s': r.extra.get('wall_time_s'),
                'real_time_factor': r.extra.get('real_time_factor'),
            }
        rows.append(row)
    return rows


def _json_number(value):
    """JSON for what json cannot write itself: numpy numbers."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f'{type(value).__name__} is not JSON serialisable')


def _num(value):
    if value is None:
        return None
    value = float(value)
    return None if math.isnan(value) else round(value, 4)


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
                f'{d}cm time {t}': _num(_nanmean([rate.get((d, t), math.nan)
                                                    for rate in rates]))
                for d, t in keys}}
            continue
        entry = {**out.get(name, {}), 'seeds': len(runs), 'onset_epoch': runs[0].onset_epoch}
        from neony_ros.paper_figures import mean_ci  # one t-interval for every table
        for option in OPTIONS:
            stats = mean_ci([after_onset_shares(r)[option] for r in runs])
            entry[f'after_onset_{option}'] = {'mean': stats['mean'], 'ci95': stats['ci95']}
        out[name] = entry
    return out


# ------------------------------------------------------------------------------- bags

def find_bag(path: Path) -> Path:
    """Return a run folder's ``bag/`` or the bag folder itself."""
    path = Path(path)
    if (path / 'bag').is_dir():
        return path / 'bag'
    return path


def read_run(path: Path) -> Run:
    """Read one run (a run folder or a bag folder) with the project's bag reader."""
    import yaml

    from neony_ros.bag import BagReader

    path = Path(path)
    bag = find_bag(path)
    folder = bag.parent if bag.name == 'bag' or (bag.parent / 'params.yaml').exists() else bag
    params, extra = {}, {}
    if (folder / 'params.yaml').exists():
        params = yaml.safe_load((folder / 'params.yaml').read_text()) or {}
    if (folder / 'summary.json').exists():
        extra = json.loads((folder / 'summary.json').read_text())
    with BagReader(bag) as reader:
        data = RunData(name=extra.get('run', folder.name), seed=extra.get('seed'))
        wanted = [t for t in TOPICS if t in reader.topics]
        for topic, msg, t_ns in reader.deserialized(topics=wanted):
            data.add(topic, msg, t_ns)
        complete, notice = reader.complete, reader.notice
    exp = params.get('experimenter', {}).get('ros__parameters', {})
    protocol = data.protocol or exp.get('protocol') or extra.get('protocol') or 'robot'
    condition = data.condition or exp.get('condition') or extra.get('condition') or '?'
    seed = extra.get('seed', exp.get('seed'))
    return Run(data, protocol, condition, seed, params, complete=complete, notice=notice,
               source=str(path), extra=extra)


def read_bag_facts(bag_dir: Path) -> dict:
    """Sim time covered by a bag and whether it is finalised (for a run's summary.json).

    Log times are the recorder's receive times in sim time (``use_sim_time``), so the bag's
    duration is the run's sim time.
    """
    from neony_ros.bag import BagReader

    with BagReader(bag_dir) as reader:
        facts = {'bag_complete': bool(reader.complete),
                 'bag_messages': int(reader.message_count),
                 'sim_time_s': round(reader.duration_ns / 1e9, 3)}
        if reader.notice:
            facts['bag_notice'] = reader.notice
    return facts


def write_report(paths: Sequence[Path], out: Path, log=print) -> List[Path]:
    """Read the runs, write the figures and tables into ``out``; return the files written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs = []
    for path in paths:
        run = read_run(path)
        if not run.complete:
            log(f'neony_report: {path}: the bag is unfinished (not finalised'
                f'{": " + run.notice if run.notice else ""}); read what it holds.')
        runs.append(run)
    return write_figures(runs, out, log=log)


def write_figures(runs: Sequence[Run], out: Path, log=print) -> List[Path]:
    """Write the figures and tables of runs already read (the pure part).

    A sweep of more than :data:`MAX_POINTS_SHOWN` grid points shows the first ones in the
    figures that put every pool side by side (and says so); every pool still gets its own
    ``choices_*.png`` and its rows in the tables.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    robot = group_runs(r for r in runs if r.protocol == 'robot' and r.data.n_trials)
    order = names.CONDITIONS  # the paper's order, then the variants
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
        log(f'neony_report: {len(points)} grid points: the side-by-side figures show the first '
            f'{MAX_POINTS_SHOWN}; every point has its choices_*.png and its rows in '
            'summary.csv and summary.json.')
    for name, group in robot.items():
        slug = name.replace(' ', '_')
        figure = {'no_elation': 'Fig. 6: without elation', 'elation': 'Fig. 7: with elation'}
        written.append(plot_choices(group, figure.get(name, name), out / f'choices_{slug}.png'))
    if robot:
        written.append(plot_conditions(robot_shown, out / 'conditions.png'))
        written.append(plot_affect(robot_shown, out / 'affect.png'))
        written.append(plot_walking_success(robot_shown, out / 'walking_success.png'))
        written.append(plot_q_values(robot_shown, out / 'q_values.png'))
    if infant:
        written.append(plot_infant(infant_shown, out / 'fig2_infant.png'))
    from neony_ros.paper_figures import claims_summary, write_paper_figures
    written.extend(write_paper_figures(robot, infant, out))
    rows = summary_rows(runs)
    with open(out / 'summary.csv', 'w', newline='') as stream:
        # robot and infant rows have columns of their own: every column, in first-seen order
        writer = csv.DictWriter(stream, fieldnames=list(dict.fromkeys(
            k for row in rows for k in row)) or ['run'])
        writer.writeheader()
        writer.writerows(rows)
    written.append(out / 'summary.csv')
    (out / 'summary.json').write_text(json.dumps(
        {'runs': rows, 'groups': group_summary({**robot, **infant}),
         'claims': claims_summary(robot, infant)}, indent=1, default=_json_number) + '\n')
    written.append(out / 'summary.json')
    return written


def main(argv=None) -> int:
    """Console script ``neony_report``."""
    parser = argparse.ArgumentParser(prog='neony_report', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('runs', nargs='+', type=Path, metavar='RUN_OR_BAG',
                        help='run folders (with bag/) or bag folders')
    parser.add_argument('--out', type=Path, required=True, help='folder for PNGs and tables')
    args = parser.parse_args(argv)
    missing = [str(p) for p in args.runs if not p.exists()]
    if missing:
        parser.error(f'{", ".join(missing)} does not exist.')
    if args.out.exists() and not args.out.is_dir():
        parser.error(f'--out {args.out} is a file; give a folder for the figures and tables.')
    try:
        written = write_report(args.runs, args.out)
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
