"""Code versions: each stage's source hash covers the command line that runs the stage (its
help texts aside), and a run file's `code_version` marks a tree with uncommitted changes."""

import os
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


def _git(repo, *args):
    return subprocess.run(["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@example.org", *args],
                          capture_output=True, text=True, check=True).stdout.strip()


def _version(repo):
    """`code_version()` as a fresh process with the package of `repo` records it."""
    out = subprocess.run([sys.executable, "-c", "from reuse.store.runfiles import code_version; print(code_version())"],
                         cwd=repo, capture_output=True, text=True, timeout=60,
                         env={"PYTHONPATH": str(repo), "PATH": os.environ["PATH"]})
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout.strip()


def test_code_version_marks_a_modified_tree_and_is_stable_for_one_tree(tmp_path):
    repo = tmp_path / "repo"
    shutil.copytree(REPO / "reuse", repo / "reuse", ignore=shutil.ignore_patterns("__pycache__"))
    (repo / ".gitignore").write_text("__pycache__/\n")
    _git(repo, "init", "-q")
    _git(repo, "add", ".")
    _git(repo, "commit", "-q", "-m", "clean")
    commit = _git(repo, "rev-parse", "--short=12", "HEAD")
    clean = _version(repo)
    assert clean.endswith(f"+g{commit}")
    (repo / "notes.txt").write_text("not the package\n")  # outside the package: still clean
    assert _version(repo) == clean
    salience = repo / "reuse/salience.py"
    salience.write_text(salience.read_text() + "\n# an uncommitted edit\n")
    dirty = _version(repo)
    assert dirty == f"{clean}.dirty" and _version(repo) == dirty  # the same mark for both runs of one tree
    _git(repo, "add", "reuse/salience.py")  # staged is not committed
    assert _version(repo) == dirty
    _git(repo, "commit", "-q", "-m", "edit")
    assert _version(repo) == clean.replace(commit, _git(repo, "rev-parse", "--short=12", "HEAD"))
    (repo / "reuse/extra.py").write_text("X = 1\n")  # a new module the package could import
    assert _version(repo).endswith(".dirty")
