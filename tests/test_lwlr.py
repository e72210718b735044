"""LWLR forward model: matches a naive reference, exact on affine data, Jacobian, incremental."""

import numpy as np
import pytest

from reuse.robot import dmp
from reuse.errors import ReuseError
from reuse.learning.lwlr import LWLRForwardModel, _pinv


def reference_lwlr(Xn, Y, q, k):
    """The paper's definition, written plainly: sort, loop, explicit pinv."""
    d = np.array([np.sqrt(np.sum((x - q) ** 2)) for x in Xn])
    nb = np.argsort(d, kind="stable")[: min(k, len(Xn))]
    sigma = np.mean(d[nb])
    A = np.zeros((Xn.shape[1] + 1, Xn.shape[1] + 1))
    B = np.zeros((Xn.shape[1] + 1, Y.shape[1]))
    for i in nb:
        a = np.concatenate(([1.0], Xn[i]))
        w = np.exp(-d[i] ** 2 / sigma**2)
        A += w * np.outer(a, a)
        B += w * np.outer(a, Y[i])
    beta = np.linalg.pinv(A) @ B
    return np.concatenate(([1.0], q)) @ beta


def _data(rng, n, d=26, p=3):
    b = dmp.motor_bounds()[:d]
    X = rng.uniform(b[:, 0], b[:, 1], size=(n, d))
    Y = rng.normal(size=(n, p)) * 50
    return b, X, Y


@pytest.mark.parametrize("n", [60, 200, 1000])
def test_matches_naive_reference(rng, n):
    b, X, Y = _data(rng, n)
    model = LWLRForwardModel(b).fit(X, Y)
    Xn = (X - b[:, 0]) / (b[:, 1] - b[:, 0])
    Q = rng.uniform(b[:, 0], b[:, 1], size=(15, 26))
    got = model.predict(Q)
    for q, g in zip(Q, got):
        ref = reference_lwlr(Xn, Y, (q - b[:, 0]) / (b[:, 1] - b[:, 0]), 53)
        np.testing.assert_allclose(g, ref, rtol=0, atol=1e-9 * max(1.0, np.abs(ref).max()))


def test_fewer_points_than_k_uses_all_and_the_pinv_path(rng):
    # 20 points < 27 parameters: X^T W X is singular, only the pinv gives the paper's beta
    b, X, Y = _data(rng, 20)
    model = LWLRForwardModel(b).fit(X, Y)
    Xn = (X - b[:, 0]) / (b[:, 1] - b[:, 0])
    for q in rng.uniform(0, 1, size=(5, 26)):
        np.testing.assert_allclose(model.predict_normalised(q), reference_lwlr(Xn, Y, q, 53), atol=1e-7)


def test_exact_on_an_affine_function(rng):
    b, X, _ = _data(rng, 300)
    M = rng.normal(size=(26, 3))
    c = np.array([3.0, -7.0, 0.5])

    def f(x):
        return ((x - b[:, 0]) / (b[:, 1] - b[:, 0])) @ M + c

    model = LWLRForwardModel(b).fit(X, f(X))
    Q = rng.uniform(b[:, 0], b[:, 1], size=(20, 26))
    np.testing.assert_allclose(model.predict(Q), f(Q), atol=1e-8)


def test_incremental_updates_equal_a_batch_fit(rng):
    b, X, Y = _data(rng, 300)
    inc = LWLRForwardModel(b, capacity=4)  # forces several reallocations
    for x, y in zip(X, Y):
        inc.update(x, y)
    batch = LWLRForwardModel(b).fit(X, Y)
    Q = rng.uniform(b[:, 0], b[:, 1], size=(10, 26))
    np.testing.assert_array_equal(inc.predict(Q), batch.predict(Q))
    assert inc.n == 300


def test_jacobian_matches_finite_differences(rng):
    b, X, _ = _data(rng, 400)
    Xn = (X - b[:, 0]) / (b[:, 1] - b[:, 0])
    Y = np.column_stack([100 * np.sin(3 * Xn[:, 0]), 80 * Xn[:, 1] * Xn[:, 2], Xn[:, 3] ** 2])
    model = LWLRForwardModel(b).fit(X, Y)
    for q in rng.uniform(0.1, 0.9, size=(5, 26)):
        pred, jac = model.predict_with_jacobian(q)
        np.testing.assert_allclose(pred, model.predict_normalised(q), atol=1e-10)
        h = 1e-6
        num = np.column_stack([(model.predict_normalised(q + h * e) - model.predict_normalised(q - h * e)) / (2 * h)
                               for e in np.eye(26)])
        np.testing.assert_allclose(jac, num, atol=1e-4 * max(1.0, np.abs(num).max()))


def spelled_out_fit(model, q, with_z=False):
    """The model's own arithmetic (same operations, same order), spelled with numpy's public
    functions: np.argpartition, fancy indexing, ndarray.sum/max, scipy's LAPACK wrappers."""
    from scipy.linalg import lapack

    d1 = model.dim + 1
    X1, sq = model._xay[: model.n, :d1], model._sq[: model.n]
    v = np.concatenate(([0.0], -2.0 * q))
    idx = np.argpartition(X1 @ v + sq, model.k - 1)[: model.k] if model.n > model.k else np.arange(model.n)
    rows = model._xay[idx]
    xa, diff = rows[:, :d1], rows[:, 1:d1] - q
    d2 = np.einsum("ij,ij->i", diff, diff)
    sigma = np.sqrt(d2).sum() / d2.size
    w = np.exp(d2 * (-1.0 / (sigma * sigma)))
    ab = xa.T @ (rows * w[:, None])
    a, b = ab[:, :d1], ab[:, d1:]
    if with_z:  # the Jacobian's solve: [1, q] as a first right-hand side
        b = np.column_stack([np.concatenate(([1.0], q)), b])
    c, info = lapack.dpotrf(a, lower=0, clean=0)
    if info == 0:
        rc, info2 = lapack.dpocon(c, a.sum(0).max())
        if info2 == 0 and rc > 1e-10:
            return lapack.dpotrs(c, b)[0]
    return np.linalg.pinv(a) @ b


@pytest.mark.parametrize("n", [20, 300, 1000])
def test_hot_path_is_its_spelled_out_arithmetic_bit_for_bit(rng, n):
    # 20 points: the pinv path; clustered commands (as goal babbling makes them): both paths
    b, X, Y = _data(rng, n)
    X[n // 2:] = X[0] + (X[n // 2:] - X[0]) * 1e-3
    model = LWLRForwardModel(b).fit(X, Y)
    for q in np.vstack([rng.uniform(0, 1, size=(20, 26)), model.X_normalised[:20] + 1e-4]):
        beta = spelled_out_fit(model, q)
        assert np.array_equal(model.predict_normalised(q), beta[0] + q @ beta[1:])
        beta = spelled_out_fit(model, q, with_z=True)[:, 1:]
        assert np.array_equal(model.predict_with_jacobian(q)[0], beta[0] + q @ beta[1:])


def test_pinv_is_numpys_bit_for_bit(rng):
    # normal matrices as the LWLR builds them (column of ones, clustered or rank-deficient
    # commands), taken as the strided slice the hot path passes; and the degenerate ones
    cases = [np.zeros((27, 27)), np.eye(27), np.full((27, 27), 3.0)]
    for m in (5, 20, 27, 53, 53, 53):
        for scale in (1.0, 1e-3, 1e-8):
            xa = np.column_stack([np.ones(m), rng.uniform(0, 1, size=(m, 26))])
            xa[m // 2:, 1:] = xa[0, 1:] + (xa[m // 2:, 1:] - xa[0, 1:]) * scale
            w = np.exp(-rng.uniform(0, 2, size=m))
            ab = xa.T @ (np.column_stack([xa, rng.normal(size=(m, 3))]) * w[:, None])
            cases.append(ab[:, :27])
    for a in cases:
        assert np.array_equal(_pinv(a), np.linalg.pinv(a))
    with pytest.raises(np.linalg.LinAlgError):
        _pinv(np.full((27, 27), np.nan))


def test_k_and_bad_input(rng):
    b, X, Y = _data(rng, 10)
    assert LWLRForwardModel(b).k == 53
    assert LWLRForwardModel(b, k=5).k == 5
    with pytest.raises(ReuseError, match="no observations"):
        LWLRForwardModel(b).predict(X[0])
    with pytest.raises(ReuseError, match="expected \\(n, 26\\)"):
        LWLRForwardModel(b).fit(X[:, :20], Y)
    with pytest.raises(ReuseError, match="motor_bounds"):
        LWLRForwardModel(np.zeros((26, 2)))
