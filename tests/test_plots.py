"""Figures from synthetic Parquet files of the documented schemas: what each panel shows, units,
titles, counts, and deterministic PNG + SVG output."""

import json

import numpy as np
import pandas as pd
import pytest

from reuse.store import runfiles as rf
from reuse.plots import (Style, coverage_curves, effects_frame, end_positions, error_curves,
                         reused_command, robustness, save_figure, sweep_advantage, sweep_summary)
from reuse.plots.workflow import curves_from_inputs, select_reused_command
from reuse.sim.task import load_tasks

TICKS = np.array([1, 2, 3, 4, 5, 10, 15, 20, 25, 50, 75, 100])


def _eval(path, errors, coverage=None, task="ball"):
    meta = rf.make_metadata("evaluation", "evaluation", task=load_tasks()[task].to_dict(), params={}, seed=0,
                            backend="sim", test_goals=[[0.0, 0.0, 1.0]])
    errors = np.asarray(errors, float)
    cov = np.asarray(coverage if coverage is not None else np.linspace(0, 1000, len(TICKS)), float)
    rf.write_evaluation(TICKS, errors, errors, cov, path, meta)
    return str(path)


@pytest.fixture
def curves(tmp_path):
    """cube->ball with reuse (3 reps, error 50+r) and EXPLORE on ball (3 reps, error 100+10 r)."""
    reuse_paths, reuse_labels, explore_paths, explore_labels = [], [], [], []
    for r in range(3):
        reuse_paths.append(_eval(tmp_path / f"re{r}.parquet", np.full(len(TICKS), 50.0 + r)))
        reuse_labels.append(["cube", "ball", r])
        explore_paths.append(_eval(tmp_path / f"ex{r}.parquet", np.full(len(TICKS), 100.0 + 10 * r),
                                   coverage=np.full(len(TICKS), 200.0 * (r + 1))))
        explore_labels.append(["ball", r])
    return curves_from_inputs(reuse_paths, reuse_labels, explore_paths, explore_labels)


def _lines(ax):
    return {line.get_label(): line for line in ax.get_lines()}


def test_error_curves_median_per_condition_with_units_and_titles(curves):
    fig = error_curves(curves, ["cube->ball"])
    (ax,) = [a for a in fig.axes if a.get_visible()]
    assert ax.get_title() == "cube \u2192 ball"
    assert "(mm)" in ax.get_ylabel() and "interactions" in ax.get_xlabel()
    lines = _lines(ax)
    assert set(lines) == {"no reuse (n = 3)", "reuse (n = 3)"}
    np.testing.assert_allclose(lines["reuse (n = 3)"].get_ydata(), 51.0)  # median of 50, 51, 52
    np.testing.assert_allclose(lines["no reuse (n = 3)"].get_ydata(), 110.0)
    np.testing.assert_array_equal(lines["reuse (n = 3)"].get_xdata(), TICKS)


def test_coverage_and_robustness(curves):
    cov = coverage_curves(curves, ["cube->ball"])
    ax = cov.axes[0]
    assert "mm\u00b2" in ax.get_ylabel()
    np.testing.assert_allclose(_lines(ax)["no reuse (n = 3)"].get_ydata(), 400.0)
    rob = robustness(curves, "cube->ball")
    ax = rob.axes[0]
    assert "s.d." in rob._suptitle.get_text() and "dissimilar task" in rob._suptitle.get_text()
    assert "no dissimilar pair" in robustness(curves, "cube->ball", dissimilar=False)._suptitle.get_text()
    np.testing.assert_allclose(_lines(ax)["no reuse (n = 3)"].get_ydata(), 110.0)  # mean of 100, 110, 120


def _run(path, strategies, salient, kind="explore", task="cube", marker=False):
    steps = []
    for t, (s, sal) in enumerate(zip(strategies, salient)):
        steps.append(rf.Step(t=t, strategy=s, command=np.full(26, float(t)),
                             effect=np.array([10.0 * t * sal, -5.0 * sal, float(sal)]), truncated=False,
                             goal=np.array([1.0, 2.0, 1.0]) if s.startswith("goal") else None,
                             source_row=t if s == "reuse" else None))
    meta = rf.make_metadata("run", kind, task=load_tasks()[task].to_dict(), params={}, seed=0, backend="sim")
    rf.write_run(steps, path, meta, motor_dim=26)
    return str(path)


def test_end_positions_counts_per_strategy(tmp_path):
    explore = _run(tmp_path / "a.parquet", ["motor"] * 6 + ["goal-random", "goal-cell"] * 2, [0, 0, 0, 0, 0, 1] + [1, 1, 0, 1])
    reuse = _run(tmp_path / "b.parquet", ["motor", "reuse", "reuse", "goal-cell"], [0, 1, 0, 1], kind="reuse",
                 task="ball")
    fig = end_positions([("cube", effects_frame(explore), False), ("cube \u2192 ball", effects_frame(reuse), True)])
    texts = {ax.get_title(): [t.get_text() for t in ax.texts] for ax in fig.axes if ax.axison}
    assert texts["cube: all"] == ["4 / 10"]
    assert texts["cube: motor"] == ["1 / 6"]
    assert texts["cube: goal"] == ["3 / 4"]
    assert "cube: reuse" not in texts  # EXPLORE has no reuse panel
    assert texts["cube \u2192 ball: reuse"] == ["1 / 2"]
    assert texts["cube \u2192 ball: goal"] == ["1 / 1"]
    ax = next(a for a in fig.axes if a.get_title() == "cube: goal")
    assert ax.get_xlabel() == "" or "mm" in ax.get_xlabel()
    assert any("dx (mm)" == a.get_xlabel() for a in fig.axes)
    assert any("dy (mm)" == a.get_ylabel() for a in fig.axes)
    # only salient effects are drawn
    offsets = ax.collections[0].get_offsets()
    assert len(offsets) == 3


def test_select_reused_command_prefers_first_salient_reuse(tmp_path):
    path = _run(tmp_path / "r.parquet", ["motor", "reuse", "goal-cell", "reuse", "reuse"], [1, 0, 1, 1, 1],
                kind="reuse", task="ball")
    pick = select_reused_command(path)
    assert pick["t"] == 3 and pick["strategy"] == "reuse" and pick["source_row"] == 3
    assert pick["command"] == [3.0] * 26 and pick["inputs"] == {path: rf.sha256_file(path)}
    none_salient = _run(tmp_path / "s.parquet", ["motor", "reuse"], [1, 0], kind="reuse", task="ball")
    assert select_reused_command(none_salient)["t"] == 1


def test_reused_command_marks_first_contact_and_object_samples():
    t = np.linspace(0, 10, 1001)
    traj = pd.DataFrame({"time_s": t, "marker_x": 200 + t, "marker_y": np.zeros_like(t), "marker_z": 140 + 0 * t,
                         "object_x": 245 + np.clip(t - 5, 0, None), "object_y": 0 * t, "object_z": 145 + 0 * t})
    meta = {"task": load_tasks()["cube"].to_dict(), "first_contact_time_s": 5.0}
    fig = reused_command(traj, meta, "ball \u2192 cube", interval_s=0.5)
    ax = fig.axes[0]
    lines = _lines(ax)
    contact = lines["first contact (t = 5.00 s)"]
    assert contact.get_xdata()[0] == pytest.approx(205.0)
    assert len(lines["object centre every 0.5 s"].get_xdata()) == 21
    assert "mm" in ax.get_xlabel() and "mm" in ax.get_ylabel() and ax.get_title() == "ball \u2192 cube"


def test_sweep_advantage_and_summary(tmp_path):
    reuse_paths, reuse_labels, explore_paths, explore_labels = [], [], [], []
    for k in (10, 20):
        for r in range(2):
            explore_paths.append(_eval(tmp_path / f"e{k}{r}.parquet", np.full(len(TICKS), 100.0 + r)))
            explore_labels.append(["ball", k, 10, r])
            for p in (0.5, 1.0):
                reuse_paths.append(_eval(tmp_path / f"r{k}{r}{p}.parquet", np.full(len(TICKS), 100.0 - 20 * p)))
                reuse_labels.append(["cube", "ball", p, k, 10, r])
    adv = sweep_advantage(reuse_paths, reuse_labels, explore_paths, explore_labels, (5, 50))
    assert len(adv) == 8
    row = adv[(adv.p_transfer == 1.0) & (adv.rep == 1) & (adv.k_boot == 20)].iloc[0]
    assert row.advantage_mm == pytest.approx(101.0 - 80.0)
    fig = sweep_summary(adv, window=(5, 50))
    titles = [a.get_title() for a in fig.axes if a.get_visible()]
    assert titles == ["versus p_transfer", "versus k_boot", "versus grid"]
    assert all("(mm)" in a.get_ylabel() for a in fig.axes if a.get_visible())


def test_save_figure_is_deterministic_and_style_matters(curves, tmp_path):
    paths = []
    for i, style in enumerate([Style(), Style(), Style(style="darkgrid")]):
        png, svg = tmp_path / f"f{i}.png", tmp_path / f"f{i}.svg"
        save_figure(error_curves(curves, ["cube->ball"], style), png, svg, dpi=50)
        paths.append((png.read_bytes(), svg.read_bytes()))
    assert paths[0] == paths[1]  # same data + style -> identical bytes (no timestamps)
    assert paths[0][0] != paths[2][0]  # a style option changes the picture
    assert b"<dc:date>" not in paths[0][1] and paths[0][0][:8] == b"\x89PNG\r\n\x1a\n"
