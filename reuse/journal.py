"""Append-only journal of a run, so a killed run resumes where it stopped.

One JSON object per line, next to the output (``<out>.journal``). Line 1 is the header: the
kind, the task, the parameters, the seed, the backend and the inputs' sha256; resuming with
anything different is refused (the rows would not be the run that was asked for). Every
further line is one interaction (the Step record) and the state of the run's random
generator after it. Each line is flushed and fsynced before the run goes on, so after a
SIGKILL at most the line being written is lost; a torn last line is ignored on reading.
Floats go through json's shortest round-trip repr, so replayed values are bit-identical.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from .errors import RunFileError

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
        path.parent.mkdir(parents=True, exist_ok=True)
        j = cls(path, open(path, "w", encoding="utf-8"), fsync)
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
        self._fh.write(json.dumps(record, separators=(",", ":")) + "\n")
        self._fh.flush()
        if self.fsync:
            os.fsync(self._fh.fileno())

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
    for raw in data.split(b"\n")[:-1]:  # the piece after the last newline is incomplete
        try:
            lines.append(json.loads(raw))
        except json.JSONDecodeError:
            break  # a line cut by a crash, anything after it is not trustworthy
        valid += len(raw) + 1
    if not lines:
        raise RunFileError(f"{path}: journal has no complete header line")
    header = lines[0]
    if header.get("journal_version") != JOURNAL_VERSION:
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
