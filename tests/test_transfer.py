"""TRANSFER: bins hold exactly the source commands, cell by cell, over (dx, dy, saliency)."""

import numpy as np

from reuse.exploration.grid import SensoryGrid
from reuse.exploration.transfer import transfer_bins

S = np.array([[-150.0, 150.0], [-150.0, 150.0], [0.0, 1.0]])


def _trajectory(rng, n=300):
    X = rng.uniform(-400, 400, size=(n, 26))
    salient = rng.random(n) < 0.4
    Y = np.zeros((n, 3))
    Y[salient, :2] = rng.uniform(-160, 160, size=(salient.sum(), 2))  # a few past the edges of S
    Y[salient, 2] = 1.0
    Y[np.flatnonzero(salient)[:5], :2] = 0.0  # touched but did not move: (dx, dy) of no contact
    return X, Y


def test_bins_hold_exactly_the_source_commands_cell_by_cell(rng):
    X, Y = _trajectory(rng)
    bins = transfer_bins(X, Y, S, (20, 20, 2))
    grid = SensoryGrid(S, (20, 20, 2))
    cells = grid.index(Y)
    # every source row lands in exactly one bin, with its own command, bit for bit
    assert sorted(bins.source_row.tolist()) == list(range(len(X)))
    np.testing.assert_array_equal(bins.commands, X[bins.source_row])
    np.testing.assert_array_equal(bins.cells, cells[bins.source_row])
    # a bin is exactly the set of rows whose effect fell in its cell; empty cells are dropped
    expected = {}
    for r, c in enumerate(map(tuple, cells)):
        expected.setdefault(c, []).append(r)
    got = {}
    for b in range(bins.n_bins):
        sel = bins.bin_id == b
        assert len({tuple(c) for c in bins.cells[sel]}) == 1
        got[tuple(bins.cells[sel][0])] = bins.source_row[sel].tolist()
    assert got == expected
    assert bins.n_bins == len(expected)
    # rows sorted by bin, then by source row
    assert np.all(np.diff(bins.bin_id) >= 0)
    for b in range(bins.n_bins):
        assert np.all(np.diff(bins.source_row[bins.bin_id == b]) > 0)


def test_contact_and_no_contact_land_in_different_bins():
    X = np.arange(4 * 26, dtype=float).reshape(4, 26)
    Y = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [149.9, -150.0, 1.0]])
    bins = transfer_bins(X, Y, S, (20, 20, 2))
    assert bins.n_bins == 3
    by_row = dict(zip(bins.source_row.tolist(), bins.bin_id.tolist()))
    assert by_row[0] == by_row[2] != by_row[1]
    assert bins.cells[bins.source_row == 3].tolist() == [[19, 0, 1]]  # edges clip to the last cell


def test_grid_resolution_is_configurable(rng):
    X, Y = _trajectory(rng)
    coarse = transfer_bins(X, Y, S, (2, 2, 2))
    assert coarse.n_bins <= 8
    assert transfer_bins(X, Y, S, (40, 40, 2)).n_bins > transfer_bins(X, Y, S, (20, 20, 2)).n_bins


def test_empty_source():
    bins = transfer_bins(np.empty((0, 26)), np.empty((0, 3)), S)
    assert bins.n_bins == 0 and bins.commands.shape == (0, 26)
