"""Checks the run-file readers share: typed columns, the motor columns, possible effects.

Each raises RunFileError naming the file, the column, the row and what was expected.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from ..errors import ConfigError, RunFileError
from ..sim.task import Task


def motor_columns(dim: int) -> list[str]:
    return [f"m{i:02d}" for i in range(dim)]


def is_int(value) -> bool:
    """An integer in JSON, not a bool (``True == 1`` in Python)."""
    return isinstance(value, int) and not isinstance(value, bool)


TYPES = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(), "string": pa.string()}


def null_mask(col) -> np.ndarray:
    """Per-row null flags. Not `col.is_null()`: that loads pyarrow.compute, about 60 ms in each
    stage process that reads a file."""
    if col.null_count == 0:
        return np.zeros(len(col), dtype=bool)
    return np.fromiter((v is None for v in col.to_pylist()), dtype=bool, count=len(col))


def column(path, table: pa.Table, name: str, kind: str, nullable: bool = False) -> np.ndarray:
    if name not in table.column_names:
        raise RunFileError(f"{path}: column '{name}' is missing (expected {TYPES[kind]})")
    col = table.column(name)
    if col.type != TYPES[kind]:
        raise RunFileError(f"{path}: column '{name}' has type {col.type}, expected {TYPES[kind]}")
    nulls = null_mask(col)
    if not nullable and col.null_count:
        row = int(np.flatnonzero(nulls)[0])
        raise RunFileError(f"{path}: column '{name}' row {row} is null, expected a value")
    if kind == "float":
        values = col.to_numpy(zero_copy_only=False).astype(float)  # nulls -> NaN
        bad = ~np.isfinite(values) & ~nulls
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise RunFileError(f"{path}: column '{name}' row {row} is {values[row]}, expected a finite number")
        return values
    if kind == "int" and nullable:
        return np.array([-1 if v is None else v for v in col.to_pylist()], dtype=np.int64)
    if kind == "string":
        return np.array(col.to_pylist(), dtype=object)
    return col.to_numpy(zero_copy_only=False)


def motor_dim(path, table: pa.Table, expected: int | None) -> int:
    names = [c for c in table.column_names if len(c) == 3 and c[0] == "m" and c[1:].isdigit()]
    dim = len(names)
    if names != motor_columns(dim):
        full = motor_columns(max(int(c[1:]) for c in names) + 1)
        missing = [c for c in full if c not in names]
        if missing:
            raise RunFileError(f"{path}: column '{missing[0]}' is missing (expected motor columns "
                               f"m00..{full[-1]} with none left out)")
        wrong = next(i for i, (a, b) in enumerate(zip(names, full)) if a != b)
        raise RunFileError(f"{path}: column '{names[wrong]}' is motor column {wrong}, expected "
                           f"'{full[wrong]}' (motor columns m00..{full[-1]} in order)")
    if dim == 0:
        raise RunFileError(f"{path}: column 'm00' is missing (expected motor columns m00..)")
    if expected is not None and dim != expected:
        raise RunFileError(f"{path}: motor dimension is {dim} (m00..m{dim - 1:02d}), expected {expected} "
                           f"(m00..m{expected - 1:02d}) as in the target motor space")
    return dim


def check_effects(path, effects: np.ndarray, task, names) -> None:
    """Saliency is 0 or 1; a displacement keeps the object near its arena (names: dx, dy, saliency)."""
    wrong = np.flatnonzero((effects[:, 2] != 0.0) & (effects[:, 2] != 1.0))
    if wrong.size:
        r = int(wrong[0])
        raise RunFileError(f"{path}: column '{names[2]}' row {r} is {float(effects[r, 2])!r}, expected 0 or 1")
    try:
        box = np.asarray(Task.from_dict(task).displacement_bounds, float)
    except ConfigError:
        return  # a bad task is named by the stage that uses it
    for i, name in enumerate(names[:2]):
        out = np.flatnonzero((effects[:, i] < box[i, 0]) | (effects[:, i] > box[i, 1]))
        if out.size:
            r = int(out[0])
            raise RunFileError(f"{path}: column '{name}' row {r} is {float(effects[r, i])!r} mm, expected a "
                               f"displacement in [{box[i, 0]:g}, {box[i, 1]:g}] (the object stays on the table around its arena)")
