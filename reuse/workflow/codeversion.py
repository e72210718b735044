"""Per-stage source hashes. A stage's hash covers the source of the `reuse` modules it imports
(transitively) and of the command line that runs it, so editing an algorithm, a default or the
way an argument reaches the stage reruns that stage and, through its outputs, what follows.
(Not the run files' `code_version`, which is the package version and git commit.)"""

from __future__ import annotations

import ast
import functools
import hashlib
from pathlib import Path

from ..errors import ReuseError

# `closure`: modules hashed with everything they import; `files`: hashed alone (the stage
# functions import every stage lazily, and the learning CLI imports the defaults of all four
# stages, so following their imports would tie all stages together).
# The command line of a stage is part of it: `python -m reuse` (`__main__`, `_exit`), `reuse.cli`
# (the parser and main), the subcommand module that turns arguments and their defaults into the
# stage function's call, and the guards around its handler. These are hashed by their code
# without docstrings, comments and help texts (`_cli_code`): an edit to `--help` reruns nothing.
# Left out: the other subcommand modules, which only register their own subparsers, and the
# modules the subcommand imports for other stages' defaults; where a default of this stage
# comes from another module, that module is listed (TRANSFER's grid from ExplorationParams).
_STAGES = ["reuse.stages.functions"]
_ENTRY = ["reuse.__main__", "reuse._exit", "reuse.cli"]
_LEARNING_CLI = _STAGES + _ENTRY + ["reuse.cli.learning", "reuse.cli.guards"]
STAGE_MODULES = {
    "explore": {"closure": ["reuse.stages.runner", "reuse.sim.environment"], "files": _LEARNING_CLI},
    "transfer": {"closure": ["reuse.exploration.transfer", "reuse.store.runfiles"],
                 "files": _LEARNING_CLI + ["reuse.exploration.explore"]},
    "reuse": {"closure": ["reuse.stages.runner", "reuse.exploration.reuse", "reuse.sim.environment"],
              "files": _LEARNING_CLI},
    "evaluate": {"closure": ["reuse.evaluation", "reuse.store.runfiles"], "files": _LEARNING_CLI},
    "episode": {"closure": ["reuse.sim.environment", "reuse.store.trajectory", "reuse.robot.dmp"],
                "files": _ENTRY + ["reuse.cli.episode"]},
    # the plot adapters too: Snakemake's code trigger sees a script's path, not its text
    "plots": {"closure": ["reuse.plots", "reuse.store.provenance", "reuse.store.trajectory"], "files": [],
              "paths": ["workflow/scripts/*.py"]},
}
# The stages behind each kind of figure: an evaluation change does not touch Fig. 7 (drawn
# from runs) and an episode change touches only Fig. 4.
_RUN_STAGES = ["explore", "transfer", "reuse", "plots"]
FIGURE_STAGES = {"fig4": _RUN_STAGES + ["episode"], "fig7": _RUN_STAGES, "curves": _RUN_STAGES + ["evaluate"]}


def _module_file(repo: Path, name: str) -> Path | None:
    base = repo.joinpath(*name.split("."))
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def imports(name: str, path: Path) -> frozenset[str]:
    """Names of the `reuse` modules a module imports (absolute or relative, any depth)."""
    return _imports(name, path.name == "__init__.py", str(path), path.read_text())


@functools.lru_cache(maxsize=512)
def _imports(name: str, is_package: bool, path: str, text: str) -> frozenset[str]:
    """By the module's text: the stages share most of their modules."""
    package = name if is_package else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(text, path)):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1])
                target = f"{base}.{node.module}" if node.module else base
            else:
                target = node.module or ""
            found.add(target)
            found.update(f"{target}.{a.name}" for a in node.names)  # `from pkg import submodule`
    return frozenset(m for m in found if m == "reuse" or m.startswith("reuse."))


def module_closure(repo: Path, names, files=()) -> list[str]:
    """Files of the given modules, their parent packages' __init__ files and every `reuse`
    module they import; a package given by name stands for all its modules."""
    todo = [(n, True) for n in names]
    for n in names:
        path = _module_file(repo, n)
        if path is None:
            raise ReuseError(f"stage hash: module {n} not found under {repo}")
        if path.name == "__init__.py":
            todo += [(f"{n}.{p.stem}", True) for p in path.parent.glob("*.py") if p.name != "__init__.py"]
    todo += [(n, False) for n in files]
    found = {}
    while todo:
        name, follow = todo.pop()
        if name in found and (found[name][1] or not follow):
            continue
        path = _module_file(repo, name)
        found[name] = (path, follow)
        if path is None:
            continue
        parts = name.split(".")
        todo.extend((".".join(parts[:i]), False) for i in range(1, len(parts)))
        if follow:
            todo.extend((m, True) for m in imports(name, path))
    return sorted(str(p.relative_to(repo)) for p, _ in found.values() if p is not None)


def stage_files(repo: Path, stage: str) -> list[str]:
    """The files (relative to the repository) whose bytes make up a stage's hash."""
    spec = STAGE_MODULES[stage]
    extra = [str(p.relative_to(repo)) for g in spec.get("paths", ()) for p in sorted(repo.glob(g))]
    return module_closure(repo, spec["closure"], spec["files"]) + extra


_HELP_KEYWORDS = frozenset({"help", "description", "epilog"})


def _is_cli(rel: str) -> bool:
    return rel.startswith("reuse/cli/") or rel == "reuse/__main__.py"


def _cli_code(rel: str, text: str) -> bytes:
    """A command-line module's code without docstrings, comments and the help texts of its
    parsers and options: what it does with the arguments, not what it says about them."""
    tree = ast.parse(text, rel)
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and body
                and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            body[0] = ast.Pass()
        if isinstance(node, ast.Call):
            for kw in node.keywords:
                if kw.arg in _HELP_KEYWORDS:
                    kw.value = ast.Constant("")
    return ast.dump(tree).encode()


def stage_hash(repo: Path, stage: str) -> str:
    h = hashlib.sha256()
    for rel in stage_files(repo, stage):
        path = repo / rel
        data = _cli_code(rel, path.read_text()) if _is_cli(rel) else path.read_bytes()
        h.update(rel.encode() + b"\0" + data + b"\0")
    return h.hexdigest()[:16]


def stage_hashes(repo: Path) -> dict[str, str]:
    return {stage: stage_hash(repo, stage) for stage in STAGE_MODULES}
