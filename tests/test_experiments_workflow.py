"""`snakemake learners` and `snakemake abandon` end to end on config/tiny.yaml (one learner pair,
two repetitions, a short abandon window): figures, tables and fragments with provenance, table
rows recomputed from the Parquet files, and the main experiment's runs shared, not redone."""

import json

import numpy as np
import pytest
import yaml

from reuse.store.runfiles import read_evaluation, read_run, sha256_file
from reuse.salience import salient as is_salient
from tests.workflow_support import dry_run_jobs, make_workdir, snakemake

OUTPUTS = ["learners.png", "learners.svg", "learners_claims.md", "learners_claims.json", "learners_results.md",
           "abandon.png", "abandon.svg", "abandon_claims.md", "abandon_claims.json", "abandon_results.md"]

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def done(tmp_path_factory):
    wd = make_workdir(tmp_path_factory.mktemp("experiments"))
    snakemake(wd, "-j2", "learners", "abandon")
    return wd


def _window_mean(path, window):
    ev = read_evaluation(path).columns
    sel = (ev["t"] >= window[0]) & (ev["t"] <= window[1])
    return float(np.mean(ev["error_mean"][sel]))


def test_outputs_exist_with_provenance(done):
    plots = done / "data/tiny/plots"
    for name in OUTPUTS:
        assert (plots / name).stat().st_size > 0, name
    for sidecar, outputs in (("learners.provenance.json", ["learners.png", "learners.svg"]),
                             ("learners_claims.provenance.json", ["learners_claims.md", "learners_results.md"]),
                             ("abandon_claims.provenance.json", ["abandon_claims.json", "abandon_results.md"])):
        record = json.loads((plots / sidecar).read_text())
        text = json.dumps(record)
        for out in outputs:
            assert sha256_file(plots / out) in text, (sidecar, out)
        assert sha256_file(done / "data/tiny/evaluate/explore/ball/rep0.parquet") in text


def test_learner_rows_are_computed_from_the_evaluations(done):
    claims = json.loads((done / "data/tiny/plots/learners_claims.json").read_text())
    window = claims["window"]
    assert [(r["learner"], r["pair"]) for r in claims["rows"]] == [("lwlr-lbfgsb", "cube->ball"),
                                                                   ("nn-mutate", "cube->ball")]
    nn = claims["rows"][1]
    with_ = [_window_mean(done / f"data/tiny/learners/nn-mutate/evaluate/reuse/cube-ball/rep{r}.parquet", window)
             for r in range(2)]
    without = [_window_mean(done / f"data/tiny/learners/nn-mutate/evaluate/explore/ball/rep{r}.parquet", window)
               for r in range(2)]
    assert nn["median_with_mm"] == pytest.approx(np.median(with_))
    assert nn["median_without_mm"] == pytest.approx(np.median(without))
    lw = claims["rows"][0]  # the main learner's rows read the main experiment's evaluations
    assert lw["median_without_mm"] == pytest.approx(np.median(
        [_window_mean(done / f"data/tiny/evaluate/explore/ball/rep{r}.parquet", window) for r in range(2)]))
    run = read_run(done / "data/tiny/learners/nn-mutate/explore/ball/rep0.parquet")
    assert run.meta["params"]["learner"] == "nn-mutate"
    assert "nn-mutate" in (done / "data/tiny/plots/learners_results.md").read_text()


def test_abandon_rows_come_from_the_run_files(done):
    claims = json.loads((done / "data/tiny/plots/abandon_claims.json").read_text())
    rows = {r["pair"]: r for r in claims["rows"]}
    assert set(rows) == {"cube->ball", "cube->cube2"}
    for label, pair in (("cube-ball", "cube->ball"), ("cube-cube2", "cube->cube2")):
        runs = [read_run(done / f"data/tiny/abandon/lwlr-lbfgsb/reuse-abandoning/{label}/rep{r}.parquet") for r in range(2)]
        assert all(run.meta["params"]["abandon"] for run in runs)
        stops = [run.meta["reuse_abandoned_at"] for run in runs]
        assert rows[pair]["stop"]["stopped"] == sum(s is not None for s in stops)
        wasted = [int(((run.columns["strategy"] == "reuse") & ~is_salient(run.columns["effects"][:, 2])).sum())
                  for run in runs]
        assert rows[pair]["wasted_steps_abandoning reuse"] == pytest.approx(np.mean(wasted))
        plain = read_run(done / f"data/tiny/reuse/{label}/rep0.parquet")  # plain reuse: the main experiment's run
        assert not plain.meta["params"]["abandon"] and plain.meta["reuse_abandoned_at"] is None
        salient = sum(int(is_salient(read_run(done / f"data/tiny/explore/cube/rep{r}.parquet").columns["effects"][:, 2]).sum())
                      for r in range(2))
        assert rows[pair]["source_salient_commands"] == salient
        assert rows[pair]["source_salient_commands_reaching_target"] <= salient
        assert rows[pair]["median_mm_no reuse"] == pytest.approx(np.median(
            [_window_mean(done / f"data/tiny/evaluate/explore/{label.split('-')[1]}/rep{r}.parquet", claims["window"])
             for r in range(2)]))


def test_every_salient_cube_command_reaches_the_ball_at_the_same_place(done):
    row = next(r for r in json.loads((done / "data/tiny/plots/abandon_claims.json").read_text())["rows"]
               if r["pair"] == "cube->ball")
    assert row["source_salient_commands_reaching_target"] == row["source_salient_commands"]


def test_the_main_experiment_is_not_disturbed(done):
    """`all` afterwards runs only its own figures: every run the experiments shared is up to date,
    and nothing of the experiments' own folders is part of it."""
    jobs = dry_run_jobs(done, "all")
    assert jobs and not any(j.startswith(("experiment_", "learners", "abandon")) for j in jobs)
    shared = {"reuse_babbling:data/tiny/reuse/cube-ball/rep0.parquet", "explore:data/tiny/explore/ball/rep0.parquet",
              "evaluate_explore:data/tiny/evaluate/explore/cube2/rep1.parquet"}
    assert not jobs & shared
    assert not any("/learners/" in j or "/abandon/" in j for j in jobs)
    assert dry_run_jobs(done, "learners", "abandon") == set()


def _extra(wd, name, override):
    path = wd / "config" / f"extra_{name}.yaml"
    path.write_text(yaml.safe_dump(override))
    return [path.relative_to(wd)]


def test_alpha_reruns_only_its_table(done):
    jobs = dry_run_jobs(done, "learners", "abandon", extra_configs=_extra(done, "alpha", {"abandon": {"alpha": 0.1}}))
    assert jobs == {"abandon_results:data/tiny/plots/abandon.png"}


def test_abandon_window_reruns_the_abandoning_runs_only(done):
    jobs = dry_run_jobs(done, "learners", "abandon",
                        extra_configs=_extra(done, "window", {"reuse": {"abandon": {"window": 4}}}))
    runs = {f"experiment_reuse_babbling:data/tiny/abandon/lwlr-lbfgsb/reuse-abandoning/{p}/rep{r}.parquet"
            for p in ("cube-ball", "cube-cube2") for r in range(2)}
    evals = {j.replace("experiment_reuse_babbling:data/tiny/abandon/lwlr-lbfgsb/",
                       "experiment_evaluate:data/tiny/abandon/lwlr-lbfgsb/evaluate/") for j in runs}
    assert jobs == runs | evals | {"abandon_results:data/tiny/plots/abandon.png"}
    assert dry_run_jobs(done, "all", extra_configs=_extra(done, "window2", {"reuse": {"abandon": {"window": 4}}})) \
        == dry_run_jobs(done, "all")
