"""The stages and the figures refuse a run put in another's place: its recorded seed is not the
one asked for (`--expect-seed`, a figure's `input_seeds`)."""

import json

import pytest

from reuse.cli import main
from tests.test_provenance import tree  # noqa: F401  (the fixture)


def _seed_error(err, path, expected, found):
    line = err.strip()
    assert line == (f"error: {path}: metadata field 'seed' is {found}, expected {expected} "
                    f"(the seed of the run asked for)"), line


def test_transfer_and_evaluate_refuse_another_seeds_run(tree, capsys):
    src = "data/explore/src.parquet"  # written with seed 3
    assert main(["transfer", "--source", src, "--out", "data/transfer/b2.parquet", "--expect-seed", "4"]) == 2
    _seed_error(capsys.readouterr().err, src, 4, 3)
    assert main(["evaluate", "--task", "cube", "--run", src, "--out", "data/evaluate/e2.parquet",
                 "--n-goals", "5", "--expect-seed", "4"]) == 2
    _seed_error(capsys.readouterr().err, src, 4, 3)
    assert not (tree / "data/transfer/b2.parquet").exists() and not (tree / "data/evaluate/e2.parquet").exists()
    # the run asked for goes through
    assert main(["transfer", "--source", src, "--out", "data/transfer/b2.parquet", "--expect-seed", "3"]) == 0
    assert main(["evaluate", "--task", "cube", "--run", src, "--out", "data/evaluate/e2.parquet",
                 "--n-goals", "5", "--expect-seed", "3"]) == 0


def test_figure_refuses_a_lineage_run_of_another_seed(tree, capsys):
    from reuse.errors import RunFileError
    from reuse.plots.workflow import write_provenance

    args = (["data/plots/fig.png"], "data/plots/f2.provenance.json", ["data/evaluate/re.parquet"])
    # the reuse run is two levels below the figure's input (evaluation -> run): its seed is 3
    with pytest.raises(RunFileError, match=r"^data/reuse/run.parquet: metadata field 'seed' is 3, expected 4 "):
        write_provenance(*args, {"input_seeds": {"data/reuse/run.parquet": 4}})
    assert not (tree / "data/plots/f2.provenance.json").exists()
    write_provenance(*args, {"input_seeds": {"data/reuse/run.parquet": 3, "data/evaluate/re.parquet": 3}})
    rec = json.loads((tree / "data/plots/f2.provenance.json").read_text())
    assert "input_seeds" not in rec["params"]


def test_the_workflow_asks_for_the_config_seeds_and_not_a_recording():
    from reuse.workflow import config as wfconfig
    from reuse.workflow.params import Experiment
    from tests.workflow_support import REPO

    cfg, _ = wfconfig.load([REPO / "config/config.yaml", REPO / "config/tiny.yaml"])
    exp = Experiment(cfg, REPO)
    base = cfg["seeds"]
    assert exp.expect_seed_args("explore", "cube", 1) == ["--expect-seed", str(base["explore"] + 1)]
    assert exp.expect_seed_args("reuse", "cube-ball", 1) == ["--expect-seed", str(base["reuse"] + 1)]
    assert exp.expect_seed_args("explore", "cube", 2, "--expect-source-seed") == ["--expect-source-seed",
                                                                                  str(base["explore"] + 2)]
    label, rep = exp.fig_ref("fig7")
    pair, L = exp.pair[label], exp.layout
    assert dict(exp.input_seeds("fig7")) == {L.explore_run(pair.source, rep): base["explore"] + rep,
                                       L.explore_run(pair.target, rep): base["explore"] + rep,
                                       L.reuse_run(label, rep): base["reuse"] + rep}
    curves = dict(exp.input_seeds("fig5", exp.pairs))
    assert sorted(curves) == sorted(p for paths in exp.curve_inputs(exp.pairs).values() for p in paths)
    assert set(dict(exp.input_seeds("claims", exp.pairs))) > set(curves)
    # a recorded run's seed is the recording's: nothing is asked of it
    L.explore_files[pair.source] = [f"recorded/{pair.source}/rep{r}.parquet" for r in range(exp.reps)]
    assert exp.expect_seed_args("explore", pair.source, rep) == []
    assert L.explore_run(pair.source, rep) not in dict(exp.input_seeds("fig7"))


def test_reuse_refuses_bins_of_another_source_seed(tree, capsys):
    import numpy as np

    from reuse.robot import dmp
    from reuse.store import runfiles as rf
    from tests.test_provenance import _meta

    bins = "data/transfer/b3.parquet"  # made from the source run of seed 3
    mid = dmp.motor_bounds().mean(axis=1)
    rf.write_bins([0, 1], [[0, 0, 1], [1, 0, 1]], [0, 1], np.stack([mid, mid]), bins,
                  _meta("bins", "bins", inputs=["data/explore/src.parquet"]))
    cmd = ["reuse", "--task", "cube", "--bins", bins, "--seed", "5", "--n", "2", "--k-boot", "2",
           "--out", "data/reuse/r2.parquet"]
    assert main([*cmd, "--expect-source-seed", "4"]) == 2
    _seed_error(capsys.readouterr().err, bins, 4, 3)
    assert not (tree / "data/reuse/r2.parquet").exists()
    assert main([*cmd, "--expect-source-seed", "3"]) == 0, capsys.readouterr().err
    assert rf.read_run(tree / "data/reuse/r2.parquet").meta["seed"] == 5
