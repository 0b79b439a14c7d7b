"""Homogeneous cooling (anchors §2): Haff's law in collision and time form, the Sonine coefficient a2."""

from __future__ import annotations

import functools
import math

import numpy as np

from ..engine import codes
from .core import Check, check, evolve, periodic, temperature
from .theory import haff_time, kappa_tau, sonine_a2


@functools.lru_cache(maxsize=4)
def _cooling_runs(dim: int, n: int, nu: float, e: float, replicas: int, tau_hi: float):
    """Replica HCS runs: per replica the arrays (tau, t, T) sampled every collision per particle."""
    runs = []
    for seed in range(1, replicas + 1):
        s = periodic(dim, n, nu, e_n=e, seed=seed)
        rows = []
        while not rows or rows[-1][0] < tau_hi:
            evolve(s, pairs=s.n // 2)
            rows.append((2 * int(s.counts[codes.C_PAIR]) / s.n, s.t, temperature(s)))
        runs.append(np.array(rows))
    return s.n, float(s.box[0]), runs


def _haff_check(dim: int, n: int, nu: float, e: float, replicas: int, tau_lo: float, tau_hi: float,
                form: str = "collisions") -> Check:
    n, box, runs = _cooling_runs(dim, n, nu, e, replicas, tau_hi)
    fits = []
    for rows in runs:
        use = rows[rows[:, 0] >= tau_lo]
        if form == "collisions":
            fits.append(-np.polyfit(use[:, 0], np.log(use[:, 2]), 1)[0])
        else:  # Haff: sqrt(T0/T) = 1 + t/t0 with T0 = 1 (the start is scaled to T0 exactly)
            fits.append(1.0 / np.polyfit(use[:, 1], 1.0 / np.sqrt(use[:, 2]), 1)[0])
    measured = float(np.mean(fits))
    err = float(np.std(fits, ddof=1) / math.sqrt(replicas))
    case = (f"{dim}D periodic HCS, e = {e}, nu = {nu}, N = {n} (box {box:.0f} d, below the shear-instability "
            f"size), t_c = 0")
    run = f"{replicas} replicas, fit over {tau_lo} <= tau <= {tau_hi} collisions per particle"
    if form == "collisions":
        return Check(f"haff_{dim}d_e{e}", case, run + " (ln T against tau)", measured, err, kappa_tau(e, dim),
                     math.hypot(0.02 * kappa_tau(e, dim), 3 * err),
                     "Haff's law in collision-number form, kappa_tau = (1-e^2)/D (1+3a2/16)/(1-a2/16) (anchors "
                     "§2.1, H1): 2 % for velocity correlations at nu = 0.1, +3 standard errors over replicas").judge()
    expected = haff_time(nu, e, dim)
    return Check(f"haff_time_{dim}d_e{e}", case, run + " (T^-1/2 against t)", measured, err, expected,
                 math.hypot(0.03 * expected, 3 * err),
                 "Haff's law T = T0/(1+t/t0)^2, t0 = 2D/[(1-e^2) omega_E(T0)(1+3a2/16)] (anchors §2.1, H2): 3 % "
                 "for the Enskog g(d) and velocity correlations, +3 standard errors over replicas").judge()


@check(quick=True)
def check_haff_2d() -> Check:
    return _haff_check(2, 220, 0.1, 0.9, 20, 5.0, 40.0)


@check(quick=True)
def check_haff_time_2d() -> Check:
    return _haff_check(2, 220, 0.1, 0.9, 20, 5.0, 40.0, form="time")


@check(quick=True)
def check_haff_time_3d() -> Check:
    return _haff_check(3, 1100, 0.1, 0.9, 20, 5.0, 40.0, form="time")


@check(quick=True)
def check_haff_3d() -> Check:
    return _haff_check(3, 1100, 0.1, 0.9, 20, 5.0, 40.0)


@check(quick=True)
def check_haff_2d_dilute_strong() -> Check:
    return _haff_check(2, 650, 0.01, 0.5, 20, 5.0, 30.0)


def _sonine_check(dim: int, n: int, nu: float, e: float, replicas: int, tau_lo: float, tau_hi: float,
                  absolute: tuple[float, str] | None = None) -> Check:
    """a2 = (D/(D+2)) <c^4>/<c^2>^2 - 1 in the homogeneous cooling state, against van Noije & Ernst."""
    per_replica = []
    for seed in range(1, replicas + 1):
        s = periodic(dim, n, nu, e_n=e, seed=seed)
        evolve(s, pairs=int(tau_lo * s.n / 2))
        kurtosis = []
        while 2 * int(s.counts[codes.C_PAIR]) / s.n < tau_hi:
            evolve(s, pairs=s.n // 2)  # one collision per particle between snapshots
            v = s.velocities_at(s.t)
            c2 = ((v - v.mean(axis=0)) ** 2).sum(axis=1)
            kurtosis.append(float((c2 * c2).mean() / c2.mean() ** 2))  # per snapshot: T falls with time
        per_replica.append(dim / (dim + 2) * float(np.mean(kurtosis)) - 1.0)
    measured = float(np.mean(per_replica))
    err = float(np.std(per_replica, ddof=1) / math.sqrt(replicas))
    expected = sonine_a2(e, dim)
    tolerance, why = (math.hypot(0.1 * abs(expected), 3 * err), "the first-Sonine formula is good to ~10 % of a2 "
                      "at this e, +3 standard errors over replicas") if absolute is None else absolute
    return Check(f"sonine_a2_{dim}d_e{e}", f"{dim}D periodic HCS, e = {e}, nu = {nu}, N = {n}, t_c = 0",
                 f"{replicas} replicas, snapshots every collision per particle for {tau_lo} <= tau <= {tau_hi}",
                 measured, err, expected, tolerance,
                 "first Sonine coefficient from the kurtosis, against van Noije & Ernst (anchors §2.2, §3.4 K1): "
                 + why).judge()


@check(quick=True)
def check_sonine_a2_2d() -> Check:
    return _sonine_check(2, 650, 0.01, 0.5, 20, 10.0, 30.0)


@check(quick=True)
def check_sonine_a2_3d() -> Check:
    # a2 = 0.052. 60 replicas: with 20 the replica spread itself is uncertain by ~16 %, and two runs of
    # the same 20 seeds on different cell grids gave 0.053 and 0.044 (120 replicas: 0.049 +- 0.0012)
    return _sonine_check(3, 1000, 0.01, 0.5, 60, 10.0, 30.0)


@check(quick=True)
def check_sonine_a2_3d_e09() -> Check:
    # a2 = -0.0146: 8 replicas x 100 snapshots x 4000 spheres = 3.2e6 samples (anchors K1 asks >= 2e6)
    return _sonine_check(3, 4000, 0.01, 0.9, 8, 10.0, 110.0, absolute=(
        0.004, "anchors K1's +-0.004 absolute at e = 0.9 in 3D, where a2 is small and the first-Sonine formula's "
        "few-% accuracy, the finite-N bias of the kurtosis (N = 1000 measured -0.018, N = 4000 -0.016) and the "
        "noise are of one size"))
