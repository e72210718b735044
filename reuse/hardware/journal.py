"""Per-interaction journal of the hybrid environment: one atomic .npz file per interaction.

Each file holds the command, the planned trajectory, the driver's joint log, the raw capture,
the marker path replayed in the scene, the effect and a JSON record (status, error, stats).
It is written (temp file, fsync, rename) before `execute` returns, so a crash, a servo fault
or Ctrl-C loses no finished interaction. Reopening the journal indexes finished interactions
by the SHA-256 of their command: when a resumed run asks for a command that was already
played, the environment returns the journalled outcome instead of moving the arm again.
`hardware_session.json` pins the task and backend the journal belongs to. Opening with
resume=False archives an existing journal into a `hardware_archive_<UTC time>/` subfolder
(nothing is deleted) and starts a new one.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
from pathlib import Path

import numpy as np

from ..atomic import atomic_path
from ..errors import ConfigError

SESSION = "hardware_session.json"  # names that cannot clash with a run's own files in a shared folder
PREFIX = "hardware_interaction_"


def command_key(command) -> str:
    return hashlib.sha256(np.ascontiguousarray(command, dtype=np.float64).tobytes()).hexdigest()


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory fds
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class InteractionJournal:
    def __init__(self, directory, session: dict, resume: bool = True):
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        path = self.dir / SESSION
        if not resume and path.exists():
            self._archive()
        if path.exists():
            stored = json.loads(path.read_text())
            for key in ("task", "backend"):
                if stored.get(key) != session.get(key):
                    raise ConfigError(f"{path}: journal field '{key}' is {stored.get(key)!r}, this run has "
                                      f"{session.get(key)!r}; use another journal directory")
        else:
            with atomic_path(path, suffix=".json") as tmp:
                tmp.write_text(json.dumps(session, indent=1, sort_keys=True))
            _fsync_dir(self.dir)
        self._done: dict[str, Path] = {}
        self.count = 0
        for f in sorted(self.dir.glob(f"{PREFIX}*.npz")):
            self.count = max(self.count, int(f.stem[len(PREFIX):]) + 1)
            with np.load(f) as z:
                record = json.loads(str(z["record"]))
            if record["status"] == "ok":
                self._done.setdefault(record["command_sha256"], f)

    def _archive(self) -> None:
        stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%S%fZ")
        archive = self.dir / f"hardware_archive_{stamp}"
        archive.mkdir()
        for f in [self.dir / SESSION, *self.dir.glob(f"{PREFIX}*.npz")]:
            os.replace(f, archive / f.name)
        _fsync_dir(self.dir)

    def __len__(self) -> int:
        return self.count

    @property
    def finished(self) -> int:
        return len(self._done)

    def lookup(self, command) -> dict | None:
        """The stored arrays and record of a finished interaction with this exact command."""
        f = self._done.get(command_key(command))
        if f is None:
            return None
        with np.load(f) as z:
            out = {k: z[k] for k in z.files}
        out["record"] = json.loads(str(out["record"]))
        return out

    def write(self, command, status: str, arrays: dict, **record) -> Path:
        index = self.count
        rec = {"index": index, "status": status, "command_sha256": command_key(command),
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
            self._done.setdefault(rec["command_sha256"], target)
        return target


def _plain(x):
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(type(x).__name__)
