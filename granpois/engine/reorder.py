"""Memory locality: renumber particles in cell order so that neighbours sit close in memory.

Particles drift away from the order they were stored in, and beyond the L2 cache each scattered
neighbour costs a dependent memory load. Every so many events the loop renumbers all particles by
cell (a stable counting sort) and rewrites every index that points at a particle. `pid` maps slots
to the original particle ids, so frames and messages keep the ids of the initial state.

The cells are taken in tiles of TILE^dim (row-major inside a tile, the tiles row-major), not in
plain row-major order: a scan's 3^dim block then lies in 1 to 2^dim tiles (3.4 on average in 3D),
whose particles are each a short run of slots, where in row-major order its particles sit in 9
runs, one per row of 3 cells (in 3D ~1 particle each), so every small per-particle array (links,
counters, times, event rows) costs a cache line per row. Measurements: docs/engine.md.
"""

import numpy as np
from numba import njit

from .cells import cell_insert, flat_cell
from .codes import EV_C2PARTNER, EV_CPARTNER, EV_KIND, EV_PARTNER, PAIR


TILE = 4  # cells per tile side: a tile of 4^3 cells holds ~18 spheres in the 3D box at nu = 0.15


@njit(cache=True)
def tile_order(cx, cy, cz, ncell):
    """Rank of cell (cx, cy, cz) in the renumbering order: tile by tile, row-major inside each."""
    tiles0 = (ncell[0] + TILE - 1) // TILE
    tiles1 = (ncell[1] + TILE - 1) // TILE
    tile = cx // TILE + tiles0 * (cy // TILE + tiles1 * (cz // TILE))
    if ncell[2] == 1:  # 2D
        return tile * TILE * TILE + cx % TILE + TILE * (cy % TILE)
    return tile * TILE ** 3 + cx % TILE + TILE * (cy % TILE + TILE * (cz % TILE))


@njit(cache=True)
def cell_order(cellc, ncell):
    """perm[new] = old: particles sorted by their cells' tile order, stable (counting sort)."""
    n = cellc.shape[0]
    ranks = tile_order(ncell[0] - 1, ncell[1] - 1, ncell[2] - 1, ncell) + 1  # the last cell ranks last
    start = np.zeros(ranks + 1, dtype=np.int64)
    key = np.empty(n, dtype=np.int64)
    for i in range(n):
        key[i] = tile_order(cellc[i, 0], cellc[i, 1], cellc[i, 2], ncell)
        start[key[i] + 1] += 1
    for c in range(ranks):
        start[c + 1] += start[c]
    perm = np.empty(n, dtype=np.int64)
    for i in range(n):
        perm[start[key[i]]] = i
        start[key[i]] += 1
    return perm


@njit(cache=True)
def _permute_rows(a, perm):
    b = a.copy()
    for new in range(perm.shape[0]):
        a[new] = b[perm[new]]


@njit(cache=True)
def reorder(s):
    """Renumber every per-particle array of State s in cell order (its particles, the calendar's
    event_t, the cell lists); the dynamics are unchanged. The caller rebuilds the calendar, which
    holds slots."""
    p, cells, ncell = s.particles, s.cells, s.geometry.ncell
    P, ev, cand_t, ncoll, rapid, image, cellc, pid = p.P, p.ev, p.cand_t, p.ncoll, p.rapid, p.image, p.cellc, p.pid
    chead, cnext, cprev, event_t = cells.chead, cells.cnext, cells.cprev, s.calendar.event_t
    perm = cell_order(cellc, ncell)
    n = perm.shape[0]
    inv = np.empty(n, dtype=np.int64)
    for new in range(n):
        inv[perm[new]] = new
    _permute_rows(P, perm)
    _permute_rows(ev, perm)
    _permute_rows(cand_t, perm)
    _permute_rows(ncoll, perm)
    _permute_rows(rapid, perm)
    _permute_rows(image, perm)
    _permute_rows(cellc, perm)
    _permute_rows(event_t, perm)
    _permute_rows(pid, perm)
    for i in range(n):
        if ev[i, EV_KIND] == PAIR:
            ev[i, EV_PARTNER] = inv[ev[i, EV_PARTNER]]
        for col in (EV_CPARTNER, EV_C2PARTNER):
            if ev[i, col] >= 0:
                ev[i, col] = inv[ev[i, col]]
    # Rebuild the cell lists in ascending slot order (insert at the head, so go backwards).
    chead[:] = -1
    for i in range(n - 1, -1, -1):
        cell_insert(i, flat_cell(cellc[i, 0], cellc[i, 1], cellc[i, 2], ncell), chead, cnext, cprev)
