"""Snakemake's job-rate timers, cancelled once a run is over.

Every scheduling round of Snakemake (9.x) starts a `threading.Timer` of one job-rate timespan
(`max-jobs-per-timespan`, 5 s in workflow/profiles/default) whose only work is to wake the
scheduler again. The timers are not daemon threads, so the interpreter waits for the last one
before it exits: up to one timespan after the last job has finished. Once the run has ended
(the onsuccess and onerror hooks), no scheduling round follows, and cancelling the timers lets
the process end at once.
"""

from __future__ import annotations

import threading


def cancel_pending_timers() -> int:
    """Cancel every pending `threading.Timer` of this process; returns how many there were."""
    timers = [t for t in threading.enumerate() if isinstance(t, threading.Timer)]
    for timer in timers:
        timer.cancel()
    return len(timers)
