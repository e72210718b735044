"""The DMP's compiled filter is scipy.signal.lfilter, bit for bit."""

import numpy as np
from scipy.signal import lfilter

from reuse.robot import dmp
from reuse.robot._iir_kernel import lfilter_columns
from tests.conftest import random_commands


def test_dmp_integration_equals_lfilter_bit_for_bit(rng):
    num, den = dmp._euler_filter(dmp.DEFAULT_DMP)
    for x in random_commands(rng, 300):
        forcing = dmp.forcing(x)
        np.testing.assert_array_equal(dmp.integrate(x), lfilter(num, den, forcing, axis=0))


def test_any_filter_equals_lfilter_bit_for_bit(rng):
    for order in (1, 2, 3, 5):
        b, a = rng.normal(size=order), np.concatenate([[rng.uniform(0.5, 2.0)], 0.3 * rng.normal(size=order - 1)])
        x = rng.normal(size=(400, 3)) * 10.0 ** rng.integers(-3, 4)
        np.testing.assert_array_equal(lfilter_columns(b, a, x), lfilter(b, a, x, axis=0))
