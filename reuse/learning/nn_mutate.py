"""Nearest-neighbour mutation: the authors' follow-up learner (the paper's section VII names its
single learner, LWLR with L-BFGS-B, as a limit of the study).

Inverse: take the motor command whose observed effect is nearest the goal (raw units, saliency
included, the same search as the L-BFGS-B start), then perturb every dimension uniformly within
+-d of its normalised range, clipped to the bounds (d = 0.05 by default). The forward model is
the nearest observed command's effect. What it expects of an inferred command (recorded as the
run's prediction) is the chosen neighbour's effect: the mutation is meant to stay close enough
to reproduce it.
"""

from __future__ import annotations

import numpy as np

from ..errors import ReuseError
from .inverse import nearest_effect_index

MUTATION = 0.05


def mutate(rng: np.random.Generator, xn: np.ndarray, d: float) -> np.ndarray:
    """xn (normalised) + U(-d, d) per dimension, clipped to [0, 1]."""
    return np.clip(xn + rng.uniform(-d, d, size=xn.shape), 0.0, 1.0)


class NNMutateLearner:
    def __init__(self, motor_bounds, rng: np.random.Generator, mutation: float = MUTATION, capacity: int = 1024):
        b = np.asarray(motor_bounds, dtype=float)
        if b.ndim != 2 or b.shape[1] != 2 or np.any(b[:, 1] <= b[:, 0]):
            raise ReuseError(f"motor_bounds has shape {b.shape}, expected (d, 2) with lo < hi")
        if not 0.0 <= mutation <= 1.0:
            raise ReuseError(f"nn-mutate mutation {mutation!r}, expected a fraction of the range in [0, 1]")
        self.bounds, self.rng, self.mutation = b, rng, float(mutation)
        self._lo, self._span = b[:, 0], b[:, 1] - b[:, 0]
        self._X = np.empty((max(int(capacity), 1), b.shape[0]))  # normalised commands
        self._Y = np.empty((self._X.shape[0], 3))
        self.n = 0

    def observe(self, command, effect) -> None:
        if self.n == self._X.shape[0]:
            self._X = np.concatenate([self._X, np.empty_like(self._X)])
            self._Y = np.concatenate([self._Y, np.empty_like(self._Y)])
        self._X[self.n] = (np.asarray(command, dtype=float) - self._lo) / self._span
        self._Y[self.n] = effect
        self.n += 1

    def _check(self):
        if self.n == 0:
            raise ReuseError("nn-mutate learner has no observations")

    def predict(self, command) -> np.ndarray:
        """Effect of the observed command nearest (normalised motor space) to ``command``."""
        self._check()
        d = self._X[: self.n] - (np.asarray(command, dtype=float) - self._lo) / self._span
        return self._Y[int(np.argmin(np.einsum("ij,ij->i", d, d)))].copy()

    def infer(self, goal):
        self._check()
        i = nearest_effect_index(self._Y[: self.n], np.asarray(goal, dtype=float))
        xn = mutate(self.rng, self._X[i], self.mutation)
        command = np.clip(self._lo + xn * self._span, self.bounds[:, 0], self.bounds[:, 1])
        return command, self._Y[i].copy()
