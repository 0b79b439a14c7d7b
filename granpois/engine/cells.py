"""Cell lists: a doubly linked list of particles per cell, so a move between cells is O(1).

Cells tile the box: along a periodic axis [0, L) in `ncell[a]` cells (>= 3, so that the 3^dim
neighbourhood holds no cell twice); along a walled axis [0, W] (centres stay inside [d/2, W - d/2]).
Cell sides are >= d, so a particle can only touch particles in its own or adjacent cells. Shapes:
cellc (N, 3) int64 cell coordinates (z = 0 in 2D); chead (ncells,), cnext/cprev (N,) int64, -1 = none.
"""

import numpy as np

from .jit import kernel


@kernel
def flat_cell(cx, cy, cz, ncell):
    return cx + ncell[0] * (cy + ncell[1] * cz)


@kernel
def cell_insert(i, c, chead, cnext, cprev):
    head = chead[c]
    cnext[i] = head
    cprev[i] = -1
    if head >= 0:
        cprev[head] = i
    chead[c] = i


@kernel
def cell_remove(i, c, chead, cnext, cprev):
    nxt = cnext[i]
    prv = cprev[i]
    if prv >= 0:
        cnext[prv] = nxt
    else:
        chead[c] = nxt
    if nxt >= 0:
        cprev[nxt] = prv


@kernel
def build_cells(p, cells, geo):
    """Assign every particle of bundle p to the cell holding its position (p.cellc) and link the
    lists of bundle cells."""
    P, cellc, chead, cnext, cprev = p.P, p.cellc, cells.chead, cells.cnext, cells.cprev
    ncell, cellw, dim = geo.ncell, geo.cellw, geo.dim
    chead[:] = -1
    for i in range(P.shape[0]):
        for a in range(dim):
            c = int(P[i, a] / cellw[a])
            cellc[i, a] = min(max(c, 0), ncell[a] - 1)
        c = flat_cell(cellc[i, 0], cellc[i, 1], cellc[i, 2], ncell)
        cell_insert(i, c, chead, cnext, cprev)


def cell_grid(box, walls, cell_size, aspect=1.0):
    """Cells per axis and their sides: side >= cell_size (x: >= aspect * cell_size, but >= 3 cells)."""
    ncell = np.ones(3, dtype=np.int64)
    cellw = np.ones(3, dtype=np.float64)
    for a, (edge, walled) in enumerate(zip(box, walls)):
        n = max(1, int(edge / cell_size))
        if a == 0:
            n = max(min(n, 3), int(edge / (cell_size * aspect)))
        if not walled and n < 3:
            raise ValueError(f"axis {a}: periodic edge {edge} holds fewer than 3 cells of side >= 1")
        ncell[a] = n
        cellw[a] = edge / n
    return ncell, cellw


def wrap_tables(box, walls, ncell):
    """Neighbour-cell lookup for the scan: wrap_cell[a, c + 1] is the cell at index c along axis a
    (c = -1 .. ncell[a]), -1 beyond a wall; wrap_shift[a, c + 1] is the image shift of its particles."""
    width = int(max(ncell)) + 2
    wrap_cell = np.full((3, width), -1, dtype=np.int64)
    wrap_shift = np.zeros((3, width), dtype=np.float64)
    for a in range(3):
        n = int(ncell[a])
        for c in range(-1, n + 1):
            if 0 <= c < n:
                wrap_cell[a, c + 1] = c
            elif not walls[a] and n > 1:
                wrap_cell[a, c + 1] = c % n
                wrap_shift[a, c + 1] = -box[a] if c < 0 else box[a]
    return wrap_cell, wrap_shift
