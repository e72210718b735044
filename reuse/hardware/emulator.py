"""Byte-level emulation of the arm's servo bus: six RX servos on a pseudo-terminal.

`ServoBus` is the protocol: it parses Dynamixel Protocol 1.0 instruction packets byte by byte
(header sync, length, checksum), applies them to each servo's control table and builds the
status packets the firmware would send, honouring the status return level, the return delay
and the error bits. `BusEmulator` serves a `ServoBus` on a pty from a thread, so the real
dynamixel-sdk opens its slave end like a USB2Dynamixel (`/dev/pts/N`).

Each servo (control table, firmware semantics, first-order motion model in wall-clock time) is
reuse.hardware.emulated_servo.Servo; the default arm is the robot description's (reuse/robot/description.py).

Faults are armed per servo and fire after a given number of instruction packets addressed to
that servo: reply faults (drop, corrupt checksum, truncate, leading noise bytes; garble = the
instruction arrives corrupted, so the servo answers with its checksum error bit) affect the
next `count` packets to it, one each; condition faults (overload, overheat, voltage) set the condition, its
error bit and, per the alarm shutdown register, switch the torque off; a forged reading
(`forge`, with a value) replaces the present position in the next `count` replies that carry
it, with a valid checksum, as a servo with a broken potentiometer or a forged bus would.
"""

from __future__ import annotations

import os
import select
import threading
import time
import tty
from dataclasses import dataclass

from . import control_table as ct
from .emulated_servo import Servo
from ..robot import description as robot
from ..errors import ReuseError

HEADER = b"\xff\xff"
BROADCAST_ID = 0xFE
INST_PING, INST_READ, INST_WRITE, INST_REG_WRITE, INST_ACTION, INST_RESET = 1, 2, 3, 4, 5, 6
INST_SYNC_WRITE, INST_BULK_READ = 0x83, 0x92
STALE_PARTIAL_S = 0.010  # a half-received packet older than this is line noise: drop it

REPLY_FAULTS = ("drop", "corrupt", "truncate", "noise", "garble")
CONDITION_FAULTS = ("overload", "overheat", "voltage")
READING_FAULTS = ("forge",)
FAULT_KINDS = REPLY_FAULTS + CONDITION_FAULTS + READING_FAULTS
DEFAULT_IDS = robot.SERVO_IDS
DEFAULT_MODELS = tuple(ct.model_numbers(robot.SERVO_MODELS))


def checksum(body: bytes) -> int:
    """Protocol 1.0 checksum of ID..last parameter."""
    return (~sum(body)) & 0xFF


def status_packet(servo_id: int, error: int, params: bytes = b"") -> bytes:
    body = bytes([servo_id, len(params) + 2, error]) + params
    return HEADER + body + bytes([checksum(body)])


@dataclass
class Fault:
    """An injected fault: `kind` on servo `servo_id`, `count` times, after `after` packets;
    `value` is the present position (ticks, 0..65535) that a `forge` fault reports."""

    kind: str
    servo_id: int
    count: int = 1
    after: int = 0
    value: int | None = None

    def __post_init__(self):
        if self.kind not in FAULT_KINDS:
            raise ReuseError(f"fault kind {self.kind!r} unknown, expected one of {', '.join(FAULT_KINDS)}")
        if self.count < 1 or self.after < 0:
            raise ReuseError(f"fault {self.kind}:{self.servo_id}: count must be >= 1 and after >= 0")
        if (self.kind in READING_FAULTS) != (self.value is not None) or not 0 <= (self.value or 0) <= 0xFFFF:
            raise ReuseError(f"fault {self.kind}:{self.servo_id}: value is {self.value!r}, expected "
                             + ("ticks 0..65535 (forge:ID=TICKS)" if self.kind in READING_FAULTS else "none"))


def parse_fault(spec: str) -> Fault:
    """`KIND:ID[xCOUNT][@AFTER][=TICKS]`, e.g. `drop:3`, `corrupt:2x2@50`, `overload:4@300`,
    `forge:2x5@60=1023` (a value only for forge)."""
    try:
        kind, rest = spec.split(":", 1)
        value = None
        if "=" in rest:
            rest, v = rest.split("=", 1)
            value = int(v)
        after = 0
        if "@" in rest:
            rest, a = rest.split("@", 1)
            after = int(a)
        count = 1
        if "x" in rest:
            rest, c = rest.split("x", 1)
            count = int(c)
        return Fault(kind.strip(), int(rest), count, after, value)
    except ValueError:
        raise ReuseError(f"fault {spec!r} is malformed, expected KIND:ID[xCOUNT][@AFTER][=TICKS] "
                         f"such as drop:3, overload:4@300 or forge:2@60=1023") from None


class ServoBus:
    """The Protocol 1.0 bus: feed it the bytes the host sent, get back timed status packets."""

    def __init__(self, servos: list[Servo]):
        self.servos = servos
        self.faults: list[Fault] = []
        self._reply_faults: dict[int, list[str]] = {}
        self._forged: dict[int, list[int]] = {}  # present positions to report instead, per servo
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
        self._forged.clear()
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
            data = self._forge(ident, params[0], data)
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
            elif fault.kind == "forge":
                self._forged.setdefault(servo.id, []).extend([fault.value] * fault.count)
            servo._refresh_present(0.0)

    def _forge(self, servo_id: int, addr: int, data: bytes) -> bytes:
        """A pending forged reading replaces the present position in a READ that covers it."""
        pending = self._forged.get(servo_id)
        k = ct.PRESENT_POSITION - addr
        if not pending or k < 0 or k + 2 > len(data):
            return data
        value = pending.pop(0)
        return data[:k] + bytes([value & 0xFF, value >> 8]) + data[k + 2:]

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
