"""The stem arm, described once: the simulation, the driver and the emulator all read this.

As in a pypot robot configuration, each joint, base to tip, names its servo (model and bus ID),
its angle range and its place in the kinematic chain (docs/method.md sections 2, 3 and 7):

- DH row (d, theta offset, r, alpha) in mm and radians, composed after the fixed base row as
  TransZ(d) RotZ(theta) TransX(r) RotX(alpha);
- sign: the DH angle is sign * the joint command (commands turn the way the servos count);
- range_deg: DMP trajectories are clipped to +/- range; the driver's default soft limits are
  the ranges widened by a margin (reuse/hardware/config.py);
- servo model and ID on the Dynamixel bus. Each model's control table (addresses, units,
  factory values) is reuse/hardware/control_table.py, under the same model name.

Everything else (reuse.robot.arm's DH table and signs, reuse.robot.dmp's ranges, the hardware config's IDs
and models, the emulator's default arm) is derived from JOINTS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# Link lengths in mm (docs/method.md section 3).
A, B, C, D, E, F, G = 25.0, 56.0, 83.0, 80.0, 68.0, 67.0, 78.0
BASE_ROW = (A, 0.0, 0.0, 0.0)  # (d, theta, r, alpha) of the fixed row below joint 1


@dataclass(frozen=True)
class Joint:
    servo_id: int
    servo_model: str
    d: float
    theta_offset: float
    r: float
    alpha: float
    sign: float
    range_deg: float


JOINTS = (
    #     ID  model    d    theta offset   r    alpha         sign  range
    Joint(1, "RX-64", B, 0.0, 0.0, -math.pi / 2, 1.0, 110.0),
    Joint(2, "RX-64", 0.0, -math.pi / 2, C, 0.0, -1.0, 99.0),
    Joint(3, "RX-64", 0.0, math.pi / 2, 0.0, math.pi / 2, -1.0, 99.0),
    Joint(4, "RX-28", D, 0.0, E, math.pi / 2, 1.0, 120.0),
    Joint(5, "RX-28", 0.0, 0.0, F, 0.0, 1.0, 99.0),
    Joint(6, "RX-28", 0.0, 0.0, G, 0.0, 1.0, 99.0),
)
# Cross-section (mm) of the self-collision boxes of a link, by the model of the servo that moves
# it: of the order of the servo bodies, RX-64 ~40x41, RX-28 ~36x36 (docs/method.md section 3).
LINK_WIDTH_MM = {"RX-64": 40.0, "RX-28": 34.0}

# --- derived views --------------------------------------------------------------------------
N_JOINTS = len(JOINTS)
DH_ROWS = np.array([BASE_ROW] + [(j.d, j.theta_offset, j.r, j.alpha) for j in JOINTS])
JOINT_SIGNS = np.array([j.sign for j in JOINTS])
JOINT_RANGES_DEG = np.array([j.range_deg for j in JOINTS])
SERVO_IDS = tuple(j.servo_id for j in JOINTS)
SERVO_MODELS = tuple(j.servo_model for j in JOINTS)
