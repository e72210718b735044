"""Per-stage source hashes. A stage's hash covers the source of the `reuse` modules it imports
(transitively), so editing an algorithm reruns that stage and, through its outputs, what follows.
(Not the run files' `code_version`, which is the package version and git commit.)"""

from __future__ import annotations

import ast
import functools
import hashlib
from pathlib import Path

from ..errors import ReuseError

# `closure`: modules hashed with everything they import; `files`: hashed alone (the stage
# functions import every stage lazily, so following their imports would tie all stages together).
# The learning CLI only parses arguments into those functions: its text (help, say) is no part
# of a result.
_STAGES = ["reuse.exploration.stages"]
STAGE_MODULES = {
    "explore": {"closure": ["reuse.exploration.runner", "reuse.environment"], "files": _STAGES},
    "transfer": {"closure": ["reuse.exploration.transfer", "reuse.runfiles"], "files": _STAGES},
    "reuse": {"closure": ["reuse.exploration.runner", "reuse.exploration.reuse", "reuse.environment"],
              "files": _STAGES},
    "evaluate": {"closure": ["reuse.evaluation", "reuse.runfiles"], "files": _STAGES},
    "episode": {"closure": ["reuse.environment", "reuse.trajectory", "reuse.dmp"],
                "files": ["reuse.cli.episode", "reuse.cli", "reuse.__main__"]},
    # the plot adapters too: Snakemake's code trigger sees a script's path, not its text
    "plots": {"closure": ["reuse.plots", "reuse.provenance", "reuse.trajectory"], "files": [],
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


def stage_hash(repo: Path, stage: str) -> str:
    h = hashlib.sha256()
    for rel in stage_files(repo, stage):
        h.update(rel.encode() + b"\0" + (repo / rel).read_bytes() + b"\0")
    return h.hexdigest()[:16]


def stage_hashes(repo: Path) -> dict[str, str]:
    return {stage: stage_hash(repo, stage) for stage in STAGE_MODULES}
