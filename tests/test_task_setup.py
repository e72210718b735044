"""Impossible setups are refused when a task is loaded or resolved: an object the marker touches
at rest (every command salient), one out of the arm's reach (none salient), one larger than its
arena; one line naming the task, its source and what is expected."""

import json

import numpy as np
import pytest

from reuse.robot import arm, description as robot
from reuse.cli import main
from reuse.sim.environment import SimEnvironment
from reuse.errors import ConfigError
from reuse.sim.task import Task, load_tasks, resolve_task
from reuse.workflow import config as wfconfig
from tests.workflow_support import REPO

CUBE = {"name": "odd", "shape": "cube", "size_mm": 25.0, "position_mm": [245.0, 0.0]}
REST = arm.forward_kinematics(np.zeros(robot.N_JOINTS))  # the marker where every path starts

IMPOSSIBLE = [
    # the cube's volume holds the marker's rest position (213, 0, 244)
    ({"size_mm": 100.0, "position_mm": [213.0, 0.0], "table_z_mm": 200.0}, "touches the marker at rest"),
    # a ball clear of the rest point but within the marker's radius of it
    ({"shape": "ball", "position_mm": [213.0, 0.0], "table_z_mm": 216.0}, "touches the marker at rest"),
    ({"position_mm": [380.0, 130.0]}, "out of the arm's reach"),
    ({"table_z_mm": -900.0}, "out of the arm's reach"),
    ({"size_mm": 200.0, "arena_mm": 150.0}, "'size_mm' is 200, expected at most 'arena_mm' (150)"),
]


@pytest.mark.parametrize("change, message", IMPOSSIBLE, ids=[m for _, m in IMPOSSIBLE])
def test_impossible_setups_are_refused_in_one_line(change, message):
    with pytest.raises(ConfigError) as exc:
        Task.from_dict({**CUBE, **change}, source="tasks.yaml")
    text = str(exc.value)
    assert text.startswith("tasks.yaml: task 'odd': ") and message in text and "\n" not in text, text
    assert "expected" in text


def test_the_configured_tasks_are_possible():
    assert set(load_tasks()) == {"cube", "ball", "cube2", "cube45", "ball45"}


def test_a_tasks_file_and_the_command_line_refuse_it(tmp_path, capsys):
    path = tmp_path / "tasks.yaml"
    path.write_text("tasks:\n  inside: {shape: cube, size_mm: 100, position_mm: [213, 0], table_z_mm: 200}\n")
    with pytest.raises(ConfigError, match=r"tasks\.yaml: task 'inside': the object .* touches the marker at rest"):
        load_tasks(path)
    task = json.dumps({**CUBE, "size_mm": 100.0, "position_mm": [213.0, 0.0], "table_z_mm": 200.0})
    with pytest.raises(ConfigError, match="^--task: task 'odd': "):
        resolve_task(task)
    out = tmp_path / "run.parquet"
    assert main(["explore", "--task", task, "--seed", "0", "--n", "2", "--k-boot", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: --task: task 'odd': the object"), err
    assert not out.exists()
    # and the workflow, when it loads its config
    with pytest.raises(ConfigError, match=r"tasks\.ball: task 'ball': the object .* out of the arm's reach"):
        wfconfig.load([REPO / "config/config.yaml"], {"tasks": {"ball": {"table_z_mm": -900.0}}})


def test_why_it_is_refused_every_command_touches_an_object_around_the_rest_position():
    """Built past the check, such a task makes every command salient (the marker starts inside)."""
    inside = Task("inside", "cube", 100.0, (213.0, 0.0), table_z_mm=200.0)
    env = SimEnvironment(inside)
    rng = np.random.default_rng(0)
    lo, hi = np.asarray(env.motor_bounds, float).T
    for command in rng.uniform(lo, hi, (3, len(lo))):
        assert env.execute(command).effect[2] == 1.0


def test_the_reach_bound_holds_over_the_joint_ranges():
    """No joint configuration puts the tip further from the shoulder than the bound the check
    uses (nor with joints beyond their ranges)."""
    rows = robot.DH_ROWS
    pivot = np.array([0.0, 0.0, rows[0, 0] + rows[1, 0]])
    reach = abs(rows[1, 2]) + np.hypot(rows[2:, 0], rows[2:, 2]).sum()
    q = np.random.default_rng(1).uniform(-180.0, 180.0, (20000, robot.N_JOINTS))
    far = np.linalg.norm(arm.forward_kinematics(q) - pivot, axis=1).max()
    assert far <= reach and far > 0.9 * reach  # sound, and not loose
    assert np.linalg.norm(REST - pivot) < reach
