"""A flipped bit in a hardware journal file is refused in one line, never replayed as a value.

Each .npz member carries the zip's CRC-32; the journal reads every member of a file when the
folder is opened and when an interaction is answered from it."""

import numpy as np
import pytest

from reuse.cli import main
from reuse.errors import RunFileError
from reuse.hardware.journal import PREFIX, InteractionJournal
from reuse.sim.task import resolve_task

EFFECT = np.array([12.5, -3.25, 1.0])


def _journal_with_one_record(folder, task):
    journal = InteractionJournal(folder, task)
    command = np.linspace(-0.5, 0.5, 26)
    journal.write(command, "ok", {"effect": EFFECT, "marker_mm": np.zeros((4, 3))}, truncated=False)
    [path] = folder.glob(f"{PREFIX}*.npz")
    return journal, command, path


def _flip_a_bit_of_the_effect(path):
    data = bytearray(path.read_bytes())
    at = data.find(EFFECT.tobytes())
    assert at > 0
    data[at + 8] ^= 0x01  # the lowest bit of -3.25
    path.write_bytes(bytes(data))


def test_a_flipped_bit_is_refused_when_the_folder_is_opened(tmp_path):
    task = resolve_task("cube45").to_dict()
    _, _, path = _journal_with_one_record(tmp_path, task)
    _flip_a_bit_of_the_effect(path)
    with pytest.raises(RunFileError, match=rf"{PREFIX}000000.npz: hardware journal file is corrupt \(Bad CRC-32 "
                                           r"for file 'effect.npy'\); move it out of the folder"):
        InteractionJournal(tmp_path, task)


def test_a_flipped_bit_after_opening_is_refused_by_the_lookup(tmp_path):
    task = resolve_task("cube45").to_dict()
    journal, command, path = _journal_with_one_record(tmp_path, task)
    np.testing.assert_array_equal(journal.lookup(command)["effect"], EFFECT)
    _flip_a_bit_of_the_effect(path)
    with pytest.raises(RunFileError, match=r"hardware journal file is corrupt \(Bad CRC-32 for file 'effect.npy'\)"):
        journal.lookup(command)


def test_a_corrupt_hardware_journal_stops_the_cli_in_one_line(tmp_path, capsys):
    out = tmp_path / "run.parquet"
    folder = tmp_path / "run.parquet.hardware"  # where the explore CLI journals
    _, _, path = _journal_with_one_record(folder, resolve_task("cube45").to_dict())
    _flip_a_bit_of_the_effect(path)
    code = main(["explore", "--task", "cube45", "--seed", "4", "--n", "2", "--k-boot", "2", "--backend", "hardware",
                 "--port", str(tmp_path / "no-such-port"), "--out", str(out), "--resume"])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {path}: hardware journal file is corrupt (Bad CRC-32 for file 'effect.npy'); move it "
                   f"out of the folder to play that interaction again"]
