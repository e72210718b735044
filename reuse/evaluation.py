"""Evaluation (paper V-C, docs/method.md section 5): e(t) over a fixed test set, and coverage.

* Test set E: 150 goals uniform in the (dx, dy) box of S with saliency 1, drawn from a seed
  derived from the task name, so every run of a task meets the same goals. They are stored in
  the evaluation file's metadata.
* e(t): the test inverse model is nearest neighbour over the first t observations (in the
  raw sensory space, saliency included); e(t) is the mean over E of ||f(g(y)) - y||. In a
  deterministic scene f(g(y)) is the recorded effect of the neighbour, so no re-execution is
  needed; ``reexecute_errors`` runs the environment on the neighbour's command to prove it.
  Adding observations can only shrink each goal's nearest distance, so e(t) never increases.
* Coverage: the exact area of the union of discs of radius 12.5 mm around the (dx, dy) of
  the salient effects so far (boundary arcs not inside another disc, integrated with Green's
  theorem), at the same ticks.

Both are incremental over the ticks and give the values of a computation from scratch at every
tick bit for bit (tested): e(t) keeps each goal's running nearest distance, and coverage keeps
each disc's boundary integral, recomputing at a tick only the discs within 2 r of a new one
that still have an uncovered arc (the others' arcs cannot change) and summing in the same order.
"""

from __future__ import annotations

import hashlib

import numpy as np

from .errors import ReuseError
from .profiling import timed_function
from .salience import salient as is_salient

N_TEST_GOALS = 150
COVERAGE_RADIUS_MM = 12.5


def evaluation_ticks(n: int) -> np.ndarray:
    """1-5, 10, 15, 20, then every 25 up to n (and n itself, when it is not on that grid)."""
    ticks = [t for t in (1, 2, 3, 4, 5, 10, 15, 20) if t <= n] + list(range(25, n + 1, 25))
    if n >= 1 and ticks[-1] != n:
        ticks.append(n)
    return np.array(ticks, dtype=np.int64)


def test_goal_seed(task_name: str) -> int:
    """A stable seed per task name (independent of PYTHONHASHSEED and platform)."""
    return int.from_bytes(hashlib.sha256(f"reuse-test-goals:{task_name}".encode()).digest()[:8], "little")


def test_goals(sensory_bounds, n: int = N_TEST_GOALS, seed: int = 0) -> np.ndarray:
    """(n, 3) goals uniform in the (dx, dy) box, saliency 1."""
    b = np.asarray(sensory_bounds, dtype=float)
    rng = np.random.default_rng(seed)
    xy = rng.uniform(b[:2, 0], b[:2, 1], size=(int(n), 2))
    return np.column_stack([xy, np.ones(int(n))])


def nearest_neighbour_errors(effects, goals, ticks) -> tuple[np.ndarray, np.ndarray]:
    """(errors (len(ticks), m), neighbour rows (len(ticks), m)) of the NN test inverse model."""
    effects = np.asarray(effects, dtype=float)
    goals = np.asarray(goals, dtype=float)
    ticks = np.asarray(ticks, dtype=np.int64)
    if effects.ndim != 2 or effects.shape[1] != goals.shape[1]:
        raise ReuseError(f"effects have shape {effects.shape}, expected (n, {goals.shape[1]})")
    if ticks.size and (ticks.min() < 1 or ticks.max() > len(effects)):
        raise ReuseError(f"evaluation ticks must lie in 1..{len(effects)}, got {ticks.min()}..{ticks.max()}")
    m = goals.shape[0]
    errors = np.empty((ticks.size, m))
    rows = np.empty((ticks.size, m), dtype=np.int64)
    best = np.full(m, np.inf)
    best_row = np.zeros(m, dtype=np.int64)
    done = 0
    for i, t in enumerate(ticks):
        if t > done:  # the new observations' block; first row on ties, as argmin over all
            d = np.sqrt(((goals[:, None, :] - effects[None, done:t, :]) ** 2).sum(-1))
            j = np.argmin(d, axis=1)
            dj = d[np.arange(m), j]
            better = dj < best
            best[better], best_row[better] = dj[better], j[better] + done
            done = t
        elif t < done:
            raise ReuseError(f"evaluation ticks must increase, got {ticks.tolist()}")
        errors[i], rows[i] = best, best_row
    return errors, rows


def reexecute_errors(env, commands, goals, rows) -> np.ndarray:
    """Errors (len(ticks), m) from executing each neighbour's command again (each row once)."""
    commands = np.asarray(commands, dtype=float)
    goals = np.asarray(goals, dtype=float)
    effects = {}
    for r in np.unique(rows):
        effects[int(r)] = np.asarray(env.execute(commands[r]).effect, dtype=float)
    out = np.empty(rows.shape)
    for i in range(rows.shape[0]):
        got = np.array([effects[int(r)] for r in rows[i]])
        out[i] = np.sqrt(((got - goals) ** 2).sum(-1))
    return out


def _arc_integral(c: np.ndarray, i: int, r: float) -> tuple[float, bool]:
    """Green's integral over the arcs of disc i (of the sorted distinct centres c) that lie in
    no other disc, i.e. disc i's share of the union's area; and whether any such arc is left
    (a disc covered all round stays covered as discs are added)."""
    two_pi = 2.0 * np.pi
    delta = c - c[i]
    dist = np.hypot(delta[:, 0], delta[:, 1])
    near = (dist < 2.0 * r) & (dist > 0)
    if near.any():
        phi = np.arctan2(delta[near, 1], delta[near, 0])
        half = np.arccos(dist[near] / (2.0 * r))
        lo = np.mod(phi - half, two_pi)
        hi = lo + 2.0 * half
        # covered intervals on [0, 2 pi): split the ones that wrap
        wrap = hi > two_pi
        lo = np.concatenate([lo, np.zeros(wrap.sum())])
        hi = np.concatenate([np.minimum(hi, two_pi), hi[wrap] - two_pi])
        order = np.argsort(lo)
        lo, hi = lo[order], hi[order]
        reach = np.maximum.accumulate(hi)
        # uncovered gaps: before the first interval, between, after the last
        starts = np.concatenate([[0.0], reach])
        ends = np.concatenate([lo, [two_pi]])
        keep = ends > starts
        a, b = starts[keep], ends[keep]
    else:
        a, b = np.array([0.0]), np.array([two_pi])
    cx, cy = c[i]
    share = 0.5 * np.sum(r * r * (b - a) + cx * r * (np.sin(b) - np.sin(a)) - cy * r * (np.cos(b) - np.cos(a)))
    return share, a.size > 0


def _within(c: np.ndarray, x: float, r: float) -> slice:
    """Rows of c (sorted by x first) whose x lies within 2 r of x: every disc that can meet a
    disc centred at x, in c's order."""
    return slice(int(np.searchsorted(c[:, 0], x - 2.0 * r, "left")),
                 int(np.searchsorted(c[:, 0], x + 2.0 * r, "right")))


def union_area(centres, r: float) -> float:
    """Exact area of the union of discs of radius r (Green's theorem over uncovered arcs)."""
    c = np.unique(np.asarray(centres, dtype=float).reshape(-1, 2), axis=0)
    shares = np.empty(len(c))
    for i in range(len(c)):
        band = _within(c, c[i, 0], r)  # the other rows are not near disc i: same arcs, fewer rows
        shares[i] = _arc_integral(c[band], i - band.start, r)[0]
    return float(np.cumsum(shares)[-1]) if len(c) else 0.0


def coverage(effects, ticks, radius_mm: float = COVERAGE_RADIUS_MM) -> np.ndarray:
    """Union area (mm^2) of discs around the salient (dx, dy) among the first t effects."""
    effects = np.asarray(effects, dtype=float)
    r = float(radius_mm)
    salient = is_salient(effects[:, 2])
    seen: set = set()
    centres = np.empty((0, 2))  # distinct centres so far, in order of arrival
    shares = np.empty(0)  # each one's arc integral among the discs so far
    uncovered = np.empty(0, dtype=bool)  # has it any arc outside the other discs?
    out, done = [], 0
    for t in np.asarray(ticks, dtype=np.int64):
        if t < done:
            raise ReuseError(f"evaluation ticks must increase, got {np.asarray(ticks).tolist()}")
        new = []
        for xy in effects[done:t][salient[done:t], :2]:
            key = (float(xy[0]), float(xy[1]))
            if key not in seen:
                seen.add(key)
                new.append(xy)
        done = int(t)
        if new:
            first = len(centres)
            centres = np.concatenate([centres, np.array(new)])
            shares = np.concatenate([shares, np.zeros(len(new))])
            uncovered = np.concatenate([uncovered, np.ones(len(new), dtype=bool)])
            order = np.lexsort((centres[:, 1], centres[:, 0]))  # np.unique's row order
            c = centres[order]
            rank = np.empty(len(order), dtype=np.int64)
            rank[order] = np.arange(len(order))
            # the new discs, and their neighbours that still have an uncovered arc
            redo = set()
            for k in rank[first:]:
                band = _within(c, c[k, 0], r)
                near = np.hypot(c[band, 0] - c[k, 0], c[band, 1] - c[k, 1]) < 2.0 * r
                redo.update((band.start + np.flatnonzero(near)).tolist())
            for k in sorted(redo):
                if uncovered[order[k]]:
                    band = _within(c, c[k, 0], r)
                    shares[order[k]], uncovered[order[k]] = _arc_integral(c[band], k - band.start, r)
            # the same sum, in the same order, as from scratch
            total = float(np.cumsum(shares[order])[-1])
        out.append(total if len(centres) else 0.0)
    return np.array(out)


@timed_function("evaluation")
def evaluate(effects, goals, ticks=None, radius_mm: float = COVERAGE_RADIUS_MM) -> dict:
    """{"t", "error_mean", "error_median", "coverage_mm2", "rows"} for one run's effects."""
    effects = np.asarray(effects, dtype=float)
    ticks = evaluation_ticks(len(effects)) if ticks is None else np.asarray(ticks, dtype=np.int64)
    errors, rows = nearest_neighbour_errors(effects, goals, ticks)
    return {"t": ticks, "error_mean": errors.mean(1), "error_median": np.median(errors, 1),
            "coverage_mm2": coverage(effects, ticks, radius_mm), "rows": rows, "errors": errors}
