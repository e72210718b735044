"""Trajectory files: one row per sample of one episode (simulated or captured on hardware).

Schema `reuse.trajectory` version 1: time_s, q1..q6 (degrees), marker_x/y/z and object_x/y/z
(mm, robot base frame), all float64; metadata key `reuse` holds JSON (schema, schema_version,
task, command, truncated, backend, code_version).
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from .atomic import atomic_path
from .environment import TRAJECTORY_COLUMNS, Recording
from .errors import RunFileError
from .runfiles import code_version

SCHEMA = "trajectory"
SCHEMA_VERSION = 1


def write_trajectory(recording: Recording, path, task=None, command=None, truncated=False,
                     backend: str = "sim", extra: dict | None = None) -> None:
    table = pa.Table.from_pandas(recording.to_frame(), preserve_index=False)
    meta = {"schema": SCHEMA, "schema_version": SCHEMA_VERSION, "backend": backend,
            "task": task.to_dict() if task is not None else None,
            "command": None if command is None else [float(v) for v in command],
            "truncated": bool(truncated), "first_contact_time_s": recording.first_contact_time_s,
            "code_version": code_version(), **(extra or {})}
    table = table.replace_schema_metadata({b"reuse": json.dumps(meta).encode()})
    with atomic_path(path, suffix=".parquet") as tmp:
        pq.write_table(table, tmp)


def read_trajectory(path) -> tuple[pd.DataFrame, dict]:
    """Read and validate a trajectory file; errors name the file and the field."""
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowInvalid) as exc:
        raise RunFileError(f"{path}: not a readable Parquet file ({exc})") from None
    raw = (table.schema.metadata or {}).get(b"reuse")
    if raw is None:
        raise RunFileError(f"{path}: missing 'reuse' metadata, expected a trajectory file")
    meta = json.loads(raw)
    if meta.get("schema") != SCHEMA or meta.get("schema_version") != SCHEMA_VERSION:
        raise RunFileError(f"{path}: schema {meta.get('schema')!r} version {meta.get('schema_version')!r}, "
                           f"expected {SCHEMA!r} version {SCHEMA_VERSION}")
    frame = table.to_pandas()
    for col in TRAJECTORY_COLUMNS:
        if col not in frame:
            raise RunFileError(f"{path}: missing column '{col}'")
        if not np.isfinite(frame[col].to_numpy(dtype=float)).all():
            raise RunFileError(f"{path}: column '{col}' holds NaN or infinite values")
    return frame, meta
