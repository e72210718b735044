"""The tip (marker) path of one played trajectory, in the robot base frame, mm, seconds.

Three sources share one output, a `MarkerPath` on the scene grid (`capture.scene_rate_hz`,
t = 0 at the first cycle of the trajectory):

- `fk`: forward kinematics of the measured joint angles (the default, needs no camera);
- `natnet`: a live OptiTrack stream (reuse.hardware.natnet_client);
- `motive-csv`: a Motive CSV export per interaction (reuse.hardware.motive).

Mocap positions go through the calibration transform (4x4, mocap mm -> base mm), occlusion
gaps up to `capture.max_gap_s` are interpolated linearly, longer ones are an error, and the
path is resampled linearly onto the scene grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..robot.arm import forward_kinematics
from ..errors import ReuseError


class CaptureError(ReuseError):
    pass


@dataclass
class MarkerPath:
    time_s: np.ndarray    # (T,) uniform grid from 0
    marker_mm: np.ndarray  # (T, 3) robot base frame
    source: str


def scene_grid(duration_s: float, rate_hz: float) -> np.ndarray:
    n = int(np.floor(duration_s * rate_hz + 1e-9)) + 1
    return np.arange(n) / rate_hz


def resample(time_s: np.ndarray, points: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Linear interpolation of (N, 3) samples at `grid`; the ends are held outside the data."""
    time_s = np.asarray(time_s, float)
    order = np.argsort(time_s, kind="stable")
    t, p = time_s[order], np.asarray(points, float)[order]
    return np.stack([np.interp(grid, t, p[:, k]) for k in range(p.shape[1])], axis=1)


def fill_gaps(time_s: np.ndarray, points: np.ndarray, max_gap_s: float, what: str = "capture") -> np.ndarray:
    """Interpolate NaN rows (occlusions) linearly; a gap longer than max_gap_s is an error.

    A gap at either end is filled with the nearest valid sample under the same bound."""
    points = np.array(points, float)
    bad = ~np.isfinite(points).all(axis=1)
    if not bad.any():
        return points
    good = np.flatnonzero(~bad)
    if good.size == 0:
        raise CaptureError(f"{what}: the marker is never visible (every frame occluded)")
    # Runs of bad rows: measure each from the last good frame before to the first good after.
    edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(int), [0]])))
    for start, stop in zip(edges[::2], edges[1::2]):
        t_from = time_s[start - 1] if start > 0 else time_s[start]
        t_to = time_s[stop] if stop < len(time_s) else time_s[stop - 1]
        if t_to - t_from > max_gap_s:
            raise CaptureError(f"{what}: the marker is occluded for {t_to - t_from:.3f} s from t = {t_from:.3f} s, "
                               f"longer than capture.max_gap_s = {max_gap_s:g} s")
    for k in range(points.shape[1]):
        points[bad, k] = np.interp(time_s[bad], time_s[good], points[good, k])
    return points


@dataclass(frozen=True)
class Calibration:
    """Homogeneous transform from the mocap frame (mm) to the robot base frame (mm)."""

    matrix: np.ndarray

    def apply(self, points_mm: np.ndarray) -> np.ndarray:
        p = np.asarray(points_mm, float)
        return p @ self.matrix[:3, :3].T + self.matrix[:3, 3]

    @classmethod
    def fit(cls, mocap_mm: np.ndarray, base_mm: np.ndarray) -> "Calibration":
        """Least-squares rigid transform (Kabsch) with mocap points mapped onto base points,
        e.g. the captured marker against forward kinematics over a calibration trajectory."""
        a, b = np.asarray(mocap_mm, float), np.asarray(base_mm, float)
        ok = np.isfinite(a).all(axis=1) & np.isfinite(b).all(axis=1)
        a, b = a[ok], b[ok]
        if len(a) < 3:
            raise CaptureError("calibration needs at least 3 paired points")
        ca, cb = a.mean(axis=0), b.mean(axis=0)
        u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
        d = np.sign(np.linalg.det(vt.T @ u.T))
        rot = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = rot, cb - rot @ ca
        return cls(m)


def joint_times(log) -> np.ndarray:
    """One time per played cycle: the mean of the six reads' mid-times."""
    return np.asarray(log.read_time_s, float).mean(axis=1)


def measured_joints_on(log, grid: np.ndarray) -> np.ndarray:
    return resample(joint_times(log), log.measured_deg, grid)


def fk_path(log, duration_s: float, rate_hz: float) -> MarkerPath:
    """Forward kinematics of the measured joint angles resampled to the scene grid (so the
    recording's marker path is exactly FK of its joint angles)."""
    grid = scene_grid(duration_s, rate_hz)
    return MarkerPath(grid, forward_kinematics(measured_joints_on(log, grid)), "fk")


def estimate_offset(time_s: np.ndarray, points_mm: np.ndarray, reference: MarkerPath,
                    step_s: float | None = None) -> float:
    """Offset o such that capture time t_c = o + trajectory time best matches the reference
    path (mean distance over the reference grid): coarse search, then a finer one."""
    t = np.asarray(time_s, float)
    span = reference.time_s[-1] - reference.time_s[0]
    lo, hi = t[0] - reference.time_s[0], t[-1] - span - reference.time_s[0]
    if hi < lo:
        hi = lo
    step = step_s or (reference.time_s[1] - reference.time_s[0])

    def cost(offset):
        p = resample(t, points_mm, reference.time_s + offset)
        return float(np.linalg.norm(p - reference.marker_mm, axis=1).mean())

    cands = np.arange(lo, hi + step / 2, step)
    best = cands[int(np.argmin([cost(o) for o in cands]))]
    fine = np.linspace(best - step, best + step, 21)
    return float(fine[int(np.argmin([cost(o) for o in fine]))])


def mocap_path(time_s: np.ndarray, points_mm: np.ndarray, calibration: Calibration, duration_s: float,
               rate_hz: float, max_gap_s: float, offset_s: float | str = 0.0,
               reference: MarkerPath | None = None, source: str = "mocap") -> tuple[MarkerPath, float]:
    """Calibrate, fill gaps, align (offset_s, or 'auto' against `reference`) and resample.

    Returns the path and the offset used (capture time of trajectory t = 0)."""
    t = np.asarray(time_s, float)
    if t.size < 2:
        raise CaptureError(f"{source}: {t.size} frame(s) captured, expected a path")
    base = calibration.apply(points_mm)
    if offset_s == "auto":
        if reference is None:
            raise CaptureError(f"{source}: time_offset_s 'auto' needs a reference path")
        window = np.isfinite(base).all(axis=1)
        offset_s = estimate_offset(t[window], base[window], reference)
    offset_s = float(offset_s)
    grid = scene_grid(duration_s, rate_hz)
    inside = (t >= offset_s - max_gap_s - 1e-9) & (t <= offset_s + grid[-1] + max_gap_s + 1e-9)
    if inside.sum() < 2:
        raise CaptureError(f"{source}: no frames between {offset_s:.3f} s and {offset_s + grid[-1]:.3f} s "
                           f"(the trajectory's window)")
    tw, pw = t[inside] - offset_s, base[inside]
    if tw[0] > max_gap_s or tw[-1] < grid[-1] - max_gap_s:
        raise CaptureError(f"{source}: frames cover {tw[0]:.3f}..{tw[-1]:.3f} s of the trajectory's "
                           f"0..{grid[-1]:.3f} s (gaps longer than capture.max_gap_s = {max_gap_s:g} s)")
    filled = fill_gaps(tw, pw, max_gap_s, source)
    return MarkerPath(grid, resample(tw, filled, grid), source), offset_s
