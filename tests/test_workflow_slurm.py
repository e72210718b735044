"""The workflow on a real single-node SLURM cluster (Debian slurm-wlm + munge, started by
workflow/slurm/local_cluster.sh) with the slurm profile: grouped submissions, squeue as the status
command, and outputs identical to a local run.

Tests never install system packages: `.ci/run` installs SLURM (`local_cluster.sh install`) and
starts it. This test starts an installed cluster that is not running, and skips, saying why,
when SLURM or Snakemake's SLURM executor plugin is absent or the daemons do not start."""

import importlib.util
import json
import os
import shutil
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.workflow_support import MICRO, REPO, configfiles, make_workdir, outputs, parquet_content, snakemake

SCRIPT = REPO / "workflow/slurm/local_cluster.sh"
STATE = Path(os.environ.get("REUSE_SLURM_DIR", "/tmp/reuse-slurm"))


def _run(*args, env=None, timeout=900):
    return subprocess.run([str(SCRIPT), *args], capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, "REUSE_SLURM_DIR": str(STATE), **(env or {})})


def missing_slurm() -> str | None:
    """Why the SLURM test cannot run here, or None."""
    if shutil.which("slurmctld") is None or shutil.which("sbatch") is None:
        return ("SLURM is not installed (no slurmctld/sbatch on PATH); tests never install system "
                "packages: run `workflow/slurm/local_cluster.sh install` as root, as .ci/run does")
    if importlib.util.find_spec("snakemake_executor_plugin_slurm") is None:
        return ("Snakemake's SLURM executor plugin is not installed (pip package "
                "snakemake-executor-plugin-slurm, pinned in the requirements that .ci/run installs)")
    return None


def start_cluster() -> tuple[Path, bool]:
    """(SLURM_CONF path, whether it was already running); skips with the reason when it cannot run."""
    reason = missing_slurm()
    if reason:
        pytest.skip(reason)
    conf = STATE / "slurm.conf"
    already = conf.exists() and subprocess.run(["sinfo", "-h"], capture_output=True,
                                               env={**os.environ, "SLURM_CONF": str(conf)}).returncode == 0
    proc = _run("start")
    if proc.returncode != 0:
        pytest.skip(f"SLURM daemons cannot be started here: {(proc.stderr or proc.stdout).strip()[-400:]}")
    return conf, already


@pytest.fixture(scope="module")
def cluster():
    conf, already = start_cluster()
    yield conf
    if not already:
        _run("stop")


@pytest.mark.parametrize("absent, reason", [
    ("slurm", "SLURM is not installed .*local_cluster.sh install"),
    ("plugin", "SLURM executor plugin is not installed .*snakemake-executor-plugin-slurm"),
])
def test_skips_with_its_reason_and_never_installs(monkeypatch, absent, reason):
    calls = []
    monkeypatch.setattr(sys.modules[__name__], "_run", lambda *a, **k: calls.append(a))
    monkeypatch.setattr(subprocess, "run", lambda *a, **k: calls.append(a))
    monkeypatch.setattr(shutil, "which", lambda tool: None if absent == "slurm" else f"/usr/bin/{tool}")
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: None)
    monkeypatch.setattr(os, "geteuid", lambda: 0)  # even as root with apt-get at hand
    with pytest.raises(pytest.skip.Exception, match=reason):
        start_cluster()
    assert calls == []


def _shim(tmp_path):
    """squeue and sacct wrappers that log each call, to see which one Snakemake polls."""
    shim = tmp_path / "shim"
    shim.mkdir()
    for tool in ("squeue", "sacct"):
        real = shutil.which(tool)
        path = shim / tool
        path.write_text(f"#!/bin/sh\necho \"$@\" >> {shim}/{tool}.calls\nexec {real} \"$@\"\n")
        path.chmod(path.stat().st_mode | stat.S_IEXEC)
    return shim


@pytest.mark.slow
def test_slurm_run_matches_local_run(cluster, tmp_path):
    local = make_workdir(tmp_path / "local", MICRO)
    snakemake(local, "all")

    shim = _shim(tmp_path)
    remote = make_workdir(tmp_path / "slurm", MICRO)
    start = time.monotonic()
    proc = _snakemake_slurm(remote, {"SLURM_CONF": str(cluster), "PATH": f"{shim}:{os.environ['PATH']}"})
    elapsed = time.monotonic() - start
    log = proc.stdout + proc.stderr

    submitted = log.count("has been submitted with SLURM jobid")
    assert 0 < submitted < 15, log[-3000:]  # 15 jobs, grouped into fewer submissions
    assert "Group job explore" in log and "Group job evaluate" in log
    # squeue is the status command: every job-status query (by the run's name) went to squeue
    squeue_calls = (shim / "squeue.calls").read_text().splitlines()
    assert any("--name" in c and "--states=all" in c for c in squeue_calls)
    sacct = shim / "sacct.calls"
    assert not any("--name" in c for c in (sacct.read_text().splitlines() if sacct.exists() else []))
    print(f"slurm run: {elapsed:.0f} s, {submitted} submissions")

    a, b = outputs(local), outputs(remote)
    assert sorted(a) == sorted(b) and len(a) == 7  # runs, bins, evaluations, Fig. 4's episode
    for name in a:
        ta, ma = parquet_content(a[name])
        tb, mb = parquet_content(b[name])
        assert ta.equals(tb), name
        assert ma == mb, name
        assert a[name].read_bytes() == b[name].read_bytes(), name  # nothing host or time dependent
    for name in ("claims.json", "fig4/command.json", "fig4/effect.json"):
        ja, jb = (json.loads((d / "data/tiny/plots" / name).read_text()) for d in (local, remote))
        assert ja == jb, name
    for side in sorted((local / "data/tiny/plots").glob("*.provenance.json")):  # lineage checkable by hash
        assert side.read_bytes() == (remote / side.relative_to(local)).read_bytes(), side.name
    for png in ("fig4_reused_command", "fig5_error", "fig6_robustness", "fig7_end_positions", "coverage"):
        assert (local / f"data/tiny/plots/{png}.png").read_bytes() == (remote / f"data/tiny/plots/{png}.png").read_bytes()


def _snakemake_slurm(workdir, env):
    """`snakemake all` with the slurm profile (status checks from 2 s for a short test)."""
    cmd = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(workdir), "all",
           "--workflow-profile", str(REPO / "workflow/profiles/slurm"), "--slurm-no-account",
           "--slurm-init-seconds-before-status-checks", "2", "--configfile", *configfiles(workdir)]
    proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=1200,
                          env={**os.environ, **env})
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-5000:]
    return proc
