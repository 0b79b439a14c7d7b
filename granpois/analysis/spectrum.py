"""Density-wave power spectra: `granpois spectrum` (thesis §5.3-5.5, after Liss et al. 2002 and Conway & Glasser 2004).

For each frame the number density of particle centres is deposited on an N1 x N2 grid: the whole x-y
domain of a 2D run, or slabs (slices) parallel to XY, XZ and YZ of a 3D run, each slab one division
of width d <= w <= 2d (eq. 2.22) of its normal axis. Each grid's power spectrum is eq. 5.1,
P = 2 X conj(X) / (N1 N2)^2 with X = FFT(density) and X(0, 0) = 0, indexed by the integer wave numbers
(k1, k2) of the series exp[i 2 pi (k1 x1 / L1 + k2 x2 / L2)] over the gridded span of the two in-plane axes.
The leading modes are read from the folded spectrum (the power of (k1, k2) summed with (-k1, -k2),
(k1, -k2), (-k1, k2): the power of one real Fourier mode, k1, k2 >= 0), and a pattern label per frame
comes from the dominant modes through one rule table, `RULES`.

Conventions fixed here (docs/spectrum.md gives the reasons):
- Deposition: nearest cell (a particle counts in the cell holding its centre); density = count / cell
  volume (cell area in 2D, cell area x slab width in 3D), in d^-2 or d^-3.
- Walled axes are gridded over the span particle centres can reach, [d/2, W - d/2] (wall_span
  "centres", default), or wall to wall [0, W] (wall_span "walls", the thesis' literal y/W); periodic
  axes over [0, L).
- Significance: a mode's folded power over the power the same particles placed uniformly at random
  would give (shot noise, 2 N_s / (v (N1 N2))^2 per FFT cell: the ideal-gas structure factor S(k) = 1).
  A mode is dominant if its significance is >= min_snr and its power >= peak_fraction x the leading power.

Shapes: positions (k, N, dim); a plane's densities (k, S, N1, N2) for its S slices; folded spectra
(k, S, N1 // 2 + 1, N2 // 2 + 1).
"""

from __future__ import annotations

import dataclasses
import os
import re
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import ConfigError, RunDirError
from ..io import files
from . import output
from .binning import AXIS_NAMES
from .binning import default_count as eq222_count  # noqa: F401  (the plots import it from here)

PLANE_AXES = {"xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}
PLANE_NORMAL = {"xy": 2, "xz": 1, "yz": 0}
KEY_MODES = ((0, 1), (0, 2), (1, 0), (1, 1), (2, 0))
WALL_SPANS = ("centres", "walls")
DEFAULT_TOP = 5
DEFAULT_PEAK_FRACTION = 0.2
DEFAULT_MIN_SNR = 10.0
CHUNK_BYTES = 32 * 2**20  # positions per chunk of frames

DEPOSITION = ("nearest cell: each particle centre counts in the cell that holds it; number density = "
              "count / cell volume (cell area in 2D, cell area x slab width in 3D)")
NORMALISATION = ("P = 2 X conj(X) / (N1 N2)^2 with X = FFT2(number density), X(0,0) = 0 (thesis eq. 5.1); "
                 "sum of P over all FFT cells = 2 x variance of the density over the cells; reported "
                 "powers are folded: P(k1,k2) summed over (+-k1, +-k2), k1, k2 >= 0")
HEURISTIC = ("the pattern label is a heuristic reading of the dominant Fourier modes (rule table in "
             "docs/spectrum.md), not a measurement: check it against the density fields (--at T)")


# --- grids and slices ---------------------------------------------------------------------------

def default_bins(n: int) -> tuple:
    """0-based slab indices of the centre slab and two slabs equidistant from it (thesis: 7, 15, 22 of 30)."""
    c, m = (n - 1) // 2, n // 4
    return tuple(sorted({b for b in (c - m, c, c + m) if 0 <= b < n}))


@dataclasses.dataclass(frozen=True)
class Slice:
    """One density grid: a slab of a 3D box (normal axis `normal`, slab `bin` of `n_bins`), or a 2D box."""

    name: str  # "xy" (2D) or e.g. "xy@z21" (plane xy, slab 21 of the z axis, 1-based)
    plane: str  # "xy", "xz" or "yz"
    axes: tuple  # the two in-plane box axes (k1 along axes[0], k2 along axes[1])
    cells: tuple  # (N1, N2)
    normal: int | None  # box axis across the slab; None: the whole 2D domain
    bin: int  # 1-based slab index along `normal` (0 in 2D)
    n_bins: int  # slabs along `normal` (1 in 2D)
    lo: float  # slab bounds along `normal`, in d (0, 0 in 2D)
    hi: float

    @property
    def width(self) -> float:
        return self.hi - self.lo


@dataclasses.dataclass(frozen=True)
class Layout:
    """The grids a run is analysed on: box, gridded span per axis, cells per plane, slices."""

    edges: tuple
    walls: tuple
    geometry: str
    wall_span: str
    span: tuple  # per box axis (lo, hi): the gridded range
    cells: dict  # plane -> (N1, N2)
    slices: tuple  # Slice, grouped by plane in the order xy, xz, yz

    @property
    def dim(self) -> int:
        return len(self.edges)

    @property
    def planes(self) -> tuple:
        return tuple(p for p in PLANE_AXES if any(s.plane == p for s in self.slices))

    def slices_of(self, plane: str) -> tuple:
        return tuple(s for s in self.slices if s.plane == plane)

    def cell_volume(self, plane: str) -> float:
        """Area (2D) or volume (3D: area x slab width) of one cell of a plane's grids."""
        (a1, a2), (n1, n2) = PLANE_AXES[plane], self.cells[plane]
        area = (self.span[a1][1] - self.span[a1][0]) / n1 * (self.span[a2][1] - self.span[a2][0]) / n2
        return area if self.dim == 2 else area * self.slices_of(plane)[0].width

    def _central(self, plane: str) -> str:
        normal = PLANE_NORMAL[plane]
        centre = sum(self.span[normal]) / 2.0
        return min(self.slices_of(plane), key=lambda s: abs((s.lo + s.hi) / 2.0 - centre)).name

    @property
    def reference(self) -> str:
        """The slice the label rules read: the whole 2D domain, or the XY slab nearest the box centre."""
        return "xy" if self.dim == 2 else self._central("xy")

    @property
    def cross(self) -> str | None:
        """The duct's cross-section read by the square-wave rule: the YZ slab nearest the box centre."""
        return self._central("yz") if self.geometry == "duct" and self.dim == 3 else None


_GRID = re.compile(r"^(?:(xy|xz|yz)=)?(\d+),(\d+)$")
_SLICES = re.compile(r"^(?:(xy|xz|yz)=)?(\d+)(?::(\d+(?:,\d+)*))?$")


def parse_grid(specs, dim: int) -> dict:
    """--grid [PLANE=]N1,N2 (repeatable) -> plane -> (N1, N2); a spec without PLANE sets every plane."""
    out, every = {}, None
    for spec in specs:
        m = _GRID.match(spec.replace(" ", ""))
        if not m:
            raise ConfigError(f"--grid {spec!r}: expected N1,N2 or PLANE=N1,N2 with PLANE one of xy, xz, yz")
        plane, n1, n2 = m.group(1), int(m.group(2)), int(m.group(3))
        if n1 < 1 or n2 < 1:
            raise ConfigError(f"--grid {spec!r}: need at least 1 cell per axis")
        if dim == 2 and plane not in (None, "xy"):
            raise ConfigError(f"--grid {spec!r}: a 2D run has only the xy plane")
        if plane is None:
            every = (n1, n2)
        else:
            out[plane] = (n1, n2)
    return {p: out.get(p, every) for p in PLANE_AXES if out.get(p, every) is not None}


def parse_slices(specs, dim: int) -> dict:
    """--slices [PLANE=]N[:I,J,...] (repeatable) -> plane -> (N, 0-based bins or None for the default ones)."""
    if specs and dim == 2:
        raise ConfigError("--slices: a 2D run is analysed over its whole x-y domain; slices are for 3D runs")
    out, every = {}, None
    for spec in specs:
        m = _SLICES.match(spec.replace(" ", ""))
        if not m:
            raise ConfigError(f"--slices {spec!r}: expected N or N:I,J,... (1-based slab indices, e.g. 30:7,15,22), "
                              "optionally PLANE= in front (xy, xz, yz)")
        plane, n = m.group(1), int(m.group(2))
        if n < 1:
            raise ConfigError(f"--slices {spec!r}: need at least 1 slab")
        bins = None
        if m.group(3):
            one_based = [int(b) for b in m.group(3).split(",")]
            bad = [b for b in one_based if not 1 <= b <= n]
            if bad:
                raise ConfigError(f"--slices {spec!r}: slab {bad[0]} is not in 1..{n}")
            if len(set(one_based)) != len(one_based):
                raise ConfigError(f"--slices {spec!r}: a slab is listed twice")
            bins = tuple(sorted(b - 1 for b in one_based))
        if plane is None:
            every = (n, bins)
        else:
            out[plane] = (n, bins)
    return {p: out.get(p, every) for p in PLANE_AXES if out.get(p, every) is not None}


def make_layout(edges, walls, geometry: str = "", grid=(), slices=(), wall_span: str = "centres") -> Layout:
    """The grids of a run: `grid` and `slices` are the --grid / --slices specs (defaults from eq. 2.22)."""
    edges = tuple(float(e) for e in edges)
    walls = tuple(bool(w) for w in walls)
    dim = len(edges)
    if wall_span not in WALL_SPANS:
        raise ConfigError(f"--wall-span {wall_span!r}: one of {', '.join(WALL_SPANS)}")
    half = 0.5 if wall_span == "centres" else 0.0  # particle radius d/2 = 0.5
    span = tuple((half, e - half) if w else (0.0, e) for e, w in zip(edges, walls))
    lengths = [hi - lo for lo, hi in span]
    grid, slab_specs = parse_grid(grid, dim), parse_slices(slices, dim)
    planes = ("xy",) if dim == 2 else tuple(PLANE_AXES)
    cells, out = {}, []
    for plane in planes:
        a1, a2 = PLANE_AXES[plane]
        cells[plane] = grid.get(plane) or (eq222_count(lengths[a1]), eq222_count(lengths[a2]))
        if dim == 2:
            out.append(Slice("xy", "xy", (a1, a2), cells[plane], None, 0, 1, 0.0, 0.0))
            continue
        normal = PLANE_NORMAL[plane]
        n, bins = slab_specs.get(plane) or (eq222_count(lengths[normal], odd=True), None)
        width = lengths[normal] / n
        for b in bins if bins is not None else default_bins(n):
            lo = span[normal][0] + b * width
            out.append(Slice(f"{plane}@{AXIS_NAMES[normal]}{b + 1}", plane, (a1, a2), cells[plane], normal, b + 1, n,
                             lo, lo + width))
    return Layout(edges, walls, geometry, wall_span, span, cells, tuple(out))


# --- deposition and spectra ---------------------------------------------------------------------

def cell_index(coord: np.ndarray, lo: float, hi: float, n: int) -> np.ndarray:
    """Index (int64) of the cell of n uniform cells over [lo, hi) holding each coordinate; clipped to 0..n-1."""
    k = np.floor((coord - lo) * (n / (hi - lo))).astype(np.int64)
    np.clip(k, 0, n - 1, out=k)  # centres on the far edge (or within round-off outside the span) go to the edge cell
    return k


def deposit(layout: Layout, plane: str, position: np.ndarray) -> np.ndarray:
    """Particle counts (k, S, N1, N2) float64 of a plane's S slices for positions (k, N, dim); one np.bincount."""
    k = position.shape[0]
    (a1, a2), (n1, n2) = PLANE_AXES[plane], layout.cells[plane]
    slices = layout.slices_of(plane)
    i1 = cell_index(position[..., a1], *layout.span[a1], n1)
    i2 = cell_index(position[..., a2], *layout.span[a2], n2)
    if slices[0].normal is None:
        slot = np.zeros(i1.shape, dtype=np.int64)
    else:  # slab of each particle -> its slot among the chosen slices (-1: in none of them)
        normal, n_bins = slices[0].normal, slices[0].n_bins
        lookup = np.full(n_bins, -1, dtype=np.int64)
        lookup[[s.bin - 1 for s in slices]] = np.arange(len(slices))
        slot = lookup[cell_index(position[..., normal], *layout.span[normal], n_bins)]
    frame = np.arange(k, dtype=np.int64)[:, None]
    flat = ((frame * len(slices) + slot) * n1 + i1) * n2 + i2
    size = k * len(slices) * n1 * n2
    counts = np.bincount(flat[slot >= 0], minlength=size)
    return counts.astype(np.float64).reshape(k, len(slices), n1, n2)


def wave_numbers(n: int) -> np.ndarray:
    """Integer wave number of each FFT index along an axis of n cells (numpy order: 0, 1, ..., -1)."""
    return np.rint(np.fft.fftfreq(n, 1.0 / n)).astype(np.int64)


def power_spectrum(density: np.ndarray) -> np.ndarray:
    """Eq. 5.1 over the last two axes: P = 2 X conj(X) / (N1 N2)^2, X = FFT2(density), X(0, 0) = 0; numpy order."""
    n1, n2 = density.shape[-2:]
    X = np.fft.fft2(density, axes=(-2, -1))
    X[..., 0, 0] = 0.0  # the mean density
    return 2.0 * (X.real**2 + X.imag**2) / float(n1 * n2) ** 2


def fold(power: np.ndarray) -> np.ndarray:
    """Folded spectrum (..., N1 // 2 + 1, N2 // 2 + 1): P(|k1|, |k2|) summed over the FFT cells with those |k|."""
    n1, n2 = power.shape[-2:]
    m1, m2 = n1 // 2 + 1, n2 // 2 + 1
    target = (np.abs(wave_numbers(n1))[:, None] * m2 + np.abs(wave_numbers(n2))[None, :]).ravel()
    lead = power.shape[:-2]
    rows = int(np.prod(lead, dtype=np.int64))
    flat = (np.arange(rows, dtype=np.int64)[:, None] * (m1 * m2) + target[None, :]).ravel()
    out = np.bincount(flat, weights=power.reshape(rows, n1 * n2).ravel(), minlength=rows * m1 * m2)
    return out.reshape(lead + (m1, m2))


def multiplicity(cells: tuple) -> np.ndarray:
    """FFT cells folded into each (|k1|, |k2|): 1, 2 or 4 (int64, (N1 // 2 + 1, N2 // 2 + 1))."""
    return np.rint(fold(np.ones(cells))).astype(np.int64)


def shot_noise(n_particles: np.ndarray, cell_volume: float, cells: tuple) -> np.ndarray:
    """Expected eq. 5.1 power per FFT cell (k != 0) of n_particles placed uniformly at random: 2 N / (v N1 N2)^2."""
    return 2.0 * np.asarray(n_particles, dtype=np.float64) / (cell_volume * cells[0] * cells[1]) ** 2


def leading_modes(folded: np.ndarray, snr: np.ndarray, top: int, fraction: float, min_snr: float) -> dict:
    """The `top` strongest modes of folded spectra (..., M1, M2), strongest first, with the dominant ones marked.

    Returns k1, k2 (int64), power, relative (power / leading power), snr, primary (bool), each (..., top'),
    top' = min(top, M1 M2 - 1). primary: snr >= min_snr and power >= fraction x leading power.
    """
    m1, m2 = folded.shape[-2:]
    flat = folded.reshape(folded.shape[:-2] + (m1 * m2,))
    key = flat.copy()
    key[..., 0] = -1.0  # (0, 0) is never a mode
    top = max(1, min(top, m1 * m2 - 1))
    order = np.argsort(-key, axis=-1, kind="stable")[..., :top]
    power = np.take_along_axis(flat, order, axis=-1)
    s = np.take_along_axis(snr.reshape(flat.shape), order, axis=-1)
    lead = power[..., :1]
    with np.errstate(invalid="ignore", divide="ignore"):
        relative = np.where(lead > 0, power / lead, 0.0)
    k1, k2 = np.divmod(order, m2)
    primary = (s >= min_snr) & (power >= fraction * lead) & (power > 0)
    return {"k1": k1, "k2": k2, "power": power, "relative": relative, "snr": s, "primary": primary}


def dominant_modes(folded: np.ndarray, snr: np.ndarray, fraction: float, min_snr: float) -> tuple:
    """Dominant modes ((k1, k2), ...) of one folded spectrum (M1, M2), strongest first (same rule as `primary`)."""
    lead = folded.max()
    mask = (snr >= min_snr) & (folded >= fraction * lead) & (folded > 0)
    mask[0, 0] = False
    k1, k2 = np.nonzero(mask)
    order = np.argsort(-folded[k1, k2], kind="stable")
    return tuple((int(a), int(b)) for a, b in zip(k1[order], k2[order]))


# --- pattern labels: the rule table -------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class Reading:
    """What the rules read: dominant (k_x, k_y) of the reference XY grid; in a duct, (k_y, k_z) of its cross-section."""

    slice: str
    modes: tuple  # dominant modes, strongest first
    cross_slice: str | None = None
    cross_modes: tuple = ()
    between_slices: str | None = None  # the reference plane's slices compared (3D, >= 2 slices)
    between_modes: tuple = ()  # dominant modes of the differences between them (`between_slices`)

    @property
    def lead(self):
        return self.modes[0] if self.modes else None

    def present(self, *modes) -> tuple:
        return tuple(m for m in modes if m in self.modes)


@dataclasses.dataclass(frozen=True)
class Rule:
    label: str
    reads: str  # the condition, in words (docs, summary)
    test: Callable  # Reading -> deciding modes (tuple) if the rule applies, else None
    on_cross: bool = False  # the deciding modes are the cross-section's (k_y, k_z)


def _square_wave(r: Reading):
    both = tuple(m for m in ((2, 0), (0, 2)) if m in r.cross_modes)
    return both if r.cross_slice is not None and len(both) == 2 else None


def _asymmetric_wave(r: Reading):
    if r.lead == (1, 1):
        return ((1, 1),) + r.present((0, 1))
    across = tuple(m for m in r.between_modes if m[1] >= 1)
    return across[:3] if r.lead in ((0, 1), (1, 1)) and across else None


def _symmetric_wave(r: Reading):
    along = tuple(m for m in r.modes if m[0] >= 1)
    return ((0, 1),) + along[:3] if r.lead == (0, 1) and along else None


# First match wins. Modes are (k_x, k_y) of the reference XY grid (k_x along the stream, k_y across
# the channel) unless on_cross; "dominant" = significant and >= peak_fraction x the leading power.
RULES = (
    Rule("homogeneous", "no dominant mode: no mode's power reaches min_snr x its shot noise",
         lambda r: () if r.lead is None else None),
    Rule("square wave", "duct only: (k_y, k_z) = (2, 0) and (0, 2) both dominant in the central YZ slice "
         "(dense layers on all four walls; thesis Fig. 5.20)", _square_wave, on_cross=True),
    Rule("double wave", "leading mode (0, 2): two dense layers across the channel (thesis Fig. 5.8)",
         lambda r: ((0, 2),) if r.lead == (0, 2) else None),
    Rule("slug", "(1, 0) dominant with (0, 1) or (1, 1): a clump localised along the stream and across it "
         "(thesis Fig. 5.15: (1,0), (1,1), (0,1))",
         lambda r: ((1, 0),) + r.present((0, 1), (1, 1)) if (1, 0) in r.modes and r.present((0, 1), (1, 1)) else None),
    Rule("asymmetric wave", "leading mode (1, 1): a dense band displaced across the channel along the stream, "
         "sinuous (thesis Fig. 5.13: major (1,1), minor (0,1)); or, in 3D, leading (0, 1) or (1, 1) with a "
         "dominant mode of k_y >= 1 in the differences between the XY slices (the band's place or strength "
         "changes across the depth: thesis Figs. 5.13, 5.24)", _asymmetric_wave),
    Rule("symmetric wave", "leading mode (0, 1) with a dominant mode of k_x >= 1: a central band whose "
         "thickness or density varies along the stream, varicose (thesis Fig. 5.11: (0,1), small (1,1))",
         _symmetric_wave),
    Rule("plug", "leading mode (0, 1), no dominant mode varying along the stream: one dense band in the "
         "middle of the channel, uniform along it (thesis Fig. 5.9)",
         lambda r: ((0, 1),) + r.present((0, 2)) if r.lead == (0, 1) else None),
    Rule("unclassified", "none of the above (e.g. leading (1, 0) alone, or (0, 3)): the leading mode is given",
         lambda r: (r.lead,)),
)
LABELS = tuple(rule.label for rule in RULES)


def classify(reading: Reading) -> tuple:
    """(label, slice read, deciding modes) from the first rule of RULES that applies."""
    for rule in RULES:
        deciding = rule.test(reading)
        if deciding is not None:
            return rule.label, (reading.cross_slice if rule.on_cross else reading.slice), tuple(deciding)
    raise AssertionError("the last rule always applies")  # pragma: no cover


def format_modes(modes) -> str:
    return " ".join(f"({a},{b})" for a, b in modes)


# --- one chunk of frames ------------------------------------------------------------------------

@dataclasses.dataclass
class PlaneResult:
    """A plane's results for a chunk of k frames and its S slices."""

    counts: np.ndarray  # (k, S, N1, N2) particles per cell
    density: np.ndarray  # (k, S, N1, N2) number density
    power: np.ndarray  # (k, S, N1, N2) eq. 5.1, numpy FFT order
    folded: np.ndarray  # (k, S, M1, M2)
    snr: np.ndarray  # (k, S, M1, M2) folded power / folded shot noise (0 for an empty slice)
    n_particles: np.ndarray  # (k, S)
    noise: np.ndarray  # (k, S) shot noise per FFT cell


def analyse_positions(layout: Layout, position: np.ndarray) -> dict:
    """Densities and spectra of every plane for positions (k, N, dim): plane -> PlaneResult."""
    out = {}
    for plane in layout.planes:
        counts = deposit(layout, plane, position)
        volume = layout.cell_volume(plane)
        density = counts / volume
        power = power_spectrum(density)
        folded = fold(power)
        n_particles = counts.sum(axis=(-2, -1))
        noise = shot_noise(n_particles, volume, layout.cells[plane])
        expected = noise[..., None, None] * multiplicity(layout.cells[plane])
        with np.errstate(invalid="ignore", divide="ignore"):
            snr = np.where(expected > 0, folded / expected, 0.0)
        out[plane] = PlaneResult(counts, density, power, folded, snr, n_particles, noise)
    return out


def _locate(layout: Layout, name: str) -> tuple:
    """(plane, index among the plane's slices) of a slice."""
    for plane in layout.planes:
        for i, s in enumerate(layout.slices_of(plane)):
            if s.name == name:
                return plane, i
    raise KeyError(name)


def slice_pairs(layout: Layout, plane: str) -> tuple:
    """What the between-slice comparison of a plane subtracts (3D): across a walled normal axis the
    mirror pairs about the centre ((i, j) slots of slabs b and n_bins + 1 - b: a flow symmetric about
    the mid-plane has equal fields there); across a periodic one every slice against the mean of all
    ((i, None)). Empty when there is nothing to compare (2D, one slice, no mirror pair)."""
    slices = layout.slices_of(plane)
    if len(slices) < 2 or slices[0].normal is None:
        return ()
    if not layout.walls[slices[0].normal]:
        return tuple((i, None) for i in range(len(slices)))
    slot = {s.bin: i for i, s in enumerate(slices)}
    return tuple((slot[s.bin], slot[s.n_bins + 1 - s.bin]) for s in slices
                 if s.bin < s.n_bins + 1 - s.bin and s.n_bins + 1 - s.bin in slot)


def between_spectrum(layout: Layout, plane: str, res: PlaneResult):
    """Folded power (k, M1, M2) of the differences between a plane's slices, and its significance
    against shot noise; None if `slice_pairs` is empty. A pair (i, j) contributes D = (X_i - X_j) / 2,
    a slice i against the mean X_i - mean_r X_r (X = FFT of the density, (0, 0) removed); the power is
    eq. 5.1 of D averaged over the differences, and the shot noise the same average of the noise of
    independent random particles: (noise_i + noise_j) / 4 per FFT cell, or noise_i (1 - 2/S) + sum_r
    noise_r / S^2 against the mean of S slices."""
    pairs = slice_pairs(layout, plane)
    if not pairs:
        return None
    n1, n2 = res.density.shape[-2:]
    X = np.fft.fft2(res.density, axes=(-2, -1))
    X[..., 0, 0] = 0.0
    mean_X, mean_noise = X.mean(axis=1), res.noise.mean(axis=1)
    S = res.noise.shape[1]
    power, noise = 0.0, 0.0
    for i, j in pairs:
        if j is None:
            D, v = X[:, i] - mean_X, res.noise[:, i] * (1.0 - 2.0 / S) + mean_noise / S
        else:
            D, v = 0.5 * (X[:, i] - X[:, j]), 0.25 * (res.noise[:, i] + res.noise[:, j])
        power = power + 2.0 * (D.real**2 + D.imag**2) / float(n1 * n2) ** 2
        noise = noise + v
    folded = fold(power / len(pairs))
    expected = (noise / len(pairs))[:, None, None] * multiplicity((n1, n2))
    with np.errstate(invalid="ignore", divide="ignore"):
        return folded, np.where(expected > 0, folded / expected, 0.0)


def _between_modes(folded: np.ndarray, snr: np.ndarray, lead_power: float, fraction: float, min_snr: float) -> tuple:
    """Dominant modes of a between-slice spectrum: significant and >= fraction x the reference slice's
    leading power (a difference as strong as a dominant mode of the slice itself), strongest first."""
    mask = (snr >= min_snr) & (folded >= fraction * lead_power) & (folded > 0)
    mask[0, 0] = False
    k1, k2 = np.nonzero(mask)
    order = np.argsort(-folded[k1, k2], kind="stable")
    return tuple((int(a), int(b)) for a, b in zip(k1[order], k2[order]))


def read_labels(layout: Layout, results: dict, fraction: float, min_snr: float) -> list:
    """Per frame of a chunk: (label, slice read, deciding modes, dominant modes of the reference slice, lead snr).

    The rules read the reference slice, the duct's cross-section, and (3D) the differences between
    the reference plane's slices (`between_spectrum`); a label decided by those differences names the
    compared slices joined by "+"."""
    plane, i = _locate(layout, layout.reference)
    ref = results[plane]
    cross = _locate(layout, layout.cross) if layout.cross else None
    between = between_spectrum(layout, plane, ref)
    names = "+".join(s.name for s in layout.slices_of(plane)) if between is not None else None
    out = []
    for f in range(ref.folded.shape[0]):
        modes = dominant_modes(ref.folded[f, i], ref.snr[f, i], fraction, min_snr)
        cross_modes = between_modes = ()
        if cross:
            c = results[cross[0]]
            cross_modes = dominant_modes(c.folded[f, cross[1]], c.snr[f, cross[1]], fraction, min_snr)
        if between is not None and modes:
            between_modes = _between_modes(between[0][f], between[1][f], float(ref.folded[f, i][modes[0]]),
                                           fraction, min_snr)
        reading = Reading(layout.reference, modes, layout.cross, cross_modes, names, between_modes)
        label, read, deciding = classify(reading)
        if label == "asymmetric wave" and reading.lead != (1, 1):
            read = names
        lead_snr = float(ref.snr[f, i][modes[0]]) if modes else float(ref.snr[f, i].max())
        out.append((label, read, deciding, modes, lead_snr))
    return out


# --- the analysis of a run directory ------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class Options:
    """Parameters of `granpois spectrum` (see the command's --help)."""

    t_from: float | None = None
    t_to: float | None = None
    at: tuple = ()
    grid: tuple = ()
    slices: tuple = ()
    wall_span: str = "centres"
    top: int = DEFAULT_TOP
    peak_fraction: float = DEFAULT_PEAK_FRACTION
    min_snr: float = DEFAULT_MIN_SNR
    chunk_frames: int | None = None

    def check(self) -> None:
        if self.t_from is not None and self.t_to is not None and self.t_from > self.t_to:
            raise ConfigError(f"--from {self.t_from:g} --to {self.t_to:g}: the window ends before it starts")
        if self.top < 1:
            raise ConfigError(f"--top {self.top}: need at least 1 mode per slice")
        if not 0.0 < self.peak_fraction <= 1.0:
            raise ConfigError(f"--peak-fraction {self.peak_fraction:g}: must be in (0, 1]")
        if not self.min_snr > 0.0:
            raise ConfigError(f"--min-snr {self.min_snr:g}: must be > 0")
        if self.chunk_frames is not None and self.chunk_frames < 1:
            raise ConfigError(f"chunk_frames {self.chunk_frames}: must be >= 1")


def _at_frames(times: np.ndarray, all_times: np.ndarray, at: tuple) -> dict:
    """Frame index (into `times`) of each --at T: the nearest analysed frame, within half a frame interval."""
    tol = 0.5 * float(np.median(np.diff(all_times))) if len(all_times) > 1 else 0.0
    out = {}
    for t in at:
        j = int(np.argmin(np.abs(times - t)))
        if abs(times[j] - t) > tol + 1e-9 * max(1.0, abs(t)):
            raise ConfigError(f"--at {t:g}: no analysed frame near it (frames in the window run from "
                              f"t = {times[0]:.6g} to {times[-1]:.6g})")
        out.setdefault(j, []).append(t)
    return out


def _frame_window(run, options: Options) -> tuple:
    if run.n_frames == 0:
        raise RunDirError(f"{run.path}: holds no frames yet; nothing to analyse")
    i0, i1 = run.window(options.t_from, options.t_to)
    if i1 <= i0:
        lo = "-inf" if options.t_from is None else f"{options.t_from:g}"
        hi = "inf" if options.t_to is None else f"{options.t_to:g}"
        raise ConfigError(f"--from/--to: no frames in [{lo}, {hi}]; the run has frames from "
                          f"t = {run.times[0]:.6g} to {run.times[-1]:.6g}")
    return i0, i1


class _Writer:
    """The CSV outputs, streamed to temporary files and moved into place when the analysis is complete."""

    def __init__(self, run_dir: Path, layout: Layout, options: Options):
        self.paths = {name: run_dir / f"spectrum_{name}.csv" for name in ("modes", "keymodes", "labels")}
        units = "d^-4 (2D: density in d^-2)" if layout.dim == 2 else "d^-6 (3D: density in d^-3)"
        common = [f"power: {NORMALISATION}; units {units}",
                  "k1, k2: integer wave numbers along the slice's two axes (xy: k_x, k_y; xz: k_x, k_z; "
                  "yz: k_y, k_z); slices in spectrum_summary.toml"]
        noise = (f"snr: power / shot-noise power of the same particles placed uniformly at random; primary = 1 if "
                 f"snr >= {options.min_snr:g} and power >= {options.peak_fraction:g} x the rank-1 power")
        heads = {
            "modes": (["granpois spectrum: leading Fourier modes of the number density, per slice and frame",
                       *common, noise],
                      ["time", "slice", "rank", "k1", "k2", "power", "relative_power", "snr", "primary"]),
            "keymodes": (["granpois spectrum: folded power in the key modes per slice and frame "
                          "(nan: the grid has no such mode)", *common,
                          "n_particles: centres in the slice; mean_density in d^-2 (2D) or d^-3 (3D); "
                          "shot_noise: expected power per FFT cell of randomly placed particles"],
                         ["time", "slice", "n_particles", "mean_density", "shot_noise"]
                         + [f"P_{a}_{b}" for a, b in KEY_MODES]),
            "labels": ([f"granpois spectrum: pattern label per frame. Note: {HEURISTIC}",
                        "slice: the slice whose modes decided; deciding_modes: (k1,k2) the matching rule "
                        "used; dominant_modes: all dominant modes of the reference slice, strongest first",
                        "lead_snr: significance (snr) of the strongest dominant mode; if none, the largest "
                        "snr of any mode"],
                       ["time", "label", "slice", "deciding_modes", "dominant_modes", "lead_snr"]),
        }
        self.tables = {}
        try:
            for name, (comments, columns) in heads.items():
                self.tables[name] = output.StreamedTable(self.paths[name], comments, columns)
        except BaseException:
            self.abort()
            raise

    def chunk(self, layout: Layout, times: np.ndarray, results: dict, labels: list, options: Options) -> None:
        for plane in layout.planes:
            res, slices = results[plane], layout.slices_of(plane)
            lm = leading_modes(res.folded, res.snr, options.top, options.peak_fraction, options.min_snr)
            m1, m2 = res.folded.shape[-2:]
            volume = layout.cell_volume(plane)
            n_cells = layout.cells[plane][0] * layout.cells[plane][1]
            for f, t in enumerate(times):
                for i, s in enumerate(slices):
                    for r in range(lm["k1"].shape[-1]):
                        self.tables["modes"].write([f"{t:.12g}", s.name, r + 1, lm["k1"][f, i, r], lm["k2"][f, i, r],
                                                    f"{lm['power'][f, i, r]:.6e}", f"{lm['relative'][f, i, r]:.4f}",
                                                    f"{lm['snr'][f, i, r]:.4g}", int(lm["primary"][f, i, r])])
                    key = [f"{res.folded[f, i, a, b]:.6e}" if a < m1 and b < m2 else "nan" for a, b in KEY_MODES]
                    self.tables["keymodes"].write([f"{t:.12g}", s.name, int(res.n_particles[f, i]),
                                                   f"{res.n_particles[f, i] / (volume * n_cells):.6g}",
                                                   f"{res.noise[f, i]:.6e}", *key])
        for t, (label, read, deciding, modes, lead_snr) in zip(times, labels):
            self.tables["labels"].write([f"{t:.12g}", label, read, format_modes(deciding), format_modes(modes),
                                         f"{lead_snr:.4g}"])

    def commit(self) -> None:
        for table in self.tables.values():
            table.commit()

    def abort(self) -> None:
        for table in self.tables.values():
            table.abort()


def _write_h5(path: Path, layout: Layout, snapshots: list, command: str) -> None:
    """spectrum.h5: per --at frame and slice the density, counts, full and folded spectra (written to a
    temporary file beside it and moved into place)."""
    tmp = files.temporary_name(path)
    try:
        _write_h5_file(tmp, layout, snapshots, command)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _write_h5_file(tmp: Path, layout: Layout, snapshots: list, command: str) -> None:
    import h5py

    from .. import __version__

    with h5py.File(tmp, "w", locking=False) as f:
        f.attrs.update({"schema": "granpois-spectrum", "schema_version": 1, "granpois_version": __version__,
                        "command": command, "deposition": DEPOSITION, "normalisation": NORMALISATION,
                        "note": HEURISTIC, "wall_span": layout.wall_span})
        for s in layout.slices:
            g = f.create_group(f"slices/{s.name}")
            (a1, a2), (n1, n2) = s.axes, s.cells
            g.attrs.update({"plane": s.plane, "axes": [AXIS_NAMES[a1], AXIS_NAMES[a2]],
                            "normal": AXIS_NAMES[s.normal] if s.normal is not None else "",
                            "bin": s.bin, "n_bins": s.n_bins, "lo": s.lo, "hi": s.hi,
                            "cell_volume": layout.cell_volume(s.plane)})
            g["edges1"] = np.linspace(*layout.span[a1], n1 + 1)
            g["edges2"] = np.linspace(*layout.span[a2], n2 + 1)
            g["k1"] = np.fft.fftshift(wave_numbers(n1))  # power[i, j] is the mode (k1[i], k2[j])
            g["k2"] = np.fft.fftshift(wave_numbers(n2))
            g["k1_folded"] = np.arange(n1 // 2 + 1)
            g["k2_folded"] = np.arange(n2 // 2 + 1)
        for j, snap in enumerate(snapshots):
            g = f.create_group(f"frames/{j}")
            g.attrs.update({"time": snap["time"], "frame": snap["frame"], "requested": snap["requested"],
                            "label": snap["label"], "label_slice": snap["read"],
                            "deciding_modes": format_modes(snap["deciding"])})
            for name, fields in snap["slices"].items():
                h = g.create_group(name)
                h["counts"] = fields["counts"].astype(np.int64)
                h["density"] = fields["density"]
                h["power"] = np.fft.fftshift(fields["power"])
                h["power_folded"] = fields["folded"]
                h["snr_folded"] = fields["snr"]


def _summary(layout: Layout, run, options: Options, command: str, window: tuple, counts: dict, outputs: dict) -> dict:
    i0, i1 = window
    grids = {}
    for plane in layout.planes:
        (a1, a2), (n1, n2) = PLANE_AXES[plane], layout.cells[plane]
        grids[plane] = {"axes": [AXIS_NAMES[a1], AXIS_NAMES[a2]], "cells": [n1, n2],
                        "span1": list(layout.span[a1]), "span2": list(layout.span[a2]),
                        "cell_size": [(layout.span[a1][1] - layout.span[a1][0]) / n1,
                                      (layout.span[a2][1] - layout.span[a2][0]) / n2],
                        "cell_volume": layout.cell_volume(plane)}
    slices = []
    for s in layout.slices:
        entry = {"name": s.name, "plane": s.plane, "axes": [AXIS_NAMES[a] for a in s.axes]}
        if s.normal is not None:
            entry.update({"normal": AXIS_NAMES[s.normal], "bin": s.bin, "n_bins": s.n_bins, "lo": s.lo, "hi": s.hi,
                          "width": s.width, "width_in_eq_2_22": bool(1.0 - 1e-9 <= s.width <= 2.0 + 1e-9)})
        slices.append(entry)
    opts = {"wall_span": options.wall_span, "top": options.top, "peak_fraction": options.peak_fraction,
            "min_snr": options.min_snr, "grid": list(options.grid), "slices": list(options.slices),
            "at": list(options.at)}
    if options.t_from is not None:
        opts["from"] = options.t_from
    if options.t_to is not None:
        opts["to"] = options.t_to
    return {
        "spectrum": {**output.provenance(command, run, [*outputs.values(), "spectrum_summary.toml"]),
                     "geometry": run.geometry, "dim": run.dim, "n_particles": run.n, "box": list(layout.edges),
                     "frames": i1 - i0, "first_time": float(run.times[i0]), "last_time": float(run.times[i1 - 1]),
                     "deposition": DEPOSITION, "normalisation": NORMALISATION,
                     "wall_span": f"{layout.wall_span}: walled axes gridded over "
                                  + ("[d/2, W - d/2], where particle centres can be" if layout.wall_span == "centres"
                                     else "[0, W], wall to wall"),
                     "significance": "folded power / folded shot noise (2 N_s / (v N1 N2)^2 per FFT cell)",
                     "label_slice": layout.reference, "label_cross_slice": layout.cross or "", "note": HEURISTIC},
        "options": opts,
        "grid": grids,
        "slices": slices,
        "label_counts": {label: counts.get(label, 0) for label in LABELS},
        "rules": [{"label": r.label, "reads": r.reads} for r in RULES],
        "outputs": {k: str(v) for k, v in outputs.items()},
    }


def run_spectrum(run_dir, options: Options = Options(), command: str = "granpois spectrum", out_dir=None) -> dict:
    """Analyse a run directory and return the summary.

    Writes spectrum_{modes,keymodes,labels}.csv, spectrum_summary.toml (and spectrum.h5 for --at) into
    out_dir (default: the run directory); raises RunDirError for an unusable run directory, ConfigError
    for bad options.
    """
    import h5py

    from .frames import open_run, read_rows

    options.check()
    run = open_run(run_dir)
    i0, i1 = _frame_window(run, options)
    layout = make_layout(run.edges, run.walls, run.geometry, options.grid, options.slices, options.wall_span)
    at = _at_frames(run.times[i0:i1], run.times, tuple(options.at))
    k = options.chunk_frames or max(1, CHUNK_BYTES // (8 * run.n * run.dim))
    out = Path(out_dir) if out_dir is not None else run.dir  # where the tables go
    writer = _Writer(out, layout, options)
    counts, snapshots = {}, []
    try:
        with h5py.File(run.path, "r", locking=False) as f:
            positions = f["particles/all/position/value"]
            for start in range(i0, i1, k):
                stop = min(start + k, i1)
                times = run.times[start:stop]
                results = analyse_positions(layout, np.asarray(read_rows(positions, start, stop, run.times),
                                                               dtype=np.float64))
                labels = read_labels(layout, results, options.peak_fraction, options.min_snr)
                writer.chunk(layout, times, results, labels, options)
                for label, *_ in labels:
                    counts[label] = counts.get(label, 0) + 1
                for j in range(start - i0, stop - i0):
                    if j in at:
                        snapshots.append(_snapshot(layout, results, j - (start - i0), j + i0, times, at[j], labels))
        outputs = {name: p.name for name, p in writer.paths.items()}
        if snapshots:
            _write_h5(out / "spectrum.h5", layout, snapshots, command)
            outputs["fields"] = "spectrum.h5"
        writer.commit()
    except BaseException:
        writer.abort()
        raise
    summary = output.clean(_summary(layout, run, options, command, (i0, i1), counts, outputs))
    output.write_all(out, {"spectrum_summary.toml": output.toml_text(summary)})
    return summary


def _snapshot(layout: Layout, results: dict, f: int, frame: int, times, requested: list, labels: list) -> dict:
    label, read, deciding, _, _ = labels[f]
    fields = {}
    for plane in layout.planes:
        res = results[plane]
        for i, s in enumerate(layout.slices_of(plane)):
            fields[s.name] = {"counts": res.counts[f, i], "density": res.density[f, i], "power": res.power[f, i],
                              "folded": res.folded[f, i], "snr": res.snr[f, i]}
    return {"time": float(times[f]), "frame": frame, "requested": list(requested), "label": label, "read": read,
            "deciding": deciding, "slices": fields}
