"""The `granpois vdf` analysis: options, the two passes over the window's frames, the result."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ...errors import ConfigError
from .. import profiles, stats
from ..binning import AXIS_NAMES, BinGrid, requested_grid
from ..frames import RunInfo, iter_frames, open_run
from .bins import select_bins
from .moments import FluctuationPass, density, histogram_edges, moments
from .peaks import find_peaks
from .tails import METHODS, SIDES, not_estimated, tail_fits

MIN_SAMPLES = 100  # a chosen bin with fewer samples (particle-frames) in the window is an error
MAX_BLOCKS = 256  # moment blocks; longer blocks (multiples of bin's) beyond this
MAX_GROUPS = 32  # jackknife groups of blocks for histograms, tail fits and peaks
HIST_BYTES = 64 * 2**20  # per-group histograms of the chosen bins
MAX_HIST_BINS = 20000


@dataclasses.dataclass(frozen=True)
class VdfOptions:
    """Options of `granpois vdf` (see the CLI help); validate() raises ConfigError on a bad one."""

    bins: tuple | None = None  # chosen bins: names / 1-based labels, ("all",); None: the default set
    nbins: tuple | None = None  # the bin grid, --bins as in bin (None: eq. 2.22)
    t_from: float | None = None
    t_to: float | None = None
    fluct: str = "mean"
    block: int | None = None
    c_range: float = 10.0  # histogram over [-c_range, c_range]
    width: float = 0.1  # histogram bin width in c
    threshold: float = 1.0  # tails: |c| > threshold
    min_count: int = 10  # counts a histogram bin needs to count as a tail point
    peak_smooth: float = 0.1  # Gaussian kernel s.d. (in c) for finding peaks; 0 = none
    peak_sigma: float = 5.0  # significance of the dip between two peaks for "bimodal"
    chunk_frames: int | None = None

    def bin_options(self) -> profiles.BinOptions:
        return profiles.BinOptions(bins=self.nbins, t_from=self.t_from, t_to=self.t_to, fluct=self.fluct,
                                   block=self.block, chunk_frames=self.chunk_frames)

    def validate(self) -> None:
        self.bin_options().validate()
        if not (self.c_range > 0 and math.isfinite(self.c_range)):
            raise ConfigError(f"--range {self.c_range:g}: must be > 0")
        if not (self.width > 0 and math.isfinite(self.width)):
            raise ConfigError(f"--width {self.width:g}: must be > 0")
        if 2 * self.c_range / self.width > MAX_HIST_BINS:
            raise ConfigError(f"--range {self.c_range:g} --width {self.width:g}: {2 * self.c_range / self.width:.0f} "
                              f"histogram bins; at most {MAX_HIST_BINS}")
        if not 0 <= self.threshold < self.c_range:
            raise ConfigError(f"--threshold {self.threshold:g}: must be >= 0 and below --range {self.c_range:g}")
        if self.min_count < 1:
            raise ConfigError(f"--min-count {self.min_count}: must be >= 1")
        if not self.peak_smooth >= 0:
            raise ConfigError(f"--peak-smooth {self.peak_smooth:g}: must be >= 0 (0 = no smoothing)")
        if not self.peak_sigma > 0:
            raise ConfigError(f"--peak-sigma {self.peak_sigma:g}: must be > 0")


@dataclasses.dataclass
class VdfResult:
    """Everything `granpois vdf` computes; `write()` puts it into the run directory."""

    run: RunInfo
    grid: BinGrid
    options: VdfOptions
    window: dict
    block: dict
    chosen: list  # dicts: label, flat, index, names
    edges: np.ndarray  # histogram edges in c
    hist: np.ndarray  # (1 + G, chosen, dim, hist bins) counts: totals, then the delete-one-group ones
    outside: np.ndarray  # (chosen, dim) samples beyond the histogram range
    sigma_used: np.ndarray  # (dim, nb) sigma that normalised c
    samples: np.ndarray  # (nb,) samples per bin
    moments: dict  # sigma, skewness, kurtosis -> (dim, nb)
    errors: dict  # the same -> (dim, nb) standard errors
    n_eff: np.ndarray  # (dim, nb) effective independent samples (from the blocking of sigma^2)
    tails: list  # dicts: bin, index, component, side, method + fit
    peaks: dict  # label -> component -> find_peaks result
    notes: list
    warnings: list

    @property
    def components(self) -> tuple:
        return AXIS_NAMES[: self.run.dim]

    @property
    def width(self) -> float:
        return float(self.edges[-1] - self.edges[0]) / (len(self.edges) - 1)

    def P(self, slot: int):
        """Density P (dim, hist bins) of c in a chosen bin (unit area over the histogram), its Poisson
        error and its block-jackknife error (nan with fewer than 2 groups)."""
        P, P_err = density(self.hist[:, slot], self.width)
        return P[0], P_err[0], stats.jackknife_se(P) if len(P) > 2 else np.full(P[0].shape, np.nan)


def _bin_pass(run: RunInfo, grid: BinGrid, i0: int, i1: int, bopts, chunk_frames) -> profiles.Accumulator:
    """Pass 1: bin's per-sub-block sums over frames i0 <= i < i1."""
    acc = profiles.Accumulator(run, grid, i0, i1, bopts)
    for chunk in iter_frames(run, i0, i1, chunk_frames=chunk_frames):
        acc.add(chunk)
    return acc


def _shape(grid: BinGrid) -> str:
    return " x ".join(f"{n} bins along {a}" for n, a in zip(grid.shape, grid.names)) if grid.axes else "1 bin"


def _coarser_grid(grid: BinGrid, count: np.ndarray, walls: bool) -> BinGrid | None:
    """The finest grid coarser than `grid` (its bin counts divided by 2, 3, ...) whose default named bins
    hold >= MIN_SAMPLES samples each, estimated from the samples per bin of `grid` (count, (n_bins,))
    placed at its bin centres; None if the named bins of `grid` already hold enough, or no coarser grid
    has them."""
    if min(count[c["flat"]] for c in select_bins(grid, None, walls)) >= MIN_SAMPLES or not grid.axes:
        return None
    coords = grid.coords()
    centres = np.zeros((grid.n_bins, grid.dim))
    for a in grid.axes:
        centres[:, a] = coords[AXIS_NAMES[a]]
    tried = set()
    for divisor in range(2, max(grid.counts) + 1):
        counts = tuple(max(1, n // divisor) for n in grid.counts)
        if counts in tried:
            continue
        tried.add(counts)
        new = BinGrid(grid.edges, grid.axes, counts)
        merged = np.bincount(new.assign(centres), weights=count, minlength=new.n_bins)
        if min(merged[c["flat"]] for c in select_bins(new, None, walls)) >= MIN_SAMPLES:
            return new
    return None


def _not_estimable(samples: int, sigma: np.ndarray, span: str) -> str | None:
    """Why a chosen bin's distribution cannot be estimated (None if it can): no samples, fewer than
    MIN_SAMPLES, or a velocity component without spread."""
    if samples == 0:
        return f"no particles in the window {span} (choose other --pick or a coarser --bins)"
    if samples < MIN_SAMPLES:
        return (f"only {samples} samples (particle-frames) in the window {span}; a distribution needs >= "
                f"{MIN_SAMPLES} (widen the window, use a coarser --bins or choose other --pick)")
    if not np.all(sigma > 0):
        bad = ", ".join("u_" + a for a, s in zip(AXIS_NAMES, sigma) if not s > 0)
        return f"{bad} is the same in every sample (sigma = 0): its distribution of u / sigma is undefined"
    return None


def compute(run_dir, opts: VdfOptions = VdfOptions()) -> VdfResult:
    """Run the vdf analysis on a run directory; ConfigError for bad options or window. A chosen bin whose
    distribution cannot be estimated (too few samples, no spread) gets "not_estimated" (the reason) in
    its `chosen` entry, tails and peaks of status/kind "not estimated", and a warning; with the default
    grid and bins, a coarser grid is used first if the named bins hold too few samples."""
    opts.validate()
    run = run_dir if isinstance(run_dir, RunInfo) else open_run(run_dir)
    bopts = opts.bin_options()
    grid = requested_grid(run, opts.nbins)
    chosen = select_bins(grid, opts.bins, any(run.walls))
    i0, i1, window = profiles.time_window(run, bopts, profiles.read_energy(run))
    notes, warnings = [], []
    if "warning" in window["rule"]:
        warnings.append(window["rule"].split("; warning: ")[1])
    dim = run.dim

    # pass 1: bin's sums -> U, sigma and the block length; by default, a coarser grid if the named bins
    # of the default one hold too few samples (a short or dilute run)
    acc = _bin_pass(run, grid, i0, i1, bopts, opts.chunk_frames)
    if opts.nbins is None and opts.bins is None:
        coarser = _coarser_grid(grid, acc.sums["c"].sum(axis=0), any(run.walls))
        if coarser is not None:
            notes.append(f"the default grid ({_shape(grid)}) leaves a named bin with fewer than {MIN_SAMPLES} "
                         f"samples in the window; vdf uses {_shape(coarser)} instead (--bins sets the grid)")
            grid = coarser
            bopts = dataclasses.replace(bopts, bins=grid.counts)
            chosen = select_bins(grid, None, any(run.walls))
            acc = _bin_pass(run, grid, i0, i1, bopts, opts.chunk_frames)
    nb = grid.n_bins
    m, block_report, block_warn = profiles.choose_block(acc, grid, dim, bopts)
    warnings += block_warn
    tot = {k: v.sum(axis=0) for k, v in acc.sums.items()}
    count = tot["c"]
    with np.errstate(invalid="ignore", divide="ignore"):
        U = np.where(count > 0, tot["s1"] / np.where(count > 0, count, 1.0), 0.0)  # (dim, nb)
        m2 = tot["s2"] - (tot["inst"] if opts.fluct == "instant" else tot["s1"] * U)
        m2 = np.where(m2 > 1e-12 * tot["s2"], m2, 0.0)  # round-off of a constant velocity is no spread
        sigma = np.where(count > 1, np.sqrt(np.maximum(m2, 0.0) / (count - 1)), 0.0)
    coords = grid.coords()
    span = f"t = {window['t_from']:.6g} .. {window['t_to']:.6g}"
    for c in chosen:
        reason = _not_estimable(int(count[c["flat"]]), sigma[:, c["flat"]], span)
        if reason:
            c["not_estimated"] = reason
            where = f"{c['label']} (bin {c['index']}, " + ", ".join(f"{a} = {coords[a][c['flat']]:.4g}" for a in coords) + ")"
            warnings.append(f"bin {where} is not estimated: {reason}")

    # blocks: bin's (B = m x base frames), merged if there are more than MAX_BLOCKS; groups of blocks
    # for the histogram jackknife, as many as memory allows up to MAX_GROUPS
    F = acc.n_frames
    B = m * acc.base
    merged = 1
    if F // B > MAX_BLOCKS:
        merged = math.ceil((F // B) / MAX_BLOCKS)
        B *= merged
    n_blocks = max(1, F // B)
    edges = histogram_edges(opts.c_range, opts.width)
    per_group = len(chosen) * dim * (len(edges) - 1) * 8
    n_groups = max(1, min(n_blocks, MAX_GROUPS, HIST_BYTES // per_group))
    frame_dt = float(np.median(np.diff(run.times[i0:i1])))
    block = {"frames": B, "time": float(f"{B * frame_dt:.12g}"), "n_blocks": n_blocks,
             "bin_block_frames": m * acc.base, "merged": merged, "histogram_groups": n_groups, **block_report}
    if n_blocks < 2:
        warnings.append(f"the window holds a single block of {B} frames: errors are nan (moments) or the fits' own")
    elif n_groups < 8:
        notes.append(f"histogram, tail and peak errors from a jackknife over only {n_groups} block groups: rough")

    # pass 2: fluctuations
    fp = FluctuationPass(run, grid, i0, B, n_blocks, n_groups, U, sigma, chosen, edges, opts.fluct)
    for chunk in iter_frames(run, i0, i1, chunk_frames=opts.chunk_frames):
        fp.add(chunk)

    th = moments(stats.delete_one(fp.power))
    spread = sigma > 0
    values = {k: np.where(spread, th[k][0], np.nan) for k in ("sigma", "skewness", "kurtosis")}
    errors = {k: np.where(spread, stats.jackknife_se(th[k]), np.nan) for k in ("sigma", "skewness", "kurtosis")}
    with np.errstate(invalid="ignore", divide="ignore"):
        n_eff = count[None, :] / np.maximum(stats.jackknife_se(th["var"]) ** 2 / th["var_naive"][0], 1.0)
    thin = int(np.sum(count < MIN_SAMPLES))
    if thin:
        notes.append(f"{thin} of {nb} bins hold fewer than {MIN_SAMPLES} samples in the window: their moments "
                     "(vdf_moments.csv) are rough or nan")

    hist = stats.delete_one(fp.hist) if n_groups > 1 else fp.hist
    outside = fp.below + fp.above
    tails, peaks = [], {}
    centres = 0.5 * (edges[1:] + edges[:-1])
    for slot, c in enumerate(chosen):
        peaks[c["label"]] = {}
        if "not_estimated" in c:
            for comp in AXIS_NAMES[:dim]:
                tails += [{"bin": c["label"], "index": c["index"], "component": comp, "side": side, "method": method,
                           **not_estimated(c["not_estimated"])} for side in SIDES for method in METHODS]
                peaks[c["label"]][comp] = {"kind": "not estimated", "note": c["not_estimated"]}
            continue
        frac = outside[slot] / count[c["flat"]]
        for a, comp in enumerate(AXIS_NAMES[:dim]):
            if frac[a] > 0:
                warnings.append(f"bin {c['label']}: a fraction {frac[a]:.2g} of u_{comp}/sigma lies beyond the "
                                f"histogram range |c| <= {edges[-1]:g} (left out of P and the tail fits): widen --range")
            loo = hist[:, slot, a]
            for side in SIDES:
                for method, fit in zip(METHODS, tail_fits(edges, loo, opts.threshold, opts.min_count, side)):
                    tails.append({"bin": c["label"], "index": c["index"], "component": comp, "side": side,
                                  "method": method, **fit})
            pk = find_peaks(centres, loo, opts.width, opts.peak_smooth, opts.peak_sigma)
            if "c" in pk:
                pk["u"] = [x * float(sigma[a, c["flat"]]) for x in pk["c"]]
            peaks[c["label"]][comp] = pk
    return VdfResult(run, grid, opts, window, block, chosen, edges, hist, outside, sigma, count, values, errors,
                     n_eff, tails, peaks, notes, warnings)
