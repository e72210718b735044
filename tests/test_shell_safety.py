"""No text from a config or a data folder reaches a shell as code: every value a rule's shell
command interpolates is quoted, the config's paths and names are checked when it loads, and a
workflow run under hostile names runs nothing and writes nothing outside its output folder."""

import ast
import hashlib
import json
import os
import re
import string
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from reuse.errors import ConfigError
from reuse.sim.task import Task
from reuse.workflow import config as wfconfig
from tests.workflow_support import MICRO, REPO, make_workdir, snakemake

RULE_FILES = [REPO / "Snakefile", *sorted((REPO / "workflow" / "rules").glob("*.smk"))]
BASE = [REPO / "config/config.yaml", REPO / "config/tiny.yaml"]
# Namespaces a shell command may interpolate; each value must be quoted (`:q`). `{threads}` is
# the one exception: Snakemake sets it to an int itself, never from a config or a file name.
QUOTED = ("input", "output", "log", "params", "wildcards", "resources")
BALL = {"shape": "ball", "size_mm": 25.0, "position_mm": [245.0, 0.0]}  # a task of its own, in no pair


def shell_commands(path: Path) -> list[tuple[int, str]]:
    """(line, command text) of every `shell:` block of a rule file (implicitly joined literals)."""
    lines = path.read_text().splitlines()
    out = []
    for i, line in enumerate(lines):
        m = re.match(r"^(\s*)shell:\s*(.*)$", line)
        if not m:
            continue
        indent, block = len(m.group(1)), [m.group(2)]
        for nxt in lines[i + 1:]:
            if nxt.strip() and len(nxt) - len(nxt.lstrip()) <= indent:
                break
            block.append(nxt)
        out.append((i + 1, ast.literal_eval("(" + "\n".join(block) + "\n)")))
    return out


def unquoted_fields(command: str) -> list[str]:
    bad = []
    for _text, field, spec, _conv in string.Formatter().parse(command):
        if field is None:
            continue
        root = re.split(r"[.\[]", field, maxsplit=1)[0]
        if root == "threads":
            continue
        if root not in QUOTED or not (spec or "").endswith("q"):
            bad.append("{" + field + (":" + spec if spec else "") + "}")
    return bad


def test_every_shell_interpolation_is_quoted():
    commands = [(p, line, cmd) for p in RULE_FILES for line, cmd in shell_commands(p)]
    n_shell = sum(len(re.findall(r"^\s*shell:", p.read_text(), re.M)) for p in RULE_FILES)
    assert len(commands) == n_shell >= 5  # every block was read, none skipped
    bad = [f"{p.relative_to(REPO)}:{line}: {field}" for p, line, cmd in commands for field in unquoted_fields(cmd)]
    assert not bad, "unquoted shell interpolations:\n" + "\n".join(bad)


def test_the_scan_finds_an_unquoted_value():
    assert unquoted_fields("x --a {input.run} --b {params.task:q} {log} {threads}") == ["{input.run}", "{log}"]
    assert unquoted_fields("{config[n]:q} {wildcards.rep:q}") == ["{config[n]:q}"]


WILDCARDS = """
import json, re, sys
from pathlib import Path
from snakemake.api import SnakemakeApi
from snakemake.settings.types import ConfigSettings, OutputSettings, ResourceSettings, StorageSettings
with SnakemakeApi(OutputSettings(quiet=True)) as api:
    wf = api.workflow(resource_settings=ResourceSettings(), storage_settings=StorageSettings(),
                      config_settings=ConfigSettings(configfiles=[Path("config/tiny.yaml")]),
                      snakefile=Path(sys.argv[1]), workdir=Path("."))._workflow
    print(json.dumps({r.name: {w: {**wf.wildcard_constraints, **r.wildcard_constraints}.get(w)
                               for w in r.wildcard_names} for r in wf.rules}))
"""


def test_every_wildcard_is_constrained_to_plain_text(tmp_path):
    """A wildcard matches only what its constraint allows, never a slash, space or shell character."""
    wd = make_workdir(tmp_path)
    proc = subprocess.run([sys.executable, "-c", WILDCARDS, str(REPO / "Snakefile")], cwd=wd, capture_output=True,
                          text=True)
    assert proc.returncode == 0, proc.stderr[-3000:]
    rules = json.loads(proc.stdout.strip().splitlines()[-1])
    assert {"explore", "transfer_bins", "reuse_babbling", "sweep_reuse_babbling", "experiment_evaluate"} <= set(rules)
    loose = [f"{rule}:{w}" for rule, ws in rules.items() for w, c in ws.items() if c is None]
    assert not loose, loose
    for rule, ws in rules.items():
        for w, c in ws.items():
            for text in ("a/b", "a b", "a;b", "$(x)", "`x`", "a\nb", "a'b", "a{b}"):
                assert not re.fullmatch(c, text), (rule, w, c, text)


# -- the config's paths and names --------------------------------------------------------------


def _load(tmp_path, override: dict):
    path = tmp_path / "extra.yaml"
    path.write_text(yaml.safe_dump(override))
    return wfconfig.load(BASE + [path])[0]


def _one_line(exc, key):
    line = str(exc.value)
    assert "\n" not in line and f"key '{key}'" in line and re.match(r".*extra\.yaml:\d+: ", line), line
    return line


@pytest.mark.parametrize("value, why", [
    ("/", "the file system root"),
    (str(REPO), "the checkout holding the sources"),
    (str(REPO.parent), "a folder above the checkout"),
    (str(REPO / "reuse" / "out"), "inside reuse/"),
    (str(REPO / "workflow"), "inside workflow/"),
    ("out\nput", "holds '\\n'"),
    ("out\0put", "holds '\\x00'"),
    ("out{rep}", "holds '{'"),
])
def test_output_dir_that_is_no_folder_of_its_own_is_refused(tmp_path, value, why):
    with pytest.raises(ConfigError) as exc:
        _load(tmp_path, {"output_dir": value})
    assert why in _one_line(exc, "output_dir")


def test_output_dir_with_shell_characters_is_a_plain_folder(tmp_path):
    odd = "d;touch INJECTED;x $(touch INJ) `touch INJ` 'q\" README.md results"
    assert _load(tmp_path, {"output_dir": odd})["output_dir"] == odd


@pytest.mark.parametrize("name", ["ball\n", "ball\0", "ba ll", "ball;x", "ball/x"])
def test_task_name_that_is_no_plain_word_is_refused(tmp_path, name):
    """The schema's pattern ends in `$`; read as Python does, `ball\\n` would match it."""
    with pytest.raises(ConfigError) as exc:
        _load(tmp_path, {"tasks": {name: BALL}})
    assert "does not match" in _one_line(exc, "tasks")


@pytest.mark.parametrize("name", ["ball\n", "a/b", "..", " ball", "nul\0"])
def test_task_name_from_json_is_a_plain_name(name):
    spec = {"name": name, **BALL}
    with pytest.raises(ConfigError, match=r"^--task: 'name' is .*, expected a plain name") as exc:
        Task.from_dict(spec, source="--task")
    assert "\n" not in str(exc.value)


def _recorded_folder(tmp_path, files) -> Path:
    folder = tmp_path / "recorded"
    folder.mkdir()
    for name in files:
        (folder / name).write_bytes(b"")
    return folder


@pytest.mark.parametrize("bad", ["a$(touch INJ).parquet", "a`touch INJ`.parquet", "a;b.parquet", "a b.parquet",
                                 "a'b.parquet", "a\nb.parquet", "-rf.parquet"])
def test_recorded_run_file_with_an_odd_name_is_refused(tmp_path, bad):
    folder = _recorded_folder(tmp_path, ["rep0.parquet", bad])
    with pytest.raises(ConfigError) as exc:
        _load(tmp_path, {"tasks": {"recorded": {**BALL, "backend": "hardware", "runs_dir": str(folder)}}})
    line = _one_line(exc, "tasks.recorded.runs_dir")
    assert f"file {bad!r} is not a plain file name" in line and str(folder) in line
    assert not list(tmp_path.rglob("INJ"))


def test_recorded_folder_with_glob_characters_is_read_as_named(tmp_path):
    folder = tmp_path / "rec[0-9]"
    folder.mkdir()
    (folder / "rep0.parquet").write_bytes(b"")
    (folder / "rep1.parquet").write_bytes(b"")
    assert wfconfig.recorded_runs(str(folder), "tasks.ball.runs_dir", 2) == [
        str(folder / "rep0.parquet"), str(folder / "rep1.parquet")]


# -- a workflow run under hostile names ----------------------------------------------------------

HOSTILE_OUT = "README.md d;touch INJECTED;x $(touch INJECTED) `touch INJECTED` 'q\" "
HOSTILE_RUNS = "rec $(touch INJECTED);touch INJECTED `touch INJECTED` 'q\""
SMALL = {"interactions": 8, "explore": {"k_boot": 2}, "sweep": {"k_boot": [2], "pairs": [{"source": "ball", "target": "cube2"}]},
         "plots": {"early_window": [2, 8], "late_window": [4, 8], "end_window": 2, "effects_window": 4},
         # the experiments run their own explorations, so they name sim tasks (cube is recorded here)
         "learners": {"pairs": [{"source": "ball", "target": "cube2"}]},
         "abandon": {"similar": [{"source": "ball", "target": "ball"}],
                     "dissimilar": [{"source": "ball", "target": "cube2"}]}}


def tree_hashes(root: Path, skip: set[str]) -> dict[str, str]:
    """sha256 of every file under root (names included), the top-level entries in skip left out."""
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
            for p in sorted(root.rglob("*")) if p.relative_to(root).parts[0] not in skip}


def test_hostile_output_and_recorded_folders_run_nothing(tmp_path):
    """Every shell rule runs once (TRANSFER from a recorded folder, REUSE, both evaluations, EXPLORE,
    the Fig. 4 episode with its redirects) with shell code in the output and recorded folders'
    names: nothing is executed, and nothing outside the output folder changes."""
    wd = tmp_path / "work"
    rec = wd / HOSTILE_RUNS
    rec.mkdir(parents=True)
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.run([sys.executable, "-m", "reuse", "explore", "--task", "cube", "--seed", "0", "--n", "8",
                           "--k-boot", "2", "--out", str(rec / "rep0.parquet")], cwd=wd, capture_output=True,
                          text=True, env=env)
    assert proc.returncode == 0, proc.stderr
    make_workdir(wd, MICRO, SMALL, {"output_dir": HOSTILE_OUT,
                                    "tasks": {"cube": {"backend": "hardware", "runs_dir": HOSTILE_RUNS}}})
    (wd / "README.md").write_text("a file the unquoted `> {log}` would truncate\n")
    before = tree_hashes(wd, {".snakemake", HOSTILE_OUT})

    out = wd / HOSTILE_OUT
    targets = [f"{HOSTILE_OUT}/plots/fig4/effect.json", f"{HOSTILE_OUT}/evaluate/reuse/cube-ball/rep0.parquet",
               f"{HOSTILE_OUT}/evaluate/explore/ball/rep0.parquet"]
    snakemake(wd, "-j2", *targets, timeout=300)
    assert all((wd / t).is_file() for t in targets)
    assert json.loads((out / "plots/fig4/effect.json").read_text())  # the episode's redirected stdout
    assert (out / "transfer/cube/rep0.parquet").is_file() and (out / "logs/transfer/cube/rep0.log").is_file()
    assert tree_hashes(wd, {".snakemake", HOSTILE_OUT}) == before
    assert not [p for p in wd.rglob("INJECTED")]
    assert not (REPO / "INJECTED").exists()


def test_hostile_recorded_file_name_stops_snakemake_before_any_job(tmp_path):
    wd = make_workdir(tmp_path / "work", MICRO, {"tasks": {"cube": {"backend": "hardware", "runs_dir": "rec"}},
                                                 **{k: SMALL[k] for k in ("learners", "abandon", "sweep")}})
    (wd / "rec").mkdir()
    (wd / "rec" / "a$(touch INJECTED).parquet").write_bytes(b"")
    proc = snakemake(wd, "-j2", "all", check=False)
    lines = [ln for ln in proc.stderr.splitlines() if "error" in ln.lower()]
    assert proc.returncode != 0 and len(lines) == 1, proc.stderr[-2000:]
    assert "key 'tasks.cube.runs_dir'" in lines[0] and "a$(touch INJECTED).parquet" in lines[0], lines
    assert "Traceback" not in proc.stderr and not list(wd.rglob("INJECTED"))
