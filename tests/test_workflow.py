"""The tiny config end to end (`snakemake all` for real), then incremental reruns as dry runs
that must list exactly the jobs a change touches, the report, and provenance of real figures."""

import ast
import json
import re
import shutil
import subprocess
import sys

import pytest
import yaml

from reuse.workflow import config as wfconfig
from reuse.workflow.params import Experiment
from tests.workflow_support import REPO, dry_run_jobs, make_workdir, snakemake

TASKS = ("cube", "ball", "cube2")
PAIRS = ("cube-ball", "ball-cube", "cube-cube2")
REPS = (0, 1)
FIGURES = ("fig4_reused_command", "fig5_error", "fig6_robustness", "fig7_end_positions", "coverage")


def explore(*tasks):
    return {f"explore:data/tiny/explore/{t}/rep{r}.parquet" for t in tasks for r in REPS}


def transfer(*tasks):
    return {f"transfer_bins:data/tiny/transfer/{t}/rep{r}.parquet" for t in tasks for r in REPS}


def reuse(*pairs):
    return {f"reuse_babbling:data/tiny/reuse/{p}/rep{r}.parquet" for p in pairs for r in REPS}


def eval_explore(*tasks):
    return {f"evaluate_explore:data/tiny/evaluate/explore/{t}/rep{r}.parquet" for t in tasks for r in REPS}


def eval_reuse(*pairs):
    return {f"evaluate_reuse:data/tiny/evaluate/reuse/{p}/rep{r}.parquet" for p in pairs for r in REPS}


FIG4_CHAIN = {"fig4_command:data/tiny/plots/fig4/command.json", "fig4_episode:data/tiny/plots/fig4/trajectory.parquet",
              "fig4:data/tiny/plots/fig4_reused_command.png"}
FIG = {"fig5": "fig5:data/tiny/plots/fig5_error.png", "fig6": "fig6:data/tiny/plots/fig6_robustness.png",
       "fig7": "fig7:data/tiny/plots/fig7_end_positions.png", "coverage": "coverage:data/tiny/plots/coverage.png",
       "claims": "claims:data/tiny/plots/claims.md", "results": "results:data/tiny/plots/results.md"}
ALL_PLOTS = FIG4_CHAIN | set(FIG.values())
EVERYTHING = (explore(*TASKS) | transfer("cube", "ball") | reuse(*PAIRS) | eval_explore(*TASKS)
              | eval_reuse(*PAIRS) | ALL_PLOTS)


@pytest.fixture(scope="module")
def tiny(tiny_run, tmp_path_factory):
    assert tiny_run.jobs == EVERYTHING  # the job set of a fresh tree
    wd = tiny_run.copy(tmp_path_factory.mktemp("tiny") / "wd")
    assert dry_run_jobs(wd) == set()  # the copy is up to date
    return wd


def _with(wd, name, override):
    path = wd / "config" / f"extra_{name}.yaml"
    path.write_text(yaml.safe_dump(override))
    return [path.relative_to(wd)]


def test_all_figures_png_svg_and_sidecar(tiny):
    for name in FIGURES:
        png, svg = tiny / f"data/tiny/plots/{name}.png", tiny / f"data/tiny/plots/{name}.svg"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert b"<svg" in svg.read_bytes()[:2000]
        side = json.loads((tiny / f"data/tiny/plots/{name}.provenance.json").read_text())
        assert side["inputs"] and side["config_hash"] and side["pipeline_hash"]
    # Fig. 4 executes the reused command again: a deterministic scene gives the recorded effect
    command = json.loads((tiny / "data/tiny/plots/fig4/command.json").read_text())
    effect = json.loads((tiny / "data/tiny/plots/fig4/effect.json").read_text())
    assert [effect["dx"], effect["dy"], effect["saliency"]] == command["recorded_effect"]
    assert command["strategy"] == "reuse" and command["inputs"] == {"data/tiny/reuse/ball-cube/rep0.parquet":
                                                                    side_sha(tiny, "data/tiny/reuse/ball-cube/rep0.parquet")}
    claims = (tiny / "data/tiny/plots/claims.md").read_text()
    assert "salient / total" in claims and "cube \u2192 ball" in claims
    rows = json.loads((tiny / "data/tiny/plots/claims.json").read_text())["rows"]
    assert {r["id"] for r in rows} == {f"C{i}" for i in range(1, 8)}  # every claim has its row
    assert all(f"| {r['id']} | {r['subject']} |" in claims for r in rows)
    # every run's log is kept and quiet about problems
    assert not list(tiny.glob("data/tiny/**/*.tmp"))


def side_sha(wd, path):
    from reuse.store.runfiles import sha256_file

    return sha256_file(wd / path)


def test_unchanged_rerun_does_nothing(tiny):
    assert dry_run_jobs(tiny) == set()


def test_p_transfer_reruns_reuse_evaluations_and_plots_only(tiny):
    jobs = dry_run_jobs(tiny, extra_configs=_with(tiny, "pt", {"reuse": {"p_transfer": 0.7}}))
    assert jobs == reuse(*PAIRS) | eval_reuse(*PAIRS) | ALL_PLOTS


def test_abandon_reruns_reuse_evaluations_and_plots_only(tiny):
    jobs = dry_run_jobs(tiny, extra_configs=_with(tiny, "ab", {"reuse": {"abandon": {"enabled": True}}}))
    assert jobs == reuse(*PAIRS) | eval_reuse(*PAIRS) | ALL_PLOTS


def test_k_boot_reruns_everything_downstream_of_exploration(tiny):
    jobs = dry_run_jobs(tiny, extra_configs=_with(tiny, "kb", {"explore": {"k_boot": 25}}))
    assert jobs == EVERYTHING


@pytest.mark.parametrize("key,value", [("saliency_weight", 1.0), ("inverse_maxls", 7), ("kind", "nn-mutate")])
def test_learner_option_reruns_explorations_reuse_evaluations_and_plots(tiny, key, value):
    jobs = dry_run_jobs(tiny, extra_configs=_with(tiny, key, {"learner": {key: value}}))
    assert jobs == (explore(*TASKS) | transfer("cube", "ball") | reuse(*PAIRS) | eval_explore(*TASKS)
                    | eval_reuse(*PAIRS) | ALL_PLOTS)


def test_one_object_size_reruns_only_that_tasks_jobs(tiny):
    jobs = dry_run_jobs(tiny, extra_configs=_with(tiny, "size", {"tasks": {"ball": {"size_mm": 30.0}}}))
    assert jobs == (explore("ball") | transfer("ball") | reuse("cube-ball", "ball-cube") | eval_explore("ball")
                    | eval_reuse("cube-ball", "ball-cube") | FIG4_CHAIN
                    | {FIG["fig5"], FIG["coverage"], FIG["claims"], FIG["results"], FIG["fig7"]})


def test_plot_style_reruns_plots_only(tiny):
    jobs = dry_run_jobs(tiny, extra_configs=_with(tiny, "style", {"plots": {"style": "ticks"}}))
    assert jobs == {"fig4:data/tiny/plots/fig4_reused_command.png", FIG["fig5"], FIG["fig6"], FIG["fig7"],
                    FIG["coverage"]}


def test_code_change_reruns_that_stage_and_what_follows(tiny, tmp_path):
    """A copy of the repository whose evaluation module differs by one comment."""
    copy = tmp_path / "repo"
    for name in ("workflow", "reuse"):
        shutil.copytree(REPO / name, copy / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(REPO / "Snakefile", copy / "Snakefile")
    shutil.copytree(REPO / "config", copy / "config")  # the named tasks
    assert dry_run_jobs(tiny, snakefile=copy / "Snakefile") == set()  # same code, same versions
    with open(copy / "reuse/cli/learning.py", "a") as fh:
        fh.write("\n# an edit to the command line's help\n")
    assert dry_run_jobs(tiny, snakefile=copy / "Snakefile") == set()  # its help text is no result
    with open(copy / "reuse/evaluation.py", "a") as fh:
        fh.write("\n# an edit to the evaluation code\n")
    jobs = dry_run_jobs(tiny, snakefile=copy / "Snakefile")
    assert jobs == (eval_explore(*TASKS) | eval_reuse(*PAIRS)
                    | {FIG["fig5"], FIG["fig6"], FIG["coverage"], FIG["claims"], FIG["results"]})
    # how the command line passes an argument to the stages is a result: the four learning
    # stages share that module, so all of them rerun, and everything after them
    cli = copy / "reuse/cli/learning.py"
    cli.write_text(cli.read_text().replace("n_goals=args.n_goals,", "n_goals=args.n_goals + 1,", 1))
    assert dry_run_jobs(tiny, snakefile=copy / "Snakefile") == EVERYTHING


def test_params_are_plain_python_values(tiny):
    """Snakemake compares params by repr and silently drops what it cannot represent (a numpy
    integer, a function): every stored param must be a plain literal, and none may be missing."""
    meta = tiny / ".snakemake/metadata"
    cfg, _ = wfconfig.load([tiny / wfconfig.MAIN_CONFIG])
    shared = len(Experiment(cfg, REPO).exploration_params())  # the values EXPLORE and REUSE share
    declared = {}
    for smk in ("explore", "transfer", "reuse", "evaluate"):
        text = (REPO / f"workflow/rules/{smk}.smk").read_text()
        for rule, block in re.findall(r"^rule (\w+):\n(.*?)(?=^rule |\Z)", text, re.S | re.M):
            params = re.search(r"    params:\n((?:        .*\n)+)", block).group(1)
            declared[rule] = len(re.findall(r"^        \w+=", params, re.M))
            if "**E.exploration_params()" in params:
                declared[rule] += shared
    seen = set()
    for record in meta.iterdir():
        data = json.loads(record.read_text())
        for value in data["params"]:
            literal = ast.literal_eval(value)
            assert not isinstance(literal, (dict, set)), value
            assert "np." not in value and "numpy" not in value, value
        if data["rule"] in declared:
            assert len(data["params"]) == declared[data["rule"]], data["rule"]
            seen.add(data["rule"])
    assert seen == set(declared)


def test_report_has_categories_and_provenance_captions(tiny):
    snakemake(tiny, "--report", "data/tiny/report.html")
    html = (tiny / "data/tiny/report.html").read_text()
    side = json.loads((tiny / "data/tiny/plots/fig5_error.provenance.json").read_text())
    for text in ("Figures", "Claims", "fig5_error.png", "fig7_end_positions.png", "Config hash",
                 side["config_hash"], side["pipeline_hash"], "data/tiny/evaluate/reuse/cube-ball/rep0.parquet"):
        assert text in html, text


def _provenance(wd, figure):
    return subprocess.run([sys.executable, "-m", "reuse", "provenance", figure], cwd=wd, capture_output=True,
                          text=True, env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})


def test_reuse_provenance_on_real_figures(tiny, tmp_path):
    proc = _provenance(tiny, "data/tiny/plots/fig5_error.png")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    # evaluation -> reuse run -> bins -> source run, each with its hash
    for line in ("data/tiny/evaluate/reuse/cube-ball/rep0.parquet  (evaluation, task ball",
                 "data/tiny/reuse/cube-ball/rep0.parquet  (reuse, task ball, seed 1000)",
                 "data/tiny/transfer/cube/rep0.parquet  (bins, task cube, seed 0)",
                 "data/tiny/explore/cube/rep0.parquet  (explore, task cube, seed 0)"):
        assert line in out, line
    side = json.loads((tiny / "data/tiny/plots/fig5_error.provenance.json").read_text())
    assert set(side["stage_hashes"]) == {"explore", "transfer", "reuse", "evaluate", "plots"}
    # a changed source run, in a copy of the tree
    copy = tmp_path / "copy"
    shutil.copytree(tiny / "data", copy / "data")
    with open(copy / "data/tiny/explore/cube/rep1.parquet", "ab") as fh:
        fh.write(b"\0")
    proc = _provenance(copy, "data/tiny/plots/fig5_error.png")
    assert proc.returncode == 1
    assert "changed: data/tiny/explore/cube/rep1.parquet" in proc.stderr
    assert "data/tiny/explore/cube/rep0.parquet" not in proc.stderr
