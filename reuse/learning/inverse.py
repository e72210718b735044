"""Inverse models (docs/method.md section 5).

* ``LBFGSBInverse``: minimise ||y_goal - LWLR(x)|| over [0, 1]^d with L-BFGS-B, started at
  the command of the observation whose effect is nearest to the goal (paper IV-A.2), with the
  original stopping rules (maxiter 500, ftol 1e-5, gtol 1e-3). The original setup used
  finite-difference gradients (scipy's 2-point scheme: 27 evaluations per gradient); the
  default here is the exact Jacobian of the LWLR prediction for the current neighbour set
  (LWLRForwardModel.predict_with_jacobian). The objective is the squared error by default:
  the same minimiser as the norm but smooth at the goal, and what the explauto lineage of
  the original code minimises; ``objective="norm"`` gives the literal form. The line-search
  budget is 5 (see MAXLS). benchmarks/bench_learning.py compares the variants on the real
  scene at n = 1000 (cube run, 40 goals, one core): median 2.4 ms per goal for the default
  against 163 ms with finite differences and 711 ms with finite differences on a plain
  reference LWLR, with a reach error (executing the inferred command) of 81 mm against 84 mm
  and 82 mm. (Executing the nearest neighbour's command unchanged reaches 27 mm: on this
  chaotic push scene the LWLR's smooth local model does not predict what small command
  changes do; goal babbling therefore explores around known commands.)
  The saliency residual is multiplied by ``saliency_weight`` (default 1000, see
  SALIENCY_WEIGHT) in the value and the gradient; effects stay on the 0/1 saliency scale.
* ``nearest_effect_index``: the observation whose effect is nearest to a goal; the L-BFGS-B
  start and the nn-mutate learner use it, and the evaluation's test inverse model (paper V-C,
  reuse/evaluation.py, incremental over the ticks) is tested to pick the same rows.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import ReuseError
from ..profiling import timed_function

if TYPE_CHECKING:  # scipy loads when a run needs it: the CLI reads the defaults below for every stage
    from .lwlr import LWLRForwardModel

GRADIENTS = ("analytic", "finite-difference")
OBJECTIVES = ("squared", "norm")
# Line-search evaluations per iteration. The original setup left scipy's 20. The LWLR surface
# jumps wherever the k-nearest set changes (the k-th neighbour enters with weight ~exp(-1)), a
# line search cannot satisfy the Wolfe conditions across a jump and spent all 20: ~110
# evaluations per goal at n = 1000 on a real cube run. With 5: ~24 evaluations, 2.4 ms instead
# of 10 ms per goal, and the same reach error on the real scene (benchmarks/bench_learning.py).
MAXLS = 5
# The original code put saliency on a 0/1000 scale next to displacements in mm, so losing contact
# costs as much as a metre of displacement error. With a 0/1 residual L-BFGS-B trades contact
# away for a few mm of displacement (goal babbling then touches the ball in ~55 % of steps
# instead of the paper's > 85 %, section VI-B2). Only the learner's residual is weighted.
SALIENCY_WEIGHT = 1000.0


def nearest_effect_index(effects: np.ndarray, goal: np.ndarray) -> int:
    """Row of ``effects`` nearest (Euclidean, raw units) to ``goal``; first one on ties."""
    d = effects - goal
    return int(np.argmin(np.einsum("ij,ij->i", d, d)))


class LBFGSBInverse:
    """Goal -> motor command through an LWLR forward model."""

    def __init__(self, model: LWLRForwardModel, maxiter: int = 500, ftol: float = 1e-5,
                 gtol: float = 1e-3, gradient: str = "analytic", objective: str = "squared",
                 maxls: int = MAXLS, saliency_weight: float = SALIENCY_WEIGHT):
        if gradient not in GRADIENTS:
            raise ReuseError(f"inverse gradient {gradient!r}, expected one of {', '.join(GRADIENTS)}")
        if objective not in OBJECTIVES:
            raise ReuseError(f"inverse objective {objective!r}, expected one of {', '.join(OBJECTIVES)}")
        self.objective = objective
        self.model = model
        self.maxiter, self.ftol, self.gtol, self.maxls = int(maxiter), float(ftol), float(gtol), int(maxls)
        self.gradient = gradient
        if not (np.isfinite(saliency_weight) and saliency_weight > 0):
            raise ReuseError(f"inverse saliency_weight {saliency_weight!r}, expected a positive number")
        self.saliency_weight = float(saliency_weight)
        self.last_result = None

    def _objective(self, goal):
        model = self.model
        squared = self.objective == "squared"
        # residual weights (1, 1, w) for (dx, dy, saliency); x * 1.0 is exact, so w = 1 is the
        # unweighted objective bit for bit
        weights = np.ones(goal.shape[0])
        weights[-1] = self.saliency_weight

        def f(qn):
            r = (goal - model.predict_normalised(qn)) * weights
            e2 = float(r @ r)
            return 0.5 * e2 if squared else np.sqrt(e2)

        def f_and_grad(qn):
            pred, jac = model.predict_with_jacobian(qn)
            r = (goal - pred) * weights
            rw = r * weights  # d r / d pred = -diag(weights)
            if squared:
                return 0.5 * float(r @ r), -(rw @ jac)
            e = float(np.sqrt(r @ r))
            if e == 0.0:
                return 0.0, np.zeros_like(qn)
            return e, -(rw @ jac) / e

        return f if self.gradient == "finite-difference" else f_and_grad

    def infer_normalised(self, goal) -> np.ndarray:
        goal = np.asarray(goal, dtype=float)
        model = self.model
        if model.n == 0:
            raise ReuseError("inverse model has no observations")
        start = model.X_normalised[nearest_effect_index(model.Y, goal)].copy()
        from .lbfgsb import minimize_box  # scipy's routine without minimize's wrapping

        res = minimize_box(self._objective(goal), start, 0.0, 1.0, self.maxiter, self.ftol, self.gtol, self.maxls,
                           gradient=self.gradient == "analytic")
        self.last_result = res
        return np.clip(res.x, 0.0, 1.0)

    @timed_function("inverse")
    def infer(self, goal) -> np.ndarray:
        """Raw motor command (d,) expected to produce ``goal``."""
        return self.model.denormalise(self.infer_normalised(goal))
