"""The arm on a Dynamixel Protocol 1.0 bus, driven through dynamixel-sdk.

`ArmDriver.open()` pings IDs 1-6, checks their model numbers and configures them (return delay,
compliance, torque limits, angle limits = soft limits). `play(time_s, q_deg)` runs a joint
trajectory at the control rate: per cycle one GroupSyncWrite of goal position + moving speed,
then one READ of the present position of each servo (RX firmware has no bulk read), logging
(time, commanded, measured) per servo.

Safety: commands are clamped to the soft limits and checked for self-collision before they
move; a timed-out or corrupt reply is retried once (and counted); a servo error bit, a second
failure, an impossible reading (reuse/hardware/readings.py), a following error beyond the
configured bound, a failing serial port, Ctrl-C, SIGTERM or SIGHUP switches the torque off on
every servo that still answers before the error propagates.
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np
from dynamixel_sdk import COMM_RX_CORRUPT, COMM_RX_TIMEOUT, COMM_SUCCESS, GroupSyncWrite, PacketHandler

from . import control_table as ct
from .bus import BusError, BusPort, HardwareError, PortFailure, ServoError, usb_latency_timer_ms
from .config import HardwareConfig
from .joint_log import JointLog, speed_profile
from .readings import ReadingCheck, ReadingError
from .realtime import RealTimeSlots, StopSignals, Terminated
from ..robot.arm import truncate_self_collisions
from ..errors import ReuseError

__all__ = ["ArmDriver", "BusError", "HardwareError", "JointLog", "PortFailure", "ReadingError", "ServoError",
           "Terminated", "speed_profile"]

BROADCAST_ID = 0xFE
PROTOCOL = 1.0
log = logging.getLogger(__name__)


class ArmDriver:
    """The six-servo arm. Use as a context manager: the torque is off when it exits."""

    def __init__(self, config: HardwareConfig, port: str | None = None,
                 packet_timeout_ms: float | None = None):
        self.config = config.with_port(port)
        self.port_name = self.config.port
        timeout = packet_timeout_ms if packet_timeout_ms is not None else self.config.packet_timeout_ms
        self.port = BusPort(self.port_name, timeout)
        self.ph = PacketHandler(PROTOCOL)
        self.ids = list(self.config.ids)
        self.jm = self.config.joint_map
        self.soft = self.config.soft_limits_deg
        self.rate_hz = float(self.config.control["rate_hz"])
        self.level = self.config.servos["status_return_level"]
        self.stats = {"retries": 0, "timeouts": 0, "corrupt": 0, "servo_checksum": 0}
        self.is_open = False
        self.torque_enabled = False
        self.models: list[int] = []
        self.readings = ReadingCheck(self.ids, self.config.models, self.jm, self.soft,
                                     self.config.servos["compliance_margin"])
        self.signals = StopSignals()
        self._sync = GroupSyncWrite(self.port, self.ph, ct.GOAL_POSITION, 4)

    # -- lifecycle ----------------------------------------------------------------------
    def open(self) -> "ArmDriver":
        try:
            self.port.openPort()
        except Exception as exc:  # serial.SerialException, OSError
            raise HardwareError(f"cannot open serial port {self.port_name} (bus.port in {self.config.source} "
                                f"or --port): {exc}") from None
        if not self.port.setBaudRate(self.config.baud_rate):
            self.port.closePort()
            raise HardwareError(f"{self.port_name}: baud rate {self.config.baud_rate} not supported")
        self.is_open = True
        self.readings.reset()
        self.signals.install()  # SIGTERM and SIGHUP stop the arm as Ctrl-C does
        latency = usb_latency_timer_ms(self.port_name)
        if latency is not None and latency > 2:
            log.warning("%s: USB latency timer is %d ms; every status packet then waits up to that long "
                        "and 100 Hz with six reads cannot hold. Set it to 1 ms (docs/hardware.md, wiring).",
                        self.port_name, latency)
        try:
            self._check_models()
            self.configure()
        except BaseException:
            self.close()
            raise
        return self

    def close(self) -> None:
        if not self.is_open:
            return
        try:
            self.torque_off()
            self.port.closePort()
        finally:
            self.is_open = False
            self.signals.restore()

    def __enter__(self):
        return self.open() if not self.is_open else self

    def __exit__(self, *exc):
        self.close()

    def _joint(self, servo_id: int) -> int:
        return self.ids.index(servo_id) + 1

    def _check_models(self) -> None:
        expected = self.config.models
        self.models = []
        for j, servo_id in enumerate(self.ids):
            model = None
            for attempt in range(2):
                number, result, error = self.ph.ping(self.port, servo_id)
                if result == COMM_SUCCESS:
                    model = number
                    break
                self._count(result, attempt)
            if model is None:
                raise BusError(f"no servo answers ID {servo_id} (joint {j + 1}) on {self.port_name} at "
                               f"{self.config.baud_rate} baud: check power, wiring and IDs "
                               f"(docs/hardware.md, first-time servo setup)")
            if model != expected[j]:
                name = ct.MODELS[expected[j]].name
                raise HardwareError(f"servo {servo_id} (joint {j + 1}) reports model number {model}, expected "
                                    f"{expected[j]} ({name}) per the robot description (reuse/robot/description.py)")
            self.models.append(model)

    def configure(self) -> None:
        """Return delay, status return level, angle limits, compliance, torque limits."""
        s = self.config.servos
        self.torque_off()
        cw, ccw = self.jm.limit_ticks(self.soft)
        for j, servo_id in enumerate(self.ids):
            # The level first, without waiting for a reply we may or may not get.
            self.ph.write1ByteTxOnly(self.port, servo_id, ct.STATUS_RETURN_LEVEL, self.level)
            time.sleep(0.002)
            self.port.clearPort()
            self._ensure(servo_id, ct.RETURN_DELAY, 1, s["return_delay_us"] // 2)  # EEPROM: write if changed
            self._ensure(servo_id, ct.CW_ANGLE_LIMIT, 2, int(cw[j]))
            self._ensure(servo_id, ct.CCW_ANGLE_LIMIT, 2, int(ccw[j]))
            m, sl = s["compliance_margin"], s["compliance_slope"]
            self._write(servo_id, ct.CW_COMPLIANCE_MARGIN, bytes([m, m, sl, sl]))
            torque = ct.percent_to_torque(s["torque_limit_pct"][j])
            self._write(servo_id, ct.TORQUE_LIMIT, bytes([torque & 0xFF, torque >> 8]))

    # -- transactions -------------------------------------------------------------------
    def _count(self, result: int, attempt: int, servo_checksum: bool = False) -> str:
        if servo_checksum:
            kind = "servo_checksum"
        elif result == COMM_RX_TIMEOUT:
            kind = "timeouts"
        else:
            kind = "corrupt"
        self.stats[kind] += 1
        if attempt == 0:
            self.stats["retries"] += 1
        return {"timeouts": "no status packet (timeout)", "corrupt": "corrupt status packet",
                "servo_checksum": "servo saw a corrupt instruction (checksum error bit)"}[kind]

    def _read(self, servo_id: int, addr: int, length: int, what: str) -> int:
        problem = ""
        for attempt in range(2):
            data, result, error = self.ph.readTxRx(self.port, servo_id, addr, length)
            if result == COMM_SUCCESS and not error & ct.ERR_CHECKSUM:
                if error:
                    self._fail(ServoError(servo_id, self._joint(servo_id), error, f"while reading {what}"))
                if len(data) == length:
                    return data[0] | (data[1] << 8) if length == 2 else data[0]
                result = COMM_RX_CORRUPT
            problem = self._count(result, attempt, result == COMM_SUCCESS)
        self._fail(BusError(f"servo {servo_id} (joint {self._joint(servo_id)}): {problem} reading {what} "
                            f"on {self.port_name}, after 1 retry"))

    def _write(self, servo_id: int, addr: int, data: bytes) -> None:
        if self.level < 2:
            self.ph.writeTxOnly(self.port, servo_id, addr, len(data), list(data))
            return
        problem = ""
        for attempt in range(2):
            result, error = self.ph.writeTxRx(self.port, servo_id, addr, len(data), list(data))
            if result == COMM_SUCCESS and not error & ct.ERR_CHECKSUM:
                if error:
                    self._fail(ServoError(servo_id, self._joint(servo_id), error, f"after a write to address {addr}"))
                return
            problem = self._count(result, attempt, result == COMM_SUCCESS)
        self._fail(BusError(f"servo {servo_id} (joint {self._joint(servo_id)}): {problem} writing address {addr} "
                            f"on {self.port_name}, after 1 retry"))

    def _ensure(self, servo_id: int, addr: int, length: int, value: int) -> None:
        """Write an EEPROM value only when it differs (EEPROM cells wear out)."""
        if self._read(servo_id, addr, length, f"address {addr}") != value:
            self._write(servo_id, addr, bytes([value & 0xFF, value >> 8][:length]))

    def _fail(self, error: HardwareError):
        """Torque off, then raise `error` saying where the torque is off."""
        error.args = (f"{error}; {_torque_report(self.torque_off())}",)
        raise error

    # -- torque -------------------------------------------------------------------------
    def torque_off(self) -> list[int]:
        """Broadcast torque off (no reply on a broadcast), then verify servo by servo; never
        raises, and no signal interrupts it. Returns the IDs not confirmed off (empty: all off)."""
        if not self.is_open:
            return []
        unconfirmed = list(self.ids)
        with self.signals.shielded():
            for _ in range(3):
                self.port.is_using = False  # an interrupted transaction may have left the flag set
                try:
                    self.ph.write1ByteTxOnly(self.port, BROADCAST_ID, ct.TORQUE_ENABLE, 0)
                    time.sleep(0.001)
                except PortFailure:
                    pass  # the broadcast did not go out; a servo that answers below is still switched off
                for servo_id in list(unconfirmed):
                    try:
                        value, result, _ = self.ph.read1ByteTxRx(self.port, servo_id, ct.TORQUE_ENABLE)
                        if result == COMM_SUCCESS and value:
                            self.ph.write1ByteTxOnly(self.port, servo_id, ct.TORQUE_ENABLE, 0)
                            time.sleep(0.001)
                            value, result, _ = self.ph.read1ByteTxRx(self.port, servo_id, ct.TORQUE_ENABLE)
                    except PortFailure:
                        self.port.is_using = False
                        continue
                    if result == COMM_SUCCESS and not value:
                        unconfirmed.remove(servo_id)
                if not unconfirmed:
                    break
            self.port.is_using = False
            self.torque_enabled = False
        return unconfirmed

    def torque_on(self) -> None:
        """Goal := present position first, so enabling torque never makes the arm jump."""
        ticks, _ = self.read_ticks()
        self._send(ticks, np.full(len(self.ids), self.config.control["min_speed_units"]))
        for servo_id in self.ids:
            self._write(servo_id, ct.TORQUE_ENABLE, b"\x01")
        self.torque_enabled = True

    # -- the control loop ---------------------------------------------------------------
    def read_ticks(self) -> tuple[np.ndarray, np.ndarray]:
        """Present position of every servo (ticks) and the perf_counter mid-time of each read;
        an impossible reading stops the arm."""
        ticks = np.empty(len(self.ids), dtype=np.int64)
        times = np.empty(len(self.ids))
        for j, servo_id in enumerate(self.ids):
            t0 = time.perf_counter()
            ticks[j] = self._read(servo_id, ct.PRESENT_POSITION, 2, "present position")
            t1 = time.perf_counter()
            times[j] = 0.5 * (t0 + t1)
            problem = self.readings.problem(j, int(ticks[j]), t0, t1)
            if problem:
                self._fail(ReadingError(problem))
        return ticks, times

    def read_deg(self) -> np.ndarray:
        return self.jm.to_deg(self.read_ticks()[0])

    def _send(self, goal_ticks: np.ndarray, speeds: np.ndarray) -> None:
        for j, servo_id in enumerate(self.ids):
            g, v = int(goal_ticks[j]), int(speeds[j])
            data = [g & 0xFF, g >> 8, v & 0xFF, v >> 8]
            if not self._sync.changeParam(servo_id, data):
                self._sync.addParam(servo_id, data)
        result = self._sync.txPacket()
        if result != COMM_SUCCESS:
            self._fail(BusError(f"{self.port_name}: sync write failed ({self.ph.getTxRxResult(result)})"))

    def clamp(self, q_deg: np.ndarray) -> tuple[np.ndarray, int]:
        q = np.clip(q_deg, self.soft[:, 0], self.soft[:, 1])
        return q, int(np.any(q != q_deg, axis=1).sum())

    def play(self, time_s: np.ndarray, q_deg: np.ndarray) -> JointLog:
        """Play (T, 6) joint commands (degrees) sampled at the control rate; returns the log.

        A trajectory sampled on another grid is first interpolated linearly onto the control
        rate. The commands are clamped to the soft limits, then checked for self-collision (what
        is played is what is checked); the arm first ramps slowly to the first sample if it is
        elsewhere.
        """
        q_deg = np.asarray(q_deg, dtype=float)
        time_s = np.asarray(time_s, dtype=float)
        if q_deg.ndim != 2 or q_deg.shape[1] != len(self.ids) or time_s.shape != q_deg.shape[:1] \
                or len(time_s) < 1 or not np.all(np.isfinite(q_deg)) or np.any(np.diff(time_s) <= 0):
            raise ReuseError(f"joint trajectory has shapes {time_s.shape} / {q_deg.shape}, expected increasing "
                             f"times (T,) and finite angles (T, {len(self.ids)})")
        grid = time_s[0] + np.arange(int(np.floor((time_s[-1] - time_s[0]) * self.rate_hz + 1e-9)) + 1) / self.rate_hz
        if grid.shape != time_s.shape or not np.allclose(grid, time_s, atol=1e-9):
            q_deg = np.stack([np.interp(grid, time_s, q_deg[:, j]) for j in range(q_deg.shape[1])], axis=1)
        q, clamped = self.clamp(q_deg)
        q, truncation = truncate_self_collisions(q, rate_hz=self.rate_hz)
        before = dict(self.stats)
        try:
            if not self.torque_enabled:
                self.torque_on()
            self.move_to(q[0])
            log = self._run(q)
        except PortFailure as exc:
            self._fail(PortFailure(str(exc)))
        except BaseException:  # HardwareError already switched it off; signals and bugs must too
            self.torque_off()
            raise
        log.clamped_samples = clamped
        log.truncated = truncation.truncated
        log.retries = self.stats["retries"] - before["retries"]  # approach and settle included
        log.stats = {k: self.stats[k] - before[k] for k in self.stats}
        if not self.config.control["hold_between_interactions"]:
            self.torque_off()
        return log

    def move_to(self, q_target: np.ndarray) -> None:
        """Ramp at approach_speed_deg_s to q_target, then settle, if further than the tolerance."""
        c = self.config.control
        q_now = self.read_deg()
        gap = np.abs(q_target - q_now).max()
        if gap > c["start_tolerance_deg"]:
            n = max(int(math.ceil(gap / c["approach_speed_deg_s"] * self.rate_hz)), 1)
            ramp = q_now + (q_target - q_now) * (np.arange(1, n + 1) / n)[:, None]
            self._run(ramp, check_following=False)
        settle = int(round(c["settle_s"] * self.rate_hz))
        if settle:
            self._run(np.repeat(q_target[None], settle, axis=0), check_following=False)

    def _run(self, q: np.ndarray, check_following: bool = True) -> JointLog:
        """Play q (n, 6) in real time, one RealTimeSlots slot per sample (late samples are
        skipped, the last one always played); only played samples are logged."""
        c = self.config.control
        n, m = q.shape
        ticks = self.jm.to_ticks(q)
        speeds = speed_profile(q, self.rate_hz, c["speed_factor"], c["min_speed_units"])
        period = 1.0 / self.rate_hz
        limit = c["max_following_error_deg"]
        window = c["following_error_window_s"]
        over_since = None  # time the following error first exceeded the limit, in this episode
        index, starts, work = np.empty(n, np.int64), np.empty(n), np.empty(n)
        read_t, meas = np.empty((n, m)), np.empty((n, m), dtype=np.int64)
        retries0, played = self.stats["retries"], 0
        slots = RealTimeSlots(n, self.rate_hz)
        for k, start in slots:
            self._send(ticks[k], speeds[k])
            meas[played], read_t[played] = self.read_ticks()
            work[played] = time.perf_counter() - start
            starts[played], index[played] = start - slots.t0, k
            if check_following:
                err = np.abs(self.jm.to_deg(meas[played]) - q[k])
                if err.max() <= limit:
                    over_since = None
                elif over_since is None:
                    over_since = start
                if over_since is not None and start - over_since >= window:
                    j = int(err.argmax())
                    self._fail(HardwareError(
                        f"servo {self.ids[j]} (joint {j + 1}) is {err[j]:.1f} deg from its command at "
                        f"t = {k * period:.2f} s, more than control.max_following_error_deg = {limit:g} for "
                        f"{window:g} s: blocked or overloaded arm"))
            played += 1
        t0 = slots.t0
        idx = index[:played]
        return JointLog(time_s=idx * period, cycle_start_s=starts[:played], cycle_work_s=work[:played],
                        read_time_s=read_t[:played] - t0, commanded_deg=q[idx],
                        measured_deg=self.jm.to_deg(meas[:played]), commanded_ticks=ticks[idx],
                        measured_ticks=meas[:played], speed_units=speeds[idx],
                        retries=self.stats["retries"] - retries0, overruns=slots.overruns,
                        skipped=slots.skipped, start_perf_s=t0, stats=dict(self.stats))


def _torque_report(unconfirmed: list[int]) -> str:
    if not unconfirmed:
        return "torque switched off on all servos"
    return (f"torque not confirmed off on servos {unconfirmed} (no answer): they may still hold their pose, "
            f"cut servo power")
