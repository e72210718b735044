# The run's start and end. Local runs: one fork server imports what the stage commands need
# once, and each `python -m reuse` job has a fork of it run its command (reuse/forkserver.py;
# REUSE_FORKSERVER=off runs every job as a process of its own). At the end, Snakemake's
# job-rate timers are cancelled, or the process would wait up to one timespan for them; and
# during the run the scheduler keeps one of them pending, not one per round
# (reuse/workflow/timers.py).
from reuse.forkserver import ForkServer
from reuse.workflow.timers import cancel_pending_timers, coalesce_reevaluations

FORKSERVER = ForkServer()


onstart:
    FORKSERVER.start(local=workflow.local_exec)
    coalesce_reevaluations(workflow.scheduler)


onsuccess:
    FORKSERVER.stop()
    cancel_pending_timers()


onerror:
    FORKSERVER.stop()
    cancel_pending_timers()
