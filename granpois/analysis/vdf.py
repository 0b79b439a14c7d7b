"""`granpois vdf`: velocity distribution functions per bin, their moments, tails and peaks (thesis §3.3, §5.2).

Methods, conventions and the rules behind every number: docs/VDF.md. In short, two passes over the
window's frames, each streamed in chunks (frames.iter_frames), so memory does not grow with the run:

1. the bin pass of `granpois bin` (profiles.Accumulator: the same bins, window and fluctuation
   options): per-bin count, sum v and sum v^2 per sub-block. They give the bin mean U (--fluct mean),
   the spread sigma_i of every bin and component, and the block length by bin's blocking rule
   (profiles.choose_block);
2. the fluctuation pass: u = v - U (or minus the frame's own bin mean, --fluct instant); per block of
   B frames the power sums sum u^k, k = 0..4, of every bin and component (moments and their
   block-jackknife errors), and for the chosen bins the histogram of c = u_i / sigma_i on a fixed grid,
   kept per group of consecutive blocks (the jackknife of the histogram, tail fits and peaks).

Shapes: power sums (blocks, 5, dim, n_bins); histograms (groups, chosen, dim, hist bins); per-bin
arrays (dim, n_bins). Bins are flat indices in BinGrid order (y slowest, z fastest); labels are 1-based
("7", or "IY:IZ" in a y-z grid), as `--pick` takes them. Everything is vectorised with np.bincount.

Moments (eqs. 3.5-3.6) over the m samples (particle-frames) of a bin: sigma^2 = sum (u - <u>)^2 / (m - 1),
skewness = sum (u - <u>)^3 / ((m - 1) sigma^3), kurtosis = sum (u - <u>)^4 / ((m - 1) sigma^4) (3 for a
Gaussian). Tails: P(c) = C exp(-gamma |c|^alpha) beyond |c| = threshold, left and right separately, by
the double-logarithm method (straight line of ln(-ln(P/C)) against ln|c|, C chosen to make it
straightest) and by a direct Poisson maximum-likelihood fit of the histogram counts; both refitted
with each block group left out for their errors.
"""

from __future__ import annotations

import dataclasses
import math
import re
import shlex
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from . import profiles
from .binning import AXIS_NAMES, BinGrid, make_grid, per_frame_sums
from .frames import RunInfo, iter_frames, open_run

MIN_SAMPLES = 100  # a chosen bin with fewer samples (particle-frames) in the window is an error
MAX_BLOCKS = 256  # moment blocks; longer blocks (multiples of bin's) beyond this
MAX_GROUPS = 32  # jackknife groups of blocks for histograms, tail fits and peaks
HIST_BYTES = 64 * 2**20  # per-group histograms of the chosen bins
MIN_FIT_POINTS = 4  # histogram bins with >= min_count counts a tail needs (3 parameters + 1)
PEAK_RANGE = 4.0  # peaks are looked for in |c| <= PEAK_RANGE
MAX_HIST_BINS = 20000
SIDES = ("left", "right")
METHODS = ("double_log", "direct")
PARAMS = ("alpha", "gamma", "C")
OUTPUT_FIXED = ("vdf_moments.csv", "vdf_tails.csv", "vdf_summary.toml")
NAMES_LINE = ("wall", "intermediate", "centre")
NAMES_GRID = ("wall", "intermediate", "centre", "corner", "wall-centre")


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


# --- which bins --------------------------------------------------------------------------------
def _middle(n: int) -> int:
    """0-based centre bin: 1-based (n + 1) // 2 (bin 25 of 50, thesis §5.2)."""
    return (n - 1) // 2


def _between(n: int) -> int:
    """0-based intermediate bin: 1-based centre // 2 (bin 12 of 50, thesis Figs. 5.3, 5.5)."""
    return max(1, (_middle(n) + 1) // 2) - 1


def named_bins(grid: BinGrid) -> dict:
    """Name -> flat bin index. Along y: wall (bin 1, y = 0), intermediate, centre. In a y-z grid (duct):
    wall (the y = 0 wall at mid-depth), intermediate (on the diagonal), centre, corner (1, 1) and
    wall-centre (the z = 0 wall at mid-width: thesis Fig. 5.6's wall bin (25, 1))."""
    shape = grid.shape
    if len(shape) == 1:
        n = shape[0]
        return {"wall": 0, "intermediate": _between(n), "centre": _middle(n)}
    ny, nz = shape
    flat = lambda iy, iz: iy * nz + iz  # noqa: E731
    return {"wall": flat(0, _middle(nz)), "intermediate": flat(_between(ny), _between(nz)),
            "centre": flat(_middle(ny), _middle(nz)), "corner": flat(0, 0), "wall-centre": flat(_middle(ny), 0)}


def index_label(grid: BinGrid, flat: int) -> str:
    """1-based label of a bin: "7" along y, "IY:IZ" in a y-z grid."""
    if len(grid.shape) == 1:
        return str(flat + 1)
    iy, iz = divmod(int(flat), grid.shape[1])
    return f"{iy + 1}:{iz + 1}"


def _parse_index(grid: BinGrid, token: str) -> int:
    shape = grid.shape
    parts = token.split(":")
    where = " x ".join(f"{n} along {a}" for n, a in zip(shape, grid.names))
    if len(parts) != len(shape):
        form = "I (1-based)" if len(shape) == 1 else "IY:IZ (1-based)"
        raise ConfigError(f"--pick {token}: this grid ({where}) takes a bin as {form}")
    idx = [int(p) for p in parts]
    for i, n, a in zip(idx, shape, grid.names):
        if not 1 <= i <= n:
            raise ConfigError(f"--pick {token}: the grid has {n} bins along {a} (1..{n})")
    return int(np.ravel_multi_index(tuple(i - 1 for i in idx), shape))


def select_bins(grid: BinGrid, spec: tuple | None, walls: bool) -> list:
    """The chosen bins, in order, without repeats: dicts with label (file name part), flat, index
    (1-based label) and names (every bin name that is this bin). ConfigError for an unknown one."""
    named = named_bins(grid)
    allowed = NAMES_LINE if len(grid.shape) == 1 else NAMES_GRID
    if spec is None:
        tokens = list(allowed) if walls else ["centre"]
    elif [t.strip().lower() for t in spec] == ["all"]:
        tokens = [index_label(grid, b) for b in range(grid.n_bins)]
    else:
        tokens = [t.strip().lower().replace("_", "-") for t in spec]
    chosen, seen = [], {}
    for token in tokens:
        if token in NAMES_GRID and token not in named:
            raise ConfigError(f"--pick {token}: only in a y-z grid (duct); this grid bins {', '.join(grid.names)} "
                              f"(allowed names: {', '.join(allowed)})")
        if token in named:
            flat, label = named[token], token
        elif re.fullmatch(r"\d+(:\d+)*", token):
            flat = _parse_index(grid, token)
            label = "bin" + index_label(grid, flat).replace(":", "-")
        elif token == "all":
            raise ConfigError("--pick all: give it alone (every bin), not in a list")
        else:
            form = "I" if len(grid.shape) == 1 else "IY:IZ"
            raise ConfigError(f"--pick {token!r}: unknown bin; allowed: {', '.join(allowed)}, a 1-based index "
                              f"{form}, or all")
        if flat in seen:
            entry = chosen[seen[flat]]
            if token in named and token not in entry["names"]:
                entry["names"].append(token)
            continue
        seen[flat] = len(chosen)
        names = [token] if token in named else []
        chosen.append({"label": label, "flat": int(flat), "index": index_label(grid, flat), "names": names})
    return chosen


# --- the fluctuation pass ----------------------------------------------------------------------
class FluctuationPass:
    """Per-block power sums of u over every bin and per-group histograms of c = u/sigma over the chosen bins."""

    def __init__(self, run: RunInfo, grid: BinGrid, i0: int, block: int, n_blocks: int, n_groups: int,
                 U: np.ndarray, sigma: np.ndarray, chosen: list, edges: np.ndarray, fluct: str):
        dim, nb = run.dim, grid.n_bins
        self.grid, self.i0, self.block, self.n_blocks, self.n_groups, self.fluct = grid, i0, block, n_blocks, n_groups, fluct
        self.U_rows = np.ascontiguousarray(U.T)  # (nb, dim): U[:, b] of bin b
        self.inv_sigma = np.where(sigma > 0, 1.0 / np.where(sigma > 0, sigma, 1.0), 0.0)  # (dim, nb)
        self.lo, self.nh = float(edges[0]), len(edges) - 1
        self.w = float(edges[-1] - edges[0]) / self.nh
        k = len(chosen)
        self.slot = np.full(nb, -1, dtype=np.int64)
        self.slot[[c["flat"] for c in chosen]] = np.arange(k)
        self.power = np.zeros((n_blocks, 5, dim, nb))
        self.hist = np.zeros((n_groups, k, dim, self.nh))
        self.below = np.zeros((k, dim))
        self.above = np.zeros((k, dim))

    def add(self, chunk) -> None:
        """Add a chunk of frames (frames.FrameChunk)."""
        grid, nb = self.grid, self.grid.n_bins
        k = len(chunk.times)
        v = np.asarray(chunk.velocity, dtype=np.float64)
        dim = v.shape[-1]
        index = grid.assign(chunk.position)  # (k, N)
        if self.fluct == "mean":
            u = v - self.U_rows[index]
        else:  # eq. 2.23: about the frame's own bin mean
            c, sums = per_frame_sums(index, nb, [v[..., a] for a in range(dim)])
            mean = np.stack(sums, axis=-1) / np.maximum(c, 1.0)[..., None]  # (k, nb, dim)
            u = v - np.take_along_axis(mean, index[..., None], axis=1)
        block = np.minimum((chunk.start - self.i0 + np.arange(k)) // self.block, self.n_blocks - 1)
        flat = (block[:, None] * nb + index).ravel()
        size = self.n_blocks * nb
        count = np.bincount(flat, minlength=size).reshape(self.n_blocks, nb)
        for a in range(dim):
            ua = np.ascontiguousarray(u[..., a]).ravel()
            self.power[:, 0, a] += count
            p = ua.copy()
            for q in range(1, 5):
                self.power[:, q, a] += np.bincount(flat, weights=p, minlength=size).reshape(self.n_blocks, nb)
                if q < 4:
                    p *= ua
        slot = self.slot[index].ravel()
        sel = slot >= 0
        if not sel.any():
            return
        slot, bins = slot[sel], index.ravel()[sel]
        kk, G, nh = self.hist.shape[1], self.n_groups, self.nh
        group = np.broadcast_to((block * G // self.n_blocks)[:, None], index.shape).ravel()[sel]
        gs = group * kk + slot
        for a in range(dim):
            c = np.ascontiguousarray(u[..., a]).ravel()[sel] * self.inv_sigma[a, bins]
            h = np.floor((c - self.lo) / self.w).astype(np.int64)
            below, above = h < 0, h >= nh
            inside = ~(below | above)
            self.hist[:, :, a] += np.bincount(gs[inside] * nh + h[inside], minlength=G * kk * nh).reshape(G, kk, nh)
            self.below[:, a] += np.bincount(slot[below], minlength=kk)
            self.above[:, a] += np.bincount(slot[above], minlength=kk)


def moments(S: np.ndarray) -> dict:
    """sigma, skewness, kurtosis (eqs. 3.5-3.6) and var = sigma^2 from power sums S (..., 5, dim, nb)
    of u^0..u^4; the sample mean <u> is re-estimated from S (so a jackknife subset is centred on its own
    mean). nan where a bin has fewer than 2 samples or no spread. var_naive: the variance of <u^2> if
    the samples were independent, for the correlation factor m / n_eff."""
    n, s1, s2, s3, s4 = (S[..., q, :, :] for q in range(5))
    with np.errstate(invalid="ignore", divide="ignore"):
        mu = s1 / n
        m2 = s2 - mu * s1
        m3 = s3 - 3 * mu * s2 + 3 * mu**2 * s1 - mu**3 * n
        m4 = s4 - 4 * mu * s3 + 6 * mu**2 * s2 - 4 * mu**3 * s1 + mu**4 * n
        ok = (n >= 2) & (m2 > 0)
        var = np.where(ok, m2 / (n - 1), np.nan)
        sigma = np.sqrt(var)
        skew = np.where(ok, m3 / ((n - 1) * var * sigma), np.nan)
        kurt = np.where(ok, m4 / ((n - 1) * var**2), np.nan)
        naive = np.where(ok, (m4 / n - (m2 / n) ** 2) / n, np.nan)
    return {"sigma": sigma, "skewness": skew, "kurtosis": kurt, "var": var, "var_naive": naive}


def leave_one_group_out(hist: np.ndarray) -> np.ndarray:
    """Totals (index 0) and the delete-one-group histograms (1..G) from per-group ones (G, ...)."""
    total = hist.sum(axis=0)
    return np.concatenate([total[None], total[None] - hist], axis=0)


# --- histograms --------------------------------------------------------------------------------
def histogram_edges(c_range: float, width: float) -> np.ndarray:
    """Edges of the c histogram: symmetric about 0, bins of `width`, covering at least [-c_range, c_range]."""
    nh = max(1, int(math.ceil(2 * c_range / width - 1e-9)))
    half = nh * width / 2
    return -half + width * np.arange(nh + 1)


def gaussian_reference(edges: np.ndarray) -> np.ndarray:
    """The unit Gaussian averaged over each histogram bin: (Phi(b) - Phi(a)) / (b - a)."""
    erf = np.frompyfunc(math.erf, 1, 1)
    cdf = 0.5 * (1.0 + erf(edges / math.sqrt(2.0)).astype(np.float64))
    return np.diff(cdf) / np.diff(edges)


def density(counts: np.ndarray, width: float):
    """P = n / (N_in width), unit area over the histogram, and its Poisson error, along the last axis."""
    norm = counts.sum(axis=-1, keepdims=True) * width
    with np.errstate(invalid="ignore", divide="ignore"):
        return counts / norm, np.sqrt(counts) / norm


# --- tail fits ---------------------------------------------------------------------------------
def tail_bins(edges: np.ndarray, counts: np.ndarray, threshold: float, side: str):
    """Histogram bins entirely beyond |c| = threshold on one side, ordered outward: |c| edges a < b and
    counts (..., bins) (any leading axes of counts are kept)."""
    eps = 1e-9 * max(1.0, threshold)
    if side == "right":
        m = edges[:-1] >= threshold - eps
        return edges[:-1][m], edges[1:][m], counts[..., m]
    m = edges[1:] <= -threshold + eps
    return -edges[1:][m][::-1], -edges[:-1][m][::-1], counts[..., m][..., ::-1]


def _not_fitted(reason: str, a, b, n) -> dict:
    return {"status": f"not fitted: {reason}", "alpha": None, "alpha_err": None, "gamma": None, "gamma_err": None,
            "C": None, "C_err": None, "c_from": float(a[0]) if len(a) else None,
            "c_to": float(b[-1]) if len(b) else None, "points": int(len(n)), "counts": int(np.sum(n)),
            "chi2_dof": None, "errors": None}


def _eligible(n: np.ndarray, min_count: int) -> int:
    """Leading (contiguous from the threshold outward) bins with at least min_count counts."""
    low = np.flatnonzero(n < min_count)
    return int(low[0]) if len(low) else len(n)


def _lines(t: np.ndarray, lnP: np.ndarray, lx: np.ndarray, n: np.ndarray):
    """Weighted straight lines y = b0 + b1 ln|c| through y = ln(t - ln P) for each trial ln C in t (T,):
    sigma_y = 1 / (sqrt(n) L), L = -ln(P/C), first from the data's L, then (3 passes) from the line's
    L, so that a point with P near C keeps its weight. Returns chi^2 (T,), b0, b1 (T,) and the normal
    matrix entries S0, S1, S2 (T,) of the last weights."""
    L = t[:, None] - lnP[None, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        y = np.log(L)
    w = n * L**2
    for _ in range(3):
        S0, S1, S2 = w.sum(axis=1), (w * lx).sum(axis=1), (w * lx * lx).sum(axis=1)
        Sy, Sxy = (w * y).sum(axis=1), (w * lx * y).sum(axis=1)
        det = S0 * S2 - S1**2
        with np.errstate(invalid="ignore", divide="ignore"):
            b0, b1 = (S2 * Sy - S1 * Sxy) / det, (S0 * Sxy - S1 * Sy) / det
        with np.errstate(over="ignore"):
            w = n * np.exp(2.0 * (b0[:, None] + b1[:, None] * lx))
    r = y - (b0[:, None] + b1[:, None] * lx)
    chi2 = (w * r * r).sum(axis=1)
    S0, S1, S2 = w.sum(axis=1), (w * lx).sum(axis=1), (w * lx * lx).sum(axis=1)
    return np.where(np.isfinite(chi2), chi2, np.inf), b0, b1, (S0, S1, S2)


def _argmin_zoom(f, lo: float, hi: float, rounds: int = 3, k: int = 17):
    """Minimum of f (vectorised) on [lo, hi]: grids of k points zoomed `rounds` times around the best,
    then the vertex of the parabola through the best three. None if the first grid's best is at an end."""
    for r in range(rounds):
        x = np.linspace(lo, hi, k)
        v = f(x)
        j = int(np.argmin(v))
        if r == 0 and j in (0, k - 1):
            return None
        j = min(max(j, 1), k - 2)
        lo, hi = x[j - 1], x[j + 1]
    (x0, x1), (v0, v1, v2) = x[j - 1:j + 1], v[j - 1:j + 2]  # a parabola through three equally spaced points
    den = v0 - 2 * v1 + v2
    return float(x1 + 0.5 * (x1 - x0) * (v0 - v2) / den) if den > 0 else float(x1)


S_GRID = np.logspace(-4, math.log10(50.0), 61)  # C / max P searched over e^S_GRID


def tail_points(n: np.ndarray, min_count: int) -> list:
    """Consecutive histogram bins (from the threshold outward) merged into points of at least min_count
    counts each: single bins where the tail is well filled, wider points further out (logarithmic-
    binning practice for tails); a remainder short of min_count at the far end is dropped.
    Returns (start, stop) index pairs."""
    points, i, k = [], 0, len(n)
    csum = np.concatenate(([0.0], np.cumsum(n)))
    while i < k:
        j = int(np.searchsorted(csum, csum[i] + min_count, side="left"))
        if j > k:
            break
        points.append((i, max(j, i + 1)))
        i = max(j, i + 1)
    return points


def fit_double_log(a, b, n, total: float, min_count: int, threshold: float, hint: dict | None = None) -> dict:
    """The double-logarithm method (van Noije & Ernst 1998, thesis eq. 3.7): ln(-ln(P/C)) = ln gamma +
    alpha ln|c| is a straight line. Points: the tail's histogram bins from the threshold outward, merged
    where needed to hold >= min_count counts each (tail_points), P = counts / (total width); each point
    sits where the fitted curve equals its bin average (iterated from the bin centres; exact for the
    model, so wide far-tail points are not biased). Weights: Poisson errors propagated through the
    double log, sigma_y = 1 / (sqrt(n) L) with L = -ln(P/C) taken from the line (iterated; with the data's
    L a point with P near C would lose its weight and let C collapse onto max P). C is chosen to make
    the line straightest (least weighted chi^2 over ln C > ln max P). A refit given `hint` (the full fit)
    keeps its points and positions, so that the jackknife sees a smooth function of the counts, and
    searches C near hint's. Errors here are the fit's: the line's covariance with C's (from the
    curvature of that chi^2) carried along the profile, scaled by sqrt(chi^2/dof) when that exceeds 1;
    `tail_fits` replaces them by the jackknife."""
    if hint is None and _eligible(n, min_count) < MIN_FIT_POINTS:
        stop = _eligible(n, min_count)
        return _not_fitted(f"{stop} histogram bins with >= {min_count} counts from |c| = {threshold:g} outward "
                           f"(need {MIN_FIT_POINTS})", a[:max(stop, 1)], b[:max(stop, 1)], n[:stop])
    points = hint["_points"] if hint is not None else tail_points(n, min_count)
    lo_i, hi_i = np.array([p[0] for p in points]), np.array([p[1] for p in points])
    csum = np.concatenate(([0.0], np.cumsum(n.astype(np.float64))))
    npt = csum[hi_i] - csum[lo_i]
    if hint is not None and not np.all(npt > 0):
        return _not_fitted("an empty point in the refit", a, b, n)
    pa, pb = a[lo_i], b[hi_i - 1]
    lnP = np.log(npt / (total * (pb - pa)))
    top = float(lnP.max())
    x = hint["_x"] if hint is not None else 0.5 * (pa + pb)
    s_prev = math.log(hint["C"]) - top if hint is not None else -1.0

    for it in range(1 if hint is not None else 4):
        lx = np.log(x)
        chi = lambda ls: _lines(top + np.exp(ls), lnP, lx, npt)[0]  # noqa: E731
        ls = _argmin_zoom(chi, math.log(s_prev) - 1.0, math.log(s_prev) + 1.0) if s_prev > 0 else None
        if ls is None:
            ls = _argmin_zoom(chi, math.log(S_GRID[0]), math.log(S_GRID[-1]), rounds=4, k=61)
        if ls is None:
            return _not_fitted("no C makes the double-log points straight (the best C is at the edge of the search, "
                               f"C/P_max = e^{S_GRID[0]:g} or e^{S_GRID[-1]:g})", pa, pb, npt)
        s_prev = math.exp(ls)
        if hint is not None or it == 3:
            break
        # move each point to where the fitted curve equals its average over the point (Simpson per bin)
        _, b0, b1, _ = _lines(np.array([top + s_prev]), lnP, lx, npt)
        g, al = math.exp(b0[0]), float(b1[0])
        xs = np.stack([a, 0.5 * (a + b), b], axis=1)
        with np.errstate(over="ignore", under="ignore"):
            per_bin = (np.exp(-g * xs**al) @ np.array([1.0, 4.0, 1.0]) / 6.0) * (b - a)
        cum = np.concatenate(([0.0], np.cumsum(per_bin)))
        avg = (cum[hi_i] - cum[lo_i]) / (pb - pa)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_new = (-np.log(avg) / g) ** (1.0 / al)
        if not np.all(np.isfinite(x_new) & (x_new >= pa) & (x_new <= pb)):
            break
        x = x_new
    s = s_prev
    t = top + s
    h = min(0.5 * s, 1e-3 + 1e-2 * s)
    chi2, b0, b1, (S0, S1, S2) = _lines(np.array([t - h, t, t + h]), lnP, np.log(x), npt)
    curv = (chi2[2] - 2 * chi2[1] + chi2[0]) / h**2
    var_t = 2.0 / curv if curv > 0 else float("nan")
    dbeta = np.array([b0[2] - b0[0], b1[2] - b1[0]]) / (2 * h)
    F = np.array([[S0[1], S1[1]], [S1[1], S2[1]]])
    cov = np.linalg.inv(F) + np.outer(dbeta, dbeta) * var_t
    dof = len(points) - 3
    scale = max(1.0, chi2[1] / dof) if dof > 0 else 1.0
    gamma, C = math.exp(b0[1]), math.exp(t)
    return {"status": "fitted", "alpha": float(b1[1]), "alpha_err": math.sqrt(cov[1, 1] * scale),
            "gamma": gamma, "gamma_err": gamma * math.sqrt(cov[0, 0] * scale),
            "C": C, "C_err": C * math.sqrt(var_t * scale), "c_from": float(pa[0]), "c_to": float(pb[-1]),
            "points": len(points), "counts": int(npt.sum()), "chi2_dof": chi2[1] / dof if dof > 0 else float("nan"),
            "errors": "fit", "_points": points, "_x": x}


def fit_direct(a, b, n, total: float, min_count: int, threshold: float, start: dict | None = None) -> dict:
    """Direct fit of C exp(-gamma |c|^alpha) to the tail's histogram counts by Poisson maximum likelihood
    (least squares weighted by the model's Poisson variance, iterated: Levenberg-Marquardt on the
    log-likelihood). The model count of a bin is total x its integral over the bin (Simpson), so steep
    tails are not biased by evaluating at the bin centre. Bins: from the threshold to the histogram edge
    (empty bins included: they tell the likelihood where the tail ends). Parameters ln C, ln gamma,
    ln alpha, started from `start` (a fit) when given. Errors here are the fit's: the inverse Fisher
    matrix scaled by sqrt(chi^2_Pearson/dof) when that exceeds 1 (over bins expecting >= 5 counts);
    `tail_fits` replaces them by the jackknife."""
    if _eligible(n, min_count) < MIN_FIT_POINTS:
        last = np.flatnonzero(n)
        k = int(last[-1]) + 1 if len(last) else 1
        return _not_fitted(f"{_eligible(n, min_count)} histogram bins with >= {min_count} counts from "
                           f"|c| = {threshold:g} outward (need {MIN_FIT_POINTS})", a[:k], b[:k], n[:k])
    n = n.astype(np.float64)
    xs = np.stack([a, 0.5 * (a + b), b], axis=1)
    wts = np.array([1.0, 4.0, 1.0]) / 6.0 * (b - a)[:, None] * total
    lx = np.log(xs)

    def model(th):
        lnC, lng, lna = th
        q = math.exp(lng) * xs ** math.exp(lna)
        with np.errstate(over="ignore", under="ignore"):
            f = np.exp(lnC - q) * wts
        mu = np.maximum(f.sum(axis=1), 1e-300)  # a far empty bin may underflow
        d = np.stack([mu, -(f * q).sum(axis=1), -(f * q * lx).sum(axis=1) * math.exp(lna)], axis=1)
        return mu, d

    def loglik(mu):
        with np.errstate(divide="ignore", invalid="ignore"):
            return float(np.sum(np.where(n > 0, n * np.log(mu), 0.0) - mu))

    if start is not None and start.get("status") == "fitted":
        th = np.array([math.log(start["C"]), math.log(start["gamma"]), math.log(max(start["alpha"], 0.05))])
    else:  # a straight line of ln P against |c|^2 through the non-empty bins
        x = 0.5 * (a + b)
        nz = n > 0
        slope, icpt = np.polyfit(x[nz] ** 2, np.log(n[nz] / (total * (b - a)[nz])), 1)
        th = np.array([icpt, math.log(max(-slope, 1e-3)), math.log(2.0)])
    mu, d = model(th)
    ll, lam, converged = loglik(mu), 1e-3, False
    for _ in range(500):
        grad = d.T @ (n / mu - 1.0)
        F = (d / mu[:, None]).T @ d
        try:
            step = np.linalg.solve(F + lam * np.diag(np.diag(F)), grad)
        except np.linalg.LinAlgError:
            break
        new = th + step
        new[2] = min(max(new[2], math.log(0.02)), math.log(50.0))
        mu_new, d_new = model(new)
        ll_new = loglik(mu_new) if np.all(np.isfinite(mu_new)) else -np.inf
        if ll_new >= ll:
            small = abs(ll_new - ll) < 1e-9 and np.max(np.abs(step)) < 1e-7
            th, mu, d, ll = new, mu_new, d_new, ll_new
            lam = max(lam / 10, 1e-12)
            if small:
                converged = True
                break
        else:
            lam *= 10
            if lam > 1e12:  # no step improves: converged if the gradient is negligible
                converged = bool(np.all(np.isfinite(grad))) and float(np.max(np.abs(grad * np.sqrt(np.diag(
                    np.linalg.pinv(F)))))) < 1e-4
                break
    if not converged:
        return _not_fitted("the maximum-likelihood fit did not converge", a, b, n)
    F = (d / mu[:, None]).T @ d
    cov = np.linalg.pinv(F)
    big = mu >= 5.0
    dof = int(big.sum()) - 3
    pearson = float(np.sum((n[big] - mu[big]) ** 2 / mu[big]))
    scale = max(1.0, pearson / dof) if dof > 0 else 1.0
    C, gamma, alpha = (math.exp(v) for v in th)
    last = int(np.flatnonzero(n)[-1])
    return {"status": "fitted", "alpha": alpha, "alpha_err": alpha * math.sqrt(cov[2, 2] * scale),
            "gamma": gamma, "gamma_err": gamma * math.sqrt(cov[1, 1] * scale),
            "C": C, "C_err": C * math.sqrt(cov[0, 0] * scale), "c_from": float(a[0]), "c_to": float(b[last]),
            "points": last + 1, "counts": int(n.sum()), "chi2_dof": pearson / dof if dof > 0 else float("nan"),
            "errors": "fit"}


def tail_fits(edges: np.ndarray, loo: np.ndarray, threshold: float, min_count: int, side: str) -> list:
    """Both fits of one tail, [double_log, direct], from histogram counts loo (1 + G, hist bins): the
    totals and the delete-one-group histograms (leave_one_group_out). The errors of alpha, gamma and C
    are the block jackknife over the G refits (each started from the full fit), which includes the
    time correlation of the samples; with fewer than 2 groups, or if a refit fails, the fit's own."""
    a, b, n = tail_bins(edges, loo, threshold, side)
    totals = loo.sum(axis=-1)
    dl = fit_double_log(a, b, n[0], totals[0], min_count, threshold)
    direct = fit_direct(a, b, n[0], totals[0], min_count, threshold, dl)
    out = []
    for method, fit in zip(METHODS, (dl, direct)):
        if fit["status"] == "fitted" and len(loo) > 2:
            thetas = [[fit[p] for p in PARAMS]]
            for g in range(1, len(loo)):
                if method == "double_log":
                    refit = fit_double_log(a, b, n[g], totals[g], min_count, threshold, hint=fit)
                else:
                    refit = fit_direct(a, b, n[g], totals[g], min_count, threshold, start=fit)
                if refit["status"] != "fitted":
                    break
                thetas.append([refit[p] for p in PARAMS])
            if len(thetas) == len(loo):
                se = profiles.jackknife_se(np.array(thetas))
                fit = {**fit, **{p + "_err": float(e) for p, e in zip(PARAMS, se)},
                       "errors": f"jackknife ({len(loo) - 1} groups)"}
        out.append({k: v for k, v in fit.items() if not k.startswith("_")})
    return out


# --- peaks -------------------------------------------------------------------------------------
def _smooth(P: np.ndarray, width: float, sd: float, variance: bool = False) -> np.ndarray:
    """Gaussian-kernel smoothing (s.d. sd) along the last axis, renormalised at the histogram's ends;
    variance=True smooths variances of independent values instead (kernel squared)."""
    if sd <= 0:
        return P.copy()
    k = max(1, int(math.ceil(4 * sd / width)))
    kern = np.exp(-0.5 * (np.arange(-k, k + 1) * width / sd) ** 2)
    kern /= kern.sum()
    ones = np.convolve(np.ones(P.shape[-1]), kern, mode="same")
    kk, norm = (kern**2, ones**2) if variance else (kern, ones)
    rows = P.reshape(-1, P.shape[-1])
    return (np.array([np.convolve(r, kk, mode="same") for r in rows]) / norm).reshape(P.shape)


def _refine(c, P, var, i: int, half: float):
    """Position and height of a peak near bin i: the vertex of a weighted parabola through the histogram
    P (weights 1/var) within +-half of it; None if the parabola has no maximum there."""
    m = np.abs(c - c[i]) <= half + 1e-12
    if m.sum() < 3:
        return None
    x, y = c[m] - c[i], P[m]
    w = np.where(var[m] > 0, 1.0 / np.where(var[m] > 0, var[m], 1.0), 0.0)
    if np.count_nonzero(w) < 3:
        return None
    A = np.stack([np.ones_like(x), x, x * x], axis=1)
    try:
        p0, p1, p2 = np.linalg.solve((A * w[:, None]).T @ A, (A * w[:, None]).T @ y)
    except np.linalg.LinAlgError:
        return None
    if p2 >= 0 or abs(p1 / (2 * p2)) > half:
        return None
    return float(c[i] - p1 / (2 * p2)), float(p0 - p1**2 / (4 * p2))


def find_peaks(centres, loo: np.ndarray, width: float, smooth_sd: float, sigma_threshold: float) -> dict:
    """Bimodality of a distribution (thesis Fig. 3.23) from histogram counts loo (1 + G, hist bins):
    the totals and the delete-one-group histograms. On P smoothed by a Gaussian kernel (s.d. smooth_sd),
    within |c| <= PEAK_RANGE: the highest local maximum, and the other local maximum whose dip (the
    lowest smoothed value between the two) is the most significant: depth = the lower peak minus the
    dip, over its block-jackknife standard error (Poisson if there are fewer than 2 groups). Bimodal if
    that reaches sigma_threshold. Positions c and heights H of the peaks: the vertex of a weighted
    parabola through the raw histogram within +-max(3 bins, 2 smooth_sd), errors by the jackknife."""
    P, P_pois = density(loo, width)
    Ps = _smooth(P, width, smooth_sd)
    jack = len(loo) > 2
    var_pois = _smooth(P_pois[0] ** 2, width, smooth_sd, variance=True)
    idx = np.flatnonzero(np.abs(centres) <= PEAK_RANGE)
    s0 = Ps[0]
    maxima = [i for i in range(idx[0], idx[-1] + 1)
              if s0[i] > 0 and (i == 0 or s0[i] > s0[i - 1]) and (i == len(s0) - 1 or s0[i] >= s0[i + 1])]
    out = {"smoothing_sd": smooth_sd, "threshold_sigma": sigma_threshold,
           "errors": f"jackknife ({len(loo) - 1} groups)" if jack else "Poisson"}
    if not maxima:
        return {**out, "kind": "none", "note": f"no peak in |c| <= {PEAK_RANGE:g}"}
    main = max(maxima, key=lambda i: s0[i])
    best, best_sig, best_dip = None, 0.0, None
    for j in maxima:
        if j == main:
            continue
        lo, hi = sorted((main, j))
        dip = lo + int(np.argmin(s0[lo:hi + 1]))
        low_peak = j if s0[j] < s0[main] else main
        depth = Ps[:, low_peak] - Ps[:, dip]
        if jack:
            err = float(profiles.jackknife_se(depth))
        else:
            err = math.sqrt(var_pois[low_peak] + var_pois[dip])
        sig = depth[0] / err if err > 0 else 0.0
        if sig > best_sig:
            best, best_sig, best_dip = j, sig, dip
    half = max(3 * width, 2 * smooth_sd)

    def describe(i):
        """c, H and their errors of the peak near bin i (the smoothed maximum if no vertex is found)."""
        vals = []
        for g in range(len(loo) if jack else 1):
            r = _refine(centres, P[g], P_pois[g] ** 2, i, half)
            if r is None:
                if g == 0:
                    return float(centres[i]), float(s0[i]), float("nan"), float("nan")
                break
            vals.append(r)
        if jack and len(vals) == len(loo):
            ce, He = profiles.jackknife_se(np.array(vals))
        else:
            ce, He = float("nan"), float(P_pois[0][i])
        return vals[0][0], vals[0][1], float(ce), float(He)

    out["significance"] = float(best_sig)
    if best is None or best_sig < sigma_threshold:
        c0, H0, c0e, H0e = describe(main)
        return {**out, "kind": "unimodal", "c": [c0], "c_err": [c0e], "H": [H0], "H_err": [H0e]}
    peaks = [describe(i) for i in sorted([main, best])]
    return {**out, "kind": "bimodal", "c": [p[0] for p in peaks], "c_err": [p[2] for p in peaks],
            "H": [p[1] for p in peaks], "H_err": [p[3] for p in peaks], "separation": peaks[1][0] - peaks[0][0],
            "separation_err": math.hypot(peaks[0][2], peaks[1][2]), "dip_c": float(centres[best_dip]),
            "dip_P": float(s0[best_dip])}


# --- the analysis ------------------------------------------------------------------------------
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
        return P[0], P_err[0], profiles.jackknife_se(P) if len(P) > 2 else np.full(P[0].shape, np.nan)


def compute(run_dir, opts: VdfOptions = VdfOptions()) -> VdfResult:
    """Run the vdf analysis on a run directory; ConfigError for bad options, window or chosen bins."""
    opts.validate()
    run = run_dir if isinstance(run_dir, RunInfo) else open_run(run_dir)
    bopts = opts.bin_options()
    try:
        grid = make_grid(run.edges, run.walls, opts.nbins)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    chosen = select_bins(grid, opts.bins, any(run.walls))
    i0, i1, window = profiles.time_window(run, bopts, profiles.read_energy(run))
    notes, warnings = [], []
    if "warning" in window["rule"]:
        warnings.append(window["rule"].split("; warning: ")[1])
    dim, nb = run.dim, grid.n_bins

    # pass 1: bin's sums -> U, sigma and the block length
    acc = profiles.Accumulator(run, grid, i0, i1, bopts)
    for chunk in iter_frames(run, i0, i1, chunk_frames=opts.chunk_frames):
        acc.add(chunk)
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
        where = f"{c['label']} (bin {c['index']}, " + ", ".join(f"{a} = {coords[a][c['flat']]:.4g}" for a in coords) + ")"
        k = int(count[c["flat"]])
        if k == 0:
            raise ConfigError(f"bin {where} holds no particles in the window {span}: choose other --pick "
                              "(or a coarser --bins)")
        if k < MIN_SAMPLES:
            raise ConfigError(f"bin {where} holds only {k} samples (particle-frames) in the window {span}; a "
                              f"distribution needs >= {MIN_SAMPLES}: widen the window, use a coarser --bins or "
                              "choose other --pick")
        if not np.all(sigma[:, c["flat"]] > 0):
            bad = ", ".join("u_" + a for a, s in zip(AXIS_NAMES, sigma[:, c["flat"]]) if not s > 0)
            raise ConfigError(f"bin {where}: {bad} is the same in every sample (sigma = 0): its distribution of "
                              "u / sigma is undefined")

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

    th = moments(profiles.leave_one_out({"S": fp.power})["S"])
    spread = sigma > 0
    values = {k: np.where(spread, th[k][0], np.nan) for k in ("sigma", "skewness", "kurtosis")}
    errors = {k: np.where(spread, profiles.jackknife_se(th[k]), np.nan) for k in ("sigma", "skewness", "kurtosis")}
    with np.errstate(invalid="ignore", divide="ignore"):
        n_eff = count[None, :] / np.maximum(profiles.jackknife_se(th["var"]) ** 2 / th["var_naive"][0], 1.0)
    thin = int(np.sum(count < MIN_SAMPLES))
    if thin:
        notes.append(f"{thin} of {nb} bins hold fewer than {MIN_SAMPLES} samples in the window: their moments "
                     "(vdf_moments.csv) are rough or nan")

    hist = leave_one_group_out(fp.hist) if n_groups > 1 else fp.hist
    outside = fp.below + fp.above
    tails, peaks = [], {}
    centres = 0.5 * (edges[1:] + edges[:-1])
    for slot, c in enumerate(chosen):
        frac = outside[slot] / count[c["flat"]]
        peaks[c["label"]] = {}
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


# --- output ------------------------------------------------------------------------------------
def _fmt(x) -> str:
    if x is None:
        return ""
    if isinstance(x, (str, np.str_)):
        text = str(x)  # CSV quoting (RFC 4180) for text holding commas or quotes
        return '"' + text.replace('"', '""') + '"' if ("," in text or '"' in text) else text
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    return profiles._fmt(float(x))


def bin_files(result: VdfResult) -> list:
    return [f"vdf_{c['label']}.csv" for c in result.chosen]


def outputs(result: VdfResult) -> list:
    return bin_files(result) + list(OUTPUT_FIXED)


def window_line(r: VdfResult) -> str:
    w, g = r.window, r.grid
    shape = " x ".join(f"{n} along {a}" for n, a in zip(g.shape, g.names)) if g.axes else "1 (the whole box)"
    return (f"t = {w['t_from']:.6g} .. {w['t_to']:.6g} ({w['frames']} frames), bins {shape}, fluct {r.options.fluct}")


def _bin_csv(r: VdfResult, slot: int) -> str:
    c = r.chosen[slot]
    comps = r.components
    coords = r.grid.coords()
    at = ", ".join(f"{a} = {coords[a][c['flat']]:.6g}" for a in coords)
    P, P_err, P_block = r.P(slot)
    sig = ", ".join(f"sigma_{a} = {r.sigma_used[i, c['flat']]:.6g}" for i, a in enumerate(comps))
    names = f" ({', '.join(c['names'])})" if c["names"] else ""
    head = (f"# granpois vdf of {r.run.dir}: bin {c['index']}{names} at {at}; {window_line(r)}; "
            f"{int(r.samples[c['flat']])} samples; {sig}; P normalised to unit area over c in "
            f"[{r.edges[0]:g}, {r.edges[-1]:g}]; see vdf_summary.toml\n")
    cols = ["c"]
    for a in comps:
        cols += [f"P_{a}", f"P_{a}_err", f"P_{a}_err_block", f"n_{a}"]
    cols.append("gauss")
    units = ("# units: c [1] = u_i / sigma_i (histogram bin centre, width "
             f"{r.width:g}); P_<i> [1] density of c_i = n_<i> / (N_in width); P_<i>_err [1] Poisson "
             "sqrt(n_<i>)/(N_in width); P_<i>_err_block [1] block jackknife (includes the samples' time "
             f"correlation; {r.block['histogram_groups']} groups); n_<i> [samples]; gauss [1] the unit Gaussian "
             "averaged over the bin\n")
    centres = 0.5 * (r.edges[1:] + r.edges[:-1])
    gauss = gaussian_reference(r.edges)
    table = [centres]
    for a in range(len(comps)):
        table += [P[a], P_err[a], P_block[a], r.hist[0, slot, a]]
    table.append(gauss)
    rows = "\n".join(",".join(_fmt(col[k]) for col in table) for k in range(len(centres)))
    return head + units + ",".join(cols) + "\n" + rows + "\n"


def _moments_csv(r: VdfResult) -> str:
    coords = r.grid.coords()
    names = list(coords)
    cols = ["bin"] + names + ["component", "samples", "n_eff"]
    for k in ("sigma", "skewness", "kurtosis"):
        cols += [k, k + "_err"]
    head = (f"# granpois vdf of {r.run.dir}: moments of u_i per bin and component (thesis eqs. 3.5-3.6); "
            f"{window_line(r)}; errors from {r.block['n_blocks']} blocks of {r.block['frames']} frames\n")
    units = ("# units: bin [1-based index, as --pick takes it], " + ", ".join(f"{a} [d]" for a in names) +
             ", component [x/y/z], samples [particle-frames], n_eff [effective independent samples], sigma "
             "[sqrt(g d)] = sqrt(sum (u - <u>)^2 / (m - 1)), skewness [1], kurtosis [1] (3 for a Gaussian); "
             "<name>_err = standard error (block jackknife)\n")
    rows = []
    for b in range(r.grid.n_bins):
        for a, comp in enumerate(r.components):
            vals = [index_label(r.grid, b)] + [coords[n][b] for n in names] + [comp, int(r.samples[b]), r.n_eff[a, b]]
            for k in ("sigma", "skewness", "kurtosis"):
                vals += [r.moments[k][a, b], r.errors[k][a, b]]
            rows.append(",".join(_fmt(v) for v in vals))
    return head + units + ",".join(cols) + "\n" + "\n".join(rows) + "\n"


TAIL_COLUMNS = ("bin", "index", "component", "side", "method", "status", "alpha", "alpha_err", "gamma", "gamma_err",
                "C", "C_err", "c_from", "c_to", "points", "counts", "chi2_dof", "errors")


def _tails_csv(r: VdfResult) -> str:
    o = r.options
    head = (f"# granpois vdf of {r.run.dir}: tails P(c) = C exp(-gamma |c|^alpha) beyond |c| = {o.threshold:g}, "
            f"left (c < 0) and right separately, by the double-log method and by a direct Poisson fit "
            f"(docs/VDF.md); {window_line(r)}; a tail point needs >= {o.min_count} counts\n")
    units = ("# units: all [1] (c = u/sigma); c_from, c_to = fitted range of |c| (histogram bin edges; the direct "
             "fit also uses the empty bins beyond c_to up to the histogram edge); points = histogram bins up to "
             "c_to; counts = samples in them; chi2_dof = weighted chi^2 per degree of freedom; errors = how the "
             "<name>_err were found (block jackknife over refits, or the fit's own); empty = not fitted (status "
             "says why)\n")
    rows = [",".join(_fmt(t.get(k)) for k in TAIL_COLUMNS) for t in r.tails]
    return head + units + ",".join(TAIL_COLUMNS) + "\n" + "\n".join(rows) + "\n"


def resolved_command(r: VdfResult) -> str:
    """The command that repeats this analysis exactly: window, grid, bins and blocks made explicit."""
    o = r.options
    parts = [f"granpois vdf {shlex.quote(str(r.run.dir))}", f"--from {r.window['t_from']:.17g}",
             f"--to {r.window['t_to']:.17g}"]
    if r.grid.axes:
        parts.append(f"--bins {','.join(map(str, r.grid.counts))}")
    if o.bins is not None and [t.strip().lower() for t in o.bins] == ["all"]:
        parts.append("--pick all")
    else:
        parts.append("--pick " + ",".join(c["label"] if c["label"] in NAMES_GRID else c["index"] for c in r.chosen))
    parts += [f"--fluct {o.fluct}", f"--block {r.block['frames']}", f"--range {o.c_range:g}", f"--width {o.width:g}",
              f"--threshold {o.threshold:g}", f"--min-count {o.min_count}", f"--peak-smooth {o.peak_smooth:g}",
              f"--peak-sigma {o.peak_sigma:g}"]
    return " ".join(parts)


def summary_toml(r: VdfResult, command: str, version: str) -> str:
    import datetime

    import tomli_w

    o, g = r.options, r.grid
    coords = g.coords()
    named = named_bins(g)
    allowed = NAMES_LINE if len(g.shape) == 1 else NAMES_GRID
    bins = []
    for slot, c in enumerate(r.chosen):
        entry = {"label": c["label"], "index": c["index"], "names": c["names"], "file": f"vdf_{c['label']}.csv",
                 **{a: float(coords[a][c["flat"]]) for a in coords}, "samples": int(r.samples[c["flat"]]),
                 "sigma": [float(s) for s in r.sigma_used[:, c["flat"]]],
                 "outside_range": [int(x) for x in r.outside[slot]]}
        bins.append(entry)
    doc = {
        "granpois_vdf": {
            "command": command, "resolved_command": resolved_command(r), "granpois_version": version,
            "run_dir": str(r.run.dir), "config_hash": str(r.run.parameters.get("config_hash", "")),
            "written": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "outputs": outputs(r),
        },
        "options": {"bins": list(o.bins) if o.bins is not None else "default",
                    "nbins": list(g.counts) if o.nbins is not None else "auto", "fluct": o.fluct,
                    "block": o.block if o.block is not None else "auto",
                    "from": o.t_from if o.t_from is not None else "auto",
                    "to": o.t_to if o.t_to is not None else "last frame", "range": o.c_range, "width": o.width,
                    "threshold": o.threshold, "min_count": o.min_count, "peak_smooth": o.peak_smooth,
                    "peak_sigma": o.peak_sigma},
        "window": r.window,
        "grid": {"shape": list(g.shape), "axes": list(g.names), "width": [g.width(a) for a in g.axes] or [r.run.edges[1]],
                 "bin_volume": g.volume, "named": {n: index_label(g, named[n]) for n in allowed}},
        "bins": bins,
        "blocks": r.block,
        "histogram": {"edges": [float(r.edges[0]), float(r.edges[-1])], "width": float(f"{r.width:.12g}"),
                      "n_bins": len(r.edges) - 1, "variable": "c = u_i / sigma_i, sigma_i of the bin over the window",
                      "normalisation": "P = n / (N_in width): unit area over the histogram range (N_in samples in it)",
                      "errors": "P_err: Poisson sqrt(n) / (N_in width); P_err_block: block jackknife over the "
                                "histogram groups (includes the time correlation of the samples)",
                      "gauss": "unit Gaussian averaged over each histogram bin"},
        "moments": {"definitions": "sigma^2 = sum (u-<u>)^2/(m-1); skewness = sum (u-<u>)^3/((m-1) sigma^3); "
                                   "kurtosis = sum (u-<u>)^4/((m-1) sigma^4) (eqs. 3.5-3.6), m samples of the bin",
                    "errors": "delete-one-block jackknife over the blocks above",
                    "n_eff": "samples / max(1, (jackknife SE / independent-sample SE of sigma^2)^2)"},
        "tails": {"threshold": o.threshold, "min_count": o.min_count, "min_points": MIN_FIT_POINTS,
                  "model": "P(c) = C exp(-gamma |c|^alpha), left (c < -threshold) and right (c > threshold) separately",
                  "double_log": "line ln(-ln(P/C)) = ln gamma + alpha ln|c| through the tail's histogram bins (merged "
                                "further out to >= min_count counts per point, each placed where the curve equals its "
                                "average), Poisson-weighted; C chosen to make it straightest",
                  "direct": "Poisson maximum likelihood of the counts of every bin from the threshold to the histogram "
                            "edge, model integrated over each bin",
                  "errors": "block jackknife: both fits repeated with each histogram group left out",
                  "results": "vdf_tails.csv"},
        "peaks": {"rule": f"local maxima of P smoothed by a Gaussian of s.d. {o.peak_smooth:g} in |c| <= {PEAK_RANGE:g}; "
                          f"bimodal if the dip between the highest and another maximum is >= {o.peak_sigma:g} standard "
                          "errors (block jackknife) below the lower of the two; positions c and heights H: vertex of "
                          "a weighted parabola through the raw histogram near each; separation = c2 - c1; u = c sigma",
                  **{label: comps for label, comps in r.peaks.items()}},
        "notes": r.notes, "warnings": r.warnings,
    }
    return tomli_w.dumps(profiles._clean(doc))


def previous_vdf(run_dir: Path):
    """The outputs of an earlier vdf in run_dir and a line describing them; ([], None) if there are none."""
    from ..config import tomllib

    path = Path(run_dir) / "vdf_summary.toml"
    if not path.exists():
        return [], None
    try:
        old = tomllib.loads(path.read_text())["granpois_vdf"]
        files = [f for f in old["outputs"] if re.fullmatch(r"vdf_[A-Za-z0-9_.-]+\.(csv|toml)", f)]
        return files, f"{', '.join(files)} (from `{old['command']}`, written {old['written']})"
    except (OSError, KeyError, TypeError, tomllib.TOMLDecodeError):
        return ["vdf_summary.toml"], "vdf_summary.toml"


def write(result: VdfResult, command: str, out_dir: Path | None = None) -> tuple:
    """Write vdf_<bin>.csv per chosen bin, vdf_moments.csv, vdf_tails.csv and vdf_summary.toml into out_dir
    (default: the run directory), removing the files of an earlier vdf that this one does not write (so
    the directory holds one invocation's outputs); returns (paths written, line describing the replaced
    outputs or None)."""
    from .. import __version__

    r = result
    out = Path(out_dir) if out_dir is not None else r.run.dir
    old, described = previous_vdf(out)
    paths = []
    for slot, name in enumerate(bin_files(r)):
        path = out / name
        profiles._atomic_write(path, _bin_csv(r, slot))
        paths.append(path)
    for name, text in (("vdf_moments.csv", _moments_csv(r)), ("vdf_tails.csv", _tails_csv(r)),
                       ("vdf_summary.toml", summary_toml(r, command, __version__))):
        path = out / name
        profiles._atomic_write(path, text)
        paths.append(path)
    written = {p.name for p in paths}
    for name in old:
        if name not in written and (out / name).exists():
            (out / name).unlink()
    return paths, described
