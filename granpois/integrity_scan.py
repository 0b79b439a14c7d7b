"""The kernels of integrity.py (numba, cached with the engine's kernels: they read engine.codes'
columns, so they live in the engine's source-hashed cache directory; see granpois/engine/__init__.py).

`scan_state` returns (first failing check, offenders) and writes the offenders' slots to who[:, 0:2].
"""

import numba
import numpy as np
from numba import njit

from . import engine
from .engine import codes

CELL_SLACK = 1e-9  # relative to the box edge: round-off of a crossing's time and position
OK, FINITE, TIMES, WALLS, CELLS, LISTS, OVERLAP = range(7)

_previous = numba.config.CACHE_DIR
numba.config.CACHE_DIR = engine.CACHE_DIR  # decorated below while the cache points there


@njit(cache=True)
def _project(P, dim, t, g):
    """(N, 3) positions at t (zeros beyond dim)."""
    n = P.shape[0]
    r = np.zeros((n, 3))
    for i in range(n):
        dt = t - P[i, codes.TLOC]
        for a in range(dim):
            r[i, a] = P[i, a] + P[i, codes.VX + a] * dt
        r[i, 0] += 0.5 * g * dt * dt
    return r


@njit(cache=True)
def _note(who, count, i, j):
    if count < who.shape[0]:
        who[count, 0], who[count, 1] = i, j
    return count + 1


@njit(cache=True)
def scan_state(P, event_t, cellc, chead, cnext, cprev, box, ncell, cellw, walls, wrap_cell, wrap_shift, dim, t, g, tol,
          who):
    """The checks of integrity.py in order; returns (first failing check, offenders)."""
    n = P.shape[0]
    count = 0
    for i in range(n):
        bad = not (np.isfinite(P[i, codes.TLOC]) and np.isfinite(t))
        for a in range(dim):
            bad = bad or not (np.isfinite(P[i, a]) and np.isfinite(P[i, codes.VX + a]))
        if bad:
            count = _note(who, count, i, -1)
    if count:
        return FINITE, count
    for i in range(n):
        if not (P[i, codes.TLOC] <= t <= event_t[i]):
            count = _note(who, count, i, -1)
    if count:
        return TIMES, count
    r = _project(P, dim, t, g)
    for i in range(n):
        for a in range(dim):
            if walls[a] and not (0.5 - tol <= r[i, a] <= box[a] - 0.5 + tol):
                count = _note(who, count, i, a)
    if count:
        return WALLS, count
    for i in range(n):
        for a in range(dim):
            slack = CELL_SLACK * box[a] + tol
            c = cellc[i, a]
            if not (0 <= c < ncell[a] and c * cellw[a] - slack <= r[i, a] <= (c + 1) * cellw[a] + slack):
                count = _note(who, count, i, a)
    if count:
        return CELLS, count
    seen = np.zeros(n, dtype=np.int64)
    for c in range(chead.shape[0]):
        prev = -1
        i = chead[c]
        steps = 0
        while i >= 0 and steps <= n:
            steps += 1
            if i >= n or seen[i] or cprev[i] != prev or \
                    cellc[i, 0] + ncell[0] * (cellc[i, 1] + ncell[1] * cellc[i, 2]) != c:
                return LISTS, _note(who, count, min(i, n - 1), c)
            seen[i] = 1
            prev = i
            i = cnext[i]
    for i in range(n):
        if not seen[i]:
            count = _note(who, count, i, -1)
    if count:
        return LISTS, count
    close = (1.0 - tol) * (1.0 - tol)
    nz = 3 if dim == 3 else 1
    for i in range(n):
        for oz in range(nz):
            cz = cellc[i, 2] - 1 + oz if dim == 3 else 0
            kz = wrap_cell[2, cz + 1]
            if kz < 0:
                continue
            for oy in range(3):
                cy = cellc[i, 1] - 1 + oy
                ky = wrap_cell[1, cy + 1]
                if ky < 0:
                    continue
                for ox in range(3):
                    cx = cellc[i, 0] - 1 + ox
                    kx = wrap_cell[0, cx + 1]
                    if kx < 0:
                        continue
                    j = chead[kx + ncell[0] * (ky + ncell[1] * kz)]
                    while j >= 0:
                        if j > i:
                            d0 = r[i, 0] - r[j, 0] - wrap_shift[0, cx + 1]
                            d1 = r[i, 1] - r[j, 1] - wrap_shift[1, cy + 1]
                            d2 = r[i, 2] - r[j, 2] - wrap_shift[2, cz + 1] if dim == 3 else 0.0
                            if d0 * d0 + d1 * d1 + d2 * d2 < close:
                                count = _note(who, count, i, j)
                        j = cnext[j]
    if count:
        return OVERLAP, count
    return OK, 0


numba.config.CACHE_DIR = _previous
