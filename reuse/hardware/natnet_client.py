"""Live OptiTrack capture over NatNet, parsed by the PyPI package `natnet` (python-natnet-client).

Why that package: it is the maintained pure-Python NatNet parser on PyPI (MIT, NatNet 2.x-4.1
frames). We use its parsers but run our own sockets and receive loop, because its client binds
the data socket to every interface, takes packets from any sender and lets one bad packet end
its receive thread. Its caveat: it parses with native struct sizes (fine on 64-bit Linux and
macOS, not on Windows).

Trust (reuse.hardware.natnet_stream): sockets are bound to `capture.natnet.local` (loopback by
default, for a Motive on this machine); a packet is taken only from the server's address and
its command or data port; a malformed packet or a timestamp glitch is skipped. Each is counted
per recording (`counts`) and logged.

`NatNetCapture` puts every frame on time.perf_counter(), the clock of the driver's control loop,
so the path lines up with the played trajectory without a manual offset. Arrival times jitter
by several ms (UDP, the receive thread), so a frame's time is its Motive timestamp plus the
smallest (arrival - timestamp) seen since connecting: the least-delayed frame fixes the clock
offset, and what remains is the stream's minimum latency (about a ms on a LAN). In unicast,
Motive sends frames to the socket the connect request came from. `FakeNatNetServer` is a
minimal Motive stand-in on 127.0.0.1 used by the tests and demos: it answers the connect
request with server info (NatNet 3.1) and streams synthetic frames at 120 Hz.
"""

from __future__ import annotations

import logging
import select
import socket
import struct
import threading
import time

import numpy as np
from natnet.version import Version

from . import natnet_stream as ns
from .capture import CaptureError
from .natnet_stream import NAT_CONNECT, NAT_FRAMEOFDATA, NAT_KEEPALIVE, NAT_SERVERINFO

log = logging.getLogger(__name__)
KEEPALIVE_S = 1.0          # unicast keep-alive period
MAX_LOGGED_SENDERS = 8     # refused senders (and malformed packets) logged, the rest only counted
PROTOCOLS = (Version(2), Version(4, 2))  # what the natnet parsers read: 2.0 <= version < 4.2


class NatNetCapture:
    """Collect (arrival time, position) of one rigid body or labeled marker from a NatNet stream.

    Positions arrive in metres in Motive's frame and are returned in mm (calibration is the
    caller's, see capture.mocap_path). Frames where the body is untracked or the marker
    occluded are recorded as NaN, so the gap filler sees occlusions."""

    def __init__(self, server="127.0.0.1", local="127.0.0.1", multicast=False,
                 multicast_address="239.255.42.99", command_port=1510, data_port=1511,
                 rigid_body_id: int | None = 1, marker_id: int | None = None,
                 connect_timeout_s: float = 5.0, local_port: int = 0, source_ports=None,
                 clock=time.perf_counter):
        self.rigid_body_id, self.marker_id = rigid_body_id, marker_id
        self.server, self.local, self.local_port = server, local, local_port
        self.multicast, self.multicast_address = multicast, multicast_address
        self.command_port, self.data_port, self.timeout = command_port, data_port, connect_timeout_s
        self.source_ports = tuple(source_ports or (command_port, data_port))  # Motive's sockets
        self.clock = clock
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = None
        self._sockets: list[socket.socket] = []
        self._command = None
        self.protocol = None
        self._clock = ns.FrameClock()
        self._recording = False
        self._resyncs0 = 0
        self._times: list[float] = []
        self._points: list[tuple[float, float, float]] = []
        self._logged: set = set()
        self.counts = dict.fromkeys(ns.COUNTERS, 0)   # of the current/last recording
        self.totals = dict.fromkeys(ns.COUNTERS, 0)   # since connecting
        self.failure: BaseException | None = None
        self.connected = False

    @classmethod
    def from_config(cls, natnet: dict, **kw) -> "NatNetCapture":
        keys = ("server", "local", "local_port", "multicast", "multicast_address", "command_port",
                "data_port", "source_ports", "rigid_body_id", "marker_id", "connect_timeout_s")
        return cls(**{k: natnet[k] for k in keys}, **kw)

    @property
    def frames_seen(self) -> int:
        return self.totals["frames"]

    # -- connection -----------------------------------------------------------------------
    def _socket(self, host: str, port: int, key: str, shared: bool = False) -> socket.socket:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
        self._sockets.append(sock)
        try:
            if shared:  # the multicast group's port, shared with other clients; never a unicast one
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind((host, port))
        except OSError as exc:
            self._close_sockets()
            raise CaptureError(f"NatNet: cannot bind a socket to {host}:{port} ({key}: {exc.strerror})") from None
        return sock

    def connect(self) -> "NatNetCapture":
        if self.connected:
            return self
        self.protocol, self.failure, self._clock = None, None, ns.FrameClock()
        self._command = self._socket(self.local, self.local_port, "capture.natnet.local / local_port")
        if self.multicast:
            data = self._socket(self.multicast_address, self.data_port, "capture.natnet.multicast_address / data_port",
                                shared=True)
            try:
                data.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
                                socket.inet_aton(self.multicast_address) + socket.inet_aton(self.local))
            except OSError as exc:
                self._close_sockets()
                raise CaptureError(f"NatNet: cannot join {self.multicast_address} on {self.local} "
                                   f"(capture.natnet.multicast_address / local: {exc.strerror})") from None
        deadline = time.monotonic() + self.timeout
        try:
            self._send(NAT_CONNECT, b"Ping\0")
            while self.protocol is None:
                left = deadline - time.monotonic()
                if left <= 0:
                    refused = self.totals["refused"]
                    hint = (f"; {refused} packet(s) refused from other senders or ports, see the log" if refused
                            else ": is Motive streaming?")
                    raise CaptureError(f"no NatNet server answered at {self.server}:{self.command_port} within "
                                       f"{self.timeout:g} s (capture.natnet.server / command_port){hint}")
                self._receive(min(left, 0.1))
        except OSError as exc:
            self._close_sockets()
            raise CaptureError(f"NatNet: cannot reach {self.server}:{self.command_port} ({exc.strerror})") from None
        except BaseException:
            self._close_sockets()
            raise
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="natnet-capture", daemon=True)
        self._thread.start()
        self.connected = True
        return self

    def close(self) -> None:
        if self._thread is not None:
            self._stop.set()
            self._thread.join(timeout=2.0)
            self._thread = None
        self._close_sockets()
        self.connected = False

    def _close_sockets(self) -> None:
        for sock in self._sockets:
            sock.close()
        self._sockets = []

    def __enter__(self):
        return self.connect()

    def __exit__(self, *exc):
        self.close()

    # -- the receive loop -----------------------------------------------------------------
    def _send(self, message_id: int, payload: bytes = b"\0") -> None:
        self._command.sendto(struct.pack("<HH", message_id, len(payload)) + payload,
                             (self.server, self.command_port))

    def _run(self) -> None:
        next_keepalive = time.monotonic()
        try:
            while not self._stop.is_set():
                if not self.multicast and time.monotonic() >= next_keepalive:
                    self._send(NAT_KEEPALIVE)
                    next_keepalive = time.monotonic() + KEEPALIVE_S
                self._receive(0.05)
        except BaseException as exc:  # kept for stop(), which reports it instead of a short path
            self.failure = exc

    def _receive(self, timeout: float) -> None:
        ready, _, _ = select.select(self._sockets, [], [], timeout)
        for sock in ready:
            try:
                data, addr = sock.recvfrom(65535)
            except BlockingIOError:  # pragma: no cover - select said readable
                continue
            except ConnectionRefusedError:  # an ICMP answer to a keep-alive while Motive restarts
                continue
            self._packet(data, addr, self.clock())

    def _count(self, key: str) -> None:
        with self._lock:
            self.totals[key] += 1
            if self._recording:
                self.counts[key] += 1

    def _packet(self, data: bytes, addr, arrival: float) -> None:
        if addr[0] != self.server or addr[1] not in self.source_ports:
            self._count("refused")
            if addr not in self._logged and len(self._logged) < MAX_LOGGED_SENDERS:
                self._logged.add(addr)
                log.warning("natnet: refused a packet from %s:%d, not the server %s from port %s "
                            "(capture.natnet.server / source_ports)", addr[0], addr[1], self.server,
                            " or ".join(map(str, self.source_ports)))
            return
        try:
            message_id, body = ns.parse(data, self.protocol)
        except ns.BadPacket as exc:
            self._count("malformed")
            if self.totals["malformed"] <= MAX_LOGGED_SENDERS:  # a burst is counted, not logged
                log.warning("natnet: skipped a malformed packet from the server (%s)", exc)
            return
        if message_id == NAT_SERVERINFO:
            version = body.nat_net_protocol_version
            if not PROTOCOLS[0] <= version < PROTOCOLS[1]:
                raise CaptureError(f"NatNet server at {self.server} speaks protocol {version}, expected "
                                   f"{PROTOCOLS[0]} up to {PROTOCOLS[1]} (exclusive)")
            self.protocol = version
        elif message_id == NAT_FRAMEOFDATA:
            self._on_frame(body, arrival)

    def _position(self, frame):
        if self.rigid_body_id is not None:
            for body in frame.rigid_bodies or ():
                if body.id_num == self.rigid_body_id:
                    return body.pos if body.tracking_valid is not False else None
        else:
            for m in frame.labeled_markers or ():
                if m.id_num == self.marker_id:
                    return m.pos if m.param is None or not m.occluded else None
        return None

    def _on_frame(self, frame, arrival: float) -> None:
        pos = self._position(frame)
        pos = tuple(pos) if pos is not None and np.isfinite(pos).all() else (np.nan, np.nan, np.nan)
        self._count("frames")
        stamp = self._clock.admit(frame.prefix.frame_number, frame.suffix.timestamp, arrival)
        if stamp is None:
            if self._clock.period() is not None:
                self._count("glitches")
            return
        with self._lock:
            self.totals["resyncs"] = self._clock.resyncs
            if self._recording:
                self._times.append(stamp)
                self._points.append(pos)

    # -- recording ------------------------------------------------------------------------
    def start(self) -> None:
        with self._lock:
            self._times, self._points, self._recording = [], [], True
            self.counts = dict.fromkeys(ns.COUNTERS, 0)
            self._resyncs0 = self._clock.resyncs

    def stop(self) -> tuple[np.ndarray, np.ndarray]:
        """(arrival times on `clock`, positions mm (N, 3) with NaN when untracked)."""
        with self._lock:
            self._recording = False
            self.counts["resyncs"] = self._clock.resyncs - self._resyncs0
            t = np.array(self._times, float) + self._clock.min_offset
            p = np.array(self._points, float).reshape(-1, 3) * 1000.0
        if self.failure is not None:
            raise CaptureError(f"NatNet: the receive loop stopped ({self.failure})")
        skipped = {k: v for k, v in self.counts.items() if k != "frames" and v}
        if skipped:
            log.warning("natnet: this recording skipped packets: %s (and took %d frames from the server)",
                        ", ".join(f"{v} {k}" for k, v in skipped.items()), self.counts["frames"])
        return t, p


# -- a Motive stand-in for tests and demos ------------------------------------------------

def _frame_packet(frame_number: int, timestamp: float, body_id: int, pos_m, marker_id: int) -> bytes:
    """A NatNet 3.1 frame of data: one rigid body and one labeled marker at pos_m (or untracked)."""
    tracked = pos_m is not None
    x, y, z = pos_m if tracked else (0.0, 0.0, 0.0)
    b = bytearray()
    b += struct.pack("<I", frame_number)
    b += struct.pack("<I", 0)                                   # marker sets
    b += struct.pack("<I", 0)                                   # unlabeled markers
    b += struct.pack("<I", 1)                                   # rigid bodies
    b += struct.pack("<I3f4ffH", body_id, x, y, z, 0.0, 0.0, 0.0, 1.0, 0.0001, 1 if tracked else 0)
    b += struct.pack("<I", 0)                                   # skeletons
    b += struct.pack("<I", 1)                                   # labeled markers
    b += struct.pack("<I3ffHf", marker_id, x, y, z, 0.011, 0 if tracked else 1, 0.0)
    b += struct.pack("<I", 0)                                   # force plates
    b += struct.pack("<I", 0)                                   # devices
    stamp = int(max(timestamp, 0.0) * 1e7)  # the hi-res stamps are unsigned
    b += struct.pack("<IIdQQQH", 0, 0, timestamp, stamp, stamp, stamp, 0)
    return struct.pack("<HH", NAT_FRAMEOFDATA, len(b)) + bytes(b)


def _server_info_packet() -> bytes:
    payload = b"reuse fake Motive".ljust(256, b"\0") + bytes([3, 1, 0, 0]) + bytes([3, 1, 0, 0])
    return struct.pack("<HH", NAT_SERVERINFO, len(payload)) + payload


class FakeNatNetServer:
    """Unicast NatNet server on 127.0.0.1 streaming `path(t)` (metres, or None when occluded).

    `t` is seconds since the client connected. Frames go to the address the client's connect
    request came from (NatNet unicast)."""

    def __init__(self, path, rate_hz: float = 120.0, body_id: int = 1, marker_id: int = 1,
                 host: str = "127.0.0.1"):
        self.path, self.rate_hz, self.body_id, self.marker_id = path, rate_hz, body_id, marker_id
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, 0))
        self.sock.settimeout(0.02)
        self.host, self.command_port = self.sock.getsockname()
        self._stop = threading.Event()
        self._client = None
        self._t0 = None
        self.frames_sent = 0
        self._thread = threading.Thread(target=self._serve, name="fake-natnet", daemon=True)

    def start(self) -> "FakeNatNetServer":
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.sock.close()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    def _serve(self) -> None:
        period = 1.0 / self.rate_hz
        next_frame = time.perf_counter()
        frame = 0
        while not self._stop.is_set():
            try:
                data, addr = self.sock.recvfrom(4096)
                if len(data) >= 2 and struct.unpack_from("<H", data)[0] == NAT_CONNECT:
                    if self._t0 is None:
                        self._t0 = next_frame = time.perf_counter()
                    self._client = addr
                    self.sock.sendto(_server_info_packet(), addr)
            except socket.timeout:
                pass
            except OSError:  # pragma: no cover - socket closed under us
                break
            if self._client is None:
                continue
            now = time.perf_counter()
            while now >= next_frame:
                t = next_frame - self._t0
                pkt = _frame_packet(frame, t, self.body_id, self.path(t), self.marker_id)
                try:
                    self.sock.sendto(pkt, self._client)
                except OSError:  # pragma: no cover
                    pass
                frame += 1
                self.frames_sent += 1
                next_frame += period
            self.sock.settimeout(max(next_frame - time.perf_counter(), 0.0005))
