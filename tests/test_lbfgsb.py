"""The lean L-BFGS-B driver returns what scipy.optimize.minimize returns, bit for bit."""

import numpy as np
import pytest
from scipy.optimize import minimize

from reuse.robot import dmp
from reuse.learning import lbfgsb
from reuse.learning.inverse import LBFGSBInverse, nearest_effect_index
from reuse.learning.lwlr import LWLRForwardModel


def scipy_result(fun, start, inv, maxiter, jac=True):
    """The reference: scipy.optimize.minimize with the inverse's options."""
    return minimize(fun, start, jac=jac, method="L-BFGS-B", bounds=[(0.0, 1.0)] * start.size,
                    options={"maxiter": maxiter, "ftol": inv.ftol, "gtol": inv.gtol, "maxls": inv.maxls})


def jumpy_model(rng, n=600):
    """Effects with no smooth structure, as on the push scene: the LWLR surface jumps wherever
    the neighbour set changes, so line searches fail and every stopping rule is exercised."""
    b = dmp.motor_bounds()
    X = rng.uniform(b[:, 0], b[:, 1], size=(n, 26))
    salient = rng.random(n) < 0.4
    Y = np.column_stack([rng.normal(0, 40, n) * salient, rng.normal(0, 40, n) * salient, salient])
    return LWLRForwardModel(b).fit(X, Y)


@pytest.mark.parametrize("objective", ["squared", "norm"])
@pytest.mark.parametrize("maxiter", [500, 3])
def test_same_iterates_as_scipy_minimize(rng, objective, maxiter):
    model = jumpy_model(rng)
    inv = LBFGSBInverse(model, objective=objective, maxiter=maxiter)
    statuses = set()
    for goal in np.column_stack([rng.uniform(-80, 80, (25, 2)), rng.random(25) < 0.7]):
        fg = inv._objective(goal)
        start = model.X_normalised[nearest_effect_index(model.Y, goal)].copy()
        ref = scipy_result(fg, start, inv, maxiter)
        got = lbfgsb.minimize_box(fg, start, 0.0, 1.0, maxiter, inv.ftol, inv.gtol, inv.maxls)
        assert got.x.tobytes() == ref.x.tobytes()
        assert got.fun == ref.fun and got.nit == ref.nit and got.status == ref.status
        statuses.add(got.status)
    assert 2 in statuses  # line searches that fail across a jump end the search
    assert (1 in statuses) == (maxiter == 3)  # the iteration cap


def test_the_inverse_uses_the_driver_and_keeps_its_result(rng):
    model = jumpy_model(rng)
    inv = LBFGSBInverse(model)
    x = inv.infer(np.array([20.0, -10.0, 1.0]))
    assert isinstance(inv.last_result, lbfgsb.Result) and inv.last_result.nfev >= 1
    assert np.all(x >= model.bounds[:, 0]) and np.all(x <= model.bounds[:, 1])


def test_same_result_when_it_converges(rng):
    from tests.test_inverse import smooth_model

    model = smooth_model(rng)
    inv = LBFGSBInverse(model)
    for goal in ([10.0, 5.0, 1.0], [-30.0, 12.0, 1.0], [35.0, -15.0, 1.0]):
        goal = np.array(goal)
        fg = inv._objective(goal)
        start = model.X_normalised[nearest_effect_index(model.Y, goal)].copy()
        ref = scipy_result(fg, start, inv, inv.maxiter)
        got = lbfgsb.minimize_box(fg, start, 0.0, 1.0, inv.maxiter, inv.ftol, inv.gtol, inv.maxls)
        assert got.x.tobytes() == ref.x.tobytes() and got.status == ref.status == 0


def test_finite_differences_go_through_minimize(rng):
    model = jumpy_model(rng, n=200)
    inv = LBFGSBInverse(model, gradient="finite-difference", maxiter=5)
    goal = np.array([15.0, 5.0, 1.0])
    f = inv._objective(goal)
    start = model.X_normalised[nearest_effect_index(model.Y, goal)].copy()
    ref = scipy_result(f, start, inv, 5, jac=None)
    got = lbfgsb.minimize_box(f, start, 0.0, 1.0, 5, inv.ftol, inv.gtol, inv.maxls, gradient=False)
    assert got.x.tobytes() == ref.x.tobytes() and got.nfev == ref.nfev


def test_a_negative_zero_start_is_clipped_as_scipy_does():
    def flat(x):
        return 0.0, np.zeros_like(x)

    start = np.full(5, -0.0)
    ref = minimize(flat, start, jac=True, method="L-BFGS-B", bounds=[(0.0, 1.0)] * 5)
    got = lbfgsb.minimize_box(flat, start, 0.0, 1.0, 500, 1e-5, 1e-3, 5)
    assert got.x.tobytes() == ref.x.tobytes()
    with pytest.raises(ValueError, match="maxls"):
        lbfgsb.minimize_box(flat, start, 0.0, 1.0, 500, 1e-5, 1e-3, 0)
