"""Evaluation: ticks, fixed test goals, e(t) by nearest neighbour, exact coverage, re-execution."""

import numpy as np
import pytest

from reuse import evaluation as ev
from reuse.sim.environment import SimEnvironment
from reuse.exploration.explore import ExplorationParams, explore
from reuse.salience import salient

S = [[-150.0, 150.0], [-150.0, 150.0], [0.0, 1.0]]


def test_ticks():
    assert ev.evaluation_ticks(1000).tolist()[:10] == [1, 2, 3, 4, 5, 10, 15, 20, 25, 50]
    assert ev.evaluation_ticks(1000)[-1] == 1000 and len(ev.evaluation_ticks(1000)) == 48
    assert ev.evaluation_ticks(60).tolist() == [1, 2, 3, 4, 5, 10, 15, 20, 25, 50, 60]
    assert ev.evaluation_ticks(3).tolist() == [1, 2, 3]


def test_test_goals_are_fixed_per_task_uniform_and_salient():
    a = ev.test_goals(S, 150, ev.test_goal_seed("cube"))
    b = ev.test_goals(S, 150, ev.test_goal_seed("cube"))
    np.testing.assert_array_equal(a, b)
    assert a.shape == (150, 3) and np.all(a[:, 2] == 1.0)
    assert np.all(np.abs(a[:, :2]) <= 150)
    assert ev.test_goal_seed("cube") != ev.test_goal_seed("ball")
    # pinned: the test set of a task must not change silently between versions
    assert ev.test_goal_seed("cube") == 3099424112735484143


def test_error_is_the_nearest_neighbour_distance_and_never_increases(rng):
    effects = np.zeros((400, 3))
    sal = rng.random(400) < 0.3
    effects[sal] = np.column_stack([rng.uniform(-100, 100, (sal.sum(), 2)), np.ones(sal.sum())])
    goals = ev.test_goals(S, 150, 1)
    out = ev.evaluate(effects, goals)
    assert np.all(np.diff(out["error_mean"]) <= 0)
    assert np.all(np.diff(out["coverage_mm2"]) >= 0)
    for i, t in enumerate(out["t"]):
        brute = np.array([min(np.linalg.norm(e - g) for e in effects[:t]) for g in goals[:20]])
        np.testing.assert_allclose(out["errors"][i, :20], brute, rtol=1e-12)
        np.testing.assert_array_equal(np.linalg.norm(effects[out["rows"][i]] - goals, axis=1), out["errors"][i])
    assert out["error_mean"][0] == pytest.approx(np.mean(np.linalg.norm(goals - effects[0], axis=1)))


def test_coverage_is_exact_for_known_shapes(rng):
    r = 12.5
    area = ev.union_area
    assert area(np.empty((0, 2)), r) == 0.0
    assert area(np.array([[3.0, -4.0]]), r) == pytest.approx(np.pi * r * r, rel=1e-12)
    assert area(np.array([[0.0, 0.0], [0.0, 0.0]]), r) == pytest.approx(np.pi * r * r, rel=1e-12)
    assert area(np.array([[0.0, 0.0], [100.0, 0.0]]), r) == pytest.approx(2 * np.pi * r * r, rel=1e-12)
    d = 10.0  # lens of two discs at distance d
    lens = 2 * r * r * np.arccos(d / (2 * r)) - d / 2 * np.sqrt(4 * r * r - d * d)
    assert area(np.array([[0.0, 0.0], [d, 0.0]]), r) == pytest.approx(2 * np.pi * r * r - lens, rel=1e-12)
    # a random cluster against a fine raster
    c = rng.uniform(-30, 30, size=(25, 2))
    h = 0.1
    g = np.arange(-50, 50, h) + h / 2
    gx, gy = np.meshgrid(g, g)
    inside = np.zeros(gx.shape, bool)
    for x, y in c:
        inside |= (gx - x) ** 2 + (gy - y) ** 2 <= r * r
    assert area(c, r) == pytest.approx(inside.sum() * h * h, rel=2e-3)


def _reference_nearest_errors(effects, goals, ticks):
    d = np.sqrt(((goals[:, None, :] - effects[None, :, :]) ** 2).sum(-1))
    rows = np.array([np.argmin(d[:, :t], axis=1) for t in ticks])
    return np.take_along_axis(d, rows.T, axis=1).T, rows


def _clustered_effects(rng, n):
    """Salient effects clustered near the origin (as pushes are), with repeats and null rows."""
    effects = np.zeros((n, 3))
    sal = rng.random(n) < 0.5
    xy = rng.normal(0.0, 20.0, (n, 2)) * rng.choice([0.2, 1.0, 4.0], size=(n, 1))
    xy[rng.random(n) < 0.05] = xy[0]  # exact repeats
    effects[sal] = np.column_stack([xy[sal], np.ones(sal.sum())])
    return effects


@pytest.mark.parametrize("n,every_step", [(1, False), (60, False), (700, False), (250, True)])
def test_incremental_evaluation_equals_from_scratch_bit_for_bit(rng, n, every_step):
    effects = _clustered_effects(rng, n)
    ticks = np.arange(1, n + 1) if every_step else ev.evaluation_ticks(n)
    sal = salient(effects[:, 2])
    # union_area is the plain from-scratch computation: the incremental path must equal it exactly
    scratch = [ev.union_area(effects[:t][sal[:t], :2], 12.5) for t in ticks]
    np.testing.assert_array_equal(ev.coverage(effects, ticks), scratch)
    goals = ev.test_goals(S, 150, 2)
    errors, rows = ev.nearest_neighbour_errors(effects, goals, ticks)
    ref_errors, ref_rows = _reference_nearest_errors(effects, goals, ticks)
    np.testing.assert_array_equal(rows, ref_rows)
    np.testing.assert_array_equal(errors, ref_errors)


def test_ticks_must_increase():
    effects = np.ones((10, 3))
    with pytest.raises(ev.ReuseError, match="must increase"):
        ev.coverage(effects, [5, 3])
    with pytest.raises(ev.ReuseError, match="must increase"):
        ev.nearest_neighbour_errors(effects, ev.test_goals(S, 5, 0), [5, 3])


def test_coverage_counts_only_salient_effects():
    effects = np.array([[50.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(ev.coverage(effects, [1, 2, 3]), [0.0, np.pi * 12.5**2, np.pi * 12.5**2])


@pytest.mark.slow
def test_reexecuting_the_neighbours_gives_the_same_errors_on_the_real_scene(tasks):
    env = SimEnvironment(tasks["cube"])
    steps = explore(env, ExplorationParams(n=60, k_boot=40), seed=3)
    effects = np.array([s.effect for s in steps])
    commands = np.array([s.command for s in steps])
    assert effects[:, 2].sum() >= 2  # some contact, so the check is not only about null effects
    goals = ev.test_goals(env.sensory_bounds, 150, ev.test_goal_seed("cube"))
    out = ev.evaluate(effects, goals)
    again = ev.reexecute_errors(SimEnvironment(tasks["cube"]), commands, goals, out["rows"])
    np.testing.assert_array_equal(again, out["errors"])


def test_signed_zeros_are_one_centre():
    """(0, -0.0) and (0, 0.0) are one centre in both computations, whichever comes first (found
    by review: np.unique's sort kept either, and the arcs differed in the last bit)."""
    xy = [[600, 900], [700, -700], [500, -600], [2000, 1900], [0.0, 0.0], [700, -500], [0.5, 0.0],
          [0.0, -0.0], [0.0, -0.0], [0.0, 0.0], [0.0, -0.0], [0.0, 0.0], [900, -900], [2500, -1600],
          [0.0, 0.0], [1300, -1100], [0.0, -0.0]]
    effects = np.column_stack([np.array(xy, float), np.ones(len(xy))])
    ticks = np.arange(1, len(xy) + 1)
    scratch = [ev.union_area(effects[:t, :2], 12.5) for t in ticks]
    assert ev.coverage(effects, ticks).tobytes() == np.array(scratch).tobytes()
    flipped = [ev.union_area(np.where(effects[:t, :2] == 0, -0.0, effects[:t, :2]), 12.5) for t in ticks]
    assert np.array(flipped).tobytes() == np.array(scratch).tobytes()
