"""Checksummed Parquet: a flipped bit anywhere in a file is an error or changes nothing."""

import numpy as np
import pyarrow.parquet as pq
import pytest

from reuse.store import runfiles as rf
from reuse.errors import RunFileError
from reuse.store.trajectory import read_trajectory
from tests.test_runfiles import _meta, _steps


@pytest.fixture
def run_file(tmp_path):
    steps = _steps(np.random.default_rng(5), n=8)
    for s in steps:
        s.effect[:2] *= 40  # displacements of a few cm, like real ones
    return rf.write_run(steps, tmp_path / "run.parquet", _meta(), 26)


def test_pages_carry_checksums(run_file):
    page = bytearray(run_file.read_bytes())
    # XOR one byte inside the values of m05's data page: read as data before checksums
    m05 = pq.ParquetFile(run_file).metadata.row_group(0).column(rf.motor_columns(26).index("m05") + 2)
    assert m05.path_in_schema == "m05"
    end = m05.data_page_offset + m05.total_compressed_size
    page[end - 3] ^= 0xFF
    run_file.write_bytes(bytes(page))
    with pytest.raises(RunFileError, match=r"run.parquet: a data page fails its checksum"):
        rf.read_run(run_file)


@pytest.mark.slow
def test_every_flipped_bit_is_caught_or_harmless(run_file, tmp_path):
    data = run_file.read_bytes()
    ref = rf.read_run(run_file)
    bad = tmp_path / "flipped.parquet"
    caught = harmless = 0
    for pos in range(0, len(data), 9):  # every 9th byte, each bit position in turn
        flipped = bytearray(data)
        flipped[pos] ^= 1 << (pos % 8)
        bad.write_bytes(bytes(flipped))
        try:
            back = rf.read_run(bad)
        except RunFileError as exc:
            assert "flipped.parquet" in str(exc) and "\n" not in str(exc)
            caught += 1
            continue
        assert back.table.equals(ref.table) and back.meta == ref.meta, f"byte {pos} bit {pos % 8}"
        harmless += 1
    assert caught > harmless > 0  # most flips hit checksummed bytes; some hit unused ones (statistics)


def test_metadata_and_column_names_are_checksummed(run_file):
    table = pq.read_table(run_file)
    md = dict(table.schema.metadata)
    edited = {**md, b"reuse": md[b"reuse"].replace(b'"seed": 7', b'"seed": 3')}
    pq.write_table(table.replace_schema_metadata(edited), run_file)
    with pytest.raises(RunFileError, match="run.parquet: metadata 'reuse' fails its sha256"):
        rf.read_run(run_file)
    names = [("-25" if n == "m25" else n) for n in table.column_names]
    pq.write_table(table.rename_columns(names).replace_schema_metadata(md), run_file)
    with pytest.raises(RunFileError, match="run.parquet: column '-25' is not one the file was written with"):
        rf.read_run(run_file)


def test_trajectory_files_are_checksummed_too(tmp_path):
    from reuse.sim.environment import SimEnvironment
    from reuse.sim.task import load_tasks
    from reuse.store.trajectory import write_trajectory

    env = SimEnvironment(load_tasks()["cube"])
    outcome = env.execute(np.asarray(env.motor_bounds, float).mean(1), record=True)
    path = tmp_path / "traj.parquet"
    write_trajectory(outcome.recording, path, task=env.task)
    read_trajectory(path)
    md = pq.ParquetFile(path).metadata
    col = md.row_group(0).column(1)
    data = bytearray(path.read_bytes())
    data[col.data_page_offset + col.total_compressed_size - 3] ^= 0x10
    path.write_bytes(bytes(data))
    with pytest.raises(RunFileError, match="traj.parquet: a data page fails its checksum"):
        read_trajectory(path)


def test_lineage_reads_only_verified_metadata(run_file):
    from reuse.store.provenance import ProvenanceError, file_metadata

    assert file_metadata(run_file)["seed"] == 7
    table = pq.read_table(run_file)
    md = dict(table.schema.metadata)
    pq.write_table(table.replace_schema_metadata({**md, b"reuse": md[b"reuse"].replace(b'"seed": 7', b'"seed": 3')}),
                   run_file)
    with pytest.raises(ProvenanceError, match="run.parquet: metadata 'reuse' fails its sha256"):
        file_metadata(run_file)
