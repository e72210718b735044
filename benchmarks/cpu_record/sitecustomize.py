"""Loaded by every Python process started with this folder on PYTHONPATH (bench_workflow.py):
at exit, append one JSON line with the process's own CPU time (user + system, children
excluded) and argv to $REUSE_CPU_RECORD. It works for any revision of the package."""

import atexit
import json
import os
import sys
import time

_path = os.environ.get("REUSE_CPU_RECORD")


def _record():
    line = json.dumps({"pid": os.getpid(), "ppid": os.getppid(), "argv": sys.argv,
                       "cpu_s": time.process_time()})
    with open(_path, "a") as f:  # one short write per process: lines do not interleave
        f.write(line + "\n")


if _path:
    atexit.register(_record)
