"""The seven claim rows from synthetic evaluation and run files: each statistic, its threshold,
the status when a config lacks the pair, and docs/results.md assembled from fragments."""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from reuse.store import runfiles as rf
from reuse.plots import claims_markdown, effects_frame, energy_distance, measure_claims
from reuse.plots.claims import GOAL_CONTACT_MIN, MOTOR_CONTACT_MAX, directions
from reuse.plots.results import ResultsError, assemble, load_reasons, results_fragment
from reuse.plots.workflow import curves_from_inputs
from reuse.sim.task import load_tasks
from tests.workflow_support import REPO

TICKS = np.array([1, 5, 10, 25, 50, 75, 100, 125, 150, 175, 200])
REPS = 5
N = 200


def _eval(path, errors):
    meta = rf.make_metadata("evaluation", "evaluation", task=load_tasks()["ball"].to_dict(), params={}, seed=0,
                            backend="sim", test_goals=[[0.0, 0.0, 1.0]])
    errors = np.broadcast_to(np.asarray(errors, float), TICKS.shape)
    rf.write_evaluation(TICKS, errors, errors, np.zeros(len(TICKS)), path, meta)
    return str(path)


def _curves(tmp_path, with_error, without_error, reps=REPS):
    """cube->ball and ball->cube with reuse and EXPLORE on both targets; errors(t, rep) callables."""
    rp, rl, ep, el = [], [], [], []
    for r in range(reps):
        for s, t in (("cube", "ball"), ("ball", "cube")):
            rp.append(_eval(tmp_path / f"r{s}{t}{r}.parquet", with_error(TICKS, r)))
            rl.append([s, t, r])
        for t in ("ball", "cube"):
            ep.append(_eval(tmp_path / f"e{t}{r}.parquet", without_error(TICKS, r)))
            el.append([t, r])
    return curves_from_inputs(rp, rl, ep, el)


def _effects(strategies, saliency, dx, dy):
    n = len(strategies)
    return pd.DataFrame({"t": np.arange(n), "strategy": strategies, "saliency": saliency, "dx": dx, "dy": dy})


def _runs(rng, motor_rate=0.03, goal_rate=0.9, skew=True):
    """EXPLORE cube (effects to +y), EXPLORE ball (around the origin) and REUSE cube->ball (late
    effects toward +y when `skew`)."""
    runs = {"explore": {}, "reuse": {}}
    strategies = ["motor"] * 100 + ["goal-random"] * 100
    for r in range(REPS):
        sal = np.r_[rng.random(100) < motor_rate, rng.random(100) < goal_rate].astype(float)
        angle = rng.uniform(-np.pi, np.pi, 200)
        runs["explore"][("ball", r)] = _effects(strategies, sal, 30 * np.cos(angle), 30 * np.sin(angle))
        cube_angle = rng.normal(np.pi / 2, 0.3, 200)
        runs["explore"][("cube", r)] = _effects(strategies, np.ones(200), 5 * np.cos(cube_angle),
                                                5 * np.sin(cube_angle))
        reuse_angle = rng.normal(np.pi / 2, 0.5, 200) if skew else rng.uniform(-np.pi, np.pi, 200)
        runs["reuse"][("cube->ball", r)] = _effects(strategies, np.ones(200), 30 * np.cos(reuse_angle),
                                                    30 * np.sin(reuse_angle))
        runs["reuse"][("ball->cube", r)] = runs["explore"][("cube", r)]
    return runs


def _setup(**kw):
    return {"n": N, "repetitions": REPS, "pairs": ["cube->ball", "ball->cube"],
            "shapes": {"cube": "cube", "ball": "ball"},
            "similar": ["cube->ball", "ball->cube"], "dissimilar": [], "early_window": (25, 100),
            "late_window": (100, 200), "end_window": 50, "effects_window": 100, **kw}


def _rows(claims, cid):
    return [r for r in claims["rows"] if r["id"] == cid]


@pytest.fixture
def rng():
    return np.random.default_rng(7)


def test_reuse_that_helps_early_only_gives_c1_c2_and_ball_half_of_c3(tmp_path, rng):
    """Reuse 40 mm lower before t = 100, equal afterwards: C1 and C2 hold, the advantage is gone
    (the ball half of C3 holds) and not maintained (the cube half does not)."""
    curves = _curves(tmp_path, lambda t, r: 100 - 40 * (t < 100) + r, lambda t, r: 100.0 + r)
    claims = measure_claims(curves, _runs(rng), _setup())
    (c1,), (c2,) = _rows(claims, "C1"), _rows(claims, "C2")
    assert c1["subject"] == "cube \u2192 ball" and c2["subject"] == "ball \u2192 cube"
    for row in (c1, c2):
        assert row["status"] == "holds" and row["p_value"] < 0.05
        assert row["values"]["with_mm"]["median"] == pytest.approx(72.0)  # (3 * 60 + 100) / 4 + median rep 2
        assert row["values"]["without_mm"]["median"] == pytest.approx(102.0)
        assert row["values"]["without_mm"]["q1"] == pytest.approx(101.0)
    c3 = {r["subject"]: r for r in _rows(claims, "C3")}
    assert c3["ball \u2192 cube"]["status"] == "does not hold"  # cube target: should be maintained
    assert c3["cube \u2192 ball"]["status"] == "holds"  # ball target: gone by the late window
    assert c3["cube \u2192 ball"]["threshold"].startswith("disappeared")


def test_lasting_advantage_holds_for_cube_target_fails_for_ball(tmp_path, rng):
    curves = _curves(tmp_path, lambda t, r: 60.0 + r, lambda t, r: 100.0 + r)
    c3 = {r["subject"]: r for r in _rows(measure_claims(curves, _runs(rng), _setup()), "C3")}
    assert c3["ball \u2192 cube"]["status"] == "holds"
    assert c3["cube \u2192 ball"]["status"] == "does not hold"
    assert set(c3["ball \u2192 cube"]["values"]) == {"late", "end"}
    assert c3["ball \u2192 cube"]["values"]["end"]["window"] == [150, 200]


def test_equal_errors_do_not_hold_c1(tmp_path, rng):
    curves = _curves(tmp_path, lambda t, r: 100.0 + r, lambda t, r: 100.0 + r)
    (c1,) = _rows(measure_claims(curves, _runs(rng), _setup()), "C1")
    assert c1["status"] == "does not hold" and c1["p_value"] >= 0.05


def test_detriment_on_a_dissimilar_pair(tmp_path, rng):
    setup = _setup(similar=["cube->ball"], dissimilar=["ball->cube"])
    worse = _curves(tmp_path, lambda t, r: 150.0 + r, lambda t, r: 100.0 + r)
    (c4,) = _rows(measure_claims(worse, _runs(rng), setup), "C4")
    assert c4["subject"] == "ball \u2192 cube" and c4["status"] == "does not hold" and c4["p_value"] < 0.05
    same = _curves(tmp_path, lambda t, r: 100.0 + r, lambda t, r: 100.0 + r)
    (c4,) = _rows(measure_claims(same, _runs(rng), setup), "C4")
    assert c4["status"] == "holds"


def test_contact_rates_per_repetition_and_pooled(tmp_path, rng):
    curves = _curves(tmp_path, lambda t, r: 60.0, lambda t, r: 100.0)
    runs = _runs(rng)
    claims = measure_claims(curves, runs, _setup())
    (c5,), (c6,) = _rows(claims, "C5"), _rows(claims, "C6")
    balls = [runs["explore"][("ball", r)] for r in range(REPS)]
    motor = [b[b.strategy == "motor"]["saliency"].mean() for b in balls]
    goal = np.concatenate([b[b.strategy == "goal-random"]["saliency"].to_numpy() for b in balls])
    assert c5["values"]["rates"] == pytest.approx(motor)
    assert c5["values"]["per_repetition"]["median"] == pytest.approx(np.median(motor))
    assert c6["values"]["pooled"] == pytest.approx(goal.mean())
    assert c5["holds"] == (np.mean(motor) <= MOTOR_CONTACT_MAX and np.median(motor) <= MOTOR_CONTACT_MAX)
    assert c6["status"] == "holds" and c6["threshold"] == "> 85 %"
    low = measure_claims(curves, _runs(rng, goal_rate=0.8), _setup())
    assert _rows(low, "C6")[0]["status"] == "does not hold"
    assert _rows(low, "C6")[0]["values"]["pooled"] <= GOAL_CONTACT_MIN


def test_skew_toward_the_source(tmp_path, rng):
    curves = _curves(tmp_path, lambda t, r: 60.0, lambda t, r: 100.0)
    (c7,) = _rows(measure_claims(curves, _runs(rng, skew=True), _setup()), "C7")
    assert c7["status"] == "holds" and c7["p_value"] == pytest.approx(1 / 2 ** REPS)
    assert c7["values"]["repetitions_used"] == REPS
    (c7,) = _rows(measure_claims(curves, _runs(rng, skew=False), _setup()), "C7")
    assert c7["status"] == "does not hold"


def _not_measurable(row, reason):
    assert row["status"] == "not measurable" and row["holds"] is None, row
    assert reason in row["reason"] and row["measured"].endswith(f"not measurable: {row['reason']}"), row


def test_identical_curves_are_not_measurable(tmp_path, rng):
    """Every run the same e(t), with and without reuse: no Mann-Whitney row has a verdict (a p of
    1 would have read "holds" for C4 and for the ball half of C3)."""
    setup = _setup(similar=["cube->ball"], dissimilar=["ball->cube"])
    claims = measure_claims(_curves(tmp_path, lambda t, r: 100.0, lambda t, r: 100.0), _runs(rng), setup)
    rows = [r for r in claims["rows"] if r["id"] in ("C1", "C3", "C4") and r["status"] != "not in this config"]
    assert [(r["id"], r["subject"]) for r in rows] == [("C1", "cube \u2192 ball"), ("C3", "cube \u2192 ball"),
                                                      ("C4", "ball \u2192 cube")]
    for row in rows:
        _not_measurable(row, "every run has the same value, with and without reuse")
        assert row["id"] == "C3" or row["p_value"] is None
    text = claims_markdown(claims)
    assert "not measurable: every run has the same value" in text
    fragment = results_fragment(claims, {})
    assert (f"- **C4 (ball \u2192 cube)**, not measurable: {rows[2]['reason']}\n") in fragment
    assert json.loads(json.dumps(claims))["rows"][0]["reason"] == rows[0]["reason"]


def test_too_few_repetitions_for_the_rank_test_are_not_measurable(tmp_path, rng):
    """Two runs a side: the exact one-sided test's smallest p is 1/6, so C1 could never hold and
    C4 ("not detrimental", p >= alpha) always would; the p is kept, the verdict is not given."""
    curves = _curves(tmp_path, lambda t, r: 60.0 + r, lambda t, r: 100.0 + r, reps=2)
    claims = measure_claims(curves, _runs(rng), _setup(similar=["cube->ball"], dissimilar=["ball->cube"]))
    (c1,), (c4,) = _rows(claims, "C1"), _rows(claims, "C4")
    for row in (c1, c4):
        _not_measurable(row, "too few repetitions (2 with reuse, 2 without): the test cannot reach p < 0.05")
    assert c1["p_value"] == pytest.approx(1 / 6)
    # three a side reach exactly 1/20 = alpha, still no verdict; four a side can
    three = measure_claims(_curves(tmp_path, lambda t, r: 60.0 + r, lambda t, r: 100.0 + r, reps=3),
                           _runs(rng), _setup())
    assert _rows(three, "C1")[0]["status"] == "not measurable"
    four = measure_claims(_curves(tmp_path, lambda t, r: 60.0 + r, lambda t, r: 100.0 + r, reps=4),
                          _runs(rng), _setup())
    assert _rows(four, "C1")[0]["status"] == "holds"


def test_no_salient_effect_is_not_measurable(tmp_path, rng):
    """An object never touched: no contact rate to compare (C5 read "holds" at 0 %), no direction."""
    runs = _runs(rng, motor_rate=0.0, goal_rate=0.0)
    for kind in ("explore", "reuse"):
        for key, effects in runs[kind].items():
            runs[kind][key] = effects.assign(saliency=0.0)
    claims = measure_claims(_curves(tmp_path, lambda t, r: 60.0, lambda t, r: 100.0), runs, _setup())
    (c5,), (c6,), (c7,) = _rows(claims, "C5"), _rows(claims, "C6"), _rows(claims, "C7")
    for row in (c5, c6):
        _not_measurable(row, "no salient effect in any EXPLORE run of ball")
        assert row["values"]["total"] > 0
    _not_measurable(c7, "no repetition with at least two salient effects in each run")


def test_skew_with_too_few_or_identical_repetitions_is_not_measurable(tmp_path, rng):
    curves = _curves(tmp_path, lambda t, r: 60.0, lambda t, r: 100.0)
    runs = _runs(rng, skew=True)
    few = {kind: {k: v for k, v in runs[kind].items() if k[1] < 4} for kind in runs}
    (c7,) = _rows(measure_claims(curves, few, _setup()), "C7")  # 4 pairs: 1/16 > alpha
    _not_measurable(c7, "too few repetitions with a difference (4): the test cannot reach p < 0.05")
    for r in range(REPS):  # with reuse the same effects as without
        runs["reuse"][("cube->ball", r)] = runs["explore"][("ball", r)]
    (c7,) = _rows(measure_claims(curves, runs, _setup()), "C7")
    _not_measurable(c7, "the same distance with and without reuse in every repetition")


def test_energy_distance_and_directions():
    x = np.array([[0.0, 0.0], [2.0, 0.0]])
    assert energy_distance(x, x) == pytest.approx(0.0)
    # 2 E|X-Y| - E|X-X'| - E|Y-Y'| with E|X-X'| = 1 (V-statistic), Y a point 10 away in y
    y = np.array([[1.0, 10.0], [1.0, 10.0]])
    exy = np.mean([np.hypot(1, 10)] * 4)
    assert energy_distance(x, y) == pytest.approx(np.sqrt(2 * exy - 1.0))
    assert np.isnan(energy_distance(x[:1], y))
    # 1-D agrees with scipy (which uses the same V-statistic)
    a, b = np.c_[np.arange(5.0), np.zeros(5)], np.c_[np.arange(3.0) * 2 + 1, np.zeros(3)]
    assert energy_distance(a, b) == pytest.approx(stats.energy_distance(a[:, 0], b[:, 0]))
    d = directions(np.array([[3.0, 4.0], [0.5, 0.0], [0.0, -2.0]]))
    np.testing.assert_allclose(d, [[0.6, 0.8], [0.0, -1.0]])  # the 0.5 mm one has no direction


def test_missing_pairs_say_not_in_this_config(tmp_path, rng):
    curves = _curves(tmp_path, lambda t, r: 60.0, lambda t, r: 100.0)
    runs = _runs(rng)
    runs["reuse"].pop(("cube->ball", 0))
    setup = _setup(pairs=["ball->cube"], similar=["ball->cube"])
    claims = measure_claims(curves, runs, setup)
    status = {(r["id"], r["subject"]): r["status"] for r in claims["rows"]}
    assert status[("C1", "cube \u2192 ball")] == "not in this config"
    assert status[("C4", "dissimilar pair")] == "not in this config"
    assert status[("C7", "cube \u2192 ball")] == "not in this config"
    assert status[("C3", "ball target")] == "not in this config"
    assert {r["id"] for r in claims["rows"]} == {f"C{i}" for i in range(1, 8)}
    json.dumps(claims)  # plain JSON
    text = claims_markdown(claims)
    assert text.count("| C") == len(claims["rows"]) and "not in this config" in text


def test_claims_markdown_from_real_run_files(tmp_path):
    """effects_frame over a real run file feeds the contact rows."""
    steps = [rf.Step(t=t, strategy=s, command=np.zeros(26), effect=np.array([1.0, 2.0, float(sal)]),
                     truncated=False, goal=np.array([1.0, 2.0, 1.0]) if s != "motor" else None)
             for t, (s, sal) in enumerate([("motor", 0), ("motor", 1), ("goal-cell", 1), ("goal-random", 1)])]
    path = tmp_path / "run.parquet"
    rf.write_run(steps, path, rf.make_metadata("run", "explore", task=load_tasks()["ball"].to_dict(), params={},
                                               seed=0, backend="sim"), motor_dim=26)
    curves = _curves(tmp_path, lambda t, r: 60.0, lambda t, r: 100.0)
    runs = {"explore": {("ball", 0): effects_frame(path)}, "reuse": {}}
    claims = measure_claims(curves, runs, _setup(pairs=[], similar=[]))
    (c5,), (c6,) = _rows(claims, "C5"), _rows(claims, "C6")
    assert (c5["values"]["salient"], c5["values"]["total"]) == (1, 2)
    assert (c6["values"]["salient"], c6["values"]["total"]) == (2, 2) and c6["status"] == "holds"


def test_results_fragment_and_assembled_page(tmp_path, rng):
    curves = _curves(tmp_path, lambda t, r: 100.0 + r, lambda t, r: 100.0 + r)
    claims = json.loads(json.dumps(measure_claims(curves, _runs(rng), _setup())))
    reasons = tmp_path / "reasons.yaml"
    reasons.write_text("C1: the cause found\n'C2 ball \u2192 cube': the other cause\n")
    text = results_fragment(claims, load_reasons(reasons), figures=[("fig5_error", "Fig. 5")])
    assert "**C1 (cube \u2192 ball)**, does not hold: the cause found" in text
    assert "**C2 (ball \u2192 cube)**, does not hold: the other cause" in text
    assert "n = 200 interactions per run, 5 repetitions" in text
    plots = tmp_path / "data/plots"
    plots.mkdir(parents=True)
    (plots / "results.md").write_text(text)
    (plots / "fig5_error.png").write_bytes(b"\x89PNG fake")
    out = tmp_path / "docs/results.md"
    intro = tmp_path / "intro.md"
    intro.write_text("How each claim is measured.\n")
    page = assemble([("default", plots / "results.md"), ("later", tmp_path / "missing.md")], out, intro=intro)
    assert out.read_text() == page and "How each claim is measured." in page and "reuse results" in page
    assert "## default" in page and "](results/default/fig5_error.png)" in page
    assert (tmp_path / "docs/results/default/fig5_error.png").read_bytes() == b"\x89PNG fake"
    assert "## later" in page and "Not generated yet" in page
    (plots / "bad.md").write_text("## a heading too high\n")
    with pytest.raises(ResultsError, match="start at '###'"):
        assemble([("x", plots / "bad.md")], out, intro=intro)
    (plots / "nolink.md").write_text("![gone](nothere.png)\n")
    with pytest.raises(ResultsError, match="intro file"):
        assemble([], out, intro=tmp_path / "none.md")
    with pytest.raises(ResultsError, match="nothere.png"):
        assemble([("x", plots / "nolink.md")], out, intro=intro)
    reasons.write_text("- a list\n")
    with pytest.raises(ResultsError, match="reasons.yaml: expected a mapping"):
        load_reasons(reasons)


def test_results_cli_one_line_errors(tmp_path):
    bad = tmp_path / "bad.md"
    bad.write_text("# top\n")
    proc = subprocess.run([sys.executable, "-m", "reuse", "results", "--out", str(tmp_path / "r.md"), f"x={bad}"],
                          capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and "bad.md" in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "reuse", "results", "--out", str(tmp_path / "r.md"), "nonsense"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "NAME=FRAGMENT" in proc.stderr


def test_default_sections_follow_each_configs_output_dir():
    from reuse.cli.results import SECTIONS, fragment_of

    found = {name: fragment_of([REPO / f for f in files], fragment) for name, files, fragment in SECTIONS}
    assert found == {"default": "data/plots/results.md",
                     "hardware-analogue": "data/hardware-analogue/plots/results.md",
                     "learners": "data/plots/learners_results.md", "abandon": "data/plots/abandon_results.md"}


def test_source_side_bias_is_reported(tmp_path, rng):
    from reuse.plots.claims import resultant_length

    assert resultant_length(np.array([[1.0, 0.0], [1.0, 0.0]])) == pytest.approx(1.0)
    assert resultant_length(np.array([[1.0, 0.0], [-1.0, 0.0]])) == pytest.approx(0.0)
    curves = _curves(tmp_path, lambda t, r: 60.0, lambda t, r: 100.0)
    (c7,) = _rows(measure_claims(curves, _runs(rng), _setup()), "C7")
    assert 0.9 < c7["values"]["source_bias"]["median"] <= 1.0  # the cube's effects point to +y (sd 0.3 rad)
    assert "side bias" in c7["measured"]
