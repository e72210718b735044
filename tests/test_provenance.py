"""Figure sidecars: full lineage with sha256 per file, and `reuse provenance` naming what changed."""

import json
import shutil

import numpy as np
import pytest

from reuse.store import provenance
from reuse.store import runfiles as rf
from reuse.cli import main
from reuse.plots.workflow import write_provenance
from reuse.sim.task import load_tasks


def _steps(n, seed):
    rng = np.random.default_rng(seed)
    return [rf.Step(t=t, strategy="motor", command=rng.uniform(-400, 400, 26),
                    effect=np.array([rng.normal(), rng.normal(), 1.0]), truncated=False) for t in range(n)]


def _meta(schema, kind, inputs=(), **extra):
    return rf.make_metadata(schema, kind, task=load_tasks()["cube"].to_dict(), params={"n": 5}, seed=3,
                            backend="sim", inputs=inputs, **extra)


def _eval(path, run):
    rf.write_evaluation([1, 2], [9.0, 8.0], [9.0, 8.0], [0.0, 1.0], path,
                        _meta("evaluation", "evaluation", inputs=[run], test_goals=[[0, 0, 1]]))


@pytest.fixture
def tree(tmp_path, monkeypatch):
    """source run -> bins -> reuse run -> evaluation, plus EXPLORE's evaluation, then a figure."""
    monkeypatch.chdir(tmp_path)
    for d in ("data/explore", "data/transfer", "data/reuse", "data/evaluate", "data/plots"):
        (tmp_path / d).mkdir(parents=True)
    rf.write_run(_steps(5, 0), "data/explore/src.parquet", _meta("run", "explore"), 26)
    rf.write_bins([0, 0, 1, 1, 2], [[0, 0, 1]] * 5, [0, 1, 2, 3, 4], np.zeros((5, 26)),
                  "data/transfer/bins.parquet", _meta("bins", "bins", inputs=["data/explore/src.parquet"]))
    rf.write_run(_steps(5, 1), "data/reuse/run.parquet", _meta("run", "reuse", inputs=["data/transfer/bins.parquet"]), 26)
    _eval("data/evaluate/re.parquet", "data/reuse/run.parquet")
    _eval("data/evaluate/ex.parquet", "data/explore/src.parquet")
    png, svg = "data/plots/fig.png", "data/plots/fig.svg"
    (tmp_path / png).write_bytes(b"png")
    (tmp_path / svg).write_bytes(b"svg")
    write_provenance([png, svg], "data/plots/fig.provenance.json", ["data/evaluate/re.parquet", "data/evaluate/ex.parquet"],
                     {"config_hash": "c0ffee", "pipeline_hash": "abc", "stage_hash": "p1", "stage_hashes": '{"explore": "e1"}',
                      "style": "whitegrid", "reuse_labels": [["cube", "ball", 0]]})
    return tmp_path


def test_sidecar_holds_the_whole_chain_with_hashes(tree):
    rec = json.loads((tree / "data/plots/fig.provenance.json").read_text())
    assert rec["schema"] == "provenance" and rec["config_hash"] == "c0ffee" and rec["pipeline_hash"] == "abc"
    assert rec["stage_hashes"] == {"explore": "e1"} and rec["params"]["style"] == "whitegrid"
    assert "reuse_labels" not in rec["params"]
    assert rec["packages"]["numpy"] == np.__version__ and rec["packages"]["reuse"]
    assert [f["path"] for f in rec["figures"]] == ["data/plots/fig.png", "data/plots/fig.svg"]
    ev = rec["inputs"][0]
    run = ev["inputs"][0]
    bins = run["inputs"][0]
    src = bins["inputs"][0]
    assert (ev["kind"], run["kind"], bins["kind"], src["kind"]) == ("evaluation", "reuse", "bins", "explore")
    assert src["path"] == "data/explore/src.parquet" and src["sha256"] == rf.sha256_file(tree / src["path"])
    assert src["recorded_sha256"] == src["sha256"] and src["task"] == "cube" and src["seed"] == 3
    assert run["params"] == {"n": 5}


def test_cli_verifies_and_prints_tree(tree, capsys):
    assert main(["provenance", "data/plots/fig.png"]) == 0
    out = capsys.readouterr().out
    assert "all hashes verified" in out
    for name in ("data/evaluate/re.parquet", "data/reuse/run.parquet", "data/transfer/bins.parquet",
                 "data/explore/src.parquet"):
        assert name in out
    assert "\u2514\u2500 " in out and "[ok]" in out and "CHANGED" not in out


def test_changed_source_run_is_named_and_exit_is_nonzero(tree, capsys):
    rf.write_run(_steps(5, 99), "data/explore/src.parquet", _meta("run", "explore"), 26)
    assert main(["provenance", "data/plots/fig.provenance.json"]) == 1
    cap = capsys.readouterr()
    assert "changed: data/explore/src.parquet" in cap.err
    assert "changed: data/reuse/run.parquet" not in cap.err  # only what changed is named
    assert "[CHANGED]" in cap.out


def test_missing_and_figure_changes(tree, capsys):
    (tree / "data/transfer/bins.parquet").unlink()
    (tree / "data/plots/fig.svg").write_bytes(b"other")
    assert main(["provenance", "data/plots/fig.png"]) == 1
    err = capsys.readouterr().err
    assert "missing: data/transfer/bins.parquet" in err and "changed: data/plots/fig.svg" in err


def test_stale_link_drawn_from_an_outdated_chain(tree):
    # the source run changes after the bins were made, and the figure is (wrongly) redrawn
    rf.write_run(_steps(5, 7), "data/explore/src.parquet", _meta("run", "explore"), 26)
    write_provenance(["data/plots/fig.png"], "data/plots/fig.provenance.json", ["data/evaluate/re.parquet"],
                     {"config_hash": "c", "pipeline_hash": "a"})
    _tree, problems = provenance.check_file("data/plots/fig.png")
    assert [(p.what, p.path) for p in problems] == [("stale", "data/explore/src.parquet")]
    assert problems[0].chain[0] == "data/transfer/bins.parquet"


def test_moved_tree_still_verifies(tree, tmp_path_factory, monkeypatch):
    moved = tmp_path_factory.mktemp("moved") / "copy"
    shutil.copytree(tree, moved)
    monkeypatch.chdir(tmp_path_factory.mktemp("elsewhere"))
    _tree, problems = provenance.check_file(moved / "data/plots/fig.png")
    assert problems == []


def test_bad_sidecar_is_a_one_line_error(tree, capsys):
    (tree / "data/plots/bad.provenance.json").write_text('{"schema": "nope"}')
    assert main(["provenance", "data/plots/bad.png"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "schema" in err and "\n" not in err
    assert main(["provenance", "data/plots/none.png"]) == 2
    assert "no provenance sidecar" in capsys.readouterr().err
