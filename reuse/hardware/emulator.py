"""Byte-level emulation of the arm's servo bus: six RX servos on a pseudo-terminal.

`ServoBus` is the protocol: it parses Dynamixel Protocol 1.0 instruction packets byte by byte
(header sync, length, checksum), applies them to each servo's control table and builds the
status packets the firmware would send, honouring the status return level, the return delay
and the error bits. `BusEmulator` serves a `ServoBus` on a pty from a thread, so the real
dynamixel-sdk opens its slave end like a USB2Dynamixel (`/dev/pts/N`).

Motion model (documented in docs/hardware.md): with torque on, each servo moves towards its
goal as a first-order system, time constant `time_constant_s * slope / 32`, speed capped by
the moving speed register (0 = the model's no-load speed), stopping inside the compliance
margin. Time is wall-clock time, so a trajectory played at 100 Hz sees realistic lag.

Faults are armed per servo and fire after a given number of instruction packets addressed to
that servo: reply faults (drop, corrupt checksum, truncate, leading noise bytes; garble = the
instruction arrives corrupted, so the servo answers with its checksum error bit) affect the
next `count` replies; condition faults (overload, overheat, voltage) set the condition, its
error bit and, per the alarm shutdown register, switch the torque off.
"""

from __future__ import annotations

import math
import os
import random
import select
import threading
import time
import tty
from dataclasses import dataclass

from . import control_table as ct
from ..errors import ReuseError

HEADER = b"\xff\xff"
BROADCAST_ID = 0xFE
INST_PING, INST_READ, INST_WRITE, INST_REG_WRITE, INST_ACTION, INST_RESET = 1, 2, 3, 4, 5, 6
INST_SYNC_WRITE, INST_BULK_READ = 0x83, 0x92
STALE_PARTIAL_S = 0.010  # a half-received packet older than this is line noise: drop it

REPLY_FAULTS = ("drop", "corrupt", "truncate", "noise", "garble")
CONDITION_FAULTS = ("overload", "overheat", "voltage")
FAULT_KINDS = REPLY_FAULTS + CONDITION_FAULTS
DEFAULT_IDS = (1, 2, 3, 4, 5, 6)
DEFAULT_MODELS = (64, 64, 64, 28, 28, 28)


def checksum(body: bytes) -> int:
    """Protocol 1.0 checksum of ID..last parameter."""
    return (~sum(body)) & 0xFF


def status_packet(servo_id: int, error: int, params: bytes = b"") -> bytes:
    body = bytes([servo_id, len(params) + 2, error]) + params
    return HEADER + body + bytes([checksum(body)])


@dataclass
class Fault:
    """An injected fault: `kind` on servo `servo_id`, `count` times, after `after` packets."""

    kind: str
    servo_id: int
    count: int = 1
    after: int = 0

    def __post_init__(self):
        if self.kind not in FAULT_KINDS:
            raise ReuseError(f"fault kind {self.kind!r} unknown, expected one of {', '.join(FAULT_KINDS)}")
        if self.count < 1 or self.after < 0:
            raise ReuseError(f"fault {self.kind}:{self.servo_id}: count must be >= 1 and after >= 0")


def parse_fault(spec: str) -> Fault:
    """`KIND:ID[xCOUNT][@AFTER]`, e.g. `drop:3`, `corrupt:2x2@50`, `overload:4@300`."""
    try:
        kind, rest = spec.split(":", 1)
        after = 0
        if "@" in rest:
            rest, a = rest.split("@", 1)
            after = int(a)
        count = 1
        if "x" in rest:
            rest, c = rest.split("x", 1)
            count = int(c)
        return Fault(kind.strip(), int(rest), count, after)
    except ValueError:
        raise ReuseError(f"fault {spec!r} is malformed, expected KIND:ID[xCOUNT][@AFTER] "
                         f"such as drop:3 or overload:4@300") from None


class Servo:
    """One RX servo: control table plus the first-order motion model."""

    def __init__(self, servo_id: int, model_number: int, position_ticks: float = ct.TICK_CENTRE,
                 noise_ticks: float = 0.0, seed: int = 0, temperature_c: int = 35):
        if model_number not in ct.MODELS:
            raise ReuseError(f"servo {servo_id}: model {model_number} is not emulated, expected 64 or 28")
        self.model = ct.MODELS[model_number]
        self.table = bytearray(ct.TABLE_SIZE)
        self.pos = float(position_ticks)
        self.noise_ticks = float(noise_ticks)
        self._rng = random.Random(seed * 1000 + servo_id)
        self.base_temperature = temperature_c
        self.t: float | None = None
        self.overload = self.overheat = self.undervoltage = self.angle_error = False
        self.registered: tuple[int, bytes] | None = None
        self.factory_reset(servo_id)

    # -- table access -------------------------------------------------------------------
    def word(self, addr: int) -> int:
        return self.table[addr] | (self.table[addr + 1] << 8)

    def _set_word(self, addr: int, value: int) -> None:
        self.table[addr], self.table[addr + 1] = value & 0xFF, (value >> 8) & 0xFF

    @property
    def id(self) -> int:
        return self.table[ct.ID]

    @property
    def torque_on(self) -> bool:
        return bool(self.table[ct.TORQUE_ENABLE])

    def factory_reset(self, servo_id: int = 1) -> None:
        self.table[:] = bytes(ct.TABLE_SIZE)
        self._set_word(ct.MODEL_NUMBER, self.model.number)
        for addr, value in ct.FACTORY_DEFAULTS.items():
            self.table[addr] = value
        for addr, value in ct.FACTORY_WORDS.items():
            self._set_word(addr, value)
        self.table[ct.ID] = servo_id
        self._set_word(ct.TORQUE_LIMIT, self.word(ct.MAX_TORQUE))
        self._set_word(ct.GOAL_POSITION, int(round(self.pos)))  # power-up: goal = present
        self.overload = self.angle_error = False
        self._refresh_present(0.0)

    # -- physics ------------------------------------------------------------------------
    def max_ticks_per_s(self) -> float:
        return ct.ticks_per_second(self.model.no_load_rpm / ct.SPEED_RPM_PER_UNIT)

    def advance(self, now: float) -> None:
        """Integrate the motion model up to `now` (exact for piecewise-constant goals)."""
        if self.t is None:
            self.t = now
        dt = now - self.t
        self.t = now
        if dt <= 0:
            return
        moved = 0.0
        if self.torque_on:
            e = self.word(ct.GOAL_POSITION) - self.pos
            ccw = e > 0
            margin = self.table[ct.CCW_COMPLIANCE_MARGIN if ccw else ct.CW_COMPLIANCE_MARGIN]
            slope = self.table[ct.CCW_COMPLIANCE_SLOPE if ccw else ct.CW_COMPLIANCE_SLOPE]
            if abs(e) > margin:
                tau = self.model.time_constant_s * max(slope, 1) / 32.0
                speed = self.word(ct.MOVING_SPEED)
                cap = self.max_ticks_per_s()
                if speed:
                    cap = min(cap, ct.ticks_per_second(speed))
                moved = math.copysign(_first_order(abs(e) - margin, tau, cap, dt), e)
                self.pos += moved
        self._refresh_present(moved / dt)

    def _refresh_present(self, ticks_per_s: float) -> None:
        noise = self._rng.uniform(-self.noise_ticks, self.noise_ticks) if self.noise_ticks else 0.0
        self._set_word(ct.PRESENT_POSITION, min(max(int(round(self.pos + noise)), 0), ct.TICKS_MAX))
        units = min(int(round(abs(ticks_per_s) / ct.ticks_per_second(1.0))), ct.SPEED_MAX_UNITS)
        self._set_word(ct.PRESENT_SPEED, units | (ct.DIRECTION_BIT if ticks_per_s < 0 else 0))
        e = self.word(ct.GOAL_POSITION) - self.pos if self.torque_on else 0.0
        load = 1023 if self.overload else min(int(abs(e) * 40), self.word(ct.TORQUE_LIMIT))
        self._set_word(ct.PRESENT_LOAD, load | (ct.DIRECTION_BIT if e < 0 else 0))
        low = self.table[ct.LOWEST_VOLTAGE]
        self.table[ct.PRESENT_VOLTAGE] = max(low - 10, 0) if self.undervoltage else self.model.nominal_voltage_dv
        hot = self.table[ct.HIGHEST_TEMPERATURE] + 5
        self.table[ct.PRESENT_TEMPERATURE] = hot if self.overheat else self.base_temperature
        self.table[ct.MOVING] = int(self.torque_on and abs(e) > max(self.table[ct.CW_COMPLIANCE_MARGIN], 1))
        self.table[ct.REGISTERED] = int(self.registered is not None)
        self._alarm()

    def condition_bits(self) -> int:
        bits = 0
        v = self.table[ct.PRESENT_VOLTAGE]
        if not self.table[ct.LOWEST_VOLTAGE] <= v <= self.table[ct.HIGHEST_VOLTAGE]:
            bits |= ct.ERR_VOLTAGE
        if self.angle_error:
            bits |= ct.ERR_ANGLE
        if self.table[ct.PRESENT_TEMPERATURE] > self.table[ct.HIGHEST_TEMPERATURE]:
            bits |= ct.ERR_OVERHEAT
        if self.overload:
            bits |= ct.ERR_OVERLOAD
        return bits

    def _alarm(self) -> None:
        if self.condition_bits() & self.table[ct.ALARM_SHUTDOWN]:
            self.table[ct.TORQUE_ENABLE] = 0

    # -- instructions -------------------------------------------------------------------
    def read(self, addr: int, length: int) -> tuple[int, bytes]:
        if length < 1 or addr + length > ct.TABLE_SIZE:
            return ct.ERR_RANGE, b""
        return 0, bytes(self.table[addr:addr + length])

    def write(self, addr: int, data: bytes) -> int:
        """Apply a WRITE_DATA; returns the instruction's own error bits."""
        end = addr + len(data)
        if not data or end > ct.TABLE_SIZE:
            return ct.ERR_RANGE
        span = range(addr, end)
        if any(a in ct.READ_ONLY or a in ct.UNUSED for a in span):
            return ct.ERR_RANGE
        if self.table[ct.LOCK] and any(not ct.TORQUE_ENABLE <= a <= 35 for a in span):
            return ct.ERR_RANGE
        new = bytearray(self.table)
        new[addr:end] = data
        error = _range_check(new, span)
        if error:
            return error
        if ct.GOAL_POSITION in span or ct.GOAL_POSITION + 1 in span:
            goal = new[ct.GOAL_POSITION] | (new[ct.GOAL_POSITION + 1] << 8)
            lo = new[ct.CW_ANGLE_LIMIT] | (new[ct.CW_ANGLE_LIMIT + 1] << 8)
            hi = new[ct.CCW_ANGLE_LIMIT] | (new[ct.CCW_ANGLE_LIMIT + 1] << 8)
            self.angle_error = not lo <= goal <= hi
            goal = min(max(goal, lo), hi)
            new[ct.GOAL_POSITION], new[ct.GOAL_POSITION + 1] = goal & 0xFF, goal >> 8
        if ct.TORQUE_ENABLE in span and new[ct.TORQUE_ENABLE] and not self.torque_on:
            self.overload = False  # re-enabling torque clears a latched overload
        self.table[:] = new
        self._alarm()
        return 0


def _range_check(new: bytearray, span: range) -> int:
    def w(a):
        return new[a] | (new[a + 1] << 8)
    for addr in (ct.CW_ANGLE_LIMIT, ct.CCW_ANGLE_LIMIT, ct.MAX_TORQUE, ct.GOAL_POSITION,
                 ct.MOVING_SPEED, ct.TORQUE_LIMIT, ct.PUNCH):
        if (addr in span or addr + 1 in span) and w(addr) > ct.TICKS_MAX:
            return ct.ERR_RANGE
    limits = {ct.ID: 253, ct.STATUS_RETURN_LEVEL: 2, ct.TORQUE_ENABLE: 1, ct.LED: 1, ct.LOCK: 1,
              ct.HIGHEST_TEMPERATURE: 150}
    for addr, hi in limits.items():
        if addr in span and new[addr] > hi:
            return ct.ERR_RANGE
    for addr in (ct.LOWEST_VOLTAGE, ct.HIGHEST_VOLTAGE):
        if addr in span and not 50 <= new[addr] <= 250:
            return ct.ERR_RANGE
    return 0


def _first_order(distance: float, tau: float, cap: float, dt: float) -> float:
    """Distance covered in dt by x' = -x/tau with |x'| <= cap, starting `distance` away."""
    knee = cap * tau  # beyond this distance the speed cap binds
    if distance > knee:
        t1 = (distance - knee) / cap
        if dt <= t1:
            return cap * dt
        return distance - knee * math.exp(-(dt - t1) / tau)
    return distance * (1.0 - math.exp(-dt / tau))


class ServoBus:
    """The Protocol 1.0 bus: feed it the bytes the host sent, get back timed status packets."""

    def __init__(self, servos: list[Servo]):
        self.servos = servos
        self.faults: list[Fault] = []
        self._reply_faults: dict[int, list[str]] = {}
        self._buf = bytearray()
        self._last_rx = 0.0
        self.packets = 0
        self.bad_checksums = 0

    @classmethod
    def arm(cls, ids=DEFAULT_IDS, models=DEFAULT_MODELS, positions=None, noise_ticks=0.0, seed=0):
        positions = [ct.TICK_CENTRE] * len(ids) if positions is None else positions
        return cls([Servo(i, m, p, noise_ticks, seed) for i, m, p in zip(ids, models, positions)])

    def servo(self, servo_id: int) -> Servo | None:
        for s in self.servos:
            if s.id == servo_id:
                return s
        return None

    def inject(self, fault: Fault) -> None:
        self.faults.append(fault)

    def clear_faults(self) -> None:
        self.faults.clear()
        self._reply_faults.clear()
        for s in self.servos:
            s.overheat = s.undervoltage = s.overload = False

    # -- byte stream --------------------------------------------------------------------
    def feed(self, data: bytes, now: float) -> list[tuple[float, bytes]]:
        """Consume received bytes; return (delay_s, status packet) pairs to send in order."""
        if self._buf and now - self._last_rx > STALE_PARTIAL_S:
            self._buf.clear()
        self._last_rx = now
        self._buf += data
        out = []
        buf = self._buf
        while True:
            i = buf.find(HEADER)
            if i < 0:
                del buf[:len(buf) - 1 if buf[-1:] == b"\xff" else len(buf)]
                break
            del buf[:i]
            while len(buf) >= 3 and buf[2] == 0xFF:  # 0xFF is not an ID: a longer preamble
                del buf[0]
            if len(buf) < 4:
                break
            length = buf[3]
            if length < 2:
                del buf[:2]
                continue
            if len(buf) < length + 4:
                break
            packet = bytes(buf[:length + 4])
            del buf[:length + 4]
            out.extend(self._handle(packet, now))
        return out

    def _handle(self, packet: bytes, now: float) -> list[tuple[float, bytes]]:
        self.packets += 1
        for s in self.servos:
            s.advance(now)
        ident, inst, params = packet[2], packet[4], packet[5:-1]
        ok = checksum(packet[2:-1]) == packet[-1]
        if not ok:
            self.bad_checksums += 1
        if ident == BROADCAST_ID:
            if ok:
                self._broadcast(inst, params)
            return []
        servo = self.servo(ident)
        if servo is None:
            return []
        self._fire_faults(servo)
        pending = self._reply_faults.get(ident)
        garbled = bool(ok and pending and pending[0] == "garble")
        if garbled:  # this instruction arrives corrupted; its checksum-error reply is sent intact
            pending.pop(0)
            ok = False
        data, error = b"", 0
        if not ok:
            error = ct.ERR_CHECKSUM
        elif inst == INST_PING:
            pass
        elif inst == INST_READ and len(params) == 2:
            error, data = servo.read(params[0], params[1])
        elif inst == INST_WRITE and len(params) >= 2:
            error = servo.write(params[0], params[1:])
        elif inst == INST_REG_WRITE and len(params) >= 2:
            servo.registered = (params[0], bytes(params[1:]))
            servo.table[ct.REGISTERED] = 1
        elif inst == INST_ACTION and servo.registered is not None:
            error = servo.write(*servo.registered)
            servo.registered = None
        elif inst == INST_RESET:
            servo.factory_reset(1)
        else:  # unknown, malformed, ACTION without REG_WRITE, or BULK_READ (not in RX firmware)
            error = ct.ERR_INSTRUCTION
        servo.advance(now)
        level = servo.table[ct.STATUS_RETURN_LEVEL]
        if not (inst == INST_PING or level == 2 or (level == 1 and inst == INST_READ)):
            return []
        reply = status_packet(servo.id, error | servo.condition_bits(), data)
        if not garbled:
            reply = self._apply_reply_fault(ident, reply)
        if reply is None:
            return []
        return [(servo.table[ct.RETURN_DELAY] * 2e-6, reply)]

    def _broadcast(self, inst: int, params: bytes) -> None:
        if inst == INST_SYNC_WRITE and len(params) >= 2:
            start, n = params[0], params[1]
            blocks = params[2:]
            if n == 0 or len(blocks) % (n + 1):
                return
            for k in range(0, len(blocks), n + 1):
                servo = self.servo(blocks[k])
                if servo is not None:
                    servo.write(start, blocks[k + 1:k + 1 + n])
        elif inst == INST_WRITE and len(params) >= 2:
            for s in self.servos:
                s.write(params[0], params[1:])
        elif inst == INST_ACTION:
            for s in self.servos:
                if s.registered is not None:
                    s.write(*s.registered)
                    s.registered = None

    # -- faults -------------------------------------------------------------------------
    def _fire_faults(self, servo: Servo) -> None:
        for fault in list(self.faults):
            if fault.servo_id != servo.id:
                continue
            if fault.after > 0:
                fault.after -= 1
                continue
            self.faults.remove(fault)
            if fault.kind in REPLY_FAULTS:
                self._reply_faults.setdefault(servo.id, []).extend([fault.kind] * fault.count)
            elif fault.kind == "overload":
                servo.overload = True
            elif fault.kind == "overheat":
                servo.overheat = True
            elif fault.kind == "voltage":
                servo.undervoltage = True
            servo._refresh_present(0.0)

    def _apply_reply_fault(self, servo_id: int, reply: bytes) -> bytes | None:
        pending = self._reply_faults.get(servo_id)
        if not pending or pending[0] == "garble":  # a garble is for the next instruction
            return reply
        kind = pending.pop(0)
        if kind == "drop":
            return None
        if kind == "corrupt":
            return reply[:-1] + bytes([reply[-1] ^ 0x5A])
        if kind == "truncate":
            return reply[:-2]
        assert kind == "noise", kind
        return b"\x00\x55\xaa" + reply  # junk bytes before the header


class BusEmulator:
    """A `ServoBus` served on a pseudo-terminal by a background thread.

    `port` is the slave device path to hand to the driver (or `--port`). The emulator keeps
    its own slave descriptor open, so clients may open and close the port repeatedly.
    """

    def __init__(self, bus: ServoBus | None = None, link: str | None = None, clock=time.monotonic):
        self.bus = bus if bus is not None else ServoBus.arm()
        self.link = link
        self.clock = clock
        self.lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._master = self._slave = None
        self.port: str | None = None

    def start(self) -> "BusEmulator":
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.port = os.ttyname(self._slave)
        if self.link:
            if os.path.lexists(self.link):
                os.unlink(self.link)
            os.symlink(self.port, self.link)
        self._wake_r, self._wake_w = os.pipe()
        self._stop.clear()
        self._thread = threading.Thread(target=self._serve, name="servo-bus-emulator", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        if self._thread is None:
            return
        self._stop.set()
        os.write(self._wake_w, b"x")
        # Join for real before closing: a thread still in select() on a closed descriptor
        # number could otherwise read from whatever reuses that number (another pty).
        self._thread.join()
        self._thread = None
        for fd in (self._master, self._slave, self._wake_r, self._wake_w):
            os.close(fd)
        if self.link and os.path.islink(self.link):
            os.unlink(self.link)

    def __enter__(self):
        return self.start() if self._thread is None else self

    def __exit__(self, *exc):
        self.stop()

    def wait(self) -> None:
        """Block until stopped (Ctrl-C in the caller stops it)."""
        while self._thread is not None and self._thread.is_alive():
            self._thread.join(0.2)

    # -- thread-safe helpers for tests and demos ----------------------------------------
    def inject(self, fault: Fault) -> None:
        with self.lock:
            self.bus.inject(fault)

    def snapshot(self) -> list[dict]:
        with self.lock:
            now = self.clock()
            out = []
            for s in self.bus.servos:
                s.advance(now)
                out.append({"id": s.id, "torque": s.torque_on, "goal": s.word(ct.GOAL_POSITION),
                            "position": s.pos, "torque_limit": s.word(ct.TORQUE_LIMIT),
                            "return_delay": s.table[ct.RETURN_DELAY],
                            "limits": (s.word(ct.CW_ANGLE_LIMIT), s.word(ct.CCW_ANGLE_LIMIT)),
                            "error": s.condition_bits()})
            return out

    def _serve(self) -> None:
        master = self._master
        while not self._stop.is_set():
            ready, _, _ = select.select([master, self._wake_r], [], [], 0.05)
            if master not in ready or self._stop.is_set():
                continue
            try:
                data = os.read(master, 4096)
            except (BlockingIOError, InterruptedError):
                continue
            except OSError:  # pragma: no cover - the pty went away
                break
            with self.lock:
                replies = self.bus.feed(data, self.clock())
            for delay, packet in replies:
                if delay > 0:
                    time.sleep(delay)
                try:
                    os.write(master, packet)
                except BlockingIOError:  # nobody reading and the buffer is full: the bus drops it
                    pass
