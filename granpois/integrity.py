"""Is an engine state physically possible? An O(N) check before a state is trusted or saved.

`check(system)` reads a System (state.py) and raises `InvalidState` (an EngineError) naming the
first check that fails and up to MAX_NAMED particles (original ids); it changes nothing. Checks, in
order, with every particle projected to the state's time t (its stored row is valid at its own time
TLOC <= t, and it stays in its cell until its next event, event_t >= t):

  finite       positions, velocities, particle times and t are finite
  times        TLOC <= t <= event_t for every particle (no event in the past)
  walls        centres at least d/2 from every wall, within the engine's overlap tolerance
  cells        each particle inside the cell it is listed in (within tolerance), and the cell lists
               linked consistently: every particle exactly once, in the list of its own cell
  overlap      no two particles closer than d (1 - tolerance), over neighbours in adjacent cells

The run calls it on every loaded checkpoint (a failing one is skipped for checkpoint.prev.h5) and
before every checkpoint write (a failing live state stops the run; the good checkpoint stays).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .engine import codes
from .errors import EngineError

MAX_NAMED = 5  # particles (pairs) an error names at most
CELL_SLACK = 1e-9  # relative to the box edge: round-off of a crossing's time and position
CHECKS = ("ok", "finite", "times", "walls", "cells", "cell lists", "overlap")
OK, FINITE, TIMES, WALLS, CELLS, LISTS, OVERLAP = range(7)


class InvalidState(EngineError):
    """A state that fails a check: `check` (a name of CHECKS), `particles` (original ids), `detail`."""

    def __init__(self, check: str, particles: list, detail: str):
        self.check, self.particles, self.detail = check, particles, detail
        super().__init__(f"state check '{check}' failed: {detail}")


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
def _scan(P, event_t, cellc, chead, cnext, cprev, box, ncell, cellw, walls, wrap_cell, wrap_shift, dim, t, g, tol,
          who):
    """The checks in order; returns (first failing check, offenders), offenders' slots in who[:, 0:2]."""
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


def scan(system) -> tuple[int, int, np.ndarray]:
    """(check, offenders, who) for a System; check OK (0) when the state passes."""
    s = system
    who = np.full((MAX_NAMED, 2), -1, dtype=np.int64)
    tol = float(s.params[codes.P_OVERLAP_TOL])
    check, count = _scan(s.P, s.event_t, s.cellc, s.chead, s.cnext, s.cprev, s.box, s.ncell, s.cellw, s.walls,
                         s.wrap_cell, s.wrap_shift, s.dim, s.t, float(s.params[codes.P_G]), tol, who)
    return check, count, who


def check(system) -> None:
    """Raise InvalidState if the state fails a check (see the module docstring); else return."""
    code, count, who = scan(system)
    if code == OK:
        return
    s = system
    named = who[:min(count, MAX_NAMED)]
    pid = lambda slot: int(s.pid[slot])  # noqa: E731 - original particle ids
    more = f" and {count - len(named)} more" if count > len(named) else ""
    axes = "xyz"
    if code == OVERLAP:
        ids = [(pid(i), pid(j)) for i, j in named]
        detail = f"overlapping pairs {', '.join(f'{i}-{j}' for i, j in ids)}{more}"
    elif code == LISTS:
        ids = [pid(i) for i, _ in named]
        detail = f"cell lists broken at particles {', '.join(map(str, ids))}{more}"
    elif code in (WALLS, CELLS):
        ids = [pid(i) for i, _ in named]
        where = "inside a wall" if code == WALLS else "outside their cells"
        detail = f"particles {', '.join(f'{pid(i)} ({axes[a]})' for i, a in named)}{more} {where}"
    else:
        ids = [pid(i) for i, _ in named]
        what = "non-finite position, velocity or time" if code == FINITE else "particle time after t or event before t"
        detail = f"{what}: particles {', '.join(map(str, ids))}{more}"
    raise InvalidState(CHECKS[code], ids, f"{detail} at t = {s.t:.12g}")
