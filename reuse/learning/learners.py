"""The learner interface of EXPLORE and REUSE, and the learners a config can name.

A learner holds a forward model (``predict``: command -> expected effect) and an inverse model
(``infer``: goal -> command), and learns from every interaction (``observe``). Goal babbling
calls ``infer`` and records the effect the learner expects of the command it chose. A new
learner is one module with a class of this shape, plus its entry in LEARNERS (the value of
``learner.kind`` in config).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ..errors import ConfigError
from .inverse import LBFGSBInverse
from .nn_mutate import NNMutateLearner


class Learner(Protocol):
    def observe(self, command: np.ndarray, effect: np.ndarray) -> None:
        """Learn from one interaction (raw command (d,), effect (3,))."""

    def predict(self, command: np.ndarray) -> np.ndarray:
        """Forward model: the effect expected of a raw command."""

    def infer(self, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Inverse model: (raw command for ``goal``, the effect the learner expects of it)."""


class LWLRLBFGSBLearner:
    """The paper's learner (section IV-A): LWLR forward model, L-BFGS-B inverse."""

    def __init__(self, motor_bounds, *, lwlr_k=None, capacity=1024, **inverse_options):
        from .lwlr import LWLRForwardModel  # scipy loads when a run builds its learner, not for --help

        self.model = LWLRForwardModel(motor_bounds, k=lwlr_k, capacity=capacity)
        self.inverse = LBFGSBInverse(self.model, **inverse_options)

    def observe(self, command, effect) -> None:
        self.model.update(command, effect)

    def predict(self, command) -> np.ndarray:
        return self.model.predict(command)

    def infer(self, goal):
        command = self.inverse.infer(goal)
        return command, self.model.predict(command)


def _lwlr_lbfgsb(params, motor_bounds, rng):
    return LWLRLBFGSBLearner(motor_bounds, lwlr_k=params.lwlr_k, capacity=max(params.n, 1),
                             maxiter=params.inverse_maxiter, ftol=params.inverse_ftol, gtol=params.inverse_gtol,
                             gradient=params.inverse_gradient, objective=params.inverse_objective,
                             maxls=params.inverse_maxls, saliency_weight=params.saliency_weight)


def _nn_mutate(params, motor_bounds, rng):
    return NNMutateLearner(motor_bounds, rng, mutation=params.mutation, capacity=max(params.n, 1))


# learner.kind -> builder(params, motor_bounds, rng); params is an ExplorationParams
LEARNERS = {"lwlr-lbfgsb": _lwlr_lbfgsb, "nn-mutate": _nn_mutate}


def make_learner(params, motor_bounds, rng: np.random.Generator) -> Learner:
    """The learner ``params.learner`` names; ``rng`` is the run's generator (its only randomness)."""
    try:
        build = LEARNERS[params.learner]
    except KeyError:
        raise ConfigError(f"parameter 'learner' is {params.learner!r}, expected one of {list(LEARNERS)}") from None
    return build(params, np.asarray(motor_bounds, dtype=float), rng)
