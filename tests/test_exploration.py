"""EXPLORE and REUSE: determinism, K_boot, strategy frequencies, goals, reuse without replacement.

Algorithm properties are checked on a small deterministic analytic environment (a test
fixture with the environment interface); the real scene is exercised in test_cli_learning,
test_evaluation and benchmarks/bench_learning.py.
"""

import numpy as np
import pytest
from scipy.stats import binom

from reuse.robot import dmp
from reuse.sim.environment import Outcome
from reuse.exploration.explore import ExplorationParams, Explorer, explore, goal_babbling, motor_babbling
from reuse.exploration.grid import SensoryGrid
from reuse.exploration.reuse import ReuseBins, reuse
from reuse.exploration.transfer import transfer_bins
from reuse.errors import ConfigError
from reuse.sim.task import load_tasks


class AnalyticEnvironment:
    """f: M -> S in closed form: contact when the first normalised parameter exceeds a
    threshold, then a smooth displacement; otherwise the null effect."""

    backend = "sim"
    records_marker_paths = False

    def __init__(self, threshold=0.7, task_name="cube"):
        self.task = load_tasks()[task_name]
        self.motor_bounds = dmp.motor_bounds()
        self.sensory_bounds = np.array([[-150.0, 150.0], [-150.0, 150.0], [0.0, 1.0]])
        self.threshold = threshold
        self.calls = 0

    def execute(self, command, record=False):
        self.calls += 1
        x = dmp.check_command(command, self.motor_bounds)
        xn = (x - self.motor_bounds[:, 0]) / (self.motor_bounds[:, 1] - self.motor_bounds[:, 0])
        truncated = bool(xn[5] > 0.95)
        if xn[0] <= self.threshold:
            return Outcome(np.zeros(3), truncated)
        s = (xn[0] - self.threshold) / (1 - self.threshold)
        dx = 120 * s * np.cos(3 * xn[1]) + 20 * (xn[2] - 0.5)
        dy = 120 * s * np.sin(3 * xn[1] - 1.5)
        return Outcome(np.array([dx, dy, 1.0]), truncated)

    def describe(self):
        return {"backend": "analytic-test"}


FAST = dict(inverse_maxiter=50)


def _equal_steps(a, b):
    assert len(a) == len(b)
    for s, u in zip(a, b):
        assert (s.t, s.strategy, s.source_row, s.truncated) == (u.t, u.strategy, u.source_row, u.truncated)
        np.testing.assert_array_equal(s.command, u.command)
        np.testing.assert_array_equal(s.effect, u.effect)
        assert (s.goal is None) == (u.goal is None)
        if s.goal is not None:
            np.testing.assert_array_equal(s.goal, u.goal)


def test_same_seed_same_run_other_seed_other_run():
    p = ExplorationParams(n=80, k_boot=30, **FAST)
    a = explore(AnalyticEnvironment(), p, seed=3)
    _equal_steps(a, explore(AnalyticEnvironment(), p, seed=3))
    c = explore(AnalyticEnvironment(), p, seed=4)
    assert not np.array_equal(a[0].command, c[0].command)


def test_boot_phase_is_motor_babbling_then_goals_follow_p_goal_and_p_random():
    p = ExplorationParams(n=400, k_boot=100, p_goal=0.7, p_random=0.6, **FAST)
    steps = explore(AnalyticEnvironment(threshold=0.5), p, seed=11)
    assert [s.strategy for s in steps[:100]] == ["motor"] * 100
    after = steps[100:]
    goal = [s for s in after if s.strategy in ("goal-random", "goal-cell")]
    n, k = len(after), len(goal)
    # two-sided binomial tolerance at 1e-3
    assert binom.ppf(0.0005, n, 0.7) <= k <= binom.ppf(0.9995, n, 0.7)
    kr = sum(s.strategy == "goal-random" for s in goal)
    assert binom.ppf(0.0005, k, 0.6) <= kr <= binom.ppf(0.9995, k, 0.6)


def test_goals_have_saliency_one_and_goal_cells_hold_salient_effects():
    env = AnalyticEnvironment(threshold=0.5)
    p = ExplorationParams(n=200, k_boot=60, p_random=0.3, **FAST)
    steps = explore(env, p, seed=5)
    grid = SensoryGrid(env.sensory_bounds[:2], [20, 20])
    for s in steps:
        if s.strategy == "motor":
            assert s.goal is None and s.source_row is None
            continue
        assert s.goal[2] == 1.0
        assert np.all(s.goal[:2] >= -150) and np.all(s.goal[:2] <= 150)
        if s.strategy == "goal-cell":
            earlier = [u.effect for u in steps[: s.t] if u.effect[2] == 1.0]
            cells = {tuple(grid.index(e[:2])) for e in earlier}
            assert tuple(grid.index(s.goal[:2])) in cells
    assert any(s.strategy == "goal-cell" for s in steps)


def test_goal_babbling_learns_to_touch_more_often_than_motor_babbling():
    env = AnalyticEnvironment(threshold=0.85)  # 15 % of random commands touch
    steps = explore(env, ExplorationParams(n=250, k_boot=100, **FAST), seed=2)
    motor = np.mean([s.effect[2] for s in steps if s.strategy == "motor"])
    goal = np.mean([s.effect[2] for s in steps if s.strategy != "motor"])
    assert goal > 2 * motor


def test_without_salient_effects_goal_cell_falls_back_to_a_random_goal():
    rng = np.random.default_rng(0)
    grid = SensoryGrid(np.array([[-150, 150], [-150, 150]]), [20, 20])
    for _ in range(20):
        strategy, goal = goal_babbling(rng, 0.0, np.array([[-150, 150], [-150, 150], [0, 1.0]]), grid, [])
        assert strategy == "goal-random" and goal[2] == 1.0


def test_motor_babbling_is_uniform_in_the_box():
    rng = np.random.default_rng(1)
    b = dmp.motor_bounds()
    X = np.array([motor_babbling(rng, b) for _ in range(2000)])
    assert np.all(X >= b[:, 0]) and np.all(X <= b[:, 1])
    Xn = (X - b[:, 0]) / (b[:, 1] - b[:, 0])
    assert np.all(np.abs(Xn.mean(0) - 0.5) < 0.03)


def _source_bins(n=150, seed=9):
    env = AnalyticEnvironment(threshold=0.4)
    src = explore(env, ExplorationParams(n=n, k_boot=n), seed=seed)  # motor babbling only
    X = np.array([s.command for s in src])
    Y = np.array([s.effect for s in src])
    return transfer_bins(X, Y, env.sensory_bounds, (20, 20, 2)), X


def test_reuse_draws_each_source_row_at_most_once_and_exactly_its_command():
    bins, X = _source_bins()
    p = ExplorationParams(n=250, k_boot=250, p_transfer=0.8)
    steps = reuse(AnalyticEnvironment(task_name="ball"), ReuseBins.from_bins(bins), p, seed=1)
    rows = [s.source_row for s in steps if s.strategy == "reuse"]
    assert len(rows) == len(set(rows)) == 150  # every binned command used once, then exhausted
    for s in steps:
        if s.strategy == "reuse":
            np.testing.assert_array_equal(s.command, X[s.source_row])
    # after exhaustion every step is motor babbling
    last = max(s.t for s in steps if s.strategy == "reuse")
    assert all(s.strategy == "motor" for s in steps[last + 1:])
    assert sum(s.strategy == "reuse" for s in steps[: last + 1]) == 150


def test_reuse_frequency_follows_p_transfer_in_boot_and_after():
    bins, _ = _source_bins(n=600)
    p = ExplorationParams(n=300, k_boot=200, p_transfer=0.5, p_goal=0.5, **FAST)
    steps = reuse(AnalyticEnvironment(task_name="ball"), ReuseBins.from_bins(bins), p, seed=4)
    boot = steps[:200]
    k = sum(s.strategy == "reuse" for s in boot)
    assert binom.ppf(0.0005, 200, 0.5) <= k <= binom.ppf(0.9995, 200, 0.5)
    motorish = [s for s in steps[200:] if s.strategy in ("motor", "reuse")]
    k = sum(s.strategy == "reuse" for s in motorish)
    assert binom.ppf(0.0005, len(motorish), 0.5) <= k <= binom.ppf(0.9995, len(motorish), 0.5)


def test_reuse_bins_state_depends_only_on_what_was_drawn():
    bins, _ = _source_bins()
    a, b = ReuseBins.from_bins(bins), ReuseBins.from_bins(bins)
    rows = [int(r) for r in bins.source_row[:40]]
    for r in rows:
        a.remove(r)
    for r in reversed(rows):
        b.remove(r)
    ra, rb = np.random.default_rng(7), np.random.default_rng(7)
    for _ in range(30):
        da, db = a.draw(ra), b.draw(rb)
        assert da[1] == db[1]
        a.remove(da[1]), b.remove(db[1])
    with pytest.raises(KeyError):
        a.remove(rows[0])


def test_explorer_records_what_it_did():
    env = AnalyticEnvironment()
    ex = Explorer(env, ExplorationParams(n=20, k_boot=20), np.random.default_rng(0))
    steps = ex.run()
    assert env.calls == 20 and [s.t for s in steps] == list(range(20))
    for s in steps:
        assert s.truncated == ((s.command[5] + 400) / 800 > 0.95)


def test_goal_steps_record_the_models_prediction_for_their_command():
    """pred_* is the forward model's effect for the chosen command, on the observations before it."""
    from reuse.learning.lwlr import LWLRForwardModel

    env = AnalyticEnvironment(threshold=0.5)
    steps = explore(env, ExplorationParams(n=90, k_boot=40, **FAST), seed=8)
    model = LWLRForwardModel(env.motor_bounds)
    goals = 0
    for s in steps:
        if s.goal is None:
            assert s.prediction is None
        else:
            goals += 1
            np.testing.assert_allclose(s.prediction, model.predict(s.command), rtol=1e-12, atol=1e-9)
        model.update(s.command, s.effect)
    assert goals > 20


def test_parameters_are_validated():
    with pytest.raises(ConfigError, match="p_goal"):
        ExplorationParams(p_goal=1.5)
    with pytest.raises(ConfigError, match="k_boot"):
        ExplorationParams(k_boot=-1)
    with pytest.raises(ConfigError, match="inverse_gradient"):
        ExplorationParams(inverse_gradient="x")
    for bad in (0.0, -1.0, float("inf")):
        with pytest.raises(ConfigError, match="'saliency_weight' is .*, expected a positive number"):
            ExplorationParams(saliency_weight=bad)
    assert ExplorationParams().saliency_weight == 1000.0


def test_k_boot_zero_starts_with_motor_babbling_then_goals():
    steps = explore(AnalyticEnvironment(), ExplorationParams(n=10, k_boot=0, p_goal=1.0, **FAST), seed=0)
    assert steps[0].strategy == "motor"
    assert all(s.strategy.startswith("goal") for s in steps[1:])
