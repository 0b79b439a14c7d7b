"""The live engine state: the arrays the kernels read and write, who owns them, how they are first built.

`System` owns every array of the engine (no jitclass) and hands them to the kernels as the bundles
of engine.bundles (`System.state`), so a checkpoint of these arrays resumes bit for bit. Shapes are
listed in engine.bundles; the geometry arrays have 3 entries (the z entry unused in 2D).
"""

from __future__ import annotations

import dataclasses
import math
import mmap

import numpy as np

from .config import Config
from .engine import codes
from .engine.bundles import ARRAYS, State, build
from .errors import ConfigError

# Numerical guards (docs/engine.md): collisions deeper than OVERLAP_TOL are an error; a particle with
# more than COLLAPSE_COUNT consecutive collisions each within COLLAPSE_DT of the previous is in
# inelastic collapse (simulated time has stalled around it).
OVERLAP_TOL = 1e-8
COLLAPSE_DT = 1e-12
COLLAPSE_COUNT = 10000
LATTICE_GAP = 1e-6  # smallest lattice spacing is 1 + this (no contact at t = 0)
SORT_MIN_N = 4096  # below this the particle table fits in L2 and renumbering buys nothing
SORT_EVENTS_PER_PARTICLE = 20
FRAME_CHECK_MIN_EVENTS = 1000  # a check of the co-moving frame costs O(N): at most one per N events

HUGE_PAGE = 1 << 21  # bytes in an x86-64 transparent huge page
LINE = 64  # bytes in a cache line


def pack(arrays: dict[str, np.ndarray]) -> None:
    """Replace every array of the dict by a copy, side by side in one block, each on a cache line.

    Each 64-byte particle row then lies on one cache line, and the block is in transparent huge
    pages where Linux offers them (an event's loads are scattered over more memory than the TLB maps
    in 4 kB pages); measurements: docs/engine.md.

    Each array is replaced as soon as it is copied (the block's pages are only touched then), so when
    the dict holds the only references the peak memory is one copy plus the largest array.
    """
    offsets, total = [], 0
    for a in arrays.values():
        offsets.append(total)
        total += -(-a.nbytes // LINE) * LINE
    block = _block(total)
    for name, start in zip(list(arrays), offsets):
        a = arrays[name]
        view = block[start:start + a.nbytes].view(a.dtype).reshape(a.shape)
        view[...] = a
        arrays[name] = view


def packed_together(arrays) -> bool:
    """True if the arrays are views of one block (as `pack` leaves them), each on a cache line."""
    arrays = list(arrays)
    base = arrays[0].base
    return base is not None and all(a.base is base and a.ctypes.data % LINE == 0 for a in arrays)


def _block(nbytes: int) -> np.ndarray:
    """nbytes of zeroed memory on a cache line (in huge pages from 2 MB on, where offered)."""
    if nbytes >= HUGE_PAGE and hasattr(mmap, "MADV_HUGEPAGE"):
        # private: shared anonymous memory is shmem, which gets huge pages under another setting
        region = mmap.mmap(-1, nbytes + HUGE_PAGE, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
        region.madvise(mmap.MADV_HUGEPAGE)
        buf = np.frombuffer(region, dtype=np.uint8)
        start = -buf.ctypes.data % HUGE_PAGE
    else:
        buf = np.zeros(nbytes + LINE, dtype=np.uint8)
        start = -buf.ctypes.data % LINE
    return buf[start:start + nbytes]


@dataclasses.dataclass
class System:
    """Every array the event loop touches, plus the dimension."""

    dim: int
    P: np.ndarray
    ev: np.ndarray
    cand_t: np.ndarray
    ncoll: np.ndarray
    rapid: np.ndarray
    image: np.ndarray
    cellc: np.ndarray
    chead: np.ndarray
    cnext: np.ndarray
    cprev: np.ndarray
    run_key: np.ndarray  # the event calendar (engine/calendar.py)
    run_id: np.ndarray
    event_t: np.ndarray
    bucket: np.ndarray
    chunk: np.ndarray
    cal: np.ndarray
    cal_t: np.ndarray
    pid: np.ndarray
    box: np.ndarray
    ncell: np.ndarray
    cellw: np.ndarray
    walls: np.ndarray
    wrap_cell: np.ndarray
    wrap_shift: np.ndarray
    params: np.ndarray
    acc: np.ndarray
    counts: np.ndarray
    info: np.ndarray
    log: np.ndarray

    def __post_init__(self) -> None:
        arrays = self.arrays()
        if not packed_together(arrays.values()):  # (a copy here doubles the memory for a moment)
            pack(arrays)
            for name, array in arrays.items():
                setattr(self, name, array)

    @property
    def n(self) -> int:
        return self.P.shape[0]

    @property
    def t(self) -> float:
        return float(self.acc[codes.A_TNOW])

    def __setattr__(self, name: str, value) -> None:
        super().__setattr__(name, value)
        self.__dict__.pop("_state", None)  # an array replaced: the bundles are built again when asked for

    @property
    def state(self) -> State:
        """The bundles the kernels take (engine.bundles), over this System's arrays (not copied);
        built once, and again after an array attribute is replaced."""
        state = self.__dict__.get("_state")
        if state is None:
            state = self.__dict__["_state"] = build(self.arrays(), self.dim)
        return state

    # --- projections to a sample time: read-only, the stored state is not moved --------------
    # They return rows in original particle order (row k = particle k of the initial state),
    # whatever order the engine stores them in (see engine.reorder).
    def slot_of(self) -> np.ndarray:
        """slot_of()[k]: where particle k is stored now."""
        slots = np.empty_like(self.pid)
        slots[self.pid] = np.arange(self.n)
        return slots

    def frame_at(self, t: float) -> tuple[float, int, float]:
        """The simulation frame at time t (engine/frame.py): lab x = frame x + offset + wraps * L,
        lab v_x = frame v_x + velocity. Returns (offset, wraps, velocity); all zero in the lab frame."""
        acc = self.acc
        u = float(acc[codes.A_UFRAME])
        x = float(acc[codes.A_XFRAME]) + u * (t - float(acc[codes.A_TFRAME]))
        wraps = math.floor(x / self.box[0])
        return x - wraps * self.box[0], int(acc[codes.A_XWRAPS]) + wraps, u

    def velocities_at(self, t: float) -> np.ndarray:
        """(N, dim) lab-frame velocities at time t."""
        P = self.P[self.slot_of()]
        v = P[:, codes.VX:codes.VX + self.dim].copy()
        v[:, 0] += self.params[codes.P_G] * (t - P[:, codes.TLOC]) + self.acc[codes.A_UFRAME]
        return v

    def positions_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(N, dim) lab-frame positions at time t wrapped into the box, and (N, dim) image counts."""
        slots = self.slot_of()
        P = self.P[slots]
        dt = t - P[:, codes.TLOC]
        r = P[:, :self.dim] + P[:, codes.VX:codes.VX + self.dim] * dt[:, None]
        offset, wraps, _ = self.frame_at(t)
        r[:, 0] += 0.5 * self.params[codes.P_G] * dt * dt + offset
        image = self.image[slots, :self.dim]
        image[:, 0] += wraps
        for a in range(self.dim):
            if not self.walls[a]:
                shift = np.floor(r[:, a] / self.box[a])
                r[:, a] -= shift * self.box[a]
                image[:, a] += shift.astype(np.int64)
        return r, image

    def pending_path(self, t: float) -> float:
        """Lab-frame distance travelled since each particle's last event (not yet in the path accumulator)."""
        dt = t - self.P[:, codes.TLOC]
        d = self.P[:, codes.VX:codes.VX + self.dim] * dt[:, None]
        d[:, 0] += (0.5 * self.params[codes.P_G] * dt + self.acc[codes.A_UFRAME]) * dt
        return float(np.sqrt((d * d).sum(axis=1)).sum())

    def unwrapped_positions_at(self, t: float) -> np.ndarray:
        r, image = self.positions_at(t)
        return r + image * self.box[:self.dim]

    def kinetic_energy_at(self, t: float) -> float:
        v = self.velocities_at(t)
        return 0.5 * float(np.sum(v * v))

    def arrays(self) -> dict[str, np.ndarray]:
        return {name: getattr(self, name) for name in ARRAYS}


# --- building the initial state ---------------------------------------------------------------
def _sites_per_axis(box, walls, spacing):
    """Lattice sites per axis at the given minimum spacing (walls keep centres >= d/2 away)."""
    counts = []
    for edge, walled in zip(box, walls):
        if walled:  # sites at the centres of m equal slabs of [d/2, W - d/2]: no one touches a wall
            span = edge - 1.0
            counts.append(max(1, int(math.floor(span / spacing + 1e-12))) if span > 0 else 0)
        else:
            counts.append(int(math.floor(edge / spacing + 1e-12)))
    return counts


def _axis_coords(edge, walled, m):
    if walled:
        return 0.5 + (np.arange(m) + 0.5) * ((edge - 1.0) / m)
    return (np.arange(m) + 0.5) * (edge / m)


def lattice_positions(config: Config, rng: np.random.Generator) -> np.ndarray:
    """N sites of the coarsest square/cubic lattice that holds N, chosen at random if it holds more."""
    box, walls, n = config.box, config.walls, config.n_particles
    closest = 1.0 + LATTICE_GAP
    capacity = math.prod(_sites_per_axis(box, walls, closest))
    if capacity < n:
        nu_max = capacity * config.particle_volume / config.volume
        raise ConfigError(f"nu = {config.nu}: needs N = {n}, but the {'square' if config.dim == 2 else 'cubic'} "
                          f"lattice places at most {capacity} in this box (nu <= {nu_max:.4f})")
    free = [edge - 1.0 if w else edge for edge, w in zip(box, walls)]
    spacing = max(closest, (math.prod(free) / n) ** (1.0 / config.dim))
    while math.prod(_sites_per_axis(box, walls, spacing)) < n:
        spacing = max(closest, spacing * 0.999)
    m = _sites_per_axis(box, walls, spacing)
    axes = [_axis_coords(edge, w, k) for edge, w, k in zip(box, walls, m)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, config.dim)
    if len(grid) > n:
        grid = grid[np.sort(rng.choice(len(grid), size=n, replace=False))]
    return grid


def initial_velocities(config: Config, rng: np.random.Generator, n: int) -> np.ndarray:
    """Gaussian velocities with zero mean momentum, scaled to temperature T0 exactly."""
    v = rng.normal(size=(n, config.dim))
    if n > 1:
        v -= v.mean(axis=0)
    temp = float(np.sum(v * v)) / (n * config.dim)
    return v * math.sqrt(config.T0 / temp) if temp > 0 else v


# Cell side = CELL_FACTOR[dim] * (mean spacing n^(-1/dim)), at least d: larger cells in 2D, where
# crossings dominate, than in 3D, where a 27-cell scan is dearer (docs/engine.md).
CELL_FACTOR = {2: 1.2, 3: 0.65}


def auto_cell_size(config: Config) -> float:
    """Cell side from the density: dilute systems then cross few cells per free path."""
    if config.cell_size:
        return config.cell_size
    density = config.n_particles / config.volume
    side = max(1.0, CELL_FACTOR[config.dim] * density ** (-1.0 / config.dim))
    periodic_edges = [edge for edge, w in zip(config.box, config.walls) if not w]
    return max(1.0, min([side] + [edge / 3.0 for edge in periodic_edges]))


def auto_cell_aspect(config: Config) -> float:
    """Stream-wise cells longer than the others in a driven channel.

    The mean flow carries particles along x across many cells between collisions; longer x cells
    cut those crossings in the lab frame. In the co-moving frame the mean flow crosses no cells, and
    square cells are best again (docs/engine.md).
    """
    if config.cell_aspect:
        return config.cell_aspect
    if driven_channel(config) and config.reference_frame == "lab":
        return 3.0 if config.dim == 2 else 2.0
    return 1.0


def driven_channel(config: Config) -> bool:
    """Gravity and walls: a mean flow along x."""
    return config.g > 0 and any(config.walls)


def sort_interval(n: int) -> int:
    """Events between renumberings in cell order: off for systems that fit in cache anyway."""
    return 0 if n < SORT_MIN_N else SORT_EVENTS_PER_PARTICLE * n


def frame_interval(config: Config, n: int) -> int:
    """Events between checks of the co-moving frame (0: the lab frame; see engine/frame.py)."""
    if config.reference_frame == "lab" or (config.reference_frame == "auto" and not driven_channel(config)):
        return 0
    return max(n, FRAME_CHECK_MIN_EVENTS)


def make_params(config: Config, n: int) -> np.ndarray:
    params = np.zeros(codes.NPARAMS, dtype=np.float64)
    params[codes.P_G] = config.g
    params[codes.P_EN] = config.e_n
    params[codes.P_EW] = config.e_w
    params[codes.P_BETA] = config.beta_w
    params[codes.P_BETA_SPAN] = config.beta_w_span
    params[codes.P_TC] = config.t_c
    params[codes.P_OVERLAP_TOL] = OVERLAP_TOL
    params[codes.P_COLLAPSE_DT] = COLLAPSE_DT
    params[codes.P_COLLAPSE_COUNT] = COLLAPSE_COUNT
    params[codes.P_SORT_EVERY] = sort_interval(n)
    params[codes.P_FRAME_EVERY] = frame_interval(config, n)
    return params


def from_particles(config: Config, positions: np.ndarray, velocities: np.ndarray, t0: float = 0.0,
                   log_capacity: int = 0, cell_size: float | None = None) -> System:
    """A ready-to-run System from given positions/velocities (tests use this for scripted cases)."""
    from .engine.calendar import new_calendar
    from .engine.cells import build_cells, cell_grid, wrap_tables
    from .engine.loop import predict_all

    n, dim = positions.shape
    box = np.ones(3)
    box[:dim] = config.box
    walls = np.zeros(3, dtype=np.bool_)
    walls[:dim] = config.walls
    ncell, cellw = cell_grid(config.box, config.walls, cell_size or auto_cell_size(config), auto_cell_aspect(config))
    wrap_cell, wrap_shift = wrap_tables(box, walls, ncell)
    P = np.zeros((n, codes.PCOLS), dtype=np.float64)
    P[:, :dim] = positions
    P[:, codes.VX:codes.VX + dim] = velocities
    P[:, codes.TLOC] = t0
    P[:, codes.TLAST] = -np.inf
    acc = np.zeros(codes.NACC + codes.NSTRESS * config.stress_bins, dtype=np.float64)
    acc[codes.A_TNOW] = acc[codes.A_TFRAME] = acc[codes.A_FRAME_CHECKED] = t0
    ev = np.zeros((n, codes.EV_COLS), dtype=np.int64)
    ev[:, codes.EV_CPARTNER] = ev[:, codes.EV_C2PARTNER] = -1
    arrays = dict(P=P, ev=ev, cand_t=np.full((n, 2), np.inf), ncoll=np.zeros(n, dtype=np.int64),
                  rapid=np.zeros(n, dtype=np.int64), image=np.zeros((n, 3), dtype=np.int64),
                  cellc=np.zeros((n, 3), dtype=np.int64), chead=np.full(int(np.prod(ncell)), -1, dtype=np.int64),
                  cnext=np.full(n, -1, dtype=np.int64), cprev=np.full(n, -1, dtype=np.int64), **new_calendar(n),
                  pid=np.arange(n, dtype=np.int64), box=box, ncell=ncell,
                  cellw=cellw, walls=walls, wrap_cell=wrap_cell, wrap_shift=wrap_shift, params=make_params(config, n),
                  acc=acc, counts=np.zeros(codes.NCOUNTS, dtype=np.int64), info=np.full(4, -1, dtype=np.int64),
                  log=np.zeros((log_capacity, 4), dtype=np.float64))
    del P, acc, ev, box, ncell, cellw, walls, wrap_cell, wrap_shift
    pack(arrays)  # the dict holds the only references: the peak is one copy, not two
    system = System(dim=dim, **arrays)
    state = system.state
    build_cells(state.particles, state.cells, state.geometry)
    predict_all(state, t0)
    return system


def initial_system(config: Config, log_capacity: int = 0) -> System:
    """The thesis' start: lattice positions, Gaussian velocities at T0, zero mean momentum.

    Particles are stored in cell order, so neighbours are near each other in memory.
    """
    rng = np.random.default_rng(config.seed)
    positions = lattice_positions(config, rng)
    velocities = initial_velocities(config, rng, len(positions))
    side = auto_cell_size(config)
    cell = np.floor(positions / side).astype(np.int64)
    order = np.lexsort(tuple(cell[:, a] for a in range(config.dim)))
    return from_particles(config, positions[order], velocities[order], log_capacity=log_capacity)
