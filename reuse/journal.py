"""Append-only journal of a run, so a killed run resumes where it stopped.

One JSON object per line, next to the output (``<out>.journal``). Line 1 is the header: the
kind, the task, the parameters, the seed, the backend and the inputs' sha256; resuming with
anything different is refused (the rows would not be the run that was asked for). Every
further line is one interaction (the Step record) and the state of the run's random
generator after it. Each line is flushed and fsynced before the run goes on, so after a
SIGKILL at most the line being written is lost; a torn last line is ignored on reading.
Floats go through json's shortest round-trip repr, so replayed values are bit-identical.
A line that is not a JSON object (a bad byte, a cut) ends the trusted part: the run resumes
after the last good line and the log says which line was dropped.

One run at a time per output: `OutputLock` holds an flock on ``<out>.lock`` for the life of the
run, and a second run on the same output stops at once naming the holder's PID.
"""

from __future__ import annotations

import errno
import fcntl
import json
import logging
import os
from pathlib import Path

from .errors import OutputError, RunFileError

log = logging.getLogger(__name__)

JOURNAL_VERSION = 1


def journal_path(out) -> Path:
    out = Path(out)
    return out.with_name(out.name + ".journal")


class Journal:
    """Writer: ``Journal.create(path, header)`` or ``Journal.append_to(path)``, then ``write``."""

    def __init__(self, path, fh, fsync: bool = True):
        self.path = Path(path)
        self._fh = fh
        self.fsync = fsync

    @classmethod
    def create(cls, path, header: dict, fsync: bool = True) -> "Journal":
        path = Path(path)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fh = open(path, "w", encoding="utf-8")
        except OSError as exc:
            raise OutputError(f"{path}: cannot create the journal ({exc.strerror})") from None
        j = cls(path, fh, fsync)
        j.write({"journal_version": JOURNAL_VERSION, **header})
        return j

    @classmethod
    def append_to(cls, path, valid_bytes: int, fsync: bool = True) -> "Journal":
        """Reopen for appending after cutting a torn tail at ``valid_bytes``."""
        fh = open(path, "r+", encoding="utf-8")
        fh.truncate(valid_bytes)
        fh.seek(valid_bytes)
        return cls(path, fh, fsync)

    def write(self, record: dict) -> None:
        try:
            self._fh.write(json.dumps(record, separators=(",", ":")) + "\n")
            self._fh.flush()
            if self.fsync:
                os.fsync(self._fh.fileno())
        except OSError as exc:
            why = "no space left on the device" if exc.errno == errno.ENOSPC else exc.strerror
            raise OutputError(f"{self.path}: cannot write the journal ({why}); the lines written so far "
                              f"are kept, rerun with --resume to continue") from None

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.close()

    def remove(self) -> None:
        self.close()
        if self.path.exists():
            self.path.unlink()


def read_journal(path) -> tuple[dict, list[dict], int]:
    """(header, records, bytes of complete lines). A torn last line is dropped."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise RunFileError(f"{path}: cannot read journal ({exc.strerror})") from None
    lines, valid = [], 0
    raws = data.split(b"\n")[:-1]  # the piece after the last newline is incomplete
    for number, raw in enumerate(raws, 1):
        try:
            line = json.loads(raw.decode("utf-8"))
            if not isinstance(line, dict) or (number > 1 and not {"step", "rng"} <= set(line)):
                raise ValueError("not a journal record")
        except ValueError as exc:  # JSON and UTF-8 errors alike; nothing after a bad line is trusted
            why = "a byte that is not UTF-8" if isinstance(exc, UnicodeDecodeError) else \
                "not a journal record" if str(exc) == "not a journal record" else "not valid JSON"
            log.warning("%s: line %d is corrupt (%s); keeping the %d lines before it and dropping %d "
                        "after it", path, number, why, number - 1, len(raws) - number)
            break
        lines.append(line)
        valid += len(raw) + 1
    if not lines:
        raise RunFileError(f"{path}: journal has no complete header line")
    header = lines[0]
    if isinstance(header.get("journal_version"), bool) or header.get("journal_version") != JOURNAL_VERSION:
        raise RunFileError(f"{path}: journal field 'journal_version' is {header.get('journal_version')!r}, "
                           f"expected {JOURNAL_VERSION}")
    return header, lines[1:], valid


def check_header(path, header: dict, expected: dict) -> None:
    """Refuse to resume a journal written for another run; names the first differing field."""
    for key, value in expected.items():
        if header.get(key) != value:
            raise RunFileError(f"{path}: journal field '{key}' is {json.dumps(header.get(key))[:200]}, "
                               f"expected {json.dumps(value)[:200]} (the run being resumed differs; "
                               f"delete the journal to start afresh)")


class OutputLock:
    """An exclusive flock on ``<out>.lock`` (holding the holder's PID) for the life of a run."""

    def __init__(self, out):
        out = Path(out)
        self.path = out.with_name(out.name + ".lock")
        self._fd: int | None = None

    def acquire(self) -> "OutputLock":
        while True:
            try:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
            except OSError as exc:
                raise OutputError(f"{self.path}: cannot create the lock file ({exc.strerror})") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
                os.close(fd)
                raise OutputError(f"{self.path}: another run (PID {holder}) is writing this output; wait "
                                  f"for it to finish or stop it") from None
            try:
                if os.stat(self.path).st_ino == os.fstat(fd).st_ino:
                    break
            except FileNotFoundError:
                pass
            os.close(fd)  # the holder deleted the file as we locked it: lock the new one
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is not None:
            self.path.unlink(missing_ok=True)  # while still held, so no one locks a file we delete
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> "OutputLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
