"""Snakemake's job-rate timers are cancelled at the end of a run (reuse/workflow/timers.py)."""

import subprocess
import sys
import threading
import time
from pathlib import Path

from reuse.workflow.timers import cancel_pending_timers, coalesce_reevaluations

REPO = Path(__file__).resolve().parent.parent
TIMESPAN_S = 60


def test_a_pending_timer_is_cancelled_and_its_thread_ends():
    fired = []
    timer = threading.Timer(TIMESPAN_S, fired.append, args=(1,))
    timer.start()
    assert cancel_pending_timers() >= 1
    timer.join(timeout=5)
    assert not timer.is_alive() and not fired


def test_a_run_ends_without_waiting_out_the_job_rate_timespan(tmp_path):
    """With the workflow's hooks, a one-job run with a 60 s job-rate timespan exits at once;
    without them Snakemake's last timer would hold it for the whole timespan."""
    (tmp_path / "Snakefile").write_text(
        f'include: "{REPO / "workflow/rules/hooks.smk"}"\n\n'
        "rule done:\n"
        '    output: "done.txt"\n'
        '    shell: "echo done > {output}"\n'
    )
    start = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "snakemake", "-j1", "--max-jobs-per-timespan", f"100/{TIMESPAN_S}s"],
        cwd=tmp_path, capture_output=True, text=True, timeout=3 * TIMESPAN_S,
    )
    elapsed = time.monotonic() - start
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (tmp_path / "done.txt").read_text() == "done\n"
    assert elapsed < TIMESPAN_S / 2, f"the run took {elapsed:.1f} s: a job-rate timer held it"


class _Scheduler:
    def __init__(self):
        self.delays = []

    def _schedule_reevalutation(self, delay):
        self.delays.append(delay)


def test_one_reevaluation_is_pending_at_a_time(monkeypatch):
    clock = [100.0]
    monkeypatch.setattr("reuse.workflow.timers.time.monotonic", lambda: clock[0])
    scheduler = _Scheduler()
    assert coalesce_reevaluations(scheduler)
    for _ in range(50):  # rounds while one re-evaluation is due: no new timer
        scheduler._schedule_reevalutation(5)
        clock[0] += 0.05
    assert scheduler.delays == [5]
    clock[0] = 105.0  # it has fired: the next round schedules the next one
    scheduler._schedule_reevalutation(5)
    assert scheduler.delays == [5, 5]
    scheduler._schedule_reevalutation(1)  # one due sooner than the pending one is kept
    assert scheduler.delays == [5, 5, 1]
    assert not coalesce_reevaluations(object())  # another Snakemake: nothing changes


def test_the_scheduling_rounds_do_not_multiply_with_the_finished_jobs(tmp_path):
    """12 one-second jobs on 2 cores and a 1 s job-rate timespan: a round per finished job and
    at most one timed round a second (17 here). Snakemake alone starts a chain of timed
    rounds at every round, and they add up (36 here)."""
    (tmp_path / "Snakefile").write_text(
        f'include: "{REPO / "workflow/rules/hooks.smk"}"\n\n'
        "rule all:\n"
        '    input: expand("out/{i}.txt", i=range(12))\n\n'
        "rule one:\n"
        '    output: "out/{i}.txt"\n'
        '    shell: "sleep 1; touch {output}"\n'
    )
    start = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "snakemake", "-j2", "--scheduler", "greedy", "--verbose",
         "--max-jobs-per-timespan", "100/1s"],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )
    elapsed = time.monotonic() - start
    assert proc.returncode == 0, proc.stderr[-2000:]
    rounds = (proc.stdout + proc.stderr).count("Ready jobs")  # one line per round with jobs waiting
    assert rounds <= 13 + elapsed + 3, f"{rounds} scheduling rounds in {elapsed:.1f} s"
