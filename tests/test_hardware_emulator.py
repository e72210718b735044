"""The servo-bus emulator at byte level: packets, checksum, status return level, error bits,
motion model and faults (a fake clock, no pty), then the real dynamixel-sdk over the pty."""

import math
import subprocess
import sys

import pytest
from dynamixel_sdk import COMM_RX_CORRUPT, COMM_RX_TIMEOUT, COMM_SUCCESS, PacketHandler, PortHandler

from reuse.hardware import control_table as ct
from reuse.hardware.emulator import (BusEmulator, Fault, ServoBus, checksum, parse_fault,
                                     status_packet)
from reuse.errors import ReuseError


def instruction(servo_id, inst, params=b""):
    body = bytes([servo_id, len(params) + 2, inst]) + bytes(params)
    return b"\xff\xff" + body + bytes([checksum(body)])


def parse_status(packet):
    assert packet[:2] == b"\xff\xff"
    assert checksum(packet[2:-1]) == packet[-1]
    return packet[2], packet[4], packet[5:-1]  # id, error, params


def send(bus, packet, now=0.0):
    return [p for _, p in bus.feed(packet, now)]


def write(servo_id, addr, data):
    return instruction(servo_id, 3, bytes([addr]) + bytes(data))


def read(servo_id, addr, n):
    return instruction(servo_id, 2, [addr, n])


@pytest.fixture
def bus():
    return ServoBus.arm()


@pytest.fixture
def wide_sdk_timeout(monkeypatch):
    """The stock SDK's packet timeout is 2 x LATENCY_TIMER + 2 ms (34 ms); widen it (tests only)
    so a loaded machine cannot fake a missing reply."""
    import dynamixel_sdk.port_handler as sdk_port

    monkeypatch.setattr(sdk_port, "LATENCY_TIMER", 250)


def test_ping_reply_is_the_manual_example_and_models_match(bus):
    assert send(bus, instruction(1, 1)) == [b"\xff\xff\x01\x02\x00\xfc"]
    for servo_id, model in zip(range(1, 7), (64, 64, 64, 28, 28, 28)):
        _, err, data = parse_status(send(bus, read(servo_id, ct.MODEL_NUMBER, 2))[0])
        assert err == 0 and data[0] | data[1] << 8 == model
    assert send(bus, instruction(7, 1)) == []  # no such servo: silence


def test_bad_checksum_sets_bit_4_and_changes_nothing(bus):
    packet = bytearray(write(2, ct.GOAL_POSITION, [0x00, 0x03]))
    packet[-1] ^= 0xFF
    _, err, _ = parse_status(send(bus, bytes(packet))[0])
    assert err == ct.ERR_CHECKSUM
    assert bus.servo(2).word(ct.GOAL_POSITION) == 512


def test_status_return_level(bus):
    send(bus, write(3, ct.STATUS_RETURN_LEVEL, [1]))
    assert send(bus, write(3, ct.LED, [1])) == []            # level 1: writes are silent
    assert len(send(bus, read(3, ct.LED, 1))) == 1           # ... reads answer
    send(bus, write(3, ct.STATUS_RETURN_LEVEL, [0]))
    assert send(bus, read(3, ct.LED, 1)) == []               # level 0: only ping answers
    assert len(send(bus, instruction(3, 1))) == 1
    assert send(bus, write(0xFE, ct.LED, [1])) == []         # broadcast never answers


def test_return_delay_is_two_microseconds_per_unit(bus):
    [(delay, _)] = bus.feed(instruction(1, 1), 0.0)
    assert delay == pytest.approx(250 * 2e-6)
    send(bus, write(1, ct.RETURN_DELAY, [0]))
    [(delay, _)] = bus.feed(instruction(1, 1), 0.0)
    assert delay == 0


def test_range_angle_and_instruction_errors(bus):
    _, err, _ = parse_status(send(bus, write(1, ct.GOAL_POSITION, [0x00, 0x08]))[0])  # 2048 > 1023
    assert err == ct.ERR_RANGE and bus.servo(1).word(ct.GOAL_POSITION) == 512
    _, err, _ = parse_status(send(bus, write(1, ct.PRESENT_POSITION, [0, 0]))[0])     # read only
    assert err == ct.ERR_RANGE
    send(bus, write(1, ct.CW_ANGLE_LIMIT, [200, 0, 0x20, 0x03]))                      # 200..800
    _, err, _ = parse_status(send(bus, write(1, ct.GOAL_POSITION, [100, 0]))[0])
    assert err == ct.ERR_ANGLE and bus.servo(1).word(ct.GOAL_POSITION) == 200       # clamped
    _, err, _ = parse_status(send(bus, write(1, ct.GOAL_POSITION, [0x00, 0x02]))[0])
    assert err == 0                                                                  # cleared
    _, err, _ = parse_status(send(bus, instruction(1, 0x92, [0, 2, 1, 36]))[0])      # no bulk read
    assert err == ct.ERR_INSTRUCTION


def test_sync_write_reaches_every_servo_and_replies_nothing(bus):
    params = [ct.GOAL_POSITION, 4]
    for servo_id in range(1, 7):
        params += [servo_id, 100 + servo_id, 1, 50, 0]
    assert send(bus, instruction(0xFE, 0x83, params)) == []
    assert [bus.servo(i).word(ct.GOAL_POSITION) for i in range(1, 7)] == [356 + i for i in range(1, 7)]
    assert all(bus.servo(i).word(ct.MOVING_SPEED) == 50 for i in range(1, 7))


def test_stream_resyncs_on_noise_and_split_packets(bus):
    packet = instruction(4, 1)
    out = bus.feed(b"\x13\x00\xff" + packet[:3], 0.0) + bus.feed(packet[3:], 0.001)
    assert [p for _, p in out] == [status_packet(4, 0)]
    # A half packet left over for longer than the inter-byte timeout is dropped.
    assert bus.feed(packet[:4], 1.0) == []
    assert [p for _, p in bus.feed(packet, 1.5)] == [status_packet(4, 0)]


def test_first_order_motion_with_speed_cap_and_compliance(bus):
    s = bus.servo(1)
    send(bus, write(1, ct.TORQUE_ENABLE, [1]), 0.0)
    tau = s.model.time_constant_s
    knee = s.max_ticks_per_s() * tau  # closer than this the no-load speed does not bind
    send(bus, write(1, ct.GOAL_POSITION, [542 & 0xFF, 542 >> 8]), 0.0)
    assert 30 < knee
    send(bus, instruction(1, 1), tau)  # after one time constant: 63 % of the step
    assert s.pos - 512 == pytest.approx(30 * (1 - math.exp(-1)), rel=1e-6)
    # A long step starts at the no-load speed.
    send(bus, write(1, ct.GOAL_POSITION, [0x58, 0x02]), 20 * tau)  # 600
    start = s.pos
    send(bus, instruction(1, 1), 20 * tau + 0.01)
    assert s.pos - start == pytest.approx(0.01 * s.max_ticks_per_s(), rel=1e-6)
    send(bus, instruction(1, 1), 40 * tau)
    assert s.pos == pytest.approx(600, abs=1e-6)
    # Speed cap: 10 units = 1.11 rpm = 22.7 ticks/s, far below tau dynamics: a ramp.
    send(bus, write(1, ct.MOVING_SPEED, [10, 0]), 40 * tau)
    send(bus, write(1, ct.GOAL_POSITION, [0x00, 0x02]), 40 * tau)  # back to 512
    send(bus, instruction(1, 1), 40 * tau + 1.0)
    assert 600 - s.pos == pytest.approx(ct.ticks_per_second(10), rel=1e-6)
    # Compliance margin: the servo stops `margin` ticks short of the goal.
    send(bus, write(1, ct.CW_COMPLIANCE_MARGIN, [5, 5]), 30.0)
    send(bus, write(1, ct.MOVING_SPEED, [0, 0]), 30.0)
    send(bus, write(1, ct.GOAL_POSITION, [0x58, 0x02]), 30.0)  # 600 again
    send(bus, instruction(1, 1), 40.0)
    assert s.pos == pytest.approx(600 - 5, abs=1e-6)
    assert s.word(ct.PRESENT_POSITION) == 595


def test_torque_off_servo_does_not_move(bus):
    send(bus, write(2, ct.GOAL_POSITION, [0x58, 0x02]), 0.0)
    send(bus, instruction(2, 1), 5.0)
    assert bus.servo(2).pos == 512


def test_overload_shuts_torque_down_until_reenabled(bus):
    send(bus, write(5, ct.TORQUE_ENABLE, [1]))
    bus.inject(Fault("overload", 5, after=1))
    _, err, _ = parse_status(send(bus, read(5, ct.PRESENT_POSITION, 2))[0])
    assert err == 0  # `after` = 1 packet addressed to servo 5 first
    _, err, _ = parse_status(send(bus, read(5, ct.PRESENT_POSITION, 2))[0])
    assert err == ct.ERR_OVERLOAD and not bus.servo(5).torque_on  # alarm shutdown 0x24
    _, err, _ = parse_status(send(bus, read(5, ct.PRESENT_POSITION, 2))[0])
    assert err == ct.ERR_OVERLOAD  # latched
    send(bus, write(5, ct.TORQUE_ENABLE, [1]))
    _, err, _ = parse_status(send(bus, read(5, ct.PRESENT_POSITION, 2))[0])
    assert err == 0 and bus.servo(5).torque_on


def test_overheat_and_voltage_bits(bus):
    bus.inject(Fault("overheat", 1))
    _, err, data = parse_status(send(bus, read(1, ct.PRESENT_TEMPERATURE, 1))[0])
    assert err == ct.ERR_OVERHEAT and data[0] > 80
    bus.inject(Fault("voltage", 2))
    _, err, _ = parse_status(send(bus, instruction(2, 1))[0])
    assert err == ct.ERR_VOLTAGE


def test_reply_faults(bus):
    good = send(bus, read(3, ct.PRESENT_POSITION, 2))[0]
    bus.inject(Fault("drop", 3, count=2))
    assert send(bus, read(3, ct.PRESENT_POSITION, 2)) == []
    assert send(bus, read(3, ct.PRESENT_POSITION, 2)) == []
    assert send(bus, read(3, ct.PRESENT_POSITION, 2)) == [good]
    bus.inject(Fault("corrupt", 3))
    bad = send(bus, read(3, ct.PRESENT_POSITION, 2))[0]
    assert bad[:-1] == good[:-1] and bad[-1] != good[-1]
    bus.inject(Fault("truncate", 3))
    assert send(bus, read(3, ct.PRESENT_POSITION, 2)) == [good[:-2]]
    bus.inject(Fault("garble", 3))
    _, err, data = parse_status(send(bus, read(3, ct.PRESENT_POSITION, 2))[0])
    assert err == ct.ERR_CHECKSUM and data == b""


def test_each_pending_garble_corrupts_its_own_instruction(bus):
    """garble:3x2 corrupts two instructions in a row, each answered with an intact checksum-error
    reply (so the driver's retry fails too); the third instruction is served."""
    good = send(bus, read(3, ct.PRESENT_POSITION, 2))[0]
    bus.inject(Fault("garble", 3, count=2))
    for _ in range(2):
        replies = send(bus, read(3, ct.PRESENT_POSITION, 2))
        assert len(replies) == 1 and replies[0].startswith(b"\xff\xff")  # no noise in front
        assert parse_status(replies[0]) == (3, ct.ERR_CHECKSUM, b"")
    assert send(bus, read(3, ct.PRESENT_POSITION, 2)) == [good]
    bus.inject(Fault("drop", 3))
    bus.inject(Fault("garble", 3))  # queued behind the drop: the next instruction after it
    assert send(bus, read(3, ct.PRESENT_POSITION, 2)) == []
    assert parse_status(send(bus, read(3, ct.PRESENT_POSITION, 2))[0])[1] == ct.ERR_CHECKSUM
    assert send(bus, read(3, ct.PRESENT_POSITION, 2)) == [good]


def test_parse_fault():
    assert parse_fault("corrupt:2x3@50") == Fault("corrupt", 2, 3, 50)
    assert parse_fault("overload:4") == Fault("overload", 4)
    with pytest.raises(ReuseError, match="KIND:ID"):
        parse_fault("drop")
    with pytest.raises(ReuseError, match="unknown"):
        parse_fault("melt:1")


def test_real_sdk_over_the_pty(wide_sdk_timeout):
    """dynamixel-sdk's own PortHandler and Protocol 1.0 packet handler against the pty."""
    with BusEmulator() as emu:
        port = PortHandler(emu.port)
        assert port.openPort() and port.setBaudRate(1000000)
        ph = PacketHandler(1.0)
        try:
            assert [ph.ping(port, i)[0] for i in range(1, 7)] == [64, 64, 64, 28, 28, 28]
            assert ph.write2ByteTxRx(port, 6, ct.GOAL_POSITION, 700) == (COMM_SUCCESS, 0)
            assert ph.read2ByteTxRx(port, 6, ct.GOAL_POSITION) == (700, COMM_SUCCESS, 0)
            emu.inject(Fault("corrupt", 6))
            assert ph.read2ByteTxRx(port, 6, ct.PRESENT_POSITION)[1] == COMM_RX_CORRUPT
            emu.inject(Fault("drop", 6))
            assert ph.read2ByteTxRx(port, 6, ct.PRESENT_POSITION)[1] == COMM_RX_TIMEOUT
            assert ph.read2ByteTxRx(port, 6, ct.PRESENT_POSITION) == (512, COMM_SUCCESS, 0)
        finally:
            port.closePort()


def test_emulate_bus_command_prints_a_port_the_sdk_can_use(wide_sdk_timeout):
    proc = subprocess.Popen([sys.executable, "-m", "reuse", "emulate-bus", "--duration", "20",
                             "--fault", "overload:2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        path = proc.stdout.readline().strip()
        assert path.startswith("/dev/pts/")
        port = PortHandler(path)
        port.openPort()
        ph = PacketHandler(1.0)
        assert ph.ping(port, 1)[:2] == (64, COMM_SUCCESS)
        assert ph.ping(port, 2)[2] == ct.ERR_OVERLOAD  # the --fault fired on its first packet
        port.closePort()
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_emulate_bus_rejects_a_fault_on_a_missing_servo():
    out = subprocess.run([sys.executable, "-m", "reuse", "emulate-bus", "--fault", "drop:9"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == ["error: --fault drop:9: no servo with ID 9, expected one of "
                                               "[1, 2, 3, 4, 5, 6]"]
