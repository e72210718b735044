"""The `sweep:` section: a full p_transfer x K_boot x grid space under Paramspace-style paths,
and the summary figure of the early-error advantage over seeds."""

import csv
import itertools
import json
import os
import shlex
import subprocess
import sys

import pytest

from tests.workflow_support import REPO, dry_run_jobs, make_workdir, snakemake

ISSUE_SWEEP = {"enabled": True, "repetitions": 2, "pairs": [{"source": "cube", "target": "ball"}],
               "p_transfer": [0.25, 0.5, 1.0], "k_boot": [100, 300], "grid": [10, 20, 40]}


def test_sweep_expands_into_paramspace_paths(tmp_path):
    # interactions = 1000 so that K_boot = 300 is allowed
    wd = make_workdir(tmp_path, {"interactions": 1000, "explore": {"k_boot": 300}, "sweep": ISSUE_SWEEP})
    jobs = {j for j in dry_run_jobs(wd, "sweep")}
    points = list(itertools.product((0.25, 0.5, 1.0), (100, 300), (10, 20, 40)))
    expected = {f"sweep_reuse_babbling:data/tiny/sweep/reuse/cube-ball/p_transfer~{p}/k_boot~{k}/grid~{g}/rep{r}.parquet"
                for p, k, g in points for r in (0, 1)}
    expected |= {f"sweep_evaluate_reuse:data/tiny/sweep/evaluate/reuse/cube-ball/p_transfer~{p}/k_boot~{k}/grid~{g}/"
                 f"rep{r}.parquet" for p, k, g in points for r in (0, 1)}
    kg = list(itertools.product((100, 300), (10, 20, 40)))
    expected |= {f"sweep_explore:data/tiny/sweep/explore/{t}/k_boot~{k}/grid~{g}/rep{r}.parquet"
                 for t in ("cube", "ball") for k, g in kg for r in (0, 1)}
    expected |= {f"sweep_transfer_bins:data/tiny/sweep/transfer/cube/k_boot~{k}/grid~{g}/rep{r}.parquet"
                 for k, g in kg for r in (0, 1)}
    expected |= {f"sweep_evaluate_explore:data/tiny/sweep/evaluate/explore/ball/k_boot~{k}/grid~{g}/rep{r}.parquet"
                 for k, g in kg for r in (0, 1)}
    expected.add("sweep_summary:data/tiny/sweep/plots/sweep_summary.png")
    assert jobs == expected
    # enabled, it is part of `all`; the main experiment's jobs do not change
    assert expected <= dry_run_jobs(wd)
    p = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(wd), "-n", "-p",
                        "data/tiny/sweep/reuse/cube-ball/p_transfer~0.25/k_boot~100/grid~40/rep1.parquet",
                        "--configfile", "config/tiny.yaml", "config/override0.yaml"],
                       cwd=wd, capture_output=True, text=True)
    cmd = next(line for line in p.stdout.splitlines() if "reuse reuse" in line)
    assert "--p-transfer 0.25" in cmd and "--k-boot 100" in cmd and "--grid-cells 40" in cmd and "--seed 1001" in cmd
    args = shlex.split(cmd[cmd.index("python -m reuse"):])  # paths are shell-quoted ('~' is not a safe character)
    assert args[args.index("--bins") + 1].endswith("/sweep/transfer/cube/k_boot~100/grid~40/rep1.parquet")


@pytest.mark.slow
def test_tiny_sweep_summary(tmp_path):
    # two values of one parameter, one seed: 9 jobs (the figure's seed spread is in test_plots)
    wd = make_workdir(tmp_path, {"sweep": {"p_transfer": [0.5, 1.0], "k_boot": [10], "grid": [10]}})
    snakemake(wd, "sweep")
    rows = list(csv.DictReader(open(wd / "data/tiny/sweep/plots/sweep_summary.csv")))
    assert sorted((r["p_transfer"], r["k_boot"], r["grid"]) for r in rows) == [("0.5", "10", "10"), ("1", "10", "10")]
    for r in rows:
        assert float(r["advantage_mm"]) == pytest.approx(float(r["early_error_without_mm"]) -
                                                         float(r["early_error_with_mm"]), abs=1e-3)
    side = json.loads((wd / "data/tiny/sweep/plots/sweep_summary.provenance.json").read_text())
    assert len(side["inputs"]) == 2 + 1  # reuse evaluations + the baseline
    check = subprocess.run([sys.executable, "-m", "reuse", "provenance", "data/tiny/sweep/plots/sweep_summary.png"],
                           cwd=wd, capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert check.returncode == 0, check.stderr
    assert "p_transfer~1.0/k_boot~10/grid~10" in check.stdout
