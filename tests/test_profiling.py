"""Opt-in CPU accounting (REUSE_PROFILE_DIR): exclusive categories, one JSON per CLI process."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

from reuse import profiling

ROOT = Path(__file__).resolve().parent.parent


def _spin(seconds):
    end = time.process_time() + seconds
    while time.process_time() < end:
        pass


def test_nested_categories_are_exclusive(monkeypatch):
    monkeypatch.setattr(profiling, "_totals", dict.fromkeys(profiling.CATEGORIES, 0.0))
    with profiling._Timer("episode"):
        _spin(0.02)
        with profiling._Timer("imports"):
            _spin(0.03)
    totals = profiling._totals
    assert 0.03 <= totals["imports"] < 0.045
    assert 0.02 <= totals["episode"] < 0.035  # the nested import is not charged twice


def test_off_by_default_costs_nothing():
    if profiling.ENABLED:  # the suite itself runs under a profile: nothing to check here
        return
    assert profiling.timed("episode") is profiling.timed("inverse")  # one shared no-op

    def f():
        return 1
    assert profiling.timed_function("episode")(f) is f


def _explore(tmp_path, env):
    cmd = [sys.executable, "-m", "reuse", "explore", "--task", "cube", "--seed", "0", "--n", "4",
           "--k-boot", "4", "--out", str(tmp_path / "run.parquet")]
    subprocess.run(cmd, cwd=tmp_path, env=env, check=True, capture_output=True)


def test_each_cli_process_writes_its_categories(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT), profiling.ENV: str(tmp_path / "profile")}
    _explore(tmp_path, env)
    (record,) = [json.loads(p.read_text()) for p in (tmp_path / "profile").iterdir()]
    assert record["argv"][0] == "explore"
    cats = record["categories"]
    assert set(cats) == set(profiling.CATEGORIES)
    assert abs(sum(cats.values()) - record["cpu_s"]) < 1e-6
    assert cats["episode"] > 0 and cats["parquet_io"] > 0 and cats["imports"] > cats["startup"] > 0


def test_nothing_is_written_without_the_variable(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != profiling.ENV}
    _explore(tmp_path, {**env, "PYTHONPATH": str(ROOT)})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.parquet"]
