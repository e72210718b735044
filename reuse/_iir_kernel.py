"""Compiled IIR filter (numba) for the DMP integration: the arithmetic of scipy.signal.lfilter
(direct form II transposed, zero initial state), operation for operation, so the results are
the same bit for bit (tested against scipy). An episode needs one filter run, and importing
scipy.signal for it cost every stage process more CPU than the run's filtering."""

import numpy as np
from ._extensions import numba_njit

njit = numba_njit()  # numba, started without scipy.linalg's __init__


@njit(cache=True)
def lfilter_columns(b, a, x):
    """lfilter(b, a, x, axis=0) for x of shape (T, m); b and a of the same length."""
    nb = b.shape[0]
    bn = b / a[0]
    an = a / a[0]
    n_samples, m = x.shape
    y = np.empty((n_samples, m))
    z = np.zeros(max(nb - 1, 1))
    for j in range(m):
        z[:] = 0.0
        for k in range(n_samples):
            xn = x[k, j]
            if nb > 1:
                yn = z[0] + bn[0] * xn
                for i in range(nb - 2):
                    z[i] = z[i + 1] + xn * bn[i + 1] - yn * an[i + 1]
                z[nb - 2] = xn * bn[nb - 1] - yn * an[nb - 1]
            else:
                yn = xn * bn[0]
            y[k, j] = yn
    return y
