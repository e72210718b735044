"""Byte-identical artifacts: the tiny workflow run twice, with -j1 (one job at a time) and with
-j2 (two side by side, in another order), in fresh working directories, gives the same sha256
for every file under data/ except the logs (Parquet, figures, sidecars)."""

import pytest

from tests.workflow_support import file_hashes, make_workdir, snakemake


@pytest.mark.slow
def test_reruns_are_byte_identical(tmp_path, tiny_run):
    wd = make_workdir(tmp_path / "j1")
    snakemake(wd, "-j1", "all")
    runs = {1: file_hashes(wd), 2: tiny_run.hashes}  # the session's tiny run is the -j2 one
    assert any(name.endswith(".parquet") for name in runs[1])
    assert any(name.endswith(".png") for name in runs[1]) and any(name.endswith(".svg") for name in runs[1])
    assert any(name.endswith(".provenance.json") for name in runs[1])
    assert runs[1].keys() == runs[2].keys()
    differ = sorted(name for name in runs[1] if runs[1][name] != runs[2][name])
    assert not differ, f"{len(differ)} of {len(runs[1])} files differ between -j1 and -j2: {differ[:10]}"
