"""`reuse provenance` follows the chain the files record themselves (an edited sidecar cannot vouch
for a swapped file) and refuses malformed sidecars in one line."""

import json

import pytest

from reuse.store import runfiles as rf
from reuse.store import sidecar
from reuse.cli import main
from tests.test_provenance import _meta, _steps, tree  # noqa: F401  (the fixture)

SIDE = "data/plots/fig.provenance.json"


def _nodes(node):
    yield node
    for child in node.get("inputs", ()):
        yield from _nodes(child)


def _forge(tmp, path):
    """Edit the sidecar so that it vouches for the file now at `path` (sha256 and recorded sha256)."""
    rec = json.loads((tmp / SIDE).read_text())
    sha = rf.sha256_file(tmp / path)
    for top in rec["inputs"]:
        for node in _nodes(top):
            if node["path"] == path:
                node["sha256"] = sha
                if "recorded_sha256" in node:
                    node["recorded_sha256"] = sha
    (tmp / SIDE).write_text(json.dumps(rec))


@pytest.mark.parametrize("path, consumer", [("data/reuse/run.parquet", "data/evaluate/re.parquet"),
                                            ("data/explore/src.parquet", "data/transfer/bins.parquet")])
def test_swapped_file_with_a_forged_sidecar_is_caught(tree, capsys, path, consumer):
    kind = "reuse" if "reuse" in path else "explore"
    rf.write_run(_steps(5, 42), path, _meta("run", kind, inputs=["data/transfer/bins.parquet"] if kind == "reuse"
                                            else ()), 26)
    _forge(tree, path)
    assert main(["provenance", SIDE]) == 1
    err = capsys.readouterr().err
    assert f"stale: {path}: " in err and f"but {consumer} records" in err, err
    assert "all hashes verified" not in err


def test_sidecar_with_its_inputs_removed_does_not_verify(tree, capsys):
    rec = json.loads((tree / SIDE).read_text())
    rec["inputs"] = []
    (tree / SIDE).write_text(json.dumps(rec))
    assert main(["provenance", SIDE]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "'inputs'" in err and "\n" not in err


def test_inputs_removed_below_the_top_are_a_mismatch(tree, capsys):
    # the evaluation's run dropped from the sidecar: the evaluation file still records it
    rec = json.loads((tree / SIDE).read_text())
    del rec["inputs"][0]["inputs"]
    (tree / SIDE).write_text(json.dumps(rec))
    assert main(["provenance", SIDE]) == 1
    assert "mismatch: data/evaluate/re.parquet: the file records 1 input(s)" in capsys.readouterr().err


def _good():
    return {"schema": "provenance", "schema_version": 1, "sidecar": SIDE,
            "figures": [{"path": "data/plots/fig.png", "sha256": "0" * 64}],
            "inputs": [{"path": "data/evaluate/re.parquet", "sha256": "0" * 64}]}


def _deep_nodes(levels):
    node = {"path": "x.parquet", "sha256": "0" * 64}
    for _ in range(levels):
        node = {"path": "x.parquet", "sha256": "0" * 64, "inputs": [node]}
    return node


MALFORMED = {
    "empty figure entry": (lambda: json.dumps({**_good(), "figures": [{}]}).encode(), "'figures[0].path' is missing"),
    "inputs a string": (lambda: json.dumps({**_good(), "inputs": "abc"}).encode(), "'inputs' is 'abc'"),
    "100 000 levels": (lambda: json.dumps(_good())[:-1].encode() + b', "x": ' + b"[" * 100_000 + b"]" * 100_000 + b"}",
                       "nested too deeply"),
    "deep valid nodes": (lambda: json.dumps({**_good(), "inputs": [_deep_nodes(40)]}).encode(),
                         "is 17 levels of inputs deep, expected at most 16"),
    "non-UTF-8 byte": (lambda: json.dumps(_good()).encode().replace(b"data/plots", b"data/pl\xffts", 1),
                       "is not UTF-8"),
    "numeric sha256": (lambda: json.dumps({**_good(), "inputs": [{"path": "a.parquet", "sha256": 12345}]}).encode(),
                       "'inputs[0].sha256' is 12345, expected 64 hex digits"),
    "NUL in a path": (lambda: json.dumps({**_good(), "figures": [{"path": "a\0b", "sha256": "0" * 64}]}).encode(),
                      "'figures[0].path'"),
    "packages not an object": (lambda: json.dumps({**_good(), "packages": [1]}).encode(), "'packages'"),
    "not an object": (lambda: b"[1, 2]", "'schema'"),
    "huge integer": (lambda: json.dumps(_good())[:-1].encode() + b', "x": ' + b"9" * 5000 + b"}", "not valid JSON"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_sidecar_is_one_line(tmp_path, monkeypatch, capsys, case):
    monkeypatch.chdir(tmp_path)
    make, expected = MALFORMED[case]
    (tmp_path / "bad.provenance.json").write_bytes(make())
    assert main(["provenance", "bad.provenance.json"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: bad.provenance.json: ") and "\n" not in err, err
    assert expected in err, err


def test_oversized_sidecar_is_refused_unread(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sidecar, "MAX_JSON_BYTES", 1000)
    (tmp_path / "big.provenance.json").write_text(json.dumps({**_good(), "pad": "x" * 2000}))
    assert main(["provenance", "big.provenance.json"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "error: big.provenance.json: larger than 1000 bytes, expected a sidecar of at most that"


def test_the_deepest_lineage_a_sidecar_may_hold_is_the_one_it_can_be_built_with(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "ok.provenance.json").write_text(json.dumps({**_good(), "inputs": [_deep_nodes(sidecar.MAX_DEPTH)]}))
    assert main(["provenance", "ok.provenance.json"]) == 1  # read, then its files are missing
    assert "missing: x.parquet" in capsys.readouterr().err
