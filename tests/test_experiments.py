"""The learners and abandon experiments without Snakemake: where each run lives (shared with the
main experiment when it is the same computation), the config checks, and the statistics, figures
and fragments on synthetic evaluation frames."""

import json

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from reuse.errors import ConfigError
from reuse.plots import Style
from reuse.plots.experiments import (ABANDONING, NO_REUSE, REUSE, abandon_claims, abandon_curves, abandon_markdown,
                                     learner_claims, learner_curves, learner_markdown, one_sided_lower, stop_summary)
from reuse.plots.experiments_results import abandon_fragment, learners_fragment
from reuse.workflow import config as wfconfig
from reuse.workflow import experiments as wfexp
from reuse.workflow.experiments import ABANDON_MODE, PLAIN_MODE
from reuse.workflow.params import Experiment
from tests.workflow_support import REPO

BASE = [REPO / "config/config.yaml", REPO / "config/tiny.yaml"]


def _experiments(files=BASE, **over):
    cfg, _ = wfconfig.load(files)
    cfg = wfconfig.merge(cfg, over)
    return wfexp.Experiments(Experiment(cfg, REPO))


def test_runs_of_the_main_learner_are_the_main_experiments_files():
    X = _experiments()
    L = X.E.layout
    main = X.main_kind
    assert X.explore("learners", main, "cube", 1) == L.explore("cube", 1)
    assert X.transfer("learners", main, "ball", 0) == L.transfer("ball", 0)
    assert X.reuse("abandon", main, PLAIN_MODE, "cube-ball", 0) == L.reuse("cube-ball", 0)
    assert X.evaluate("abandon", main, PLAIN_MODE, "cube-cube2", 1) == L.evaluate("reuse", "cube-cube2", 1)
    assert X.evaluate("learners", main, "explore", "ball", 1) == L.evaluate("explore", "ball", 1)


def test_other_runs_live_under_the_experiments_folder():
    X = _experiments()
    other = next(k for k in X.kinds if k != X.main_kind)
    assert X.explore("learners", other, "cube", 0) == f"data/tiny/learners/{other}/explore/cube/rep0.parquet"
    assert X.reuse("learners", other, PLAIN_MODE, "cube-ball", 2) == f"data/tiny/learners/{other}/reuse/cube-ball/rep2.parquet"
    main = X.main_kind
    assert X.reuse("abandon", main, ABANDON_MODE, "cube-ball", 0) == \
        f"data/tiny/abandon/{main}/reuse-abandoning/cube-ball/rep0.parquet"
    assert X.evaluate("abandon", main, ABANDON_MODE, "cube-ball", 0) == \
        f"data/tiny/abandon/{main}/evaluate/reuse-abandoning/cube-ball/rep0.parquet"
    # cube -> cube is not a pair of the tiny config, so even the main learner's run is the experiment's
    assert "cube-cube" not in X.E.pair
    assert X.reuse("learners", main, PLAIN_MODE, "cube-cube", 0) == f"data/tiny/learners/{main}/reuse/cube-cube/rep0.parquet"


def test_an_evaluation_reads_its_run_in_its_target_task():
    X = _experiments()
    assert X.run("abandon", X.main_kind, ABANDON_MODE, "cube-ball", 1) == X.reuse("abandon", X.main_kind, ABANDON_MODE,
                                                                                 "cube-ball", 1)
    assert X.run("learners", "nn-mutate", "explore", "ball", 0) == X.explore("learners", "nn-mutate", "ball", 0)
    assert X.evaluated_task(PLAIN_MODE, "cube-cube2") == "cube2" and X.evaluated_task("explore", "ball") == "ball"


def test_main_abandon_setting_decides_which_mode_is_shared():
    X = _experiments(reuse={"abandon": {"enabled": True}})
    main = X.main_kind
    assert X.reuse("abandon", main, ABANDON_MODE, "cube-ball", 0) == X.E.layout.reuse("cube-ball", 0)
    assert X.reuse("abandon", main, PLAIN_MODE, "cube-ball", 0) == f"data/tiny/abandon/{main}/reuse/cube-ball/rep0.parquet"


def test_flags_per_learner_and_mode():
    X = _experiments()
    assert "nn-mutate" in X.learner_flags("nn-mutate") and "nn-mutate" not in X.learner_flags("lwlr-lbfgsb")
    assert X.abandon_flags(PLAIN_MODE) == ""
    assert "--abandon " in X.abandon_flags(ABANDON_MODE) + " "
    assert f"--abandon-window {X.abandon_rule['window']}" in X.abandon_flags(ABANDON_MODE)


def test_inputs_and_labels_align():
    X = _experiments()
    ins, labels = X.learner_inputs(), X.learner_labels()
    assert len(ins["reuse"]) == len(labels["reuse"]) == len(X.kinds) * len(X.pairs["learners"]) * X.reps["learners"]
    for path, (kind, source, target, rep) in zip(ins["reuse"], labels["reuse"]):
        assert path == X.evaluate("learners", kind, PLAIN_MODE, f"{source}-{target}", rep)
    ab = X.abandon_inputs()
    assert len(ab["abandoning"]) == len(ab["runs_abandoning"]) == len(ab["sources"]) == len(X.abandon_labels()["reuse"])
    assert set(X.targets("abandon")) >= {"data/tiny/plots/abandon.png", "data/tiny/plots/abandon_claims.json",
                                         "data/tiny/plots/abandon_results.md"}


def test_results_page_sections_are_the_fragments_the_rules_write():
    from reuse.cli.results import SECTIONS, fragment_of

    X = _experiments(files=[REPO / "config/config.yaml"])  # the sections are the default config's
    sections = {name: (files, fragment) for name, files, fragment in SECTIONS}
    for exp in wfexp.EXPERIMENTS:
        files, fragment = sections[exp]
        assert fragment_of([REPO / f for f in files], fragment) == X.outputs(exp)["fragment"]


@pytest.mark.parametrize("block, pairs, message", [
    ("learners", {"pairs": [{"source": "cube", "target": "nowhere"}]}, "key 'learners.pairs.0.target': unknown task"),
    ("abandon", {"dissimilar": [{"source": "cube", "target": "cube2"}, {"source": "cube", "target": "cube2"}]},
     "key 'abandon.dissimilar.1': pair cube -> cube2 is listed twice"),
])
def test_config_errors_name_the_key(block, pairs, message):
    cfg, _ = wfconfig.load(BASE)
    cfg[block].update(pairs)
    with pytest.raises(ConfigError, match=message):
        wfexp.check(cfg)


def test_hardware_tasks_are_refused(tmp_path):
    cfg, _ = wfconfig.load(BASE)
    cfg["tasks"]["ball"]["backend"] = "hardware"
    with pytest.raises(ConfigError, match="key 'learners.pairs.0.target': task 'ball' has backend hardware"):
        wfexp.check(cfg)


# -- statistics on synthetic curves ------------------------------------------------------------

def _frame(condition, target, errors, pair="", learner=None, t=(0, 50, 100, 200, 300, 400)):
    rows = []
    for rep, e in enumerate(errors):
        for tick in t:
            rows.append({"t": tick, "error_mean": e + (100.0 if tick < 100 else 0.0), "error_median": e,
                         "coverage_mm2": 0.0, "condition": condition, "source": pair.split("->")[0] if pair else "",
                         "target": target, "pair": pair, "rep": rep})
    frame = pd.DataFrame(rows)
    if learner is not None:
        frame["learner"] = learner
    return frame


def test_learner_claims_one_sided_test_per_learner_and_pair():
    with_a, without = [10.0, 11, 12, 13, 14], [30.0, 31, 32, 33, 34]
    with_b = [31.0, 32, 33, 34, 35]
    curves = pd.concat([
        _frame(REUSE, "ball", with_a, "cube->ball", "A"), _frame(NO_REUSE, "ball", without, learner="A"),
        _frame(REUSE, "ball", with_b, "cube->ball", "B"), _frame(NO_REUSE, "ball", without, learner="B")])
    claims = learner_claims(curves, ["cube->ball"], ["A", "B"], (100, 300), 0.05)
    a, b = claims["rows"]
    assert a["median_with_mm"] == 12.0 and a["median_without_mm"] == 32.0  # window ticks only: no +100
    assert a["p_lower_with_reuse"] == pytest.approx(stats.mannwhitneyu(with_a, without, alternative="less").pvalue)
    assert a["reuse_cuts_early_error"] and not b["reuse_cuts_early_error"]
    assert claims["verdicts"] == [{"pair": "cube->ball", "holds_under": ["A"], "under_every_learner": False}]
    md = learner_markdown(claims)
    assert "| A | cube \u2192 ball | 5 / 5 | 32.0 | 12.0 |" in md
    text = learners_fragment(claims, 5, 1000)
    assert "snakemake -j2 learners" in text and "Under **B**, reuse cuts the early error (t in [100, 300]) on no pair" in text
    assert "On no pair does reuse cut the early error under every learner." in text
    fig = learner_curves(curves, ["cube->ball"], ["A", "B"], Style(dpi=40))
    assert len([ax for ax in fig.axes if ax.get_visible()]) == 2


def test_one_sided_lower_needs_two_runs_a_side():
    assert np.isnan(one_sided_lower([1.0], [2.0, 3.0]))
    assert one_sided_lower([1.0, 2.0], [5.0, 6.0]) < one_sided_lower([5.0, 6.0], [1.0, 2.0])


def test_stop_summary():
    assert stop_summary([None, None], 100) == {"runs": 2, "stopped": 0, "n": 100}
    s = stop_summary([60, None, 80, 70], 100)
    assert (s["stopped"], s["median_step"], s["min_step"], s["max_step"]) == (3, 70.0, 60, 80)


def test_abandon_claims_keep_the_benefit_and_limit_the_waste():
    similar, dissimilar = "cube->ball", "cube->cube2"
    curves = pd.concat([
        _frame(NO_REUSE, "ball", [30.0, 31, 32, 33]), _frame(REUSE, "ball", [10.0, 11, 12, 13], similar),
        _frame(ABANDONING, "ball", [10.5, 11.5, 12.5, 13.5], similar),
        _frame(NO_REUSE, "cube2", [20.0, 21, 22, 23]), _frame(REUSE, "cube2", [40.0, 41, 42, 43], dissimilar),
        _frame(ABANDONING, "cube2", [24.0, 25, 26, 27], dissimilar)])
    keep = {"reuse_steps": 150, "salient_reuse_steps": 90, "stopped_at": None}
    records = {similar: {REUSE: [keep] * 4, ABANDONING: [keep] * 4},
               dissimilar: {REUSE: [{"reuse_steps": 150, "salient_reuse_steps": 1, "stopped_at": None}] * 4,
                            ABANDONING: [{"reuse_steps": 30, "salient_reuse_steps": 0, "stopped_at": s}
                                         for s in (55, 60, 65, 70)]}}
    overlap = {similar: {"salient": 600, "reaching": 600}, dissimilar: {"salient": 600, "reaching": 1}}
    claims = abandon_claims(curves, [similar], [dissimilar], (100, 300), records, overlap, 1000, 0.05)
    sim, dis = claims["rows"]
    assert sim["stop"]["stopped"] == 0 and dis["stop"]["median_step"] == 62.5
    assert dis["wasted_steps_reuse"] == 149 and dis["wasted_steps_abandoning reuse"] == 30
    assert [v["holds"] for v in claims["verdicts"]] == [True, True, True]
    md = abandon_markdown(claims)
    assert "4 / 4 runs, median t = 62 (range 55-70)" in md and "1 / 600 (0.2 %)" in md
    text = abandon_fragment(claims, 4)
    assert "snakemake -j2 abandon" in text and "Abandoning reuse keeps the benefit on cube \u2192 ball: **yes**." in text
    json.dumps(claims)  # the table is plain JSON
    fig = abandon_curves(curves, [similar, dissimilar], records, Style(dpi=40))
    assert len(fig.axes) == 2
