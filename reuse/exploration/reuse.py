"""REUSE (paper Algorithm 3, docs/method.md section 1): EXPLORE where motor babbling may reuse bins.

Every motor-babbling step (the K_boot phase included) becomes, with probability p_transfer,
reuse babbling: a non-empty bin drawn uniformly, then one of its commands drawn uniformly and
removed (without replacement). Once every bin is exhausted the step is motor babbling.
With ``abandon`` on (off by default), reuse babbling stops for the rest of the run once the first
reused commands have proven unproductive (reuse.exploration.abandon).
"""

from __future__ import annotations

import numpy as np

from .explore import ExplorationParams, Explorer


class ReuseBins:
    """The remaining commands of each bin, in bin_id then source-row order.

    The state is a function of which source rows were drawn, not of the order they were
    drawn in, so replaying a journal rebuilds it exactly.
    """

    def __init__(self, bin_id, source_row, commands):
        bin_id = np.asarray(bin_id, dtype=np.int64)
        source_row = np.asarray(source_row, dtype=np.int64)
        self.commands = {int(r): np.asarray(c, dtype=float) for r, c in zip(source_row, commands)}
        self._bins: list[list[int]] = []
        self._bin_of: dict[int, list[int]] = {}
        for b in np.unique(bin_id):
            rows = sorted(int(r) for r in source_row[bin_id == b])
            self._bins.append(rows)
            for r in rows:
                self._bin_of[r] = rows

    @classmethod
    def from_bins(cls, bins) -> "ReuseBins":
        return cls(bins.bin_id, bins.source_row, bins.commands)

    @property
    def non_empty(self) -> int:
        return len(self._bins)

    @property
    def remaining(self) -> int:
        return sum(len(b) for b in self._bins)

    def remove(self, source_row: int) -> None:
        rows = self._bin_of.pop(int(source_row))  # KeyError: drawn twice or unknown
        rows.remove(int(source_row))
        if not rows:
            self._bins = [b for b in self._bins if b is not rows]

    def draw(self, rng: np.random.Generator):
        """REUSEBABBLING(B, bins): (command, source_row) drawn without replacement, or None when
        every bin is empty.

        The caller records the draw through ``remove`` (Explorer.observe does).
        """
        if not self._bins:
            return None
        rows = self._bins[rng.integers(len(self._bins))]
        source_row = rows[rng.integers(len(rows))]
        return self.commands[source_row].copy(), source_row


def reuse(env, bins: ReuseBins, params: ExplorationParams = ExplorationParams(), seed: int = 0,
          on_step=None):
    """REUSE(B, bins, K_boot, p_goal, p_transfer, p_random): the target trajectory as Steps."""
    return Explorer(env, params, np.random.default_rng(seed), bins=bins).run(on_step)
