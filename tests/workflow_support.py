"""Helpers for the workflow tests (no tests here): a scratch working directory with the repo's
config, Snakemake runs against the repo's Snakefile, and the exact job set of a dry run."""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import yaml

REPO = Path(__file__).resolve().parent.parent
SNAKEFILE = REPO / "Snakefile"

# A smaller variant of config/tiny.yaml for the tests that run the workflow several times:
# one pair, one repetition (15 jobs).
MICRO = {
    "repetitions": 1,
    "pairs": [{"source": "cube", "target": "ball"}],
    "plots": {"fig4": {"source": "cube", "target": "ball", "repetition": 0},
              "fig6": {"source": "cube", "target": "ball"},
              "fig7": {"source": "cube", "target": "ball", "repetition": 0}},
}


def make_workdir(path: Path, *overrides: dict) -> Path:
    """A working directory holding config/config.yaml, config/tiny.yaml and the overrides."""
    (path / "config").mkdir(parents=True, exist_ok=True)
    for name in ("config.yaml", "tiny.yaml"):
        shutil.copy(REPO / "config" / name, path / "config" / name)
    for i, o in enumerate(overrides):
        (path / "config" / f"override{i}.yaml").write_text(yaml.safe_dump(o))
    return path


def file_hashes(workdir: Path) -> dict[str, str]:
    """sha256 of every file under the workdir's data/, the logs left out."""
    data = workdir / "data"
    return {str(p.relative_to(data)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(data.rglob("*")) if p.is_file() and "logs" not in p.relative_to(data).parts}


class TinyRun:
    """One tiny `snakemake all` (-j2, the profile's cores) in a fresh working directory, kept
    untouched: `jobs` is the dry run's job set before it ran, `hashes` its data files, and
    `copy` gives a test its own working copy (Snakemake's records and the files' times kept, so
    the copy is up to date)."""

    def __init__(self, path: Path):
        self.path = make_workdir(path)
        self.jobs = dry_run_jobs(self.path)
        snakemake(self.path, "-j2", "all")
        self.hashes = file_hashes(self.path)

    def copy(self, dst: Path) -> Path:
        shutil.copytree(self.path, dst, symlinks=True)
        return dst


def configfiles(workdir: Path, extra=()) -> list[str]:
    files = ["config/tiny.yaml"] + sorted(str(p.relative_to(workdir)) for p in (workdir / "config").glob("override*.yaml"))
    return files + [str(e) for e in extra]


def snakemake(workdir: Path, *args, extra_configs=(), check=True, timeout=900, env=None, profile=True,
              snakefile=SNAKEFILE):
    """Run Snakemake on the repo's Snakefile in `workdir` with tiny.yaml + overrides."""
    cmd = [sys.executable, "-m", "snakemake", "-s", str(snakefile), "-d", str(workdir), *args]
    if profile:
        cmd += ["--workflow-profile", str(REPO / "workflow/profiles/default")]
    cmd += ["--configfile", *configfiles(workdir, extra_configs)]
    proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **(env or {})})
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake {' '.join(args)} failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n"
                             f"{proc.stderr[-6000:]}")
    return proc


_JOB = re.compile(r"^(?:local)?rule (\w+):\n(?:    .*\n)*?    output: ([^\n]+)", re.M)


def dry_run_jobs(workdir: Path, *args, extra_configs=(), snakefile=SNAKEFILE) -> set[str]:
    """The exact jobs a run would execute, as 'rule:first output' (rule `all` left out)."""
    proc = snakemake(workdir, "-n", *args, extra_configs=extra_configs, snakefile=snakefile)
    text = proc.stdout + proc.stderr
    if "Nothing to be done" in text:
        return set()
    jobs = {f"{m.group(1)}:{m.group(2).split(', ')[0]}" for m in _JOB.finditer(text)}
    if not jobs:
        raise AssertionError(f"could not parse the dry run:\n{text[-3000:]}")
    return {j for j in jobs if not j.startswith("all:") and not j.startswith("sweep:")}


def parquet_content(path: Path):
    """A Parquet file's table and metadata, minus what legitimately differs between two runs."""
    table = pq.read_table(path)
    meta = table.schema.metadata or {}
    import json

    reuse = json.loads(meta.get(b"reuse", b"{}"))
    reuse.pop("created_utc", None)
    return table.replace_schema_metadata(None), reuse


def outputs(workdir: Path, pattern="data/**/*.parquet") -> dict[str, Path]:
    return {str(p.relative_to(workdir)): p for p in sorted(workdir.glob(pattern))
            if "/logs/" not in str(p) and not p.name.startswith(".")}
