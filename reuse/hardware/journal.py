"""Per-interaction journal of the hybrid environment: one atomic .npz file per interaction.

Each file holds the command, the planned trajectory, the driver's joint log, the raw capture,
the marker path replayed in the scene, the effect and a JSON record (status, error, task,
stats). It is written (temp file, fsync, rename) before `execute` returns, so a crash, a servo
fault or Ctrl-C loses no finished interaction; the temp file of a write cut short by a SIGKILL
is removed when the folder is next opened (one run writes a folder at a time). A file whose
bytes fail the zip's CRC-32 of a member (a flipped bit) is refused in one line. Reopening the
journal indexes finished interactions by the SHA-256 of (command, task): when a resumed run
asks for a command that was already played for that task, the environment returns the
journalled outcome instead of moving the arm again. Files are named
hardware_interaction_NNNNNN.npz and numbered across the folder, so a folder can be shared by
runs of several tasks and by the run files themselves. Opening with resume=False moves this
task's entries into a `hardware_archive_<UTC time>/` subfolder (nothing is deleted) and starts
afresh.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import zipfile
from pathlib import Path

import numpy as np

from ..files.atomic import atomic_path
from ..errors import RunFileError

PREFIX = "hardware_interaction_"  # cannot clash with a run's own files in a shared folder


def task_key(task: dict) -> str:
    return hashlib.sha256(json.dumps(task, sort_keys=True).encode()).hexdigest()


def command_key(command, task: dict) -> str:
    h = hashlib.sha256(np.ascontiguousarray(command, dtype=np.float64).tobytes())
    h.update(task_key(task).encode())
    return h.hexdigest()


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory fds
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _load(path: Path) -> dict:
    """Every array of one file and its parsed record. Reading each member checks the zip's
    CRC-32 of it, so a flipped bit is refused in one line rather than replayed as a value."""
    try:
        with np.load(path) as z:
            out = {k: z[k] for k in z.files}
        record = json.loads(str(out["record"]))
        if not isinstance(record, dict) or not {"status", "key_sha256"} <= set(record):
            raise ValueError("its record lacks 'status' or 'key_sha256'")
    except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile) as exc:
        raise RunFileError(f"{path}: hardware journal file is corrupt ({exc}); move it out of the folder to "
                           f"play that interaction again") from None
    out["record"] = record
    return out


def _record(path: Path) -> dict:
    return _load(path)["record"]


class InteractionJournal:
    def __init__(self, directory, task: dict, resume: bool = True):
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.task = task
        self.task_key = task_key(task)
        for stale in self.dir.glob(f".{PREFIX}*"):  # the temp file of a write a SIGKILL cut short
            stale.unlink(missing_ok=True)
        files = sorted(self.dir.glob(f"{PREFIX}*.npz"))
        records = {f: _record(f) for f in files}
        if not resume:
            mine = [f for f, r in records.items() if r.get("task_sha256") == self.task_key]
            if mine:
                stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%S%fZ")
                archive = self.dir / f"hardware_archive_{stamp}"
                archive.mkdir()
                for f in mine:
                    os.replace(f, archive / f.name)
                    del records[f]
                _fsync_dir(self.dir)
        self.count = max((int(f.stem[len(PREFIX):]) + 1 for f in files), default=0)
        self._done: dict[str, Path] = {}
        for f, r in records.items():
            if r["status"] == "ok" and r.get("task_sha256") == self.task_key:
                self._done.setdefault(r["key_sha256"], f)

    def __len__(self) -> int:
        return self.count

    @property
    def finished(self) -> int:
        return len(self._done)

    def lookup(self, command) -> dict | None:
        """The stored arrays and record of a finished interaction with this exact command."""
        f = self._done.get(command_key(command, self.task))
        if f is None:
            return None
        return _load(f)

    def write(self, command, status: str, arrays: dict, **record) -> Path:
        index = self.count
        rec = {"index": index, "status": status, "key_sha256": command_key(command, self.task),
               "task_sha256": self.task_key, "task": self.task,
               "created_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%fZ"),
               **record}
        target = self.dir / f"{PREFIX}{index:06d}.npz"
        payload = {k: np.asarray(v) for k, v in arrays.items() if v is not None}
        payload["command"] = np.asarray(command, float)
        payload["record"] = np.array(json.dumps(rec, sort_keys=True, default=_plain))
        with atomic_path(target, suffix=".npz") as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, **payload)
        _fsync_dir(self.dir)
        self.count += 1
        if status == "ok":
            self._done.setdefault(rec["key_sha256"], target)
        return target


def _plain(x):
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(type(x).__name__)
