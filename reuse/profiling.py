"""Opt-in CPU-time accounting by category, for benchmarks/bench_workflow.py.

With the environment variable REUSE_PROFILE_DIR set, every `reuse` CLI process writes one JSON
file there when it exits: its argv and its CPU time (time.process_time: user + system, this
process only) split into

* ``startup``: interpreter start and the imports of the CLI itself, before `main` runs;
* ``imports``: every later import statement (stage modules, numpy, scipy, pybullet, ...);
* ``parquet_io``: reading and writing run, bins and evaluation files;
* ``episode``: executing a motor command (DMP, arm, pybullet scene);
* ``inverse``: the L-BFGS-B inverse model;
* ``evaluation``: e(t) and coverage;
* ``other``: the rest (argument parsing, the learner's updates, journals, TRANSFER, ...).

Categories are exclusive: an import inside an episode counts as an import. Unset (the
default), `timed` returns one shared no-op context and `timed_function` returns the function
itself, so nothing is measured and nothing is written.
"""

from __future__ import annotations

import atexit
import builtins
import json
import os
import sys
import time
from contextlib import nullcontext
from pathlib import Path

ENV = "REUSE_PROFILE_DIR"
CATEGORIES = ("startup", "imports", "parquet_io", "episode", "inverse", "evaluation", "other")
ENABLED = bool(os.environ.get(ENV))
_OFF = nullcontext()
_totals = dict.fromkeys(CATEGORIES, 0.0)
_stack: list[list] = []  # [category, start, time spent in nested categories]


class _Timer:
    __slots__ = ("category",)

    def __init__(self, category: str):
        self.category = category

    def __enter__(self):
        _stack.append([self.category, time.process_time(), 0.0])

    def __exit__(self, *exc):
        category, start, nested = _stack.pop()
        spent = time.process_time() - start
        _totals[category] += spent - nested
        if _stack:
            _stack[-1][2] += spent
        return False


def timed(category: str):
    """Context manager charging its CPU time (minus nested categories) to `category`."""
    return _Timer(category) if ENABLED else _OFF


def timed_function(category: str):
    """Decorator form of `timed`; without REUSE_PROFILE_DIR it returns the function unchanged."""
    def decorate(fn):
        if not ENABLED:
            return fn

        def wrapper(*args, **kwargs):
            with _Timer(category):
                return fn(*args, **kwargs)

        wrapper.__wrapped__ = fn
        wrapper.__name__, wrapper.__doc__ = fn.__name__, fn.__doc__
        return wrapper
    return decorate


def start() -> None:
    """Called first in the CLI's main: everything so far is start-up; then count imports and
    write the totals at exit."""
    if not ENABLED or getattr(start, "started", False):
        return
    start.started = True
    _totals["startup"] = time.process_time()
    real_import = builtins.__import__

    def counted_import(*args, **kwargs):
        with _Timer("imports"):
            return real_import(*args, **kwargs)

    builtins.__import__ = counted_import
    atexit.register(_write)


def _write() -> None:
    total = time.process_time()
    out = dict(_totals)
    out["other"] = max(0.0, total - sum(v for k, v in out.items() if k != "other"))
    record = {"argv": sys.argv[1:], "pid": os.getpid(), "cpu_s": total, "categories": out}
    directory = Path(os.environ[ENV])
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"reuse-{os.getpid()}-{time.time_ns()}.json"
    path.write_text(json.dumps(record) + "\n")
