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
tick bit for bit (tested): e(t) keeps each goal's running nearest distance; coverage keeps each
disc's uncovered arcs and their boundary integral, finds a new disc's arcs among the discs in the
cells around it, subtracts the new discs' arcs from the old discs that still have arcs left, and
sums in the same order. The work per new disc no longer grows with the run's length.
"""

from __future__ import annotations

import hashlib

import numpy as np

from .errors import ReuseError
from .profiling import timed_function
from .files.safefile import check_memory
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


def evaluation_bytes(n_goals: int, n_effects: int) -> int:
    """An upper estimate of the memory an evaluation of `n_goals` over `n_effects` takes, in bytes."""
    ticks = evaluation_ticks(n_effects)
    block = int(np.diff(ticks, prepend=0).max()) if ticks.size else 0
    # per goal: e(t) and the neighbour rows at every tick; one block of distances and the
    # temporaries of its sum; the goal itself, as a list and as JSON in the file's metadata
    return int(n_goals) * (16 * ticks.size + 64 * block + 400)


def check_size(n_goals: int, n_effects: int, what: str | None = None) -> None:
    """Refuse an evaluation that could not fit in this machine's memory, before any work."""
    check_memory(evaluation_bytes(n_goals, n_effects), what or f"an evaluation of {n_goals} test goals")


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


TWO_PI = 2.0 * np.pi


def _share(cx: float, cy: float, a: np.ndarray, b: np.ndarray, r: float) -> float:
    """Green's integral over the uncovered arcs (a, b) of the disc centred at (cx, cy)."""
    return 0.5 * np.sum(r * r * (b - a) + cx * r * (np.sin(b) - np.sin(a)) - cy * r * (np.cos(b) - np.cos(a)))


def _covered(dx: np.ndarray, dy: np.ndarray, dist: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
    """Arc (lo, hi) of a disc covered by each other disc at offset (dx, dy), 0 < dist < 2 r."""
    phi = np.arctan2(dy, dx)
    half = np.arccos(dist / (2.0 * r))
    lo = np.mod(phi - half, TWO_PI)
    return lo, lo + 2.0 * half


def _arc_integral(c: np.ndarray, i: int, r: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Disc i's share of the union's area (of the sorted distinct centres c): the Green's
    integral over its arcs that lie in no other disc; and those arcs (a, b), ascending."""
    delta = c - c[i]
    dist = np.hypot(delta[:, 0], delta[:, 1])
    near = (dist < 2.0 * r) & (dist > 0)
    if near.any():
        lo, hi = _covered(delta[near, 0], delta[near, 1], dist[near], r)
        # covered intervals on [0, 2 pi): split the ones that wrap
        wrap = hi > TWO_PI
        lo = np.concatenate([lo, np.zeros(wrap.sum())])
        hi = np.concatenate([np.minimum(hi, TWO_PI), hi[wrap] - TWO_PI])
        order = np.argsort(lo)
        lo, hi = lo[order], hi[order]
        reach = np.maximum.accumulate(hi)
        # uncovered gaps: before the first interval, between, after the last
        starts = np.concatenate([[0.0], reach])
        ends = np.concatenate([lo, [TWO_PI]])
        keep = ends > starts
        a, b = starts[keep], ends[keep]
    else:
        a, b = np.array([0.0]), np.array([TWO_PI])
    return _share(c[i, 0], c[i, 1], a, b, r), a, b


def _subtract(gaps: list, lo: float, hi: float) -> list:
    """The open gaps (a, b), ascending, less the closed arc [lo, hi]. Every endpoint is one of
    the arcs' own, so the gaps are those _arc_integral finds among all the discs, bit for bit."""
    out = []
    for a, b in gaps:
        if hi <= a or lo >= b:
            out.append((a, b))
            continue
        if lo > a:
            out.append((a, lo))
        if hi < b:
            out.append((hi, b))
    return out


def _within(c: np.ndarray, x: float, r: float) -> slice:
    """Rows of c (sorted by x first) whose x lies within 2 r of x: every disc that can meet a
    disc centred at x, in c's order."""
    return slice(int(np.searchsorted(c[:, 0], x - 2.0 * r, "left")),
                 int(np.searchsorted(c[:, 0], x + 2.0 * r, "right")))


def union_area(centres, r: float) -> float:
    """Exact area of the union of discs of radius r (Green's theorem over uncovered arcs)."""
    # + 0.0 turns -0.0 into 0.0: one centre, whichever of the two np.unique would keep
    c = np.unique(np.asarray(centres, dtype=float).reshape(-1, 2) + 0.0, axis=0)
    shares = np.empty(len(c))
    for i in range(len(c)):
        band = _within(c, c[i, 0], r)  # the other rows are not near disc i: same arcs, fewer rows
        shares[i] = _arc_integral(c[band], i - band.start, r)[0]
    return float(np.cumsum(shares)[-1]) if len(c) else 0.0


class _Cells:
    """Disc ids by square cells of side a little over 2 r: every disc that can meet a disc lies
    in the 3 x 3 cells around its own."""

    def __init__(self, r: float):
        self.side = 2.0 * r * (1.0 + 1e-6)  # the margin keeps the rounding of x / side out of play
        self.ids: dict = {}

    def cell(self, x: float, y: float) -> tuple[int, int]:
        return int(np.floor(x / self.side)), int(np.floor(y / self.side))

    def add(self, ident: int, x: float, y: float) -> None:
        self.ids.setdefault(self.cell(x, y), set()).add(ident)

    def discard(self, ident: int, x: float, y: float) -> None:
        self.ids[self.cell(x, y)].discard(ident)

    def around(self, x: float, y: float) -> list:
        cx, cy = self.cell(x, y)
        return [k for i in (cx - 1, cx, cx + 1) for j in (cy - 1, cy, cy + 1) for k in self.ids.get((i, j), ())]


def coverage(effects, ticks, radius_mm: float = COVERAGE_RADIUS_MM) -> np.ndarray:
    """Union area (mm^2) of discs around the salient (dx, dy) among the first t effects.

    Incremental, and equal bit for bit to union_area at every tick (tested): a new disc's arcs
    are found among all the discs near it; a disc with arcs left has the new discs' arcs
    subtracted from its gaps; a disc covered all round stays so and is not looked at again;
    the shares are summed in union_area's order.
    """
    effects = np.asarray(effects, dtype=float)
    r = float(radius_mm)
    salient = is_salient(effects[:, 2])
    seen: set = set()
    xs, ys, shares = [], [], []  # per distinct centre, in order of arrival
    gaps: dict = {}  # the uncovered arcs of each disc that has any
    every, open_ = _Cells(r), _Cells(r)
    X, Y = np.empty(0), np.empty(0)  # the same, as arrays
    out, done, total = [], 0, 0.0
    for t in np.asarray(ticks, dtype=np.int64):
        if t < done:
            raise ReuseError(f"evaluation ticks must increase, got {np.asarray(ticks).tolist()}")
        first = len(xs)
        for x, y in (effects[done:t][salient[done:t], :2] + 0.0).tolist():  # -0.0 as in union_area
            if (x, y) not in seen:
                seen.add((x, y))
                every.add(len(xs), x, y)
                xs.append(x)
                ys.append(y)
                shares.append(0.0)
        done = int(t)
        if len(xs) > first:
            X, Y = np.concatenate([X, xs[len(X):]]), np.concatenate([Y, ys[len(Y):]])
            changed = set()
            for j in range(first, len(xs)):  # the new discs cover arcs of the open old ones
                old = np.array([k for k in open_.around(xs[j], ys[j]) if k < first], dtype=np.int64)
                if old.size == 0:
                    continue
                dx, dy = xs[j] - X[old], ys[j] - Y[old]
                dist = np.hypot(dx, dy)
                near = (dist < 2.0 * r) & (dist > 0)
                lo, hi = _covered(dx[near], dy[near], dist[near], r)
                for k, l, h in zip(old[near].tolist(), lo.tolist(), hi.tolist()):
                    g = _subtract(gaps[k], l, min(h, TWO_PI))
                    if h > TWO_PI:
                        g = _subtract(g, 0.0, h - TWO_PI)
                    if g != gaps[k]:  # an arc inside the covered part changes nothing
                        gaps[k] = g
                        changed.add(k)
            for k in changed:
                a, b = np.array([g[0] for g in gaps[k]]), np.array([g[1] for g in gaps[k]])
                shares[k] = _share(X[k], Y[k], a, b, r)
                if not gaps[k]:
                    del gaps[k]
                    open_.discard(k, xs[k], ys[k])
            for j in range(first, len(xs)):  # each new disc among all the discs near it, in c's order
                rows = np.array(every.around(xs[j], ys[j]), dtype=np.int64)
                rows = rows[np.lexsort((Y[rows], X[rows]))]
                shares[j], a, b = _arc_integral(np.column_stack([X[rows], Y[rows]]),
                                                int(np.flatnonzero(rows == j)[0]), r)
                if a.size:
                    gaps[j] = list(zip(a.tolist(), b.tolist()))
                    open_.add(j, xs[j], ys[j])
            # the same sum, in the same order, as union_area
            total = float(np.cumsum(np.array(shares)[np.lexsort((Y, X))])[-1])
        out.append(total)
    return np.array(out)


@timed_function("evaluation")
def evaluate(effects, goals, ticks=None, radius_mm: float = COVERAGE_RADIUS_MM) -> dict:
    """{"t", "error_mean", "error_median", "coverage_mm2", "rows"} for one run's effects."""
    effects = np.asarray(effects, dtype=float)
    check_size(len(goals), len(effects))
    ticks = evaluation_ticks(len(effects)) if ticks is None else np.asarray(ticks, dtype=np.int64)
    errors, rows = nearest_neighbour_errors(effects, goals, ticks)
    return {"t": ticks, "error_mean": errors.mean(1), "error_median": np.median(errors, 1),
            "coverage_mm2": coverage(effects, ticks, radius_mm), "rows": rows, "errors": errors}
