"""`config/hardware.yaml`: loaded into a frozen `HardwareConfig`, every key validated.

Errors name the file and the dotted key (`servos.zero_offsets_ticks[3]`) and say what was
expected. Unknown keys are errors too: a typo must not silently fall back to a default.
"""

from __future__ import annotations

import copy
import hashlib
import ipaddress
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from . import control_table as ct
from ..robot import description as robot
from ..errors import ConfigError
from ..files.safefile import read_text

# A link to config/hardware.yaml in the repo, the file itself in a wheel (as tasks.yaml).
DEFAULT_PATH = (Path(__file__).resolve().parents[1] / "_config" / "hardware.yaml").resolve()
SOFT_LIMIT_MARGIN_DEG = 3.0
CONFIG_MAX_BYTES = 2**20  # a hand-written YAML file; bounds what a wrong path can make us read
CAPTURE_SOURCES = ("fk", "natnet", "motive-csv")

DEFAULTS = {
    "bus": {"port": "/dev/ttyUSB0", "baud_rate": 1000000, "protocol": 1.0, "packet_timeout_ms": None},
    "servos": {  # IDs and models are the robot description's (reuse/robot/description.py)
        "zero_offsets_ticks": [0] * robot.N_JOINTS,
        "directions": [1] * robot.N_JOINTS,
        "soft_limits_deg": [[-r - SOFT_LIMIT_MARGIN_DEG, r + SOFT_LIMIT_MARGIN_DEG]
                            for r in robot.JOINT_RANGES_DEG.tolist()],
        "torque_limit_pct": [50, 50, 50, 70, 50, 50],
        "compliance_margin": 1,
        "compliance_slope": 32,
        "return_delay_us": 0,
        "status_return_level": 2,
    },
    "control": {
        "rate_hz": 100.0,
        "speed_factor": 2.0,
        "min_speed_units": 20,
        "approach_speed_deg_s": 30.0,
        "start_tolerance_deg": 2.0,
        "settle_s": 0.2,
        "max_following_error_deg": 25.0,
        "following_error_window_s": 0.2,
        "hold_between_interactions": True,
    },
    "capture": {
        "source": "fk",
        "scene_rate_hz": 100.0,
        "max_gap_s": 0.1,
        "calibration": {"matrix": np.eye(4).tolist()},
        "natnet": {
            "server": "127.0.0.1", "local": "127.0.0.1", "local_port": 0, "multicast": False,
            "multicast_address": "239.255.42.99", "command_port": 1510, "data_port": 1511,
            "source_ports": None, "rigid_body_id": 1, "marker_id": None, "connect_timeout_s": 5.0,
        },
        "motive_csv": {
            "directory": "data/hardware/motive", "pattern": "interaction_{index:05d}.csv",
            "marker": None, "wait_s": 120.0, "time_offset_s": "auto",
        },
    },
    "journal": {"directory": "data/hardware/journal"},
}


MOVED_TO_ROBOT = {"servos.ids": "IDs", "servos.models": "models"}


class _Checker:
    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, value, expected: str):
        raise ConfigError(f"{self.source}: key '{key}' is {value!r}, expected {expected}")

    def merge(self, data, defaults, prefix=""):
        """Defaults overlaid with `data`; unknown keys are errors."""
        if not isinstance(data, dict):
            self.fail(prefix or "<top level>", data, "a mapping")
        out = copy.deepcopy(defaults)
        for key, value in data.items():
            path = f"{prefix}.{key}" if prefix else str(key)
            if path in MOVED_TO_ROBOT:
                raise ConfigError(f"{self.source}: key '{path}' is no longer a hardware setting: the servo "
                                  f"{MOVED_TO_ROBOT[path]} of each joint are the robot description's "
                                  f"(reuse/robot/description.py, JOINTS)")
            if key not in defaults:
                raise ConfigError(f"{self.source}: unknown key '{path}', expected one of "
                                  f"{', '.join(sorted(defaults))}")
            if isinstance(defaults[key], dict) and key != "calibration":
                out[key] = self.merge(value if value is not None else {}, defaults[key], path)
            else:
                out[key] = value
        return out

    def number(self, key, value, lo=-math.inf, hi=math.inf, integer=False):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if ok and integer:
            ok = float(value).is_integer()
        if not ok or not math.isfinite(value) or not lo <= value <= hi:
            kind = "an integer" if integer else "a number"
            self.fail(key, value, f"{kind} in [{lo:g}, {hi:g}]")
        return int(value) if integer else float(value)

    def vector(self, key, value, n, **kw):
        if not isinstance(value, (list, tuple)) or len(value) != n:
            self.fail(key, value, f"a list of {n} values")
        return [self.number(f"{key}[{i}]", v, **kw) for i, v in enumerate(value)]

    def string(self, key, value, choices=None):
        if not isinstance(value, str) or not value or (choices and value not in choices):
            self.fail(key, value, f"one of {', '.join(choices)}" if choices else "a non-empty string")
        return value

    def boolean(self, key, value):
        if not isinstance(value, bool):
            self.fail(key, value, "true or false")
        return value


@dataclass(frozen=True)
class HardwareConfig:
    """Validated hardware settings; `raw` is the merged mapping (plain YAML types)."""

    source: str
    raw: dict

    # -- convenient typed views ---------------------------------------------------------
    @property
    def port(self) -> str:
        return self.raw["bus"]["port"]

    @property
    def baud_rate(self) -> int:
        return self.raw["bus"]["baud_rate"]

    @property
    def packet_timeout_ms(self) -> float | None:
        return self.raw["bus"]["packet_timeout_ms"]

    @property
    def ids(self) -> list[int]:
        """Bus ID of each joint's servo, base to tip (the robot description's)."""
        return list(robot.SERVO_IDS)

    @property
    def models(self) -> list[int]:
        """Model number of each joint's servo (the robot description's)."""
        return ct.model_numbers(robot.SERVO_MODELS)

    @property
    def joint_map(self) -> ct.JointMap:
        s = self.raw["servos"]
        return ct.JointMap(np.array(s["zero_offsets_ticks"], dtype=np.int64),
                           np.array(s["directions"], dtype=np.int64))

    @property
    def soft_limits_deg(self) -> np.ndarray:
        return np.array(self.raw["servos"]["soft_limits_deg"], dtype=float)

    @property
    def servos(self) -> dict:
        return self.raw["servos"]

    @property
    def control(self) -> dict:
        return self.raw["control"]

    @property
    def capture(self) -> dict:
        return self.raw["capture"]

    @property
    def calibration_matrix(self) -> np.ndarray:
        return np.array(self.raw["capture"]["calibration"]["matrix"], dtype=float)

    @property
    def journal_dir(self) -> str:
        return self.raw["journal"]["directory"]

    def with_port(self, port: str | None) -> "HardwareConfig":
        if port is None:
            return self
        raw = copy.deepcopy(self.raw)
        raw["bus"]["port"] = port
        return HardwareConfig(self.source, raw)

    def to_dict(self) -> dict:
        return copy.deepcopy(self.raw)

    def digest(self) -> str:
        return hashlib.sha256(json.dumps(self.raw, sort_keys=True).encode()).hexdigest()


def validate(data: dict | None, source: str = "hardware config") -> HardwareConfig:
    c = _Checker(source)
    raw = c.merge(data or {}, DEFAULTS)
    bus, servos, control, capture = raw["bus"], raw["servos"], raw["control"], raw["capture"]

    c.string("bus.port", bus["port"])
    if bus["baud_rate"] not in (9600, 57600, 115200, 1000000):
        c.fail("bus.baud_rate", bus["baud_rate"], "one of 9600, 57600, 115200, 1000000 (the arm runs at 1000000)")
    if bus["protocol"] != 1.0:
        c.fail("bus.protocol", bus["protocol"], "1.0 (RX servos speak Dynamixel Protocol 1.0 only)")
    if bus["packet_timeout_ms"] is not None:
        bus["packet_timeout_ms"] = c.number("bus.packet_timeout_ms", bus["packet_timeout_ms"], 1, 10000)

    n = robot.N_JOINTS
    servos["zero_offsets_ticks"] = c.vector("servos.zero_offsets_ticks", servos["zero_offsets_ticks"], n,
                                            lo=-511, hi=511, integer=True)
    servos["directions"] = c.vector("servos.directions", servos["directions"], n, lo=-1, hi=1, integer=True)
    for i, d in enumerate(servos["directions"]):
        if d == 0:
            c.fail(f"servos.directions[{i}]", d, "1 or -1")
    limits = servos["soft_limits_deg"]
    if not isinstance(limits, list) or len(limits) != n:
        c.fail("servos.soft_limits_deg", limits, "six [low, high] pairs in degrees")
    servos["soft_limits_deg"] = [c.vector(f"servos.soft_limits_deg[{i}]", v, 2, lo=-150, hi=150)
                                 for i, v in enumerate(limits)]
    for i, (lo, hi) in enumerate(servos["soft_limits_deg"]):
        if lo >= hi:
            c.fail(f"servos.soft_limits_deg[{i}]", [lo, hi], "low < high")
    servos["torque_limit_pct"] = c.vector("servos.torque_limit_pct", servos["torque_limit_pct"], n, lo=1, hi=100)
    servos["compliance_margin"] = c.number("servos.compliance_margin", servos["compliance_margin"], 0, 255, True)
    if servos["compliance_slope"] not in (2, 4, 8, 16, 32, 64, 128):
        c.fail("servos.compliance_slope", servos["compliance_slope"], "one of 2, 4, 8, 16, 32, 64, 128")
    servos["return_delay_us"] = c.number("servos.return_delay_us", servos["return_delay_us"], 0, 508, True)
    if servos["return_delay_us"] % 2:
        c.fail("servos.return_delay_us", servos["return_delay_us"], "an even number (2 us per unit)")
    if servos["status_return_level"] not in (1, 2):
        c.fail("servos.status_return_level", servos["status_return_level"],
               "1 (reply to reads only) or 2 (reply to everything); 0 would hide errors")

    jm = HardwareConfig(source, raw).joint_map
    lo_t, hi_t = jm.limit_ticks(np.array(servos["soft_limits_deg"]))
    for i in range(n):
        if lo_t[i] < 0 or hi_t[i] > ct.TICKS_MAX:
            c.fail(f"servos.soft_limits_deg[{i}]", servos["soft_limits_deg"][i],
                   f"limits that map inside 0..1023 ticks with zero offset {servos['zero_offsets_ticks'][i]} "
                   f"(they map to {int(lo_t[i])}..{int(hi_t[i])})")

    control["rate_hz"] = c.number("control.rate_hz", control["rate_hz"], 1, 1000)
    control["speed_factor"] = c.number("control.speed_factor", control["speed_factor"], 1, 10)
    control["min_speed_units"] = c.number("control.min_speed_units", control["min_speed_units"], 1, 1023, True)
    control["approach_speed_deg_s"] = c.number("control.approach_speed_deg_s", control["approach_speed_deg_s"],
                                               1, 200)
    control["start_tolerance_deg"] = c.number("control.start_tolerance_deg", control["start_tolerance_deg"], 0.3, 30)
    control["settle_s"] = c.number("control.settle_s", control["settle_s"], 0, 10)
    control["max_following_error_deg"] = c.number("control.max_following_error_deg",
                                                   control["max_following_error_deg"], 1, 300)
    control["following_error_window_s"] = c.number("control.following_error_window_s",
                                                    control["following_error_window_s"], 0, 5)
    c.boolean("control.hold_between_interactions", control["hold_between_interactions"])

    c.string("capture.source", capture["source"], CAPTURE_SOURCES)
    capture["scene_rate_hz"] = c.number("capture.scene_rate_hz", capture["scene_rate_hz"], 10, 2000)
    capture["max_gap_s"] = c.number("capture.max_gap_s", capture["max_gap_s"], 0, 5)
    cal = capture["calibration"]
    if not isinstance(cal, dict) or set(cal) != {"matrix"}:
        c.fail("capture.calibration", cal, "a mapping with one key 'matrix' (4x4, mocap mm -> base mm)")
    m = cal["matrix"]
    if not isinstance(m, list) or len(m) != 4:
        c.fail("capture.calibration.matrix", m, "4 rows of 4 numbers")
    cal["matrix"] = [c.vector(f"capture.calibration.matrix[{i}]", row, 4) for i, row in enumerate(m)]
    if cal["matrix"][3] != [0.0, 0.0, 0.0, 1.0]:
        c.fail("capture.calibration.matrix[3]", cal["matrix"][3], "[0, 0, 0, 1] (an affine transform)")
    if abs(np.linalg.det(np.array(cal["matrix"])[:3, :3])) < 1e-9:
        c.fail("capture.calibration.matrix", cal["matrix"], "an invertible rotation/scale block")

    nn = capture["natnet"]
    _natnet_addresses(c, nn)
    c.boolean("capture.natnet.multicast", nn["multicast"])
    for key in ("command_port", "data_port"):
        nn[key] = c.number(f"capture.natnet.{key}", nn[key], 1, 65535, True)
    nn["local_port"] = c.number("capture.natnet.local_port", nn["local_port"], 0, 65535, True)
    if nn["source_ports"] is not None:
        if not isinstance(nn["source_ports"], list) or not nn["source_ports"]:
            c.fail("capture.natnet.source_ports", nn["source_ports"], "null or a list of ports")
        nn["source_ports"] = [c.number(f"capture.natnet.source_ports[{i}]", v, 1, 65535, True)
                              for i, v in enumerate(nn["source_ports"])]
    if nn["rigid_body_id"] is not None:
        nn["rigid_body_id"] = c.number("capture.natnet.rigid_body_id", nn["rigid_body_id"], 0, 2**31, True)
    if nn["marker_id"] is not None:
        nn["marker_id"] = c.number("capture.natnet.marker_id", nn["marker_id"], 0, 2**31, True)
    if (nn["rigid_body_id"] is None) == (nn["marker_id"] is None):
        c.fail("capture.natnet.rigid_body_id", nn["rigid_body_id"],
               "exactly one of rigid_body_id and marker_id to be set (the other null)")
    nn["connect_timeout_s"] = c.number("capture.natnet.connect_timeout_s", nn["connect_timeout_s"], 0.1, 60)

    mc = capture["motive_csv"]
    c.string("capture.motive_csv.directory", mc["directory"])
    c.string("capture.motive_csv.pattern", mc["pattern"])
    try:
        mc["pattern"].format(index=0)
    except (KeyError, IndexError, ValueError):
        c.fail("capture.motive_csv.pattern", mc["pattern"], "a file name using only {index}, e.g. take_{index:05d}.csv")
    if mc["marker"] is not None:
        c.string("capture.motive_csv.marker", mc["marker"])
    mc["wait_s"] = c.number("capture.motive_csv.wait_s", mc["wait_s"], 0, 3600)
    if mc["time_offset_s"] != "auto":
        mc["time_offset_s"] = c.number("capture.motive_csv.time_offset_s", mc["time_offset_s"], -3600, 3600)

    c.string("journal.directory", raw["journal"]["directory"])
    return HardwareConfig(source, raw)


def _natnet_addresses(c: _Checker, nn: dict) -> None:
    """IPv4 addresses (NatNet is IPv4 only): a unicast server, a concrete local interface
    (0.0.0.0 would take packets from every interface) and a multicast group."""
    parsed = {}
    for key, what in (("server", "the IPv4 address of the Motive machine"),
                      ("local", "the IPv4 address of this machine's interface towards the server"),
                      ("multicast_address", "an IPv4 multicast group (224.0.0.0/4)")):
        try:
            parsed[key] = ipaddress.IPv4Address(nn[key]) if isinstance(nn[key], str) else None
        except ValueError:
            parsed[key] = None
        ip = parsed[key]
        if ip is None or ip.is_unspecified or ip.is_multicast != (key == "multicast_address"):
            c.fail(f"capture.natnet.{key}", nn[key], what)
    if parsed["local"].is_loopback and not parsed["server"].is_loopback:
        c.fail("capture.natnet.local", nn["local"], f"the address of this machine on the network of the server "
                                                    f"{nn['server']} (a loopback socket cannot reach it)")


def load_config(path: str | Path | None = None) -> HardwareConfig:
    path = Path(path) if path is not None else DEFAULT_PATH
    text = read_text(path, CONFIG_MAX_BYTES, "the hardware config", ConfigError)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    return validate(data, str(path))
