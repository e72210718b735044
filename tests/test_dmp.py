"""The motor primitive against docs/method.md section 2."""

import numpy as np
import pytest

from reuse.robot import dmp
from tests.conftest import random_commands


def euler_reference(command, params=dmp.DEFAULT_DMP):
    """Plain explicit Euler loop, written from the docs/method.md section 2 equations (no shared code but `gate`)."""
    slopes, offsets, widths = dmp.split_command(command)
    n, h = params.n_samples, params.dt
    y = np.zeros((n, 6))
    z = np.zeros(6)
    c = np.array([1 / 3, 2 / 3])
    for k in range(n - 1):
        t = k * h
        s = min(t / params.tau, 1.0)
        psi = np.exp(-((s - c) ** 2) / (2 * widths ** 2))
        K = 1 + np.exp(params.gate_rate * 0.9 * params.tau)
        v = K / (1 + (K - 1) * np.exp(-params.gate_rate * t))
        F = v * (psi * (slopes * s + offsets)).sum(1) / psi.sum()
        y_next = y[k] + h * z / params.tau
        z = z + h * (100.0 * (0.0 - y[k]) - 20.0 * z + F) / params.tau
        y[k + 1] = y_next
    return y


def test_grid_is_10s_at_100hz():
    t, q = dmp.joint_trajectories(np.r_[np.zeros(24), 0.5, 0.5])
    assert t.shape == (1001,) and q.shape == (1001, 6)
    assert t[0] == 0.0 and t[-1] == pytest.approx(10.0)
    assert np.allclose(np.diff(t), 0.01)


@pytest.mark.parametrize("seed", range(5))
def test_vectorised_equals_euler_loop(seed):
    x = random_commands(np.random.default_rng(seed), 1)[0]
    assert np.max(np.abs(dmp.integrate(x) - euler_reference(x))) < 1e-12 * max(1.0, np.abs(euler_reference(x)).max())


def test_gate_shape():
    assert dmp.gate(np.array([0.7]))[0] > 0.98
    assert dmp.gate(np.array([0.8]))[0] > 0.85
    assert dmp.gate(np.array([0.9]))[0] == pytest.approx(0.5)
    assert dmp.gate(np.array([1.05]))[0] < 0.05


def test_linear_in_slopes_and_offsets(rng):
    x1, x2 = random_commands(rng, 2)
    x2[-2:] = x1[-2:]  # same widths: the response is linear in (a, b)
    a, b = 0.3, -1.7
    mix = a * x1 + b * x2
    mix[-2:] = x1[-2:]
    lhs = dmp.integrate(mix)
    rhs = a * dmp.integrate(x1) + b * dmp.integrate(x2)
    assert np.max(np.abs(lhs - rhs)) < 1e-9


def test_starts_at_zero_and_returns(rng):
    for x in random_commands(rng, 50):
        y = dmp.integrate(x)
        assert np.all(y[0] == 0.0)
        assert np.abs(y[-1]).max() < 0.02 * max(np.abs(y).max(), 1e-9) + 1e-6


def test_most_random_commands_stay_in_range(rng):
    """The paper's design rule: ~95 % of random commands need no clipping."""
    X = random_commands(rng, 2000)
    rate = np.mean([dmp.within_ranges(x) for x in X])
    assert 0.90 <= rate <= 0.99, rate


def test_clipping_keeps_joints_in_range(rng):
    for x in random_commands(rng, 200):
        _, q = dmp.joint_trajectories(x)
        assert np.all(np.abs(q) <= dmp.JOINT_RANGES_DEG + 1e-12)


@pytest.mark.parametrize("bad, message", [
    ([0.0] * 25, "expected 26 values"),
    ([0.0] * 24 + [float("nan"), 0.5], "finite"),
    ([500.0] + [0.0] * 23 + [0.5, 0.5], "outside M"),
    ([0.0] * 24 + [0.01, 0.5], "outside M"),
])
def test_bad_commands_are_named(bad, message):
    with pytest.raises(dmp.CommandError, match=message):
        dmp.check_command(bad)
