"""reuse.workflow as plain Python: the layout under an output root, the stage hashes, the rule
params and the sweep, without Snakemake; then one dry run that puts every job under output_dir."""

import json
import shutil

import pytest

from reuse.workflow import config as wfconfig
from reuse.workflow.codeversion import STAGE_MODULES, stage_files, stage_hash
from reuse.workflow.layout import Layout
from reuse.pairs import Pair
from reuse.workflow.params import Experiment, learner_flags
from reuse.workflow.sweep import Sweep
from tests.workflow_support import REPO, dry_run_jobs, make_workdir

BASE = [REPO / "config/config.yaml", REPO / "config/tiny.yaml"]


@pytest.fixture(scope="module")
def exp():
    cfg, _ = wfconfig.load(BASE)
    return Experiment(cfg, REPO)


def test_layout_patterns_and_paths_share_one_template():
    L = Layout("out/hw/")
    assert L.explore("{simtask}", "{rep}") == "out/hw/explore/{simtask}/rep{rep}.parquet"
    assert L.explore("cube", 3) == L.explore("cube", "03") == "out/hw/explore/cube/rep3.parquet"
    assert L.log_of(L.reuse("cube-ball", 0)) == "out/hw/logs/reuse/cube-ball/rep0.log"
    assert L.log_of(L.sweep("reuse", "cube-ball", "p_transfer~0.5/k_boot~10/grid~10", 1)) == \
        "out/hw/logs/sweep/reuse/cube-ball/p_transfer~0.5/k_boot~10/grid~10/rep1.log"
    assert all(p.startswith("out/hw/plots/") for p in L.figures())
    recorded = Layout("data", explore_files={"ball": ["rec/a.parquet", "rec/b.parquet"]})
    assert recorded.explore_run("ball", "1") == "rec/b.parquet"
    assert recorded.explore_run("cube", 1) == "data/explore/cube/rep1.parquet"


def test_pair_names():
    p = Pair.of({"source": "cube", "target": "ball", "runs_dir": None})
    assert (p.label, p.arrow, p.title) == ("cube-ball", "cube->ball", "cube \u2192 ball")


def test_learner_flags_are_every_key_of_the_block():
    cfg, _ = wfconfig.load(BASE)
    flags = learner_flags(cfg["learner"])
    assert flags == ("--inverse-maxiter 500 --inverse-ftol 1e-05 --inverse-gtol 0.001 "
                     "--inverse-gradient analytic --inverse-objective squared --inverse-maxls 5 "
                     "--saliency-weight 1000.0 --learner lwlr-lbfgsb --mutation 0.05")
    # a key the schema does not know yet still becomes its flag; null means the CLI default
    assert learner_flags({**cfg["learner"], "lwlr_k": 29, "new_key": "x"}).split()[:2] == ["--lwlr-k", "29"]
    assert learner_flags({**cfg["learner"], "new_key": "x"}).endswith("--new-key x")


def test_experiment_params(exp):
    assert exp.pairs == ["cube-ball", "ball-cube", "cube-cube2"]
    assert exp.similar_pairs() == ["cube-ball", "ball-cube"] and exp.dissimilar_pairs() == ["cube-cube2"]
    assert exp.explore_seed("1") == 1 and exp.reuse_seed(1) == 1001
    assert exp.curve_labels(["cube-ball"]) == {"reuse": [["cube", "ball", 0], ["cube", "ball", 1]],
                                               "explore": [["ball", 0], ["ball", 1]]}
    assert exp.count_labels()["reuse"][:2] == [["cube->ball", 0], ["cube->ball", 1]]
    assert exp.count_labels()["explore"][0] == ["ball", 0]
    assert exp.shapes() == [["ball", "ball"], ["cube", "cube"], ["cube2", "cube"]]
    params = exp.figure_params(exp.pairs, fig="fig5")
    assert json.loads(params["stage_hashes"]).keys() == {"explore", "transfer", "reuse", "evaluate", "plots"}
    assert params["dpi"] == 60 and params["stage_hash"] == exp.stage_hash["plots"]
    # the config hash covers what the figure depends on: style for figures, not for the table
    assert exp.figure_config_hash(exp.pairs, styled=False) != exp.figure_config_hash(exp.pairs)


def test_stage_hash_follows_imports_not_the_cli_stage_modules(tmp_path):
    files = stage_files(REPO, "evaluate")
    assert "reuse/evaluation.py" in files and "reuse/stages/functions.py" in files
    assert "reuse/exploration/explore.py" not in files  # the stage module's lazy imports are not followed
    assert "reuse/cli/learning.py" in files  # its defaults and argument mapping are (its help texts are not)
    assert set(STAGE_MODULES) == {"explore", "transfer", "reuse", "evaluate", "episode", "plots"}
    copy = tmp_path / "repo"
    shutil.copytree(REPO / "reuse", copy / "reuse", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(REPO / "workflow/scripts", copy / "workflow/scripts")
    before = {s: stage_hash(copy, s) for s in STAGE_MODULES}
    assert before == {s: stage_hash(REPO, s) for s in STAGE_MODULES}
    with open(copy / "reuse/evaluation.py", "a") as fh:
        fh.write("\n# an edit\n")
    changed = {s for s in STAGE_MODULES if stage_hash(copy, s) != before[s]}
    assert changed == {"evaluate"}
    with open(copy / "reuse/cli/learning.py", "a") as fh:
        fh.write("\n# an edit to the help text\n")
    assert {s for s in STAGE_MODULES if stage_hash(copy, s) != before[s]} == {"evaluate"}


def test_sweep_points_and_labels(exp):
    sweep = Sweep(exp)
    assert sweep.reuse() == "data/tiny/sweep/reuse/{pair}/p_transfer~{p_transfer}/k_boot~{k_boot}/grid~{grid}/rep{rep}.parquet"
    inputs = sweep.eval_inputs()
    assert len(inputs["reuse"]) == 2 * 2 * 1 and len(inputs["explore"]) == 2 * 1
    assert sweep.reuse_labels()[0] == ["cube", "ball", 0.5, 10, 10, 0]
    assert inputs["reuse"][0] == "data/tiny/sweep/evaluate/reuse/cube-ball/p_transfer~0.5/k_boot~10/grid~10/rep0.parquet"


def test_output_dir_puts_every_job_and_log_under_it(tmp_path):
    sweep = {"sweep": {"enabled": True}}
    default = dry_run_jobs(make_workdir(tmp_path / "default", sweep))
    wd = make_workdir(tmp_path / "other", {"output_dir": "data/other", **sweep})
    assert dry_run_jobs(wd) == {j.replace(":data/tiny/", ":data/other/", 1) for j in default}
    cfg, _ = wfconfig.load([wd / "config/config.yaml", wd / "config/tiny.yaml", wd / "config/override0.yaml"])
    exp = Experiment(cfg, REPO)
    assert exp.layout.log_of(exp.layout.explore("cube", 0)) == "data/other/logs/explore/cube/rep0.log"


def test_compare_outputs_finds_a_changed_value(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from tests.compare_outputs import compare_trees

    for tree, value, extra in (("old", 1.0, {}), ("same", 1.0, {"pred_dx": [None, 0.5]}), ("new", 1.5, {})):
        (tmp_path / tree / "explore").mkdir(parents=True)
        table = pa.table({"t": [0, 1], "dx": [0.0, value], **extra}).replace_schema_metadata({"reuse": tree})
        pq.write_table(table, tmp_path / tree / "explore/rep0.parquet")
    assert compare_trees(tmp_path / "old", tmp_path / "same") == []  # metadata and pred_* ignored
    assert compare_trees(tmp_path / "old", tmp_path / "new") == ["explore/rep0.parquet: data differs in columns ['dx']"]


def test_common_smk_only_wires_the_package():
    """The Snakefile side stays thin: the logic lives in reuse.workflow, where it is tested."""
    text = (REPO / "workflow/rules/common.smk").read_text()
    assert len(text.splitlines()) <= 80
    assert [line for line in text.splitlines() if line.startswith("def ")] == ["def _alternation(names):"]
