"""Servo readings taken on trust: a present position with a valid checksum that no servo could
give (outside 10 bits, beyond the joint's soft limits, or a jump faster than the model turns)
stops the arm, on dynamixel-sdk against the emulated bus with a forged reply."""

import json

import numpy as np
import pytest

from reuse.robot import dmp
from reuse.errors import ReuseError
from reuse.hardware import control_table as ct
from reuse.hardware.config import load_config
from reuse.hardware.driver import ArmDriver, HardwareError
from reuse.hardware.emulator import BusEmulator, Fault, parse_fault
from reuse.hardware.hybrid import HybridEnvironment
from reuse.hardware.journal import PREFIX
from reuse.sim.task import resolve_task

TIMEOUT_MS = 500.0  # widened for the tests only, as in tests/test_hardware_driver.py


@pytest.fixture
def emulator():
    with BusEmulator() as emu:
        yield emu


@pytest.fixture
def driver(emulator):
    with ArmDriver(load_config(), port=emulator.port, packet_timeout_ms=TIMEOUT_MS) as d:
        yield d


def sweep(seconds=0.5, amplitude=20.0, rate=100.0):
    t = np.arange(int(seconds * rate) + 1) / rate
    return t, amplitude * (np.sin(np.pi * t / t[-1]) ** 2)[:, None] * np.array([1, -1, 1, -1, 1, -1])


def torques(emu):
    return [s["torque"] for s in emu.snapshot()]


def test_the_emulator_forges_a_present_position_with_a_valid_checksum(emulator, driver):
    """The fault itself: the next reads of servo 3's present position report the forged value,
    the SDK accepts each reply, then the real position comes back."""
    emulator.inject(Fault("forge", 3, count=2, value=700))
    values = [driver.ph.read2ByteTxRx(driver.port, 3, ct.PRESENT_POSITION) for _ in range(3)]
    assert [(v, r, e) for v, r, e in values] == [(700, 0, 0), (700, 0, 0), (512, 0, 0)]
    assert parse_fault("forge:2x5@60=1023") == Fault("forge", 2, 5, 60, 1023)
    for bad in ("forge:2", "forge:2=70000", "drop:2=5"):
        with pytest.raises(ReuseError, match=r"value is .*, expected (ticks 0..65535|none)"):
            parse_fault(bad)


@pytest.mark.parametrize("value, message", [
    (1023, r"^servo 2 \(joint 2\) read a present position of 1023 ticks \(\+149\.9 deg\), beyond the joint's "
           r"soft limits \[-102, 102\] deg \(servos\.soft_limits_deg\[1\]\) by more than 5 ticks, where no servo "
           r"can be driven; torque switched off on all servos$"),
    (65535, r"^servo 2 \(joint 2\) read a present position of 65535 ticks, outside the RX control table's "
            r"0\.\.1023: a forged or garbled reply; torque switched off on all servos$"),
])
def test_an_impossible_reading_stops_the_arm(emulator, driver, value, message):
    """1023 ticks for 5 cycles (a joint at +150 deg, past where its own angle limit lets it go)
    and 65535 (16 bits from a 10-bit servo) were both logged as measurements."""
    emulator.inject(Fault("forge", 2, count=5, after=30, value=value))
    with pytest.raises(HardwareError, match=message):
        driver.play(*sweep())
    assert not any(torques(emulator))


def test_a_reading_that_jumps_faster_than_the_servo_turns_stops_the_arm(emulator, driver):
    """Joint 1 read 380 ticks (111 deg) away from the reading one cycle before, inside its soft
    limits: an RX-64 turns at most ~1300 ticks/s (x1.5 margin), so only a host stall of ~0.2 s
    between the two reads could make this possible."""
    emulator.inject(Fault("forge", 1, after=40, value=ct.TICK_CENTRE + 380))
    with pytest.raises(HardwareError, match=r"^servo 1 \(joint 1\) read a present position of 892 ticks, \d+ ticks "
                                            r"from its reading [\d.]+ ms before; an RX-64 turns at most \d+ ticks "
                                            r"in that time; torque switched off on all servos$"):
        driver.play(*sweep())
    assert not any(torques(emulator))


def test_a_move_at_full_speed_is_accepted(emulator, driver):
    """The jump bound does not trip on what a servo does: every joint at or near its no-load speed."""
    t = np.arange(61) / 100.0
    ramp = np.clip((t - 0.1) * 450.0, 0.0, 54.0)  # 450 deg/s: at or near each model's no-load speed
    log = driver.play(t, ramp[:, None] * np.array([1, -1, 1, -1, 1, -1]))
    step = np.abs(np.diff(log.measured_ticks, axis=0)) / np.diff(log.read_time_s, axis=0)
    speeds = [ct.MODELS[m].no_load_rpm * 6.0 / ct.DEG_PER_TICK for m in driver.models]  # ticks/s
    assert (step.max(axis=0) > 0.8 * np.array(speeds)).all()
    assert np.abs(log.measured_deg).max(axis=0).min() > 40


def test_the_bounds_at_their_edges():
    """A joint held just past its soft limit (compliance margin + jitter) and a jump of exactly
    what the model turns in the time between the reads are possible; one tick more is not."""
    from reuse.hardware.readings import ReadingCheck

    config = load_config()
    check = ReadingCheck(config.ids, config.models, config.joint_map, config.soft_limits_deg, 1)
    cw, ccw = config.joint_map.limit_ticks(config.soft_limits_deg)
    edge = int(ccw[3]) + ct.READ_SLACK_TICKS + 1
    assert check.problem(3, edge, 0.0, 0.001) is None
    assert "beyond the joint's soft limits" in check.problem(3, edge + 1, 0.01, 0.011)
    check.reset()
    assert check.problem(0, 512, 0.0, 0.001) is None
    speed = ct.READ_SPEED_MARGIN * ct.no_load_ticks_per_s(ct.MODELS[64])
    most = int(speed * 0.010 + ct.READ_SLACK_TICKS)  # 10 ms from the start of one read to the end of the next
    assert check.problem(0, 512 + most, 0.009, 0.010) is None
    beyond = 512 + most + int(speed * 0.011 + ct.READ_SLACK_TICKS) + 1  # 11 ms since the last read began
    assert "an RX-64 turns at most" in check.problem(0, beyond, 0.019, 0.020)


def test_a_forged_reading_faults_the_hybrid_interaction(emulator, tmp_path):
    """End to end: the forged 1023 no longer becomes a marker jump replayed through the table; the
    interaction is journalled as a fault with the one line, and the torque is off."""
    fast = dmp.DmpParams(real_time_per_tau_s=1.0)
    b = dmp.motor_bounds()
    x = np.random.default_rng(11).uniform(b[:, 0], b[:, 1])
    x[:-2] *= 0.3
    env = HybridEnvironment(resolve_task("cube45"), load_config(), port=emulator.port, journal_dir=tmp_path,
                            packet_timeout_ms=TIMEOUT_MS, dmp_params=fast)
    with env:
        emulator.inject(Fault("forge", 2, count=5, after=80, value=1023))
        with pytest.raises(HardwareError, match=r"^servo 2 \(joint 2\) read a present position of 1023 ticks"):
            env.execute(x)
        assert not any(torques(emulator))
    [record_file] = tmp_path.glob(f"{PREFIX}*.npz")
    with np.load(record_file) as z:
        record = json.loads(str(z["record"]))
    assert record["status"] == "fault" and record["error"].startswith("servo 2 (joint 2) read a present position")
