"""The DMP's IIR filter: scipy.signal.lfilter's own compiled routine (direct form II
transposed, zero initial state), loaded from its file (reuse._extensions) without
scipy.signal's __init__, which imports most of scipy.signal and cost every stage process more
CPU than the run's filtering. The results are lfilter's bit for bit (tested)."""

import numpy as np

from .._extensions import load

_linear_filter = load("scipy.signal._sigtools")._linear_filter


def lfilter_columns(b, a, x):
    """lfilter(b, a, x, axis=0) for x of shape (T, m)."""
    return _linear_filter(np.atleast_1d(np.asarray(b, dtype=float)), np.atleast_1d(np.asarray(a, dtype=float)),
                          np.asarray(x, dtype=float), 0)
