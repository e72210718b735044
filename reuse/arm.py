"""The 6-joint "stem" arm: DH forward kinematics and box self-collision (SPEC section 3).

Everything is vectorised over samples. Each DH row (d, theta, r, alpha) is composed as
TransZ(d) RotZ(theta) TransX(r) RotX(alpha). The link geometry is one box per non-zero
d or r segment of a row; the box moves with that row's joint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Link lengths in mm (SPEC section 3).
A, B, C, D, E, F, G = 25.0, 56.0, 83.0, 80.0, 68.0, 67.0, 78.0
# (d, theta offset, r, alpha) for the fixed row and joints 1..6.
DH_ROWS = np.array([
    (A, 0.0, 0.0, 0.0),
    (B, 0.0, 0.0, -np.pi / 2),
    (0.0, -np.pi / 2, C, 0.0),
    (0.0, np.pi / 2, 0.0, np.pi / 2),
    (D, 0.0, E, np.pi / 2),
    (0.0, 0.0, F, 0.0),
    (0.0, 0.0, G, 0.0),
])
JOINT_SIGNS = np.array([1.0, -1.0, -1.0, 1.0, 1.0, 1.0])
MOTOR_MODELS = ("RX-64", "RX-64", "RX-64", "RX-28", "RX-28", "RX-28")
# Box cross-sections (mm), of the order of the servo bodies: RX-64 ~40x41, RX-28 ~36x36.
SEGMENT_WIDTHS = {"RX-64": 40.0, "RX-28": 34.0}


def _rot_z(theta):
    c, s = np.cos(theta), np.sin(theta)
    out = np.zeros(np.shape(theta) + (3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = c, -s, s, c
    out[..., 2, 2] = 1.0
    return out


def _rot_x(alpha):
    c, s = np.cos(alpha), np.sin(alpha)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def model_angles(q_deg: np.ndarray) -> np.ndarray:
    """Joint commands (degrees) to DH model angles (radians), q_j = sign_j command_j."""
    return np.deg2rad(np.asarray(q_deg, dtype=float)) * JOINT_SIGNS


def frames(q_deg: np.ndarray):
    """Per-row frames for joint commands q_deg (..., 6).

    Returns (mid_R, mid_p, R, p): the frame after each row's TransZ(d) RotZ(theta) (where the
    row's link geometry is attached) and the DH frame after the whole row; arrays of shape
    (..., 7, 3, 3) and (..., 7, 3).
    """
    q = model_angles(q_deg)
    lead = q.shape[:-1]
    theta = np.concatenate([np.zeros(lead + (1,)), q], axis=-1) + DH_ROWS[:, 1]
    R = np.broadcast_to(np.eye(3), lead + (3, 3)).copy()
    p = np.zeros(lead + (3,))
    mids_R, mids_p, Rs, ps = [], [], [], []
    for i, (d, _, r, alpha) in enumerate(DH_ROWS):
        p = p + d * R[..., :, 2]
        R = R @ _rot_z(theta[..., i])
        mids_R.append(R)
        mids_p.append(p)
        p = p + r * R[..., :, 0]
        R = R @ _rot_x(alpha)
        Rs.append(R)
        ps.append(p)
    return (np.stack(mids_R, -3), np.stack(mids_p, -2), np.stack(Rs, -3), np.stack(ps, -2))


def forward_kinematics(q_deg: np.ndarray) -> np.ndarray:
    """Tip (marker) position in mm, base frame, for joint commands q_deg (..., 6)."""
    return frames(q_deg)[3][..., -1, :]


def joint_origins(q_deg: np.ndarray) -> np.ndarray:
    """Origins of the DH frames (..., 7, 3) in mm; the last one is the tip."""
    return frames(q_deg)[3]


@dataclass(frozen=True)
class Segment:
    """A box of link geometry: attached to row `row`'s mid frame, along `axis` (0=x, 2=z)."""

    row: int
    axis: int
    start: float  # offset along the axis where the box starts (mm)
    length: float
    width: float


def segments() -> list[Segment]:
    """The arm's link boxes in chain order. A d-segment ends at its mid frame (it lies
    before RotZ along the same axis); an r-segment starts there."""
    out = []
    for i, (d, _, r, _) in enumerate(DH_ROWS):
        width = SEGMENT_WIDTHS[MOTOR_MODELS[max(i - 1, 0)]]
        if d:
            out.append(Segment(i, 2, -d, d, width))
        if r:
            out.append(Segment(i, 0, 0.0, r, width))
    return out


SEGMENTS = segments()
# Pairs of boxes that are not neighbours in the chain: only these can self-collide.
NON_ADJACENT_PAIRS = np.array([(i, j) for i in range(len(SEGMENTS))
                               for j in range(i + 2, len(SEGMENTS))])


def boxes(q_deg: np.ndarray):
    """Oriented boxes for every segment: centres (..., S, 3), rotations (..., S, 3, 3),
    half extents (S, 3)."""
    mid_R, mid_p, _, _ = frames(q_deg)
    rows = np.array([s.row for s in SEGMENTS])
    axes = np.array([s.axis for s in SEGMENTS])
    R = mid_R[..., rows, :, :]
    axis_vec = np.einsum("...sij,sj->...si", R, np.eye(3)[axes])  # each box's long axis
    offset = np.array([s.start + s.length / 2 for s in SEGMENTS])
    centres = mid_p[..., rows, :] + offset[:, None] * axis_vec
    half = np.array([[s.width / 2] * 3 for s in SEGMENTS])
    half[np.arange(len(SEGMENTS)), axes] = [s.length / 2 for s in SEGMENTS]
    return centres, R, half


def boxes_overlap(ca, Ra, ea, cb, Rb, eb, eps: float = 1e-9) -> np.ndarray:
    """Separating-axis test for oriented boxes, vectorised over leading dims."""
    Rab = np.swapaxes(Ra, -1, -2) @ Rb  # b's axes in a's frame
    t = np.einsum("...ji,...j->...i", Ra, cb - ca)  # centre offset in a's frame
    absR = np.abs(Rab) + eps
    sep = np.zeros(t.shape[:-1], dtype=bool)
    for i in range(3):  # a's axes
        ra = ea[..., i]
        rb = (eb * absR[..., i, :]).sum(-1)
        sep |= np.abs(t[..., i]) > ra + rb
    for j in range(3):  # b's axes
        ra = (ea * absR[..., :, j]).sum(-1)
        rb = eb[..., j]
        sep |= np.abs((t * Rab[..., :, j]).sum(-1)) > ra + rb
    for i in range(3):  # cross products
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            ra = ea[..., i1] * absR[..., i2, j] + ea[..., i2] * absR[..., i1, j]
            rb = eb[..., j1] * absR[..., i, j2] + eb[..., j2] * absR[..., i, j1]
            dist = np.abs(t[..., i2] * Rab[..., i1, j] - t[..., i1] * Rab[..., i2, j])
            sep |= dist > ra + rb
    return ~sep


def self_collisions(q_deg: np.ndarray) -> np.ndarray:
    """Boolean (N,) per pose: does any non-adjacent pair of link boxes overlap?"""
    q = np.atleast_2d(q_deg)
    centres, R, half = boxes(q)
    i, j = NON_ADJACENT_PAIRS[:, 0], NON_ADJACENT_PAIRS[:, 1]
    # Bounding spheres first: most poses have no pair close enough to test.
    radius = np.linalg.norm(half, axis=1)
    gap = np.linalg.norm(centres[:, i] - centres[:, j], axis=-1) - (radius[i] + radius[j])
    near = gap < 0
    hit = np.zeros(q.shape[0], dtype=bool)
    if near.any():
        n, k = np.nonzero(near)
        overlap = boxes_overlap(centres[n, i[k]], R[n, i[k]], half[i[k]],
                                centres[n, j[k]], R[n, j[k]], half[j[k]])
        hit[n[overlap]] = True
    return hit


@dataclass(frozen=True)
class Truncation:
    truncated: bool
    collision_index: int | None  # first sample found in collision
    hold_index: int | None  # last sample played; the arm holds this pose after it


def truncate_self_collisions(q_deg: np.ndarray, rate_hz: float = 100.0, every: int = 3,
                             margin_s: float = 0.1) -> tuple[np.ndarray, Truncation]:
    """Check every `every`-th sample; on a collision hold the pose margin_s before it."""
    checked = np.arange(0, q_deg.shape[0], every)
    hits = self_collisions(q_deg[checked])
    if not hits.any():
        return q_deg, Truncation(False, None, None)
    k = int(checked[np.argmax(hits)])
    hold = max(k - int(round(margin_s * rate_hz)), 0)
    out = q_deg.copy()
    out[hold + 1:] = q_deg[hold]
    return out, Truncation(True, k, hold)
