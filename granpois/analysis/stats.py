"""Statistics shared by the analyses: blocks, the block jackknife, the blocking criterion, weighted fits.

Conventions: a leading axis 0 indexes blocks (or groups of blocks). `delete_one` turns per-block sums
(M, ...) into the totals (index 0) followed by the M delete-one-block sums (index 1..M); an estimator
applied to that stack gives theta (index 0) and the M delete-one estimates, and `jackknife_se` their
standard error SE^2 = (M-1)/M sum_b (theta_(b) - mean)^2. This covers ratios, differences, smoothing and
fits alike. Block lengths come from the blocking method (Flyvbjerg & Petersen 1989) with the plateau
criterion of Lee et al. (2011) (`blocking_plateau`) and from the integrated autocorrelation time
(`integrated_time`, Geyer's initial positive sequence).

Only numpy is imported here.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np


# --- blocks and the jackknife -------------------------------------------------------------------
def merge_blocks(sums: dict, m: int, n_frames: int, base: int) -> dict:
    """Merge sub-blocks (axis 0, `base` frames each) into blocks of m sub-blocks (m*base frames); the
    remainder joins the last block. sums: name -> (M0, ...); returns name -> (M, ...)."""
    m0 = next(iter(sums.values())).shape[0]
    n_blocks = max(1, n_frames // (m * base))
    which = np.minimum(np.arange(m0) // m, n_blocks - 1)
    first = np.flatnonzero(np.diff(which, prepend=-1))
    return {k: np.add.reduceat(v, first, axis=0) for k, v in sums.items()}


def delete_one(blocks: np.ndarray) -> np.ndarray:
    """Totals (index 0) followed by the M delete-one-block sums (index 1..M) of per-block sums (M, ...)."""
    total = blocks.sum(axis=0)
    return np.concatenate([total[None], total[None] - blocks], axis=0)


def leave_one_out(blocks: dict) -> dict:
    """`delete_one` of every entry of name -> per-block sums (M, ...)."""
    return {k: delete_one(v) for k, v in blocks.items()}


def jackknife_se(theta: np.ndarray) -> np.ndarray:
    """SE from delete-one estimates theta[1:] (theta[0] is the full estimate), along axis 0; nan with
    fewer than 2 delete-one estimates."""
    loo = theta[1:]
    m = loo.shape[0]
    if m < 2:
        return np.full(theta.shape[1:], np.nan)
    with np.errstate(invalid="ignore"):
        return np.sqrt((m - 1) / m * ((loo - loo.mean(axis=0)) ** 2).sum(axis=0))


# --- block length -------------------------------------------------------------------------------
def blocking_levels(n_frames: int, base: int, min_blocks: int) -> list:
    """Sub-blocks per block tried by the blocking method: m = 1, 2, 4, ... while at least `min_blocks`
    blocks of m*base frames fit in n_frames (m = 1 always)."""
    levels, m = [1], 2
    while n_frames // (m * base) >= min_blocks:
        levels.append(m)
        m *= 2
    return levels


def blocking_plateau(levels: list, ratio: list, m0: int):
    """The smallest level m with m^3 > 2 m0 r_m^2 (Lee et al. 2011; r_m = (SE_m / SE_1)^2 estimates
    2 tau_int, a non-finite r counts as 1), or None if no level meets it; m0 = sub-blocks."""
    ok = [m for m, r in zip(levels, ratio) if m**3 > 2 * m0 * (r if np.isfinite(r) else 1.0) ** 2]
    return ok[0] if ok else None


def integrated_time(x: np.ndarray) -> float:
    """Integrated autocorrelation time of a series, in samples (1/2 for white noise), by Geyer's
    initial positive sequence: 1/2 + sum of rho(t) over the lag pairs (2k, 2k+1) as long as each
    pair's sum stays positive. It keeps a weak slow tail under fast noise, which a fixed window drops.
    Non-finite entries are dropped; fewer than 4 left gives 1/2."""
    x = np.asarray(x, dtype=np.float64)
    x = x[np.isfinite(x)]
    n = len(x)
    if n < 4:
        return 0.5
    x = x - x.mean()
    f = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[:n]
    if acf[0] <= 0:
        return 0.5
    rho = acf / acf[0]
    pairs = rho[: n - n % 2].reshape(-1, 2).sum(axis=1)  # Gamma_k = rho(2k) + rho(2k+1), Gamma_0 includes rho(0)
    stop = np.flatnonzero(pairs <= 0)
    k = stop[0] if len(stop) else len(pairs)
    return float(max(0.5, pairs[:k].sum() - 0.5))


# --- weighted fits ------------------------------------------------------------------------------
def polyfit(x: np.ndarray, y: np.ndarray, deg: int, sigma: np.ndarray | None = None, cov: bool = False):
    """Least-squares polynomial of degree deg through (x_k, y_k), weights 1/sigma_k^2 (None: equal).

    y is (k,) or (batch, k): one fit per row; sigma is None, (k,) (numpy.polyfit with w = 1/sigma) or
    of y's shape (a weight set per row: the same estimator, solved for all rows at once). A row holding
    a nan (in y or sigma) gives nan coefficients; sigma = inf gives a point no weight. Returns the
    coefficients, highest power first (y.shape[:-1] + (deg+1,)), and with cov=True also their
    covariance from the weights alone (numpy.polyfit's cov="unscaled": inv(A^T W A)), (deg+1, deg+1)
    for shared weights, else one per row."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if sigma is not None and np.ndim(sigma) == y.ndim == 2:
        return _polyfit_rows(x, y, deg, np.asarray(sigma, dtype=np.float64), cov)
    w = None if sigma is None else 1.0 / np.asarray(sigma, dtype=np.float64)
    rows = y.reshape(-1, y.shape[-1])
    coef = np.full((rows.shape[0], deg + 1), np.nan)
    good = np.all(np.isfinite(rows), axis=1)
    c = np.full((deg + 1, deg + 1), np.nan)
    if good.any():
        fit = np.polyfit(x, rows[good].T, deg, w=w, cov="unscaled" if cov else False)
        if cov:
            fit, c = fit[0], fit[1][..., 0] if fit[1].ndim == 3 else fit[1]
        coef[good] = fit.T
    coef = coef.reshape(y.shape[:-1] + (deg + 1,))
    return (coef, c) if cov else coef


def _polyfit_rows(x, y, deg, sigma, cov):
    """`polyfit` with a weight set per row of y (batch, k): the normal equations A^T W A c = A^T W y of
    every row solved at once (numpy.linalg.solve; A the Vandermonde matrix, highest power first)."""
    w2 = sigma**-2.0
    good = np.all(np.isfinite(y) & np.isfinite(w2), axis=1)
    A = np.vander(x, deg + 1)  # (k, deg+1)
    AtW = A.T[None] * w2[good][:, None, :]  # (rows, deg+1, k)
    normal = AtW @ A
    coef = np.full((y.shape[0], deg + 1), np.nan)
    c = np.full((y.shape[0], deg + 1, deg + 1), np.nan)
    try:
        coef[good] = np.linalg.solve(normal, (AtW @ y[good][..., None]))[..., 0]
        if cov:
            c[good] = np.linalg.inv(normal)
    except np.linalg.LinAlgError:  # a singular row: solve row by row, nan where singular
        for i, r in zip(np.flatnonzero(good), range(len(normal))):
            try:
                coef[i] = np.linalg.solve(normal[r], AtW[r] @ y[i])
                c[i] = np.linalg.inv(normal[r])
            except np.linalg.LinAlgError:
                pass
    return (coef, c) if cov else coef


def slope_at(x: np.ndarray, y: np.ndarray, deg: int, at: float) -> np.ndarray:
    """Derivative at x = at of the least-squares polynomial of degree deg through (x_k, y[..., k]) (equal
    weights); nan for a row holding a nan."""
    return polyfit(np.asarray(x, dtype=np.float64) - at, y, deg)[..., deg - 1]


@dataclasses.dataclass(frozen=True)
class PowerLaw:
    """y = A x^alpha fitted by `power_law`: coefficients, standard errors, chi^2/dof, points used."""

    A: float
    A_err: float
    alpha: float
    alpha_err: float
    chi2_dof: float
    n: int


def power_law(x, y, sigma=None) -> PowerLaw:
    """Weighted least-squares line through (log x, log y): log y = log A + alpha log x, with the errors
    of log y from sigma_log = sigma / y (first order). Reads positive x, y only (ValueError otherwise, or
    with fewer than 2 points). With sigma the standard errors are from the weights alone (numpy.polyfit
    cov="unscaled"), so they assume sigma is right, and chi2_dof (dof = n - 2) says whether it is; without
    sigma the weights are equal, the covariance is scaled by the residual variance and chi2_dof is nan.
    A_err = A sigma(log A). With exactly 2 points chi2_dof is nan (and without sigma the errors too)."""
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if len(x) < 2 or np.any(x <= 0) or np.any(y <= 0):
        raise ValueError(f"power law: needs >= 2 points with x > 0 and y > 0 (got {len(x)} points)")
    lx, ly = np.log(x), np.log(y)
    s = None if sigma is None else np.asarray(sigma, dtype=np.float64) / y
    coef, cov = polyfit(lx, ly, 1, sigma=s if s is not None else np.ones_like(ly), cov=True)
    alpha, logA = float(coef[0]), float(coef[1])
    dof = len(x) - 2
    resid = ly - (alpha * lx + logA)
    chi2 = float(np.sum((resid / s) ** 2)) / dof if s is not None and dof > 0 else float("nan")
    if s is None:
        cov = cov * (float(np.sum(resid**2)) / dof if dof > 0 else float("nan"))
    A = math.exp(logA)
    return PowerLaw(A, A * math.sqrt(cov[1, 1]), alpha, math.sqrt(cov[0, 0]), chi2, len(x))
