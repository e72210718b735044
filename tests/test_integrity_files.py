"""Special files and sizes: inputs are regular files read within a bound, outputs are new or
regular files, sizes that cannot fit are refused before any work, and every such case is one
line. Commands that hang or grow on a bad input run in a child with a time and memory limit."""

import json
import os
import resource
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from reuse.store import parquetio
from reuse.store import runfiles as rf
from reuse.cli import main
from reuse.errors import ConfigError, OutputError, RunFileError
from tests.test_integrity_outputs import _one_line
from tests.test_runfiles import _meta, _steps

ROOT = Path(__file__).resolve().parent.parent
AS_ROOT = pytest.mark.skipif(os.geteuid() != 0, reason="device nodes and mounts need root")


@pytest.fixture
def run_file(tmp_path):
    return rf.write_run(_steps(np.random.default_rng(3), n=12), tmp_path / "run.parquet", _meta(), 26)


def _limit_memory():
    resource.setrlimit(resource.RLIMIT_AS, (3 * 2**30, 3 * 2**30))  # a runaway stops here, not the machine


def _cli(*args, timeout=30):
    """`python -m reuse ARGS` in a child bounded in time and memory: (exit code, stderr)."""
    try:
        out = subprocess.run([sys.executable, "-m", "reuse", *map(str, args)], capture_output=True, text=True,
                             timeout=timeout, cwd=ROOT, preexec_fn=_limit_memory,
                             env={**os.environ, "PYTHONPATH": str(ROOT)})
    except subprocess.TimeoutExpired:
        pytest.fail(f"reuse {' '.join(map(str, args))} still running after {timeout} s")
    return out.returncode, out.stderr


def _refused(code_err, *parts):
    code, err = code_err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    for p in parts:
        assert p in err, err


def test_a_special_input_is_refused_at_once(run_file, tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    _refused(_cli("transfer", "--source", fifo, "--out", tmp_path / "b.parquet"), "fifo: the --source file is a FIFO")
    _refused(_cli("episode", "--task", "cube", "--command", fifo), "fifo: command file is a FIFO")
    _refused(_cli("episode", "--task", "cube", "--command", "/dev/zero"), "/dev/zero: command file is a character device")
    _refused(_cli("episode", "--task", "cube", "--tasks-file", fifo, "--command", fifo), "tasks file is a FIFO")
    _refused(_cli("explore", "--task", "cube", "--tasks-file", fifo, "--seed", 1, "--out", tmp_path / "r.parquet"),
             "fifo: the --tasks-file file is a FIFO")
    _refused(_cli("explore", "--task", "cube", "--seed", 1, "--backend", "hardware", "--hardware-config", fifo,
                  "--out", tmp_path / "r.parquet"), "fifo: the --hardware-config file is a FIFO")
    # the journal a resumed run reads, and the one a new run writes
    os.mkfifo(tmp_path / "r.parquet.journal")
    for resume in ((), ("--resume",)):
        _refused(_cli("explore", "--task", "cube", "--seed", 1, "--n", 3, "--k-boot", 3, *resume,
                      "--out", tmp_path / "r.parquet"), "r.parquet.journal: the journal of --out is a FIFO")
    assert not (tmp_path / "b.parquet").exists() and not (tmp_path / "r.parquet").exists()


def test_a_command_file_is_read_within_a_bound(tmp_path):
    big = tmp_path / "big.json"
    big.write_text("[" + "0, " * 26 + " " * 2**20 + "]")
    _refused(_cli("episode", "--task", "cube", "--command", big), "big.json: command file is larger than")
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000)
    _refused(_cli("episode", "--task", "cube", "--command", deep), "deep.json: JSON nested too deeply")


@AS_ROOT
def test_an_output_that_is_not_a_regular_file_is_refused_and_kept(run_file, tmp_path, capsys):
    device = tmp_path / "null"
    os.mknod(device, stat.S_IFCHR | 0o666, os.makedev(1, 3))  # a /dev/null of our own
    fifo = tmp_path / "fifo.parquet"
    os.mkfifo(fifo)
    other = tmp_path / "other.parquet"
    other.write_bytes(b"keep")
    link = tmp_path / "link.parquet"
    link.symlink_to(other)
    for out, kind in ((device, "a character device"), (fifo, "a FIFO"), (link, "a symbolic link")):
        assert main(["transfer", "--source", str(run_file), "--out", str(out)]) == 2
        _one_line(capsys, f"{out}: the output is {kind}", "expected a new path or a regular file")
    assert stat.S_ISCHR(os.lstat(device).st_mode) and stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert link.is_symlink() and other.read_bytes() == b"keep"
    # the writers refuse too, whoever calls them
    with pytest.raises(OutputError, match="is a character device"):
        rf.write_run(_steps(np.random.default_rng(1)), device, _meta(), 26)
    assert stat.S_ISCHR(os.lstat(device).st_mode)


def test_symlink_loops_and_non_utf8_names_are_one_line(run_file, tmp_path, capsys):
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    loop = str(tmp_path / "a")
    assert main(["transfer", "--source", loop, "--out", str(tmp_path / "x.parquet")]) == 2
    _one_line(capsys, "a: cannot read the --source file (a loop of symbolic links)")
    assert main(["evaluate", "--task", "cube", "--run", loop, "--out", str(tmp_path / "x.parquet")]) == 2
    _one_line(capsys, "a loop of symbolic links")
    assert main(["transfer", "--source", str(run_file), "--out", loop]) == 2
    _one_line(capsys, "a: the output is a symbolic link")
    name = os.fsdecode(os.fsencode(str(tmp_path)) + b"/\xff.parquet")
    assert main(["transfer", "--source", str(run_file), "--out", name]) == 2
    _one_line(capsys, "\\xff.parquet: the output's name is not valid UTF-8")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "b", "run.parquet"]


def _rewrite(src, dst, table=None, metadata=None):
    """`src` with its table or its `reuse` metadata replaced (the digest keys dropped)."""
    original = pq.read_table(src)
    table = original if table is None else table
    md = {b"reuse": original.schema.metadata[b"reuse"] if metadata is None else metadata}
    pq.write_table(table.replace_schema_metadata(md), dst)
    return dst


def test_malformed_files_are_one_line(run_file, tmp_path, capsys):
    deep = _rewrite(run_file, tmp_path / "deep.parquet", metadata=b"[" * 100_000 + b"]" * 100_000)
    twice = _rewrite(run_file, tmp_path / "twice.parquet",
                     table=pq.read_table(run_file).append_column("dx", pa.array(np.zeros(12))))
    meta = json.loads(pq.read_table(run_file).schema.metadata[b"reuse"])
    text_task = _rewrite(run_file, tmp_path / "text_task.parquet", metadata=json.dumps({**meta, "task": "cube"}).encode())
    for path, expected in ((deep, "metadata 'reuse' is nested too deeply"),
                           (twice, "column 'dx' appears more than once"),
                           (text_task, "metadata field 'task' is \"cube\", expected a JSON object")):
        assert main(["transfer", "--source", str(path), "--out", str(tmp_path / "b.parquet")]) == 2
        _one_line(capsys, path.name, expected)
        assert main(["evaluate", "--task", "cube", "--run", str(path), "--out", str(tmp_path / "e.parquet")]) == 2
        _one_line(capsys, path.name, expected)


def test_metadata_is_bounded_for_readers_and_writers(run_file, tmp_path, monkeypatch):
    monkeypatch.setattr(parquetio, "METADATA_MAX_BYTES", 100)
    with pytest.raises(RunFileError, match="run.parquet: metadata 'reuse' is .*, expected at most 100 bytes"):
        rf.read_run(run_file)
    with pytest.raises(OutputError, match="more than the 100 bytes a reader takes"):
        rf.write_run(_steps(np.random.default_rng(1)), tmp_path / "new.parquet", _meta(), 26)
    assert not (tmp_path / "new.parquet").exists()


def test_sizes_that_cannot_fit_are_refused_before_any_work(run_file, tmp_path, capsys):
    _refused(_cli("evaluate", "--task", "cube", "--run", run_file, "--n-goals", 100_000_000,
                  "--out", tmp_path / "e.parquet"),
             "--n-goals 100000000 needs ~", "GB of memory, more than the", "this machine has")
    _refused(_cli("evaluate", "--task", "cube", "--run", run_file, "--n-goals", 2_000_000,
                  "--out", tmp_path / "e.parquet"), "of metadata for its goals", "expected at most 1048576 goals")
    _refused(_cli("explore", "--task", "cube", "--seed", 1, "--n", 10**10, "--out", tmp_path / "r.parquet"),
             "--n 10000000000 needs ~20.5 TB of memory, more than the")
    assert main(["transfer", "--source", str(run_file), "--out", str(tmp_path / "b.parquet"),
                 "--grid-cells", "10000000000"]) == 2
    _one_line(capsys, "--grid-cells 10000000000 with --saliency-cells 2 makes 2e+20 cells")
    assert main(["transfer", "--source", str(run_file), "--out", str(tmp_path / "b.parquet"),
                 "--saliency-cells", str(10**22)]) == 2
    _one_line(capsys, "cells, expected at most 9.22e+18")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.parquet"]


def _page_setup(tmp_path):
    intro = tmp_path / "intro.md"
    intro.write_text("Intro.\n")
    docs = tmp_path / "docs"
    docs.mkdir()
    beside = docs / "fig.png"
    beside.write_bytes(b"an unrelated file beside the page")
    frag = tmp_path / "plots"
    frag.mkdir()
    (frag / "fig.png").write_bytes(b"the fragment's figure")
    secret = tmp_path / "secret"
    secret.mkdir()
    (secret / "passwd.png").write_bytes(b"a file outside the fragment's folder")
    return intro, docs, beside, frag


def test_results_sections_are_plain_words_and_links_stay_in_the_fragments_folder(tmp_path, capsys):
    intro, docs, beside, frag = _page_setup(tmp_path)
    (frag / "results.md").write_text("### Figures\n\n![a figure](fig.png)\n")
    page = docs / "results.md"
    for name in ("..", ".", "a/b", ".hidden"):
        assert main(["results", f"{name}={frag / 'results.md'}", "--out", str(page), "--intro", str(intro)]) == 2
        _one_line(capsys, f"section name '{name}': expected a plain word")
    assert beside.read_bytes() == b"an unrelated file beside the page" and not page.exists()
    (frag / "link.png").symlink_to(tmp_path / "secret" / "passwd.png")
    for link in ("../secret/passwd.png", "sub/../../secret/passwd.png", "link.png"):
        (frag / "bad.md").write_text(f"![x]({link})\n")
        assert main(["results", f"default={frag / 'bad.md'}", "--out", str(page), "--intro", str(intro)]) == 2
        _one_line(capsys, f"image '{link}' leaves the fragment's folder")
    assert not page.exists() and not (docs / "results").exists()
    assert main(["results", f"default={frag / 'results.md'}", "--out", str(page), "--intro", str(intro)]) == 0
    assert (docs / "results" / "default" / "fig.png").read_bytes() == b"the fragment's figure"
    assert "![a figure](results/default/fig.png)" in page.read_text()
    assert beside.read_bytes() == b"an unrelated file beside the page"


def test_results_page_out_and_inputs_are_checked(tmp_path, capsys):
    intro, docs, beside, frag = _page_setup(tmp_path)
    (frag / "results.md").write_text("### Figures\n\n![a figure](fig.png)\n")
    fifo = docs / "results.md"
    os.mkfifo(fifo)
    _refused(_cli("results", f"default={frag / 'results.md'}", "--out", fifo, "--intro", intro),
             "results.md: the output is a FIFO")  # in a child: writing a FIFO blocks
    os.mkfifo(frag / "pipe.png")
    (frag / "pipe.md").write_text("![x](pipe.png)\n")
    assert main(["results", f"default={frag / 'pipe.md'}", "--out", str(docs / "page.md"),
                 "--intro", str(intro)]) == 2
    _one_line(capsys, "pipe.png")


def test_episode_outputs_are_checked(tmp_path, capsys):
    command = tmp_path / "command.json"
    command.write_text(json.dumps([0.0] * 24 + [0.3, 0.3]))
    blocker = tmp_path / "file"
    blocker.write_text("x")
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    assert main(["render", "--task", "cube", "--command", str(command), "--out", str(blocker)]) == 2
    _one_line(capsys, "file: --out is a regular file, expected a folder")
    assert main(["render", "--task", "cube", "--command", str(command), "--out", str(fifo)]) == 2
    _one_line(capsys, "fifo: --out is a FIFO")
    assert main(["episode", "--task", "cube", "--command", str(command), "--record", str(fifo)]) == 2
    _one_line(capsys, "fifo: the output is a FIFO")
    assert blocker.read_text() == "x" and stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_a_special_file_where_a_library_reads_a_whole_file_is_refused_at_once(tmp_path):
    """A sidecar `reuse provenance` reads, the hardware config of `emulate-bus` and a Motive export:
    each read in one piece, so a FIFO there would block and /dev/zero would never end."""
    from reuse.hardware.capture import CaptureError
    from reuse.hardware.config import load_config
    from reuse.hardware.motive import read_motive_csv
    from reuse.store.sidecar import ProvenanceError, read_json

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for read, error in ((lambda p: read_json(p, "sidecar"), ProvenanceError), (load_config, ConfigError),
                        (read_motive_csv, CaptureError)):
        for path, kind in ((fifo, r"a FIFO \(named pipe\)"), (Path("/dev/zero"), "a character device")):
            with pytest.raises(error, match=f"is {kind}, expected a regular file"):
                read(path)
