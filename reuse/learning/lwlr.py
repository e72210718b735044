"""LWLR forward model (paper section IV-A, docs/method.md section 5).

Motor commands are normalised to [0, 1]^d. For a query x_q: the k = 2 d + 1 nearest
observations (all of them when fewer), sigma = mean distance of those k, weights
w = exp(-d^2 / sigma^2), an affine local model (column of ones, uncentred normalised
coordinates) and beta = pinv(X^T W X) X^T W Y; the prediction is [1, x_q] . beta.

Neighbour search, chosen by measurement (n = 1000, d = 26, one core, numpy 2.4):
  * brute force by expansion |x|^2 - 2 X x_q + |x_q|^2 (one gemv) + argpartition: ~10 us;
  * brute force by explicit differences: ~35 us;
  * scipy cKDTree query: ~26 us, plus ~160 us per rebuild (a KD-tree does not prune in 26-D).
So the model keeps a growing, preallocated array of normalised commands and their squared
norms (amortised O(1) append, nothing rebuilt per query) and selects neighbours with one
matrix-vector product and a partial sort. Distances of the chosen k are then recomputed
from explicit differences, so the weights carry no cancellation error.

Solving: the paper's pinv costs ~115 us for a 27 x 27 system; a Cholesky factorisation
with LAPACK's condition estimate costs ~14 us. When X^T W X is well conditioned
(reciprocal condition > 1e-10) both give the same beta to ~cond * eps, so the Cholesky
solution is used; otherwise the explicit pinv (the paper's definition) is used.
"""

from __future__ import annotations

import numpy as np

from .._extensions import load
from ..errors import ReuseError

RCOND_CHOLESKY = 1e-10
_lapack = load("scipy.linalg._flapack")  # scipy.linalg.lapack's routines, without scipy.linalg
_dpotrf, _dpocon, _dpotrs = _lapack.dpotrf, _lapack.dpocon, _lapack.dpotrs
# The hot path calls ufunc reductions and array methods directly: ndarray.sum, .max and
# np.argpartition add a Python-level wrapper (about 1-4 us a call) to the same computation.
_add, _maximum = np.add.reduce, np.maximum.reduce
# np.linalg.pinv's own steps, without its wrapper (about 20 us of its 140 on a 27 x 27 matrix):
# the same LAPACK SVD (the gufunc np.linalg.svd calls for full_matrices=False), the same
# cut-off at 1e-15 of the largest singular value, the same products (tested bit for bit).
_svd_s = getattr(getattr(np.linalg, "_umath_linalg", None), "svd_s", None)
_PINV_RCOND = 1e-15


def _pinv(a: np.ndarray) -> np.ndarray:
    """np.linalg.pinv(a) of a real square matrix, bit for bit."""
    if _svd_s is None:  # pragma: no cover - a numpy without the gufunc
        return np.linalg.pinv(a)
    with np.errstate(invalid="ignore"):  # numpy flags a failed SVD as invalid: it raises below
        u, s, vt = _svd_s(a)
    if not s[0] == s[0]:  # the SVD did not converge (NaN): numpy's pinv raises its LinAlgError
        return np.linalg.pinv(a)
    large = s > _PINV_RCOND * _maximum(s)
    np.divide(1.0, s, where=large, out=s)
    s[~large] = 0.0
    return vt.T @ (s[:, None] * u.T)


def _solve_psd(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """pinv(a) @ b for the symmetric PSD normal matrix a (entries >= 0, see below)."""
    c, info = _dpotrf(a, 0, 0)  # upper, no clean
    if info == 0:
        # a = Xa^T W Xa with Xa >= 0 and W > 0, so its 1-norm is its largest column sum
        rc, info2 = _dpocon(c, _maximum(_add(a, 0)))
        if info2 == 0 and rc > RCOND_CHOLESKY:
            x, info3 = _dpotrs(c, b)
            if info3 == 0:
                return x
    return _pinv(a) @ b


class LWLRForwardModel:
    """Locally weighted linear regression, estimator shaped: fit / update / predict.

    Parameters are raw motor bounds (d, 2); X passed to fit/update/predict is raw motor
    values, Y raw effects. ``k`` defaults to 2 d + 1.
    """

    def __init__(self, motor_bounds, k: int | None = None, capacity: int = 1024):
        b = np.asarray(motor_bounds, dtype=float)
        if b.ndim != 2 or b.shape[1] != 2 or np.any(b[:, 1] <= b[:, 0]):
            raise ReuseError(f"motor_bounds has shape {b.shape}, expected (d, 2) with lo < hi")
        self.bounds = b
        self.dim = b.shape[0]
        self.k = 2 * self.dim + 1 if k is None else int(k)
        if self.k < 1:
            raise ReuseError(f"LWLR k = {self.k}, expected a positive integer")
        self._lo, self._span = b[:, 0], b[:, 1] - b[:, 0]
        self._capacity = max(int(capacity), 1)
        self._xay = None  # (capacity, 1 + d + p): [1, normalised x, y], allocated at the first update
        self._sq = np.empty(self._capacity)
        self._v = np.zeros(self.dim + 1)  # scratch [0, -2 q] for the neighbour gemv
        self.n = 0

    # -- data ---------------------------------------------------------------------------
    def normalise(self, x) -> np.ndarray:
        return (np.asarray(x, dtype=float) - self._lo) / self._span

    def denormalise(self, xn) -> np.ndarray:
        """Raw command, clipped to the bounds (lo + 1 * span can round past hi)."""
        x = self._lo + np.asarray(xn, dtype=float) * self._span
        return np.clip(x, self.bounds[:, 0], self.bounds[:, 1])

    def _grow(self, need: int) -> None:
        if need <= self._capacity:
            return
        cap = self._capacity
        while cap < need:
            cap *= 2
        for name in ("_xay", "_sq"):
            old = getattr(self, name)
            if old is None:
                continue
            new = np.empty((cap,) + old.shape[1:])
            new[: self.n] = old[: self.n]
            setattr(self, name, new)
        self._capacity = cap

    def update(self, x, y) -> "LWLRForwardModel":
        """Add one observation (raw command x (d,), effect y (p,))."""
        return self.update_many(np.atleast_2d(x), np.atleast_2d(y))

    def update_many(self, X, Y) -> "LWLRForwardModel":
        X = np.asarray(X, dtype=float)
        Y = np.asarray(Y, dtype=float)
        if X.ndim != 2 or X.shape[1] != self.dim:
            raise ReuseError(f"LWLR got commands of shape {X.shape}, expected (n, {self.dim})")
        if Y.ndim != 2 or Y.shape[0] != X.shape[0]:
            raise ReuseError(f"LWLR got effects of shape {Y.shape}, expected ({X.shape[0]}, p)")
        p = Y.shape[1]
        if self._xay is None:
            self._xay = np.empty((self._capacity, 1 + self.dim + p))
        elif p != self._xay.shape[1] - 1 - self.dim:
            raise ReuseError(f"LWLR effect dimension {p}, expected {self._xay.shape[1] - 1 - self.dim}")
        m = X.shape[0]
        self._grow(self.n + m)
        xn = self.normalise(X)
        rows = self._xay[self.n: self.n + m]
        rows[:, 0] = 1.0
        rows[:, 1: 1 + self.dim] = xn
        rows[:, 1 + self.dim:] = Y
        self._sq[self.n: self.n + m] = np.einsum("ij,ij->i", xn, xn)
        self.n += m
        return self

    def fit(self, X, Y) -> "LWLRForwardModel":
        self.n = 0
        self._xay = None
        return self.update_many(X, Y)

    @property
    def X_normalised(self) -> np.ndarray:
        return self._xay[: self.n, 1: 1 + self.dim] if self._xay is not None else np.empty((0, self.dim))

    @property
    def Y(self) -> np.ndarray:
        return self._xay[: self.n, 1 + self.dim:] if self._xay is not None else np.empty((0, 0))

    # -- prediction ---------------------------------------------------------------------
    def _neighbours(self, qn: np.ndarray) -> np.ndarray:
        n = self.n
        if n <= self.k:
            return np.arange(n)
        # |x_k - q|^2 - |q|^2 = |x_k|^2 - 2 x_k . q, as one gemv on the [1, x] rows
        v = self._v
        np.multiply(qn, -2.0, out=v[1:])
        d2 = self._xay[:n, : self.dim + 1] @ v
        d2 += self._sq[:n]
        return d2.argpartition(self.k - 1)[: self.k]

    def _fit_at(self, qn: np.ndarray, with_z: bool):
        """The local affine fit at normalised query qn (the hot path: kept to few numpy calls).

        Returns (xa, diff, d2, dist, sigma, w, y, beta, z) with z = pinv(A) [1, qn] (only
        when with_z; the Jacobian needs it).
        """
        if self.n == 0:
            raise ReuseError("LWLR has no observations; call fit or update first")
        idx = self._neighbours(qn)
        d1 = self.dim + 1
        rows = self._xay.take(idx, 0)  # (k, d + 1 + p): [1, x, y] in one gather
        xa = rows[:, :d1]
        diff = rows[:, 1:d1] - qn
        d2 = np.einsum("ij,ij->i", diff, diff)
        dist = np.sqrt(d2)
        sigma = _add(dist) / dist.size
        w = np.exp(d2 * (-1.0 / (sigma * sigma))) if sigma > 0 else np.ones_like(d2)
        ab = xa.T @ (rows * w[:, None])  # [A | B] = Xa^T W [Xa | Y], one product
        p = rows.shape[1] - d1
        if with_z:
            rhs = np.empty((d1, p + 1))
            rhs[0, 0] = 1.0  # z = pinv(A) [1, qn]
            rhs[1:, 0] = qn
            rhs[:, 1:] = ab[:, d1:]
            sol = _solve_psd(ab[:, :d1], rhs)
            beta, z = sol[:, 1:], sol[:, 0]
        else:
            beta, z = _solve_psd(ab[:, :d1], ab[:, d1:]), None
        return xa, diff, d2, dist, sigma, w, rows[:, d1:], beta, z

    def predict_normalised(self, qn) -> np.ndarray:
        """Prediction (p,) at one normalised query (d,)."""
        qn = np.asarray(qn, dtype=float)
        beta = self._fit_at(qn, with_z=False)[7]
        return beta[0] + qn @ beta[1:]

    def predict(self, X) -> np.ndarray:
        """Predicted effects for raw commands X (d,) -> (p,) or (m, d) -> (m, p)."""
        X = np.asarray(X, dtype=float)
        single = X.ndim == 1
        Xn = self.normalise(np.atleast_2d(X))
        if Xn.shape[1] != self.dim:
            raise ReuseError(f"LWLR query has {Xn.shape[1]} values, expected {self.dim}")
        out = np.array([self.predict_normalised(q) for q in Xn])
        return out[0] if single else out

    def predict_with_jacobian(self, qn) -> tuple[np.ndarray, np.ndarray]:
        """(prediction (p,), d prediction / d qn (p, d)) at a normalised query.

        Exact derivative for a fixed neighbour set (piecewise constant in qn; the prediction
        jumps where it changes): the weights and sigma vary with qn. With A = Xa^T W Xa and
        beta = A^-1 Xa^T W Y, d beta = A^-1 sum_k dw_k a_k r_k^T (residuals r_k = y_k - a_k^T beta),
        so d pred = beta_x^T + sum_k c_k r_k dw_k^T with c_k = a_q^T A^-1 a_k. For
        w_k = exp(-d_k^2 / s^2) and diff_k = x_k - q: dw_k = w_k (2 diff_k / s^2 + 2 d_k^2 ds / s^3),
        ds = -mean_k(diff_k / d_k).
        """
        qn = np.asarray(qn, dtype=float)
        xa, diff, d2, dist, sigma, w, y, beta, z = self._fit_at(qn, with_z=True)
        pred = beta[0] + qn @ beta[1:]
        jac = beta[1:].T.copy()
        if sigma <= 0 or dist.size < 2:
            return pred, jac
        inv_dist = 1.0 / np.maximum(dist, 1e-300)  # diff is 0 where dist is 0: the term vanishes
        dsigma = (diff.T @ inv_dist) * (-1.0 / dist.size)
        g = (y - xa @ beta) * ((xa @ z) * w)[:, None]  # (k, p): r_k c_k w_k
        two_s2 = 2.0 / (sigma * sigma)
        grad_w = diff * two_s2 + (d2 * (two_s2 / sigma))[:, None] * dsigma  # dw_k / w_k, (k, d)
        jac += g.T @ grad_w
        return pred, jac
