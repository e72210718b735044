"""config/hardware.yaml: the shipped file is valid and every bad value is named by its key."""

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from reuse.robot import description as robot
from reuse.robot.dmp import JOINT_RANGES_DEG
from reuse.hardware import control_table as ct
from reuse.errors import ConfigError
from reuse.hardware.config import DEFAULT_PATH, load_config, validate


@pytest.fixture(scope="module")
def raw():
    return yaml.safe_load(DEFAULT_PATH.read_text())


def test_shipped_config_is_the_paper_setup(raw):
    cfg = load_config()
    assert cfg.port == "/dev/ttyUSB0" and cfg.baud_rate == 1000000
    assert cfg.ids == [1, 2, 3, 4, 5, 6] and cfg.models == [64, 64, 64, 28, 28, 28]
    np.testing.assert_allclose(cfg.soft_limits_deg[:, 1], JOINT_RANGES_DEG + 3)  # ranges +/- 3 deg
    np.testing.assert_allclose(cfg.soft_limits_deg[:, 0], -JOINT_RANGES_DEG - 3)
    assert cfg.servos["torque_limit_pct"] == [50, 50, 50, 70, 50, 50]
    assert cfg.control["rate_hz"] == 100 and cfg.capture["source"] == "fk"
    assert validate(raw).raw == cfg.raw  # the file says nothing the defaults would not


def test_servo_ids_and_models_are_the_robot_description():
    """One robot description: the config, the driver's model check and the emulator's default
    arm all take IDs and models from reuse/robot/description.py, and its models have a control table."""
    from reuse.hardware.emulator import ServoBus

    cfg = load_config()
    assert cfg.ids == [j.servo_id for j in robot.JOINTS] and len(set(cfg.ids)) == robot.N_JOINTS
    assert [ct.MODELS[m].name for m in cfg.models] == [j.servo_model for j in robot.JOINTS]
    assert set(robot.LINK_WIDTH_MM) == set(ct.MODEL_NUMBERS)
    bus = ServoBus.arm()
    assert [(s.id, s.model.number) for s in bus.servos] == list(zip(cfg.ids, cfg.models))
    np.testing.assert_array_equal(JOINT_RANGES_DEG, [j.range_deg for j in robot.JOINTS])


def test_the_docs_state_the_robot_description_as_the_code_has_it():
    """docs/method.md and docs/hardware.md quote the ranges, signs and control-table addresses:
    checked against reuse/robot/description.py and the control table, so the prose cannot drift."""
    docs = Path(__file__).resolve().parent.parent / "docs"
    method, hardware = (docs / "method.md").read_text(), (docs / "hardware.md").read_text()
    ranges = ", ".join(f"{r:g}" for r in robot.JOINT_RANGES_DEG)
    signs = ", ".join(f"{s:+g}" for s in robot.JOINT_SIGNS)
    assert f"({ranges})° for joints 1-6" in method and f"joint ranges ({ranges}) deg" in hardware
    assert f"signs ({signs})" in method and f"signs {signs}" in hardware
    addresses = {"torque enable": ct.TORQUE_ENABLE, "goal position": ct.GOAL_POSITION,
                 "moving speed": ct.MOVING_SPEED, "torque limit": ct.TORQUE_LIMIT,
                 "present position": ct.PRESENT_POSITION, "speed": ct.PRESENT_SPEED, "load": ct.PRESENT_LOAD,
                 "voltage": ct.PRESENT_VOLTAGE, "temperature": ct.PRESENT_TEMPERATURE}
    row = next(line for line in method.splitlines() if line.startswith("| control table |"))
    assert row.split("|")[2].strip() == ", ".join(f"{name} {addr}" for name, addr in addresses.items())


def set_key(raw, dotted, value):
    out = copy.deepcopy(raw)
    node = out
    *parents, last = dotted.split(".")
    for p in parents:
        node = node[p]
    node[last] = value
    return out


@pytest.mark.parametrize("key, value, message", [
    ("servos.models", [64, 64, 64, 28, 28, 12], r"key 'servos.models' is no longer a hardware setting: the servo "
                                                r"models of each joint are the robot description's \(reuse/robot/description.py"),
    ("servos.ids", [1, 2, 3, 4, 5, 5], r"key 'servos.ids' is no longer a hardware setting: the servo IDs"),
    ("servos.zero_offsets_ticks", [0, 0, 0, "x", 0, 0], r"key 'servos.zero_offsets_ticks\[3\]' is 'x'"),
    ("servos.zero_offsets_ticks", [0, 0, 0, 0, 0, 300],
     r"key 'servos.soft_limits_deg\[5\]' .* map inside 0..1023 ticks with zero offset 300"),
    ("servos.directions", [1, 1, 0, 1, 1, 1], r"key 'servos.directions\[2\]' is 0, expected 1 or -1"),
    ("servos.soft_limits_deg", [[-113, 113]] * 5, r"key 'servos.soft_limits_deg' .* six \[low, high\] pairs"),
    ("servos.torque_limit_pct", [50, 50, 50, 170, 50, 50], r"key 'servos.torque_limit_pct\[3\]' is 170"),
    ("servos.status_return_level", 0, r"key 'servos.status_return_level' is 0, expected 1 .* or 2"),
    ("servos.return_delay_us", 3, r"key 'servos.return_delay_us' is 3, expected an even number"),
    ("bus.baud_rate", 1234, r"key 'bus.baud_rate' is 1234"),
    ("bus.protocol", 2.0, r"key 'bus.protocol' is 2.0, expected 1.0"),
    ("control.rate_hz", 0, r"key 'control.rate_hz' is 0, expected a number in \[1, 1000\]"),
    ("control.hold_between_interactions", "yes", r"key 'control.hold_between_interactions' is 'yes', expected true"),
    ("capture.source", "vicon", r"key 'capture.source' is 'vicon', expected one of fk, natnet, motive-csv"),
    ("capture.calibration", {"matrix": [[1, 0, 0, 0]] * 4}, r"key 'capture.calibration.matrix\[3\]'"),
    ("capture.natnet.rigid_body_id", None, r"key 'capture.natnet.rigid_body_id' .* exactly one of"),
    ("capture.natnet.command_port", 70000, r"key 'capture.natnet.command_port' is 70000"),
    ("capture.motive_csv.pattern", "take_{n}.csv", r"key 'capture.motive_csv.pattern' .* only \{index\}"),
    ("capture.motive_csv.time_offset_s", "later", r"key 'capture.motive_csv.time_offset_s' is 'later'"),
])
def test_bad_values_name_the_key(raw, key, value, message):
    with pytest.raises(ConfigError, match=message):
        validate(set_key(raw, key, value), "config/hardware.yaml")


def test_unknown_keys_are_errors_not_silent_defaults(raw):
    bad = set_key(raw, "servos.zero_offset_ticks", [0] * 6)  # typo of zero_offsets_ticks
    with pytest.raises(ConfigError, match=r"unknown key 'servos.zero_offset_ticks', expected one of"):
        validate(bad, "config/hardware.yaml")


def test_file_errors_name_the_file(tmp_path):
    path = tmp_path / "hw.yaml"
    path.write_text("bus: [unclosed\n")
    with pytest.raises(ConfigError, match=rf"{path}: not valid YAML"):
        load_config(path)
    with pytest.raises(ConfigError, match="cannot read the hardware config"):
        load_config(tmp_path / "missing.yaml")
    path.write_text("control: {rate_hz: fast}\n")
    with pytest.raises(ConfigError, match=rf"^{path}: key 'control.rate_hz' is 'fast'"):
        load_config(path)


def test_partial_file_takes_defaults_and_port_override(tmp_path):
    path = tmp_path / "hw.yaml"
    path.write_text("bus: {port: /dev/ttyACM0}\nservos: {zero_offsets_ticks: [3, -4, 0, 0, 0, 7]}\n")
    cfg = load_config(path)
    assert cfg.port == "/dev/ttyACM0" and cfg.models == [64, 64, 64, 28, 28, 28]
    assert cfg.joint_map.to_ticks(np.zeros(6)).tolist() == [515, 508, 512, 512, 512, 519]
    assert cfg.with_port("/dev/pts/9").port == "/dev/pts/9" and cfg.port == "/dev/ttyACM0"
    assert Path(cfg.source) == path
