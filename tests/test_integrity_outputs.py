"""Outputs: never over an input, checked before any work, one run per output, the usual file
mode, and one line for every write failure (disk full included)."""

import errno
import os
import subprocess
import sys

import numpy as np
import pytest

from reuse.store import runfiles as rf
from reuse.cli import main
from reuse.errors import OutputError
from reuse.store.journal import Journal, OutputLock
from tests.test_runfiles import _meta, _steps


@pytest.fixture
def run_file(tmp_path):
    steps = _steps(np.random.default_rng(3), n=12)
    return rf.write_run(steps, tmp_path / "run.parquet", _meta(), 26)


@pytest.fixture
def bins_file(run_file, tmp_path):
    out = tmp_path / "bins.parquet"
    assert main(["transfer", "--source", str(run_file), "--out", str(out)]) == 0
    return out


def _one_line(capsys, *parts):
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    for p in parts:
        assert p in err, err
    return err


def test_out_equal_to_an_input_is_refused_and_the_input_kept(run_file, bins_file, tmp_path, capsys):
    link = tmp_path / "link.parquet"
    link.symlink_to(run_file)
    hard = tmp_path / "hard.parquet"
    os.link(bins_file, hard)
    before = {p: p.read_bytes() for p in (run_file, bins_file)}
    cases = [
        (["transfer", "--source", str(run_file), "--out", str(run_file)], "--source"),
        (["transfer", "--source", str(run_file), "--out", str(link)], "--source"),  # through a symlink
        (["evaluate", "--task", "cube", "--run", str(run_file), "--out", str(run_file)], "--run"),
        (["replay", "--task", "ball", "--run", str(run_file), "--out", str(link)], "--run"),
        (["reuse", "--task", "ball", "--bins", str(bins_file), "--seed", "1", "--n", "5", "--k-boot", "5",
          "--out", str(bins_file)], "--bins"),
        (["reuse", "--task", "ball", "--bins", str(bins_file), "--seed", "1", "--n", "5", "--k-boot", "5",
          "--out", str(hard)], "--bins"),  # a hard link
    ]
    for argv, flag in cases:
        assert main(argv) == 2, argv
        _one_line(capsys, "is the same file as", flag)
    assert {p: p.read_bytes() for p in before} == before
    assert not (tmp_path / "run.parquet.journal").exists() and not (tmp_path / "bins.parquet.journal").exists()


def test_products_get_the_usual_mode(run_file, tmp_path):
    old = os.umask(0o022)
    try:
        out = rf.write_run(_steps(np.random.default_rng(1)), tmp_path / "m.parquet", _meta(), 26)
        assert main(["transfer", "--source", str(run_file), "--out", str(tmp_path / "b.parquet")]) == 0
    finally:
        os.umask(old)
    assert out.stat().st_mode & 0o777 == 0o644
    assert (tmp_path / "b.parquet").stat().st_mode & 0o777 == 0o644


def test_output_problems_surface_before_any_work(run_file, tmp_path, capsys, monkeypatch):
    folder = tmp_path / "folder.parquet"
    folder.mkdir()
    # explore would run every interaction before the final write: it must stop first
    argv = ["explore", "--task", "cube", "--seed", "1", "--n", "5", "--k-boot", "5"]
    assert main(argv + ["--out", str(folder)]) == 2
    _one_line(capsys, "folder.parquet", "is a folder")
    assert not (tmp_path / "folder.parquet.journal").exists()
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(argv + ["--out", str(blocker / "run.parquet")]) == 2
    _one_line(capsys, "run.parquet: cannot create the output")
    long = tmp_path / ("r" * 300 + ".parquet")
    assert main(["transfer", "--source", str(run_file), "--out", str(long)]) == 2
    _one_line(capsys, "cannot create the output")
    # the longest name the file system takes still works (its temp file is named to fit)
    fits = tmp_path / ("b" * 232 + ".parquet")  # 240 bytes, 245 with .lock
    assert main(["transfer", "--source", str(run_file), "--out", str(fits)]) == 0 and fits.is_file()

    def denied(*a, **k):
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr("tempfile.mkstemp", denied)  # root ignores chmod, so fake the read-only folder
    assert main(argv + ["--out", str(tmp_path / "ro" / "run.parquet")]) == 2
    _one_line(capsys, "run.parquet: cannot create the output (Permission denied)")
    assert not (tmp_path / "ro" / "run.parquet.journal").exists()


def test_disk_full_is_one_line(run_file, tmp_path, capsys, monkeypatch):
    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("pyarrow.parquet.write_table", full)
    out = tmp_path / "b.parquet"
    assert main(["transfer", "--source", str(run_file), "--out", str(out)]) == 2
    _one_line(capsys, "b.parquet: cannot write the output (no space left on the device)")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.parquet"]  # no temp file, no lock left

    class Full:  # a journal file on a full disk
        closed = False

        def write(self, text):
            raise OSError(errno.ENOSPC, "No space left on device")

        def close(self):
            self.closed = True

    journal = Journal(tmp_path / "x.journal", Full())
    with pytest.raises(OutputError) as exc:
        journal.write({"step": 1})
    journal.close()
    assert "x.journal: cannot write the journal (no space left on the device)" in str(exc.value)


HOLD = """
import sys, time
from reuse.store.journal import OutputLock
lock = OutputLock(sys.argv[1]).acquire()
print("held", flush=True)
time.sleep(60)
"""


def test_a_second_run_on_the_same_output_stops_at_once(run_file, tmp_path, capsys):
    out = tmp_path / "b.parquet"
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(out)], stdout=subprocess.PIPE, text=True,
                              env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    try:
        assert holder.stdout.readline().strip() == "held"
        argv = ["explore", "--task", "cube", "--seed", "2", "--n", "5", "--k-boot", "5", "--out", str(out)]
        assert main(argv) == 2
        _one_line(capsys, "b.parquet.lock", f"PID {holder.pid}")
        assert main(["transfer", "--source", str(run_file), "--out", str(out)]) == 2
        _one_line(capsys, f"PID {holder.pid}")
        assert not out.exists() and not (tmp_path / "b.parquet.journal").exists()
    finally:
        holder.kill()
        holder.wait()
    # the lock dies with its holder, and a finished run leaves no lock file behind
    assert main(["transfer", "--source", str(run_file), "--out", str(out)]) == 0
    assert not (tmp_path / "b.parquet.lock").exists()
    with OutputLock(out):
        with pytest.raises(Exception, match=f"PID {os.getpid()}"):
            OutputLock(out).acquire()
