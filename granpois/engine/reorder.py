"""Memory locality: renumber particles in cell order so that neighbours sit close in memory.

Particles drift away from the order they were stored in, and beyond the L2 cache each scattered
neighbour costs a dependent memory load. Every so many events the loop renumbers all particles by
cell (a stable counting sort) and rewrites every index that points at a particle. `pid` maps slots
to the original particle ids, so frames and messages keep the ids of the initial state.
"""

import numpy as np
from numba import njit

from .cells import cell_insert, flat_cell
from .codes import EV_C2PARTNER, EV_CPARTNER, EV_KIND, EV_PARTNER, PAIR


@njit(cache=True)
def cell_order(cellc, ncell):
    """perm[new] = old: particles sorted by flat cell index, stable (counting sort)."""
    n = cellc.shape[0]
    ncells = ncell[0] * ncell[1] * ncell[2]
    start = np.zeros(ncells + 1, dtype=np.int64)
    flat = np.empty(n, dtype=np.int64)
    for i in range(n):
        flat[i] = flat_cell(cellc[i, 0], cellc[i, 1], cellc[i, 2], ncell)
        start[flat[i] + 1] += 1
    for c in range(ncells):
        start[c + 1] += start[c]
    perm = np.empty(n, dtype=np.int64)
    for i in range(n):
        perm[start[flat[i]]] = i
        start[flat[i]] += 1
    return perm


@njit(cache=True)
def _permute_rows(a, perm):
    b = a.copy()
    for new in range(perm.shape[0]):
        a[new] = b[perm[new]]


@njit(cache=True)
def reorder(P, ev, cand_t, ncoll, rapid, image, cellc, chead, cnext, cprev, event_t, pid, ncell):
    """Renumber every particle array in cell order; the dynamics are unchanged (the caller rebuilds
    the calendar, which holds particle ids)."""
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
