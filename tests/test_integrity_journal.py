"""A corrupt journal line (a bad byte or bad JSON) ends what is resumed, and the log says so."""

import logging

import pyarrow.parquet as pq
import pytest

from reuse.cli import main
from reuse.journal import Journal, journal_path, read_journal

ARGS = ["explore", "--task", "cube", "--seed", "3", "--n", "8", "--k-boot", "8"]


def _journal(path, n=5):
    j = Journal.create(path, {"kind": "explore"}, fsync=False)
    for t in range(n):
        j.write({"step": {"t": t}, "rng": {"state": t}})
    j.close()
    return path.read_bytes().split(b"\n")


@pytest.mark.parametrize("bad,why", [(b'{"step": {"t": 2}, "rng": "\xff"}', "a byte that is not UTF-8"),
                                     (b'{"step": {"t": 2}, "rng"', "not valid JSON"),
                                     (b'[1, 2]', "not a journal record")])
def test_a_corrupt_line_keeps_the_lines_before_it_and_says_so(tmp_path, caplog, bad, why):
    path = tmp_path / "run.parquet.journal"
    lines = _journal(path)
    lines[3] = bad  # the header is line 1: this is the third record
    path.write_bytes(b"\n".join(lines))
    with caplog.at_level(logging.WARNING, logger="reuse.journal"):
        header, records, valid = read_journal(path)
    assert [r["step"]["t"] for r in records] == [0, 1]
    assert valid == len(b"\n".join(lines[:3])) + 1
    assert f"line 4 is corrupt ({why}); keeping the 3 lines before it and dropping 2 after it" in caplog.text


def test_resume_past_an_invalid_utf8_byte(tmp_path, caplog, monkeypatch):
    ref = tmp_path / "ref.parquet"
    assert main(ARGS + ["--out", str(ref)]) == 0
    out = tmp_path / "run.parquet"
    monkeypatch.setattr(Journal, "remove", Journal.close)  # keep the journal as a killed run would
    assert main(ARGS + ["--out", str(out)]) == 0
    monkeypatch.undo()
    out.unlink()
    jpath = journal_path(out)
    lines = jpath.read_bytes().split(b"\n")
    lines[5] = lines[5][:20] + b"\xff" + lines[5][21:]
    jpath.write_bytes(b"\n".join(lines))
    with caplog.at_level(logging.INFO):
        assert main(ARGS + ["--out", str(out), "--resume"]) == 0
    assert "line 6 is corrupt (a byte that is not UTF-8)" in caplog.text
    assert "at t=4" in caplog.text
    strip = lambda p: pq.read_table(p).replace_schema_metadata(None)  # noqa: E731
    assert strip(out).equals(strip(ref))
