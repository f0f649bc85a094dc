"""The statistics of every table and figure: 95 % t-intervals over seeds (numpy only)."""

import math
from typing import Sequence
import warnings

import numpy as np

#: What a share's interval is clipped to.
SHARE = (0.0, 1.0)

# Two-sided 95 % quantiles of Student's t for 1..30 degrees of freedom (beyond: normal).
_T95 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
        2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
        2.060, 2.056, 2.052, 2.048, 2.045, 2.042)


def t95(n: int) -> float:
    """Return the 95 % two-sided Student t quantile for a mean of n values."""
    if n < 2:
        return math.nan
    return _T95[n - 2] if n - 1 <= len(_T95) else 1.96


def nanmean(values) -> float:
    """Mean ignoring NaN; NaN (quietly) when nothing is left."""
    values = np.asarray(values, dtype=float)
    values = values[~np.isnan(values)]
    return float(values.mean()) if values.size else math.nan


def mean_band(rows: Sequence[np.ndarray]):
    """Mean over runs and its 95 % confidence band (t interval), ignoring NaN entries.

    Returns (mean, low, high, n) arrays; with one run the band is the mean itself. No run,
    or runs of no epochs (a bag cut short), give empty arrays of the rows' shape, never an
    error.
    """
    stack = np.asarray(rows, dtype=float)
    if stack.ndim == 0 or stack.shape[0] == 0:  # no run at all: nothing to average
        empty = np.zeros(stack.shape[1:] or (0,))
        return empty, empty.copy(), empty.copy(), np.zeros(empty.shape, dtype=int)
    n = np.sum(~np.isnan(stack), axis=0)
    with warnings.catch_warnings(), np.errstate(invalid='ignore', divide='ignore'):
        warnings.simplefilter('ignore', RuntimeWarning)  # all-NaN columns: no seed had it
        mean = np.nanmean(stack, axis=0)
        sd = np.nanstd(stack, axis=0, ddof=1) if stack.shape[0] > 1 else np.zeros_like(mean)
        half = (np.vectorize(t95, otypes=[float])(np.maximum(n, 1)) * sd
                / np.sqrt(np.maximum(n, 1)))
    half = np.where(n > 1, half, 0.0)
    return mean, mean - half, mean + half, n


def rounded(value):
    """Return a number for a table: rounded to 4 places; None for None or NaN."""
    if value is None:
        return None
    value = float(value)
    return None if math.isnan(value) else round(value, 4)


def mean_ci(values: Sequence[float], bounds=(-math.inf, math.inf)) -> dict:
    """Mean and 95 % t-interval of finite values (``n`` of them); all None when there are none.

    ``bounds`` clips the interval to what the quantity can be (a share: 0-1), as the figures do.
    """
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if v.size == 0:
        return {'mean': None, 'ci95': [None, None], 'n': 0}
    m = float(v.mean())
    half = t95(v.size) * float(v.std(ddof=1)) / math.sqrt(v.size) if v.size > 1 else 0.0
    lo, hi = max(m - half, bounds[0]), min(m + half, bounds[1])
    return {'mean': round(m, 4), 'ci95': [round(lo, 4), round(hi, 4)], 'n': int(v.size)}
