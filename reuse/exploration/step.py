"""One interaction of EXPLORE / REUSE (or a hardware replay) as the explorer records it.

Run files (reuse/store/runfiles.py) store one Step per row; journals store ``to_json`` per line.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Step:
    """One interaction: what chose the command, the command, and what it did."""

    t: int
    strategy: str
    command: np.ndarray
    effect: np.ndarray
    truncated: bool
    goal: np.ndarray | None = None
    source_row: int | None = None
    marker: dict | None = None  # {"time_s": [...], "x": [...], "y": [...], "z": [...]}
    prediction: np.ndarray | None = None  # the learner's expected effect of the command (goal steps)

    def to_json(self) -> dict:
        return {"t": self.t, "strategy": self.strategy, "command": self.command.tolist(),
                "effect": self.effect.tolist(), "truncated": self.truncated,
                "goal": None if self.goal is None else self.goal.tolist(),
                "source_row": self.source_row, "marker": self.marker,
                "prediction": None if self.prediction is None else self.prediction.tolist()}

    @classmethod
    def from_json(cls, d: dict) -> "Step":
        pred = d.get("prediction")  # journals written before predictions were recorded lack it
        return cls(t=int(d["t"]), strategy=d["strategy"], command=np.asarray(d["command"], float),
                   effect=np.asarray(d["effect"], float), truncated=bool(d["truncated"]),
                   goal=None if d["goal"] is None else np.asarray(d["goal"], float),
                   source_row=d["source_row"], marker=d.get("marker"),
                   prediction=None if pred is None else np.asarray(pred, float))
