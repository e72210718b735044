"""On the tiny workflow's real files: a run replaced by hand with another repetition's is caught by
`reuse provenance` even when the figure's sidecar is edited to vouch for it, and the workflow's
stages refuse to consume it."""

import json
import shutil
import subprocess
import sys

from reuse.store.runfiles import sha256_file
from tests.workflow_support import REPO, snakemake

RUN, OTHER = "data/tiny/reuse/cube-ball/rep0.parquet", "data/tiny/reuse/cube-ball/rep1.parquet"
SOURCE, OTHER_SOURCE = "data/tiny/explore/cube/rep0.parquet", "data/tiny/explore/cube/rep1.parquet"
BINS, OTHER_BINS = "data/tiny/transfer/ball/rep0.parquet", "data/tiny/transfer/ball/rep1.parquet"


def _provenance(wd, figure):
    return subprocess.run([sys.executable, "-m", "reuse", "provenance", figure], cwd=wd, capture_output=True,
                          text=True, env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})


def _nodes(node):
    yield node
    for child in node.get("inputs", ()):
        yield from _nodes(child)


def test_swapped_run_behind_a_forged_sidecar_is_named(tiny_run, tmp_path):
    wd = tmp_path / "wd"
    shutil.copytree(tiny_run.path / "data", wd / "data")
    shutil.copyfile(wd / OTHER, wd / RUN)
    side = wd / "data/tiny/plots/fig5_error.provenance.json"
    rec = json.loads(side.read_text())
    sha = sha256_file(wd / RUN)
    for node in (n for top in rec["inputs"] for n in _nodes(top)):
        if node["path"] == RUN:
            node["sha256"] = node["recorded_sha256"] = sha
    side.write_text(json.dumps(rec))
    proc = _provenance(wd, "data/tiny/plots/fig5_error.png")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert f"stale: {RUN}: " in proc.stderr
    assert "but data/tiny/evaluate/reuse/cube-ball/rep0.parquet records" in proc.stderr
    assert "all hashes verified" not in proc.stdout


def test_workflow_refuses_a_run_of_another_seed(tiny_run, tmp_path):
    wd = tiny_run.copy(tmp_path / "wd")
    shutil.copyfile(wd / OTHER_SOURCE, wd / SOURCE)  # seed 1 where seed 0 belongs (newer: its consumers rerun)
    shutil.copyfile(wd / OTHER_BINS, wd / BINS)  # and bins of the source run of seed 1
    # only the consumers may run (the swapped files are never remade, whatever else changed)
    bins, evaluation = "data/tiny/transfer/cube/rep0.parquet", "data/tiny/evaluate/explore/cube/rep0.parquet"
    proc = snakemake(wd, "--allowed-rules", "transfer_bins", "evaluate_explore", "reuse_babbling", "--keep-going",
                     "-j2", bins, evaluation, "data/tiny/reuse/ball-cube/rep0.parquet", check=False)
    assert proc.returncode != 0, proc.stdout[-2000:]
    expected = f"error: {SOURCE}: metadata field 'seed' is 1, expected 0 (the seed of the run asked for)"
    for log in ("data/tiny/logs/transfer/cube/rep0.log", "data/tiny/logs/evaluate/explore/cube/rep0.log"):
        assert (wd / log).read_text().strip() == expected, log
    assert not (wd / bins).exists() and not (wd / evaluation).exists()  # the failed jobs' outputs are gone
    assert (wd / "data/tiny/logs/reuse/ball-cube/rep0.log").read_text().strip() == (
        f"error: {BINS}: metadata field 'seed' is 1, expected 0 (the seed of the run asked for)")
    assert not (wd / "data/tiny/reuse/ball-cube/rep0.parquet").exists()


def test_figure_refuses_an_evaluation_of_another_seed(tiny_run, tmp_path):
    wd = tiny_run.copy(tmp_path / "wd")
    swapped = "data/tiny/evaluate/explore/ball/rep0.parquet"
    shutil.copyfile(wd / "data/tiny/evaluate/explore/ball/rep1.parquet", wd / swapped)  # the evaluation of seed 1
    figure = "data/tiny/plots/fig5_error.png"
    proc = snakemake(wd, "--allowed-rules", "fig5", "-j1", figure, check=False)
    assert proc.returncode != 0, proc.stdout[-2000:]
    log = (wd / "data/tiny/logs/plots/fig5.log").read_text()
    assert f"{swapped}: metadata field 'seed' is 1, expected 0 (the seed of the run asked for)" in log, log
    assert not (wd / figure).exists() and not (wd / "data/tiny/plots/fig5_error.provenance.json").exists()
