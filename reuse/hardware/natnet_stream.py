"""What the NatNet client trusts in a packet: its sender, its bytes and its timestamp.

The receive loop of `natnet_client.NatNetCapture` passes every datagram through three checks,
each of which skips and counts a bad packet instead of stopping the capture:

- the sender (checked by the client): only the server's address, from one of its source ports;
- the bytes: the header's size must match the datagram, and the frame is parsed (by the
  `natnet` package's parsers) over a buffer that refuses to read past its end, so a truncated
  packet or one claiming 0xFFFFFFFF bodies or channels fails at once, without a large allocation;
- the timestamp: Motive stamps frame n at about n x period, so a frame whose timestamp is off
  that line by more than half a period (a glitch) is dropped and never moves the clock offset.
"""

from __future__ import annotations

import math
import struct
from collections import deque

from natnet.data_frame import DataFrame
from natnet.packet_buffer import PacketBuffer
from natnet.server_info import ServerInfo

NAT_CONNECT, NAT_SERVERINFO, NAT_FRAMEOFDATA, NAT_KEEPALIVE = 0, 1, 7, 10
COUNTERS = ("frames", "refused", "malformed", "glitches", "resyncs")


class BadPacket(Exception):
    """A datagram that cannot be a NatNet packet (truncated, inconsistent or garbage)."""


class _BoundedBuffer(PacketBuffer):
    """PacketBuffer whose reads stop at the end of the datagram, before allocating anything."""

    def _need(self, size: int) -> None:
        if size > len(self.data) - self.pointer:
            raise BadPacket(f"needs {size} bytes at offset {self.pointer}, the packet has "
                            f"{len(self.data) - self.pointer} left")

    def read(self, data_type):
        if isinstance(data_type, str):
            data_type = struct.Struct(data_type)
        self._need(data_type.size)
        return super().read(data_type)

    def read_float32_array(self, count: int):
        self._need(4 * count)  # checked before the format string of `count` floats is built
        return super().read_float32_array(count)

    def read_string(self, max_length=None, static_length=False):
        self._need(max_length if static_length else 1)
        return super().read_string(max_length, static_length)


def parse(data: bytes, protocol_version=None):
    """(message id, ServerInfo | DataFrame | None) of one datagram; BadPacket if malformed."""
    if len(data) < 4:
        raise BadPacket(f"{len(data)} bytes, shorter than the 4-byte header")
    message_id, size = struct.unpack_from("<HH", data)
    if size != len(data) - 4:
        raise BadPacket(f"header says {size} payload bytes, the packet has {len(data) - 4}")
    buffer = _BoundedBuffer(data)
    buffer.pointer = 4
    try:
        if message_id == NAT_SERVERINFO:
            return message_id, ServerInfo.read_from_buffer(buffer, protocol_version)
        if message_id == NAT_FRAMEOFDATA:
            if protocol_version is None:
                raise BadPacket("a frame before the server's info (no protocol version yet)")
            frame = DataFrame.read_from_buffer(buffer, protocol_version)
            if buffer.pointer != len(data):
                raise BadPacket(f"{len(data) - buffer.pointer} bytes left after the frame")
            return message_id, frame
    except (struct.error, ValueError, IndexError, OverflowError, MemoryError) as exc:
        raise BadPacket(f"{type(exc).__name__}: {exc}") from None
    return message_id, None


class FrameClock:
    """Checks each frame's (frame number, Motive timestamp) and puts good ones on the local clock.

    The period is the median timestamp step per frame over the last frames received, so one
    glitch cannot move it. A frame is accepted when its timestamp lies within half a period of
    the line through the last accepted frame. A real jump of the stream (Motive restarted its
    timeline) is told from a glitch by RESYNC frames in a row that agree with each other: the
    clock then continues from them, shifted so the local times stay continuous."""

    WINDOW, MIN_STEPS, RESYNC = 15, 4, 3

    def __init__(self):
        self._steps: deque[float] = deque(maxlen=self.WINDOW)
        self._prev = None      # (frame number, timestamp) of the previous finite frame
        self._anchor = None    # the last accepted one
        self._run: list = []   # consecutive frames that agree with each other, not the anchor
        self._shift = 0.0      # added to timestamps after a resync
        self.min_offset = math.inf  # smallest (arrival - shifted timestamp): the clock offset
        self.resyncs = 0

    def period(self) -> float | None:
        if len(self._steps) < self.MIN_STEPS:
            return None
        p = sorted(self._steps)[len(self._steps) // 2]
        return p if p > 0 else None

    @staticmethod
    def _fits(ref, n: int, stamp: float, p: float) -> bool:
        return n > ref[0] and abs(stamp - ref[1] - (n - ref[0]) * p) <= p / 2

    def admit(self, n: int, stamp: float, arrival: float) -> float | None:
        """The frame's timestamp on the stream's continuous base, or None: dropped (a glitch,
        or one of the first frames, before the period is known)."""
        if not math.isfinite(stamp):
            return None
        prev, self._prev = self._prev, (n, stamp)
        if prev is not None and n > prev[0]:
            self._steps.append((stamp - prev[1]) / (n - prev[0]))
        p = self.period()
        if p is None:
            return None
        ref = self._anchor or prev
        if not self._fits(ref, n, stamp, p):
            self._run = self._run + [(n, stamp)] if self._run and self._fits(self._run[-1], n, stamp, p) \
                else [(n, stamp)]
            if len(self._run) < self.RESYNC or self._anchor is None:
                return None
            self.resyncs += 1
            self._shift = arrival - stamp - self.min_offset
        self._run, self._anchor = [], (n, stamp)
        shifted = stamp + self._shift
        self.min_offset = min(self.min_offset, arrival - shifted)
        return shifted
