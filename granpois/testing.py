"""Factories for tiny systems: scripted particles, random non-overlapping placements, short runs.

Used by the test suite (and handy in a notebook). Everything here is plain Python around the
engine; nothing is compiled. Shapes: positions and velocities are (N, dim) float64 arrays in units
of d and sqrt(d/g); the box is (L, W) in 2D and (L, W, D) in 3D, walls as in `Config.walls`.

The defaults of `tiny_config` switch every effect off (e_n = e_w = 1, smooth walls beta_w = -1,
g = 0, t_c = 0), so that a scripted test turns on exactly the physics it is about.
"""

from __future__ import annotations

import math

import numpy as np

from . import config as _config
from .engine import codes
from .errors import EngineError
from .state import System, from_particles

# Small boxes per geometry (config keys W_d, L_W, D_W): 2D channel W = 8, L = 12; 3D plates and
# duct W = 6, L = 9, D = 6; periodic 2D 12 x 12, periodic 3D 7 x 7 x 7.
TINY_SIZES = {
    ("channel", 2): dict(W_d=8.0, L_W=1.5),
    ("plates", 3): dict(W_d=6.0, L_W=1.5, D_W=1.0),
    ("duct", 3): dict(W_d=6.0, L_W=1.5, D_W=1.0),
    ("periodic", 2): dict(W_d=12.0, L_W=1.0),
    ("periodic", 3): dict(W_d=7.0, L_W=1.0, D_W=1.0),
}

# Physics off unless asked for; nu only sets N for `initial_system` (scripted systems ignore it).
TINY_DEFAULTS = dict(e_n=1.0, e_w=1.0, beta_w=-1.0, g=0.0, t_c=0.0, nu=0.05, T0=1.0, t_end=10.0, seed=1)

GEOMETRY_DIMS = (("channel", 2), ("periodic", 2), ("plates", 3), ("duct", 3), ("periodic", 3))


def natural_dim(geometry: str, dim: int | None = None) -> int:
    """The dimension of a geometry: 2 for channel, 3 for plates/duct, `dim` (default 2) for periodic."""
    if geometry == "periodic":
        return dim or 2
    natural = _config.NATURAL_DIM[geometry]
    if dim not in (None, 0, natural):
        raise ValueError(f"geometry {geometry} is {natural}D, not {dim}D")
    return natural


def tiny_config(geometry: str, **overrides) -> _config.Config:
    """A validated Config for a small box of `geometry` (see TINY_SIZES), physics off by default.

    `overrides` are config keys (e.g. e_n=0.5, g=1.0, W_d=4.0, dim=3 for periodic); they win over
    the tiny defaults.
    """
    dim = natural_dim(geometry, overrides.get("dim"))
    raw = {"geometry": geometry, **TINY_DEFAULTS, **TINY_SIZES[(geometry, dim)], **overrides}
    if geometry == "periodic":
        raw["dim"] = dim
    else:
        raw.pop("dim", None)
    return _config.from_dict(raw, source="tiny_config")


def scripted_system(geometry: str, positions, velocities, *, t0: float = 0.0, log_capacity: int = 1000,
                    cell_size: float | None = None, **cfg) -> System:
    """A System from given particles: positions (N, dim) inside the box, velocities (N, dim).

    The dimension comes from the arrays (so periodic 3D needs no dim key); `cfg` are config keys
    passed to `tiny_config` (box sizes, e_n, e_w, beta_w, beta_w_span, g, t_c, ...).
    """
    positions = np.array(positions, dtype=np.float64, ndmin=2)
    velocities = np.array(velocities, dtype=np.float64, ndmin=2)
    if positions.shape != velocities.shape:
        raise ValueError(f"positions {positions.shape} and velocities {velocities.shape} differ")
    dim = positions.shape[1]
    if geometry == "periodic":
        cfg["dim"] = dim
    config = tiny_config(geometry, **cfg)
    if config.dim != dim:
        raise ValueError(f"geometry {geometry} is {config.dim}D, particles are {dim}D")
    return from_particles(config, positions, velocities, t0=t0, log_capacity=log_capacity, cell_size=cell_size)


def random_positions(box, walls, n: int, rng: np.random.Generator, gap: float = 1e-3,
                     max_tries: int = 100000) -> np.ndarray:
    """(n, dim) random non-overlapping centres: every pair (minimum image) at least 1 + gap apart,
    every centre at least 1/2 + gap from a wall. Random sequential addition; raises if it jams."""
    box = np.asarray(box, dtype=np.float64)
    walls = np.asarray(walls, dtype=bool)
    dim = len(box)
    lo = np.where(walls, 0.5 + gap, 0.0)
    hi = np.where(walls, box - 0.5 - gap, box)
    placed = np.empty((n, dim))
    k = 0
    tries = 0
    while k < n:
        tries += 1
        if tries > max_tries:
            raise RuntimeError(f"random_positions: placed only {k} of {n} particles in box {tuple(box)}")
        r = lo + (hi - lo) * rng.random(dim)
        if k:
            d = placed[:k] - r
            d[:, ~walls] -= box[~walls] * np.round(d[:, ~walls] / box[~walls])
            if np.min(np.einsum("ij,ij->i", d, d)) < (1.0 + gap) ** 2:
                continue
        placed[k] = r
        k += 1
    return placed


def random_velocities(n: int, dim: int, rng: np.random.Generator, T0: float = 1.0) -> np.ndarray:
    """(n, dim) Gaussian velocities with zero total momentum, scaled to temperature T0 exactly."""
    v = rng.normal(size=(n, dim))
    if n > 1:
        v -= v.mean(axis=0)
    return v * math.sqrt(T0 * n * dim / float(np.sum(v * v)))


def random_system(geometry: str, n: int, seed: int, *, dim: int | None = None, T0: float = 1.0,
                  log_capacity: int = 0, gap: float = 1e-3, cell_size: float | None = None, **cfg) -> System:
    """n particles at random non-overlapping places in the tiny box of `geometry` (or the box set by
    the W_d/L_W/D_W keys in `cfg`), Gaussian velocities at T0 with zero mean momentum.

    Unlike the lattice start, no two particles are aligned, so no two events are simultaneous:
    this is the start for comparisons with brute force.
    """
    dim = natural_dim(geometry, dim)
    config = tiny_config(geometry, **({"dim": dim} if geometry == "periodic" else {}), **cfg)
    rng = np.random.default_rng(seed)
    positions = random_positions(config.box, config.walls, n, rng, gap=gap)
    velocities = random_velocities(n, dim, rng, T0)
    return from_particles(config, positions, velocities, log_capacity=log_capacity, cell_size=cell_size)


# Largest int64: "no limit" for max_events / max_pairs.
NO_LIMIT = np.iinfo(np.int64).max


def advance(system: System, t_stop: float = math.inf, max_events: int = NO_LIMIT,
            max_pairs: int = NO_LIMIT) -> tuple[int, int]:
    """One call of the event loop on `system`: (status, events processed). No status checking."""
    from .engine.loop import advance as _advance

    status, n_events = _advance(system.state, float(t_stop), int(max_events), int(max_pairs))
    return int(status), int(n_events)


def run_until(system: System, t: float, max_events: int = 10**8) -> int:
    """Advance `system` to time t (events at times <= t are processed); return the events processed.

    Raises EngineError with the status name if the loop stops on an error or hits max_events.
    """
    status, n_events = advance(system, t, max_events)
    if status != codes.ST_REACHED:
        name = codes.STATUS_NAMES.get(status, str(status))
        raise EngineError(f"run_until({t}): stopped at t = {system.t} with status {status} ({name}), "
                          f"info = {system.info.tolist()}")
    return n_events


def run_collisions(system: System, n_collisions: int, max_events: int = 10**8) -> int:
    """Advance `system` until it has processed n_collisions more pair collisions; return events processed.

    Raises EngineError on an error status.
    """
    target = int(system.counts[codes.C_PAIR]) + int(n_collisions)
    status, n_events = advance(system, math.inf, max_events, target)
    if status != codes.ST_COLLISION_LIMIT:
        name = codes.STATUS_NAMES.get(status, str(status))
        raise EngineError(f"run_collisions: stopped at t = {system.t} with status {status} ({name}), "
                          f"info = {system.info.tolist()}")
    return n_events


def event_log(system: System) -> np.ndarray:
    """The used rows of the event log: (n, 4) float64 rows (t, kind, i, j)."""
    return system.log[: int(system.counts[codes.C_LOG])]
