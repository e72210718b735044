# Local runs: one fork server imports what the stage commands need once, and each
# `python -m reuse` job has a fork of it run its command (reuse/forkserver.py;
# REUSE_FORKSERVER=off runs every job as a process of its own).
from reuse.forkserver import ForkServer

FORKSERVER = ForkServer()


onstart:
    FORKSERVER.start(local=workflow.local_exec)


onsuccess:
    FORKSERVER.stop()


onerror:
    FORKSERVER.stop()
