"""The package's layers are a contract: `lint-imports` (import-linter) checks the contracts of
pyproject.toml, a module that imports a layer above its own breaks it, and docs/architecture.md
lists the layers in the contract's order."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
LINT = Path(sys.executable).with_name("lint-imports")
ANSI = re.compile(r"\x1b\[[0-9;]*m")


def _contracts() -> list[dict]:
    return tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"]


def _layers() -> list[str]:
    (layers,) = [c["layers"] for c in _contracts() if c["type"] == "layers"]
    return layers


def _lint(root: Path) -> subprocess.CompletedProcess:
    """lint-imports on the package under `root` (its pyproject.toml, its `reuse`), without cache."""
    env = {**os.environ, "PYTHONPATH": str(root), "COLUMNS": "200"}
    proc = subprocess.run([str(LINT), "--no-cache"], cwd=root, capture_output=True, text=True,
                          env=env, timeout=120)
    proc.stdout = ANSI.sub("", proc.stdout)  # import-linter colours its report even into a pipe
    return proc


def test_the_package_keeps_its_contracts():
    proc = _lint(REPO)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    kept = re.search(r"Contracts: (\d+) kept, (\d+) broken", proc.stdout)
    assert kept and int(kept[1]) == len(_contracts()) and kept[2] == "0", proc.stdout[-2000:]


def test_every_module_of_the_package_is_in_a_layer():
    named = {name.strip() for layer in _layers() for name in re.split(r"[|:]", layer)}
    top = {p.stem if p.suffix == ".py" else p.name for p in (REPO / "reuse").iterdir()
           if (p.suffix == ".py" and p.name != "__init__.py") or (p / "__init__.py").is_file()}
    assert top == named


def test_an_import_of_a_higher_layer_breaks_the_contract(tmp_path):
    shutil.copytree(REPO / "reuse", tmp_path / "reuse", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(REPO / "pyproject.toml", tmp_path / "pyproject.toml")
    grid = tmp_path / "reuse" / "exploration" / "grid.py"
    grid.write_text(grid.read_text() + "\nfrom ..store.runfiles import read_run  # noqa: E402,F401\n")
    proc = _lint(tmp_path)
    assert proc.returncode == 1, proc.stdout[-3000:] + proc.stderr[-2000:]
    report = proc.stdout.split("\nBroken contracts\n", 1)[1]
    layers = report.split("Each layer imports only the layers below it\n", 1)[1].split("\n\n\n", 1)[0]
    assert "reuse.exploration is not allowed to import reuse.store" in layers, report
    assert re.search(r"- reuse\.exploration\.grid -> reuse\.store\.runfiles \(l\.\d+\)", layers), report
    for name in ("Each layer imports only the layers below it", "The algorithms know nothing of pybullet, servos, run files or Snakemake",
                 "No package cycle"):
        assert f"{name} BROKEN" in proc.stdout, proc.stdout[-3000:]
    assert "Nothing below the workflow imports it KEPT" in proc.stdout


def test_the_architecture_doc_lists_the_contract_layers_in_order():
    text = (REPO / "docs" / "architecture.md").read_text()
    section = text.split("## The layers", 1)[1].split("\n## ", 1)[0]
    rows = [r.replace("\\|", "|") for r in re.findall(r"^\| `([^`]+)` \|", section, re.M)]
    assert rows == _layers()
