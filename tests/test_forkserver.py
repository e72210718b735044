"""The workflow's fork server (reuse/forkserver.py): a served command is the command, bit for bit."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from reuse import forkserver
from tests.workflow_support import parquet_content

REPO = Path(__file__).resolve().parent.parent


def _children(pid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


@pytest.fixture
def server(tmp_path, monkeypatch):
    """A server started as the workflow starts it; yields (socket path, process)."""
    monkeypatch.delenv(forkserver.ENV, raising=False)
    started = forkserver.start(str(tmp_path / "fs"))  # the folder need not exist: start makes it
    try:
        path, proc = started
        for _ in range(400):
            if os.path.exists(path):
                break
            time.sleep(0.05)
        assert os.path.exists(path), "the fork server did not come up"
        yield started
    finally:
        forkserver.stop(started)


def _reuse(args, env_path=None, **kw):
    env = {k: v for k, v in os.environ.items() if k != forkserver.ENV}
    if env_path:
        env[forkserver.ENV] = env_path
    return subprocess.run([sys.executable, "-m", "reuse", *args], capture_output=True, text=True, env=env, **kw)


def _explore(out, n=30):
    return ["explore", "--task", "cube", "--seed", "3", "--n", str(n), "--k-boot", "10", "--out", str(out)]


def test_a_served_command_writes_what_it_writes_alone(server, tmp_path):
    path, proc = server
    alone = _reuse(_explore(tmp_path / "alone.parquet"))
    served = _reuse(_explore(tmp_path / "served.parquet"), path)
    assert alone.returncode == served.returncode == 0, served.stderr
    assert parquet_content(tmp_path / "alone.parquet") == parquet_content(tmp_path / "served.parquet")
    # a refused input: the same one line and status through the server
    bad = ["evaluate", "--task", "cube", "--run", str(tmp_path / "missing.parquet"), "--out", str(tmp_path / "e.parquet")]
    a, s = _reuse(bad), _reuse(bad, path)
    assert a.returncode == s.returncode == 2 and a.stderr == s.stderr and s.stderr.count("\n") == 1


def test_the_command_runs_in_a_fork_of_the_server_and_dies_with_its_job(server, tmp_path):
    path, proc = server
    env = {**os.environ, forkserver.ENV: path}
    job = subprocess.Popen([sys.executable, "-m", "reuse", *_explore(tmp_path / "long.parquet", n=2000)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    forks = []
    for _ in range(200):
        forks = _children(proc.pid)
        if forks:
            break
        time.sleep(0.05)
    assert len(forks) == 1, "the command did not run in the server's fork"
    job.send_signal(signal.SIGKILL)  # Snakemake cancelling the job
    job.wait()
    for _ in range(100):
        if not _children(proc.pid):
            break
        time.sleep(0.05)
    assert not _children(proc.pid), "the command outlived its job"
    assert not (tmp_path / "long.parquet").exists()


SCRIPT = """import json, os, sys

from reuse.forkserver import serve_script

serve_script()
sys.stderr = open(snakemake.log[0], "w")
with open(snakemake.output[0], "w") as f:
    json.dump({"ppid": os.getppid(), "word": snakemake.params.word, "file": __file__}, f)
if snakemake.params.word == "fail":
    raise ValueError("a bad word")
"""
SNAKEFILE = """rule:
    name: "{name}"
    output: "{name}.json"
    params: word="{word}"
    log: "{name}.log"
    script: "job.py"
"""


def test_a_script_job_runs_in_a_fork_of_the_server_as_the_script(server, tmp_path):
    path, proc = server
    (tmp_path / "job.py").write_text(SCRIPT)
    (tmp_path / "Snakefile").write_text(SNAKEFILE.format(name="good", word="hello")
                                        + SNAKEFILE.format(name="bad", word="fail"))
    env = {**os.environ, forkserver.ENV: path}
    good = subprocess.run([sys.executable, "-m", "snakemake", "-j1", "good.json"], cwd=tmp_path, env=env,
                          capture_output=True, text=True)
    assert good.returncode == 0, good.stderr[-2000:]
    out = json.loads((tmp_path / "good.json").read_text())
    assert out["ppid"] == proc.pid, "the script did not run in the server's fork"
    assert out["word"] == "hello" and out["file"] == str(tmp_path / "job.py")
    bad = subprocess.run([sys.executable, "-m", "snakemake", "-j1", "bad.json"], cwd=tmp_path, env=env,
                         capture_output=True, text=True)
    assert bad.returncode != 0  # the script's error fails the job, its traceback in the job's log
    assert "ValueError: a bad word" in (tmp_path / "bad.log").read_text()


def test_no_server_or_a_changed_package_runs_the_command_itself(tmp_path, monkeypatch):
    assert forkserver.request(str(tmp_path / "nothing.sock"), ["reuse"]) is None
    # a server on a copy of the package, then one of its module files changes
    shutil.copytree(REPO / "reuse", tmp_path / "pkg" / "reuse", ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setenv("PYTHONPATH", str(tmp_path / "pkg"))
    monkeypatch.delenv(forkserver.ENV, raising=False)
    sock = str(tmp_path / "s.sock")
    proc = subprocess.Popen([sys.executable, "-m", "reuse.forkserver", sock, str(os.getpid())],
                            env={**os.environ, "PYTHONPATH": str(tmp_path / "pkg")}, cwd=tmp_path / "pkg")
    try:
        for _ in range(400):
            if os.path.exists(sock):
                break
            time.sleep(0.05)
        (tmp_path / "pkg/reuse/evaluation.py").write_text((tmp_path / "pkg/reuse/evaluation.py").read_text() + "\n")
        assert forkserver.request(sock, ["reuse", "--version"]) is None  # stale: the job runs it itself
        assert proc.wait(timeout=10) == 0 and not os.path.exists(sock)
    finally:
        proc.kill()


def test_the_server_leaves_with_the_process_that_started_it(tmp_path):
    sock = str(tmp_path / "s.sock")
    starter = subprocess.Popen([sys.executable, "-c",
                                "import subprocess, sys, os, time;"
                                f"subprocess.Popen([sys.executable, '-m', 'reuse.forkserver', {sock!r}, str(os.getpid())]);"
                                "time.sleep(30)"])
    for _ in range(400):
        if os.path.exists(sock):
            break
        time.sleep(0.05)
    servers = _children(starter.pid)
    assert len(servers) == 1
    starter.kill()
    starter.wait()
    for _ in range(100):
        if not Path(f"/proc/{servers[0]}").exists() or "Z" in Path(f"/proc/{servers[0]}/stat").read_text().split()[2]:
            break
        time.sleep(0.05)
    state = Path(f"/proc/{servers[0]}/stat").read_text().split()[2] if Path(f"/proc/{servers[0]}").exists() else "gone"
    assert state in ("gone", "Z")
