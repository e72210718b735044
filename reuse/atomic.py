"""Atomic file writes: write a temp file in the target folder, then rename over the target.

Products get the mode an ordinary `open` would give (0666 less the umask), not mkstemp's 0600.
Any OS error while writing (disk full, read-only folder, name too long) becomes one OutputError
line naming the target; `check_output` tries the same temp file before a run does any work.
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from pathlib import Path

from .errors import OutputError

_NAME_MAX = 255  # bytes per file name on the usual file systems


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _prefix(target: Path) -> str:
    """The temp file's prefix: a hidden variant of the name, cut so that the temp name fits."""
    name = target.name
    while len(os.fsencode(f".{name}.")) > _NAME_MAX - 40:
        name = name[:-1]
    return f".{name}."


def _fail(target: Path, exc: OSError, doing: str) -> OutputError:
    why = exc.strerror or str(exc)
    if exc.errno == errno.ENOSPC:
        why = "no space left on the device"
    return OutputError(f"{target}: cannot {doing} ({why})")


def _mkstemp(target: Path, suffix: str) -> str:
    """Create the temp file (mode as an ordinary new file) and return its path."""
    if len(os.fsencode(target.name)) > _NAME_MAX:
        raise OutputError(f"{target}: cannot create the output (file name longer than {_NAME_MAX} bytes)")
    if target.is_dir():
        raise OutputError(f"{target}: is a folder, expected a file path to write")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=_prefix(target), suffix=suffix or ".tmp", dir=target.parent)
        try:
            os.fchmod(fd, 0o666 & ~_umask())
        finally:
            os.close(fd)
    except OSError as exc:
        raise _fail(target, exc, "create the output") from None
    return tmp


def check_output(target: str | os.PathLike, suffix: str = "") -> None:
    """Fail now, in one line, if `target` could not be written later: try its temp file."""
    target = Path(target)
    os.unlink(_mkstemp(target, suffix))


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike, suffix: str = ""):
    """Yield a temporary path beside `target`; on success it replaces `target` atomically."""
    target = Path(target)
    tmp = _mkstemp(target, suffix)
    try:
        try:
            yield Path(tmp)
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())
            os.replace(tmp, target)
        except OSError as exc:
            raise _fail(target, exc, "write the output") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
