"""The motor primitive: 26 parameters -> six joint trajectories (docs/method.md section 2).

One 1-D DMP per joint (Kulvicius 2012 "joining" variant as in DmpBbo), start = goal = 0.
The spring-damper is linear and time invariant, so the explicit Euler recursion is an IIR
filter driven by the forcing term, run for all joints at once (the arithmetic of
scipy.signal.lfilter, its own compiled routine: reuse.robot._iir_kernel).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..errors import CommandError
from .description import JOINT_RANGES_DEG, N_JOINTS  # the one robot description

N_BASIS = 2
MOTOR_DIM = N_JOINTS * 2 * N_BASIS + N_BASIS  # 26
SLOPE_OFFSET_BOUND = 400.0
WIDTH_BOUNDS = (0.05, 1.0)


@dataclass(frozen=True)
class DmpParams:
    """Every constant of the primitive; defaults are docs/method.md section 2."""

    tau: float = 1.0
    real_time_per_tau_s: float = 5.0
    duration_tau: float = 2.0
    rate_hz: float = 100.0
    gate_rate: float = -20.0
    gate_mid_tau: float = 0.9
    stiffness: float = 100.0
    damping: float = 20.0
    centres: tuple[float, float] = (1.0 / 3.0, 2.0 / 3.0)

    @property
    def n_samples(self) -> int:
        return int(round(self.duration_tau * self.real_time_per_tau_s * self.rate_hz)) + 1

    @property
    def dt(self) -> float:
        """Step in DMP time."""
        return 1.0 / (self.real_time_per_tau_s * self.rate_hz)


DEFAULT_DMP = DmpParams()


def motor_bounds() -> np.ndarray:
    """Bounds of M as a (26, 2) array, in the docs/method.md section 2 layout."""
    lo = np.full(MOTOR_DIM, -SLOPE_OFFSET_BOUND)
    hi = np.full(MOTOR_DIM, SLOPE_OFFSET_BOUND)
    lo[-N_BASIS:], hi[-N_BASIS:] = WIDTH_BOUNDS
    return np.stack([lo, hi], axis=1)


def check_command(command, bounds: np.ndarray | None = None) -> np.ndarray:
    """Return the command as a float array, or raise CommandError saying what is wrong."""
    bounds = motor_bounds() if bounds is None else bounds
    try:
        x = np.asarray(command, dtype=float)
    except (TypeError, ValueError) as exc:
        raise CommandError(f"motor command is not a list of numbers: {exc}") from None
    if x.ndim != 1 or x.shape[0] != MOTOR_DIM:
        raise CommandError(f"motor command has shape {x.shape}, expected {MOTOR_DIM} values")
    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size:
        raise CommandError(f"motor command value m{bad[0]:02d} is {float(x[bad[0]])}, expected a finite number")
    out = np.flatnonzero((x < bounds[:, 0]) | (x > bounds[:, 1]))
    if out.size:
        i = out[0]
        raise CommandError(
            f"motor command value m{i:02d} = {float(x[i])!r} is outside M, expected "
            f"[{bounds[i, 0]:g}, {bounds[i, 1]:g}]"
        )
    return x


def split_command(command: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(slopes (6, 2), offsets (6, 2), widths (2,)) from a 26-vector."""
    c = np.asarray(command, dtype=float)
    per_joint = c[: N_JOINTS * 2 * N_BASIS].reshape(N_JOINTS, N_BASIS, 2)
    return per_joint[..., 0], per_joint[..., 1], c[-N_BASIS:]


def sample_times(params: DmpParams = DEFAULT_DMP) -> np.ndarray:
    """DMP time of each sample, [0, duration_tau * tau]."""
    return np.arange(params.n_samples) * params.dt * params.tau


def gate(t: np.ndarray, params: DmpParams = DEFAULT_DMP) -> np.ndarray:
    """Sigmoid gate v(t) = K / (1 + (K-1) exp(-r t)), K = 1 + exp(r * 0.9 tau)."""
    r = params.gate_rate
    k = 1.0 + np.exp(r * params.gate_mid_tau * params.tau)
    return k / (1.0 + (k - 1.0) * np.exp(-r * t))


@lru_cache(maxsize=8)
def _grid(params: DmpParams):
    """Constants of the sample grid: phase s (T,), gate v (T,), IIR coefficients."""
    t = sample_times(params)
    s = np.minimum(t / params.tau, 1.0)
    return s, gate(t, params), _euler_filter(params)


def forcing(command: np.ndarray, params: DmpParams = DEFAULT_DMP) -> np.ndarray:
    """Applied forcing term F_j(t) = v(t) f_j(s(t)), shape (n_samples, 6).

    f_j(s) = sum_i phi_i(s) (a_ji s + b_ji) with normalised basis weights phi_i, written as
    two (T, 2) @ (2, 6) products.
    """
    slopes, offsets, widths = split_command(command)
    s, v, _ = _grid(params)
    psi = np.exp(-((s[:, None] - np.asarray(params.centres)) ** 2) / (2.0 * widths ** 2))
    phi = psi * (v / psi.sum(axis=1))[:, None]  # gate folded into the normalised weights
    return (phi * s[:, None]) @ slopes.T + phi @ offsets.T


def _euler_filter(params: DmpParams) -> tuple[np.ndarray, np.ndarray]:
    """IIR coefficients mapping F[n] to y[n] for the explicit Euler recursion.

    State u = (y, z): u[n+1] = A u[n] + B F[n], with h = dt / tau. The transfer function
    from F to y is then B-polynomial over det(I - A q^-1); y[0] = 0 as the filter input
    is delayed by one sample.
    """
    h = params.dt / params.tau
    a11, a12 = 1.0, h
    a21, a22 = -params.stiffness * h, 1.0 - params.damping * h
    # y[n+1] = a11 y + a12 z ; z[n+1] = a21 y + a22 z + h F  (B = (0, h))
    den = np.array([1.0, -(a11 + a22), a11 * a22 - a12 * a21])
    num = np.array([0.0, 0.0, a12 * h])
    return num, den


def integrate(command, params: DmpParams = DEFAULT_DMP) -> np.ndarray:
    """DMP state y_j on the sample grid, shape (n_samples, 6), in DMP units."""
    num, den = _grid(params)[2]
    from ._iir_kernel import lfilter_columns  # loaded with the first episode

    return lfilter_columns(num, den, forcing(np.asarray(command, dtype=float), params))


def joint_trajectories(command, params: DmpParams = DEFAULT_DMP,
                       ranges_deg: np.ndarray = JOINT_RANGES_DEG) -> tuple[np.ndarray, np.ndarray]:
    """(time_s (T,), joint angles in degrees (T, 6)) for a 26-parameter command.

    Angles are (range_j / 5) y_j, clipped to +/- range_j.
    """
    y = integrate(command, params)
    q = np.clip(y * (ranges_deg / 5.0), -ranges_deg, ranges_deg)
    time_s = sample_times(params) * params.real_time_per_tau_s
    return time_s, q


def within_ranges(command, params: DmpParams = DEFAULT_DMP,
                  ranges_deg: np.ndarray = JOINT_RANGES_DEG) -> bool:
    """True when no joint needs clipping (the paper's 95 % design rule)."""
    y = integrate(command, params)
    return bool(np.all(np.abs(y * (ranges_deg / 5.0)) <= ranges_deg))
