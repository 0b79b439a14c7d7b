"""Bins across the walls and per-bin, per-frame sums (shared by bin, vdf and spectrum).

A `BinGrid` divides the walled axes into uniform bins that span the box from wall to wall: y in the
channel and between plates, a y-z grid in the duct, one bin (the whole box) in a periodic box unless
bins are asked for. Bin width defaults to the thesis' rule d < w < 2d (eq. 2.22): the number of bins
whose width is closest to 1.5 d within [d, 2d]. Bins span [0, W], so a wall bin's centres lie in
[d/2, w] only (particle centres cannot come closer than d/2 to a wall); its density is still counted
per bin area, so the bins' mean volume fraction is exactly the box's.

`grid.assign(position)` maps positions (..., dim) to flat bin indices (...,), row-major over the binned
axes (y slowest, z fastest); `per_frame_sums` turns a chunk of frames into per-frame bin sums with one
np.bincount per weight: no Python loop over particles or frames.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

AXIS_NAMES = ("x", "y", "z")


def default_count(length: float, odd: bool = False) -> int:
    """Divisions of `length` (in d) of width closest to 1.5 d within d <= w <= 2 d (eq. 2.22; a tie goes
    to the fewer); `odd`: an odd count. Too short for the rule (length < d): the count nearest to it."""
    guess = max(1, round(length / 1.5))
    fits = [n for n in range(max(1, guess - 3), guess + 4)
            if 1.0 - 1e-9 <= length / n <= 2.0 + 1e-9 and (not odd or n % 2 == 1)]
    if not fits:
        return guess + 1 if odd and guess % 2 == 0 else guess
    return min(fits, key=lambda n: (abs(length / n - 1.5), n))


@dataclasses.dataclass(frozen=True)
class BinGrid:
    """Uniform bins along `axes` (1 = y, 2 = z) of a box with `edges`; no axes: one bin."""

    edges: tuple  # box edges (L, W[, D])
    axes: tuple  # binned axes
    counts: tuple  # bins per binned axis

    @property
    def dim(self) -> int:
        return len(self.edges)

    @property
    def shape(self) -> tuple:
        return tuple(self.counts) or (1,)

    @property
    def n_bins(self) -> int:
        return int(np.prod(self.shape))

    @property
    def names(self) -> tuple:
        """Coordinate names of the binned axes ('y',) or ('y', 'z'); ('y',) for a single bin."""
        return tuple(AXIS_NAMES[a] for a in self.axes) or ("y",)

    def width(self, axis: int) -> float:
        """Bin width along a box axis (the box edge if that axis is not binned)."""
        if axis in self.axes:
            return self.edges[axis] / self.counts[self.axes.index(axis)]
        return self.edges[axis]

    @property
    def volume(self) -> float:
        """Area (2D) or volume (3D) of one bin."""
        return math.prod(self.width(a) for a in range(self.dim))

    def centres(self, axis: int) -> np.ndarray:
        """Bin centres along one binned axis (the box centre for an unbinned one)."""
        if axis not in self.axes:
            return np.array([self.edges[axis] / 2.0])
        n = self.counts[self.axes.index(axis)]
        return (np.arange(n) + 0.5) * (self.edges[axis] / n)

    def coords(self) -> dict:
        """Bin-centre coordinates of every bin, flat in bin order: name -> (n_bins,)."""
        axes = self.axes or (1,)
        mesh = np.meshgrid(*[self.centres(a) for a in axes], indexing="ij")
        return {AXIS_NAMES[a]: m.ravel() for a, m in zip(axes, mesh)}

    def assign(self, position: np.ndarray) -> np.ndarray:
        """Flat bin index (int64, shape position.shape[:-1]) of positions (..., dim) inside the box."""
        index = np.zeros(position.shape[:-1], dtype=np.int64)
        for axis, n in zip(self.axes, self.counts):
            k = np.floor(position[..., axis] * (n / self.edges[axis])).astype(np.int64)
            np.clip(k, 0, n - 1, out=k)  # a centre exactly on the far edge belongs to the last bin
            index *= n
            index += k
        return index


def make_grid(edges, walls, bins: tuple | None = None) -> BinGrid:
    """The bin grid of a box: bins across its walled axes (`bins` per axis, default eq. 2.22).

    `bins` is a tuple of bin counts, one per walled axis (one number is used for every axis); in a
    periodic box (no walls) it bins y (one number) or y and z (two), else the box is one bin.
    Raises ValueError with a message naming the problem.
    """
    edges = tuple(float(e) for e in edges)
    axes = tuple(a for a, w in enumerate(walls) if w)
    if not axes:  # periodic: one bin unless asked
        if bins is None:
            return BinGrid(edges, (), ())
        if len(bins) > len(edges) - 1:
            raise ValueError(f"--bins: a {len(edges)}D box bins at most {len(edges) - 1} axes (y, z)")
        axes = tuple(range(1, 1 + len(bins)))
    if bins is None:
        counts = tuple(default_count(edges[a]) for a in axes)
    else:
        if len(bins) == 1:
            bins = tuple(bins) * len(axes)
        if len(bins) != len(axes):
            names = ",".join("N" + AXIS_NAMES[a].upper() for a in axes)
            raise ValueError(f"--bins {','.join(map(str, bins))}: this box bins {len(axes)} axis(es); give N or {names}")
        counts = tuple(int(b) for b in bins)
    for a, n in zip(axes, counts):
        if n < 1:
            raise ValueError(f"--bins: {n} bins along {AXIS_NAMES[a]}; need at least 1")
    return BinGrid(edges, axes, counts)


MIN_WIDTH = 0.25  # narrowest bin that `--bins` may ask for: d/4
MIN_PER_BIN = 1.0  # fewest particles per bin and frame, on average, that `--bins` may ask for


def requested_grid(run, bins: tuple | None) -> BinGrid:
    """The grid of `--bins bins` over a run (a RunInfo; None: eq. 2.22), refused with a ConfigError
    when it is malformed or finer than the data can fill (check_resolution)."""
    from ..errors import ConfigError

    try:
        grid = make_grid(run.edges, run.walls, bins)
        if bins is not None:
            check_resolution(grid, run.n)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    return grid


def check_resolution(grid: BinGrid, n_particles: int, option: str = "--bins") -> None:
    """Refuse an asked-for grid finer than the data can fill: bins narrower than MIN_WIDTH (d/4) along a
    binned axis, or fewer than MIN_PER_BIN particles per bin per frame on average (n_particles / bins).
    Raises ValueError naming `option`, the value and the limit."""
    value = ",".join(map(str, grid.counts))
    for a, n in zip(grid.axes, grid.counts):
        width = grid.edges[a] / n
        if width < MIN_WIDTH:
            most = max(1, math.floor(grid.edges[a] / MIN_WIDTH))
            raise ValueError(f"{option} {value}: bins {width:.3g} d wide along {AXIS_NAMES[a]}; the narrowest allowed is "
                             f"d/4 = {MIN_WIDTH:g} d (at most {most} bins across {grid.edges[a]:g} d)")
    per_bin = n_particles / grid.n_bins
    if per_bin < MIN_PER_BIN:
        raise ValueError(f"{option} {value}: {n_particles} particles in {grid.n_bins} bins is {per_bin:.3g} per bin per "
                         f"frame on average; need at least {MIN_PER_BIN:g} (at most {int(n_particles / MIN_PER_BIN)} bins)")


def per_frame_sums(index: np.ndarray, n_bins: int, weights=()) -> tuple[np.ndarray, list]:
    """Per-frame bin counts and weighted sums of a chunk.

    index: (k, N) flat bin index per frame and particle; weights: arrays (k, N).
    Returns count (k, n_bins) float64 and, per weight, its sum over each frame's bin (k, n_bins).
    """
    k = index.shape[0]
    flat = (index + (np.arange(k, dtype=np.int64) * n_bins)[:, None]).ravel()
    size = k * n_bins
    count = np.bincount(flat, minlength=size).astype(np.float64).reshape(k, n_bins)
    sums = [np.bincount(flat, weights=np.ascontiguousarray(w).ravel(), minlength=size).reshape(k, n_bins) for w in weights]
    return count, sums


def parse_counts(text, option: str):
    """`N` or `NY,NZ` from the command line -> tuple of ints (None stays None); bad text is a ConfigError."""
    from ..errors import ConfigError

    if text is None:
        return None
    try:
        return tuple(int(b) for b in text.split(","))
    except ValueError:
        raise ConfigError(f"{option} {text!r}: expected N or NY,NZ (integers)") from None
