"""What a damaged journal can do to a resumed run: nothing silent.

Every line carries a crc32. The last line (the one a stop or a full disk was writing) may be cut
or fail its checksum: it is dropped and its step redone. A bad line before it, lines out of
order, more steps than the run's n, or a journal of the format without checksums: one line,
exit 2, nothing resumed."""

import json
import logging
import os
import subprocess
import zlib

import pyarrow.parquet as pq
import pytest

from reuse.cli import main
from reuse.errors import RunFileError
from reuse.store.journal import Journal, journal_path, read_journal

ARGS = ["explore", "--task", "cube", "--seed", "3", "--n", "8", "--k-boot", "8"]


def _strip(path):
    return pq.read_table(path).replace_schema_metadata(None)


def _line(record: dict) -> bytes:
    """A journal line as the format says: the JSON, then its crc32 as the last field."""
    body = json.dumps(record, separators=(",", ":")).encode()
    return body[:-1] + b',"crc32":"%08x"}' % zlib.crc32(body)


@pytest.fixture
def kept(tmp_path, monkeypatch):
    """(reference run file, output of a run whose journal was kept as a kill would, its lines)."""
    ref = tmp_path / "ref.parquet"
    assert main(ARGS + ["--out", str(ref)]) == 0
    out = tmp_path / "run.parquet"
    with monkeypatch.context() as m:
        m.setattr(Journal, "remove", Journal.close)
        assert main(ARGS + ["--out", str(out)]) == 0
    out.unlink()
    lines = journal_path(out).read_bytes().split(b"\n")
    assert lines[-1] == b"" and len(lines) == 10  # header, 8 steps, the final newline
    return ref, out, lines[:-1]


def _write(out, lines):
    journal_path(out).write_bytes(b"\n".join(lines) + b"\n")


def _change_a_digit(line: bytes) -> bytes:
    at = line.index(b'"effect":[') + len(b'"effect":[')
    while not line[at:at + 1].isdigit():
        at += 1
    digit = b"7" if line[at:at + 1] != b"7" else b"3"
    return line[:at] + digit + line[at + 1:]


def _one_error_line(capsys, *parts):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    for part in parts:
        assert part in err[0], err[0]


def test_a_changed_digit_in_the_last_line_is_dropped_and_redone(kept, caplog):
    ref, out, lines = kept
    lines[-1] = _change_a_digit(lines[-1])
    _write(out, lines)
    with caplog.at_level(logging.INFO):
        assert main(ARGS + ["--out", str(out), "--resume"]) == 0
    assert "the last line (9) is corrupt (its crc32 does not match its bytes); it is dropped" in caplog.text
    assert "at t=7" in caplog.text
    assert _strip(out).equals(_strip(ref))


def test_a_changed_digit_before_the_last_line_refuses_to_resume(kept, capsys):
    _, out, lines = kept
    lines[4] = _change_a_digit(lines[4])
    _write(out, lines)
    assert main(ARGS + ["--out", str(out), "--resume"]) == 2
    _one_error_line(capsys, "run.parquet.journal: line 5 of 9 is corrupt (its crc32 does not match its bytes)",
                    "delete it to start the run afresh")
    assert not out.exists()


def test_a_journal_without_checksums_is_refused_by_its_version(kept, capsys):
    """The format before checksums (version 1): its lines cannot be told from damaged ones."""
    _, out, lines = kept
    old = []
    for raw in lines:
        record = json.loads(raw)
        del record["crc32"]
        if "journal_version" in record:
            record["journal_version"] = 1
        old.append(json.dumps(record, separators=(",", ":")).encode())
    _write(out, old)
    assert main(ARGS + ["--out", str(out), "--resume"]) == 2
    _one_error_line(capsys, "run.parquet.journal: journal field 'journal_version' is 1, expected 2 (a journal of an "
                    "older reuse, without line checksums")


def test_swapped_lines_are_one_line(kept, capsys):
    _, out, lines = kept
    lines[3], lines[4] = lines[4], lines[3]
    _write(out, lines)
    assert main(ARGS + ["--out", str(out), "--resume"]) == 2
    _one_error_line(capsys, "run.parquet.journal: line 4 holds step t=3, expected t=2 (lines out of order")


def test_a_journal_longer_than_n_is_one_line(kept, capsys):
    _, out, lines = kept
    extra = json.loads(lines[-1])
    del extra["crc32"]
    extra["step"]["t"] = 8
    _write(out, lines + [_line(extra)])
    assert main(ARGS + ["--out", str(out), "--resume"]) == 2
    _one_error_line(capsys, "run.parquet.journal: journal holds 9 steps, more than the run's n = 8")


@pytest.mark.parametrize("bad,why", [(b'{"step": {"t": 2}, "rng": "\xff"}', "no crc32 field at its end"),
                                     (_line({"step": {"t": 2}, "rng": 1})[:-3] + b'0"}',
                                      "its crc32 does not match its bytes"),
                                     (_line({"step": {"t": 2}, "r": 1}), "not a journal record"),
                                     (b'{"a":"\xff","crc32":"%08x"}' % zlib.crc32(b'{"a":"\xff"}'),
                                      "a byte that is not UTF-8")])
def test_a_bad_line_is_dropped_if_last_and_refused_before(tmp_path, caplog, bad, why):
    path = tmp_path / "run.parquet.journal"
    j = Journal.create(path, {"kind": "explore"}, fsync=False)
    for t in range(4):
        j.write({"step": {"t": t}, "rng": {"state": t}})
    j.close()
    good = path.read_bytes().split(b"\n")[:-1]
    path.write_bytes(b"\n".join(good + [bad]) + b"\n")
    with caplog.at_level(logging.WARNING, logger="reuse.store.journal"):
        header, records, valid = read_journal(path)
    assert header["kind"] == "explore" and [r["step"]["t"] for r in records] == [0, 1, 2, 3]
    assert valid == len(b"\n".join(good)) + 1
    assert f"the last line (6) is corrupt ({why}); it is dropped" in caplog.text
    path.write_bytes(b"\n".join(good[:3] + [bad] + good[3:]) + b"\n")
    with pytest.raises(RunFileError, match=rf"run.parquet.journal: line 4 of 6 is corrupt \({why}\)"):
        read_journal(path)


def test_a_cut_last_line_is_dropped(tmp_path):
    path = tmp_path / "run.parquet.journal"
    j = Journal.create(path, {"kind": "explore"}, fsync=False)
    j.write({"step": {"t": 0}, "rng": {}})
    j.close()
    data = path.read_bytes()
    path.write_bytes(data + _line({"step": {"t": 1}, "rng": {}})[:-5])
    _, records, valid = read_journal(path)
    assert [r["step"] for r in records] == [{"t": 0}] and valid == len(data)


@pytest.fixture
def tiny_disk(tmp_path):
    """A real 12 KiB tmpfs (this suite runs as root), unmounted afterwards."""
    disk = tmp_path / "disk"
    disk.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=12k", "tmpfs", str(disk)], capture_output=True)
    if mounted.returncode:
        pytest.skip(f"cannot mount a tmpfs: {mounted.stderr.decode().strip()}")
    try:
        yield disk
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=True)


def test_disk_full_while_journalling_is_one_line_and_resumable(tiny_disk, tmp_path, capsys):
    args = ["explore", "--task", "cube", "--seed", "5", "--n", "24", "--k-boot", "24"]
    out = tiny_disk / "run.parquet"
    assert main(args + ["--out", str(out)]) == 2
    _one_error_line(capsys, "run.parquet.journal: cannot write the journal (no space left on the device); the lines "
                    "written so far are kept, rerun with --resume to continue")
    assert not out.exists() and journal_path(out).exists()
    subprocess.run(["mount", "-o", "remount,size=4m", str(tiny_disk)], check=True)
    assert main(args + ["--out", str(out), "--resume"]) == 0
    ref = tmp_path / "ref.parquet"
    assert main(args + ["--out", str(ref)]) == 0
    assert _strip(out).equals(_strip(ref))

