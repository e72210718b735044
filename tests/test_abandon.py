"""Abandoning reuse: off by default, stops reuse on a dissimilar target, keeps it on a similar one,
is recorded in the run file and resumes exactly."""

import numpy as np
import pytest

from reuse.exploration.abandon import AbandonRule
from reuse.exploration.explore import ExplorationParams
from reuse.exploration.reuse import ReuseBins, reuse
from reuse.stages.runner import run_to_file
from reuse.store.runfiles import read_run
from tests.test_exploration import FAST, AnalyticEnvironment
from tests.test_resume import CrashingEnvironment, _assert_same_run, _bins

ON = dict(abandon=True, abandon_window=30, abandon_min_salient_fraction=0.1)


def _reuse_steps(steps):
    return [s for s in steps if s.strategy == "reuse"]


def test_rule_counts_only_reuse_steps_and_decides_once():
    rule = AbandonRule(window=4, min_salient_fraction=0.5)
    for t, (strategy, sal) in enumerate([("reuse", 1), ("motor", 0), ("reuse", 0), ("reuse", 0), ("reuse", 0)]):
        rule.observe(t, strategy, np.array([0.0, 0.0, sal]))
    assert rule.stopped_at == 5  # 1 of 4 salient < 0.5: no reuse from t = 5 on
    kept = AbandonRule(window=4, min_salient_fraction=0.5)
    for t, sal in enumerate([1, 0, 1, 0, 0, 0, 0, 0]):  # 2 of the first 4: exactly the fraction, kept
        kept.observe(t, "reuse", np.array([0.0, 0.0, sal]))
    assert kept.stopped_at is None


def test_dissimilar_target_stops_reuse_after_the_window():
    bins = ReuseBins.from_bins(_bins())  # source: contact when x0 > 0.4
    target = AnalyticEnvironment(threshold=0.99, task_name="ball")  # reused commands rarely touch
    p = ExplorationParams(n=200, k_boot=200, p_transfer=0.5, **FAST, **ON)
    from reuse.exploration.explore import Explorer

    ex = Explorer(target, p, np.random.default_rng(4), bins=bins)
    steps = ex.run()
    used = _reuse_steps(steps)
    assert len(used) == 30 and ex.reuse_abandoned_at == used[-1].t + 1
    assert sum(s.effect[2] for s in used) < 3
    # off by default: the same run keeps reusing until the 60 binned commands run out
    plain = reuse(AnalyticEnvironment(threshold=0.99, task_name="ball"), ReuseBins.from_bins(_bins()),
                  ExplorationParams(n=200, k_boot=200, p_transfer=0.5, **FAST), seed=4)
    assert len(_reuse_steps(plain)) == 60
    for s, u in zip(steps[: ex.reuse_abandoned_at], plain):  # identical up to the decision
        np.testing.assert_array_equal(s.command, u.command)


def test_similar_target_keeps_reuse_and_the_run_is_unchanged():
    p_on = ExplorationParams(n=150, k_boot=100, **FAST, **ON)
    on = reuse(AnalyticEnvironment(threshold=0.4, task_name="ball"), ReuseBins.from_bins(_bins()), p_on, seed=6)
    off = reuse(AnalyticEnvironment(threshold=0.4, task_name="ball"), ReuseBins.from_bins(_bins()),
                ExplorationParams(n=150, k_boot=100, **FAST), seed=6)
    assert len(_reuse_steps(on)) > 30
    for s, u in zip(on, off):
        np.testing.assert_array_equal(s.command, u.command)


@pytest.mark.parametrize("crash_at", [20, 90])  # before and after the decision
def test_the_decision_resumes_exactly_and_is_in_the_metadata(tmp_path, crash_at):
    params = ExplorationParams(n=120, k_boot=120, p_transfer=0.7, **FAST, **ON)
    out = tmp_path / "reuse.parquet"
    with pytest.raises(KeyboardInterrupt):
        run_to_file("reuse", CrashingEnvironment(crash_at, threshold=0.99, task_name="ball"), params, 5, out,
                    bins=ReuseBins.from_bins(_bins()), progress=False, fsync=False)
    run_to_file("reuse", AnalyticEnvironment(threshold=0.99, task_name="ball"), params, 5, out,
                bins=ReuseBins.from_bins(_bins()), resume=True, progress=False)
    whole = tmp_path / "whole.parquet"
    run_to_file("reuse", AnalyticEnvironment(threshold=0.99, task_name="ball"), params, 5, whole,
                bins=ReuseBins.from_bins(_bins()), progress=False)
    _assert_same_run(out, whole)
    run = read_run(out)
    stopped = run.meta["reuse_abandoned_at"]
    reused = np.flatnonzero(run.columns["strategy"] == "reuse")
    assert stopped == reused[29] + 1 and len(reused) == 30
    assert (stopped < crash_at) == (crash_at == 90)  # decided before the crash, or after the resume
    assert read_run(whole).meta["reuse_abandoned_at"] == stopped
    assert run.meta["params"]["abandon"] is True


def test_never_abandoned_is_null_and_explore_runs_have_no_such_key(tmp_path):
    out = run_to_file("reuse", AnalyticEnvironment(task_name="ball"), ExplorationParams(n=40, k_boot=40), 1,
                      tmp_path / "r.parquet", bins=ReuseBins.from_bins(_bins()), progress=False)
    assert read_run(out).meta["reuse_abandoned_at"] is None
    ex = run_to_file("explore", AnalyticEnvironment(), ExplorationParams(n=10, k_boot=10), 1,
                     tmp_path / "e.parquet", progress=False)
    meta = read_run(ex).meta
    assert "reuse_abandoned_at" not in meta and "abandon" not in meta["params"]
