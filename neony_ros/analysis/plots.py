"""What every figure shares: the matplotlib handle (Agg, no display), colours, percent bands."""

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


COLOURS = {'reach': '#1f77b4', 'walk': '#2ca02c', 'none': '#d62728'}
