"""The arm driver on dynamixel-sdk against the emulated bus: configuration, the 100 Hz loop,
tracking, soft limits, retries, error bits and torque off on every way out.

The SDK packet timeout is widened to 500 ms here (tests only), so a loaded machine cannot turn
a slow reply into a dropped one; most trajectories are short (0.5-2 s)."""

import dataclasses
import os
import signal
import termios
import threading

import numpy as np
import pytest

from reuse.robot import arm, dmp
from reuse.hardware import control_table as ct
from reuse.hardware.config import load_config, validate
from reuse.hardware.driver import ArmDriver, BusError, HardwareError, PortFailure, ServoError, speed_profile
from reuse.errors import ReuseError
from reuse.hardware.emulator import BusEmulator, Fault, ServoBus
from reuse.hardware.realtime import RealTimeSlots

TEST_TIMEOUT_MS = 500.0


@pytest.fixture
def emulator():
    with BusEmulator() as emu:
        yield emu


@pytest.fixture
def config():
    return load_config()


@pytest.fixture
def driver(emulator, config):
    with ArmDriver(config, port=emulator.port, packet_timeout_ms=TEST_TIMEOUT_MS) as d:
        yield d


def sweep(seconds=1.0, amplitude=20.0, rate=100.0):
    """A smooth out-and-back move of every joint (degrees)."""
    t = np.arange(int(seconds * rate) + 1) / rate
    shape = np.sin(np.pi * t / t[-1]) ** 2
    signs = np.array([1, -1, 1, -1, 1, -1])
    return t, amplitude * shape[:, None] * signs


def torques(emu):
    return [s["torque"] for s in emu.snapshot()]


def test_joint_map_round_trip_offsets_and_directions():
    jm = ct.JointMap(np.array([0, 10, -20, 0, 0, 0]), np.array([1, 1, 1, -1, 1, 1]))
    q = np.array([0.0, 0.0, 0.0, 30.0, -149.0, 149.0])
    ticks = jm.to_ticks(q)
    assert ticks.tolist() == [512, 522, 492, 512 - 102, 512 - 508, 512 + 508]
    assert np.abs(jm.to_deg(ticks) - q).max() <= ct.DEG_PER_TICK / 2


def test_speed_profile_follows_the_trajectory_with_a_floor():
    q = np.zeros((5, 6))
    q[2:, 0] = 6.0  # one 6 deg step between samples 1 and 2 at 100 Hz = 600 deg/s
    units = speed_profile(q, 100.0, 2.0, 20)
    assert units[1, 0] == units[2, 0] == min(int(np.ceil(2 * 600 / 6 / 0.111)), 1023)
    assert units[0, 0] == units[4, 0] == 20 and (units[:, 1:] == 20).all()


def test_slot_scheduler_sleeps_to_each_slot_and_skips_stale_ones():
    """The driver's scheduler on a fake clock: on time it sleeps to every slot; after a stall of
    3.5 periods it jumps to the slot of the current time; the last slot is always played."""
    now = [0.0]
    stall = {4: 0.035}  # the work of slot 4 takes 3.5 periods

    def sleep(s):
        now[0] += s

    slots = RealTimeSlots(10, 100.0, clock=lambda: now[0], sleep=sleep)
    played = []
    for k, start in slots:
        assert start >= slots.t0 + k * slots.period - 1e-12
        played.append(k)
        now[0] += stall.get(k, 0.001)
    assert played == [0, 1, 2, 3, 4, 7, 8, 9]
    assert (slots.played, slots.skipped, slots.overruns) == (8, 2, 1)


def test_open_checks_models_and_configures_every_servo(emulator, driver, config):
    assert driver.models == [64, 64, 64, 28, 28, 28]
    cw, ccw = config.joint_map.limit_ticks(config.soft_limits_deg)
    for j, s in enumerate(emulator.snapshot()):
        assert s["return_delay"] == 0
        assert s["limits"] == (cw[j], ccw[j])
        assert s["torque_limit"] == (716 if j == 3 else 512)  # 70 % joint 4, 50 % the others
        assert not s["torque"]
    servo = emulator.bus.servo(1)
    assert servo.table[ct.CW_COMPLIANCE_MARGIN] == 1 and servo.table[ct.CCW_COMPLIANCE_SLOPE] == 32


def test_wrong_model_is_named(config):
    bus = ServoBus.arm(models=(64, 64, 64, 64, 28, 28))
    with BusEmulator(bus) as emu:
        with pytest.raises(HardwareError, match=r"servo 4 \(joint 4\) reports model number 64, expected 28 "
                                                r"\(RX-28\) per the robot description \(reuse/robot/description.py\)$"):
            ArmDriver(config, port=emu.port, packet_timeout_ms=TEST_TIMEOUT_MS).open()


def test_missing_servo_is_named(config):
    bus = ServoBus.arm(ids=(1, 2, 3, 4, 5), models=(64, 64, 64, 28, 28))
    with BusEmulator(bus) as emu:
        with pytest.raises(BusError, match=r"no servo answers ID 6 \(joint 6\)"):
            ArmDriver(config, port=emu.port, packet_timeout_ms=50).open()


def test_unopenable_port_is_one_clear_error(config):
    with pytest.raises(HardwareError, match="cannot open serial port /nonexistent/tty"):
        ArmDriver(config, port="/nonexistent/tty").open()


def test_play_logs_every_cycle_and_holds_then_releases_torque(emulator, config):
    t, q = sweep(1.0)
    with ArmDriver(config, port=emulator.port, packet_timeout_ms=TEST_TIMEOUT_MS) as d:
        log = d.play(t, q)
        assert all(torques(emulator))  # hold_between_interactions: true
        assert emulator.bus.packets > 0
    assert not any(torques(emulator))  # torque off at the end
    played = len(log.time_s)
    assert played + log.skipped == len(t)
    assert log.time_s[-1] == pytest.approx(t[-1])  # the last sample is always played
    assert log.read_time_s.shape == log.measured_deg.shape == log.commanded_deg.shape == (played, 6)
    assert np.all(np.diff(log.cycle_start_s) > 0)
    assert np.all(log.read_time_s.min(axis=1) >= log.cycle_start_s)  # reads follow the sync write
    assert np.all(np.diff(log.read_time_s, axis=1) > 0)              # one servo after the other
    assert log.retries == 0
    np.testing.assert_array_equal(log.commanded_ticks, config.joint_map.to_ticks(log.commanded_deg))


def test_a_trajectory_on_another_grid_is_played_at_the_control_rate(emulator, driver):
    t = np.linspace(0.0, 0.6, 13)  # 20 Hz samples
    q = np.outer(t, np.ones(6)) * 10.0
    log = driver.play(t, q)
    assert len(log.time_s) + log.skipped == 61  # 0.6 s at 100 Hz
    np.testing.assert_allclose(log.commanded_deg, np.outer(log.time_s, np.ones(6)) * 10.0, atol=1e-9)
    with pytest.raises(ReuseError, match="expected increasing times"):
        driver.play(t[::-1], q)


def test_torque_off_after_each_trajectory_when_configured(emulator, config):
    raw = config.to_dict()
    raw["control"]["hold_between_interactions"] = False
    with ArmDriver(validate(raw), port=emulator.port, packet_timeout_ms=TEST_TIMEOUT_MS) as d:
        d.play(*sweep(0.3))
        assert not any(torques(emulator))


@pytest.mark.slow
def test_ten_second_dmp_trajectory_is_tracked_within_the_stated_tolerance(emulator, driver, rng):
    """The stated tracking tolerance on the emulator: RMS <= 1.5 deg and 95 % of cycles within
    3 deg of the command (lag of a first-order servo at up to ~90 deg/s); measured ~0.75 / 1.5."""
    b = dmp.motor_bounds()
    while True:
        x = rng.uniform(b[:, 0], b[:, 1])
        t, q = dmp.joint_trajectories(x)
        q, trunc = arm.truncate_self_collisions(q)
        if not trunc.truncated and np.abs(q).max() > 40:
            break
    log = driver.play(t, q)
    err = np.abs(log.tracking_error_deg())
    assert np.sqrt((err ** 2).mean()) <= 1.5
    assert np.percentile(err, 95) <= 3.0
    # The arm really moved along the trajectory, in real time.
    assert np.abs(log.measured_deg).max() > 35
    assert log.cycle_start_s[-1] == pytest.approx(t[-1], abs=0.2)


def test_commands_are_clamped_to_the_soft_limits(emulator, driver, config):
    t, q = sweep(2.0, amplitude=125.0)  # beyond every joint's soft limit
    log = driver.play(t, q)
    soft = config.soft_limits_deg
    assert log.clamped_samples > 0
    assert (log.commanded_deg >= soft[:, 0] - 1e-9).all() and (log.commanded_deg <= soft[:, 1] + 1e-9).all()
    assert all(s["error"] == 0 for s in emulator.snapshot())  # never an angle limit error


def test_self_colliding_trajectories_are_truncated_before_they_move(emulator, driver):
    from tests.conftest import folding_command

    t, q = dmp.joint_trajectories(folding_command(), dmp.DmpParams(real_time_per_tau_s=0.5))
    safe, trunc = arm.truncate_self_collisions(q, rate_hz=100.0)
    assert trunc.truncated
    log = driver.play(t, q)
    assert log.truncated
    np.testing.assert_allclose(log.commanded_deg, safe[np.rint(log.time_s * 100).astype(int)])
    assert not arm.self_collisions(log.measured_deg).any()


def test_one_dropped_or_corrupt_reply_is_retried_and_counted(emulator, driver):
    t, q = sweep(0.5)
    emulator.inject(Fault("drop", 3, after=10))
    emulator.inject(Fault("corrupt", 5, after=20))
    emulator.inject(Fault("garble", 2, after=30))
    emulator.inject(Fault("noise", 6, after=5))  # junk before the header: the SDK resyncs
    log = driver.play(t, q)
    assert log.retries == 3
    assert log.stats["timeouts"] == 1 and log.stats["corrupt"] == 1 and log.stats["servo_checksum"] == 1
    assert all(torques(emulator))  # the move went on


@pytest.mark.parametrize("kind, servo, message", [
    ("drop", 3, r"servo 3 \(joint 3\): no status packet \(timeout\) reading present position .* after 1 retry"),
    ("corrupt", 5, r"servo 5 \(joint 5\): corrupt status packet reading present position"),
    ("garble", 2, r"servo 2 \(joint 2\): servo saw a corrupt instruction \(checksum error bit\) reading "
                  r"present position .* after 1 retry; torque switched off on all servos$"),
])
def test_a_second_failure_stops_the_arm(emulator, driver, kind, servo, message):
    emulator.inject(Fault(kind, servo, count=2, after=15))
    with pytest.raises(BusError, match=message):
        driver.play(*sweep(0.5))
    assert not any(torques(emulator))


@pytest.mark.parametrize("kind, servo, bit", [
    ("overload", 4, "overload"), ("overheat", 1, "overheating"), ("voltage", 6, "input voltage"),
])
def test_servo_error_bits_stop_the_arm_naming_servo_and_bit(emulator, driver, kind, servo, bit):
    emulator.inject(Fault(kind, servo, after=20))
    with pytest.raises(ServoError, match=rf"servo {servo} \(joint {servo}\) reported {bit} error") as info:
        driver.play(*sweep(0.5))
    assert info.value.servo_id == servo and info.value.bits == [bit]
    assert not any(torques(emulator))


def test_angle_limit_error_bit_stops_the_arm(emulator, driver):
    """If a servo's own limits are narrower than the soft limits (someone changed its EEPROM),
    its angle limit error bit stops the arm."""
    servo = emulator.bus.servo(5)
    with emulator.lock:
        servo.table[ct.CCW_ANGLE_LIMIT:ct.CCW_ANGLE_LIMIT + 2] = (530).to_bytes(2, "little")
    with pytest.raises(ServoError, match=r"servo 5 \(joint 5\) reported angle limit error"):
        driver.play(*sweep(0.5, amplitude=20.0))
    assert not any(torques(emulator))


def test_following_error_stops_a_blocked_arm(emulator, config):
    slow = emulator.bus.servo(2)
    slow.model = dataclasses.replace(slow.model, no_load_rpm=1.0)  # barely moves: as if blocked
    raw = config.to_dict()
    raw["control"]["max_following_error_deg"] = 8.0
    with ArmDriver(validate(raw), port=emulator.port, packet_timeout_ms=TEST_TIMEOUT_MS) as d:
        with pytest.raises(HardwareError, match=r"servo 2 \(joint 2\) is .* deg from its command .* "
                                                r"control.max_following_error_deg = 8 for 0.2 s"):
            d.play(*sweep(1.0, amplitude=30.0))
        assert not any(torques(emulator))


def test_ctrl_c_during_play_switches_torque_off(emulator, driver, monkeypatch):
    calls = {"n": 0}
    real = driver.read_ticks

    def interrupted():
        calls["n"] += 1
        if calls["n"] == 40:
            raise KeyboardInterrupt
        return real()

    monkeypatch.setattr(driver, "read_ticks", interrupted)
    with pytest.raises(KeyboardInterrupt):
        driver.play(*sweep(1.0))
    assert not any(torques(emulator))


def test_a_failing_serial_port_is_one_line_and_torque_goes_off_where_the_bus_answers(emulator, driver,
                                                                                       monkeypatch):
    """A port that fails once (what pyserial does on a flaky adapter): the driver's one-line
    error, never termios' traceback, and the torque off on every servo, which still answer."""
    ser = driver.port.ser
    real, calls = ser.reset_input_buffer, {"n": 0}

    def flaky():
        calls["n"] += 1
        if calls["n"] == 60:
            raise termios.error(5, "Input/output error")
        return real()

    monkeypatch.setattr(ser, "reset_input_buffer", flaky)
    with pytest.raises(PortFailure) as info:
        driver.play(*sweep(1.0))
    message = str(info.value)
    assert message == (f"serial port {emulator.port} failed (Input/output error): the adapter was unplugged or "
                       f"the bus (or its emulator) is gone; torque switched off on all servos")
    assert not any(torques(emulator))


def test_a_vanished_bus_is_one_line_naming_the_servos_left_unconfirmed(config):
    """The bus disappears mid-trajectory (the emulator's pty closes, as an unplugged adapter
    does): one line, which says that no servo could be confirmed off; closing does not raise."""
    emu = BusEmulator().start()
    d = ArmDriver(config, port=emu.port, packet_timeout_ms=TEST_TIMEOUT_MS).open()
    try:
        threading.Timer(0.3, emu.stop).start()
        with pytest.raises(PortFailure, match=rf"^serial port {emu.port} failed \(.*\): the adapter was unplugged "
                                              r"or the bus \(or its emulator\) is gone; torque not confirmed off "
                                              r"on servos \[1, 2, 3, 4, 5, 6\] \(no answer\)") as info:
            d.play(*sweep(2.0))
        assert "\n" not in str(info.value)
    finally:
        d.close()
        emu.stop()
    assert not d.is_open


@pytest.mark.slow
def test_a_servo_that_falls_silent_is_named_and_the_others_go_limp(emulator, driver):
    """Servo 6 drops off the chain mid-move (a broken cable): the stop says that its torque
    could not be confirmed off, and every servo that still answers is off."""
    def unplug_servo_6():
        with emulator.lock:
            emulator.bus.servos = [s for s in emulator.bus.servos if s.id != 6]

    threading.Timer(0.3, unplug_servo_6).start()
    with pytest.raises(BusError, match=r"^servo 6 \(joint 6\): no status packet \(timeout\) reading present "
                                       r"position .* after 1 retry; torque not confirmed off on servos \[6\] "
                                       r"\(no answer\): they may still hold their pose, cut servo power$"):
        driver.play(*sweep(2.0))
    assert [s["id"] for s in emulator.snapshot()] == [1, 2, 3, 4, 5]
    assert not any(torques(emulator))


def test_torque_off_is_not_cut_short_by_a_signal(emulator, driver, monkeypatch):
    """A Ctrl-C that arrives while the torque is being switched off is delivered after it."""
    if signal.getsignal(signal.SIGINT) != driver.signals._handler:
        pytest.skip("the driver's stop handlers are not installed (pytest has its own SIGINT handler)")
    driver.play(*sweep(0.2))
    assert all(torques(emulator))
    real = driver.ph.write1ByteTxOnly

    def interrupted_write(port, servo_id, addr, value):
        os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C just as the torque-off broadcast goes out
        return real(port, servo_id, addr, value)

    monkeypatch.setattr(driver.ph, "write1ByteTxOnly", interrupted_write)
    with pytest.raises(KeyboardInterrupt):
        driver.torque_off()
    assert not any(torques(emulator))


def test_ramps_to_the_start_pose_when_the_arm_is_elsewhere(config):
    start = [512 + 100, 512, 512, 512, 512, 512]  # joint 1 about 29 deg off
    with BusEmulator(ServoBus.arm(positions=start)) as emu:
        with ArmDriver(config, port=emu.port, packet_timeout_ms=TEST_TIMEOUT_MS) as d:
            t = np.arange(11) / 100.0
            log = d.play(t, np.zeros((11, 6)))
            assert np.abs(log.measured_deg).max() < config.control["start_tolerance_deg"] + 1


def test_status_return_level_1_offsets_and_a_reversed_servo(config):
    """Writes go unanswered at level 1; ticks carry the zero offsets and a reversed joint."""
    raw = config.to_dict()
    raw["servos"].update(status_return_level=1, zero_offsets_ticks=[10, -20, 0, 0, 0, 5],
                         directions=[1, 1, -1, 1, 1, 1])
    cfg = validate(raw)
    zero = (512 + np.array([10, -20, 0, 0, 0, 5])).tolist()
    with BusEmulator(ServoBus.arm(positions=zero)) as emu:
        with ArmDriver(cfg, port=emu.port, packet_timeout_ms=TEST_TIMEOUT_MS) as d:
            assert [s.table[ct.STATUS_RETURN_LEVEL] for s in emu.bus.servos] == [1] * 6
            t = np.arange(31) / 100.0
            q = np.zeros((31, 6))
            q[:, 2] = np.linspace(0, 6, 31)  # joint 3 to +6 deg: reversed, so ticks go down
            log = d.play(t, q)
            assert log.stats["timeouts"] == 0
            assert np.abs(log.measured_deg[0]).max() <= ct.DEG_PER_TICK  # the zero pose reads 0 deg
            assert log.commanded_ticks[-1].tolist() == [522, 492, 512 - 20, 512, 512, 517]
            assert emu.bus.servo(3).word(ct.GOAL_POSITION) == 492
        assert not any(torques(emu))
