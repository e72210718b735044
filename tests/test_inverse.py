"""Inverse models: L-BFGS-B over [0, 1]^26 from the nearest effect; nearest neighbour."""

import numpy as np
import pytest

from reuse.robot import dmp
from reuse.errors import ReuseError
from reuse.learning.inverse import LBFGSBInverse, nearest_effect_index
from reuse.learning.lwlr import LWLRForwardModel
from reuse.salience import salient as is_salient


def smooth_model(rng, n=400):
    b = dmp.motor_bounds()
    X = rng.uniform(b[:, 0], b[:, 1], size=(n, 26))
    Xn = (X - b[:, 0]) / (b[:, 1] - b[:, 0])
    Y = np.column_stack([100 * (Xn[:, 0] - 0.5) + 20 * Xn[:, 1], 80 * (Xn[:, 2] - 0.5) * Xn[:, 3],
                         np.ones(n)])
    return LWLRForwardModel(b).fit(X, Y)


@pytest.mark.parametrize("gradient,objective", [("analytic", "squared"), ("analytic", "norm"),
                                                ("finite-difference", "squared")])
def test_lbfgsb_improves_on_its_nearest_neighbour_start(rng, gradient, objective):
    model = smooth_model(rng)
    inv = LBFGSBInverse(model, gradient=gradient, objective=objective)
    b = model.bounds
    for goal in ([10.0, 5.0, 1.0], [-30.0, 12.0, 1.0], [35.0, -15.0, 1.0]):
        goal = np.array(goal)
        start = model.X_normalised[nearest_effect_index(model.Y, goal)]
        x = inv.infer(goal)
        assert np.all(x >= b[:, 0]) and np.all(x <= b[:, 1])
        before = np.linalg.norm(goal - model.predict_normalised(start))
        after = np.linalg.norm(goal - model.predict(x))
        assert after < 0.5 * before and after < 1.0


def test_analytic_and_finite_difference_reach_alike(rng):
    model = smooth_model(rng)
    goal = np.array([12.0, -8.0, 1.0])
    fast = LBFGSBInverse(model).infer(goal)
    fd = LBFGSBInverse(model, gradient="finite-difference").infer(goal)
    assert np.linalg.norm(goal - model.predict(fast)) <= np.linalg.norm(goal - model.predict(fd)) + 0.5


def test_the_original_stopping_rules_are_used(rng):
    inv = LBFGSBInverse(smooth_model(rng), maxiter=2)
    inv.infer(np.array([30.0, 20.0, 1.0]))
    assert inv.last_result.nit <= 2
    with pytest.raises(ReuseError, match="gradient"):
        LBFGSBInverse(smooth_model(rng), gradient="newton")
    with pytest.raises(ReuseError, match="no observations"):
        LBFGSBInverse(LWLRForwardModel(dmp.motor_bounds())).infer(np.zeros(3))


def test_nearest_effect_index_and_the_evaluations_search_agree(rng):
    """One nearest-neighbour search: the evaluation's incremental one picks the same rows."""
    from reuse.evaluation import evaluate

    Y = np.round(rng.normal(size=(120, 3)) * 40)  # rounded: ties occur, first row wins
    Y[60:70] = Y[:10]
    goals = np.round(rng.normal(size=(30, 3)) * 40)
    result = evaluate(Y, goals)
    for t, rows in zip(result["t"], result["rows"]):
        assert rows.tolist() == [nearest_effect_index(Y[:t], g) for g in goals]
    assert nearest_effect_index(Y, Y[42]) == 42
    assert nearest_effect_index(np.zeros((5, 3)), np.ones(3)) == 0  # first row on ties


def _unweighted_inverse(model, goal, maxls=5):
    """The objective before the saliency weight existed, written out: weight 1 must equal it."""
    from scipy.optimize import minimize

    def f_and_grad(qn):
        pred, jac = model.predict_with_jacobian(qn)
        r = goal - pred
        return 0.5 * float(r @ r), -(r @ jac)

    start = model.X_normalised[nearest_effect_index(model.Y, goal)].copy()
    res = minimize(f_and_grad, start, jac=True, method="L-BFGS-B", bounds=[(0.0, 1.0)] * model.dim,
                   options={"maxiter": 500, "ftol": 1e-5, "gtol": 1e-3, "maxls": maxls})
    return model.denormalise(np.clip(res.x, 0.0, 1.0))


def contact_model(rng, n=300):
    """Saliency 1 only where x0 > 0.5, and displacement that grows with x1 regardless of contact:
    reaching a far goal exactly means giving up contact."""
    b = dmp.motor_bounds()
    X = rng.uniform(b[:, 0], b[:, 1], size=(n, 26))
    Xn = (X - b[:, 0]) / (b[:, 1] - b[:, 0])
    Y = np.column_stack([100 * Xn[:, 1] - 150 * (Xn[:, 0] > 0.5), 10 * Xn[:, 2], (Xn[:, 0] > 0.5) * 1.0])
    return LWLRForwardModel(b).fit(X, Y)


def test_weight_one_is_the_unweighted_objective_bit_for_bit(rng):
    model = contact_model(rng)
    for goal in ([40.0, 5.0, 1.0], [-60.0, 2.0, 1.0]):
        goal = np.array(goal)
        np.testing.assert_array_equal(LBFGSBInverse(model, saliency_weight=1.0).infer(goal),
                                      _unweighted_inverse(model, goal))


@pytest.mark.parametrize("objective", ["squared", "norm"])
def test_weighted_value_and_gradient_agree(rng, objective):
    """The analytic gradient is the derivative of the weighted value (central differences)."""
    model = smooth_model(rng)
    goal = np.array([20.0, -10.0, 1.0])
    inv = LBFGSBInverse(model, objective=objective, saliency_weight=1000.0)
    fg = inv._objective(goal)
    f_fd = LBFGSBInverse(model, objective=objective, gradient="finite-difference",
                         saliency_weight=1000.0)._objective(goal)
    q = np.full(26, 0.45)
    value, grad = fg(q)
    assert value == pytest.approx(f_fd(q), rel=1e-12)
    r = (goal - model.predict_normalised(q)) * np.array([1.0, 1.0, 1000.0])
    assert value == pytest.approx(0.5 * r @ r if objective == "squared" else np.linalg.norm(r), rel=1e-12)
    h = 1e-6
    for i in (0, 3, 7):
        e = np.zeros(26)
        e[i] = h
        numeric = (fg(q + e)[0] - fg(q - e)[0]) / (2 * h)
        assert grad[i] == pytest.approx(numeric, rel=1e-4, abs=1e-6 * max(1.0, abs(value)))


def test_saliency_weight_keeps_contact_that_weight_one_trades_away(rng):
    model = contact_model(rng, n=600)
    lost = kept = 0
    for gx in np.linspace(60.0, 95.0, 8):  # beyond what contact rows reach (x1 <= 1 gives <= -50)
        goal = np.array([gx, 5.0, 1.0])
        for w, tally in ((1.0, "one"), (1000.0, "heavy")):
            x = LBFGSBInverse(model, saliency_weight=w).infer(goal)
            salient = bool(is_salient(model.predict(x)[2]))
            if tally == "one":
                lost += not salient
            else:
                kept += salient
    assert kept == 8 and lost >= 4
    with pytest.raises(ReuseError, match="saliency_weight"):
        LBFGSBInverse(model, saliency_weight=0.0)
