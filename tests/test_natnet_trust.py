"""What the NatNet capture trusts: its bound interface, the sender of each packet, the packet's
bytes and its timestamp. Real UDP sockets on 127.0.0.x (Linux routes all of 127/8 to lo): a
socket on 127.0.0.2, or on 127.0.0.1 at another port, plays another local user."""

import os
import socket
import struct
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from reuse.robot import arm, dmp
from reuse.errors import ConfigError
from reuse.hardware.capture import CaptureError
from reuse.hardware.config import load_config, validate
from reuse.hardware.hybrid import HybridEnvironment
from reuse.hardware.journal import PREFIX
from reuse.hardware import natnet_client
from reuse.hardware.natnet_client import FakeNatNetServer, NatNetCapture, _frame_packet
from reuse.sim.scene import run_marker_path
from reuse.sim.task import resolve_task

PERIOD = 1 / 120.0
GENUINE = (0.25, -0.01, 0.30)    # metres, where the fake Motive sees the body
FORGED = (0.40, 0.0, 0.02)


def udp_sockets() -> dict[int, tuple[str, int]]:
    """inode -> (local address, port) of every UDP socket this process holds (from /proc)."""
    inodes = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            link = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(int(link[8:-1]))
    out = {}
    with open("/proc/net/udp") as fh:
        for line in fh.readlines()[1:]:
            cols = line.split()
            if int(cols[9]) in inodes:
                host, port = cols[1].split(":")
                out[int(cols[9])] = (socket.inet_ntoa(struct.pack("<I", int(host, 16))), int(port, 16))
    return out


def wait_for(predicate, timeout_s=3.0):
    deadline = time.monotonic() + timeout_s
    while not predicate() and time.monotonic() < deadline:
        time.sleep(0.01)
    return predicate()


def connect(server, **kw):
    return NatNetCapture(command_port=server.command_port, data_port=server.command_port + 1, **kw).connect()


def client_ports(before, server):
    """The ports the client opened (every UDP socket new since `before`, but the server's)."""
    return sorted({port for inode, (_, port) in udp_sockets().items()
                   if inode not in before and port != server.command_port})


def record(client, server, frames):
    """Record until the server has sent `frames` more frames (bounded)."""
    client.start()
    target = server.frames_sent + frames
    assert wait_for(lambda: server.frames_sent >= target, 5.0)
    time.sleep(0.03)
    return client.stop()


def record_genuine(frames):
    """A client's recording of `frames` genuine frames, with the perf_counter time it started at."""
    with FakeNatNetServer(lambda t: GENUINE) as server:
        client = connect(server)
        try:
            start = time.perf_counter()
            t, _ = record(client, server, frames)
        finally:
            client.close()
    return server, client, start, t


def test_sockets_are_bound_to_the_local_interface_only():
    with FakeNatNetServer(lambda t: GENUINE) as server:
        before = udp_sockets()
        client = connect(server)
        try:
            opened = {inode: addr for inode, addr in udp_sockets().items()
                      if inode not in before and addr[1] != server.command_port}
        finally:
            client.close()
    assert opened and all(host == "127.0.0.1" for host, _ in opened.values()), opened


def test_frames_from_other_senders_are_refused_and_counted():
    """Forged frames put the body elsewhere, from 127.0.0.2 and from 127.0.0.1 at another
    port, sent to every socket of the client; none is recorded, each is counted."""
    with FakeNatNetServer(lambda t: GENUINE) as server:
        before = udp_sockets()
        client = connect(server)
        ports = client_ports(before, server)
        senders = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2)]
        try:
            senders[0].bind(("127.0.0.2", 0))
            senders[1].bind(("127.0.0.1", 0))
            client.start()
            sent = 0
            for n in range(40):
                for s in senders:
                    for port in ports:
                        s.sendto(_frame_packet(10_000 + n, 100.0 + n * PERIOD, 1, FORGED, 1), ("127.0.0.1", port))
                        sent += 1
                time.sleep(0.002)
            time.sleep(0.1)
            t, p = client.stop()
        finally:
            client.close()
            for s in senders:
                s.close()
    assert len(p) > 5
    np.testing.assert_allclose(p, np.tile(np.array(GENUINE) * 1000, (len(p), 1)), atol=1e-3)
    assert client.counts["refused"] == sent and client.totals["refused"] == sent


def frame_with_counts(n, stamp, bodies=None):
    pkt = bytearray(_frame_packet(n, stamp, 1, GENUINE, 1))
    if bodies is not None:
        struct.pack_into("<I", pkt, 4 + 12, bodies)  # after the frame number and two empty counts
    return bytes(pkt)


def test_malformed_packets_are_skipped_and_counted_and_the_capture_goes_on():
    with FakeNatNetServer(lambda t: GENUINE) as server:
        client = connect(server)
        try:
            assert wait_for(lambda: client.frames_seen > 10)
            client.start()
            good = frame_with_counts(50_000, 0.5)
            bad = [good[:30],                                                 # truncated, header says more
                   struct.pack("<HH", 7, 26) + good[4:30],                     # truncated, header agrees
                   b"\x07\x00\x10\x00" + bytes(range(0xF0, 0x100)),            # garbage
                   frame_with_counts(50_001, 0.5, bodies=0xFFFFFFFF),         # 4 billion rigid bodies
                   b"\x07",                                                    # shorter than a header
                   good + b"\x00\x00"]                                         # trailing bytes
            for pkt in bad:
                server.sock.sendto(pkt, server._client)  # from the server's own address and port
            target = server.frames_sent + 20
            assert wait_for(lambda: server.frames_sent >= target)
            time.sleep(0.03)
            t, p = client.stop()
        finally:
            client.close()
    assert len(t) >= 20  # frames after the bad packets are still recorded
    np.testing.assert_allclose(p, np.tile(np.array(GENUINE) * 1000, (len(p), 1)), atol=1e-3)
    assert client.counts["malformed"] == len(bad)


def test_a_huge_channel_count_fails_before_any_allocation():
    from reuse.hardware.natnet_stream import BadPacket, parse
    from natnet.version import Version

    b = bytearray(struct.pack("<I", 1) + struct.pack("<I", 0) * 5)   # frame 1; no marker sets ... labeled markers
    b += struct.pack("<I", 1) + struct.pack("<III", 3, 1, 0xFFFFFFFF)  # a force plate channel of 4e9 values
    pkt = struct.pack("<HH", 7, len(b)) + bytes(b)
    with pytest.raises(BadPacket, match=rf"needs {4 * 0xFFFFFFFF} bytes at offset {len(pkt)}, the packet has 0"):
        parse(pkt, Version(3, 1))


def stamp_errors(monkeypatch, errors):
    """Make the fake Motive add errors[n] seconds to the timestamp of its frame n."""
    frame_packet = natnet_client._frame_packet
    monkeypatch.setattr(natnet_client, "_frame_packet",
                        lambda n, stamp, *a: frame_packet(n, stamp + errors.get(n, 0.0), *a))


def test_timestamp_glitches_are_dropped_and_do_not_shift_later_frames(monkeypatch):
    """Frame 30 claims a time 1000 s ahead, frame 45 one 0.3 s behind: both are dropped,
    counted, and every other frame stays on the stream's 120 Hz line on perf_counter."""
    stamp_errors(monkeypatch, {30: 1000.0, 45: -0.3})
    server, client, start, t = record_genuine(70)
    assert server.frames_sent > 46
    steps = np.diff(t) / PERIOD
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-4)
    assert np.all(steps > 0.5) and np.round(steps).tolist().count(2.0) == 2  # a hole at each glitch
    assert start - 0.05 < t[0] < start + 0.1
    assert client.counts["glitches"] == 2


def test_a_lasting_jump_of_the_stream_clock_is_followed_without_a_shift(monkeypatch):
    """From frame 30 on, every timestamp is 5 s later (Motive's timeline jumped): after a few
    frames the clock continues from them, and the local times stay continuous."""
    stamp_errors(monkeypatch, {n: 5.0 for n in range(30, 2000)})
    server, client, start, t = record_genuine(70)
    steps = np.diff(t) / PERIOD
    assert np.all(steps > 0.5) and steps.max() < 4.5  # two frames lost at the jump, no 5 s step
    assert start - 0.05 < t[0] < start + 0.1 and t[-1] < time.perf_counter()
    assert client.counts["resyncs"] == 1 and client.counts["glitches"] == 2


@pytest.mark.parametrize("key, value, expected", [
    ("server", "motive.local", "the IPv4 address of the Motive machine"),
    ("server", "0.0.0.0", "the IPv4 address of the Motive machine"),
    ("local", "0.0.0.0", "the IPv4 address of this machine's interface"),
    ("local", "127.0.0.300", "the IPv4 address of this machine's interface"),
    ("multicast_address", "10.0.0.9", r"an IPv4 multicast group \(224.0.0.0/4\)"),
    ("local_port", 70000, r"an integer in \[0, 65535\]"),
    ("local_port", -1, r"an integer in \[0, 65535\]"),
    ("source_ports", 1511, r"null or a list of ports"),
])
def test_bad_natnet_addresses_and_ports_name_the_file_and_key(key, value, expected):
    raw = load_config().to_dict()
    raw["capture"]["natnet"][key] = value
    with pytest.raises(ConfigError, match=rf"^config/hardware.yaml: key 'capture.natnet.{key}' is "
                                          rf"{value!r}, expected {expected}"):
        validate(raw, "config/hardware.yaml")


def test_a_source_port_out_of_range_names_its_index():
    raw = load_config().to_dict()
    raw["capture"]["natnet"]["source_ports"] = [1511, 70000]
    with pytest.raises(ConfigError, match=r"^config/hardware.yaml: key 'capture.natnet.source_ports\[1\]' is "
                                          r"70000, expected an integer in \[1, 65535\]"):
        validate(raw, "config/hardware.yaml")


def test_a_server_answering_from_another_port_is_refused_and_said_so():
    """source_ports lists the ports Motive sends from; the fake's own port is not in it."""
    with FakeNatNetServer(lambda t: GENUINE) as server:
        with pytest.raises(CaptureError, match=r"no NatNet server answered .* packet\(s\) refused from other "
                                               r"senders or ports"):
            connect(server, source_ports=[server.command_port + 7], connect_timeout_s=0.3)


def test_a_loopback_client_cannot_reach_a_remote_server():
    raw = load_config().to_dict()
    raw["capture"]["natnet"]["server"] = "192.168.1.20"
    with pytest.raises(ConfigError, match=r"key 'capture.natnet.local' is '127.0.0.1', expected the address "
                                          r"of this machine on the network of the server 192.168.1.20"):
        validate(raw, "config/hardware.yaml")


def test_the_cli_refuses_a_bad_address_in_one_line(tmp_path):
    path = tmp_path / "hardware.yaml"
    path.write_text("capture:\n  natnet:\n    server: not-an-ip\n")
    proc = subprocess.run([sys.executable, "-m", "reuse", "emulate-bus", "--hardware-config", str(path),
                           "--duration", "0.1"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.strip().splitlines() == [
        f"error: {path}: key 'capture.natnet.server' is 'not-an-ip', expected the IPv4 address of the "
        f"Motive machine"]


def test_a_bind_to_an_address_not_of_this_machine_is_one_clear_error():
    with FakeNatNetServer(lambda t: GENUINE) as server:
        with pytest.raises(CaptureError, match=r"cannot bind a socket to 192.0.2.1:0 \(capture.natnet.local"):
            connect(server, local="192.0.2.1")


# -- end to end: the hybrid environment with another local user forging frames -----------

def test_forged_frames_do_not_reach_the_interaction_and_are_in_its_record(tmp_path):
    """The fake Motive films the emulated arm; meanwhile frames that put the marker on the cube
    arrive from 127.0.0.2. The replayed path is the arm's, and the record counts the refusals."""
    from reuse.hardware.emulator import BusEmulator

    task = resolve_task("cube45")
    fast = dmp.DmpParams(real_time_per_tau_s=1.0)
    rng = np.random.default_rng(3)
    b = dmp.motor_bounds()
    x = rng.uniform(b[:, 0], b[:, 1])
    x[:-2] *= 0.3
    cube = (task.position_mm[0] / 1000, task.position_mm[1] / 1000, task.size_mm / 2000)
    with BusEmulator() as emu:
        jm = load_config().joint_map

        def camera(_t):
            ticks = [s.pos for s in emu.bus.servos]
            return tuple(arm.forward_kinematics(jm.to_deg(np.array(ticks))) / 1000.0)

        with FakeNatNetServer(camera) as server:
            raw = load_config().to_dict()
            raw["capture"]["source"] = "natnet"
            raw["capture"]["natnet"].update(command_port=server.command_port, data_port=server.command_port + 1)
            before = udp_sockets()
            with HybridEnvironment(task, validate(raw), port=emu.port, journal_dir=tmp_path,
                                   packet_timeout_ms=500.0, dmp_params=fast) as env:
                ports = client_ports(before, server)
                forger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                forger.bind(("127.0.0.2", 0))
                stop = threading.Event()

                def forge():  # stamped on the genuine stream's clock, as a sniffing forger would
                    n = 0
                    while not stop.is_set() and n < 5000:
                        stamp = time.perf_counter() - server._t0
                        for port in ports:
                            forger.sendto(_frame_packet(n, stamp, 1, cube, 1), ("127.0.0.1", port))
                        n += 1
                        time.sleep(0.004)

                thread = threading.Thread(target=forge)
                thread.start()
                try:
                    o = env.execute(x)
                finally:
                    stop.set()
                    thread.join()
                    forger.close()
    fk = arm.forward_kinematics(o.recording.q_deg)
    err = np.linalg.norm(o.recording.marker_mm - fk, axis=1)
    assert np.median(err) < 3.0 and err.max() < 15.0  # no sample jumps to the cube
    genuine = run_marker_path(o.recording.time_s, fk, task).effect
    assert bool(o.effect[2]) == bool(genuine[2])
    with np.load(next(tmp_path.glob(f"{PREFIX}*.npz"))) as z:
        assert int(z["capture_refused"]) > 50 and int(z["capture_malformed"]) == 0


def test_frame_clock_drops_repeats_and_nan_and_follows_a_counter_restart():
    """The clock on its own: frame numbers that repeat, a NaN timestamp, then Motive's counter
    and timeline starting again from 0 (a resync, local times kept continuous)."""
    from reuse.hardware.natnet_stream import FrameClock

    clock = FrameClock()
    arrival = lambda n: 50.0 + n * PERIOD  # noqa: E731 - a stream with no latency
    kept = {n: clock.admit(n, n * PERIOD, arrival(n)) for n in range(20)}
    assert [n for n, s in kept.items() if s is None] == list(range(FrameClock.MIN_STEPS))  # warming up
    assert clock.admit(19, 19 * PERIOD, arrival(19)) is None          # a repeat
    assert clock.admit(20, float("nan"), arrival(20)) is None          # no timestamp
    assert clock.admit(21, 21 * PERIOD, arrival(21)) == pytest.approx(21 * PERIOD)
    restarted = [clock.admit(k, k * PERIOD, arrival(22 + k)) for k in range(6)]
    assert restarted[:2] == [None, None] and clock.resyncs == 1
    np.testing.assert_allclose(restarted[2:], [(22 + k) * PERIOD for k in range(2, 6)], atol=1e-9)
    assert clock.min_offset == pytest.approx(50.0)
