"""The statistics of `make speed-error`: the 1/sqrt(t) law of a standard error and what it implies.

Pure functions (no engine, no files), tested in tests/test_bench.py.
"""

from __future__ import annotations

import math

import numpy as np


def fit_inverse_sqrt(cpu_s, se) -> dict:
    """Fit se = a * cpu^p on log-log axes, p free, and the prefactor a with p fixed at -1/2.

    a_fixed is the geometric mean of se * sqrt(cpu): with the law holding, se(cpu) = a_fixed / sqrt(cpu).
    Points with se <= 0 or not finite are left out.
    """
    cpu_s, se = np.asarray(cpu_s, float), np.asarray(se, float)
    ok = np.isfinite(se) & (se > 0) & np.isfinite(cpu_s) & (cpu_s > 0)
    x, y = np.log(cpu_s[ok]), np.log(se[ok])
    if len(x) < 2:
        return {"exponent": math.nan, "a": math.nan, "a_fixed": math.nan, "points": int(len(x))}
    p, log_a = np.polyfit(x, y, 1)
    return {"exponent": float(p), "a": float(math.exp(log_a)), "a_fixed": float(np.exp(np.mean(y + 0.5 * x))),
            "points": int(len(x))}


def frame_cost_fit(frame_dt, cpu_per_time) -> dict:
    """cpu_per_time = engine + per_frame / frame_dt, least squares: the engine's CPU per unit time and
    the CPU of one frame, the same trajectory sampled at each interval."""
    per_frame, engine = np.polyfit(1.0 / np.asarray(frame_dt, float), np.asarray(cpu_per_time, float), 1)
    return {"engine_cpu_per_time": float(engine), "cpu_per_frame": float(per_frame)}


def cpu_to_reach(a_fixed: float, value: float, relative: float) -> float:
    """CPU seconds until se = relative * |value| along se = a_fixed / sqrt(cpu)."""
    if not (math.isfinite(a_fixed) and math.isfinite(value)) or value == 0:
        return math.nan
    return (a_fixed / (relative * abs(value))) ** 2


def windows(t0: float, t1: float, levels: int) -> list[list[tuple[float, float]]]:
    """Level k: [t0, t1] cut into 2^k equal disjoint windows, k = 0 .. levels-1."""
    out = []
    for k in range(levels):
        edges = np.linspace(t0, t1, 2**k + 1)
        out.append([(float(a), float(b)) for a, b in zip(edges[:-1], edges[1:])])
    return out


def spread_se(estimates) -> float:
    """The standard error of one window's estimate, measured directly: the standard deviation of the
    estimates of disjoint windows (nan with fewer than 2)."""
    x = np.asarray(estimates, float)
    x = x[np.isfinite(x)]
    return float(np.std(x, ddof=1)) if len(x) >= 2 else math.nan


def block_series(counts, times, n_particles: int, per_block: int) -> np.ndarray:
    """Collision frequency per particle, 2 * pairs / (N dt), of consecutive blocks of `per_block`
    samples of cumulative (pair count, time) series; the remainder is dropped."""
    counts, times = np.asarray(counts, float), np.asarray(times, float)
    m = (len(counts) - 1) // per_block
    idx = np.arange(m + 1) * per_block
    return 2.0 * np.diff(counts[idx]) / (n_particles * np.diff(times[idx]))


def bias_fit(widths, values, errors, power: int, at: float = 0.0) -> dict:
    """Weighted least squares values = c0 + c * width^power; `limit` is the fit at width `at`.

    The bin average of a smooth profile f over a bin of width w centred at a maximum or minimum is
    f + f'' w^2 / 24 + ..., so power = 2 (at = 0) for centreline values; a wall bin [0, w] holds
    centres from d/2 to w, so its value moves linearly with w along the gradient: power = 1, and the
    value at contact is the fit at w = d/2 (at = 0.5).
    """
    w, v, e = (np.asarray(x, float) for x in (widths, values, errors))
    ok = np.isfinite(v) & np.isfinite(e) & (e > 0)
    A = np.stack([np.ones(ok.sum()), w[ok] ** power], axis=1) / e[ok, None]
    coef, *_ = np.linalg.lstsq(A, v[ok] / e[ok], rcond=None)
    cov = np.linalg.pinv(A.T @ A)
    g = np.array([1.0, at**power])  # gradient of the limit c0 + c at^power in (c0, c)
    return {"limit": float(coef[0] + coef[1] * at**power), "limit_err": float(math.sqrt(g @ cov @ g)),
            "slope": float(coef[1]), "power": power, "at": at}
