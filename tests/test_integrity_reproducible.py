"""Byte-identical artifacts: the tiny workflow run twice, with -j1 and with -j2 in fresh copies,
gives the same sha256 for every file under data/ except the logs (Parquet, figures, sidecars)."""

import hashlib

import pytest

from tests.workflow_support import make_workdir, snakemake


def _hashes(workdir) -> dict[str, str]:
    data = workdir / "data"
    return {str(p.relative_to(data)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(data.rglob("*")) if p.is_file() and "logs" not in p.relative_to(data).parts}


@pytest.mark.slow
def test_reruns_are_byte_identical(tmp_path):
    runs = {}
    for jobs in (1, 2):
        wd = make_workdir(tmp_path / f"j{jobs}")
        snakemake(wd, f"-j{jobs}", "all")
        runs[jobs] = _hashes(wd)
    assert any(name.endswith(".parquet") for name in runs[1])
    assert any(name.endswith(".png") for name in runs[1]) and any(name.endswith(".svg") for name in runs[1])
    assert any(name.endswith(".provenance.json") for name in runs[1])
    assert runs[1].keys() == runs[2].keys()
    differ = sorted(name for name in runs[1] if runs[1][name] != runs[2][name])
    assert not differ, f"{len(differ)} of {len(runs[1])} files differ between -j1 and -j2: {differ[:10]}"
