"""Inverse models: L-BFGS-B over [0, 1]^26 from the nearest effect; nearest neighbour."""

import numpy as np
import pytest

from reuse import dmp
from reuse.errors import ReuseError
from reuse.learning.inverse import LBFGSBInverse, NearestNeighbourInverse, nearest_effect_index
from reuse.learning.lwlr import LWLRForwardModel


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


def test_nearest_neighbour_inverse(rng):
    X = rng.normal(size=(50, 26))
    Y = rng.normal(size=(50, 3)) * 40
    nn = NearestNeighbourInverse().fit(X, Y)
    goals = Y[[3, 17]] + 0.01
    np.testing.assert_array_equal(nn.predict(goals), X[[3, 17]])
    assert nearest_effect_index(Y, Y[42]) == 42
    # first row on ties
    assert nearest_effect_index(np.zeros((5, 3)), np.ones(3)) == 0
