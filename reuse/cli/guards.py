"""Checks every writing subcommand makes before any work, as one decorator on its handler.

- Every input is a regular file (a FIFO would block the run for ever, a device read without end).
- ``--out`` must not be one of the command's inputs (through symlinks and hard links): writing
  it would destroy the input.
- ``--out``, its journal and its lock are absent or regular files (an atomic write's rename
  would replace a device node, a FIFO or a symbolic link itself).
- The output must be creatable: its temp file is tried now, not after the whole run.
- One run per output: an exclusive lock beside it for the life of the run.
- Arguments that argparse checks one by one but that only make sense together, and sizes that
  could not be held in memory or numbered.

The run's duration goes to the log (never into the output, which must not depend on the time).
"""

from __future__ import annotations

import functools
import logging
import os
import time
from pathlib import Path

from ..files import safefile
from ..files.atomic import check_output
from ..errors import CommandError
from ..exploration.grid import SensoryGrid
from ..store.journal import OutputLock, journal_path

log = logging.getLogger(__name__)

MAX_CELLS = SensoryGrid.MAX_CELLS
# an upper estimate of what a run holds per interaction: its step record, the learner's row of
# (x, y) and the run file's columns as they are written
BYTES_PER_INTERACTION = 2048


def _same_file(a: Path, b: Path) -> bool:
    if os.path.realpath(a) == os.path.realpath(b):  # realpath, unlike resolve, takes a symlink loop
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
    if n is not None and hasattr(args, "resume"):  # explore and reuse hold every interaction
        safefile.check_memory(n * BYTES_PER_INTERACTION, f"--n {n}", CommandError)
    grid, saliency = getattr(args, "grid_cells", None), getattr(args, "saliency_cells", None)
    if grid is not None and saliency is not None and grid * grid * saliency > MAX_CELLS:
        raise CommandError(f"--grid-cells {grid} with --saliency-cells {saliency} makes {grid * grid * saliency:.3g} "
                           f"cells, expected at most {MAX_CELLS:.3g} (a cell's id is a 64-bit integer)")


def _tasks_file(args):
    """The tasks file is an input when the task is given by name."""
    if not hasattr(args, "task") or str(args.task).strip().startswith("{"):
        return None
    if getattr(args, "tasks_file", None):
        return args.tasks_file
    from ..sim.task import DEFAULT_TASKS_FILE

    return DEFAULT_TASKS_FILE


def _lock_path(out) -> Path:
    return OutputLock(out).path


def guarded(*input_flags: str):
    """Decorate a handler whose ``args.out`` is written from the files named by ``input_flags``."""
    def wrap(handler):
        @functools.wraps(handler)
        def run(args):
            check_arguments(args)
            inputs = {flag: getattr(args, flag.lstrip("-").replace("-", "_")) for flag in input_flags}
            inputs["--tasks-file"] = _tasks_file(args)
            if getattr(args, "backend", None) == "hardware":
                inputs["--hardware-config"] = args.hardware_config
            for flag, path in inputs.items():
                if path is not None:
                    safefile.check_input(path, f"the {flag} file")
            check_not_input(args.out, inputs)
            check_output(args.out, suffix=".parquet.tmp")
            if hasattr(args, "resume"):  # the runs that journal
                safefile.check_output(journal_path(args.out), "the journal of --out")
            safefile.check_output(_lock_path(args.out), "the lock of --out")
            start = time.monotonic()
            with OutputLock(args.out):
                status = handler(args)
            log.info("%s: %s finished in %.1f s", args.out, handler.__name__, time.monotonic() - start)
            return status
        return run
    return wrap
