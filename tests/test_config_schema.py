"""The workflow's config: loaded strictly and validated by reuse.workflow.config with one line
naming the file, line and key; the schema documents every key (type, default, description),
config/README.md describes each, and the defaults are the models' own."""

import dataclasses
import json
import re

import pytest
import yaml

from reuse.errors import ConfigError
from reuse.workflow import config as wfconfig
from tests.workflow_support import REPO, make_workdir, snakemake

SCHEMA = yaml.safe_load((REPO / "workflow/schemas/config.schema.yaml").read_text())
CONFIG = yaml.safe_load((REPO / "config/config.yaml").read_text())
BASE = [REPO / "config/config.yaml", REPO / "config/tiny.yaml"]

BAD = [
    ({"repetitions": "ten"}, "repetitions", "is not of type 'integer'"),
    ({"explore": {"p_goal": 1.5}}, "explore.p_goal", "greater than the maximum of 1"),
    ({"reuse": {"p_transfer": -0.1}}, "reuse.p_transfer", "less than the minimum of 0"),
    ({"pairs": [{"source": "cube", "target": "sphere"}]}, "pairs.0.target", "unknown task 'sphere'"),
    ({"explore": {"kboot": 3}}, "explore.kboot", "unknown key"),
    ({"explore": {"k_boot": 2000}}, "explore.k_boot", "exceeds interactions = 60"),
    ({"tasks": {"ball": {"size_mm": 500}}}, "tasks.ball.size_mm", "greater than the maximum of 200"),
    ({"tasks": {"ball": {"shape": "cone"}}}, "tasks.ball.shape", "is not one of"),
    ({"tasks": {"ball": {"backend": "hardware"}}}, "tasks.ball.runs_dir", "needs a folder of recorded run files"),
    ({"sweep": {"k_boot": [10, 1000]}}, "sweep.k_boot.1", "exceeds interactions = 60"),
    ({"plots": {"style": "fancy"}}, "plots.style", "is not one of"),
    ({"plots": {"fig7": {"source": "ball", "target": "cube2", "repetition": 0}}}, "plots.fig7",
     "not in pairs"),
    ({"grid": {"cells": 2.5}}, "grid.cells", "is not of type 'integer'"),
    ({"output_dir": ""}, "output_dir", "should be non-empty"),
]


def _load(tmp_path, text, name="extra.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return wfconfig.load(BASE + [path])[0]


@pytest.mark.parametrize("override, key, message", BAD, ids=[b[1] for b in BAD])
def test_bad_value_is_one_line_naming_file_line_and_key(tmp_path, override, key, message):
    with pytest.raises(ConfigError) as exc:
        _load(tmp_path, yaml.safe_dump(override))
    line = str(exc.value)
    assert "\n" not in line and f"key '{key}'" in line and message in line, line
    assert re.match(r".*extra\.yaml:\d+: ", line), line  # the file and line that set the key


def test_nan_and_infinity_are_refused(tmp_path):
    """NaN compares false with both bounds, so a min/max check alone lets it through."""
    with pytest.raises(ConfigError, match=r"extra\.yaml:1: key 'explore.p_goal': nan is not a finite number"):
        _load(tmp_path, "explore: {p_goal: .nan}\n")
    with pytest.raises(ConfigError, match=r"key 'evaluation.coverage_radius_mm': inf is not a finite number"):
        wfconfig.load(BASE, {"evaluation": {"coverage_radius_mm": float("inf")}})


def test_duplicate_key_names_both_lines(tmp_path):
    with pytest.raises(ConfigError, match=r"extra\.yaml:3: key 'p_goal' given twice \(first on line 2\)"):
        _load(tmp_path, "explore:\n  p_goal: 0.5\n  p_goal: 0.7\n")
    with pytest.raises(ConfigError, match=r"extra\.yaml:2: key 'interactions' given twice"):
        _load(tmp_path, "interactions: 60\ninteractions: 70\n")


def test_yaml_syntax_error_and_missing_file_are_one_line(tmp_path):
    with pytest.raises(ConfigError, match=r"extra\.yaml:3: not valid YAML: .*flow sequence on line 2"):
        _load(tmp_path, "interactions: 60\nexplore: {p_goal: [0.5\n")
    with pytest.raises(ConfigError, match=r"missing\.yaml: config file not found"):
        wfconfig.load(BASE + [tmp_path / "missing.yaml"])
    with pytest.raises(ConfigError, match=r"extra\.yaml:1: expected a mapping"):
        _load(tmp_path, "- n\n")


def test_yaml_merge_keys_are_not_duplicates():
    data, _ = wfconfig.load_file(REPO / "config/tasks.yaml")  # `<<: *defaults` then its own physics
    assert data["tasks"]["ball"]["physics"]["rolling_friction"] == 0.001


def test_a_later_file_and_config_overrides_name_themselves(tmp_path):
    (tmp_path / "a.yaml").write_text("explore:\n  p_goal: 0.5\n")
    with pytest.raises(ConfigError, match=r"^--config: key 'explore.p_goal'"):
        wfconfig.load(BASE + [tmp_path / "a.yaml"], {"explore": {"p_goal": 2.0}})
    # tiny.yaml replaces the pairs list: an error in the new list points at tiny.yaml
    cfg, sources = wfconfig.load(BASE)
    assert "tiny.yaml:" in sources.where("pairs.2.target")
    assert cfg["interactions"] == 60 and cfg["output_dir"] == "data/tiny"


def test_snakemake_stops_with_the_one_line_before_any_job(tmp_path):
    wd = make_workdir(tmp_path)
    text = (wd / "config/config.yaml").read_text()
    (wd / "config/config.yaml").write_text(text.replace("  p_goal: 0.9\n", "  p_goal: 0.9\n  p_goal: .nan\n"))
    proc = snakemake(wd, "-n", check=False)
    assert proc.returncode != 0
    lines = [ln for ln in (proc.stdout + proc.stderr).splitlines() if ln.startswith("config error:")]
    assert len(lines) == 1 and re.match(r"config error: config/config\.yaml:\d+: key 'p_goal' given twice", lines[0])
    assert "Traceback" not in proc.stdout + proc.stderr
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
    """Task keys excepted: their defaults are config/tasks.yaml's and reuse.sim.task.Task's."""
    missing = []
    for path, sub in _keys(SCHEMA):
        if "description" not in sub:
            missing.append(f"{path}: description")
        if "type" not in sub and "enum" not in sub:
            missing.append(f"{path}: type")
        required = path.split(".")[-1] in ("tasks", "pairs", "source", "target")
        task_key = path.startswith("tasks.<name>.") and path.split(".")[2] not in wfconfig.WORKFLOW_TASK_KEYS
        if "default" not in sub and not required and not task_key:
            missing.append(f"{path}: default")
        if task_key and "default" in sub:
            missing.append(f"{path}: a second task default")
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
    from reuse.workflow.params import learner_flags

    text = (REPO / "config/config.yaml").read_text()
    start, end = text.index("# Learner"), text.index("# Nearest-neighbour evaluation")
    (tmp_path / "config.yaml").write_text(text[:start] + text[end:])
    cfg, _ = wfconfig.load([tmp_path / "config.yaml"])
    assert "--inverse-maxiter 500 --inverse-ftol 1e-05 --inverse-gtol 0.001" in learner_flags(cfg["learner"])


def test_schema_defaults_are_the_exploration_params():
    """The schema's EXPLORE/REUSE/grid/learner defaults are ExplorationParams' (the CLI's)."""
    from reuse.exploration.explore import ExplorationParams

    props = SCHEMA["properties"]
    field = {"explore": lambda k: k, "reuse": lambda k: k, "learner": lambda k: {"kind": "learner"}.get(k, k),
             "grid": lambda k: {"cells": "grid_cells", "saliency_cells": "saliency_cells"}[k]}
    defaults = {f.name: f.default for f in dataclasses.fields(ExplorationParams)}
    seen = {"n"}
    assert props["interactions"]["default"] == defaults["n"]
    for section, name_of in field.items():
        for key, sub in props[section]["properties"].items():
            if (section, key) == ("reuse", "abandon"):  # reuse.abandon.enabled/window/... -> abandon, abandon_window
                for k, s in sub["properties"].items():
                    name = "abandon" if k == "enabled" else f"abandon_{k}"
                    assert s["default"] == defaults[name], f"reuse.abandon.{k}"
                    seen.add(name)
                continue
            assert sub["default"] == defaults[name_of(key)], f"{section}.{key}"
            seen.add(name_of(key))
    assert seen == set(defaults)  # every parameter of a run is configurable


def test_task_keys_are_the_task_model():
    """Every key of reuse.sim.task.Task (and its physics) is a typed key of the schema, no more."""
    from reuse.sim.task import _PHYSICS_RANGES, Physics, Task

    task_schema = SCHEMA["properties"]["tasks"]["additionalProperties"]["properties"]
    assert {f.name for f in dataclasses.fields(Task)} - {"name"} == set(task_schema) - set(wfconfig.WORKFLOW_TASK_KEYS)
    assert {f.name for f in dataclasses.fields(Physics)} == set(task_schema["physics"]["properties"])
    # the ranges Task.from_dict checks are the schema's
    assert {k: (v["minimum"], v["maximum"]) for k, v in task_schema["physics"]["properties"].items()} == \
        {k: tuple(r) for k, r in _PHYSICS_RANGES.items()}


@pytest.mark.parametrize("name", ["cube", "ball", "cube2"])
def test_workflow_tasks_are_the_cli_tasks(name):
    """config.yaml names its tasks; each is config/tasks.yaml's, which `--task NAME` reads."""
    from reuse.sim.task import load_tasks

    assert CONFIG["tasks"][name] == {}
    cfg, _ = wfconfig.load([REPO / "config/config.yaml"])
    assert json.loads(wfconfig.task_json(name, cfg["tasks"][name])) == load_tasks()[name].to_dict()


def test_config_keys_override_the_named_task():
    spec = json.loads(wfconfig.task_json("ball", {"size_mm": 30.0, "physics": {"restitution": 0.5}}))
    assert spec["size_mm"] == 30.0 and spec["physics"]["restitution"] == 0.5
    assert spec["physics"]["rolling_friction"] == 0.001  # the rest stays tasks.yaml's ball
    with pytest.raises(ConfigError, match=r"task 'sphere'|missing key 'shape'"):
        wfconfig.task_json("sphere", {})



def test_config_values_are_typed_by_the_schema():
    """Snakemake hands `--config grid='{cells: 10}'` over with strings below the top level."""
    cfg, _ = wfconfig.load(BASE, {"grid": {"cells": "10"}, "evaluation": {"test_seed": "null"},
                                  "plots": {"palette": "10", "early_window": ["5", "6"]}})
    assert cfg["grid"]["cells"] == 10 and cfg["evaluation"]["test_seed"] is None
    assert cfg["plots"]["palette"] == "10" and cfg["plots"]["early_window"] == [5, 6]  # a string stays one


def test_schema_defaults_are_the_cli_defaults():
    """Every key the workflow turns into a flag is a flag of the CLI, with the schema's default:
    the learner block for explore and reuse, the evaluation block for evaluate."""
    from reuse.cli import build_parser
    from reuse.workflow.params import FLAG_OF

    parser = build_parser()
    props = SCHEMA["properties"]
    for stage in ("explore", "reuse"):
        extra = ["--bins", "b.parquet"] if stage == "reuse" else []
        args = vars(parser.parse_args([stage, "--task", "cube", "--seed", "0", "--out", "o.parquet", *extra]))
        for key, sub in props["learner"]["properties"].items():
            dest = FLAG_OF.get(key, key)
            assert args[dest] == sub["default"], f"{stage} --{dest.replace('_', '-')}"
        assert args["k_boot"] == props["explore"]["properties"]["k_boot"]["default"]
    args = vars(parser.parse_args(["evaluate", "--task", "cube", "--run", "r.parquet", "--out", "o.parquet"]))
    for key, sub in props["evaluation"]["properties"].items():
        assert args[key] == sub["default"], f"evaluate --{key.replace('_', '-')}"


def test_the_tasks_file_is_read_strictly(tmp_path):
    text = (REPO / "config/tasks.yaml").read_text()
    bad = tmp_path / "tasks.yaml"
    bad.write_text(text.replace("  mass_kg: 0.05\n", "  mass_kg: 0.05\n  mass_kg: 0.5\n", 1))
    with pytest.raises(ConfigError, match=r"tasks\.yaml:\d+: key 'mass_kg' given twice"):
        wfconfig._named_tasks.__wrapped__(bad)
