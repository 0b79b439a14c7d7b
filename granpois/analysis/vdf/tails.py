"""Tails of a velocity distribution: P(c) = C exp(-gamma |c|^alpha) beyond |c| = threshold.

Left and right separately, by the double-logarithm method and by a direct Poisson maximum-likelihood fit of the
histogram counts, both refitted with each block group left out for their errors (docs/vdf.md)."""

from __future__ import annotations

import math

import numpy as np

from .. import stats

MIN_FIT_POINTS = 4  # histogram bins with >= min_count counts a tail needs (3 parameters + 1)
SIDES = ("left", "right")
METHODS = ("double_log", "direct")
PARAMS = ("alpha", "gamma", "C")


def tail_bins(edges: np.ndarray, counts: np.ndarray, threshold: float, side: str):
    """Histogram bins entirely beyond |c| = threshold on one side, ordered outward: |c| edges a < b and
    counts (..., bins) (any leading axes of counts are kept)."""
    eps = 1e-9 * max(1.0, threshold)
    if side == "right":
        m = edges[:-1] >= threshold - eps
        return edges[:-1][m], edges[1:][m], counts[..., m]
    m = edges[1:] <= -threshold + eps
    return -edges[1:][m][::-1], -edges[:-1][m][::-1], counts[..., m][..., ::-1]


def not_estimated(reason: str) -> dict:
    """The tail-fit entry of a bin whose distribution was not estimated: status says why, no values."""
    return {**_not_fitted("", [], [], np.zeros(0)), "status": f"not estimated: {reason}"}


def _not_fitted(reason: str, a, b, n) -> dict:
    return {"status": f"not fitted: {reason}", "alpha": None, "alpha_err": None, "gamma": None, "gamma_err": None,
            "C": None, "C_err": None, "c_from": float(a[0]) if len(a) else None,
            "c_to": float(b[-1]) if len(b) else None, "points": int(len(n)), "counts": int(np.sum(n)),
            "chi2_dof": None, "errors": None}


def _eligible(n: np.ndarray, min_count: int) -> int:
    """Leading (contiguous from the threshold outward) bins with at least min_count counts."""
    low = np.flatnonzero(n < min_count)
    return int(low[0]) if len(low) else len(n)


def _lines(t: np.ndarray, lnP: np.ndarray, lx: np.ndarray, n: np.ndarray, cov: bool = False):
    """Weighted straight lines y = b0 + b1 ln|c| through y = ln(t - ln P) for each trial ln C in t (T,):
    sigma_y = 1 / (sqrt(n) L), L = -ln(P/C), first from the data's L, then (3 passes) from the line's
    L, so that a point with P near C keeps its weight. Returns chi^2 (T,), b0, b1 (T,) and, with cov,
    the covariance (T, 2, 2) of (b0, b1) from the last weights."""
    L = t[:, None] - lnP[None, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        y = np.log(L)
    w = n * L**2
    for _ in range(3):
        with np.errstate(divide="ignore", invalid="ignore"):
            b1, b0 = stats.polyfit(lx, y, 1, sigma=1.0 / np.sqrt(w)).T
        with np.errstate(over="ignore"):
            w = n * np.exp(2.0 * (b0[:, None] + b1[:, None] * lx))
    chi2 = (w * (y - (b0[:, None] + b1[:, None] * lx)) ** 2).sum(axis=1)
    chi2 = np.where(np.isfinite(chi2), chi2, np.inf)
    if not cov:
        return chi2, b0, b1
    with np.errstate(divide="ignore"):
        line_cov = stats.polyfit(lx, y, 1, sigma=1.0 / np.sqrt(w), cov=True)[1][:, ::-1, ::-1]
    return chi2, b0, b1, line_cov


def _argmin(f, lo: float, hi: float, k: int) -> float | None:
    """Minimum on [lo, hi] of f (vectorised: an array of arguments in, of values out): the best of k
    equally spaced points brackets it (None if that is an end: no interior minimum there), then Brent's
    method within the bracket (scipy.optimize.minimize_scalar)."""
    from scipy.optimize import minimize_scalar

    x = np.linspace(lo, hi, k)
    j = int(np.argmin(f(x)))
    if j in (0, k - 1):
        return None
    res = minimize_scalar(lambda z: float(f(np.array([z]))[0]), bounds=(x[j - 1], x[j + 1]), method="bounded",
                          options={"xatol": 1e-6})
    return float(res.x)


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
        ls = _argmin(chi, math.log(s_prev) - 1.0, math.log(s_prev) + 1.0, 17) if s_prev > 0 else None
        if ls is None:
            ls = _argmin(chi, math.log(S_GRID[0]), math.log(S_GRID[-1]), 61)
        if ls is None:
            return _not_fitted("no C makes the double-log points straight (the best C is at the edge of the search, "
                               f"C/P_max = e^{S_GRID[0]:g} or e^{S_GRID[-1]:g})", pa, pb, npt)
        s_prev = math.exp(ls)
        if hint is not None or it == 3:
            break
        # move each point to where the fitted curve equals its average over the point (Simpson per bin)
        _, b0, b1 = _lines(np.array([top + s_prev]), lnP, lx, npt)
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
    chi2, b0, b1, line_cov = _lines(np.array([t - h, t, t + h]), lnP, np.log(x), npt, cov=True)
    curv = (chi2[2] - 2 * chi2[1] + chi2[0]) / h**2
    var_t = 2.0 / curv if curv > 0 else float("nan")
    dbeta = np.array([b0[2] - b0[0], b1[2] - b1[0]]) / (2 * h)
    cov = line_cov[1] + np.outer(dbeta, dbeta) * var_t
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
    (scipy.optimize.least_squares on the deviance residuals, whose half sum of squares is the negative
    log-likelihood up to a constant; ln alpha bounded to [ln 0.02, ln 50]). The model count of a bin is total x its integral over the bin (Simpson), so steep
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

    last = {}  # the model at the last parameters: least_squares asks for residuals and jacobian at the same

    def evaluate(th):
        """mu, d mu / d th and the signed square roots r of the Poisson deviance per bin (half their sum of
        squares is the negative log-likelihood up to a constant)."""
        key = tuple(th)
        if last.get("key") != key:
            mu, d = model(th)
            with np.errstate(divide="ignore", invalid="ignore"):
                dev = 2.0 * (np.where(n > 0, n * np.log(n / mu), 0.0) - (n - mu))
            last.update(key=key, value=(mu, d, np.sign(mu - n) * np.sqrt(np.maximum(dev, 0.0))))
        return last["value"]

    def deviance_residuals(th):
        return evaluate(th)[2]

    def jacobian(th):
        mu, d, r = evaluate(th)
        with np.errstate(divide="ignore", invalid="ignore"):
            dr_dmu = np.where(np.abs(r) > 1e-8, (1.0 - n / mu) / r, 1.0 / np.sqrt(mu))
        return dr_dmu[:, None] * d

    if start is not None and start.get("status") == "fitted":
        th = np.array([math.log(start["C"]), math.log(start["gamma"]), math.log(min(max(start["alpha"], 0.05), 49.0))])
    else:  # a straight line of ln P against |c|^2 through the non-empty bins
        x = 0.5 * (a + b)
        nz = n > 0
        slope, icpt = np.polyfit(x[nz] ** 2, np.log(n[nz] / (total * (b - a)[nz])), 1)
        th = np.array([icpt, math.log(max(-slope, 1e-3)), math.log(2.0)])
    from scipy.optimize import least_squares

    bounds = ([-np.inf, -np.inf, math.log(0.02)], [np.inf, np.inf, math.log(50.0)])
    with np.errstate(over="ignore", under="ignore"):
        res = least_squares(deviance_residuals, th, jac=jacobian, bounds=bounds, method="trf", x_scale="jac",
                            ftol=1e-10, xtol=1e-10, gtol=1e-10)
    if not (res.success and np.all(np.isfinite(res.x))):
        return _not_fitted("the maximum-likelihood fit did not converge", a, b, n)
    th = res.x
    mu, d = model(th)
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
    totals and the delete-one-group histograms (stats.delete_one). The errors of alpha, gamma and C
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
                se = stats.jackknife_se(np.array(thetas))
                fit = {**fit, **{p + "_err": float(e) for p, e in zip(PARAMS, se)},
                       "errors": f"jackknife ({len(loo) - 1} groups)"}
        out.append({k: v for k, v in fit.items() if not k.startswith("_")})
    return out
