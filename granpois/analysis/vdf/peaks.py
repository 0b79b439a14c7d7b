"""Peaks of a velocity distribution: unimodal or bimodal (thesis Fig. 3.23), positions and heights with
block-jackknife errors."""

from __future__ import annotations

import math

import numpy as np

from .. import stats
from .moments import density

PEAK_RANGE = 4.0  # peaks are looked for in |c| <= PEAK_RANGE


def _smooth(P: np.ndarray, width: float, sd: float, variance: bool = False) -> np.ndarray:
    """Gaussian-kernel smoothing (s.d. sd, truncated at 4 sd) along the last axis, zero beyond the
    histogram and renormalised at its ends (scipy.ndimage.convolve1d); variance=True smooths variances
    of independent values instead (kernel squared)."""
    if sd <= 0:
        return P.copy()
    from scipy import ndimage

    k = max(1, int(math.ceil(4 * sd / width)))
    kern = np.exp(-0.5 * (np.arange(-k, k + 1) * width / sd) ** 2)
    kern /= kern.sum()
    ones = ndimage.convolve1d(np.ones(P.shape[-1]), kern, mode="constant")
    kk, norm = (kern**2, ones**2) if variance else (kern, ones)
    return ndimage.convolve1d(P, kk, axis=-1, mode="constant") / norm


def _refine(c, P, var, i: int, half: float):
    """Position and height of a peak near bin i: the vertex of a weighted parabola through the histogram
    P (weights 1/var) within +-half of it; None if the parabola has no maximum there."""
    m = np.abs(c - c[i]) <= half + 1e-12
    if m.sum() < 3:
        return None
    x, y, var = c[m] - c[i], P[m], var[m]
    if np.count_nonzero(var > 0) < 3:
        return None
    p2, p1, p0 = stats.polyfit(x, y, 2, sigma=np.sqrt(np.where(var > 0, var, np.inf)))
    if p2 >= 0 or abs(p1 / (2 * p2)) > half:
        return None
    return float(c[i] - p1 / (2 * p2)), float(p0 - p1**2 / (4 * p2))


def _local_maxima(y: np.ndarray) -> np.ndarray:
    """Indices of the positive local maxima of y (scipy.signal.find_peaks; an end of y counts when it is
    above its one neighbour)."""
    from scipy.signal import find_peaks as local_peaks

    peaks, _ = local_peaks(np.concatenate(([-np.inf], y, [-np.inf])), height=np.finfo(np.float64).tiny)
    return peaks - 1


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
    maxima = [i for i in _local_maxima(s0) if idx[0] <= i <= idx[-1]]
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
            err = float(stats.jackknife_se(depth))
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
            ce, He = stats.jackknife_se(np.array(vals))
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
