"""Loaded by every Python process started with this folder on PYTHONPATH (bench_workflow.py):
at exit, append one JSON line with the process's own CPU time (user + system, children
excluded), the part of it that was start-up, and argv to $REUSE_CPU_RECORD. Start-up is the
CPU before this module ran (the interpreter's own) plus every import statement's, nested ones
counted once. A forked process (the baseline's fork server) starts its count at zero, as its
CPU time does. It works for any revision of the package."""

import atexit
import builtins
import json
import os
import sys
import time

_path = os.environ.get("REUSE_CPU_RECORD")
_state = {"before": time.process_time(), "imports": 0.0, "depth": 0, "forked": False}


def _counted_import(*args, _real=builtins.__import__, **kwargs):
    if _state["depth"]:
        return _real(*args, **kwargs)
    _state["depth"] = 1
    start = time.process_time()
    try:
        return _real(*args, **kwargs)
    finally:
        _state["imports"] += time.process_time() - start
        _state["depth"] = 0


def _after_fork():
    _state.update(before=0.0, imports=0.0, depth=0, forked=True)


def _record():
    line = json.dumps({"pid": os.getpid(), "ppid": os.getppid(), "argv": sys.argv,
                       "cpu_s": time.process_time(), "startup_s": _state["before"] + _state["imports"],
                       "forked": _state["forked"]})
    with open(_path, "a") as f:  # one short write per process: lines do not interleave
        f.write(line + "\n")


if _path:
    builtins.__import__ = _counted_import
    os.register_at_fork(after_in_child=_after_fork)
    atexit.register(_record)
