"""The hardware-analogue config end to end on a tiny budget: the claims rule writes every row, one
row recomputed by hand from the Parquet files agrees, and `reuse results` assembles the page."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml
from scipy import stats

from reuse.sim.task import load_tasks
from tests.workflow_support import REPO, SNAKEFILE

OUT = Path("data/tiny-hardware-analogue")  # its output_dir
CONFIGS = ["config/hardware-analogue.yaml", "config/tiny-hardware-analogue.yaml", "config/override0.yaml"]
# the two cross pairs are enough for every claim; the self pairs only add runs
CROSS = {"pairs": [{"source": "cube45", "target": "ball45"}, {"source": "ball45", "target": "cube45"}]}


def test_hardware_analogue_config():
    """The 45 mm objects of config/tasks.yaml unchanged, n = 700, the four pairs, its own folder."""
    cfg = yaml.safe_load((REPO / "config/hardware-analogue.yaml").read_text())
    assert cfg["tasks"] == {"cube45": {}, "ball45": {}}  # config/tasks.yaml's definitions
    assert {load_tasks()[t].size_mm for t in cfg["tasks"]} == {45.0}
    assert cfg["output_dir"] != "data" and cfg["interactions"] == 700 and cfg["repetitions"] == 10
    assert {(p["source"], p["target"]) for p in cfg["pairs"]} == {
        ("cube45", "ball45"), ("ball45", "cube45"), ("cube45", "cube45"), ("ball45", "ball45")}


@pytest.fixture(scope="module")
def hw(tmp_path_factory):
    wd = tmp_path_factory.mktemp("hw")
    (wd / "config").mkdir()
    for name in ("config.yaml", "hardware-analogue.yaml", "tiny-hardware-analogue.yaml"):
        (wd / "config" / name).write_text((REPO / "config" / name).read_text())
    (wd / "config/override0.yaml").write_text(yaml.safe_dump(CROSS))
    cmd = [sys.executable, "-m", "snakemake", "-s", str(SNAKEFILE), "-d", str(wd), "-j2", "all",
           "--workflow-profile", str(REPO / "workflow/profiles/default"), "--configfile", *CONFIGS]
    proc = subprocess.run(cmd, cwd=wd, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-4000:]
    return wd


def _config(wd):
    cfg = {}
    for name in ["config/config.yaml"] + CONFIGS:
        for key, value in yaml.safe_load((wd / name).read_text()).items():
            cfg[key] = {**cfg[key], **value} if isinstance(value, dict) and key in cfg else value
    return cfg


@pytest.mark.slow
def test_claims_rule_writes_every_row(hw):
    claims = json.loads((hw / OUT / "plots/claims.json").read_text())
    rows = {(r["id"], r["subject"]): r for r in claims["rows"]}
    assert {cid for cid, _ in rows} == {f"C{i}" for i in range(1, 8)}
    assert rows[("C4", "dissimilar pair")]["status"] == "not in this config"  # both objects at one place
    for key in [("C1", "cube45 \u2192 ball45"), ("C2", "ball45 \u2192 cube45"), ("C3", "ball45 \u2192 cube45"),
                ("C3", "cube45 \u2192 ball45"), ("C5", "ball45"), ("C6", "ball45"), ("C7", "cube45 \u2192 ball45")]:
        assert key in rows, key
    for r in claims["rows"]:
        assert r["status"] in ("holds", "does not hold", "not in this config", "not measurable")
        assert r["paper"] and r["where"] and r["statistic"] and r["threshold"]
        assert (r["holds"] is None) == (r["status"] not in ("holds", "does not hold"))
    text = (hw / OUT / "plots/claims.md").read_text()
    assert all(f"| {cid} | {subject} |" in text for cid, subject in rows)
    fragment = (hw / OUT / "plots/results.md").read_text()
    assert "### Claims" in fragment and "![" in fragment and "n = 60 interactions per run, 2 repetitions" in fragment


@pytest.mark.slow
def test_one_row_recomputed_by_hand_from_the_parquet_files(hw):
    """C1 (early error, cube45 -> ball45) and C6 (goal contact on ball45), straight from Parquet."""
    cfg = _config(hw)
    t0, t1 = cfg["plots"]["early_window"]
    claims = json.loads((hw / OUT / "plots/claims.json").read_text())
    rows = {(r["id"], r["subject"]): r for r in claims["rows"]}

    def early(path):
        table = pq.read_table(path, columns=["t", "error_mean"]).to_pydict()
        t, e = np.array(table["t"]), np.array(table["error_mean"])
        return e[(t >= t0) & (t <= t1)].mean()

    reps = range(cfg["repetitions"])
    with_ = [early(hw / OUT / f"evaluate/reuse/cube45-ball45/rep{r}.parquet") for r in reps]
    without = [early(hw / OUT / f"evaluate/explore/ball45/rep{r}.parquet") for r in reps]
    c1 = rows[("C1", "cube45 \u2192 ball45")]
    assert c1["values"]["with_mm"]["median"] == pytest.approx(np.median(with_))
    assert c1["values"]["without_mm"]["median"] == pytest.approx(np.median(without))
    assert c1["values"]["without_mm"]["q3"] == pytest.approx(np.percentile(without, 75))
    assert c1["p_value"] == pytest.approx(stats.mannwhitneyu(with_, without, alternative="less").pvalue)
    # two runs a side: the exact test's smallest p is 1/6, so the row gives the p but no verdict
    assert len(reps) == 2 and c1["status"] == "not measurable" and c1["holds"] is None
    assert "too few repetitions (2 with reuse, 2 without)" in c1["reason"]

    salient = total = 0
    for r in reps:
        run = pq.read_table(hw / OUT / f"explore/ball45/rep{r}.parquet", columns=["strategy", "saliency"]).to_pydict()
        goal = [s for k, s in zip(run["strategy"], run["saliency"]) if k in ("goal-random", "goal-cell")]
        salient, total = salient + sum(s > 0.5 for s in goal), total + len(goal)
    c6 = rows[("C6", "ball45")]
    assert (c6["values"]["salient"], c6["values"]["total"]) == (salient, total) and total > 0
    assert c6["holds"] == (salient / total > 0.85 and c6["values"]["per_repetition"]["median"] > 0.85)


@pytest.mark.slow
def test_results_page_from_the_fragment(hw):
    out = hw / "docs/results.md"
    proc = subprocess.run([sys.executable, "-m", "reuse", "results", "--out", str(out),
                           f"hardware-analogue={hw / OUT / 'plots/results.md'}", f"later={hw / 'nothing.md'}"],
                          capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    page = out.read_text()
    assert "## hardware-analogue" in page and "### Claims" in page and "## later" in page
    assert "](results/hardware-analogue/fig5_error.png)" in page
    assert (hw / "docs/results/hardware-analogue/fig7_end_positions.png").read_bytes()[:4] == b"\x89PNG"
