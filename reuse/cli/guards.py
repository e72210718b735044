"""Checks every writing subcommand makes before any work, as one decorator on its handler.

- ``--out`` must not be one of the command's inputs (through symlinks and hard links): writing
  it would destroy the input.
- The output must be creatable: its temp file is tried now, not after the whole run.
- One run per output: an exclusive lock beside it for the life of the run.
- Arguments that argparse checks one by one but that only make sense together.

The run's duration goes to the log (never into the output, which must not depend on the time).
"""

from __future__ import annotations

import functools
import logging
import os
import time
from pathlib import Path

from ..atomic import check_output
from ..errors import CommandError
from ..journal import OutputLock

log = logging.getLogger(__name__)


def _same_file(a: Path, b: Path) -> bool:
    if a.resolve() == b.resolve():
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def check_not_input(out, inputs: dict) -> None:
    """`inputs` maps a flag (``--source``) to the path it named."""
    out = Path(out)
    for flag, path in inputs.items():
        if path is not None and _same_file(out, Path(path)):
            raise CommandError(f"--out {out} is the same file as {flag} {path}; writing it would destroy "
                               f"the input, expected another path")


def check_arguments(args) -> None:
    seed = getattr(args, "seed", None)
    if seed is not None and seed < 0:
        raise CommandError(f"--seed is {seed}, expected an integer >= 0")
    k_boot, n = getattr(args, "k_boot", None), getattr(args, "n", None)
    if k_boot is not None and n is not None and k_boot > n:
        raise CommandError(f"--k-boot is {k_boot}, expected at most --n {n} (K_boot <= n)")


def _tasks_file(args):
    """The tasks file is an input when the task is given by name."""
    if not hasattr(args, "task") or str(args.task).strip().startswith("{"):
        return None
    if getattr(args, "tasks_file", None):
        return args.tasks_file
    from ..task import DEFAULT_TASKS_FILE

    return DEFAULT_TASKS_FILE


def guarded(*input_flags: str):
    """Decorate a handler whose ``args.out`` is written from the files named by ``input_flags``."""
    def wrap(handler):
        @functools.wraps(handler)
        def run(args):
            check_arguments(args)
            inputs = {flag: getattr(args, flag.lstrip("-").replace("-", "_")) for flag in input_flags}
            inputs["--tasks-file"] = _tasks_file(args)
            check_not_input(args.out, inputs)
            check_output(args.out, suffix=".parquet.tmp")
            start = time.monotonic()
            with OutputLock(args.out):
                status = handler(args)
            log.info("%s: %s finished in %.1f s", args.out, handler.__name__, time.monotonic() - start)
            return status
        return run
    return wrap
