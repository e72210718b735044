"""Hardware runs as inputs: a task with `backend: hardware` takes its explorations from a folder of
recorded run files (here: marker paths replayed with `reuse replay`), which the workflow uses for
TRANSFER, evaluation and plots and never produces."""

import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from reuse.store import runfiles as rf
from reuse.sim.environment import marker_path
from tests.workflow_support import REPO, dry_run_jobs, make_workdir, snakemake

ENV = {**os.environ, "PYTHONPATH": str(REPO)}
BALL = {"shape": "ball", "size_mm": 25.0, "position_mm": [245.0, 0.0], "mass_kg": 0.05}


def _reuse(*args, cwd):
    proc = subprocess.run([sys.executable, "-m", "reuse", *args], cwd=cwd, capture_output=True, text=True, env=ENV)
    assert proc.returncode == 0, proc.stderr
    return proc


def _recorded_run(tmp_path, task_json, seed):
    """A run file as the hybrid setup writes it (backend hardware, one marker path per row): the
    commands and marker paths of a short EXPLORE run, the paths from the arm's kinematics."""
    sim = tmp_path / f"sim{seed}.parquet"
    _reuse("explore", "--task", task_json, "--seed", str(seed), "--n", "30", "--k-boot", "10", "--out", str(sim),
           cwd=tmp_path)
    steps = rf.read_steps(sim)
    for s in steps:
        time_s, _q, tip, _tr = marker_path(s.command)
        s.marker = {"time_s": time_s.tolist(), "x": tip[:, 0].tolist(), "y": tip[:, 1].tolist(),
                    "z": tip[:, 2].tolist()}
    meta = rf.read_run(sim).meta
    raw = tmp_path / f"captured{seed}.parquet"
    rf.write_run(steps, raw, rf.make_metadata("run", "explore", task=meta["task"], params=meta["params"],
                                              seed=seed, backend="hardware"), motor_dim=26, marker_paths=True)
    return sim, raw


@pytest.mark.slow
def test_recorded_runs_feed_transfer_evaluation_and_plots(tmp_path):
    task_json = json.dumps({"name": "ball", **BALL})
    runs = tmp_path / "work" / "recorded" / "ball"
    runs.mkdir(parents=True)
    sim, raw = _recorded_run(tmp_path, task_json, seed=5)
    _reuse("replay", "--run", str(raw), "--task", task_json, "--out", str(runs / "session1.parquet"), cwd=tmp_path)
    replayed = rf.read_run(runs / "session1.parquet")
    assert replayed.meta["backend"] == "hardware" and replayed.meta["kind"] == "replay"
    # the same marker paths in the same scene: the recorded effects are the simulated ones
    np.testing.assert_array_equal(replayed.columns["effects"], rf.read_run(sim).columns["effects"])

    wd = make_workdir(tmp_path / "work", {
        "repetitions": 1,
        "tasks": {"ball": {"backend": "hardware", "runs_dir": "recorded/ball"}},
        "pairs": [{"source": "ball", "target": "cube"}],
        "plots": {"fig4": {"source": "ball", "target": "cube", "repetition": 0},
                  "fig6": {"source": "ball", "target": "cube"},
                  "fig7": {"source": "ball", "target": "cube", "repetition": 0}},
        # the learners and abandon experiments run their own explorations, so they name sim tasks
        "learners": {"pairs": [{"source": "cube", "target": "cube2"}]},
        "abandon": {"similar": [{"source": "cube", "target": "cube"}],
                    "dissimilar": [{"source": "cube", "target": "cube2"}]},
    })
    jobs = dry_run_jobs(wd)
    assert "explore:data/tiny/explore/cube/rep0.parquet" in jobs
    assert not any(j.startswith("explore:data/tiny/explore/ball") for j in jobs)  # never produced
    assert "transfer_bins:data/tiny/transfer/ball/rep0.parquet" in jobs

    snakemake(wd, "all")
    bins = rf.read_bins(wd / "data/tiny/transfer/ball/rep0.parquet")
    hw = "recorded/ball/session1.parquet"
    assert bins.meta["inputs"] == {hw: rf.sha256_file(wd / hw)} and bins.meta["backend"] == "hardware"
    side = json.loads((wd / "data/tiny/plots/fig7_end_positions.provenance.json").read_text())
    assert side["inputs"][0]["path"] == hw and side["inputs"][0]["backend"] == "hardware"
    check = subprocess.run([sys.executable, "-m", "reuse", "provenance", "data/tiny/plots/fig5_error.png"], cwd=wd,
                           capture_output=True, text=True, env=ENV)
    assert check.returncode == 0 and hw in check.stdout and "backend hardware" in check.stdout
    assert dry_run_jobs(wd) == set()

    # a recorded file that goes missing is an error at load time, not a job
    (wd / hw).unlink()
    proc = snakemake(wd, "-n", check=False)
    assert proc.returncode != 0
    assert re.search(r"config error: config/override0\.yaml:\d+: key 'tasks.ball.runs_dir': folder 'recorded/ball' "
                     r"holds 0 run files", proc.stdout + proc.stderr)
