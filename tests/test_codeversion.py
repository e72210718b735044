"""Code versions: each stage's source hash covers the command line that runs the stage (its
help texts aside), and a run file's `code_version` marks a tree with uncommitted changes."""

import shutil
import subprocess
import sys

from reuse.workflow.codeversion import STAGE_MODULES, stage_files, stage_hash
from tests.workflow_support import REPO

LEARNING = {"explore", "transfer", "reuse", "evaluate"}


def _copy(tmp_path):
    copy = tmp_path / "repo"
    shutil.copytree(REPO / "reuse", copy / "reuse", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(REPO / "workflow/scripts", copy / "workflow/scripts")
    return copy


def _edit(path, old, new):
    text = path.read_text()
    assert text.count(old) == 1, old
    path.write_text(text.replace(old, new))


def _changed(copy, before):
    return {s for s in STAGE_MODULES if stage_hash(copy, s) != before[s]}


def test_each_stage_hashes_its_command_line():
    for stage in LEARNING:
        files = stage_files(REPO, stage)
        assert {"reuse/cli/learning.py", "reuse/cli/__init__.py", "reuse/cli/guards.py",
                "reuse/__main__.py"} <= set(files), stage
        assert "reuse/cli/episode.py" not in files and "reuse/cli/results.py" not in files
    assert "reuse/cli/episode.py" in stage_files(REPO, "episode")
    assert "reuse/cli/learning.py" not in stage_files(REPO, "episode")


def test_a_result_edit_in_the_cli_changes_the_stage_hash_a_help_edit_does_not(tmp_path):
    copy = _copy(tmp_path)
    before = {s: stage_hash(copy, s) for s in STAGE_MODULES}
    cli = copy / "reuse/cli/learning.py"
    # what the command says about itself is no part of a result
    _edit(cli, 'help="run file to evaluate"', 'help="the run file whose e(t) to measure"')
    _edit(cli, '"""`reuse explore', '"""The commands `reuse explore')
    with open(cli, "a") as fh:
        fh.write("\n# a comment\n")
    assert _changed(copy, before) == set()
    # how an argument reaches the stage is
    _edit(cli, "n_goals=args.n_goals,", "n_goals=args.n_goals + 1,")
    assert _changed(copy, before) == LEARNING
    before = {s: stage_hash(copy, s) for s in STAGE_MODULES}
    _edit(copy / "reuse/cli/__init__.py", "args = parser.parse_args(argv)", "args = parser.parse_args(argv[1:])")
    assert _changed(copy, before) == LEARNING | {"episode"}


def test_a_default_from_another_module_changes_the_stage_hash(tmp_path):
    """TRANSFER's grid defaults are ExplorationParams' (reuse.exploration.explore), which the
    TRANSFER stage itself never imports."""
    copy = _copy(tmp_path)
    before = {s: stage_hash(copy, s) for s in STAGE_MODULES}
    _edit(copy / "reuse/exploration/explore.py", "saliency_cells: int = 2", "saliency_cells: int = 3")
    assert "transfer" in _changed(copy, before)
