"""An integer key takes an integer: a float (even 2.0, which JSON Schema would let through and a
stage would truncate) or a boolean is one line naming the file, line and key, for every
integer-typed key of the config schema, and for the task's integer physics value wherever a task
is read (config, tasks file, `--task` JSON)."""

import copy
import json
import re

import pytest
import yaml

from reuse.errors import ConfigError
from reuse.sim.task import Task, load_tasks, resolve_task
from reuse.workflow import config as wfconfig
from tests.workflow_support import REPO

BASE = [REPO / "config/config.yaml", REPO / "config/tiny.yaml"]
SCHEMA = wfconfig.schema()
CFG, _ = wfconfig.load(BASE)


def _resolve(sub):
    if "$ref" in sub:
        return {**SCHEMA["$defs"][sub["$ref"].split("/")[-1]], **{k: v for k, v in sub.items() if k != "$ref"}}
    return sub


def integer_keys(sub=SCHEMA, path=()):
    """The path of every integer-typed value of the schema (a task's under `ball`, a list's first item)."""
    sub = _resolve(sub)
    types = sub.get("type", [])
    types = [types] if isinstance(types, str) else types
    if "integer" in types:
        yield path
    for name, child in sub.get("properties", {}).items():
        yield from integer_keys(child, (*path, name))
    if isinstance(sub.get("additionalProperties"), dict) and path == ("tasks",):
        yield from integer_keys(sub["additionalProperties"], (*path, "ball"))
    if isinstance(sub.get("items"), dict):
        yield from integer_keys(sub["items"], (*path, 0))


KEYS = sorted(set(integer_keys()), key=str)


def _override(path, value) -> dict:
    """The smallest override setting `path` to value (a list is given whole, one item changed)."""
    head, node = {}, CFG
    out = head
    for i, part in enumerate(path):
        nxt = path[i + 1] if i + 1 < len(path) else None
        if isinstance(nxt, int):
            items = copy.deepcopy(node[part])
            items[nxt] = value
            out[part] = items
            return head
        if nxt is None:
            out[part] = value
            return head
        out[part] = {}
        out, node = out[part], node.get(part, {})
    return head


def test_the_schema_has_the_integer_keys_we_expect():
    keys = {".".join(map(str, k)) for k in KEYS}
    assert {"interactions", "repetitions", "grid.cells", "tasks.ball.physics.solver_iterations", "plots.early_window.0",
            "sweep.k_boot.0", "learner.lwlr_k", "evaluation.test_seed", "plots.fig4.repetition"} <= keys


@pytest.mark.parametrize("bad", [2.0, 1.7, True], ids=["2.0", "1.7", "true"])
@pytest.mark.parametrize("path", KEYS, ids=[".".join(map(str, k)) for k in KEYS])
def test_every_integer_key_refuses_floats_and_booleans(tmp_path, path, bad):
    extra = tmp_path / "extra.yaml"
    extra.write_text(yaml.safe_dump(_override(path, bad)))
    with pytest.raises(ConfigError) as exc:
        wfconfig.load(BASE + [extra])
    line = str(exc.value)
    key = ".".join(map(str, path))
    assert "\n" not in line and re.search(rf"extra\.yaml:\d+: key '{re.escape(key)}': {bad!r} is not of type "
                                         r"'integer'", line), line


def test_a_float_from_the_command_line_is_refused_too():
    with pytest.raises(ConfigError, match=r"^--config: key 'interactions': 60.0 is not of type 'integer'$"):
        wfconfig.load(BASE, {"interactions": 60.0})


TASK = {"name": "ball", "shape": "ball", "size_mm": 25.0, "position_mm": [245.0, 0.0]}


@pytest.mark.parametrize("bad", [1.7, 2.0, True], ids=["1.7", "2.0", "true"])
def test_solver_iterations_must_be_an_integer_in_task_json(bad):
    with pytest.raises(ConfigError) as exc:
        resolve_task(json.dumps({**TASK, "physics": {"solver_iterations": bad}}))
    assert re.match(r"--task: task 'ball': 'physics'\.solver_iterations (is|must be)", str(exc.value)), exc.value
    assert Task.from_dict({**TASK, "physics": {"solver_iterations": 7}}).physics.solver_iterations == 7


def test_solver_iterations_must_be_an_integer_in_a_tasks_file(tmp_path):
    path = tmp_path / "tasks.yaml"
    path.write_text("tasks:\n  ball: {shape: ball, size_mm: 25, position_mm: [245, 0],\n"
                    "         physics: {solver_iterations: 1.7}}\n")
    with pytest.raises(ConfigError, match=r"tasks\.yaml: task 'ball': 'physics'\.solver_iterations is 1\.7, "
                                          r"expected an integer$"):
        load_tasks(path)
