"""What a present position reading can be: the driver refuses one that no servo could give.

A status packet with a valid checksum is not yet a measurement. A reading is impossible when it
lies outside the RX control table's 10 bits (0..1023 ticks over 300 deg), beyond the joint's
soft limits (which are also the servo's own angle limits, so it cannot be driven there), or
further from the servo's previous reading than its model's maximum speed allows in the time
between the two reads (reuse/hardware/control_table.py states the margins).
"""

from __future__ import annotations

import numpy as np

from . import control_table as ct
from .bus import HardwareError


class ReadingError(HardwareError):
    """A present position that passed the checksum but cannot be true (forged, garbled or a
    broken potentiometer)."""


class ReadingCheck:
    """Bounds of every servo's present position, and the previous reading of each."""

    def __init__(self, ids, models, joint_map: ct.JointMap, soft_limits_deg: np.ndarray, compliance_margin: int):
        self.ids, self.jm, self.soft = list(ids), joint_map, soft_limits_deg
        cw, ccw = joint_map.limit_ticks(soft_limits_deg)
        slack = ct.READ_SLACK_TICKS + compliance_margin
        self.lo, self.hi, self.slack = cw - slack, ccw + slack, slack
        self.models = [ct.MODELS[m] for m in models]
        self.speed = [ct.READ_SPEED_MARGIN * ct.no_load_ticks_per_s(m) for m in self.models]
        self.reset()

    def reset(self) -> None:
        """Forget the previous readings (a new connection: the arm may have been moved)."""
        self.last: list[tuple[int, float] | None] = [None] * len(self.ids)

    def problem(self, j: int, ticks: int, t_start: float, t_end: float) -> str | None:
        """Why servo j's reading `ticks`, read between perf_counter t_start and t_end, is
        impossible (None: it is possible); a possible one becomes the previous reading."""
        where = f"servo {self.ids[j]} (joint {j + 1}) read a present position of {ticks} ticks"
        if not 0 <= ticks <= ct.TICKS_MAX:
            return f"{where}, outside the RX control table's 0..{ct.TICKS_MAX}: a forged or garbled reply"
        if not self.lo[j] <= ticks <= self.hi[j]:
            deg = self.jm.to_deg(np.full(len(self.ids), ticks))[j]
            lo, hi = self.soft[j]
            return (f"{where} ({deg:+.1f} deg), beyond the joint's soft limits [{lo:g}, {hi:g}] deg "
                    f"(servos.soft_limits_deg[{j}]) by more than {self.slack} ticks, where no servo can be driven")
        prev = self.last[j]
        if prev is not None:
            before, since = prev
            window = t_end - since
            bound = self.speed[j] * window + ct.READ_SLACK_TICKS
            if abs(ticks - before) > bound:
                return (f"{where}, {abs(ticks - before)} ticks from its reading {window * 1e3:.1f} ms before; an "
                        f"{self.models[j].name} turns at most {bound:.0f} ticks in that time")
        self.last[j] = (int(ticks), t_start)
        return None
