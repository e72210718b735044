"""`snakemake publish`: the tiny run as a Workflow Run RO-Crate, validated offline by roc-validator,
the same bytes from one build to the next, and `reuse provenance --crate` catching a tampered or
swapped file in the crate or on disk."""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import re
import shutil
import subprocess
import zipfile
from datetime import datetime, timezone
from pathlib import Path, PurePosixPath

import pytest
import yaml

from tests.workflow_support import REPO, outputs, snakemake


def _output_dir() -> str:
    """The tiny run's output folder, as the config files the fixture copies set it."""
    out = "data"
    for name in ("config.yaml", "tiny.yaml"):
        out = (yaml.safe_load((REPO / "config" / name).read_text()) or {}).get("output_dir", out)
    return os.path.normpath(out)


OUT = _output_dir()
CRATE = f"{OUT}/publish/{PurePosixPath(OUT).name}.crate.zip"
TOP = PurePosixPath(OUT).parts[0]  # the folder a copy of the run's files takes
METADATA = "ro-crate-metadata.json"


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def published(tiny_run, tmp_path_factory):
    """The tiny run published twice without its data (two builds) and once with it."""
    work = tiny_run.copy(tmp_path_factory.mktemp("crate") / "work")
    crates = work.parent / "crates"
    crates.mkdir()
    for name, args in (("first", ()), ("second", ("--forcerun", "publish")),
                       ("with_data", ("--config", "publish_with_data=true"))):
        proc = snakemake(work, "-j2", "publish", *args, check=False)
        if (work / CRATE).is_file():
            shutil.copy(work / CRATE, crates / f"{name}.zip")
        else:  # each test that reads it fails with Snakemake's own words
            (crates / f"{name}.log").write_text(proc.stdout[-2000:] + proc.stderr[-4000:])
    return work, crates


def _crate(crates: Path, name: str) -> Path:
    path = crates / f"{name}.zip"
    assert path.is_file(), (crates / f"{name}.log").read_text()
    return path


def _graph(crate: Path) -> dict[str, dict]:
    with zipfile.ZipFile(crate) as zf:
        return {e["@id"]: e for e in json.loads(zf.read(METADATA))["@graph"]}


def _ids(value) -> list[str]:
    return [v["@id"] for v in (value if isinstance(value, list) else [value])]


def _rewrite(src: Path, dst: Path, edit) -> Path:
    """A copy of a zip with edit(name, bytes) -> bytes applied to every member."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            zout.writestr(info, edit(info.filename, zin.read(info)))
    return dst


def _cli(*args):
    """`reuse provenance ARGS` in this process: (exit code, stdout, stderr)."""
    from reuse.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(["provenance", *args])
        except SystemExit as exc:  # argparse's own errors
            code = exc.code
    return subprocess.CompletedProcess(args, code, out.getvalue(), err.getvalue())


def test_crate_holds_the_run_and_its_stages(published):
    work, crates = published
    crate = _crate(crates, "first")
    with zipfile.ZipFile(crate) as zf:
        names = zf.namelist()
    assert names[0] == METADATA and names[1:] == sorted(names[1:])
    assert {info.date_time for info in zipfile.ZipFile(crate).infolist()} == {(1980, 1, 1, 0, 0, 0)}
    plots = [f"{OUT}/plots/{p.name}" for p in sorted((work / f"{OUT}/plots").iterdir()) if p.is_file()]
    for name in plots + ["config/config.yaml", "config/tiny.yaml", "Snakefile",
                         "workflow/rules/explore.smk", "workflow/rules/publish.smk",
                         "workflow/schemas/config.schema.yaml", "environment.txt"]:
        assert name in names, name
    assert any(p.endswith(".png") for p in plots) and any(p.endswith(".svg") for p in plots)
    assert f"{OUT}/plots/results.md" in names and f"{OUT}/plots/claims.json" in names
    assert not [n for n in names if n.endswith(".parquet")]
    graph = _graph(crate)
    root = graph["./"]
    assert root["mainEntity"] == {"@id": "Snakefile"}
    assert {"ComputationalWorkflow", "File", "HowTo"} <= set(graph["Snakefile"]["@type"])
    assert set(_ids(graph["workflow/"]["hasPart"])) == {n for n in names if n.startswith("workflow/") and n != "workflow/"}
    # every Parquet file of the run: its sha256 and size, the file itself left out
    run_files = outputs(work)
    assert len(run_files) > 20
    for rel, path in run_files.items():
        e = graph[f"#file/{rel}"]
        assert e["sha256"] == _sha(path) and e["contentSize"] == str(path.stat().st_size)
    # the software of the run, as its sidecars record it
    side = json.loads((work / f"{OUT}/plots/fig5_error.provenance.json").read_text())["packages"]
    for name in ("python", "snakemake", "reuse"):
        assert graph[f"#software/{name}"]["version"] == side[name]
    # each stage an action: the rule, the inputs and parameters its output's metadata records
    from reuse.store.provenance import file_metadata

    actions = {i: e for i, e in graph.items() if e.get("@type") == "CreateAction"}
    rules = {graph[e["instrument"]["@id"]]["name"] for e in actions.values() if e["instrument"]["@id"] != "Snakefile"}
    assert {"rule explore", "rule transfer_bins", "rule reuse_babbling", "rule evaluate_explore",
            "rule evaluate_reuse", "rule fig4", "rule fig5", "rule fig6", "rule fig7", "rule coverage",
            "rule claims"} <= rules
    for rel in (f"{OUT}/explore/cube/rep1.parquet", f"{OUT}/transfer/cube/rep1.parquet",
                f"{OUT}/reuse/cube-ball/rep1.parquet", f"{OUT}/evaluate/reuse/cube-ball/rep1.parquet"):
        meta = file_metadata(work / rel)
        act = actions[f"#action/{rel}"]
        assert _ids(act["result"]) == [f"#file/{rel}"]
        objects = _ids(act["object"])
        assert [o for o in objects if o.startswith("#file/")] == [f"#file/{p}" for p in sorted(meta["inputs"])]
        values = {graph[o]["name"]: graph[o]["value"] for o in objects if graph[o]["@type"] == "PropertyValue"}
        assert values["seed"] == meta["seed"]
        for key, v in meta["params"].items():
            assert values[key] == (v if isinstance(v, (str, int, float)) and not isinstance(v, bool)
                                   else json.dumps(v, sort_keys=True)), key
    fig5 = actions["#action/data/tiny/plots/fig5_error.png"]
    assert graph[fig5["instrument"]["@id"]]["name"] == "rule fig5"
    record = json.loads((work / f"{OUT}/plots/fig5_error.provenance.json").read_text())
    assert [o for o in _ids(fig5["object"]) if o.startswith("#file/")] == [f"#file/{n['path']}" for n in record["inputs"]]
    run = actions["#run"]
    assert run["instrument"] == {"@id": "Snakefile"}
    assert {"config/config.yaml", "config/tiny.yaml"} <= set(_ids(run["object"]))
    # the date the run's code determines: the newest commit date of the code versions recorded
    commits = {re.search(r"\+g([0-9a-f]+)", file_metadata(p)["code_version"]).group(1) for p in run_files.values()}
    dates = [subprocess.run(["git", "-C", str(REPO), "show", "-s", "--format=%cI", c], capture_output=True,
                            text=True, check=True).stdout.strip() for c in commits]
    assert root["datePublished"] == max(datetime.fromisoformat(d).astimezone(timezone.utc) for d in dates).isoformat()


def test_publish_refuses_a_run_that_changed(published, tmp_path):
    """A run file swapped after the figures were drawn: nothing is published, one line names it."""
    from reuse.errors import ReuseError
    from reuse.publish import build_crate

    work, _ = published
    copy = tmp_path / "work"
    shutil.copytree(work, copy, ignore=shutil.ignore_patterns("logs", "publish", ".snakemake"))
    rel = f"{OUT}/explore/cube/rep0.parquet"
    shutil.copy(copy / f"{OUT}/explore/cube/rep1.parquet", copy / rel)
    out = copy / CRATE
    with pytest.raises(ReuseError, match=f"changed: {rel}") as exc:
        build_crate(out, outputs=[f"{OUT}/plots/fig5_error.{e}" for e in ("png", "svg", "provenance.json")],
                    lineage=[], config_files=["config/config.yaml"], root=copy, repo=REPO, output_dir=OUT)
    assert "\n" not in str(exc.value) and not out.exists()


def test_publish_is_not_part_of_all(tiny_run):
    assert tiny_run.jobs and not [j for j in tiny_run.jobs if j.startswith("publish:")]


def test_crate_path_and_date_without_a_commit(tmp_path, monkeypatch):
    from reuse.errors import ReuseError
    from reuse.publish.build import crate_path, run_date

    assert crate_path("data") == "data/publish/data.crate.zip"
    assert crate_path("data/hardware-analogue/") == "data/hardware-analogue/publish/hardware-analogue.crate.zip"
    monkeypatch.delenv("SOURCE_DATE_EPOCH", raising=False)
    with pytest.raises(ReuseError, match="SOURCE_DATE_EPOCH"):  # no git repository there: no date of its own
        run_date({"0.1.0+gdeadbeef1234"}, tmp_path)
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "86400")
    assert run_date({"0.1.0+gdeadbeef1234"}, tmp_path) == "1970-01-02T00:00:00+00:00"


def test_two_builds_are_the_same_bytes(published):
    _, crates = published
    assert _sha(_crate(crates, "first")) == _sha(_crate(crates, "second"))


def test_crate_validates_and_a_broken_id_does_not(published, tmp_path):
    from reuse.publish.validate import validate_crate

    _, crates = published
    for profile in ("workflow-run-crate-0.5", "provenance-run-crate-0.5"):
        assert validate_crate(_crate(crates, "first"), profile) == [], profile
    assert validate_crate(_crate(crates, "with_data")) == []

    def break_id(ident):
        def edit(name, data):
            if name != METADATA:
                return data
            meta = json.loads(data)
            for e in meta["@graph"]:
                if e["@id"] == ident:
                    e["@id"] = ident + "-not-there"
            return json.dumps(meta).encode()
        return edit

    for ident, expect in (("Snakefile", "Main Workflow"), ("#rule/explore", "instrument")):
        issues = validate_crate(_rewrite(_crate(crates, "first"), tmp_path / "broken.zip", break_id(ident)))
        assert issues and any(expect in i for i in issues), (ident, issues)


def test_with_data_holds_every_run_file(published):
    work, crates = published
    with zipfile.ZipFile(_crate(crates, "with_data")) as zf:
        for rel, path in outputs(work).items():
            assert zf.read(rel) == path.read_bytes(), rel


@pytest.mark.parametrize("crate", ["first", "with_data"])
def test_provenance_crate_verifies(published, crate):
    work, crates = published
    proc = _cli("--crate", str(_crate(crates, crate)))
    assert proc.returncode == 0, proc.stderr
    proc = _cli("--crate", str(_crate(crates, crate)), "--data", str(work))
    assert proc.returncode == 0, proc.stderr


def _problem_lines(proc) -> list[str]:
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    return [line for line in proc.stderr.splitlines() if line.strip()]


def test_one_tampered_byte_of_a_figure_is_one_line(published, tmp_path):
    _, crates = published

    def flip(name, data):
        return data[:100] + bytes([data[100] ^ 1]) + data[101:] if name == f"{OUT}/plots/fig5_error.png" else data

    lines = _problem_lines(_cli("--crate", str(_rewrite(_crate(crates, "first"), tmp_path / "t.zip", flip))))
    assert len(lines) == 1 and f"{OUT}/plots/fig5_error.png" in lines[0], lines


def test_a_swapped_figure_with_its_hash_edited_is_caught(published, tmp_path):
    """fig6's PNG put in fig5's place, and the crate's own hash of it edited to match: the
    figure's sidecar still names the figure it drew."""
    _, crates = published
    with zipfile.ZipFile(_crate(crates, "first")) as zf:
        other = zf.read(f"{OUT}/plots/fig6_robustness.png")
    sha = hashlib.sha256(other).hexdigest()

    def swap(name, data):
        if name == f"{OUT}/plots/fig5_error.png":
            return other
        if name == METADATA:
            meta = json.loads(data)
            for e in meta["@graph"]:
                if e["@id"] == f"{OUT}/plots/fig5_error.png":
                    e["sha256"], e["contentSize"] = sha, str(len(other))
            return json.dumps(meta).encode()
        return data

    lines = _problem_lines(_cli("--crate", str(_rewrite(_crate(crates, "first"), tmp_path / "s.zip", swap))))
    assert len(lines) == 1 and f"{OUT}/plots/fig5_error.png" in lines[0], lines


def test_a_tampered_run_file_in_the_crate_is_one_line(published, tmp_path):
    _, crates = published
    rel = f"{OUT}/explore/cube/rep0.parquet"

    def flip(name, data):
        return data[:-20] + bytes([data[-20] ^ 1]) + data[-19:] if name == rel else data

    lines = _problem_lines(_cli("--crate", str(_rewrite(_crate(crates, "with_data"), tmp_path / "t.zip", flip))))
    assert len(lines) == 1 and rel in lines[0], lines


@pytest.mark.parametrize("crate", ["first", "with_data"])
def test_a_swapped_run_file_on_disk_is_one_line(published, tmp_path, crate):
    """Another repetition's run copied over a run file of the tree the crate was built from."""
    work, crates = published
    copy = tmp_path / "work"
    shutil.copytree(work / TOP, copy / TOP, ignore=shutil.ignore_patterns("logs", "publish"))
    rel = f"{OUT}/explore/cube/rep0.parquet"
    shutil.copy(copy / f"{OUT}/explore/cube/rep1.parquet", copy / rel)
    lines = _problem_lines(_cli("--crate", str(_crate(crates, crate)), "--data", str(copy)))
    assert len(lines) == 1 and rel in lines[0], lines
    assert _cli("--crate", str(_crate(crates, crate))).returncode == 0  # the crate alone still holds together


def test_not_a_crate_is_one_line(tmp_path):
    bad = tmp_path / "x.crate.zip"
    bad.write_bytes(b"not a zip")
    proc = _cli("--crate", str(bad))
    assert proc.returncode == 2 and proc.stderr.strip().startswith("error: ") and len(proc.stderr.splitlines()) == 1
    assert "x.crate.zip: not a readable zip file" in proc.stderr and "Traceback" not in proc.stderr


def test_a_member_outside_the_crate_or_unlisted_is_one_line(published, tmp_path):
    _, crates = published
    evil = tmp_path / "evil.zip"
    with zipfile.ZipFile(evil, "w") as zf:
        zf.writestr(METADATA, "{}")
        zf.writestr("../outside.txt", "x")
    proc = _cli("--crate", str(evil))
    assert proc.returncode == 2 and "'../outside.txt' is not a plain relative file name" in proc.stderr
    assert len(proc.stderr.splitlines()) == 1 and not (tmp_path.parent / "outside.txt").exists()
    extra = _rewrite(_crate(crates, "first"), tmp_path / "extra.zip", lambda name, data: data)
    with zipfile.ZipFile(extra, "a") as zf:
        zf.writestr(f"{OUT}/plots/extra.png", b"not vouched for")
    lines = _problem_lines(_cli("--crate", str(extra)))
    assert lines == [f"unlisted: {OUT}/plots/extra.png: in the crate, not recorded in {METADATA}"]
