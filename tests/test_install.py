"""A wheel built from the repo installs without the checkout: its own distribution name, the
licence, the dependency ranges, and the data files the package reads at run time."""

import email
import json
import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest
from packaging.requirements import Requirement

from tests.conftest import folding_command

REPO = Path(__file__).resolve().parents[1]
# What a build reads: the package (its _config/ links point into config/) and the project files.
SOURCES = ("pyproject.toml", "README.md", "LICENSE", "config/tasks.yaml", "config/hardware.yaml")


def _pip(*args, cwd):
    out = subprocess.run([sys.executable, "-m", "pip", *args, "--no-index", "-q"], cwd=cwd,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(wheel, site folder): built from a copy of the sources, so no build/ lands in the repo."""
    tmp = tmp_path_factory.mktemp("install")
    src = tmp / "src"
    for rel in (r for r in SOURCES if (REPO / r).exists()):  # the build says what it misses
        (src / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / rel, src / rel)
    shutil.copytree(REPO / "reuse", src / "reuse", symlinks=True,
                    ignore=shutil.ignore_patterns("__pycache__"))
    _pip("wheel", "--no-deps", "--no-build-isolation", ".", "-w", str(tmp / "dist"), cwd=src)
    (wheel,) = (tmp / "dist").glob("*.whl")
    _pip("install", "--no-deps", "--target", str(tmp / "site"), str(wheel), cwd=tmp)
    return wheel, tmp / "site"


def _metadata(wheel):
    with zipfile.ZipFile(wheel) as z:
        name = next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))
        return email.message_from_bytes(z.read(name))


def test_wheel_metadata_names_distribution_licence_and_ranges(installed):
    meta = _metadata(installed[0])
    assert meta["Name"] == "reuse-motor-commands"  # "reuse" on PyPI is another project
    assert meta["License-Expression"] == "BSD-3-Clause" and meta["License-File"] == "LICENSE"
    reqs = {Requirement(r).name.lower(): Requirement(r) for r in meta.get_all("Requires-Dist")
            if "extra ==" not in r}
    for name in ("numpy", "scipy", "pandas", "pyarrow", "pybullet", "snakemake", "pyyaml", "jsonschema",
                 "dynamixel-sdk", "natnet", "pyserial", "rocrate", "roc-validator", "matplotlib", "seaborn"):
        assert name in reqs, name
        assert any(s.operator == ">=" for s in reqs[name].specifier), f"{name}: no lower bound"
    assert str(reqs["numpy"].specifier) == "<3,>=2.4.6"
    # The lock (environment.txt) satisfies every range: its pins are the tested lower bounds.
    pins = dict(line.split("==") for line in (REPO / "environment.txt").read_text().splitlines()
                if "==" in line and not line.startswith("#"))
    pins = {k.lower(): v for k, v in pins.items()}
    for name, req in reqs.items():
        assert req.specifier.contains(pins[name]), f"{name}=={pins[name]} outside {req.specifier}"
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert project["license-files"] == ["LICENSE"] and project["scripts"]["reuse"] == "reuse.cli:main"


def test_wheel_ships_the_config_files_not_links(installed):
    wheel, site = installed
    with zipfile.ZipFile(wheel) as z:
        for name in ("tasks.yaml", "hardware.yaml"):
            assert z.read(f"reuse/_config/{name}") == (REPO / "config" / name).read_bytes()
    assert not (site / "reuse" / "_config" / "tasks.yaml").is_symlink()


def test_installed_package_runs_an_episode_from_any_folder(installed, tmp_path):
    _, site = installed
    cmd = tmp_path / "cmd.json"
    cmd.write_text(json.dumps(folding_command().tolist()))
    env = {**os.environ, "PYTHONPATH": str(site)}
    where = subprocess.run([sys.executable, "-c", "import reuse, reuse.sim.task as t, reuse.hardware.config as h;"
                            "print(reuse.__file__); print(t.DEFAULT_TASKS_FILE); print(h.DEFAULT_PATH)"],
                           cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert where.returncode == 0, where.stderr
    for line in where.stdout.split():
        assert Path(line).is_relative_to(site) and Path(line).is_file(), line
    out = subprocess.run([sys.executable, "-m", "reuse", "episode", "--task", "cube", "--command", str(cmd)],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    effect = json.loads(out.stdout)
    assert set(effect) >= {"dx", "dy", "saliency", "truncated"}
    here = subprocess.run([sys.executable, "-m", "reuse", "episode", "--task", "cube", "--command", str(cmd)],
                          cwd=REPO, capture_output=True, text=True, timeout=60)
    assert json.loads(here.stdout) == effect  # the shipped tasks are the repo's
