"""Atomic writes leave nothing behind: no temp file after an exception, a SIGTERM or (from the
next write of the same target on) a SIGKILL; and a full disk under a workflow script is one line."""

import errno
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from reuse.store import runfiles as rf
from reuse.files.atomic import atomic_path
from reuse.errors import OutputError
from tests.test_runfiles import _meta, _steps

ROOT = Path(__file__).resolve().parent.parent

WRITER = """
import sys, time
from reuse.files.atomic import atomic_path
with atomic_path(sys.argv[1], suffix=".png") as tmp:
    tmp.write_bytes(b"half a figure")
    print("writing", flush=True)
    time.sleep(60)
"""


def _writer(target):
    """A child inside an atomic write of `target`, once it has said so."""
    child = subprocess.Popen([sys.executable, "-c", WRITER, str(target)], stdout=subprocess.PIPE, text=True,
                             env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert child.stdout.readline().strip() == "writing"
    return child


def _hidden(folder):
    return sorted(p.name for p in Path(folder).iterdir() if p.name.startswith("."))


def test_no_temp_file_after_an_exception_or_ctrl_c(tmp_path):
    for exc in (RuntimeError("boom"), KeyboardInterrupt(), SystemExit(3)):
        with pytest.raises(type(exc)):
            with atomic_path(tmp_path / "fig.png", suffix=".png") as tmp:
                tmp.write_bytes(b"x")
                raise exc
        assert list(tmp_path.iterdir()) == []


def test_sigterm_during_a_write_removes_the_temp_file(tmp_path):
    child = _writer(tmp_path / "fig.png")
    assert len(_hidden(tmp_path)) == 1
    child.send_signal(signal.SIGTERM)
    assert child.wait(timeout=30) == 128 + signal.SIGTERM  # the status of a death by SIGTERM
    assert list(tmp_path.iterdir()) == []


def test_a_killed_writers_temp_file_goes_with_the_next_write_and_a_live_ones_stays(tmp_path):
    target = tmp_path / "fig.png"
    killed = _writer(target)
    killed.kill()
    killed.wait(timeout=30)
    stale = _hidden(tmp_path)
    assert len(stale) == 1
    live = _writer(target)
    try:
        held = sorted(set(_hidden(tmp_path)) - set(stale))
        with atomic_path(target, suffix=".png") as tmp:
            tmp.write_bytes(b"figure")
        assert target.read_bytes() == b"figure"
        assert _hidden(tmp_path) == held  # the dead writer's gone, the live writer's kept
    finally:
        live.kill()
        live.wait(timeout=30)


@pytest.fixture
def full_disk(tmp_path):
    """A 64 kB tmpfs, filled up (a real ENOSPC); unmounted at the end."""
    folder = tmp_path / "full"
    folder.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(folder)],
                                           capture_output=True).returncode != 0:
        pytest.skip("mounting a tmpfs needs root")
    try:
        fd = os.open(folder / "filler", os.O_WRONLY | os.O_CREAT)
        try:
            for _ in range(64):
                os.write(fd, b"\0" * 4096)
        except OSError as exc:
            assert exc.errno == errno.ENOSPC
        finally:
            os.close(fd)
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], check=True)


def test_disk_full_in_a_workflow_script_is_one_line(full_disk, tmp_path):
    steps = _steps(np.random.default_rng(3), n=12)
    run = rf.write_run(steps, tmp_path / "run.parquet", _meta("reuse"), 26)
    log = tmp_path / "script.log"
    out = full_disk / "command.json"
    # what Snakemake runs: its `snakemake` object, then the script itself
    preamble = (f"import types\nsnakemake = types.SimpleNamespace(log=[{str(log)!r}], "
                f"input=types.SimpleNamespace(run={str(run)!r}), output=types.SimpleNamespace(command={str(out)!r}))\n")
    script = tmp_path / "fig4_command.py"
    script.write_text(preamble + (ROOT / "workflow" / "scripts" / "fig4_command.py").read_text())
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=60,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode != 0
    assert log.read_text() == f"error: {out}: cannot write the output (no space left on the device)\n"
    assert sorted(p.name for p in full_disk.iterdir()) == ["filler"]  # no temp file left


def test_disk_full_in_the_writers_is_one_line(full_disk):
    with pytest.raises(OutputError, match="run.parquet: cannot write the output \\(no space left on the device\\)"):
        rf.write_run(_steps(np.random.default_rng(1), n=200), full_disk / "run.parquet", _meta(), 26)
    assert sorted(p.name for p in full_disk.iterdir()) == ["filler"]
