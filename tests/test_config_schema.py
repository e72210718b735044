"""The workflow's config: validated at load time with one message naming the key; the schema
documents every key (type, default, description) and config/README.md describes each."""

import re

import pytest
import yaml

from tests.test_workflow_helpers import REPO, make_workdir, snakemake

SCHEMA = yaml.safe_load((REPO / "workflow/schemas/config.schema.yaml").read_text())
CONFIG = yaml.safe_load((REPO / "config/config.yaml").read_text())

BAD = [
    ({"repetitions": "ten"}, "repetitions", "is not of type 'integer'"),
    ({"explore": {"p_goal": 1.5}}, "explore.p_goal", "greater than the maximum of 1"),
    ({"reuse": {"p_transfer": -0.1}}, "reuse.p_transfer", "less than the minimum of 0"),
    ({"pairs": [{"source": "cube", "target": "sphere"}]}, "pairs.0.target", "unknown task 'sphere'"),
    ({"explore": {"kboot": 3}}, "explore.kboot", "unknown key"),
    ({"explore": {"k_boot": 2000}}, "explore.k_boot", "exceeds n = 60"),
    ({"tasks": {"ball": {"size_mm": 500}}}, "tasks.ball.size_mm", "greater than the maximum of 200"),
    ({"tasks": {"ball": {"shape": "cone"}}}, "tasks.ball.shape", "is not one of"),
    ({"tasks": {"ball": {"backend": "hardware"}}}, "tasks.ball.runs_dir", "needs a folder of recorded run files"),
    ({"sweep": {"k_boot": [10, 1000]}}, "sweep.k_boot.1", "exceeds n = 60"),
    ({"plots": {"style": "fancy"}}, "plots.style", "is not one of"),
    ({"plots": {"fig7": {"source": "ball", "target": "cube2", "repetition": 0}}}, "plots.fig7",
     "not in pairs"),
    ({"grid": {"cells": 2.5}}, "grid.cells", "is not of type 'integer'"),
]


@pytest.mark.parametrize("override, key, message", BAD, ids=[b[1] for b in BAD])
def test_bad_value_stops_at_load_time_naming_the_key(tmp_path, override, key, message):
    wd = make_workdir(tmp_path, override)
    proc = snakemake(wd, "-n", check=False)
    assert proc.returncode != 0
    text = proc.stdout + proc.stderr
    line = next((ln for ln in text.splitlines() if ln.startswith("config error:")), None)
    assert line is not None, text[-2000:]
    assert f"key '{key}'" in line and message in line, line
    assert not (wd / "data").exists()  # nothing ran


def _keys(schema, prefix=""):
    """Every key path of the schema with its subschema (tasks' keys under tasks.<name>)."""
    props = schema.get("properties", {})
    for name, sub in props.items():
        path = f"{prefix}{name}"
        if "$ref" in sub:
            sub = {**SCHEMA["$defs"][sub["$ref"].split("/")[-1]], **{k: v for k, v in sub.items() if k != "$ref"}}
        yield path, sub
        if sub.get("type") == "object" or "properties" in sub:
            yield from _keys(sub, path + ".")
        if isinstance(sub.get("additionalProperties"), dict):
            yield from _keys(sub["additionalProperties"], path + ".<name>.")
        if isinstance(sub.get("items"), dict) and "$ref" in sub["items"]:
            yield from _keys(SCHEMA["$defs"][sub["items"]["$ref"].split("/")[-1]], path + "[].")


def test_every_key_has_type_description_and_default():
    missing = []
    for path, sub in _keys(SCHEMA):
        if "description" not in sub:
            missing.append(f"{path}: description")
        if "type" not in sub and "enum" not in sub:
            missing.append(f"{path}: type")
        required = path.split(".")[-1] in ("tasks", "pairs", "shape", "size_mm", "position_mm", "source", "target")
        if "default" not in sub and not required:
            missing.append(f"{path}: default")
    assert missing == []


def _lookup(cfg, path):
    for part in path.split("."):
        if not isinstance(cfg, dict) or part not in cfg:
            return KeyError
        cfg = cfg[part]
    return cfg


def test_config_yaml_uses_the_documented_defaults():
    """The paper values appear once in the schema defaults and once in config.yaml: they agree."""
    differ = []
    for path, sub in _keys(SCHEMA):
        if "<name>" in path or "[]" in path or "default" not in sub or sub.get("type") == "object":
            continue
        value = _lookup(CONFIG, path)
        if value is not KeyError and value != sub["default"]:
            differ.append((path, value, sub["default"]))
    assert differ == []


def test_readme_documents_every_key():
    readme = (REPO / "config/README.md").read_text()
    documented = set(re.findall(r"`([a-z_0-9.<>\[\]]+)`", readme))
    undocumented = [p for p, _ in _keys(SCHEMA) if p not in documented]
    assert undocumented == []


def test_defaults_fill_in_missing_sections(tmp_path):
    """A config that leaves a section out gets the schema defaults (here the whole `learner`)."""
    wd = make_workdir(tmp_path)
    text = (wd / "config/config.yaml").read_text()
    start = text.index("# Learner")
    end = text.index("# Nearest-neighbour evaluation")
    (wd / "config/config.yaml").write_text(text[:start] + text[end:])
    proc = snakemake(wd, "-n", "-p", "data/explore/cube/rep0.parquet")
    assert "--inverse-maxiter 500 --inverse-ftol 1e-05 --inverse-gtol 0.001" in proc.stdout


def test_task_defaults_match_the_task_model():
    """The schema's task defaults are reuse.task.Task's, so the workflow's tasks and the CLI's agree."""
    import dataclasses

    from reuse.task import Physics, Task

    task_schema = SCHEMA["properties"]["tasks"]["additionalProperties"]["properties"]
    assert {f.name for f in dataclasses.fields(Task)} - {"name"} <= set(task_schema)  # every key configurable
    for f in dataclasses.fields(Task):
        if f.name in task_schema and "default" in task_schema[f.name] and f.name != "physics":
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            assert task_schema[f.name]["default"] == (list(default) if isinstance(default, tuple) else default), f.name
    for f in dataclasses.fields(Physics):
        assert task_schema["physics"]["properties"][f.name]["default"] == f.default, f.name


@pytest.mark.parametrize("name", ["cube", "ball", "cube2"])
def test_workflow_tasks_are_the_cli_tasks(tmp_path, name):
    """The task the workflow passes to `--task` equals `--task NAME` from config/tasks.yaml."""
    import json
    import shlex

    from reuse.task import load_tasks

    proc = snakemake(make_workdir(tmp_path), "-n", "-p", f"data/explore/{name}/rep0.parquet")
    line = next(ln for ln in proc.stdout.splitlines() if " explore " in ln and "--task" in ln)
    args = shlex.split(line[line.index("reuse"):])
    task = json.loads(args[args.index("--task") + 1])
    assert task == load_tasks()[name].to_dict()
