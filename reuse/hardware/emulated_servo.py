"""One emulated RX servo: its control table, instruction semantics and motion model.

Motion model (documented in docs/hardware.md): with torque on, the servo moves towards its goal
as a first-order system, time constant `time_constant_s * slope / 32`, speed capped by the moving
speed register (0 = the model's no-load speed), stopping inside the compliance margin. Time is
wall-clock time, so a trajectory played at 100 Hz sees realistic lag. Writes follow the
firmware: read-only and range checks (error bit 3), angle limits (bit 1, goal clamped), the lock
bit, and alarm shutdown (the torque goes off on a condition in the alarm shutdown mask).
"""

from __future__ import annotations

import math
import random

from . import control_table as ct
from ..errors import ReuseError


class Servo:
    """One RX servo: control table plus the first-order motion model."""

    def __init__(self, servo_id: int, model_number: int, position_ticks: float = ct.TICK_CENTRE,
                 noise_ticks: float = 0.0, seed: int = 0, temperature_c: int = 35):
        if model_number not in ct.MODELS:
            raise ReuseError(f"servo {servo_id}: model {model_number} is not emulated, expected one of "
                             f"{', '.join(map(str, ct.MODELS))}")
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
        return ct.no_load_ticks_per_s(self.model)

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
