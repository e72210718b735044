"""A lean driver for scipy's L-BFGS-B routine (the inverse model's optimiser).

`scipy.optimize.minimize(method="L-BFGS-B")` wraps the objective in memoising and counting
objects and checks its arguments at every call: at about 24 evaluations per goal, that
wrapping cost as much as the LWLR prediction it serves. This driver calls the same compiled
routine (`setulb`) in the same order, with the same stopping rules, so it returns the same
iterate bit for bit (tests/test_lbfgsb.py checks it against `minimize`). When scipy's private
routine is missing, and for finite-difference gradients, `minimize` itself is used.
The routine's compiled module is loaded on its own, without scipy.optimize (reuse._extensions).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._extensions import load

MAXCOR = 10  # scipy's default number of stored corrections
MAXFUN = 15000  # scipy's default evaluation budget


@dataclass
class Result:
    x: np.ndarray
    fun: float
    nit: int
    nfev: int
    status: int  # 0 converged, 1 iteration or evaluation limit, 2 other stop (as scipy)


def _setulb():
    try:
        return load("scipy.optimize._lbfgsb").setulb
    except (ImportError, AttributeError):  # pragma: no cover - another scipy layout
        return None


_SETULB = _setulb()
_FG, _NEW_X, _CONVERGENCE, _STOP = 3, 1, 4, 5


def minimize_box(fun_and_grad, x0, lower: float, upper: float, maxiter: int, ftol: float, gtol: float,
                 maxls: int, gradient: bool = True) -> Result:
    """Minimise fun_and_grad(x) -> (f, g) over the box [lower, upper]^d from x0; with
    gradient=False, fun_and_grad is fun(x) -> f and scipy's finite differences give g."""
    x = np.asarray(x0, dtype=float).ravel()
    n = x.size
    if maxls < 1:
        raise ValueError(f"maxls is {maxls}, expected at least 1")
    low, high = np.full(n, float(lower)), np.full(n, float(upper))
    x = np.clip(x, low, high)  # array bounds, as scipy clips (scalar bounds keep a -0.0)
    if _SETULB is None or not gradient:
        return _with_minimize(fun_and_grad, x, lower, upper, maxiter, ftol, gtol, maxls, gradient)
    m = MAXCOR
    nbd = np.full(n, 2, dtype=np.int32)  # bounded below and above
    factr, f, g = ftol / np.finfo(float).eps, np.array(0.0), np.zeros(n)
    wa = np.zeros(2 * m * n + 5 * n + 11 * m * m + 8 * m)
    iwa = np.zeros(3 * n, dtype=np.int32)
    task, ln_task = np.zeros(2, dtype=np.int32), np.zeros(2, dtype=np.int32)
    lsave, isave, dsave = np.zeros(4, dtype=np.int32), np.zeros(44, dtype=np.int32), np.zeros(29)
    nit = nfev = 0
    while True:
        _SETULB(m, x, low, high, nbd, f, g, factr, gtol, wa, iwa, task, lsave, isave, dsave, maxls, ln_task)
        if task[0] == _FG:
            f, g = fun_and_grad(x.copy())
            f, g = float(f if np.isscalar(f) else np.asarray(f).item()), np.asarray(g, dtype=np.float64)
            nfev += 1
        elif task[0] == _NEW_X:
            nit += 1
            if nit >= maxiter:
                task[0], task[1] = _STOP, 504
            elif nfev > MAXFUN:
                task[0], task[1] = _STOP, 502
        else:
            break
    status = 0 if task[0] == _CONVERGENCE else 1 if (nfev > MAXFUN or nit >= maxiter) else 2
    return Result(x, float(f), nit, nfev, status)


def _with_minimize(fun, x, lower, upper, maxiter, ftol, gtol, maxls, gradient):
    from scipy.optimize import minimize

    res = minimize(fun, x, jac=True if gradient else None, method="L-BFGS-B", bounds=[(lower, upper)] * x.size,
                   options={"maxiter": maxiter, "ftol": ftol, "gtol": gtol, "maxls": maxls})
    return Result(res.x, float(res.fun), res.nit, res.nfev, res.status)
