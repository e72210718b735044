"""SIGKILL in the middle of `snakemake all`: no partial Parquet file is ever left where a rule
reads it, and after `--unlock` the rerun finishes with a consistent lineage."""

import os
import signal
import subprocess
import sys
import time

import pytest

from reuse.store.runfiles import read_bins, read_evaluation, read_run
from tests.workflow_support import MICRO, REPO, SNAKEFILE, configfiles, dry_run_jobs, make_workdir, snakemake

READERS = {"explore": read_run, "reuse": read_run, "transfer": read_bins, "evaluate": read_evaluation}


def _check_parquet(wd):
    """Every visible Parquet file under data/tiny/ passes its stage's validating reader."""
    checked = 0
    for path in wd.glob("data/tiny/**/*.parquet"):
        stage = path.relative_to(wd / "data/tiny").parts[0]
        if stage in READERS and not path.name.startswith("."):
            READERS[stage](path)
            checked += 1
    return checked


@pytest.mark.slow
def test_sigkill_mid_run_then_rerun_finishes(tmp_path):
    wd = make_workdir(tmp_path, MICRO)
    cmd = [sys.executable, "-m", "snakemake", "-s", str(SNAKEFILE), "-d", str(wd), "all",
           "--workflow-profile", str(REPO / "workflow/profiles/default"), "--configfile", *configfiles(wd)]
    # its own session: one SIGKILL takes Snakemake and its running jobs down, like a lost node
    proc = subprocess.Popen(cmd, cwd=wd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.monotonic() + 300
    running = wd / "data/tiny/logs/reuse/cube-ball/rep0.log"
    while not running.exists():  # the reuse job has started: its exploration and bins are done
        assert proc.poll() is None, "snakemake ended before the kill"
        assert time.monotonic() < deadline
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # at once, the whole process group
    proc.wait()
    assert not (wd / "data/tiny/plots/fig5_error.png").exists()
    # what exists is whole: at least the reuse job's inputs; the other exploration (ball), run
    # beside them, may or may not have ended by then
    assert (wd / "data/tiny/explore/cube/rep0.parquet").exists() and (wd / "data/tiny/transfer/cube/rep0.parquet").exists()
    assert _check_parquet(wd) >= 2
    assert not (wd / "data/tiny/reuse/cube-ball/rep0.parquet").exists()  # the killed job left no output

    snakemake(wd, "--unlock")  # the killed run's lock (the documented recovery step)
    snakemake(wd, "all")
    assert _check_parquet(wd) == 2 + 1 + 1 + 2  # explore x2, bins, reuse, evaluations x2
    assert dry_run_jobs(wd) == set()
    for fig in ("fig4_reused_command", "fig5_error", "fig6_robustness", "fig7_end_positions", "coverage"):
        check = subprocess.run([sys.executable, "-m", "reuse", "provenance", f"data/tiny/plots/{fig}.png"], cwd=wd,
                               capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(REPO)})
        assert check.returncode == 0, check.stderr
