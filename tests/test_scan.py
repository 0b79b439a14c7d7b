"""The ways of scanning an interior cell block (predict.py) give the same answer, bit for bit.

`_scan_interior` collects the block's particles in batches of SCAN_BATCH, each cell's head without
a branch (GATHER, 3D in cache), or with a branch per cell, starting the load of each one's row as
it is found (PREFETCH: 2D, and 3D from predict.BEYOND_CACHE_N particles). A batch of four or more
gets its pair times in one vectorised loop (`_merge_batch`). The brute-force tests run systems too
small for the prefetching scan in 3D, and too sparse to fill a batch, so both modes are checked
here against the plain scan below (each pair time computed and merged as the lists are walked):
same two earliest times and partners, for full blocks and for the layers a crossing scans, on
coarse cells (side 2) whose blocks hold ~100 particles in 3D (most scans fill a batch and start
another, and the layers' ~33 leave a partial one) and ~18 in 2D. The blocks at the box's faces,
batched with each neighbour's periodic image shift, are checked the same way.
"""

import numpy as np
from numba import njit

from granpois.engine import predict
from granpois.engine.predict import _consider, _scan, _scan_interior, state_at
from granpois.testing import random_system


@njit
def _plain_scan(i, t, P, cellc, chead, cnext, ncell, wrap_cell, wrap_shift, g, lo, hi):
    x, y, z, vx, vy, vz = state_at(P, i, t, g)
    best, partner, second, partner2 = np.inf, -1, np.inf, -1
    for oz in range(lo[2], hi[2] + 1):
        cz, sz = wrap_cell[2, cellc[i, 2] + oz], wrap_shift[2, cellc[i, 2] + oz]
        for oy in range(lo[1], hi[1] + 1):
            cy, sy = wrap_cell[1, cellc[i, 1] + oy], wrap_shift[1, cellc[i, 1] + oy]
            for ox in range(lo[0], hi[0] + 1):
                cx, sx = wrap_cell[0, cellc[i, 0] + ox], wrap_shift[0, cellc[i, 0] + ox]
                k = chead[cx + ncell[0] * (cy + ncell[1] * cz)]
                while k >= 0:
                    if k != i:
                        best, partner, second, partner2 = _consider(k, t, x, y, z, vx, vy, vz, sx, sy, sz, P, g,
                                                                    best, partner, second, partner2)
                    k = cnext[k]
    return best, partner, second, partner2


@njit
def _all_scans(i, t, state, g, layer):
    """(plain, the engine's scan) at the box's faces; (plain, GATHER, PREFETCH) inside."""
    P, cellc, chead, cnext = state.particles.P, state.particles.cellc, state.cells.chead, state.cells.cnext
    ncell, wrap_cell, wrap_shift, dim = (state.geometry.ncell, state.geometry.wrap_cell, state.geometry.wrap_shift,
                                         state.geometry.dim)
    x, y, z, vx, vy, vz = state_at(P, i, t, g)
    lo = [0, 0, 0 if dim == 3 else 1]  # offsets -1..1 shifted by one, as in predict._scan
    hi = [2, 2, 2 if dim == 3 else 1]
    if layer >= 0:
        o = 2 if layer & 1 else 0
        lo[layer >> 1], hi[layer >> 1] = o, o
    plain = _plain_scan(i, t, P, cellc, chead, cnext, ncell, wrap_cell, wrap_shift, g, lo, hi)
    n0, n1 = ncell[0], ncell[1]
    if not (0 < cellc[i, 0] < n0 - 1 and 0 < cellc[i, 1] < n1 - 1 and (dim == 2 or 0 < cellc[i, 2] < ncell[2] - 1)):
        at_faces = _scan(i, t, x, y, z, vx, vy, vz, state.particles, state.cells, state.geometry, g, layer)
        return plain, at_faces, at_faces
    corner = cellc[i, 0] - 1 + n0 * (cellc[i, 1] - 1 + n1 * (cellc[i, 2] - 1))
    gathered = _scan_interior(i, t, x, y, z, vx, vy, vz, P, corner, chead, cnext, n0, n1, lo[0], hi[0], lo[1], hi[1],
                              lo[2], hi[2], g, predict.GATHER)
    prefetched = _scan_interior(i, t, x, y, z, vx, vy, vz, P, corner, chead, cnext, n0, n1, lo[0], hi[0], lo[1],
                                hi[1], lo[2], hi[2], g, predict.PREFETCH)
    return plain, gathered, prefetched


def test_batched_scans_equal_the_plain_scan():
    n = 450
    s = random_system("periodic", n, 77, dim=3, W_d=10.0, L_W=1.0, D_W=1.0, cell_size=2.0)
    assert list(s.ncell) == [5, 5, 5]
    assert 27 * 8.0 * n / 1000.0 > 1.5 * predict.SCAN_BATCH  # mean particles per block: most overflow a batch
    _check_all_scans(s, n, 3)


def test_batched_scans_equal_the_plain_scan_2d():
    n = 200
    s = random_system("periodic", n, 78, dim=2, W_d=20.0, L_W=1.0, cell_size=2.0)
    assert list(s.ncell[:2]) == [10, 10]
    _check_all_scans(s, n, 2)


def _check_all_scans(s, n, dim):
    top = s.ncell[0] - 1
    interior = {i for i in range(n) if all(0 < c < top for c in s.cellc[i, :dim])}
    assert 50 < len(interior) < n - 50  # both kinds of block are checked
    found = 0
    for i in range(n):
        for layer in range(-1, 2 * dim):
            plain, one, other = _all_scans(i, s.t, s.state, 0.0, layer)
            assert plain == one == other, (i, layer)
            found += np.isfinite(plain[0]) + np.isfinite(plain[2])
    assert found > 2 * n  # scans find collisions (~4.6 of 14 per particle in 3D): equality means something
