"""Where a captured marker can be: within the arm's reach, and near the forward kinematics of
the arm's own measured joints.

The marker sits on the tip, so the capture and the forward kinematics of the measured joints
(the path the time alignment already uses) differ only by the calibration's error, the marker's
mount and the instants of camera frames against joint reads (at the tip's ~1 m/s, 10 mm per
100 Hz cycle; the emulator's tests see at most ~5 mm). A capture further off than
MAX_FK_DEVIATION_MM, the size of the smallest task object, is not this arm's tip: wrong units,
a wrong or shifted take, a ghost. Positions beyond the reach of the DH chain (reuse/robot/description.py)
plus that bound are impossible anywhere in a take.
"""

from __future__ import annotations

import numpy as np

from . import capture as cap
from ..robot import description as robot

MAX_FK_DEVIATION_MM = 25.0
# Each DH row moves d along z and r along x: at most hypot(d, r) from where it starts.
REACH_MM = float(np.hypot(robot.DH_ROWS[:, 0], robot.DH_ROWS[:, 2]).sum())
WORKSPACE_MM = REACH_MM + MAX_FK_DEVIATION_MM


def check_workspace(time_s: np.ndarray, base_mm: np.ndarray, source: str) -> None:
    """Every visible frame (robot base frame, mm) within WORKSPACE_MM of the base."""
    dist = np.linalg.norm(base_mm, axis=1)
    far = np.flatnonzero(dist > WORKSPACE_MM)  # NaN (occluded) compares False
    if far.size:
        i = int(far[0])
        raise cap.CaptureError(f"{source}: the marker is {dist[i]:.0f} mm from the robot base at t = {time_s[i]:.3f} s "
                               f"(capture time; {far.size} such frame(s)), beyond the arm's reach of {REACH_MM:.0f} mm "
                               f"+ {MAX_FK_DEVIATION_MM:g} mm: a ghost marker, wrong 'Length Units' or calibration")


def check_against_fk(path: cap.MarkerPath, reference: cap.MarkerPath, source: str) -> None:
    """The aligned path within MAX_FK_DEVIATION_MM of the measured joints' forward kinematics."""
    dev = np.linalg.norm(path.marker_mm - reference.marker_mm, axis=1)
    i = int(np.argmax(dev))
    if dev[i] > MAX_FK_DEVIATION_MM:
        raise cap.CaptureError(f"{source}: the marker is {dev[i]:.1f} mm from the forward kinematics of the measured "
                               f"joints at t = {path.time_s[i]:.2f} s, more than the {MAX_FK_DEVIATION_MM:g} mm a "
                               f"marker on the tip can be: a take of another move, frames missing, or a wrong "
                               f"calibration")


def mocap_path(time_s, points_mm, calibration: cap.Calibration, duration_s: float, rate_hz: float,
               max_gap_s: float, offset_s, reference: cap.MarkerPath, source: str):
    """capture.mocap_path held to both bounds: (path, offset)."""
    check_workspace(np.asarray(time_s, float), calibration.apply(points_mm), source)
    path, offset = cap.mocap_path(time_s, points_mm, calibration, duration_s, rate_hz, max_gap_s, offset_s,
                                  reference, source=source)
    check_against_fk(path, reference, source)
    return path, offset
