"""Run files: Parquet tables with a versioned schema and provenance metadata (docs/SCHEMAS.md).

Three schemas, each with its own version (SCHEMA_VERSIONS): ``run`` (one row per interaction of
EXPLORE / REUSE or a hardware replay), ``bins`` (TRANSFER output) and ``evaluation`` (e(t) and
coverage). Readers also accept the older versions in READABLE_VERSIONS. Every file
carries the metadata key ``reuse`` (a JSON object: schema, schema_version, kind, task, params,
seed, backend, code_version, inputs {path: sha256}, plus schema extras). Nothing in it depends on
the host or the time, so the same run gives the same bytes; when and where go to the log.

Writers build the table from plain arrays and replace the target atomically (temp file in the
same folder, fsync, os.replace), with page checksums (reuse.store.parquetio). Readers check everything a later stage relies on and raise
RunFileError naming the file and the field.
"""

from __future__ import annotations

import functools
import hashlib
import json
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .. import __version__
from ..errors import RunFileError
from ..exploration.step import Step  # the record a run file holds one row of (re-exported)
from .parquetio import read_json_table, write_table
from ..profiling import timed_function
from .runcheck import check_effects as _check_effects, column as _column, is_int as _is_int, motor_columns  # noqa: F401
from .runcheck import motor_dim as _motor_dim

# run 2 added the forward model's prediction for goal-babbling commands (pred_dx, pred_dy,
# pred_saliency); a version-1 run file reads with those all null
SCHEMA_VERSIONS = {"run": 2, "bins": 1, "evaluation": 1}
READABLE_VERSIONS = {"run": (1, 2), "bins": (1,), "evaluation": (1,)}
METADATA_KEY = b"reuse"
STRATEGIES = ("motor", "goal-random", "goal-cell", "reuse")
GOAL_STRATEGIES = ("goal-random", "goal-cell")
KINDS = {"run": ("explore", "reuse", "replay"), "bins": ("bins",), "evaluation": ("evaluation",)}
BACKENDS = ("sim", "hardware")
EFFECT_COLUMNS = ("dx", "dy", "saliency")
GOAL_COLUMNS = ("goal_dx", "goal_dy", "goal_saliency")
PREDICTION_COLUMNS = ("pred_dx", "pred_dy", "pred_saliency")
MARKER_COLUMNS = ("marker_time_s", "marker_x", "marker_y", "marker_z")
CELL_COLUMNS = ("cell_dx", "cell_dy", "cell_saliency")
EVALUATION_COLUMNS = ("t", "error_mean", "error_median", "coverage_mm2")


# -- metadata -------------------------------------------------------------------------------

def sha256_file(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _git(root: Path, *args) -> str | None:
    """A git command's output in the source tree, None when it fails (no git, no repository).
    No optional locks: a run must not take the index lock from someone committing."""
    try:
        out = subprocess.run(["git", "--no-optional-locks", "-C", str(root), *args],
                             capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """Package version plus the git commit of the source tree when there is one, and `.dirty`
    when the package's files are not that commit's (modified, staged, deleted or untracked, or
    their state unknown). A mark, not a digest of the changes: both runs of one tree record the
    same version."""
    package = Path(__file__).resolve().parents[1]
    commit = _git(package.parent, "rev-parse", "--short=12", "HEAD")
    if not commit:
        return __version__
    status = _git(package.parent, "status", "--porcelain", "--", package.name)
    return f"{__version__}+g{commit}" + ("" if status == "" else ".dirty")


def make_metadata(schema: str, kind: str, *, task: dict | None, params: dict, seed: int | None,
                  backend: str, inputs=(), **extra) -> dict:
    """The provenance record stored under the ``reuse`` key of a file."""
    if kind not in KINDS[schema]:
        raise ValueError(f"kind {kind!r} is not a {schema} kind")
    return {
        "schema": schema,
        "schema_version": SCHEMA_VERSIONS[schema],
        "kind": kind,
        "task": task,
        "params": params,
        "seed": seed,
        "backend": backend,
        "code_version": code_version(),
        "inputs": {str(p): sha256_file(p) for p in inputs},
        **extra,
    }


def _write(table: pa.Table, meta: dict, path) -> Path:
    return write_table(table, meta, path)


# -- run (explore / reuse / replay) -----------------------------------------------------------

def run_table(steps: list[Step], motor_dim: int, marker_paths: bool = False) -> pa.Table:
    n = len(steps)
    cols: dict[str, pa.Array] = {
        "t": pa.array([s.t for s in steps], pa.int64()),
        "strategy": pa.array([s.strategy for s in steps], pa.string()),
    }
    X = np.array([s.command for s in steps], float).reshape(n, motor_dim)
    for i, name in enumerate(motor_columns(motor_dim)):
        cols[name] = pa.array(X[:, i], pa.float64())
    Y = np.array([s.effect for s in steps], float).reshape(n, 3)
    for i, name in enumerate(EFFECT_COLUMNS):
        cols[name] = pa.array(Y[:, i], pa.float64())
    for i, name in enumerate(GOAL_COLUMNS):
        cols[name] = pa.array([None if s.goal is None else float(s.goal[i]) for s in steps], pa.float64())
    for i, name in enumerate(PREDICTION_COLUMNS):
        cols[name] = pa.array([None if s.prediction is None else float(s.prediction[i]) for s in steps],
                              pa.float64())
    cols["source_row"] = pa.array([s.source_row for s in steps], pa.int64())
    cols["truncated"] = pa.array([bool(s.truncated) for s in steps], pa.bool_())
    if marker_paths:
        for name, key in zip(MARKER_COLUMNS, ("time_s", "x", "y", "z")):
            cols[name] = pa.array([None if s.marker is None else [float(v) for v in s.marker[key]]
                                   for s in steps], pa.list_(pa.float64()))
    return pa.table(cols)


@timed_function("parquet_io")
def write_run(steps: list[Step], path, meta: dict, motor_dim: int, marker_paths: bool = False) -> Path:
    return _write(run_table(steps, motor_dim, marker_paths), meta, path)


# -- reading and validation -------------------------------------------------------------------

@dataclass
class Loaded:
    path: Path
    table: pa.Table
    meta: dict
    columns: dict = field(default_factory=dict)  # name -> numpy array (validated columns)

    @property
    def n(self) -> int:
        return self.table.num_rows


def _open(path, schema: str) -> tuple[pa.Table, dict]:
    path = Path(path)
    table, meta = read_json_table(path, f"a reuse {schema} file")
    if meta.get("schema") != schema:
        raise RunFileError(f"{path}: metadata field 'schema' is {meta.get('schema')!r}, expected {schema!r}")
    if not _is_int(meta.get("schema_version")) or meta.get("schema_version") not in READABLE_VERSIONS[schema]:
        raise RunFileError(f"{path}: metadata field 'schema_version' is {meta.get('schema_version')!r}, "
                           f"expected {' or '.join(map(str, READABLE_VERSIONS[schema]))}")
    if meta.get("kind") not in KINDS[schema]:
        raise RunFileError(f"{path}: metadata field 'kind' is {meta.get('kind')!r}, expected one of "
                           f"{list(KINDS[schema])}")
    for key in ("task", "params", "seed", "backend", "code_version", "inputs"):
        if key not in meta:
            raise RunFileError(f"{path}: metadata field '{key}' is missing")
    if meta["backend"] not in BACKENDS:
        raise RunFileError(f"{path}: metadata field 'backend' is {meta['backend']!r}, expected one of "
                           f"{list(BACKENDS)}")
    if not isinstance(meta["params"], dict):
        raise RunFileError(f"{path}: metadata field 'params' must be a JSON object")
    if not isinstance(meta["task"], dict) and (schema == "run" or meta["task"] is not None):
        raise RunFileError(f"{path}: metadata field 'task' is {json.dumps(meta['task'])[:80]}, expected a JSON "
                           f"object (the task's keys)")
    return table, meta


@timed_function("parquet_io")
def read_run(path, motor_dim: int | None = None) -> Loaded:
    """Validated run file; ``columns`` holds commands (n, d), effects (n, 3), goals, etc."""
    table, meta = _open(path, "run")
    dim = _motor_dim(path, table, motor_dim)
    n = table.num_rows
    t = _column(path, table, "t", "int")
    if not np.array_equal(t, np.arange(n)):
        row = int(np.flatnonzero(t != np.arange(n))[0])
        raise RunFileError(f"{path}: column 't' row {row} is {t[row]}, expected {row} (rows 0..n-1 in order)")
    strategy = _column(path, table, "strategy", "string")
    bad = [i for i, s in enumerate(strategy) if s not in STRATEGIES]
    if bad:
        raise RunFileError(f"{path}: column 'strategy' row {bad[0]} is {strategy[bad[0]]!r}, expected one of "
                           f"{list(STRATEGIES)}")
    commands = np.column_stack([_column(path, table, c, "float") for c in motor_columns(dim)]) \
        if n else np.empty((0, dim))
    effects = np.column_stack([_column(path, table, c, "float") for c in EFFECT_COLUMNS]) \
        if n else np.empty((0, 3))
    goals = np.column_stack([_column(path, table, c, "float", nullable=True) for c in GOAL_COLUMNS]) \
        if n else np.empty((0, 3))
    is_goal = np.isin(strategy, GOAL_STRATEGIES)
    for i, c in enumerate(GOAL_COLUMNS):
        wrong = np.flatnonzero(np.isnan(goals[:, i]) == is_goal)
        if wrong.size:
            r = wrong[0]
            raise RunFileError(f"{path}: column '{c}' row {r} is {'null' if is_goal[r] else goals[r, i]}, "
                               f"expected {'a goal' if is_goal[r] else 'null'} for strategy {strategy[r]!r}")
    predictions = _predictions(path, table, meta, strategy, is_goal)
    source_row = _column(path, table, "source_row", "int", nullable=True)
    is_reuse = strategy == "reuse"
    wrong = np.flatnonzero((source_row < 0) == is_reuse)
    if wrong.size:
        r = wrong[0]
        raise RunFileError(f"{path}: column 'source_row' row {r} is "
                           f"{'null' if is_reuse[r] else source_row[r]}, expected "
                           f"{'a row index' if is_reuse[r] else 'null'} for strategy {strategy[r]!r}")
    _check_effects(path, effects, meta["task"], EFFECT_COLUMNS)
    truncated = _column(path, table, "truncated", "bool")
    cols = {"t": t, "strategy": strategy, "commands": commands, "effects": effects, "goals": goals,
            "predictions": predictions, "source_row": source_row, "truncated": truncated}
    present = [c for c in MARKER_COLUMNS if c in table.column_names]
    if present and len(present) != len(MARKER_COLUMNS):
        missing = sorted(set(MARKER_COLUMNS) - set(present))[0]
        raise RunFileError(f"{path}: column '{missing}' is missing (marker path columns come together)")
    return Loaded(Path(path), table, meta, cols)


def _predictions(path, table: pa.Table, meta: dict, strategy, is_goal) -> np.ndarray:
    """(n, 3) predicted effects, NaN where null: only goal rows may hold one, all three or none.

    Version-1 files have no prediction columns: all null."""
    n = table.num_rows
    if meta["schema_version"] == 1:
        return np.full((n, 3), np.nan)
    pred = np.column_stack([_column(path, table, c, "float", nullable=True) for c in PREDICTION_COLUMNS]) \
        if n else np.empty((0, 3))
    null = np.isnan(pred)
    for i, c in enumerate(PREDICTION_COLUMNS):
        wrong = np.flatnonzero(~null[:, i] & ~is_goal)
        if wrong.size:
            r = wrong[0]
            raise RunFileError(f"{path}: column '{c}' row {r} is {pred[r, i]}, expected null for strategy "
                               f"{strategy[r]!r} (only goal babbling records a prediction)")
        wrong = np.flatnonzero(null[:, i] != null[:, 0])
        if wrong.size:
            r = wrong[0]
            raise RunFileError(f"{path}: column '{c}' row {r} is {'null' if null[r, i] else pred[r, i]}, "
                               f"expected {'null' if null[r, 0] else 'a value'} like 'pred_dx' "
                               f"(the prediction columns are null together)")
    return pred


@timed_function("parquet_io")
def read_steps(path, motor_dim: int | None = None) -> list[Step]:
    """Run file back to Step records (marker paths included when present)."""
    run = read_run(path, motor_dim)
    c = run.columns
    markers = None
    if "marker_x" in run.table.column_names:
        markers = {k: run.table.column(n).to_pylist() for k, n in zip(("time_s", "x", "y", "z"), MARKER_COLUMNS)}
    return [Step(t=int(c["t"][i]), strategy=str(c["strategy"][i]), command=c["commands"][i].copy(),
                 effect=c["effects"][i].copy(), truncated=bool(c["truncated"][i]),
                 goal=None if np.isnan(c["goals"][i, 0]) else c["goals"][i].copy(),
                 source_row=None if c["source_row"][i] < 0 else int(c["source_row"][i]),
                 prediction=None if np.isnan(c["predictions"][i, 0]) else c["predictions"][i].copy(),
                 marker=None if markers is None or markers["x"][i] is None
                 else {k: markers[k][i] for k in markers})
            for i in range(run.n)]


# -- bins -----------------------------------------------------------------------------------

@timed_function("parquet_io")
def write_bins(bin_id, cells, source_row, commands, path, meta: dict) -> Path:
    commands = np.asarray(commands, float)
    cells = np.asarray(cells, np.int64).reshape(-1, 3)
    cols = {"bin_id": pa.array(np.asarray(bin_id, np.int64), pa.int64())}
    for i, name in enumerate(CELL_COLUMNS):
        cols[name] = pa.array(cells[:, i], pa.int64())
    cols["source_row"] = pa.array(np.asarray(source_row, np.int64), pa.int64())
    for i, name in enumerate(motor_columns(commands.shape[1])):
        cols[name] = pa.array(commands[:, i], pa.float64())
    return _write(pa.table(cols), meta, path)


@timed_function("parquet_io")
def read_bins(path, motor_dim: int | None = None) -> Loaded:
    table, meta = _open(path, "bins")
    dim = _motor_dim(path, table, motor_dim)
    if table.num_rows == 0:
        raise RunFileError(f"{path}: has no rows, expected at least one binned command (was the source run empty?)")
    cols = {name: _column(path, table, name, "int") for name in ("bin_id",) + CELL_COLUMNS + ("source_row",)}
    for name in CELL_COLUMNS + ("source_row", "bin_id"):
        neg = np.flatnonzero(cols[name] < 0)
        if neg.size:
            raise RunFileError(f"{path}: column '{name}' row {neg[0]} is {cols[name][neg[0]]}, "
                               f"expected a non-negative integer")
    dup = np.flatnonzero(np.diff(np.sort(cols["source_row"])) == 0)
    if dup.size:
        raise RunFileError(f"{path}: column 'source_row' holds {np.sort(cols['source_row'])[dup[0]]} twice, "
                           f"expected each source row in one bin")
    n = table.num_rows
    cols["commands"] = np.column_stack([_column(path, table, c, "float") for c in motor_columns(dim)]) \
        if n else np.empty((0, dim))
    return Loaded(Path(path), table, meta, cols)


# -- evaluation -----------------------------------------------------------------------------

@timed_function("parquet_io")
def write_evaluation(t, error_mean, error_median, coverage_mm2, path, meta: dict) -> Path:
    if "test_goals" not in meta:
        raise ValueError("evaluation metadata needs test_goals")
    table = pa.table({
        "t": pa.array(np.asarray(t, np.int64), pa.int64()),
        "error_mean": pa.array(np.asarray(error_mean, float), pa.float64()),
        "error_median": pa.array(np.asarray(error_median, float), pa.float64()),
        "coverage_mm2": pa.array(np.asarray(coverage_mm2, float), pa.float64()),
    })
    return _write(table, meta, path)


@timed_function("parquet_io")
def read_evaluation(path) -> Loaded:
    table, meta = _open(path, "evaluation")
    cols = {"t": _column(path, table, "t", "int")}
    for name in EVALUATION_COLUMNS[1:]:
        cols[name] = _column(path, table, name, "float")
    goals = meta.get("test_goals")
    try:
        g = np.asarray(goals, dtype=float)
    except (TypeError, ValueError):
        g = np.empty(0)
    if g.ndim != 2 or g.shape[1] != 3 or not np.all(np.isfinite(g)):
        raise RunFileError(f"{path}: metadata field 'test_goals' must be a list of [dx, dy, saliency] goals")
    cols["test_goals"] = g
    return Loaded(Path(path), table, meta, cols)
