"""The first-collision search in C (reuse/robot/_collision_kernel.py) is numba's version
(reuse/robot/_collision_numba.py) bit for bit, and a process with no C compiler runs numba's."""

import os
import subprocess
import sys

import numpy as np

from reuse.robot import _collision_kernel, arm, dmp
from reuse.robot._collision_numba import first_collision as numba_first_collision
from tests.conftest import random_commands


def _trig(q):
    c, s = arm._joint_trig(q)
    return np.ascontiguousarray(c), np.ascontiguousarray(s)


def test_the_c_kernel_is_built_and_used():
    assert isinstance(_collision_kernel.first_collision, _collision_kernel._Kernel)


def test_c_and_numba_find_the_same_first_collision(rng):
    _, geometry = arm._kernel_args()
    found = set()
    for start in range(0, 2000, 40):  # random poses: about four in five collide
        q = rng.uniform(-1, 1, (40, 6)) * dmp.JOINT_RANGES_DEG
        for j in range(0, 40, 4):
            c, s = _trig(q[j:])
            hit = _collision_kernel.first_collision(c, s, *geometry)
            assert hit == numba_first_collision(c, s, *geometry)
            found.add(hit)
    for x in random_commands(rng, 40):  # whole trajectories, checked every 3rd sample as episodes do
        c, s = _trig(dmp.joint_trajectories(x)[1][::3])
        hit = _collision_kernel.first_collision(c, s, *geometry)
        assert hit == numba_first_collision(c, s, *geometry)
        found.add(hit)
    assert -1 in found and 0 in found and any(h > 0 for h in found)


def test_without_a_c_compiler_numba_runs_and_agrees(tmp_path):
    code = ("import numpy as np; from reuse.robot import _collision_kernel, arm;"
            "q = np.random.default_rng(3).uniform(-1, 1, (300, 6)) * 90.0;"
            "print(type(_collision_kernel.first_collision).__name__, arm.first_self_collision(q))")
    env = {**os.environ, "CC": str(tmp_path / "no-such-cc"), "PATH": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    kind, hit = out.stdout.split()
    assert kind != "_Kernel"  # numba's dispatcher
    q = np.random.default_rng(3).uniform(-1, 1, (300, 6)) * 90.0
    assert int(hit) == arm.first_self_collision(q)
