"""Stem arm: DH forward kinematics, pybullet model, self-collision (docs/method.md section 3)."""

import numpy as np
import pybullet as pb
import pytest

from reuse.robot import arm, dmp
from reuse.sim import arm_model
from reuse.sim.environment import marker_path
from tests.conftest import folding_command, random_commands


@pytest.fixture(scope="module")
def bullet_arm():
    client = pb.connect(pb.DIRECT)
    body = arm_model.build_arm(client)
    yield client, body
    pb.disconnect(client)


def random_poses(rng, n):
    return rng.uniform(-1, 1, (n, 6)) * dmp.JOINT_RANGES_DEG


def test_zero_pose_tip():
    assert np.allclose(arm.forward_kinematics(np.zeros(6)), [213.0, 0.0, 244.0], atol=0.5)
    assert np.allclose(arm.joint_origins(np.zeros(6))[:3, 2], [25.0, 81.0, 164.0])


def test_fk_vectorised_matches_per_pose(rng):
    q = random_poses(rng, 100)
    batch = arm.forward_kinematics(q)
    single = np.array([arm.forward_kinematics(p) for p in q])
    frames_tip = arm.frames(q)[3][:, -1]
    assert np.allclose(batch, single, atol=1e-9) and np.allclose(batch, frames_tip, atol=1e-9)


def test_fk_matches_pybullet_link_states(bullet_arm, rng):
    client, body = bullet_arm
    for q in random_poses(rng, 200):
        arm_model.set_pose(body, q, client)
        assert np.abs(arm_model.tip_position_mm(body, client) - arm.forward_kinematics(q)).max() < 0.5


def test_box_collision_matches_pybullet_narrow_phase(bullet_arm, rng):
    """Our separating-axis test against pybullet's own box-box distance, boxes placed from
    pybullet's link states (not from our chain)."""
    client, body = bullet_arm
    probe = arm_model.BoxProbe(client)
    collisions = 0
    for q in random_poses(rng, 600):
        arm_model.set_pose(body, q, client)
        d = probe.min_distance_mm(arm_model.segment_poses(body, client), arm.NON_ADJACENT_PAIRS)
        if abs(d.min()) < 0.5:  # grazing contact: either answer is fine
            continue
        assert arm.self_collisions(q)[0] == (d.min() < 0), q
        collisions += d.min() < 0
    assert collisions > 10  # the sample did exercise collisions


def test_zero_pose_is_collision_free():
    assert not arm.self_collisions(np.zeros(6))[0]


def test_folding_command_is_truncated_and_held():
    time_s, q, marker, trunc = marker_path(folding_command())
    assert trunc.truncated
    assert trunc.collision_index % 3 == 0  # found on a checked sample
    assert trunc.hold_index == trunc.collision_index - 10  # 0.1 s earlier at 100 Hz
    assert np.all(q[trunc.hold_index:] == q[trunc.hold_index])
    assert np.all(marker[trunc.hold_index:] == marker[trunc.hold_index])
    assert not arm.self_collisions(q[: trunc.hold_index + 1]).any()
    _, raw = dmp.joint_trajectories(folding_command())
    assert arm.self_collisions(raw[trunc.collision_index])[0]


def test_most_random_commands_are_not_truncated(rng):
    rate = np.mean([marker_path(x)[3].truncated for x in random_commands(rng, 300)])
    assert rate < 0.1


def test_compiled_first_collision_matches_numpy(rng):
    q = random_poses(rng, 3000)
    numpy_hits = arm.self_collisions(q)
    assert numpy_hits.any() and not numpy_hits.all()
    compiled = np.array([arm.first_self_collision(p) == 0 for p in q])
    assert np.array_equal(compiled, numpy_hits)
    first = int(np.argmax(numpy_hits))
    assert arm.first_self_collision(q) == first


def test_tip_path_equals_truncation_then_fk(rng):
    for x in [folding_command(), *random_commands(rng, 20)]:
        _, q = dmp.joint_trajectories(x)
        q_played, tip, trunc = arm.tip_path(q)
        q_ref, trunc_ref = arm.truncate_self_collisions(q)
        assert trunc == trunc_ref and np.array_equal(q_played, q_ref)
        assert np.allclose(tip, arm.forward_kinematics(q_ref), atol=1e-9)
