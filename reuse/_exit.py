"""Ending a `reuse` process without the interpreter's teardown (every `python -m reuse`)."""

import atexit
import os
import sys


def exit_now(status: int) -> None:
    """End the process with `status` once the command is done: exit handlers run (logging, the
    profiler, the benchmarks' CPU record) and both streams are flushed, but the interpreter
    does not free its modules one by one after every output was written and closed."""
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed or broken stream: nothing left to keep
            pass
    os._exit(status)
