"""The ways of scanning an interior cell block (predict.py) give the same answer, bit for bit.

`_scan_interior` walks the cell lists and computes each pair time as it goes (DIRECT, 2D in cache);
or it first collects the block's particles in batches of SCAN_BATCH, each cell's head without a
branch, and then computes (GATHER, 3D in cache), or collects them with a branch per cell, starting
the load of each one's row as it is found (PREFETCH, from predict.BEYOND_CACHE_N particles); a
collected batch is merged one by one or, wide (3D), its pair times computed in one vectorised loop
(`_merge_batch`) before the merge. The
brute-force tests run systems too small for the prefetching scan, and 3D ones too sparse to fill a
batch, so the modes are checked here against each other: same two earliest times and partners, for
full blocks and for the layers a crossing scans, on coarse cells (side 2) whose blocks hold ~100
particles, so most scans fill a batch and start another.
"""

import numpy as np
from numba import njit

from granpois.engine import predict
from granpois.engine.predict import _scan_interior, state_at
from granpois.testing import random_system


@njit
def _all_scans(i, t, P, cellc, chead, cnext, ncell, g, layer):
    x, y, z, vx, vy, vz = state_at(P, i, t, g)
    n0, n1 = ncell[0], ncell[1]
    corner = cellc[i, 0] - 1 + n0 * (cellc[i, 1] - 1 + n1 * (cellc[i, 2] - 1))
    lo = [0, 0, 0]
    hi = [2, 2, 2]
    if layer >= 0:
        o = 2 if layer & 1 else 0
        lo[layer >> 1], hi[layer >> 1] = o, o
    direct = _scan_interior(i, t, x, y, z, vx, vy, vz, P, corner, chead, cnext, n0, n1, lo[0], hi[0], lo[1], hi[1],
                            lo[2], hi[2], g, predict.DIRECT, False)
    gathered = (_scan_interior(i, t, x, y, z, vx, vy, vz, P, corner, chead, cnext, n0, n1, lo[0], hi[0], lo[1], hi[1],
                               lo[2], hi[2], g, predict.GATHER, False),
                _scan_interior(i, t, x, y, z, vx, vy, vz, P, corner, chead, cnext, n0, n1, lo[0], hi[0], lo[1], hi[1],
                               lo[2], hi[2], g, predict.GATHER, True))
    prefetched = (_scan_interior(i, t, x, y, z, vx, vy, vz, P, corner, chead, cnext, n0, n1, lo[0], hi[0], lo[1],
                                 hi[1], lo[2], hi[2], g, predict.PREFETCH, False),
                  _scan_interior(i, t, x, y, z, vx, vy, vz, P, corner, chead, cnext, n0, n1, lo[0], hi[0], lo[1],
                                 hi[1], lo[2], hi[2], g, predict.PREFETCH, True))
    return direct, gathered, prefetched


def test_gathered_scans_equal_the_direct_scan_across_batches():
    n = 450
    s = random_system("periodic", n, 77, dim=3, W_d=10.0, L_W=1.0, D_W=1.0, cell_size=2.0)
    assert list(s.ncell) == [5, 5, 5]
    assert 27 * 8.0 * n / 1000.0 > 1.5 * predict.SCAN_BATCH  # mean particles per block: most overflow a batch
    interior = [i for i in range(n) if all(0 < c < 4 for c in s.cellc[i])]
    assert len(interior) > 50
    found = 0
    for i in interior:
        for layer in [-1, 0, 1, 2, 3, 4, 5]:
            direct, gathered, prefetched = _all_scans(i, s.t, s.P, s.cellc, s.chead, s.cnext, s.ncell, 0.0, layer)
            assert gathered == prefetched == (direct, direct), (i, layer)
            found += np.isfinite(direct[0]) + np.isfinite(direct[2])
    assert found > 2 * len(interior)  # scans find collisions (~4.6 of 14 per particle): equality means something
