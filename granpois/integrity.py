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

from .engine import codes
from .errors import EngineError
from .integrity_scan import CELLS, FINITE, LISTS, OK, OVERLAP, WALLS, scan_state

MAX_NAMED = 5  # particles (pairs) an error names at most
CHECKS = ("ok", "finite", "times", "walls", "cells", "cell lists", "overlap")


class InvalidState(EngineError):
    """A state that fails a check: `check` (a name of CHECKS), `particles` (original ids), `detail`."""

    def __init__(self, check: str, particles: list, detail: str):
        self.check, self.particles, self.detail = check, particles, detail
        super().__init__(f"state check '{check}' failed: {detail}")


def scan(system) -> tuple[int, int, np.ndarray]:
    """(check, offenders, who) for a System; check OK (0) when the state passes."""
    s = system
    who = np.full((MAX_NAMED, 2), -1, dtype=np.int64)
    tol = float(s.params[codes.P_OVERLAP_TOL])
    check, count = scan_state(s.P, s.event_t, s.cellc, s.chead, s.cnext, s.cprev, s.box, s.ncell, s.cellw, s.walls,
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
