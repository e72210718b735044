"""The first-collision search of reuse/robot/_collision_kernel.py in numba: the kernel a process
uses where no C compiler builds that one (the same arithmetic, operation for operation, tested
bit for bit against it)."""

import numpy as np
from .._extensions import numba_njit

njit = numba_njit()  # numba, started without scipy.linalg's __init__


@njit(cache=True)
def _overlap(ca, Ra, ea, cb, Rb, eb):
    eps = 1e-9
    Rab = np.empty((3, 3))
    absR = np.empty((3, 3))
    t = np.empty(3)
    d = cb - ca
    for i in range(3):
        t[i] = Ra[0, i] * d[0] + Ra[1, i] * d[1] + Ra[2, i] * d[2]
        for j in range(3):
            Rab[i, j] = Ra[0, i] * Rb[0, j] + Ra[1, i] * Rb[1, j] + Ra[2, i] * Rb[2, j]
            absR[i, j] = abs(Rab[i, j]) + eps
    for i in range(3):
        rb = eb[0] * absR[i, 0] + eb[1] * absR[i, 1] + eb[2] * absR[i, 2]
        if abs(t[i]) > ea[i] + rb:
            return False
    for j in range(3):
        ra = ea[0] * absR[0, j] + ea[1] * absR[1, j] + ea[2] * absR[2, j]
        if abs(t[0] * Rab[0, j] + t[1] * Rab[1, j] + t[2] * Rab[2, j]) > ra + eb[j]:
            return False
    for i in range(3):
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            ra = ea[i1] * absR[i2, j] + ea[i2] * absR[i1, j]
            rb = eb[j1] * absR[i, j2] + eb[j2] * absR[i, j1]
            if abs(t[i2] * Rab[i1, j] - t[i1] * Rab[i2, j]) > ra + rb:
                return False
    return True


@njit(cache=True)
def first_collision(cos_t, sin_t, d, r, c0, s0, has_alpha, ca, sa,
                    seg_row, seg_axis, seg_offset, seg_half, pairs, radius):
    """Index (into the given poses) of the first pose with overlapping non-adjacent boxes, or -1."""
    n_rows = d.shape[0]
    n_seg = seg_row.shape[0]
    mid_R = np.empty((n_rows, 3, 3))
    mid_p = np.empty((n_rows, 3))
    centres = np.empty((n_seg, 3))
    boxes_R = np.empty((n_seg, 3, 3))
    for k in range(cos_t.shape[0]):
        R = np.eye(3)
        p = np.zeros(3)
        for i in range(n_rows):
            for a in range(3):
                p[a] += d[i] * R[a, 2]
            if i == 0:
                c, s = c0, s0
            else:
                c, s = cos_t[k, i - 1], sin_t[k, i - 1]
            for a in range(3):
                x, y = R[a, 0], R[a, 1]
                R[a, 0] = x * c + y * s
                R[a, 1] = y * c - x * s
            mid_R[i] = R
            mid_p[i] = p
            for a in range(3):
                p[a] += r[i] * R[a, 0]
            if has_alpha[i]:
                for a in range(3):
                    y, z = R[a, 1], R[a, 2]
                    R[a, 1] = y * ca[i] + z * sa[i]
                    R[a, 2] = z * ca[i] - y * sa[i]
        for g in range(n_seg):
            row = seg_row[g]
            boxes_R[g] = mid_R[row]
            for a in range(3):
                centres[g, a] = mid_p[row, a] + seg_offset[g] * mid_R[row, a, seg_axis[g]]
        for q in range(pairs.shape[0]):
            i, j = pairs[q, 0], pairs[q, 1]
            dx = centres[i, 0] - centres[j, 0]
            dy = centres[i, 1] - centres[j, 1]
            dz = centres[i, 2] - centres[j, 2]
            reach = radius[i] + radius[j]
            if dx * dx + dy * dy + dz * dz >= reach * reach:
                continue
            if _overlap(centres[i], boxes_R[i], seg_half[i], centres[j], boxes_R[j], seg_half[j]):
                return k
    return -1
