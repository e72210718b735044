"""The stem arm as a pybullet multibody, built from the same DH table and link boxes as
`reuse.robot.arm` (one robot description, used for cross-checks and rendering; the push scene
itself only holds the marker)."""

from __future__ import annotations

import numpy as np
from ._bullet import pb

from ..robot import arm

MM = 1e-3
TIP_LINK = 6


def _quat_rot_x(alpha):
    return pb.getQuaternionFromEuler([alpha, 0.0, 0.0])


def _compose(q1, q2):
    return pb.multiplyTransforms([0, 0, 0], q1, [0, 0, 0], q2)[1]


def _segment_shapes(row: int, client: int, visual: bool, rgba):
    """Collision (or visual) boxes of one row's segments, in that row's mid frame."""
    half, pos, kinds = [], [], []
    for seg in arm.SEGMENTS:
        if seg.row != row:
            continue
        h = [seg.width / 2 * MM] * 3
        h[seg.axis] = seg.length / 2 * MM
        centre = [0.0, 0.0, 0.0]
        centre[seg.axis] = (seg.start + seg.length / 2) * MM
        half.append(h)
        pos.append(centre)
        kinds.append(pb.GEOM_BOX)
    if not half:
        return -1
    if visual:
        return pb.createVisualShapeArray(kinds, halfExtents=half, visualFramePositions=pos,
                                         rgbaColors=[rgba] * len(half), physicsClientId=client)
    return pb.createCollisionShapeArray(kinds, halfExtents=half, collisionFramePositions=pos,
                                        physicsClientId=client)


def build_arm(client: int, visual: bool = False, rgba=(0.25, 0.25, 0.3, 1.0)) -> int:
    """Create the arm in `client`; link i-1 is the mid frame of DH row i, link 6 the tip."""
    rows = arm.DH_ROWS
    link_pos, link_orn, parents, joint_types, axes, col, vis = [], [], [], [], [], [], []
    for i in range(1, len(rows)):
        r_prev, alpha_prev = rows[i - 1][2], rows[i - 1][3]
        d, offset = rows[i][0], rows[i][1]
        rx = _quat_rot_x(alpha_prev)
        dz = pb.multiplyTransforms([0, 0, 0], rx, [0, 0, d * MM], [0, 0, 0, 1])[0]
        link_pos.append([r_prev * MM + dz[0], dz[1], dz[2]])
        link_orn.append(_compose(rx, pb.getQuaternionFromEuler([0, 0, offset])))
        parents.append(i - 1)
        joint_types.append(pb.JOINT_REVOLUTE)
        axes.append([0, 0, 1])
        col.append(_segment_shapes(i, client, False, rgba))
        vis.append(_segment_shapes(i, client, True, rgba) if visual else -1)
    # The tip (marker) frame: end of row 6.
    link_pos.append([rows[-1][2] * MM, 0, 0])
    link_orn.append(_quat_rot_x(rows[-1][3]))
    parents.append(len(rows) - 1)
    joint_types.append(pb.JOINT_FIXED)
    axes.append([0, 0, 1])
    col.append(-1)
    vis.append(-1)
    n = len(link_pos)
    body = pb.createMultiBody(
        baseMass=0, baseCollisionShapeIndex=_segment_shapes(0, client, False, rgba),
        baseVisualShapeIndex=_segment_shapes(0, client, True, rgba) if visual else -1,
        basePosition=[0, 0, rows[0][0] * MM],
        linkMasses=[0.1] * n, linkCollisionShapeIndices=col, linkVisualShapeIndices=vis,
        linkPositions=link_pos, linkOrientations=link_orn,
        linkInertialFramePositions=[[0, 0, 0]] * n, linkInertialFrameOrientations=[[0, 0, 0, 1]] * n,
        linkParentIndices=parents, linkJointTypes=joint_types, linkJointAxis=axes,
        physicsClientId=client)
    return body


def set_pose(body: int, q_deg, client: int) -> None:
    for j, angle in enumerate(arm.model_angles(np.asarray(q_deg, dtype=float))):
        pb.resetJointState(body, j, float(angle), physicsClientId=client)


def tip_position_mm(body: int, client: int) -> np.ndarray:
    state = pb.getLinkState(body, TIP_LINK, computeForwardKinematics=True, physicsClientId=client)
    return np.array(state[4]) / MM


def segment_link(index: int) -> int:
    """pybullet link index (-1 = base) holding segment `index`."""
    return arm.SEGMENTS[index].row - 1


def segment_poses(body: int, client: int):
    """World pose (position mm, quaternion) of each link box, read off pybullet's link states."""
    poses = []
    for seg in arm.SEGMENTS:
        link = seg.row - 1
        if link < 0:
            pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=client)
        else:
            state = pb.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=client)
            pos, orn = state[4], state[5]
        local = [0.0, 0.0, 0.0]
        local[seg.axis] = (seg.start + seg.length / 2) * MM
        centre, _ = pb.multiplyTransforms(pos, orn, local, [0, 0, 0, 1])
        poses.append((np.array(centre) / MM, orn))
    return poses


class BoxProbe:
    """One free box body per link box, to ask pybullet's narrow phase about pairs of boxes."""

    def __init__(self, client: int):
        self.client = client
        self.bodies = []
        for seg in arm.SEGMENTS:
            half = [seg.width / 2 * MM] * 3
            half[seg.axis] = seg.length / 2 * MM
            shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=client)
            self.bodies.append(pb.createMultiBody(0, shape, physicsClientId=client))

    def min_distance_mm(self, poses, pairs) -> np.ndarray:
        for body, (pos, orn) in zip(self.bodies, poses):
            pb.resetBasePositionAndOrientation(body, pos * MM, orn, physicsClientId=self.client)
        pb.performCollisionDetection(physicsClientId=self.client)
        out = []
        for i, j in pairs:
            pts = pb.getClosestPoints(self.bodies[i], self.bodies[j], 0.05, physicsClientId=self.client)
            out.append(min((p[8] for p in pts), default=0.05) / MM)
        return np.array(out)
