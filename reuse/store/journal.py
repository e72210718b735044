"""Append-only journal of a run, so a killed run resumes where it stopped.

One JSON object per line, next to the output (``<out>.journal``). Line 1 is the header: the
kind, the task, the parameters, the seed, the backend and the inputs' sha256; resuming with
anything different is refused (the rows would not be the run that was asked for). Every
further line is one interaction (the Step record) and the state of the run's random
generator after it. Each line ends with the field ``"crc32"``: the CRC-32 of the line's bytes
without it, so a changed digit is caught rather than resumed as a value. Each line goes out in
one unbuffered write (fsynced if asked) before the run goes on, so a kill or a full disk
damages at most the last line: a last line that is cut or fails its checksum is dropped and
redone. A bad line before the last one means the journal itself is corrupt (a kill cannot
cause it): resuming is refused, naming the line, since the steps after it cannot be trusted.
Floats go through json's shortest round-trip repr, so replayed values are bit-identical.

One run at a time per output: `OutputLock` holds an flock on ``<out>.lock`` for the life of the
run, and a second run on the same output stops at once naming the holder's PID.
"""

from __future__ import annotations

import errno
import fcntl
import json
import logging
import os
import re
import stat
import zlib
from pathlib import Path

from ..errors import OutputError, RunFileError

log = logging.getLogger(__name__)

JOURNAL_VERSION = 2  # 2: every line carries its crc32
_LINE = re.compile(rb'(\{.*),"crc32":"([0-9a-f]{8})"\}', re.S)


def journal_path(out) -> Path:
    out = Path(out)
    return out.with_name(out.name + ".journal")


def encode_line(record: dict) -> bytes:
    """One journal line: the record's JSON with its crc32 as the last field."""
    if not record or "crc32" in record:
        raise ValueError("a journal record is a non-empty object without a 'crc32' field")
    body = json.dumps(record, separators=(",", ":")).encode("utf-8")
    return body[:-1] + b',"crc32":"%08x"}\n' % zlib.crc32(body)


def decode_line(raw: bytes) -> dict:
    """The record of one line (without its newline); ValueError saying why it is not one."""
    m = _LINE.fullmatch(raw)
    if m is None:
        raise ValueError("no crc32 field at its end")
    body = m[1] + b"}"
    if b"%08x" % zlib.crc32(body) != m[2]:
        raise ValueError("its crc32 does not match its bytes")
    try:
        record = json.loads(body.decode("utf-8"))
    except UnicodeDecodeError:
        raise ValueError("a byte that is not UTF-8") from None
    except ValueError:
        raise ValueError("not valid JSON") from None
    if not isinstance(record, dict):
        raise ValueError("not a JSON object")
    return record


def _open_regular(path: Path, flags: int, doing: str, error):
    """An unbuffered binary file on `path`, refused unless it is (or becomes) a regular file:
    O_NONBLOCK so that a FIFO put in its place never blocks the run."""
    try:
        fd = os.open(path, flags | os.O_NONBLOCK | os.O_CLOEXEC, 0o666)
    except OSError as exc:
        raise error(f"{path}: cannot {doing} ({exc.strerror})") from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise error(f"{path}: is not a regular file, expected the run's journal (remove it)")
    os.set_blocking(fd, True)
    return os.fdopen(fd, "rb" if flags == os.O_RDONLY else "wb", buffering=0)


class Journal:
    """Writer: ``Journal.create(path, header)`` or ``Journal.append_to(path)``, then ``write``."""

    def __init__(self, path, fh, fsync: bool = True):
        self.path = Path(path)
        self._fh = fh  # unbuffered: a failed write leaves nothing for close() to retry
        self.fsync = fsync

    @classmethod
    def create(cls, path, header: dict, fsync: bool = True) -> "Journal":
        path = Path(path)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"{path}: cannot create the journal ({exc.strerror})") from None
        if path.is_fifo() or path.is_char_device() or path.is_block_device():
            raise OutputError(f"{path}: is not a regular file, expected the run's journal (remove it)")
        fh = _open_regular(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, "create the journal", OutputError)
        j = cls(path, fh, fsync)
        j.write({"journal_version": JOURNAL_VERSION, **header})
        return j

    @classmethod
    def append_to(cls, path, valid_bytes: int, fsync: bool = True) -> "Journal":
        """Reopen for appending after cutting a torn tail at ``valid_bytes``."""
        fh = _open_regular(Path(path), os.O_WRONLY, "reopen the journal", OutputError)
        os.ftruncate(fh.fileno(), valid_bytes)
        os.lseek(fh.fileno(), valid_bytes, os.SEEK_SET)
        return cls(path, fh, fsync)

    def write(self, record: dict) -> None:
        view = memoryview(encode_line(record))
        try:
            while view:  # a short write (a nearly full disk) goes on where it stopped
                view = view[self._fh.write(view):]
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
    """(header, records, bytes of the trusted lines). The last line is dropped if it is cut or
    fails its checksum (the line a kill or a full disk was writing); a bad line before it is
    refused in one line naming it."""
    path = Path(path)
    with _open_regular(path, os.O_RDONLY, "read the journal", RunFileError) as fh:
        try:
            data = fh.read()
        except OSError as exc:
            raise RunFileError(f"{path}: cannot read the journal ({exc.strerror})") from None
    pieces = data.split(b"\n")  # the last piece is what follows the last newline: empty unless cut
    if pieces[-1] == b"":
        pieces.pop()
    lines, valid = [], 0
    for number, raw in enumerate(pieces, 1):
        try:
            if number == len(pieces) and not data.endswith(b"\n"):
                raise ValueError("cut short")
            line = decode_line(raw)
            if number > 1 and not {"step", "rng"} <= set(line):
                raise ValueError("not a journal record")
        except ValueError as exc:
            if number == 1:
                _check_version(path, raw)
            if number < len(pieces):
                raise RunFileError(f"{path}: line {number} of {len(pieces)} is corrupt ({exc}); only the last "
                                   f"line can be damaged by a stop, so the journal is not trusted: delete it "
                                   f"to start the run afresh") from None
            if number > 1:
                log.warning("%s: the last line (%d) is %s; it is dropped and its step redone", path, number,
                            exc if str(exc) == "cut short" else f"corrupt ({exc})")
            break
        lines.append(line)
        valid += len(raw) + 1
    if not lines:
        raise RunFileError(f"{path}: journal has no complete header line")
    header = lines[0]
    version = header.get("journal_version")
    if isinstance(version, bool) or version != JOURNAL_VERSION:
        raise RunFileError(f"{path}: journal field 'journal_version' is {version!r}, expected {JOURNAL_VERSION}")
    return header, lines[1:], valid


def _check_version(path: Path, raw: bytes) -> None:
    """A header of another format version (version 1 had no checksums) is refused as such."""
    try:
        header = json.loads(raw.decode("utf-8"))
    except ValueError:
        return
    if isinstance(header, dict) and "journal_version" in header and header["journal_version"] != JOURNAL_VERSION:
        raise RunFileError(f"{path}: journal field 'journal_version' is {header['journal_version']!r}, expected "
                           f"{JOURNAL_VERSION} (a journal of an older reuse, without line checksums, is not "
                           f"resumed: delete it to start the run afresh)")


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
