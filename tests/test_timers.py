"""Snakemake's job-rate timers are cancelled at the end of a run (reuse/workflow/timers.py)."""

import subprocess
import sys
import threading
import time
from pathlib import Path

from reuse.workflow.timers import cancel_pending_timers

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
