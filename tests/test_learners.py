"""The learner interface and nearest-neighbour mutation: bounds, uniformity, seeded randomness."""

import numpy as np
import pytest
from scipy.stats import kstest

from reuse.robot import dmp
from reuse.errors import ConfigError, ReuseError
from reuse.exploration.explore import ExplorationParams, explore
from reuse.learning.inverse import nearest_effect_index
from reuse.learning.learners import LEARNERS, LWLRLBFGSBLearner, make_learner
from reuse.learning.nn_mutate import NNMutateLearner, mutate
from tests.test_exploration import FAST, AnalyticEnvironment

ALPHA = 0.001  # significance of the goodness-of-fit tests


def _observed(learner, rng, n=60):
    b = dmp.motor_bounds()
    X = rng.uniform(b[:, 0], b[:, 1], size=(n, 26))
    Y = np.column_stack([rng.uniform(-150, 150, (n, 2)), rng.integers(0, 2, n)])
    for x, y in zip(X, Y):
        learner.observe(x, y)
    return X, Y


def test_mutation_stays_within_bounds_even_at_the_edges():
    rng = np.random.default_rng(3)
    for start in (np.zeros(26), np.ones(26), np.full(26, 0.98), np.full(26, 0.5)):
        out = np.array([mutate(rng, start, 0.05) for _ in range(500)])
        assert out.min() >= 0.0 and out.max() <= 1.0
        assert np.all(np.abs(out - start) <= 0.05 + 1e-12)
    at_zero = np.array([mutate(rng, np.zeros(26), 0.05) for _ in range(2000)])
    assert 0.4 < np.mean(at_zero == 0.0) < 0.6  # half the draws fall below 0 and clip to it


def test_mutation_is_uniform_within_plus_minus_d():
    """Kolmogorov-Smirnov per dimension against U(x - d, x + d), alpha = 0.001, 4000 draws."""
    rng = np.random.default_rng(20141)
    x, d = np.linspace(0.2, 0.8, 26), 0.05
    out = np.array([mutate(rng, x, d) for _ in range(4000)])
    for i in range(26):
        assert kstest(out[:, i], "uniform", args=(x[i] - d, 2 * d)).pvalue > ALPHA, i
    # and the test can fail: a perturbation half as wide is rejected
    assert kstest(out[:, 0], "uniform", args=(x[0] - 2 * d, 4 * d)).pvalue < ALPHA


def test_nn_mutate_starts_from_the_nearest_effect_and_expects_its_effect():
    rng = np.random.default_rng(5)
    b = dmp.motor_bounds()
    learner = NNMutateLearner(b, np.random.default_rng(1), mutation=0.05)
    X, Y = _observed(learner, rng)
    goal = np.array([30.0, -40.0, 1.0])
    i = nearest_effect_index(Y, goal)
    command, expected = learner.infer(goal)
    np.testing.assert_array_equal(expected, Y[i])
    span = b[:, 1] - b[:, 0]
    assert np.all(np.abs(command - X[i]) <= 0.05 * span + 1e-9)
    assert np.all(command >= b[:, 0]) and np.all(command <= b[:, 1])
    np.testing.assert_array_equal(learner.predict(X[7] + 1e-6), Y[7])  # forward: nearest command's effect


def test_nn_mutate_uses_the_seeded_generator_only():
    b = dmp.motor_bounds()

    def commands(seed):
        learner = NNMutateLearner(b, np.random.default_rng(seed))
        _observed(learner, np.random.default_rng(0))
        return np.array([learner.infer(np.array([g, -g, 1.0]))[0] for g in range(-100, 100, 10)])

    np.random.seed(123)
    state = np.random.get_state()
    a = commands(9)
    after = np.random.get_state()
    assert all(np.array_equal(u, v) if isinstance(u, np.ndarray) else u == v for u, v in zip(state, after))
    np.testing.assert_array_equal(a, commands(9))  # same seed, same commands
    assert not np.array_equal(a, commands(10))


def test_nn_mutate_exploration_is_deterministic_and_records_the_expected_effect():
    p = ExplorationParams(n=90, k_boot=40, learner="nn-mutate")
    a = explore(AnalyticEnvironment(threshold=0.5), p, seed=2)
    b = explore(AnalyticEnvironment(threshold=0.5), p, seed=2)
    for s, u in zip(a, b):
        np.testing.assert_array_equal(s.command, u.command)
    goals = [s for s in a if s.goal is not None]
    assert len(goals) > 20
    for s in goals:  # the prediction is an observed effect of an earlier step
        assert any(np.array_equal(s.prediction, u.effect) for u in a[: s.t])


def test_the_learner_is_chosen_by_name():
    b = dmp.motor_bounds()
    rng = np.random.default_rng(0)
    assert set(LEARNERS) == {"lwlr-lbfgsb", "nn-mutate"}
    assert isinstance(make_learner(ExplorationParams(**FAST), b, rng), LWLRLBFGSBLearner)
    assert isinstance(make_learner(ExplorationParams(learner="nn-mutate", mutation=0.1), b, rng), NNMutateLearner)
    with pytest.raises(ConfigError, match="parameter 'learner' is 'newton', expected one of"):
        ExplorationParams(learner="newton")
    with pytest.raises(ConfigError, match="parameter 'mutation' is 1.5"):
        ExplorationParams(mutation=1.5)
    with pytest.raises(ReuseError, match="no observations"):
        NNMutateLearner(b, rng).infer(np.zeros(3))
