"""Renumbering particles in cell order (engine.reorder) must not change the dynamics at all."""

import math

import numpy as np
import pytest

from granpois.config import from_dict
from granpois.engine import codes
from granpois.engine.loop import advance
from granpois.state import initial_system

CASES = {
    "channel": dict(geometry="channel", nu=0.3, W_d=14.0, L_W=1.5, e_n=0.9, beta_w=0.3),
    "duct": dict(geometry="duct", nu=0.2, W_d=7.0, L_W=1.5, D_W=1.0, e_n=0.8, beta_w=0.5, beta_w_span=-0.3),
    "periodic3d": dict(geometry="periodic", dim=3, nu=0.3, W_d=7.0, L_W=1.0, D_W=1.0, e_n=1.0, g=0.0),
}


def _run(keys, sort_every, events=40000):
    s = initial_system(from_dict(keys))
    s.params[codes.P_SORT_EVERY] = sort_every
    status, n = advance(s.state, math.inf, events, 2**62)
    assert status == codes.ST_MAX_EVENTS and n == events
    return s


@pytest.mark.parametrize("name", CASES)
def test_renumbering_leaves_the_trajectory_bitwise_unchanged(name):
    plain = _run(CASES[name], 0)
    sorted_ = _run(CASES[name], 997)  # renumber often, at an odd cadence
    assert not np.array_equal(sorted_.pid, np.arange(sorted_.n))  # it really did renumber
    t = plain.t
    assert sorted_.t == t
    for a, b in zip(plain.positions_at(t), sorted_.positions_at(t)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(plain.velocities_at(t), sorted_.velocities_at(t))
    np.testing.assert_array_equal(plain.counts[:codes.C_LOG], sorted_.counts[:codes.C_LOG])
    np.testing.assert_array_equal(plain.acc, sorted_.acc)
    # ids stay consistent: per-particle collision counts follow the particle
    np.testing.assert_array_equal(plain.ncoll, sorted_.ncoll[np.argsort(sorted_.pid)])


@pytest.mark.parametrize("name", ["channel", "periodic3d"])
def test_renumbering_stores_each_tile_of_cells_as_one_run_of_slots(name):
    """After a renumbering every tile of TILE^dim cells holds a contiguous run of slots, the tiles
    and the cells inside each in row-major order (in plain row-major cell order a tile's particles
    are spread over one run per row of its cells, and the first assertion fails)."""
    from granpois.engine.reorder import TILE, reorder

    s = initial_system(from_dict(CASES[name]))
    advance(s.state, math.inf, 20000, 2**62)  # mix the lattice's storage order
    reorder(s.state)
    c = s.cellc[:, :s.dim]
    tiles = -(-s.ncell[:s.dim] // TILE)
    tile = np.ravel_multi_index(tuple((c // TILE).T[::-1]), tuple(tiles[::-1]))  # x fastest
    inner = np.ravel_multi_index(tuple((c % TILE).T[::-1]), (TILE,) * s.dim)
    assert np.all(np.diff(tile) >= 0)  # one run per tile, in tile order
    same_tile = np.diff(tile) == 0
    assert np.all(np.diff(inner)[same_tile] >= 0)  # row-major inside a tile
    assert len(np.unique(tile)) >= 4  # several tiles were occupied
