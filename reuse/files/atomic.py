"""Atomic file writes: write a temp file in the target folder, then rename over the target.

Products get the mode an ordinary `open` would give (0666 less the umask), not mkstemp's 0600.
Any OS error while writing (disk full, read-only folder, name too long) becomes one OutputError
line naming the target; `check_output` tries the same temp file before a run does any work.

No temp file outlives its write: it is removed on any exception (Ctrl-C and SystemExit included),
a SIGTERM during the write becomes SystemExit (`Terminated`) so that happens too, and the
writer holds an flock on it, so the next write of the same target removes the ones whose writer
was killed outright (SIGKILL) and leaves those still being written.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import re
import signal
import tempfile
import threading
from pathlib import Path

from . import safefile
from ..errors import OutputError

_NAME_MAX = 255  # bytes per file name on the usual file systems
_RANDOM = r"[a-z0-9_]{8}"  # the part tempfile.mkstemp adds between prefix and suffix


class Terminated(SystemExit):
    """SIGTERM during a write: the process ends with the status a death by it gives (143), after
    the `finally` blocks (the temp file's removal among them) have run."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(128 + signum)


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


def _remove_stale(target: Path, suffix: str) -> None:
    """Remove the temp files of `target` whose writer is gone (no one holds their flock)."""
    pattern = re.compile(re.escape(_prefix(target)) + _RANDOM + re.escape(suffix))
    try:
        entries = [e for e in os.scandir(target.parent) if pattern.fullmatch(e.name)]
    except OSError:
        return
    for entry in entries:
        try:
            fd = os.open(entry.path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC | os.O_NOFOLLOW)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            if os.stat(entry.path, follow_symlinks=False).st_ino == os.fstat(fd).st_ino:
                os.unlink(entry.path)
        except OSError:
            pass  # held: a live writer's
        finally:
            os.close(fd)


def _mkstemp(target: Path, suffix: str) -> tuple[str, int]:
    """Create the temp file (mode as an ordinary new file); return its path and a held flock's fd."""
    if len(os.fsencode(target.name)) > _NAME_MAX:
        raise OutputError(f"{target}: cannot create the output (file name longer than {_NAME_MAX} bytes)")
    safefile.check_output(target)
    suffix = suffix or ".tmp"
    tmp = None
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        _remove_stale(target, suffix)
        fd, tmp = tempfile.mkstemp(prefix=_prefix(target), suffix=suffix, dir=target.parent)
        try:
            with contextlib.suppress(OSError):  # no locks on this file system: no one removes it either
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            os.fchmod(fd, 0o666 & ~_umask())
        except BaseException:
            os.close(fd)
            raise
    except BaseException as exc:
        if tmp is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        if isinstance(exc, OSError):
            raise _fail(target, exc, "create the output") from None
        raise
    return tmp, fd


def check_output(target: str | os.PathLike, suffix: str = "") -> None:
    """Fail now, in one line, if `target` could not be written later: try its temp file."""
    tmp, fd = _mkstemp(Path(target), suffix)
    os.unlink(tmp)
    os.close(fd)


@contextlib.contextmanager
def _sigterm_raises():
    """Turn SIGTERM into `Terminated` for the block, unless someone else handles SIGTERM."""
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        yield
        return

    def handler(signum, frame):
        raise Terminated(signum)

    signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike, suffix: str = ""):
    """Yield a temporary path beside `target`; on success it replaces `target` atomically."""
    target = Path(target)
    with _sigterm_raises():
        tmp, fd = _mkstemp(target, suffix)
        try:
            try:
                yield Path(tmp)
                with open(tmp, "rb") as fh:
                    os.fsync(fh.fileno())
                safefile.check_output(target)  # nothing replaced it with a special file meanwhile
                os.replace(tmp, target)
            except OSError as exc:
                raise _fail(target, exc, "write the output") from None
        finally:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
            os.close(fd)
