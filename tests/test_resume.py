"""Resume: a run killed with SIGKILL continues from its journal and equals an uninterrupted run."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from reuse.errors import RunFileError
from reuse.exploration.explore import ExplorationParams
from reuse.exploration.reuse import ReuseBins
from reuse.stages.runner import run_to_file
from reuse.exploration.transfer import transfer_bins
from reuse.store.journal import journal_path
from reuse.store.runfiles import read_run
from tests.test_exploration import AnalyticEnvironment

ROOT = Path(__file__).resolve().parent.parent


def _rows(path):
    t = pq.read_table(path)
    return t.replace_schema_metadata(None), json.loads(t.schema.metadata[b"reuse"])


def _assert_same_run(a, b):
    ta, ma = _rows(a)
    tb, mb = _rows(b)
    assert ta.equals(tb)
    for key in ("params", "seed", "task", "backend", "kind", "inputs"):
        assert ma[key] == mb[key], key


@pytest.mark.slow
def test_sigkill_midway_then_resume_equals_an_uninterrupted_run(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1"}
    args = [sys.executable, "-m", "reuse", "explore", "--task", "cube", "--seed", "21", "--n", "90",
            "--k-boot", "40"]
    killed = tmp_path / "killed.parquet"
    journal = journal_path(killed)
    proc = subprocess.Popen(args + ["--out", str(killed)], env=env, cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    lines = 0
    while time.monotonic() < deadline and proc.poll() is None:
        if journal.exists():
            lines = journal.read_bytes().count(b"\n")
            if lines >= 55:  # header + 54 steps: well into goal babbling
                break
        time.sleep(0.01)
    assert proc.poll() is None, "the run ended before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not killed.exists() and journal.exists()
    done = journal.read_bytes().count(b"\n") - 1
    assert 40 <= done < 90
    subprocess.run(args + ["--out", str(killed), "--resume"], env=env, cwd=ROOT, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    assert not journal.exists()  # removed once the run file is written
    whole = tmp_path / "whole.parquet"
    subprocess.run(args + ["--out", str(whole)], env=env, cwd=ROOT, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _assert_same_run(killed, whole)


class CrashingEnvironment(AnalyticEnvironment):
    """Dies (like a kill) on its `crash_at`-th execution."""

    def __init__(self, crash_at, **kw):
        super().__init__(**kw)
        self.crash_at = crash_at

    def execute(self, command, record=False):
        if self.calls + 1 == self.crash_at:
            raise KeyboardInterrupt
        return super().execute(command, record)


def _bins():
    env = AnalyticEnvironment(threshold=0.4)
    rng = np.random.default_rng(0)
    X = rng.uniform(env.motor_bounds[:, 0], env.motor_bounds[:, 1], size=(60, 26))
    Y = np.array([env.execute(x).effect for x in X])
    return transfer_bins(X, Y, env.sensory_bounds, (20, 20, 2))


@pytest.mark.parametrize("crash_at", [1, 37, 70])
def test_reuse_resumes_bins_models_and_generator(tmp_path, crash_at):
    params = ExplorationParams(n=80, k_boot=30, p_transfer=0.7, inverse_maxiter=50)
    out = tmp_path / "reuse.parquet"
    with pytest.raises(KeyboardInterrupt):
        run_to_file("reuse", CrashingEnvironment(crash_at, task_name="ball"), params, 5, out,
                    bins=ReuseBins.from_bins(_bins()), progress=False, fsync=False)
    assert journal_path(out).exists() and not out.exists()
    run_to_file("reuse", AnalyticEnvironment(task_name="ball"), params, 5, out,
                bins=ReuseBins.from_bins(_bins()), resume=True, progress=False)
    whole = tmp_path / "whole.parquet"
    run_to_file("reuse", AnalyticEnvironment(task_name="ball"), params, 5, whole,
                bins=ReuseBins.from_bins(_bins()), progress=False)
    _assert_same_run(out, whole)
    assert (read_run(out).columns["strategy"] == "reuse").sum() > 10


def test_a_torn_last_line_is_dropped_and_redone(tmp_path):
    params = ExplorationParams(n=50, k_boot=20, inverse_maxiter=50)
    out = tmp_path / "run.parquet"
    with pytest.raises(KeyboardInterrupt):
        run_to_file("explore", CrashingEnvironment(33), params, 8, out, progress=False, fsync=False)
    j = journal_path(out)
    data = j.read_bytes()
    j.write_bytes(data[:-40])  # the kill cut the last line in half
    run_to_file("explore", AnalyticEnvironment(), params, 8, out, resume=True, progress=False)
    whole = tmp_path / "whole.parquet"
    run_to_file("explore", AnalyticEnvironment(), params, 8, whole, progress=False)
    _assert_same_run(out, whole)


def test_resume_refuses_a_journal_of_another_run(tmp_path):
    params = ExplorationParams(n=30, k_boot=30)
    out = tmp_path / "run.parquet"
    with pytest.raises(KeyboardInterrupt):
        run_to_file("explore", CrashingEnvironment(10), params, 8, out, progress=False, fsync=False)
    with pytest.raises(RunFileError, match=r"run.parquet.journal: journal field 'seed' is 8, expected 9"):
        run_to_file("explore", AnalyticEnvironment(), params, 9, out, resume=True, progress=False)
    with pytest.raises(RunFileError, match="journal field 'params'"):
        run_to_file("explore", AnalyticEnvironment(), ExplorationParams(n=31, k_boot=30), 8, out,
                    resume=True, progress=False)
    # without --resume the journal is simply started afresh
    run_to_file("explore", AnalyticEnvironment(), params, 9, out, progress=False)
    assert read_run(out).meta["seed"] == 9
