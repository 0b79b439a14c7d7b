"""The engine's state as five named bundles of arrays: what each kernel reads and writes.

numba passes a namedtuple of arrays as one argument and compiles field access to the array itself,
so `s.particles.P` in a kernel costs what the array argument `P` did. The bundles are built once, by
`state.System` (which owns the arrays); kernels never allocate them.

- `Particles`: one row per particle slot (the engine renumbers slots in cell order, engine.reorder):
  P (N, PCOLS) positions, velocities, local and last-collision times (engine.codes); ev (N, EV_COLS)
  the next event and the two pair candidates; cand_t (N, 2) the candidates' times; ncoll (N,)
  collisions so far; rapid (N,) consecutive collisions within COLLAPSE_DT; image (N, 3) periodic
  image counts; cellc (N, 3) cell coordinates; pid (N,) the particle id in each slot.
- `Cells`: doubly linked cell lists: chead (cells,) first slot of each cell, cnext/cprev (N,).
- `Calendar`: the event queue (engine.calendar): run_key, run_id, event_t (N,) each particle's next
  event time, bucket, chunk, cal (int slots), cal_t (float slots).
- `Geometry`: box (3,), ncell (3,), cellw (3,), walls (3,) bool, wrap_cell and wrap_shift (3, m) the
  periodic neighbour tables (engine.cells.wrap_tables), dim 2 or 3 (the z entries unused in 2D).
- `Ledgers`: params (NPARAMS,) the model's numbers, acc (NACC + stress bins) the accumulators,
  counts (NCOUNTS,) event counters, info (4,) the particles of an error, log (capacity, 4) the
  optional event log.
- `State`: the five together, the single argument of `loop.advance`.
"""

from collections import namedtuple

Particles = namedtuple("Particles", ["P", "ev", "cand_t", "ncoll", "rapid", "image", "cellc", "pid"])
Cells = namedtuple("Cells", ["chead", "cnext", "cprev"])
Calendar = namedtuple("Calendar", ["run_key", "run_id", "event_t", "bucket", "chunk", "cal", "cal_t"])
Geometry = namedtuple("Geometry", ["box", "ncell", "cellw", "walls", "wrap_cell", "wrap_shift", "dim"])
Ledgers = namedtuple("Ledgers", ["params", "acc", "counts", "info", "log"])
State = namedtuple("State", ["particles", "cells", "calendar", "geometry", "ledgers"])

BUNDLES = {"particles": Particles, "cells": Cells, "calendar": Calendar, "geometry": Geometry, "ledgers": Ledgers}
ARRAYS = tuple(name for bundle in BUNDLES.values() for name in bundle._fields if name != "dim")


def build(arrays: dict, dim: int) -> State:
    """The State over the named arrays (a dict with every name of ARRAYS); the arrays are not copied."""
    fields = dict(arrays, dim=dim)
    return State(*(bundle(*(fields[name] for name in bundle._fields)) for bundle in BUNDLES.values()))
