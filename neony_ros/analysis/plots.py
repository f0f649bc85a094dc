"""What every figure shares: the matplotlib handle (Agg, no display), colours, styles, axes."""

import numpy as np


def pyplot():
    """Return matplotlib.pyplot on the Agg backend (files only, no display needed)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def percent_band(lo, hi):
    """Return a band of shares in percent, clipped to 0-100 (a t-interval can leave it)."""
    return np.clip(100 * lo, 0, 100), np.clip(100 * hi, 0, 100)


def percent_axis(ax, label: str) -> None:
    """Give ``ax`` the y axis every percentage of the report has: 0-100 %, room for labels."""
    ax.set_ylim(-3, 108)
    ax.set_yticks(range(0, 101, 20))
    ax.set_ylabel(label)


def seeds_said(n: int) -> str:
    """Return '1 seed' or 'n seeds' for a figure's title or legend."""
    return f'{n} seed{"s" if n != 1 else ""}'


COLOURS = {'reach': '#1f77b4', 'walk': '#2ca02c', 'none': '#d62728'}

_LINESTYLES = ('-', '--', ':', '-.')
_MARKERS = ('o', 's', '^', 'D', 'v', 'x')


def pool_style(k: int, points: int = 0) -> dict:
    """Matplotlib keywords of the ``k``-th pool's line: colour, line style, marker, width.

    Every pool differs in all four, and the earlier pools are drawn wider and lower (zorder),
    so a pool whose line equals another's (no_elation and dynamic before the walking onset)
    still shows as a border around it. ``points``: the line's length, for marker spacing.
    """
    step = max(1, points // 12)
    return {'color': f'C{k % 10}', 'linestyle': _LINESTYLES[k % len(_LINESTYLES)],
            'marker': _MARKERS[k % len(_MARKERS)], 'markersize': 4,
            'markevery': ((k * max(1, step // 4)) % step, step),  # markers of pools apart
            'linewidth': max(0.9, 2.6 - 0.6 * k), 'zorder': 2 + k}
