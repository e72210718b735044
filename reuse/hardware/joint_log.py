"""What one played trajectory did: the driver's per-cycle, per-servo log, and the moving speeds."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import control_table as ct


@dataclass
class JointLog:
    """What one played trajectory did, per cycle k and servo j (degrees, seconds from start)."""

    time_s: np.ndarray            # (T,) scheduled time of cycle k
    cycle_start_s: np.ndarray     # (T,) actual start of cycle k
    cycle_work_s: np.ndarray      # (T,) sync write + six reads
    read_time_s: np.ndarray       # (T, 6) mid-point of each servo's READ
    commanded_deg: np.ndarray     # (T, 6) after soft-limit clamping
    measured_deg: np.ndarray      # (T, 6)
    commanded_ticks: np.ndarray   # (T, 6)
    measured_ticks: np.ndarray    # (T, 6)
    speed_units: np.ndarray       # (T, 6) moving speed written with each goal
    retries: int = 0
    overruns: int = 0             # cycles that started more than one period late
    skipped: int = 0              # samples skipped to stay in real time after an overrun
    clamped_samples: int = 0
    truncated: bool = False       # the self-collision check cut the (clamped) trajectory
    start_perf_s: float = 0.0     # time.perf_counter() at the start, to align live capture
    stats: dict = field(default_factory=dict)

    def tracking_error_deg(self) -> np.ndarray:
        return self.measured_deg - self.commanded_deg

    def arrays(self) -> dict:
        return {k: getattr(self, k) for k in (
            "time_s", "cycle_start_s", "cycle_work_s", "read_time_s", "commanded_deg",
            "measured_deg", "commanded_ticks", "measured_ticks", "speed_units")}

    def summary(self) -> dict:
        err = np.abs(self.tracking_error_deg())
        period = np.diff(self.cycle_start_s)
        return {"cycles": int(len(self.time_s)), "retries": int(self.retries), "overruns": int(self.overruns),
                "skipped": int(self.skipped),
                "clamped_samples": int(self.clamped_samples), "truncated": bool(self.truncated),
                "max_tracking_error_deg": float(err.max()) if err.size else 0.0,
                "rms_tracking_error_deg": float(np.sqrt((err ** 2).mean())) if err.size else 0.0,
                "cycle_work_p50_ms": float(np.percentile(self.cycle_work_s, 50) * 1e3) if err.size else 0.0,
                "cycle_work_p99_ms": float(np.percentile(self.cycle_work_s, 99) * 1e3) if err.size else 0.0,
                "period_p99_ms": float(np.percentile(period, 99) * 1e3) if period.size else 0.0,
                **{k: int(v) for k, v in self.stats.items()}}


def speed_profile(q_deg: np.ndarray, rate_hz: float, factor: float, min_units: int) -> np.ndarray:
    """Moving speed per sample: `factor` x the faster of the neighbouring segments' speeds."""
    step = np.abs(np.diff(q_deg, axis=0)) * rate_hz  # deg/s between samples
    zero = np.zeros((1, q_deg.shape[1]))
    v = np.maximum(np.vstack([zero, step]), np.vstack([step, zero]))
    units = np.ceil(factor * ct.speed_units(v))
    return np.clip(units, min_units, ct.SPEED_MAX_UNITS).astype(np.int64)
