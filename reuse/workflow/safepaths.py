"""The paths a config gives (output_dir, the recorded runs' folders and files) are checked before
any rule sees them: the rules quote every path, and these checks keep out what quoting cannot
make harmless (a newline or NUL, a brace Snakemake reads as a wildcard, an output folder over
the sources). Each function returns the problem as text, or None."""

from __future__ import annotations

import os
import re
from pathlib import Path

# Folders of the checkout an output_dir may not be in: the package and the workflow's sources.
SOURCE_DIRS = ("reuse", "workflow", "config")
# A recorded run file's name: plain characters only.
PLAIN_RUN_FILE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._+-]*\.parquet")


def path_text_problem(value: str) -> str | None:
    """No control character (a newline splits a shell line, a NUL cuts a path), no brace."""
    bad = next((c for c in value if ord(c) < 32 or ord(c) == 127 or c in "{}"), None)
    if bad is None:
        return None
    return f"{value!r} holds {bad!r}, expected a path without control characters or braces"


def output_dir_problem(value: str, repo: Path) -> str | None:
    """output_dir is a folder of its own: not /, not the checkout or above it, not in its sources."""
    problem = path_text_problem(value)
    if problem:
        return problem
    where, repo = Path(os.path.realpath(value)), Path(os.path.realpath(repo))
    inside = next((d for d in SOURCE_DIRS if where == repo / d or repo / d in where.parents), None)
    if inside:
        what = f"inside {inside}/ of the checkout"
    elif where == where.parent:
        what = "the file system root"
    elif where == repo:
        what = "the checkout holding the sources"
    elif where in repo.parents:
        what = "a folder above the checkout"
    else:
        return None
    return f"{value!r} is {what}, expected a folder of its own for the outputs (the default is data)"


def run_file_problem(name: str) -> str | None:
    if PLAIN_RUN_FILE.fullmatch(name):
        return None
    return (f"file {name!r} is not a plain file name, expected letters, digits, '.', '_', '+' and '-' only, "
            "ending .parquet")
