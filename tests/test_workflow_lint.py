"""Hygiene: `snakemake --lint` and `snakefmt --check` are clean (both run in CI)."""

import subprocess
import sys
from pathlib import Path

from tests.workflow_support import REPO, make_workdir


def test_snakemake_lint_is_clean(tmp_path):
    wd = make_workdir(tmp_path)
    proc = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(wd),
                           "--lint"], cwd=wd, capture_output=True, text=True)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0 and "Congratulations, your workflow is in a good condition!" in text, text[-3000:]


def test_snakefmt_check_is_clean():
    snakefmt = Path(sys.executable).parent / "snakefmt"
    cmd = [str(snakefmt)] if snakefmt.exists() else [sys.executable, "-m", "snakefmt"]
    proc = subprocess.run([*cmd, "--check", "Snakefile", "workflow"], cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
