import numpy as np
import pytest

from reuse.robot import dmp
from reuse.sim.task import load_tasks
from tests.workflow_support import TinyRun


@pytest.fixture(scope="session")
def tasks():
    return load_tasks()


@pytest.fixture
def rng():
    return np.random.default_rng(20141)


def random_commands(rng, n):
    b = dmp.motor_bounds()
    return rng.uniform(b[:, 0], b[:, 1], size=(n, dmp.MOTOR_DIM))


def folding_command():
    """Joints 3 and 5 both swing to about -79 degrees: the forearm folds onto the upper arm."""
    x = np.zeros(dmp.MOTOR_DIM)
    x[-2:] = 0.3
    for j in (2, 4):
        x[4 * j + 1] = x[4 * j + 3] = -400.0
    return x


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory):
    """The tiny workflow run once for the session; tests that change a tree take a copy."""
    return TinyRun(tmp_path_factory.mktemp("tiny-pristine"))
