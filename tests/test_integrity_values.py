"""Impossible values get one line each instead of a silent guess or a traceback."""

import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from reuse.store import runfiles as rf
from reuse.cli import main
from reuse.errors import ConfigError
from reuse.sim.task import Task, load_tasks
from tests.test_runfiles import _meta, _steps


@pytest.fixture
def run_file(tmp_path):
    return rf.write_run(_steps(np.random.default_rng(2), n=10), tmp_path / "run.parquet", _meta(), 26)


def _edit(path, column=None, values=None, drop=None, meta=None):
    """Rewrite a run file as a user would edit it (its metadata kept, its checksum dropped)."""
    table = pq.read_table(path)
    md = dict(table.schema.metadata)
    if column is not None:
        table = table.set_column(table.column_names.index(column), column, pa.array(values, pa.float64()))
    if drop is not None:
        table = table.drop_columns([drop])
    if meta is not None:
        md[b"reuse"] = json.dumps(meta).encode()
        md.pop(b"reuse.sha256")
    pq.write_table(table.replace_schema_metadata(md), path)


def _transfer_error(capsys, run_file, *parts):
    assert main(["transfer", "--source", str(run_file), "--out", str(run_file.with_name("b.parquet"))]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    for p in parts:
        assert p in err, err
    assert not run_file.with_name("b.parquet").exists()


def test_a_displacement_outside_the_arena(run_file, capsys):
    dx = pq.read_table(run_file).column("dx").to_numpy().copy()
    dx[4] = 1e9
    _edit(run_file, "dx", dx)
    _transfer_error(capsys, run_file, "run.parquet: column 'dx' row 4 is 1000000000.0 mm", "around its arena")


def test_an_object_pushed_through_a_wall_is_kept():
    """A pinned cube2 can be pushed through the 20 mm wall (seen at dy = -116 mm in the full default run: 30 of 80 000 interactions, all cube2): the
    limit refuses corrupt values, not what the simulation produced."""
    box = np.asarray(load_tasks()["cube2"].displacement_bounds)
    assert box[1, 0] < -116.3 < box[1, 1] and box[0, 1] < 1e9


def test_saliency_is_zero_or_one(run_file, capsys):
    s = pq.read_table(run_file).column("saliency").to_numpy().copy()
    s[3] = 0.5
    _edit(run_file, "saliency", s)
    _transfer_error(capsys, run_file, "run.parquet: column 'saliency' row 3 is 0.5, expected 0 or 1")


def test_an_empty_run_gives_no_bins(tmp_path, capsys):
    empty = rf.write_run([], tmp_path / "run.parquet", _meta(), 26)
    _transfer_error(capsys, empty, "run.parquet: has no rows, expected at least one interaction")
    # an empty bins file (written by an older version) is refused too, not reused as nothing
    bins = rf.write_bins([], np.empty((0, 3)), [], np.empty((0, 26)), tmp_path / "bins.parquet",
                         rf.make_metadata("bins", "bins", task=None, params={}, seed=1, backend="sim"))
    assert main(["reuse", "--task", "ball", "--bins", str(bins), "--seed", "1", "--n", "5", "--k-boot", "5",
                 "--out", str(tmp_path / "r.parquet")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "bins.parquet: has no rows" in err, err


def test_schema_version_true_is_not_one(run_file, capsys):
    meta = rf.read_run(run_file).meta
    _edit(run_file, meta={**meta, "schema_version": True})
    _transfer_error(capsys, run_file, "metadata field 'schema_version' is True, expected 1")


def test_a_removed_motor_column_is_named(run_file, capsys):
    _edit(run_file, drop="m05")
    _transfer_error(capsys, run_file, "run.parquet: column 'm05' is missing")


@pytest.mark.parametrize("argv,message", [
    (["--seed", "-1"], "--seed is -1, expected an integer >= 0"),
    (["--seed", "1", "--k-boot", "10", "--n", "5"], "--k-boot is 10, expected at most --n 5"),
])
def test_exploration_arguments(tmp_path, capsys, argv, message):
    out = tmp_path / "x.parquet"
    assert main(["explore", "--task", "cube", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err, err
    assert not out.exists() and not (tmp_path / "x.parquet.journal").exists()


def test_a_task_outside_its_arena(tmp_path, capsys):
    cube = load_tasks()["cube"].to_dict()
    with pytest.raises(ConfigError, match=r"'position_mm' y is 200, expected a value in \[-137.5, 137.5\]"):
        Task.from_dict({**cube, "position_mm": [245.0, 200.0]})
    task = json.dumps({**cube, "position_mm": [500.0, 0.0]})
    assert main(["explore", "--task", task, "--seed", "1", "--n", "5", "--k-boot", "5",
                 "--out", str(tmp_path / "x.parquet")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "'position_mm' x is 500" in err, err
    for t in load_tasks().values():  # every shipped task sits inside its arena
        assert Task.from_dict(t.to_dict()) == t
