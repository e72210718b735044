"""Dynamixel RX-64 / RX-28 control table (Protocol 1.0) and unit conversions.

Addresses and factory defaults are those of the ROBOTIS RX-64 and RX-28 manuals (the two
models share one table). Both the driver and the emulator import them from here, so the
emulator cannot drift from what the driver expects.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# --- addresses (EEPROM 0..23, RAM 24..49) -----------------------------------------------
MODEL_NUMBER = 0          # 2 bytes, read only
FIRMWARE_VERSION = 2
ID = 3
BAUD_RATE = 4             # baud = 2_000_000 / (value + 1); 1 = 1 Mbaud
RETURN_DELAY = 5          # 2 us per unit
CW_ANGLE_LIMIT = 6        # 2 bytes
CCW_ANGLE_LIMIT = 8       # 2 bytes
HIGHEST_TEMPERATURE = 11
LOWEST_VOLTAGE = 12       # 0.1 V per unit
HIGHEST_VOLTAGE = 13
MAX_TORQUE = 14           # 2 bytes, EEPROM copy of the torque limit at power-up
STATUS_RETURN_LEVEL = 16  # 0: ping only, 1: + READ, 2: every instruction
ALARM_LED = 17
ALARM_SHUTDOWN = 18
TORQUE_ENABLE = 24
LED = 25
CW_COMPLIANCE_MARGIN = 26
CCW_COMPLIANCE_MARGIN = 27
CW_COMPLIANCE_SLOPE = 28
CCW_COMPLIANCE_SLOPE = 29
GOAL_POSITION = 30        # 2 bytes
MOVING_SPEED = 32         # 2 bytes, 0.111 rpm per unit, 0 = no speed control
TORQUE_LIMIT = 34         # 2 bytes, 1023 = 100 %
PRESENT_POSITION = 36     # 2 bytes
PRESENT_SPEED = 38        # 2 bytes, bit 10 = CW direction
PRESENT_LOAD = 40         # 2 bytes, bit 10 = CW direction
PRESENT_VOLTAGE = 42
PRESENT_TEMPERATURE = 43
REGISTERED = 44
MOVING = 46
LOCK = 47
PUNCH = 48                # 2 bytes
TABLE_SIZE = 50

EEPROM_END = 24           # addresses below this persist across power cycles
TWO_BYTE = (MODEL_NUMBER, CW_ANGLE_LIMIT, CCW_ANGLE_LIMIT, MAX_TORQUE, GOAL_POSITION,
            MOVING_SPEED, TORQUE_LIMIT, PRESENT_POSITION, PRESENT_SPEED, PRESENT_LOAD, PUNCH)
READ_ONLY = frozenset([0, 1, 2, *range(36, 47)])  # present values, registered, moving
UNUSED = frozenset([10, 19, 20, 21, 22, 23, 45])

# --- status packet error bits -----------------------------------------------------------
ERROR_BITS = {
    0x01: "input voltage",
    0x02: "angle limit",
    0x04: "overheating",
    0x08: "range",
    0x10: "checksum",
    0x20: "overload",
    0x40: "instruction",
}
ERR_VOLTAGE, ERR_ANGLE, ERR_OVERHEAT, ERR_RANGE, ERR_CHECKSUM, ERR_OVERLOAD, ERR_INSTRUCTION = (
    0x01, 0x02, 0x04, 0x08, 0x10, 0x20, 0x40)


def error_names(error: int) -> list[str]:
    return [name for bit, name in ERROR_BITS.items() if error & bit]


# --- models -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Model:
    number: int
    name: str
    no_load_rpm: float       # at the nominal supply voltage below
    nominal_voltage_dv: int  # 0.1 V units (present voltage reads this)
    time_constant_s: float   # emulator only: first-order position response at slope 32


MODELS = {
    64: Model(64, "RX-64", 63.7, 180, 0.030),  # 0.157 s/60 deg at 18 V
    28: Model(28, "RX-28", 79.4, 160, 0.025),  # 0.126 s/60 deg at 18.5 V; run at 16 V
}
MODEL_NUMBERS = {m.name: m.number for m in MODELS.values()}  # reuse/robot/description.py names the models


def model_numbers(names) -> list[int]:
    """Model numbers (what a PING returns) of servo model names such as "RX-64"."""
    return [MODEL_NUMBERS[name] for name in names]

FACTORY_DEFAULTS = {  # per the manuals; RAM values are what a servo holds after power-up
    FIRMWARE_VERSION: 0x18, BAUD_RATE: 34, RETURN_DELAY: 250, HIGHEST_TEMPERATURE: 80,
    LOWEST_VOLTAGE: 60, HIGHEST_VOLTAGE: 240, STATUS_RETURN_LEVEL: 2, ALARM_LED: 0x24,
    ALARM_SHUTDOWN: 0x24, TORQUE_ENABLE: 0, LED: 0, CW_COMPLIANCE_MARGIN: 0,
    CCW_COMPLIANCE_MARGIN: 0, CW_COMPLIANCE_SLOPE: 32, CCW_COMPLIANCE_SLOPE: 32, LOCK: 0,
}
FACTORY_WORDS = {CW_ANGLE_LIMIT: 0, CCW_ANGLE_LIMIT: 1023, MAX_TORQUE: 1023, PUNCH: 32}

# --- units ------------------------------------------------------------------------------
TICKS_MAX = 1023
TICK_CENTRE = 512
DEG_PER_TICK = 300.0 / 1023.0
SPEED_RPM_PER_UNIT = 0.111
SPEED_MAX_UNITS = 1023
DIRECTION_BIT = 1 << 10


def ticks_per_second(speed_units: float) -> float:
    """Moving speed register value -> ticks/s."""
    return speed_units * SPEED_RPM_PER_UNIT * 6.0 / DEG_PER_TICK  # 1 rpm = 6 deg/s


def speed_units(deg_per_s):
    """Angular speed (deg/s, any shape) -> moving speed register units (float)."""
    return np.abs(deg_per_s) / 6.0 / SPEED_RPM_PER_UNIT


def no_load_ticks_per_s(model: Model) -> float:
    """The model's no-load speed (at its rated voltage) in ticks/s."""
    return model.no_load_rpm * 6.0 / DEG_PER_TICK


# --- what a present position reading can be -----------------------------------------------
# A reply with a valid checksum can still be impossible. Between two reads of one servo its
# position changes by at most its no-load speed times the time from the start of the first read
# to the end of the second, widened by READ_SPEED_MARGIN: the speed scales with the supply
# voltage, and at the 24 V the servos accept (HIGHEST_VOLTAGE's factory value) it is 1.3x the
# rated one (18 V RX-64, 18.5 V RX-28). READ_SLACK_TICKS covers potentiometer jitter and
# rounding, here and beyond the angle limits (plus the compliance margin, where a servo stops).
READ_SPEED_MARGIN = 1.5
READ_SLACK_TICKS = 4


def percent_to_torque(pct: float) -> int:
    return int(round(pct / 100.0 * TICKS_MAX))


@dataclass(frozen=True)
class JointMap:
    """How a joint command in degrees maps to servo ticks.

    ticks = 512 + zero_offset_ticks + direction * command_deg / DEG_PER_TICK (rounded), so a
    command of 0 deg is the calibrated zero pose and positive commands turn counter-clockwise
    (increasing ticks) unless the servo is mounted reversed (direction -1). The DH model then
    uses q = reuse.robot.description.JOINT_SIGNS * command; the servo map never touches those signs.
    """

    zero_offsets_ticks: np.ndarray  # (6,) int
    directions: np.ndarray          # (6,) +1 / -1

    def to_ticks(self, q_deg) -> np.ndarray:
        q = np.asarray(q_deg, dtype=float)
        raw = TICK_CENTRE + self.zero_offsets_ticks + self.directions * q / DEG_PER_TICK
        return np.rint(raw).astype(np.int64)

    def to_deg(self, ticks) -> np.ndarray:
        t = np.asarray(ticks, dtype=float)
        return (t - TICK_CENTRE - self.zero_offsets_ticks) * DEG_PER_TICK * self.directions

    def limit_ticks(self, soft_limits_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(CW limit, CCW limit) in ticks for soft limits (6, 2) = [lo, hi] in degrees."""
        a, b = self.to_ticks(soft_limits_deg[:, 0]), self.to_ticks(soft_limits_deg[:, 1])
        return np.minimum(a, b), np.maximum(a, b)
