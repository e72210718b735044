"""TRANSFER (paper Algorithm 2, docs/method.md section 1): source commands binned by where their effect fell.

The grid is the goal-babbling grid extended to all three sensory dimensions (20 x 20 x 2 by
default), so "no contact" and "contact" effects land in different cells. Only motor commands
cross tasks; effects are used for binning and then dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .grid import SensoryGrid


@dataclass
class Bins:
    """One row per binned command, sorted by (bin_id, source_row)."""

    bin_id: np.ndarray  # (m,) int64, 0..n_bins-1 in increasing cell order
    cells: np.ndarray  # (m, 3) int64 cell indices (dx, dy, saliency)
    source_row: np.ndarray  # (m,) int64 row of the source run
    commands: np.ndarray  # (m, d) raw motor commands of those rows

    @property
    def n_bins(self) -> int:
        return int(self.bin_id.max()) + 1 if self.bin_id.size else 0


def transfer_bins(commands, effects, sensory_bounds, cells=(20, 20, 2)) -> Bins:
    """Group the source trajectory's commands into the non-empty cells of the sensory grid."""
    commands = np.asarray(commands, dtype=float)
    effects = np.asarray(effects, dtype=float)
    grid = SensoryGrid(sensory_bounds, cells)
    index = grid.index(effects) if len(effects) else np.empty((0, 3), np.int64)
    flat = grid.flat(index) if len(effects) else np.empty(0, np.int64)
    order = np.lexsort((np.arange(len(flat)), flat))  # by cell, then by source row
    _, bin_id = np.unique(flat[order], return_inverse=True)
    return Bins(bin_id=bin_id.astype(np.int64), cells=index[order].astype(np.int64),
                source_row=order.astype(np.int64), commands=commands[order])
