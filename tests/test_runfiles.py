"""Run files: round trips, metadata, atomic writes, and the readers' one-line errors."""

import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from reuse.store import runfiles as rf
from reuse.errors import RunFileError
from reuse.sim.task import load_tasks


def _steps(rng, n=12, marker=False):
    steps = []
    for t in range(n):
        strategy = rf.STRATEGIES[t % 4]
        goal = np.array([rng.uniform(-150, 150), rng.uniform(-150, 150), 1.0]) \
            if strategy in rf.GOAL_STRATEGIES else None
        steps.append(rf.Step(t=t, strategy=strategy, command=rng.uniform(-400, 400, 26),
                             effect=np.array([rng.normal(), rng.normal(), float(t % 2)]),
                             truncated=bool(t % 3 == 0), goal=goal,
                             prediction=None if goal is None else goal + rng.normal(size=3),
                             source_row=t * 2 if strategy == "reuse" else None,
                             marker={"time_s": [0.0, 0.01], "x": [1.0, 2.0], "y": [0.0, 0.5],
                                     "z": [3.0, 3.0]} if marker else None))
    return steps


def _meta(kind="explore", schema="run", **extra):
    task = load_tasks()["cube"].to_dict()
    return rf.make_metadata(schema, kind, task=task, params={"n": 12}, seed=7, backend="sim", **extra)


def test_run_round_trip_and_metadata(rng, tmp_path):
    steps = _steps(rng)
    src = tmp_path / "input.txt"
    src.write_text("x")
    path = rf.write_run(steps, tmp_path / "run.parquet", _meta(inputs=[src]), motor_dim=26)
    back = rf.read_steps(path, motor_dim=26)
    for s, u in zip(steps, back):
        assert (s.t, s.strategy, s.source_row, s.truncated) == (u.t, u.strategy, u.source_row, u.truncated)
        np.testing.assert_array_equal(s.command, u.command)
        np.testing.assert_array_equal(s.effect, u.effect)
        assert (s.goal is None and u.goal is None) or np.array_equal(s.goal, u.goal)
        assert (s.prediction is None and u.prediction is None) or np.array_equal(s.prediction, u.prediction)
    run = rf.read_run(path)
    meta = run.meta
    assert meta["schema"] == "run" and meta["schema_version"] == 2 and meta["kind"] == "explore"
    assert meta["task"]["name"] == "cube" and meta["seed"] == 7 and meta["backend"] == "sim"
    assert meta["inputs"] == {str(src): rf.sha256_file(src)}
    assert meta["code_version"].startswith("0.")
    t = pq.read_table(path)
    assert t.column_names[:4] == ["t", "strategy", "m00", "m01"] and "m25" in t.column_names
    assert t.schema.field("goal_dx").type == pa.float64() and t.column("goal_dx").null_count == 6
    for name in rf.PREDICTION_COLUMNS:
        assert t.schema.field(name).type == pa.float64() and t.column(name).null_count == 6
    assert t.schema.field("source_row").type == pa.int64() and t.schema.field("truncated").type == pa.bool_()


def test_marker_path_columns(rng, tmp_path):
    path = rf.write_run(_steps(rng, marker=True), tmp_path / "hw.parquet", _meta(), 26, marker_paths=True)
    t = pq.read_table(path)
    assert t.schema.field("marker_x").type == pa.list_(pa.float64())
    assert rf.read_steps(path)[3].marker["y"] == [0.0, 0.5]


def test_writes_are_atomic(rng, tmp_path, monkeypatch):
    path = tmp_path / "run.parquet"
    rf.write_run(_steps(rng), path, _meta(), 26)
    before = path.read_bytes()

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(rf.pq, "write_table", boom)
    with pytest.raises(RuntimeError):
        rf.write_run(_steps(rng), path, _meta(), 26)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["run.parquet"]  # no temp file left


def _rewrite(path, table, meta=None):
    md = dict(table.schema.metadata or {})
    if meta is not None:
        md[b"reuse"] = json.dumps(meta).encode()
        md.pop(b"reuse.sha256", None)  # an edited file, not a corrupted one
    pq.write_table(table.replace_schema_metadata(md), path)


@pytest.fixture
def good(rng, tmp_path):
    path = rf.write_run(_steps(rng), tmp_path / "run.parquet", _meta(), 26)
    return path, pq.read_table(path), rf.read_run(path).meta


def test_wrong_schema_version(good):
    path, table, meta = good
    _rewrite(path, table, {**meta, "schema_version": 3})
    with pytest.raises(RunFileError, match=r"run.parquet: metadata field 'schema_version' is 3, expected 1 or 2$"):
        rf.read_run(path)


def test_versions_are_per_schema(rng, tmp_path):
    assert rf.SCHEMA_VERSIONS == {"run": 2, "bins": 1, "evaluation": 1}
    path = rf.write_bins([0], [[1, 2, 0]], [0], rng.uniform(-1, 1, (1, 26)), tmp_path / "b.parquet",
                         _meta("bins", "bins"))
    assert rf.read_bins(path).meta["schema_version"] == 1
    table = pq.read_table(path)
    _rewrite(path, table, {**rf.read_bins(path).meta, "schema_version": 2})
    with pytest.raises(RunFileError, match=r"b.parquet: metadata field 'schema_version' is 2, expected 1$"):
        rf.read_bins(path)


def test_version_1_run_files_read_with_null_predictions(good):
    """A run file as version 1 wrote it: no prediction columns."""
    path, table, meta = good
    _rewrite(path, table.drop_columns(list(rf.PREDICTION_COLUMNS)), {**meta, "schema_version": 1})
    run = rf.read_run(path)
    assert run.columns["predictions"].shape == (12, 3) and np.isnan(run.columns["predictions"]).all()
    steps = rf.read_steps(path)
    assert all(s.prediction is None for s in steps) and steps[1].goal is not None
    # a version-2 file must have them
    _rewrite(path, table.drop_columns(["pred_dy"]), meta)
    with pytest.raises(RunFileError, match=r"run.parquet: column 'pred_dy' is missing"):
        rf.read_run(path)


def _set(table, name, values):
    return table.set_column(table.column_names.index(name), name, pa.array(values, pa.float64()))


def test_predictions_only_on_goal_rows_and_together(good):
    path, table, _ = good
    pred = table.column("pred_dx").to_pylist()
    assert pred[0] is None and table.column("strategy")[0].as_py() == "motor"
    _rewrite(path, _set(table, "pred_dx", [1.5] + pred[1:]))
    with pytest.raises(RunFileError, match=r"column 'pred_dx' row 0 is 1.5, expected null for strategy 'motor'"):
        rf.read_run(path)
    sal = table.column("pred_saliency").to_pylist()
    assert sal[1] is not None
    _rewrite(path, _set(table, "pred_saliency", sal[:1] + [None] + sal[2:]))
    with pytest.raises(RunFileError, match=r"column 'pred_saliency' row 1 is null, expected a value"):
        rf.read_run(path)


def test_journal_steps_without_a_prediction_read_as_none(rng):
    step = _steps(rng)[1]
    d = step.to_json()
    np.testing.assert_array_equal(rf.Step.from_json(d).prediction, step.prediction)
    del d["prediction"]
    assert rf.Step.from_json(d).prediction is None


def test_missing_column(good):
    path, table, _ = good
    _rewrite(path, table.drop_columns(["dy"]))
    with pytest.raises(RunFileError, match=r"run.parquet: column 'dy' is missing"):
        rf.read_run(path)


def test_nan_value(good):
    path, table, _ = good
    dx = table.column("dx").to_numpy().copy()
    dx[5] = np.nan
    _rewrite(path, table.set_column(table.column_names.index("dx"), "dx", pa.array(dx)))
    with pytest.raises(RunFileError, match=r"run.parquet: column 'dx' row 5 is nan, expected a finite number"):
        rf.read_run(path)


def test_motor_dimension_mismatch(good):
    path, table, _ = good
    _rewrite(path, table.drop_columns([f"m{i:02d}" for i in range(20, 26)]))
    with pytest.raises(RunFileError, match=r"run.parquet: motor dimension is 20 \(m00..m19\), expected 26"):
        rf.read_run(path, motor_dim=26)


@pytest.mark.parametrize("change,message", [
    (lambda t, m: (t, {**m, "schema": "bins"}), "metadata field 'schema' is 'bins', expected 'run'"),
    (lambda t, m: (t, {k: v for k, v in m.items() if k != "seed"}), "metadata field 'seed' is missing"),
    (lambda t, m: (t, {**m, "backend": "vrep"}), "metadata field 'backend' is 'vrep'"),
    (lambda t, m: (t.set_column(1, "strategy", pa.array(["motor"] * t.num_rows)), m),
     "column 'goal_dx' row 1 is .*expected null for strategy 'motor'"),
    (lambda t, m: (t.set_column(0, "t", pa.array(np.arange(t.num_rows) + 1)), m), "column 't' row 0 is 1"),
    (lambda t, m: (t.set_column(t.column_names.index("dx"), "dx", t.column("dx").cast(pa.float32())), m),
     "column 'dx' has type float, expected double"),
])
def test_other_bad_runs(good, change, message):
    path, table, meta = good
    table, meta = change(table, meta)
    _rewrite(path, table, meta)
    with pytest.raises(RunFileError, match=message):
        rf.read_run(path)


def test_not_parquet_and_no_metadata(tmp_path):
    p = tmp_path / "junk.parquet"
    p.write_text("hello")
    with pytest.raises(RunFileError, match="junk.parquet: not a readable Parquet file"):
        rf.read_run(p)
    pq.write_table(pa.table({"t": [0]}), p)
    with pytest.raises(RunFileError, match="junk.parquet: metadata key 'reuse' is missing"):
        rf.read_run(p)
    with pytest.raises(RunFileError, match="nothere.parquet: no such file"):
        rf.read_run(tmp_path / "nothere.parquet")


def test_bins_round_trip_and_errors(rng, tmp_path):
    X = rng.uniform(-400, 400, size=(5, 26))
    meta = rf.make_metadata("bins", "bins", task=None, params={}, seed=None, backend="sim")
    path = rf.write_bins([0, 0, 1, 2, 2], [[1, 1, 0]] * 2 + [[3, 4, 1]] + [[5, 5, 1]] * 2, [0, 3, 1, 2, 4], X,
                         tmp_path / "bins.parquet", meta)
    b = rf.read_bins(path, motor_dim=26)
    np.testing.assert_array_equal(b.columns["commands"], X)
    assert b.columns["source_row"].tolist() == [0, 3, 1, 2, 4]
    with pytest.raises(RunFileError, match=r"bins.parquet: motor dimension is 26 \(m00..m25\), expected 20"):
        rf.read_bins(path, motor_dim=20)
    rf.write_bins([0, 1], [[0, 0, 0], [1, 1, 1]], [3, 3], X[:2], path, meta)
    with pytest.raises(RunFileError, match="column 'source_row' holds 3 twice"):
        rf.read_bins(path)
    with pytest.raises(RunFileError, match="metadata field 'schema' is 'bins', expected 'run'"):
        rf.read_run(path)


def test_evaluation_round_trip(tmp_path):
    goals = [[1.0, 2.0, 1.0], [3.0, 4.0, 1.0]]
    meta = rf.make_metadata("evaluation", "evaluation", task=None, params={}, seed=1, backend="sim",
                            test_goals=goals)
    path = rf.write_evaluation([1, 2], [5.0, 4.0], [5.0, 3.0], [0.0, 10.0], tmp_path / "e.parquet", meta)
    e = rf.read_evaluation(path)
    assert e.columns["t"].tolist() == [1, 2] and e.columns["test_goals"].tolist() == goals
    assert pq.read_table(path).column_names == ["t", "error_mean", "error_median", "coverage_mm2"]


@pytest.mark.parametrize("chunks", [[[1.0, 2.0]], [[1.0, None], [None, 4.0, None]], [[None], []], [[]]])
def test_null_mask_is_pyarrows_is_null(chunks):
    from reuse.store.runcheck import null_mask

    col = pa.chunked_array(chunks, pa.float64())
    assert null_mask(col).tolist() == col.is_null().to_pylist()
