"""The uniform sensory grid shared by goal babbling and TRANSFER (docs/method.md section 1).

Cells are indexed per axis by floor((v - lo) / (hi - lo) * cells), clipped to the edge cells so
that effects on or past the boundary of S still land in a cell.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ReuseError


class SensoryGrid:
    """``cells`` per axis over the box ``bounds`` (p, 2)."""

    MAX_CELLS = 2**63 - 1  # a flat cell id is an int64

    def __init__(self, bounds, cells):
        self.bounds = np.asarray(bounds, dtype=float)
        total = math.prod(int(c) for c in np.ravel(cells))
        if total > self.MAX_CELLS:
            raise ReuseError(f"grid of {total:.3g} cells ({' x '.join(str(int(c)) for c in np.ravel(cells))}), "
                             f"expected at most {self.MAX_CELLS:.3g} (a cell's id is a 64-bit integer)")
        self.cells = np.asarray(cells, dtype=np.int64)
        if self.bounds.ndim != 2 or self.bounds.shape[1] != 2 or self.cells.shape != (self.bounds.shape[0],):
            raise ReuseError(f"grid needs bounds (p, 2) and p cell counts, got {self.bounds.shape} "
                             f"and {self.cells.shape}")
        if np.any(self.cells < 1):
            raise ReuseError(f"grid cell counts {self.cells.tolist()}, expected positive integers")
        self._lo = self.bounds[:, 0]
        self._width = (self.bounds[:, 1] - self.bounds[:, 0]) / self.cells

    def index(self, values) -> np.ndarray:
        """Cell indices (..., p) of points (..., p)."""
        v = np.asarray(values, dtype=float)
        i = np.floor((v - self._lo) / self._width).astype(np.int64)
        return np.clip(i, 0, self.cells - 1)

    def flat(self, index) -> np.ndarray:
        """Row-major flat id of cell indices (..., p)."""
        return np.ravel_multi_index(tuple(np.moveaxis(np.asarray(index), -1, 0)), tuple(self.cells))

    def cell_box(self, index) -> np.ndarray:
        """(p, 2) bounds of one cell."""
        lo = self._lo + np.asarray(index) * self._width
        return np.stack([lo, lo + self._width], axis=1)

    def sample(self, rng: np.random.Generator, index) -> np.ndarray:
        """A point drawn uniformly inside one cell."""
        box = self.cell_box(index)
        return rng.uniform(box[:, 0], box[:, 1])
