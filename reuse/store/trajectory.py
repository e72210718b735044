"""Trajectory files: one row per sample of one episode (simulated or captured on hardware).

Schema `reuse.store.trajectory` version 1: time_s, q1..q6 (degrees), marker_x/y/z and object_x/y/z
(mm, robot base frame), all float64; metadata key `reuse` holds JSON (schema, schema_version,
task, command, truncated, backend, code_version).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow as pa

from ..sim.environment import TRAJECTORY_COLUMNS, Recording
from ..errors import RunFileError
from .parquetio import read_json_table, write_table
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
    write_table(table, meta, path, sort_keys=False)


def read_trajectory(path) -> tuple[pd.DataFrame, dict]:
    """Read and validate a trajectory file; errors name the file and the field."""
    table, meta = read_json_table(path, "a trajectory file")
    if meta.get("schema") != SCHEMA or isinstance(meta.get("schema_version"), bool) \
            or meta.get("schema_version") != SCHEMA_VERSION:
        raise RunFileError(f"{path}: schema {meta.get('schema')!r} version {meta.get('schema_version')!r}, "
                           f"expected {SCHEMA!r} version {SCHEMA_VERSION}")
    frame = table.to_pandas()
    for col in TRAJECTORY_COLUMNS:
        if col not in frame:
            raise RunFileError(f"{path}: missing column '{col}'")
        if not np.isfinite(frame[col].to_numpy(dtype=float)).all():
            raise RunFileError(f"{path}: column '{col}' holds NaN or infinite values")
    return frame, meta
