"""Snakemake's job-rate timers: one pending at a time during a run, none left at its end.

Every scheduling round of Snakemake (9.x) starts a `threading.Timer` of one job-rate timespan
(`max-jobs-per-timespan`, 5 s in workflow/profiles/default) whose only work is to wake the
scheduler again, and the round it wakes starts the next: `coalesce_reevaluations` (onstart)
keeps those chains to one. The timers are not daemon threads, so the interpreter waits for the
last one before it exits, up to one timespan after the last job; once the run has ended (the
onsuccess and onerror hooks) no round follows, and `cancel_pending_timers` lets the process
end at once.
"""

from __future__ import annotations

import threading
import time


def cancel_pending_timers() -> int:
    """Cancel every pending `threading.Timer` of this process; returns how many there were."""
    timers = [t for t in threading.enumerate() if isinstance(t, threading.Timer)]
    for timer in timers:
        timer.cancel()
    return len(timers)


def coalesce_reevaluations(scheduler) -> bool:
    """Let Snakemake's scheduler keep one re-evaluation timer pending instead of one per round.

    Each round schedules a re-evaluation one timespan later, and that round schedules the next:
    every round (every finished job) starts a chain of its own, so over a long run the rounds
    multiply (the 190 jobs of the default run: thousands of rounds, each re-evaluating every
    ready job's params and statting its inputs, while the cores are busy). Skipping a request
    when a re-evaluation is already due no later keeps a single chain: the scheduler still
    looks again within one timespan of any round. Returns False, changing nothing, where the
    scheduler has no such method (another Snakemake)."""
    schedule = getattr(scheduler, "_schedule_reevalutation", None)
    if schedule is None:
        return False
    due = [float("-inf")]

    def coalesced(delay):
        now = time.monotonic()
        if now < due[0] <= now + delay:
            return  # a re-evaluation is already due, no later than this one would be
        due[0] = now + delay
        schedule(delay)

    scheduler._schedule_reevalutation = coalesced
    return True
