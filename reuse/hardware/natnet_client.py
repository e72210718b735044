"""Live OptiTrack capture over NatNet, on the PyPI package `natnet` (python-natnet-client).

Why that package: it is the maintained pure-Python NatNet client on PyPI (MIT, NatNet 2.x-4.1
frame parsing, unicast and multicast, background receive threads); we only add the recording
around it. Its caveats, handled here: it parses with native struct sizes (fine on 64-bit
Linux and macOS, not on Windows), and in unicast mode it answers every received packet with a
keep-alive, which Motive ignores.

`NatNetCapture` puts every frame on time.perf_counter(), the clock of the driver's control loop,
so the path lines up with the played trajectory without a manual offset. Arrival times jitter
by several ms (UDP, the receive thread), so a frame's time is its Motive timestamp plus the
smallest (arrival - timestamp) seen since connecting: the least-delayed frame fixes the clock
offset, and what remains is the stream's minimum latency (about a ms on a LAN). `FakeNatNetServer` is a
minimal Motive stand-in on 127.0.0.1 used by the tests and demos: it answers the connect
request with server info (NatNet 3.1) and streams synthetic frames at 120 Hz.
"""

from __future__ import annotations

import socket
import struct
import threading
import time

import numpy as np

from .capture import CaptureError

NAT_CONNECT, NAT_SERVERINFO, NAT_FRAMEOFDATA, NAT_KEEPALIVE = 0, 1, 7, 10


class NatNetCapture:
    """Collect (arrival time, position) of one rigid body or labeled marker from a NatNet stream.

    Positions arrive in metres in Motive's frame and are returned in mm (calibration is the
    caller's, see capture.mocap_path). Frames where the body is untracked or the marker
    occluded are recorded as NaN, so the gap filler sees occlusions."""

    def __init__(self, server="127.0.0.1", local="127.0.0.1", multicast=False,
                 multicast_address="239.255.42.99", command_port=1510, data_port=1511,
                 rigid_body_id: int | None = 1, marker_id: int | None = None,
                 connect_timeout_s: float = 5.0, clock=time.perf_counter):
        from natnet import NatNetClient

        self.rigid_body_id, self.marker_id = rigid_body_id, marker_id
        self.server, self.command_port, self.timeout = server, command_port, connect_timeout_s
        self.clock = clock
        self._client = NatNetClient(server_ip_address=server, local_ip_address=local,
                                    multicast_address=multicast_address, command_port=command_port,
                                    data_port=data_port, use_multicast=multicast)
        self._client.on_data_frame_received_event.handlers.append(self._on_frame)
        self._lock = threading.Lock()
        self._recording = False
        self._times: list[float] = []
        self._min_offset = np.inf
        self._points: list[tuple[float, float, float]] = []
        self.frames_seen = 0
        self.connected = False

    @classmethod
    def from_config(cls, natnet: dict, **kw) -> "NatNetCapture":
        return cls(natnet["server"], natnet["local"], natnet["multicast"], natnet["multicast_address"],
                   natnet["command_port"], natnet["data_port"], natnet["rigid_body_id"], natnet["marker_id"],
                   natnet["connect_timeout_s"], **kw)

    def connect(self) -> "NatNetCapture":
        try:
            self._client.connect(timeout=self.timeout)
        except TimeoutError:
            raise CaptureError(f"no NatNet server answered at {self.server}:{self.command_port} within "
                               f"{self.timeout:g} s (capture.natnet.server / command_port): is Motive "
                               f"streaming?") from None
        except OSError as exc:
            raise CaptureError(f"NatNet: cannot open sockets for {self.server}:{self.command_port} ({exc})") from None
        self._client.run_async()
        self.connected = True
        return self

    def close(self) -> None:
        if self.connected:
            self._client.shutdown()
            self.connected = False

    def __enter__(self):
        return self.connect()

    def __exit__(self, *exc):
        self.close()

    def _on_frame(self, frame) -> None:
        t = self.clock()
        pos = (np.nan, np.nan, np.nan)
        if self.rigid_body_id is not None:
            for body in frame.rigid_bodies or ():
                if body.id_num == self.rigid_body_id:
                    if body.tracking_valid is not False:
                        pos = body.pos
                    break
        else:
            for m in frame.labeled_markers or ():
                if m.id_num == self.marker_id:
                    if m.param is None or not m.occluded:
                        pos = m.pos
                    break
        stamp = frame.suffix.timestamp
        with self._lock:
            self.frames_seen += 1
            self._min_offset = min(self._min_offset, t - stamp)
            if self._recording:
                self._times.append(stamp)
                self._points.append(tuple(pos))

    def start(self) -> None:
        with self._lock:
            self._times, self._points, self._recording = [], [], True

    def stop(self) -> tuple[np.ndarray, np.ndarray]:
        """(arrival times on `clock`, positions mm (N, 3) with NaN when untracked)."""
        with self._lock:
            self._recording = False
            t = np.array(self._times, float) + self._min_offset
            p = np.array(self._points, float).reshape(-1, 3) * 1000.0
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
    stamp = int(timestamp * 1e7)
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
                    self._client, self._t0 = addr, time.perf_counter()
                    next_frame = self._t0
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
