"""EXPLORE (paper Algorithm 1, docs/method.md section 1), and the loop REUSE shares with it.

For t in 0..n-1: if t < K_boot or RANDOM() >= p_goal, motor babbling (or, in REUSE, reuse
babbling with probability p_transfer); otherwise goal babbling. Goal babbling draws a goal
uniformly in S with probability p_random (strategy "goal-random"), else uniformly in one of the
grid cells holding a salient observed effect ("goal-cell"); the goal's saliency is always 1 and
the command is the learner's inverse (reuse.learning.learners; by default L-BFGS-B on the LWLR
forward model). Before any salient effect exists there is no cell to pick, so such a step falls
back to a random goal and is recorded as "goal-random" (what actually happened). The
nn-mutate learner draws its mutation after the goal, from the same generator.

All randomness comes from one numpy Generator, drawn in a fixed order per step: the p_goal
draw (only when t >= K_boot), then the p_transfer draw (REUSE, motor steps only), then the
strategy's own draws. Resuming restores the generator's state from the journal.
"""

from __future__ import annotations

import bisect
from dataclasses import asdict, dataclass, fields

import numpy as np

from ..errors import ConfigError
from ..learning.inverse import GRADIENTS, MAXLS, OBJECTIVES, SALIENCY_WEIGHT
from ..learning.learners import LEARNERS, make_learner
from ..learning.nn_mutate import MUTATION
from ..salience import salient
from .abandon import AbandonRule
from .grid import SensoryGrid
from .step import Step

# parameters that only REUSE uses (left out of an EXPLORE run's parameters)
REUSE_ONLY = ("p_transfer", "abandon", "abandon_window", "abandon_min_salient_fraction")


@dataclass(frozen=True)
class ExplorationParams:
    """Every parameter of docs/method.md section 1 and 5 that shapes a run; defaults are the paper's."""

    n: int = 1000
    k_boot: int = 300
    p_goal: float = 0.9
    p_random: float = 0.8
    p_transfer: float = 0.5  # REUSE only
    grid_cells: int = 20
    saliency_cells: int = 2
    lwlr_k: int | None = None  # None: 2 d + 1
    inverse_maxiter: int = 500
    inverse_ftol: float = 1e-5
    inverse_gtol: float = 1e-3
    inverse_gradient: str = "analytic"
    inverse_objective: str = "squared"
    inverse_maxls: int = MAXLS
    saliency_weight: float = SALIENCY_WEIGHT  # of the inverse objective's saliency residual
    learner: str = "lwlr-lbfgsb"  # a key of reuse.learning.learners.LEARNERS
    mutation: float = MUTATION  # nn-mutate: perturbation half-width, fraction of each range
    abandon: bool = False  # REUSE only: stop reuse babbling when it proves unproductive
    abandon_window: int = 30
    abandon_min_salient_fraction: float = 0.1

    def __post_init__(self):
        for name in ("n", "grid_cells", "saliency_cells", "inverse_maxiter", "inverse_maxls", "abandon_window"):
            if int(getattr(self, name)) < 1:
                raise ConfigError(f"parameter '{name}' is {getattr(self, name)!r}, expected an integer >= 1")
        if self.k_boot < 0:
            raise ConfigError(f"parameter 'k_boot' is {self.k_boot!r}, expected an integer >= 0")
        for name in ("p_goal", "p_random", "p_transfer", "mutation", "abandon_min_salient_fraction"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ConfigError(f"parameter '{name}' is {v!r}, expected a number in [0, 1]")
        if self.lwlr_k is not None and self.lwlr_k < 1:
            raise ConfigError(f"parameter 'lwlr_k' is {self.lwlr_k!r}, expected an integer >= 1 or none")
        for name in ("inverse_ftol", "inverse_gtol", "saliency_weight"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ConfigError(f"parameter '{name}' is {getattr(self, name)!r}, expected a positive number")
        if self.inverse_objective not in OBJECTIVES:
            raise ConfigError(f"parameter 'inverse_objective' is {self.inverse_objective!r}, expected one of "
                              f"{list(OBJECTIVES)}")
        if self.learner not in LEARNERS:
            raise ConfigError(f"parameter 'learner' is {self.learner!r}, expected one of {list(LEARNERS)}")
        if self.inverse_gradient not in GRADIENTS:
            raise ConfigError(f"parameter 'inverse_gradient' is {self.inverse_gradient!r}, expected one of "
                              f"{list(GRADIENTS)}")

    def to_dict(self, kind: str = "reuse") -> dict:
        d = asdict(self)
        if kind == "explore":
            for name in REUSE_ONLY:
                d.pop(name)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "ExplorationParams":
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in known})


def motor_babbling(rng: np.random.Generator, motor_bounds: np.ndarray) -> np.ndarray:
    """A command drawn uniformly in the motor box M."""
    return rng.uniform(motor_bounds[:, 0], motor_bounds[:, 1])


def goal_babbling(rng: np.random.Generator, p_random: float, sensory_bounds: np.ndarray,
                  grid: SensoryGrid, salient_cells: list) -> tuple[str, np.ndarray]:
    """(strategy, goal): a goal uniform in S, or uniform in a random salient cell; saliency 1."""
    if rng.random() < p_random or not salient_cells:
        xy = rng.uniform(sensory_bounds[:2, 0], sensory_bounds[:2, 1])
        strategy = "goal-random"
    else:
        cell = salient_cells[rng.integers(len(salient_cells))]
        xy = grid.sample(rng, np.unravel_index(cell, tuple(grid.cells)))
        strategy = "goal-cell"
    return strategy, np.array([xy[0], xy[1], 1.0])


class Explorer:
    """State of one EXPLORE / REUSE run: observations, forward and inverse models, bins."""

    def __init__(self, env, params: ExplorationParams, rng: np.random.Generator, bins=None):
        self.env = env
        self.params = params
        self.rng = rng
        self.bins = bins
        self.motor_bounds = np.asarray(env.motor_bounds, dtype=float)
        self.sensory_bounds = np.asarray(env.sensory_bounds, dtype=float)
        self.learner = make_learner(params, self.motor_bounds, rng)
        self.abandon = AbandonRule(params.abandon_window, params.abandon_min_salient_fraction) \
            if params.abandon and bins is not None else None
        # goal cells: the cells of the (dx, dy) grid that hold a salient effect
        self.goal_grid = SensoryGrid(self.sensory_bounds[:2], [params.grid_cells] * 2)
        self.salient_cells: list[int] = []  # sorted flat ids, so draws do not depend on history
        self.steps: list[Step] = []

    @property
    def t(self) -> int:
        return len(self.steps)

    def observe(self, step: Step) -> None:
        """Add one interaction (also used to replay a journal on resume)."""
        if step.t != self.t:
            raise ValueError(f"step t={step.t} arrives at position {self.t}")
        self.steps.append(step)
        self.learner.observe(step.command, step.effect)
        if salient(step.effect[2]):
            cell = int(self.goal_grid.flat(self.goal_grid.index(step.effect[:2])))
            i = bisect.bisect_left(self.salient_cells, cell)
            if i == len(self.salient_cells) or self.salient_cells[i] != cell:
                self.salient_cells.insert(i, cell)
        if step.strategy == "reuse" and self.bins is not None:
            self.bins.remove(step.source_row)
        if self.abandon is not None:
            self.abandon.observe(step.t, step.strategy, step.effect)

    @property
    def reuse_abandoned_at(self) -> int | None:
        """The first step at which reuse babbling was switched off, or None."""
        return None if self.abandon is None else self.abandon.stopped_at

    def choose(self) -> tuple[str, np.ndarray, np.ndarray | None, int | None, np.ndarray | None]:
        """(strategy, command, goal, source_row, prediction) for the next step.

        ``prediction`` is the forward model's effect for the chosen command (goal babbling only),
        so a run file shows how wrong the model was, step by step."""
        p, rng = self.params, self.rng
        # with no observation yet (K_boot = 0) there is no model to invert: motor babbling
        if self.t < p.k_boot or self.t == 0 or rng.random() >= p.p_goal:
            p_transfer = 0.0 if self.reuse_abandoned_at is not None else p.p_transfer
            if self.bins is not None and rng.random() < p_transfer:
                drawn = self.bins.draw(rng)  # reuse babbling
                if drawn is not None:
                    command, source_row = drawn
                    return "reuse", command, None, source_row, None
            return "motor", motor_babbling(rng, self.motor_bounds), None, None, None
        strategy, goal = goal_babbling(rng, p.p_random, self.sensory_bounds, self.goal_grid, self.salient_cells)
        command, prediction = self.learner.infer(goal)
        return strategy, command, goal, None, prediction

    def step(self) -> Step:
        strategy, command, goal, source_row, prediction = self.choose()
        record = bool(getattr(self.env, "records_marker_paths", False))
        outcome = self.env.execute(command, record=record) if record else self.env.execute(command)
        marker = None
        if record and outcome.recording is not None:
            rec = outcome.recording
            m = np.asarray(rec.marker_mm, dtype=float)
            marker = {"time_s": np.asarray(rec.time_s, float).tolist(), "x": m[:, 0].tolist(),
                      "y": m[:, 1].tolist(), "z": m[:, 2].tolist()}
        step = Step(t=self.t, strategy=strategy, command=np.asarray(command, dtype=float),
                    effect=np.asarray(outcome.effect, dtype=float).copy(), truncated=bool(outcome.truncated),
                    goal=goal, source_row=source_row, marker=marker, prediction=prediction)
        self.observe(step)
        return step

    def run(self, on_step=None) -> list[Step]:
        """Run to n interactions; ``on_step(step, explorer)`` after each (journal, progress)."""
        while self.t < self.params.n:
            step = self.step()
            if on_step is not None:
                on_step(step, self)
        return self.steps


def explore(env, params: ExplorationParams = ExplorationParams(), seed: int = 0, on_step=None) -> list[Step]:
    """EXPLORE(A, K_boot, p_goal, p_random): the exploration trajectory as Step records."""
    return Explorer(env, params, np.random.default_rng(seed)).run(on_step)
