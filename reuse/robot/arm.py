"""The 6-joint "stem" arm: DH forward kinematics and box self-collision (docs/method.md section 3).

The DH table, joint signs and servo models are reuse/robot/description.py's. Everything is vectorised over
samples. Each DH row (d, theta, r, alpha) is composed as TransZ(d) RotZ(theta) TransX(r)
RotX(alpha). The link geometry is one box per non-zero d or r segment of a row; the box moves
with that row's joint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .description import DH_ROWS, JOINT_SIGNS, LINK_WIDTH_MM, SERVO_MODELS  # the one robot description


def model_angles(q_deg: np.ndarray) -> np.ndarray:
    """Joint commands (degrees) to DH model angles (radians), q_j = sign_j command_j."""
    return np.asarray(q_deg, dtype=float) * (np.pi / 180.0 * JOINT_SIGNS)


def _exact_trig(angle: float) -> tuple[float, float]:
    """cos/sin with the exact 0 and +/-1 of the quarter turns in the DH table."""
    return float(np.round(np.cos(angle), 12)), float(np.round(np.sin(angle), 12))


_ROWS = [(d, _exact_trig(offset), r, _exact_trig(alpha) if alpha else None)
         for d, offset, r, alpha in DH_ROWS]


def _joint_trig(q_deg):
    """cos and sin of each joint's DH angle theta_j = q_j + offset_j, each (..., 6)."""
    q = model_angles(q_deg)
    c, s = np.cos(q), np.sin(q)
    (oc, os_) = np.array([row[1] for row in _ROWS[1:]]).T
    return c * oc - s * os_, s * oc + c * os_


def _chain(q_deg):
    """Yield, per DH row, the mid frame's columns (x, y, z) and origin p, then the row's end
    origin; all (..., 3). Columns are updated element-wise: no 3x3 products."""
    cos_t, sin_t = _joint_trig(q_deg)
    lead = cos_t.shape[:-1]
    x = np.broadcast_to(np.array([1.0, 0.0, 0.0]), lead + (3,))
    y = np.broadcast_to(np.array([0.0, 1.0, 0.0]), lead + (3,))
    z = np.broadcast_to(np.array([0.0, 0.0, 1.0]), lead + (3,))
    p = np.zeros(lead + (3,))
    for i, (d, (c0, s0), r, rot_x) in enumerate(_ROWS):
        if d:
            p = p + d * z
        if i:
            c, s = cos_t[..., i - 1, None], sin_t[..., i - 1, None]
        else:
            c, s = c0, s0
        x, y = x * c + y * s, y * c - x * s  # R @ RotZ(theta)
        mid = (x, y, z, p)
        if r:
            p = p + r * x
        if rot_x is not None:
            ca, sa = rot_x
            y, z = y * ca + z * sa, z * ca - y * sa  # R @ RotX(alpha)
        yield mid, (x, y, z, p)


def frames(q_deg: np.ndarray):
    """Per-row frames for joint commands q_deg (..., 6).

    Returns (mid_R, mid_p, R, p): the frame after each row's TransZ(d) RotZ(theta) (where the
    row's link geometry is attached) and the DH frame after the whole row; arrays of shape
    (..., 7, 3, 3) and (..., 7, 3).
    """
    rows = list(_chain(q_deg))
    mid_R = np.stack([np.stack(m[:3], axis=-1) for m, _ in rows], -3)
    mid_p = np.stack([m[3] for m, _ in rows], -2)
    R = np.stack([np.stack(e[:3], axis=-1) for _, e in rows], -3)
    p = np.stack([e[3] for _, e in rows], -2)
    return mid_R, mid_p, R, p


def forward_kinematics(q_deg: np.ndarray) -> np.ndarray:
    """Tip (marker) position in mm, base frame, for joint commands q_deg (..., 6).

    The tip point is carried from the last frame back to the base, one row at a time, on
    per-coordinate arrays: the hot path of every episode.
    """
    return _tip_from_trig(*_joint_trig(q_deg))


def _tip_from_trig(cos_t, sin_t):
    x = np.zeros(cos_t.shape[:-1])
    y = np.zeros_like(x)
    z = np.zeros_like(x)
    for i in range(len(_ROWS) - 1, -1, -1):
        d, _, r, rot_x = _ROWS[i]
        if rot_x is not None:
            ca, sa = rot_x
            y, z = y * ca - z * sa, y * sa + z * ca
        if r:
            x = x + r
        if i:
            c, s = cos_t[..., i - 1], sin_t[..., i - 1]
            x, y = x * c - y * s, x * s + y * c
        if d:
            z = z + d
    return np.stack([x, y, z], axis=-1)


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
        width = LINK_WIDTH_MM[SERVO_MODELS[max(i - 1, 0)]]  # the base row: joint 1's servo
        if d:
            out.append(Segment(i, 2, -d, d, width))
        if r:
            out.append(Segment(i, 0, 0.0, r, width))
    return out


SEGMENTS = segments()
# Pairs of boxes that are not neighbours in the chain: only these can self-collide.
NON_ADJACENT_PAIRS = np.array([(i, j) for i in range(len(SEGMENTS))
                               for j in range(i + 2, len(SEGMENTS))])


_SEG_ROWS = np.array([s.row for s in SEGMENTS])
_SEG_AXES = np.array([s.axis for s in SEGMENTS])
_SEG_OFFSETS = np.array([s.start + s.length / 2 for s in SEGMENTS])
_SEG_HALF = np.array([[s.width / 2] * 3 for s in SEGMENTS])
_SEG_HALF[np.arange(len(SEGMENTS)), _SEG_AXES] = [s.length / 2 for s in SEGMENTS]


def _box_frames(q_deg):
    """Per segment: (x, y, z, centre) column arrays (..., 3) of its box."""
    mids = [m for m, _ in _chain(q_deg)]
    out = []
    for row, axis, offset in zip(_SEG_ROWS, _SEG_AXES, _SEG_OFFSETS):
        x, y, z, p = mids[row]
        out.append((x, y, z, p + offset * (x if axis == 0 else z)))
    return out


def boxes(q_deg: np.ndarray):
    """Oriented boxes for every segment: centres (..., S, 3), rotations (..., S, 3, 3),
    half extents (S, 3)."""
    fr = _box_frames(q_deg)
    centres = np.stack([f[3] for f in fr], -2)
    R = np.stack([np.stack(f[:3], axis=-1) for f in fr], -3)
    return centres, R, _SEG_HALF.copy()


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


_BOUND_RADIUS = np.linalg.norm(_SEG_HALF, axis=1)


def self_collisions(q_deg: np.ndarray) -> np.ndarray:
    """Boolean (N,) per pose: does any non-adjacent pair of link boxes overlap?"""
    q = np.atleast_2d(q_deg)
    fr = _box_frames(q)
    centres = np.stack([f[3] for f in fr], -2)
    i, j = NON_ADJACENT_PAIRS[:, 0], NON_ADJACENT_PAIRS[:, 1]
    # Bounding spheres first: most poses have no pair close enough to need the box test.
    dist2 = np.sum((centres[:, i] - centres[:, j]) ** 2, axis=-1)
    near = dist2 < (_BOUND_RADIUS[i] + _BOUND_RADIUS[j]) ** 2
    hit = np.zeros(q.shape[0], dtype=bool)
    if near.any():
        n, k = np.nonzero(near)
        R = np.stack([np.stack(f[:3], axis=-1) for f in fr], -3)
        overlap = boxes_overlap(centres[n, i[k]], R[n, i[k]], _SEG_HALF[i[k]],
                                centres[n, j[k]], R[n, j[k]], _SEG_HALF[j[k]])
        hit[n[overlap]] = True
    return hit


@dataclass(frozen=True)
class Truncation:
    truncated: bool
    collision_index: int | None  # first sample found in collision
    hold_index: int | None  # last sample played; the arm holds this pose after it


def _kernel_args():
    from ._collision_kernel import first_collision

    alpha = [row[3] for row in _ROWS]
    args = (np.array([row[0] for row in _ROWS]), np.array([row[2] for row in _ROWS]),
            _ROWS[0][1][0], _ROWS[0][1][1], np.array([a is not None for a in alpha]),
            np.array([a[0] if a else 1.0 for a in alpha]), np.array([a[1] if a else 0.0 for a in alpha]),
            _SEG_ROWS, _SEG_AXES, _SEG_OFFSETS, _SEG_HALF, NON_ADJACENT_PAIRS, _BOUND_RADIUS)
    return first_collision, args


_KERNEL = None


def _first_collision_trig(cos_t, sin_t) -> int:
    global _KERNEL
    if _KERNEL is None:
        _KERNEL = _kernel_args()
    kernel, args = _KERNEL
    return int(kernel(np.ascontiguousarray(cos_t), np.ascontiguousarray(sin_t), *args))


def first_self_collision(q_deg: np.ndarray) -> int:
    """Index of the first pose (rows of q_deg) in self-collision, or -1 (compiled kernel)."""
    return _first_collision_trig(*_joint_trig(np.atleast_2d(q_deg)))


def _truncation(first: int, every: int, rate_hz: float, margin_s: float) -> Truncation:
    if first < 0:
        return Truncation(False, None, None)
    k = first * every
    return Truncation(True, k, max(k - int(round(margin_s * rate_hz)), 0))


def truncate_self_collisions(q_deg: np.ndarray, rate_hz: float = 100.0, every: int = 3,
                             margin_s: float = 0.1) -> tuple[np.ndarray, Truncation]:
    """Check every `every`-th sample; on a collision hold the pose margin_s before it."""
    trunc = _truncation(first_self_collision(q_deg[::every]), every, rate_hz, margin_s)
    if not trunc.truncated:
        return q_deg, trunc
    out = q_deg.copy()
    out[trunc.hold_index + 1:] = q_deg[trunc.hold_index]
    return out, trunc


def tip_path(q_deg: np.ndarray, rate_hz: float = 100.0, every: int = 3,
             margin_s: float = 0.1) -> tuple[np.ndarray, np.ndarray, Truncation]:
    """Self-collision truncation then FK, sharing one cos/sin of the joint angles:
    (q_deg as played, tip path mm, Truncation)."""
    cos_t, sin_t = _joint_trig(q_deg)
    trunc = _truncation(_first_collision_trig(cos_t[::every], sin_t[::every]), every, rate_hz, margin_s)
    if trunc.truncated:
        h = trunc.hold_index
        q_deg, cos_t, sin_t = q_deg.copy(), cos_t.copy(), sin_t.copy()
        q_deg[h + 1:], cos_t[h + 1:], sin_t[h + 1:] = q_deg[h], cos_t[h], sin_t[h]
    return q_deg, _tip_from_trig(cos_t, sin_t), trunc
