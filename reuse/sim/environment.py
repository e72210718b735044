"""The environment f: M -> S of the paper, simulated: DMP -> arm -> marker path -> scene."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..robot import arm, dmp
from ..profiling import timed_function
from .scene import scene_for
from .task import Task

TRAJECTORY_COLUMNS = (["time_s"] + [f"q{j}" for j in range(1, 7)]
                      + ["marker_x", "marker_y", "marker_z", "object_x", "object_y", "object_z"])


@dataclass
class Recording:
    """Per-sample trajectory of one episode (degrees, mm, robot base frame)."""

    time_s: np.ndarray
    q_deg: np.ndarray
    marker_mm: np.ndarray
    object_mm: np.ndarray
    first_contact_time_s: float | None = None
    object_quat: np.ndarray | None = None  # (T, 4) xyzw; not part of the trajectory file

    def to_frame(self):
        """The trajectory as a pandas DataFrame (pandas loads here: runs never need it)."""
        import pandas as pd

        data = np.column_stack([self.time_s, self.q_deg, self.marker_mm, self.object_mm])
        return pd.DataFrame(data, columns=TRAJECTORY_COLUMNS)


@dataclass
class Outcome:
    effect: np.ndarray  # (dx, dy, saliency)
    truncated: bool
    recording: Recording | None = None
    truncation: arm.Truncation | None = None


def marker_path(command, dmp_params: dmp.DmpParams = dmp.DEFAULT_DMP):
    """(time_s, q_deg after self-collision truncation, marker_mm, truncation) for a command."""
    time_s, q = dmp.joint_trajectories(command, dmp_params)
    q, tip, truncation = arm.tip_path(q, rate_hz=dmp_params.rate_hz)
    return time_s, q, tip, truncation


class SimEnvironment:
    """Simulated task: `execute(command)` runs one episode from the same start state."""

    backend = "sim"
    records_marker_paths = False

    def __init__(self, task: Task, prefilter: bool = True, early_stop: bool = True,
                 dmp_params: dmp.DmpParams = dmp.DEFAULT_DMP):
        self.task = task
        self.prefilter = prefilter
        self.early_stop = early_stop
        self.dmp_params = dmp_params
        self.motor_bounds = dmp.motor_bounds()
        self.sensory_bounds = np.array(task.sensory_bounds, dtype=float)
        self.scene = scene_for(task)

    @timed_function("episode")
    def execute(self, command, record: bool = False) -> Outcome:
        x = dmp.check_command(command, self.motor_bounds)
        time_s, q, marker, truncation = marker_path(x, self.dmp_params)
        result = self.scene.run(time_s, marker, prefilter=self.prefilter, early_stop=self.early_stop,
                                record=record)
        recording = None
        if record:
            recording = Recording(time_s, q, marker, result.object_mm, result.first_contact_time_s,
                                  result.object_quat)
        return Outcome(result.effect, truncation.truncated, recording, truncation)

    def describe(self) -> dict:
        return {"backend": self.backend, "task": self.task.to_dict(), "prefilter": self.prefilter,
                "early_stop": self.early_stop}
