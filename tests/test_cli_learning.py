"""CLI explore -> transfer -> reuse -> evaluate on the real scene, help texts, bad input."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from reuse.cli import main
from reuse.store.runfiles import read_bins, read_evaluation, read_run, sha256_file

ROOT = Path(__file__).resolve().parent.parent
SMALL = ["--n", "60", "--k-boot", "35"]


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    d = tmp_path_factory.mktemp("chain")
    assert main(["explore", "--task", "cube", "--seed", "4", *SMALL, "--out", str(d / "src.parquet")]) == 0
    assert main(["transfer", "--source", str(d / "src.parquet"), "--out", str(d / "bins.parquet")]) == 0
    assert main(["reuse", "--task", "ball", "--bins", str(d / "bins.parquet"), "--seed", "5", *SMALL,
                 "--out", str(d / "tgt.parquet")]) == 0
    assert main(["evaluate", "--task", "ball", "--run", str(d / "tgt.parquet"), "--out", str(d / "ev.parquet")]) == 0
    return d


def test_chain_files_are_valid_and_linked(chain):
    src = read_run(chain / "src.parquet", motor_dim=26)
    assert src.n == 60 and src.meta["kind"] == "explore" and src.meta["params"]["k_boot"] == 35
    assert "p_transfer" not in src.meta["params"]
    bins = read_bins(chain / "bins.parquet", motor_dim=26)
    np.testing.assert_array_equal(bins.columns["commands"], src.columns["commands"][bins.columns["source_row"]])
    assert bins.meta["inputs"] == {str(chain / "src.parquet"): sha256_file(chain / "src.parquet")}
    tgt = read_run(chain / "tgt.parquet")
    assert tgt.meta["kind"] == "reuse" and tgt.meta["task"]["name"] == "ball"
    assert tgt.meta["params"]["p_transfer"] == 0.5
    reused = tgt.columns["strategy"] == "reuse"
    assert reused.sum() > 5
    rows = tgt.columns["source_row"][reused]
    assert len(set(rows.tolist())) == len(rows)
    np.testing.assert_array_equal(tgt.columns["commands"][reused], src.columns["commands"][rows])
    ev = read_evaluation(chain / "ev.parquet")
    assert ev.columns["t"].tolist() == [1, 2, 3, 4, 5, 10, 15, 20, 25, 50, 60]
    assert np.all(np.diff(ev.columns["error_mean"]) <= 0)
    assert ev.columns["test_goals"].shape == (150, 3)


def test_learner_and_abandon_flags_reach_the_run(chain):
    out = chain / "nn.parquet"
    assert main(["reuse", "--task", "ball", "--bins", str(chain / "bins.parquet"), "--seed", "5", *SMALL,
                 "--learner", "nn-mutate", "--mutation", "0.1", "--abandon", "--abandon-window", "12",
                 "--abandon-min-salient-fraction", "0.95", "--saliency-weight", "1", "--out", str(out)]) == 0
    run = read_run(out)
    p = run.meta["params"]
    assert (p["learner"], p["mutation"], p["abandon"], p["abandon_window"]) == ("nn-mutate", 0.1, True, 12)
    assert p["abandon_min_salient_fraction"] == 0.95 and p["saliency_weight"] == 1.0
    reused = np.flatnonzero(run.columns["strategy"] == "reuse")
    stopped = run.meta["reuse_abandoned_at"]
    # abandoned after 12 reuse steps unless at least 95 % of them touched the ball
    assert (stopped is None and len(reused) > 12) or (stopped == reused[11] + 1 and len(reused) == 12)
    goal = np.isin(run.columns["strategy"], ["goal-random", "goal-cell"])
    assert goal.any() and not np.isnan(run.columns["predictions"][goal]).any()
    with pytest.raises(SystemExit):
        main(["explore", "--task", "ball", "--seed", "1", "--learner", "newton", "--out", str(out)])


def test_evaluation_can_be_recomputed_from_the_metadata_and_reexecuted(chain):
    ev = read_evaluation(chain / "ev.parquet")
    effects = read_run(chain / "tgt.parquet").columns["effects"]
    goals = ev.columns["test_goals"]
    d = np.linalg.norm(goals[:, None, :] - effects[None, :, :], axis=-1)
    np.testing.assert_allclose(ev.columns["error_mean"], [d[:, :t].min(1).mean() for t in ev.columns["t"]])
    assert main(["evaluate", "--task", "ball", "--run", str(chain / "tgt.parquet"), "--reexecute",
                 "--out", str(chain / "ev2.parquet")]) == 0
    again = read_evaluation(chain / "ev2.parquet")
    for c in ("error_mean", "error_median", "coverage_mm2"):
        np.testing.assert_array_equal(again.columns[c], ev.columns[c])


def test_same_seed_same_file_rows(chain, tmp_path):
    assert main(["explore", "--task", "cube", "--seed", "4", *SMALL, "--out", str(tmp_path / "again.parquet")]) == 0
    a = pq.read_table(chain / "src.parquet").replace_schema_metadata(None)
    b = pq.read_table(tmp_path / "again.parquet").replace_schema_metadata(None)
    assert a.equals(b)


def test_task_as_json_object(tmp_path):
    from reuse.sim.task import load_tasks

    spec = json.dumps(load_tasks()["cube2"].to_dict())
    assert main(["explore", "--task", spec, "--seed", "1", "--n", "5", "--k-boot", "5",
                 "--out", str(tmp_path / "r.parquet")]) == 0
    meta = read_run(tmp_path / "r.parquet").meta
    assert meta["task"]["position_mm"] == [245.0, -100.0] and meta["inputs"] == {}


def test_help_documents_every_parameter(capsys):
    for cmd, flags in {
        "explore": ["--task", "--seed", "--n", "--k-boot", "--p-goal", "--p-random", "--grid-cells",
                    "--saliency-cells", "--lwlr-k", "--inverse-maxiter", "--inverse-ftol", "--inverse-gtol",
                    "--inverse-gradient", "--inverse-objective", "--inverse-maxls", "--saliency-weight", "--learner", "--mutation", "--out", "--resume", "--backend", "--port", "--hardware-config"],
        "reuse": ["--bins", "--p-transfer", "--k-boot", "--p-goal", "--p-random", "--resume", "--abandon",
                  "--abandon-window", "--abandon-min-salient-fraction", "--learner"],
        "transfer": ["--source", "--out", "--grid-cells", "--saliency-cells"],
        "evaluate": ["--task", "--run", "--out", "--n-goals", "--coverage-radius-mm", "--reexecute"],
    }.items():
        with pytest.raises(SystemExit):
            main([cmd, "--help"])
        text = capsys.readouterr().out
        for flag in flags:
            assert flag in text, (cmd, flag)
    with pytest.raises(SystemExit):
        main(["explore", "--help"])
    text = capsys.readouterr().out
    for default in ("1000", "300", "0.9", "0.8", "20"):
        assert f"default {default}" in text


def _cli(*args):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "reuse", *args], env=env, cwd=ROOT, capture_output=True,
                          text=True)


def _one_line_error(proc, *needles):
    assert proc.returncode == 2, proc.stderr
    lines = [l for l in proc.stderr.splitlines() if l.startswith("error:")]
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    for n in needles:
        assert n in lines[0], lines[0]


def test_bad_input_gives_one_line_errors(chain, tmp_path):
    _one_line_error(_cli("explore", "--task", "cube", "--seed", "1", "--p-goal", "1.5", "--out", "x.parquet"),
                    "--p-goal", "[0, 1]")
    _one_line_error(_cli("explore", "--task", "sphere", "--seed", "1", "--out", str(tmp_path / "x.parquet")),
                    "unknown task 'sphere'")
    # bins whose motor dimension differs from the target's
    t = pq.read_table(chain / "bins.parquet")
    short = t.drop_columns([f"m{i:02d}" for i in range(20, 26)])
    pq.write_table(short, tmp_path / "short.parquet")
    _one_line_error(_cli("reuse", "--task", "ball", "--bins", str(tmp_path / "short.parquet"), "--seed", "1",
                         "--out", str(tmp_path / "x.parquet")),
                    "short.parquet", "motor dimension is 20", "expected 26")
    # a run file with NaN
    r = pq.read_table(chain / "src.parquet")
    dx = r.column("dx").to_numpy().copy()
    dx[3] = np.nan
    pq.write_table(r.set_column(r.column_names.index("dx"), "dx", pa.array(dx)), tmp_path / "nan.parquet")
    _one_line_error(_cli("transfer", "--source", str(tmp_path / "nan.parquet"), "--out", str(tmp_path / "b.parquet")),
                    "nan.parquet", "column 'dx' row 3")
    _one_line_error(_cli("evaluate", "--task", "cube", "--run", str(chain / "tgt.parquet"),
                         "--out", str(tmp_path / "e.parquet")), "tgt.parquet", "'task'", "'ball'")
    assert not (tmp_path / "x.parquet").exists() and not (tmp_path / "e.parquet").exists()


def test_progress_bar_only_on_a_terminal(tmp_path):
    import fcntl
    import pty
    import struct
    import termios

    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    args = [sys.executable, "-m", "reuse", "explore", "--task", "cube", "--seed", "1", "--n", "6", "--k-boot", "6"]
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # a sized terminal
    proc = subprocess.Popen(args + ["--out", str(tmp_path / "tty.parquet")], env=env, cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    proc.wait()
    os.close(master)
    assert proc.returncode == 0
    assert b"6/6" in b"".join(chunks)  # tqdm drew the bar on the terminal
    piped = _cli(*args[3:], "--out", str(tmp_path / "pipe.parquet"))
    assert piped.returncode == 0 and "6/6" not in piped.stderr and "it/s" not in piped.stderr


def test_flag_defaults_are_the_parameter_defaults():
    """One source: with no flag given, the CLI builds exactly ExplorationParams()."""
    from reuse.cli import build_parser
    from reuse.cli.learning import _params
    from reuse.exploration.explore import ExplorationParams

    parser = build_parser()
    args = parser.parse_args(["reuse", "--task", "ball", "--bins", "b.parquet", "--seed", "0", "--out", "r.parquet"])
    assert _params(args, reuse=True) == ExplorationParams()
    args = parser.parse_args(["explore", "--task", "ball", "--seed", "0", "--out", "r.parquet"])
    assert _params(args, reuse=False) == ExplorationParams()
    args = parser.parse_args(["explore", "--task", "ball", "--seed", "0", "--out", "r.parquet", "--k-boot", "7",
                              "--learner", "nn-mutate"])
    assert _params(args, reuse=False) == ExplorationParams(k_boot=7, learner="nn-mutate")
