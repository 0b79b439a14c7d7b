"""The fluctuation pass of `granpois vdf` and what it gives: per-block power sums of u = v - U over every
bin (moments, eqs. 3.5-3.6) and per-group histograms of c = u / sigma over the chosen bins.

Shapes: power sums (blocks, 5, dim, n_bins); histograms (groups, chosen, dim, hist bins); per-bin
arrays (dim, n_bins). Everything is vectorised with np.bincount.
"""

from __future__ import annotations

import math

import numpy as np

from ..binning import BinGrid, per_frame_sums
from ..frames import RunInfo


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
