"""Compiled first-collision search over a trajectory: the same chain and separating axis test
as reuse.robot.arm.self_collisions, pose by pose, stopping at the first hit. Episodes run thousands
of times, and the NumPy version spends most of its time on small-array overhead.

The kernel is a few lines of C, built once with the system's C compiler into the package's
__pycache__ (named by a hash of the source and the flags) and called through ctypes: a run
process loads it in about a millisecond, where starting numba for it took about 0.5 CPU-s.
The flags keep IEEE arithmetic as written (no fused multiply-add, no reordering), so it
computes what numba's version computes; where no compiler works, that version
(reuse/robot/_collision_numba.py) runs instead. Both are tested against each other bit for bit.
"""

from __future__ import annotations

import ctypes
import hashlib
import logging
import os
import shutil
import subprocess
import sysconfig
import tempfile
from pathlib import Path

import numpy as np

SOURCE = r"""
#include <math.h>
#include <stdint.h>

static int overlap(const double *ca, const double *Ra, const double *ea,
                   const double *cb, const double *Rb, const double *eb) {
    const double eps = 1e-9;
    double Rab[3][3], absR[3][3], t[3], d[3];
    int i, j;
    for (i = 0; i < 3; i++) d[i] = cb[i] - ca[i];
    for (i = 0; i < 3; i++) {
        t[i] = Ra[0 * 3 + i] * d[0] + Ra[1 * 3 + i] * d[1] + Ra[2 * 3 + i] * d[2];
        for (j = 0; j < 3; j++) {
            Rab[i][j] = Ra[0 * 3 + i] * Rb[0 * 3 + j] + Ra[1 * 3 + i] * Rb[1 * 3 + j] + Ra[2 * 3 + i] * Rb[2 * 3 + j];
            absR[i][j] = fabs(Rab[i][j]) + eps;
        }
    }
    for (i = 0; i < 3; i++) {
        double rb = eb[0] * absR[i][0] + eb[1] * absR[i][1] + eb[2] * absR[i][2];
        if (fabs(t[i]) > ea[i] + rb) return 0;
    }
    for (j = 0; j < 3; j++) {
        double ra = ea[0] * absR[0][j] + ea[1] * absR[1][j] + ea[2] * absR[2][j];
        if (fabs(t[0] * Rab[0][j] + t[1] * Rab[1][j] + t[2] * Rab[2][j]) > ra + eb[j]) return 0;
    }
    for (i = 0; i < 3; i++) {
        int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
        for (j = 0; j < 3; j++) {
            int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
            double ra = ea[i1] * absR[i2][j] + ea[i2] * absR[i1][j];
            double rb = eb[j1] * absR[i][j2] + eb[j2] * absR[i][j1];
            if (fabs(t[i2] * Rab[i1][j] - t[i1] * Rab[i2][j]) > ra + rb) return 0;
        }
    }
    return 1;
}

/* R is row-major 3 x 3 (R[a][b] at a * 3 + b); mid_R and boxes_R hold one such per row / box. */
int64_t first_collision(int64_t n_poses, int64_t n_cols, const double *cos_t, const double *sin_t,
                        int64_t n_rows, const double *d, const double *r, double c0, double s0,
                        const uint8_t *has_alpha, const double *ca, const double *sa,
                        int64_t n_seg, const int64_t *seg_row, const int64_t *seg_axis,
                        const double *seg_offset, const double *seg_half,
                        int64_t n_pairs, const int64_t *pairs, const double *radius,
                        double *mid_R, double *mid_p, double *centres, double *boxes_R) {
    int64_t k, i, a, g, q;
    for (k = 0; k < n_poses; k++) {
        double R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
        double p[3] = {0, 0, 0};
        for (i = 0; i < n_rows; i++) {
            double c, s;
            for (a = 0; a < 3; a++) p[a] += d[i] * R[a * 3 + 2];
            if (i == 0) { c = c0; s = s0; }
            else { c = cos_t[k * n_cols + i - 1]; s = sin_t[k * n_cols + i - 1]; }
            for (a = 0; a < 3; a++) {
                double x = R[a * 3 + 0], y = R[a * 3 + 1];
                R[a * 3 + 0] = x * c + y * s;
                R[a * 3 + 1] = y * c - x * s;
            }
            for (a = 0; a < 9; a++) mid_R[i * 9 + a] = R[a];
            for (a = 0; a < 3; a++) mid_p[i * 3 + a] = p[a];
            for (a = 0; a < 3; a++) p[a] += r[i] * R[a * 3 + 0];
            if (has_alpha[i]) {
                for (a = 0; a < 3; a++) {
                    double y = R[a * 3 + 1], z = R[a * 3 + 2];
                    R[a * 3 + 1] = y * ca[i] + z * sa[i];
                    R[a * 3 + 2] = z * ca[i] - y * sa[i];
                }
            }
        }
        for (g = 0; g < n_seg; g++) {
            int64_t row = seg_row[g];
            for (a = 0; a < 9; a++) boxes_R[g * 9 + a] = mid_R[row * 9 + a];
            for (a = 0; a < 3; a++)
                centres[g * 3 + a] = mid_p[row * 3 + a] + seg_offset[g] * mid_R[row * 9 + a * 3 + seg_axis[g]];
        }
        for (q = 0; q < n_pairs; q++) {
            int64_t bi = pairs[q * 2], bj = pairs[q * 2 + 1];
            double dx = centres[bi * 3 + 0] - centres[bj * 3 + 0];
            double dy = centres[bi * 3 + 1] - centres[bj * 3 + 1];
            double dz = centres[bi * 3 + 2] - centres[bj * 3 + 2];
            double reach = radius[bi] + radius[bj];
            if (dx * dx + dy * dy + dz * dz >= reach * reach) continue;
            if (overlap(centres + bi * 3, boxes_R + bi * 9, seg_half + bi * 3,
                        centres + bj * 3, boxes_R + bj * 9, seg_half + bj * 3)) return k;
        }
    }
    return -1;
}
"""
# IEEE arithmetic as written: no contraction into fused multiply-adds, no fast-math (-O3
# vectorises without reordering a sum: the same results as -O2, in about half the time).
FLAGS = ("-O3", "-std=c99", "-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math")

_log = logging.getLogger(__name__)
_P, _I, _D = ctypes.c_void_p, ctypes.c_int64, ctypes.c_double
_ARGTYPES = [_I, _I, _P, _P, _I, _P, _P, _D, _D, _P, _P, _P, _I, _P, _P, _P, _P, _I, _P, _P, _P, _P, _P, _P]


def _compiler() -> str | None:
    return shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")


def _library_name(cc: str) -> str:
    digest = hashlib.sha256("\0".join([SOURCE, cc, *FLAGS]).encode()).hexdigest()[:16]
    return f"_collision_kernel.{digest}{sysconfig.get_config_var('EXT_SUFFIX')}"


def _private_dir() -> Path | None:
    """A folder of this user's alone (not writable by others), for a package folder we cannot write."""
    folder = Path(tempfile.gettempdir()) / f"reuse-kernels-{os.getuid()}"
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
        st = folder.lstat()
    except OSError:
        return None
    if folder.is_symlink() or st.st_uid != os.getuid() or st.st_mode & 0o022:
        return None
    return folder


def _build(cc: str) -> Path | None:
    """The compiled library, built first if no process built it before; None if it cannot be."""
    name = _library_name(cc)
    folders = [Path(__file__).resolve().parent / "__pycache__"]
    for folder in folders:
        if (folder / name).is_file():
            return folder / name
    private = _private_dir()
    if private is not None and (private / name).is_file():
        return private / name
    for folder in [*folders, private]:
        if folder is None:
            continue
        try:
            folder.mkdir(exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=name + ".", suffix=".tmp", dir=folder)
        except OSError:
            continue
        os.close(fd)
        src = tmp + ".c"
        try:
            Path(src).write_text(SOURCE)
            proc = subprocess.run([cc, *FLAGS, src, "-o", tmp, "-lm"], capture_output=True, text=True)
            if proc.returncode != 0:
                _log.info("the C collision kernel did not build (%s): numba's runs", proc.stderr.strip()[-200:])
                return None
            os.replace(tmp, folder / name)  # whole or absent: processes building it at once agree
            return folder / name
        finally:
            for leftover in (tmp, src):
                try:
                    os.unlink(leftover)
                except OSError:
                    pass
    return None


def _load():
    """The C kernel's function, or None where it cannot be built or loaded."""
    cc = _compiler()
    path = _build(cc) if cc else None
    if path is None:
        return None
    try:
        fn = ctypes.CDLL(str(path)).first_collision
    except OSError:
        return None
    fn.argtypes, fn.restype = _ARGTYPES, _I
    return fn


class _Kernel:
    """first_collision(cos_t, sin_t, *geometry) of the numba version, over the C function."""

    def __init__(self, fn):
        self._fn = fn
        self._geometry = None

    def _prepare(self, d, r, c0, s0, has_alpha, ca, sa, seg_row, seg_axis, seg_offset, seg_half, pairs, radius):
        f8 = lambda v: np.ascontiguousarray(v, dtype=np.float64)  # noqa: E731
        i8 = lambda v: np.ascontiguousarray(v, dtype=np.int64)  # noqa: E731
        keep = [f8(d), f8(r), np.ascontiguousarray(has_alpha, dtype=np.uint8), f8(ca), f8(sa), i8(seg_row),
                i8(seg_axis), f8(seg_offset), f8(seg_half), i8(pairs), f8(radius)]
        n_rows, n_seg = keep[0].shape[0], keep[5].shape[0]
        scratch = [np.empty(n_rows * 9), np.empty(n_rows * 3), np.empty(n_seg * 3), np.empty(n_seg * 9)]
        ptr = [a.ctypes.data for a in keep + scratch]
        args = (n_rows, ptr[0], ptr[1], float(c0), float(s0), ptr[2], ptr[3], ptr[4], n_seg, ptr[5], ptr[6],
                ptr[7], ptr[8], keep[9].shape[0], ptr[9], ptr[10], *ptr[11:])
        return (d, r, c0, s0, has_alpha, ca, sa, seg_row, seg_axis, seg_offset, seg_half, pairs, radius), keep, scratch, args

    def __call__(self, cos_t, sin_t, *geometry):
        if self._geometry is None or any(a is not b for a, b in zip(self._geometry[0], geometry)):
            self._geometry = self._prepare(*geometry)  # arm passes the same arrays every call
        cos_t = np.ascontiguousarray(cos_t, dtype=np.float64)
        sin_t = np.ascontiguousarray(sin_t, dtype=np.float64)
        if cos_t.shape != sin_t.shape or cos_t.ndim != 2:
            raise ValueError(f"cos_t and sin_t: expected two arrays of one (poses, joints) shape, got {cos_t.shape}"
                             f" and {sin_t.shape}")
        return self._fn(cos_t.shape[0], cos_t.shape[1], cos_t.ctypes.data, sin_t.ctypes.data, *self._geometry[3])


def _first_collision():
    fn = _load()
    if fn is not None:
        return _Kernel(fn)
    from ._collision_numba import first_collision

    return first_collision


first_collision = _first_collision()
