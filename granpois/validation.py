"""Validation checks: the engine against exact identities and kinetic theory.

Each check runs a short simulation sized to reach its tolerance and returns a `Check` with the case,
the run length, the measured value and its statistical error, the expected value, the tolerance and
why it is that size. Theory and numbers: ../shared/reference/validation-anchors.md (§ numbers below).
`granpois validate` runs them and writes docs/VALIDATION.md; tests/test_validate.py runs them too
(the quick ones in `make test`, all of them with `-m validate`).

The pass rule for statistical checks is |measured - expected| <= tolerance, where the tolerance is the
theory's own uncertainty combined with 3 standard errors of the measurement: a correct engine fails a
check about 0.3 % of the time, a wrong one fails whenever its error exceeds the stated size.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from typing import Callable

import numpy as np

from .config import from_dict
from .engine import codes
from .state import System, initial_system


@dataclasses.dataclass
class Check:
    name: str
    case: str
    run: str
    measured: float
    error: float
    expected: float
    tolerance: float
    why: str
    passed: bool = False
    wall_s: float = 0.0
    one_sided: bool = False  # pass when measured >= expected (a significance), not |measured - expected| <= tol

    def judge(self) -> "Check":
        if self.one_sided:
            self.passed = bool(self.measured >= self.expected)
        else:
            self.passed = bool(abs(self.measured - self.expected) <= self.tolerance)
        return self


CHECKS: dict[str, tuple[Callable[[], Check], bool]] = {}  # name -> (function, quick enough for `make test`)


def check(quick: bool):
    def register(fn):
        CHECKS[fn.__name__.removeprefix("check_")] = (fn, quick)
        return fn

    return register


# --- running the engine directly (no run directory needed) -----------------------------------
def _advance(s: System, t_stop: float = math.inf, pairs: int | None = None, max_events: int = 10**12) -> int:
    from .engine.loop import advance

    target = 2**62 if pairs is None else int(s.counts[codes.C_PAIR]) + int(pairs)
    status, n = advance(s.state, t_stop, max_events, target)
    if status >= 10:
        raise RuntimeError(f"engine status {codes.STATUS_NAMES.get(status, status)} at t = {s.t}")
    return status


def _box_edge(n: int, nu: float, dim: int) -> float:
    return (n * (math.pi / 4 if dim == 2 else math.pi / 6) / nu) ** (1.0 / dim)


def _periodic(dim: int, n: int, nu: float, e_n: float = 1.0, seed: int = 1, **extra) -> System:
    keys = dict(geometry="periodic", dim=dim, nu=nu, e_n=e_n, g=0.0, W_d=_box_edge(n, nu, dim), L_W=1.0,
                D_W=1.0, t_c=0.0, seed=seed, **extra)
    return initial_system(from_dict(keys))


def _temperature(s: System) -> float:
    v = s.velocities_at(s.t)
    c = v - v.mean(axis=0)
    return float((c * c).sum()) / (s.dim * (s.n - 1))


def contact_value(nu: float, dim: int) -> float:
    """g(d): Henderson for disks, Carnahan-Starling for spheres (anchors §1.2)."""
    return (1 - 7 * nu / 16) / (1 - nu) ** 2 if dim == 2 else (1 - nu / 2) / (1 - nu) ** 3


def enskog_frequency(nu: float, dim: int, T: float) -> float:
    """Collisions per particle per unit time (anchors §1.1): 8 nu g sqrt(T/pi) (2D), 24 nu g sqrt(T/pi) (3D)."""
    return (8.0 if dim == 2 else 24.0) * nu * contact_value(nu, dim) * math.sqrt(T / math.pi)


# --- exact ledgers (anchors §0) --------------------------------------------------------------
LEDGER_CASES = {
    "channel": dict(geometry="channel", nu=0.2, W_d=20.0, L_W=1.5),
    "plates": dict(geometry="plates", nu=0.15, W_d=10.0, L_W=1.5, D_W=1.0),
    "duct": dict(geometry="duct", nu=0.15, W_d=10.0, L_W=1.5, D_W=0.8),
    "periodic2d": dict(geometry="periodic", dim=2, nu=0.2, W_d=20.0, L_W=1.5),
    "periodic3d": dict(geometry="periodic", dim=3, nu=0.15, W_d=10.0, L_W=1.5, D_W=1.0),
}


def _ledger_run(keys: dict, collisions_per_particle: float) -> tuple[float, float]:
    """Relative closure of the energy and momentum ledgers after the run."""
    s = initial_system(from_dict(keys))
    start = _ledger_start(s)
    # A periodic box with gravity free-falls and cools: collisions dry up while crossings pile up,
    # so the run is also capped in events.
    _advance(s, pairs=int(collisions_per_particle * s.n), max_events=2 * 10**6)
    return _ledger_closure(s, start)


def _ledger_start(s: System) -> tuple:
    """(kinetic energy, momentum, sum of x) now: the opening balance of the ledgers."""
    t = s.t
    return s.kinetic_energy_at(t), s.velocities_at(t).sum(axis=0), s.unwrapped_positions_at(t)[:, 0].sum()


def _ledger_closure(s: System, start: tuple) -> tuple[float, float]:
    """Relative closure of the energy ledger (E - E0 = work of g - losses) and the momentum ledger
    (P - P0 = wall impulse + N g t along x) since `start`, which must be taken at t = 0."""
    e0, p0, x0 = start
    g, t = s.params[codes.P_G], s.t
    e, p = s.kinetic_energy_at(t), s.velocities_at(t).sum(axis=0)
    work = g * (s.unwrapped_positions_at(t)[:, 0].sum() - x0)
    lost = s.acc[codes.A_ELOSS_PAIR] + s.acc[codes.A_ELOSS_WALL]
    energy = abs(e - e0 - work + lost) / max(e, e0, abs(work))
    expected_p = p0 + s.acc[codes.A_WALL_IMPULSE:codes.A_WALL_IMPULSE + s.dim]
    expected_p[0] += s.n * g * t
    momentum = float(np.max(np.abs(p - expected_p))) / max(1.0, float(np.max(np.abs(p))), s.n * g * t)
    return energy, momentum


@check(quick=True)
def check_ledgers() -> Check:
    """Energy and momentum ledgers in every geometry, with gravity and dissipation, and without."""
    worst, runs = 0.0, 0
    for name, keys in LEDGER_CASES.items():
        for physics in (dict(e_n=0.8, e_w=0.9, beta_w=0.3, g=1.0), dict(e_n=1.0, e_w=1.0, beta_w=-1.0, g=0.0),
                        dict(e_n=1.0, e_w=1.0, beta_w=1.0, g=1.0)):
            if name.startswith("periodic"):
                physics = {k: v for k, v in physics.items() if k not in ("e_w", "beta_w")}
            energy, momentum = _ledger_run({**keys, **physics, "t_c": 0.0}, 200.0)
            worst = max(worst, energy, momentum)
            runs += 1
    return Check("ledgers", f"{runs} runs: 5 geometries x (dissipative+gravity, elastic smooth g=0, elastic rough+gravity)",
                 "200 collisions per particle or 2e6 events each", worst, 0.0, 0.0, 1e-10,
                 "double precision round-off over ~1e5 collisions: a missed or double-counted loss or impulse "
                 "shows at 1e-3 or above").judge()


# --- equilibrium (anchors §1) ----------------------------------------------------------------
@functools.lru_cache(maxsize=8)
def _equilibrium(dim: int, nu: float, n: int, equil: float, measure: float, blocks: int = 10):
    """Measured collision frequency, pressure and their g(d) in an elastic periodic box."""
    s = _periodic(dim, n, nu)
    _advance(s, pairs=int(equil * n / 2))
    T = _temperature(s)
    V = float(np.prod(s.box[:dim]))
    omegas, pressures = [], []
    for _ in range(blocks):
        t0, c0 = s.t, int(s.counts[codes.C_PAIR])
        vir0 = s.acc[codes.A_VIRIAL:codes.A_VIRIAL + 9].reshape(3, 3)[:dim, :dim].trace()
        _advance(s, pairs=int(measure * n / 2 / blocks))
        dt = s.t - t0
        omegas.append(2.0 * (int(s.counts[codes.C_PAIR]) - c0) / (n * dt))
        vir = s.acc[codes.A_VIRIAL:codes.A_VIRIAL + 9].reshape(3, 3)[:dim, :dim].trace() - vir0
        pressures.append(((n - 1) * T + vir / (dim * dt)) / V)
    omega, d_omega = float(np.mean(omegas)), float(np.std(omegas, ddof=1) / math.sqrt(blocks))
    p, d_p = float(np.mean(pressures)), float(np.std(pressures, ddof=1) / math.sqrt(blocks))
    return s, T, omega, d_omega, p, d_p


def _frequency_check(dim: int, nu: float, n: int) -> Check:
    s, T, omega, d_omega, _, _ = _equilibrium(dim, nu, n, 50.0, 500.0)
    expected = enskog_frequency(nu, dim, T)
    law = "Henderson" if dim == 2 else "Carnahan-Starling"
    return Check(f"collision_frequency_{dim}d_nu{nu}", f"{dim}D periodic, elastic, g = 0, N = {n}, nu = {nu}",
                 "50 + 500 collisions per particle", omega / expected, d_omega / expected, 1.0,
                 math.hypot(0.005, 3 * d_omega / expected),
                 f"Enskog frequency with the {law} g(d) (anchors §1.1): the contact-value law is good to ~0.3 % at "
                 "nu <= 0.3, O(1/N) finite-size effects ~0.1 %, +3 standard errors").judge()


for _dim, _n in ((2, 1000), (3, 2000)):
    for _nu in (0.01, 0.15, 0.3):
        def _make(dim=_dim, nu=_nu, n=_n):
            return _frequency_check(dim, nu, n)
        _make.__name__ = f"check_collision_frequency_{_dim}d_nu{_nu}"
        check(quick=True)(_make)


def _pressure_check(dim: int, nu: float, n: int, against: str) -> Check:
    """Virial pressure against the exact identity g_omega = g_P, or against the equation of state."""
    s, T, omega, d_omega, p, d_p = _equilibrium(dim, nu, n, 50.0, 500.0)
    density = n / float(np.prod(s.box[:dim]))
    case = f"{dim}D periodic, elastic, N = {n}, nu = {nu}"
    if against == "identity":
        g_p = (p / (density * T) - 1.0) / (2 ** (dim - 1) * nu)
        g_omega = omega / (2 ** (dim - 1) * density * math.sqrt(math.pi * T))
        return Check(f"virial_identity_{dim}d_nu{nu}", case, "50 + 500 collisions per particle", g_p / g_omega,
                     d_p / p, 1.0, max(0.003, 3 * d_p / p),
                     "exact identity g_omega = g_P (anchors §1.3): the mean virial per collision is d sqrt(pi m T) "
                     "whatever g(d); 0.3 % as suggested, or 3 standard errors of P if larger").judge()
    expected = 1.0 + 2 ** (dim - 1) * nu * contact_value(nu, dim)
    return Check(f"pressure_{dim}d_nu{nu}", case, "50 + 500 collisions per particle", p / (density * T) / expected,
                 d_p / p, 1.0, math.hypot(0.005, 3 * d_p / p),
                 "virial pressure against the Henderson / Carnahan-Starling equation of state (anchors §1.3): "
                 "0.5 % for the EoS and finite N, +3 standard errors").judge()


for _dim, _n in ((2, 1000), (3, 2000)):
    for _against, _prefix in (("identity", "virial_identity"), ("eos", "pressure")):
        def _make(dim=_dim, n=_n, against=_against):
            return _pressure_check(dim, 0.3, n, against)
        _make.__name__ = f"check_{_prefix}_{_dim}d"
        check(quick=True)(_make)


def _kurtosis_check(dim: int, n: int, snapshots: int) -> Check:
    s = _periodic(dim, n, 0.15)
    _advance(s, pairs=20 * n)
    samples = []
    for _ in range(snapshots):
        _advance(s, pairs=n)  # one collision per particle between snapshots: nearly independent
        v = s.velocities_at(s.t)
        samples.append(v - v.mean(axis=0))
    c = np.concatenate(samples)
    c2 = (c * c).sum(axis=1)
    kurt = float(np.mean(c2 * c2) / np.mean(c2) ** 2)
    expected = (dim + 2) / dim
    sigma = (2.24 if dim == 2 else 1.79) / math.sqrt(len(c2)) * expected  # anchors §1.6 E3, sigma of a2
    return Check(f"maxwell_kurtosis_{dim}d", f"{dim}D periodic, elastic, N = {n}, nu = 0.15",
                 f"{snapshots} snapshots, 1 collision per particle apart", kurt, sigma, expected, 3 * sigma,
                 "<c^4>/<c^2>^2 = (D+2)/D for a Maxwellian (anchors §1.6 E3); 3 standard errors").judge()


@check(quick=True)
def check_maxwell_kurtosis_2d() -> Check:
    return _kurtosis_check(2, 1000, 200)


@check(quick=True)
def check_maxwell_kurtosis_3d() -> Check:
    return _kurtosis_check(3, 2000, 200)


@check(quick=True)
def check_wall_contact() -> Check:
    """Elastic smooth walls, g = 0: the pressure on the walls equals the bulk pressure at the centre."""
    keys = dict(geometry="channel", nu=0.15, W_d=60.0, L_W=1.0, e_n=1.0, e_w=1.0, beta_w=-1.0, g=0.0, t_c=0.0)
    s = initial_system(from_dict(keys))
    n, L, W = s.n, s.box[0], s.box[1]
    _advance(s, pairs=50 * n)
    T = _temperature(s)
    blocks, p_wall, nu_centre = 10, [], []
    for _ in range(blocks):
        t0, hits0 = s.t, int(s.counts[codes.C_WALL])
        centre = 0
        for _ in range(20):  # the central density, from snapshots through the block
            _advance(s, pairs=int(2.5 * n))
            y = s.positions_at(s.t)[0][:, 1]
            centre += int(np.count_nonzero(np.abs(y - W / 2) < W / 4))
        nu_centre.append(centre / 20 / (L * W / 2) * math.pi / 4)
        # Each elastic hit gives the wall 2|v_y|; at equilibrium the flux-weighted mean of 2|v_y| is
        # sqrt(2 pi T), so the pressure on the two walls (length L each) is rate sqrt(2 pi T) / (2 L).
        p_wall.append((int(s.counts[codes.C_WALL]) - hits0) / (s.t - t0) * math.sqrt(2 * math.pi * T) / (2 * L))
    nu_c = float(np.mean(nu_centre))
    p_bulk = nu_c / (math.pi / 4) * T * (1 + 2 * nu_c * contact_value(nu_c, 2))  # Henderson EoS
    d_nu = float(np.std(nu_centre, ddof=1) / math.sqrt(blocks))
    dp_dnu = (p_bulk / nu_c) * 1.6  # d ln P / d ln nu ~ 1.6 at nu = 0.15 (Henderson)
    ratio = float(np.mean(p_wall)) / p_bulk
    err = math.hypot(float(np.std(p_wall, ddof=1) / math.sqrt(blocks)) / float(np.mean(p_wall)), dp_dnu * d_nu / p_bulk)
    return Check("wall_contact", f"2D channel, elastic smooth walls, g = 0, N = {n}, nu = 0.15, W = 60",
                 "50 + 500 collisions per particle", ratio, err, 1.0, math.hypot(0.01, 3 * err),
                 "hard-wall contact theorem (anchors §0, E4): the wall pressure from the hit rate equals the bulk "
                 "pressure, here the Henderson EoS at the measured central density; 1 % for the EoS and the "
                 "Maxwellian flux factor, +3 standard errors").judge()


# --- homogeneous cooling (anchors §2) --------------------------------------------------------
def sonine_a2(e: float, dim: int) -> float:
    """First Sonine coefficient of the HCS (van Noije & Ernst; anchors §2.2)."""
    return 16 * (1 - e) * (1 - 2 * e * e) / (9 + 24 * dim - e * (41 - 8 * dim) + 30 * e * e * (1 - e))


def kappa_tau(e: float, dim: int) -> float:
    """-d ln T / d tau with tau = collisions per particle (anchors §2.1), with the Sonine corrections."""
    a2 = sonine_a2(e, dim)
    return (1 - e * e) / dim * (1 + 3 * a2 / 16) / (1 - a2 / 16)


@functools.lru_cache(maxsize=4)
def _cooling_runs(dim: int, n: int, nu: float, e: float, replicas: int, tau_hi: float):
    """Replica HCS runs: per replica the arrays (tau, t, T) sampled every collision per particle."""
    runs = []
    for seed in range(1, replicas + 1):
        s = _periodic(dim, n, nu, e_n=e, seed=seed)
        rows = []
        while not rows or rows[-1][0] < tau_hi:
            _advance(s, pairs=s.n // 2)
            rows.append((2 * int(s.counts[codes.C_PAIR]) / s.n, s.t, _temperature(s)))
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
    a2 = sonine_a2(e, dim)
    expected = 2 * dim / ((1 - e * e) * enskog_frequency(nu, dim, 1.0) * (1 + 3 * a2 / 16))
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
        s = _periodic(dim, n, nu, e_n=e, seed=seed)
        _advance(s, pairs=int(tau_lo * s.n / 2))
        kurtosis = []
        while 2 * int(s.counts[codes.C_PAIR]) / s.n < tau_hi:
            _advance(s, pairs=s.n // 2)  # one collision per particle between snapshots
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


# --- elastic Poiseuille flow (anchors §4) ------------------------------------------------------
POISEUILLE_BINS = 38  # bins 5 d wide; the engine sums the collisional stress in the same bins
POISEUILLE = dict(geometry="channel", nu=0.02, W_d=190.0, L_W=100.0 / 190.0, e_n=1.0, e_w=1.0, beta_w=0.0,
                  t_c=0.0, stress_bins=POISEUILLE_BINS, t_end=60000.0, frame_dt=2.0, checkpoint_dt=1e9, checkpoint_wall_s=1e9)
POISEUILLE_FROM = 1500.0  # E(t) is steady from t ~ 1200 on
POISEUILLE_LENGTH = {-0.9: dict(t_end=40000.0)}  # the hotter flow collides faster: as many collisions


@functools.lru_cache(maxsize=2)
def _poiseuille(beta_w: float = 0.0):
    """The anchors' P1/P2 channel (2D, nu = 0.02, W = 190, L = 100, elastic), run and binned.

    beta_w sets how much the walls dissipate and so g* (the flow heats until the walls remove the heat):
    0 gives g* ~ 0.019, -0.9 (nearly smooth walls, a hotter flow) g* ~ 0.008. Returns (y from the
    centreline, profiles dict, errors dict, lambda_0, T_centre, n_mean) restricted to the fit region
    |y| <= W/2 - 2 lambda, where the Knudsen layers have decayed.
    """
    import tempfile
    from pathlib import Path

    from .analysis import profiles
    from .simulation import Run

    with tempfile.TemporaryDirectory(prefix="granpois-validate-") as tmp:
        run_dir = Path(tmp) / "run"
        Run.create(from_dict({**POISEUILLE, "beta_w": beta_w, **POISEUILLE_LENGTH.get(beta_w, {})}),
                   run_dir).advance(quiet=True)
        r = profiles.compute(run_dir, profiles.BinOptions(bins=(POISEUILLE_BINS,), t_from=POISEUILLE_FROM))
    W = POISEUILLE["W_d"]
    y = r.coords["y"] - W / 2
    n_mean = float(np.mean(r.fields["nu"])) / (math.pi / 4)
    lam = 1.0 / (2 * math.sqrt(2) * n_mean)  # dilute hard-disk mean free path (anchors §1.4)
    keep = np.abs(y) <= W / 2 - 2 * lam
    fields = {k: np.asarray(v)[keep] for k, v in r.fields.items()}
    errors = {k: np.asarray(v)[keep] for k, v in r.errors.items()}
    t_centre = float(np.mean(np.asarray(r.fields["T"])[np.abs(y) < lam]))
    return y[keep], fields, errors, lam, t_centre, n_mean


def _weighted_fit(columns, values, errors):
    """Weighted least squares: coefficients and their standard errors."""
    A = np.vstack(columns).T
    w = 1.0 / np.asarray(errors) ** 2
    cov = np.linalg.inv(A.T @ (A * w[:, None]))
    return cov @ (A.T @ (w * values)), np.sqrt(np.diag(cov))


@check(quick=True)
def check_poiseuille_bimodality() -> Check:
    """The temperature has a local minimum at the centre: T/T_c = 1 + a y*^2 - b y*^4 with a > 0."""
    y, f, e, lam, t_c, _ = _poiseuille()
    ys = y / lam
    (c0, c2, c4), (d0, d2, d4) = _weighted_fit([np.ones_like(ys), ys ** 2, ys ** 4], f["T"], e["T"])
    g_star = lam / (2 * t_c)  # g = 1; v0^2 = 2 T_c
    bgk = 5.0 * g_star ** 2
    return Check("poiseuille_bimodality", "2D channel, elastic, nu = 0.02, W = 190 d, L = 100 d, beta_w = 0 "
                 f"(anchors §4.3 P2); g* = g lambda0 / (2 T_c) = {g_star:.4f}",
                 f"t = 0 .. {POISEUILLE['t_end']:g}, binned from t = {POISEUILLE_FROM:g} in {POISEUILLE_BINS} bins; fit over "
                 f"|y| <= W/2 - 2 lambda0; a/T_c = {c2 / c0:.3g} +- {d2 / c0:.2g} (BGK: 5 g*^2 = {bgk:.3g})",
                 c2 / d2, 1.0, 5.0, 0.0,
                 "a local temperature minimum at the centre (the bimodal profile of Tij & Santos; Navier-Stokes has "
                 "a single maximum): the quadratic coefficient must be positive at >= 5 standard errors (anchors "
                 "§4.3 P2 (i)); measured is its significance a/sigma_a, passing at >= 5", one_sided=True).judge()


@check(quick=True)
def check_poiseuille_momentum_balance() -> Check:
    """The total shear stress (kinetic + collisional, per bin) against g times the integrated density."""
    y, f, e, lam, _, _ = _poiseuille()
    h = POISEUILLE["W_d"] / POISEUILLE_BINS
    G = np.cumsum(f["n"]) * h - f["n"] * h / 2  # g int n dy (g = 1) at the bin centres ...
    G -= f["n"].sum() * h / 2  # ... from the centreline (the fit region is symmetric about it)
    (slope, _), (d_slope, _) = _weighted_fit([G, np.ones_like(G)], f["Pxy"], e["Pxy"])
    (kin, _), _ = _weighted_fit([G, np.ones_like(G)], f["n"] * f["Txy"], e["Pxy"])
    share = float(np.sum(np.abs(f["Pxy_coll"])) / np.sum(np.abs(f["Pxy"])))
    return Check("poiseuille_momentum_balance", "2D channel, elastic, nu = 0.02, W = 190 d, L = 100 d, beta_w = 0 "
                 "(anchors §4.1, §4.3 P1)", f"as poiseuille_bimodality, engine stress bins = the {POISEUILLE_BINS} bins; fit "
                 f"P_xy = s g int_0^y n dy' over |y| <= W/2 - 2 lambda0; collisional share of P_xy {share:.3f}; "
                 f"kinetic stress alone: s = {kin:.4f}", slope, d_slope, 1.0, math.hypot(0.01, 3 * d_slope),
                 "exact steady momentum balance dP_xy/dy = rho g (anchors §4.1): 1 % for the bin discretisation "
                 "of the integral (anchors P1), +3 standard errors").judge()


def enskog_viscosity_factor(nu: float) -> float:
    """eta_Enskog / eta_0 of elastic hard disks, kinetic + collisional transfer: (1 + nu chi)^2 / chi.

    (The bulk-viscosity-like term, ~ nu^2 chi, is left out: 4e-4 at nu = 0.02.)
    """
    chi = contact_value(nu, 2)
    return (1.0 + nu * chi) ** 2 / chi


def _curvature_viscosity(beta_w: float) -> tuple[float, float, float]:
    """(eta / eta_0, its error, g*) from the bulk curvature: U = u0 - rho g y^2 / (2 eta) on the fit region."""
    y, f, e, lam, t_c, _ = _poiseuille(beta_w)
    (u0, c2), (du0, dc2) = _weighted_fit([np.ones_like(y), y ** 2], f["Ux"], e["Ux"])
    eta = float(np.mean(f["n"])) / (2 * -c2)  # rho = n (m = 1), g = 1, n averaged over the fit region
    eta0 = 0.5 * math.sqrt(t_c / math.pi) * 1.022  # first Sonine x the higher-order factor (anchors §4.1)
    return eta / eta0, eta / eta0 * dc2 / abs(c2), lam / (2 * t_c)


@check(quick=False)
def check_poiseuille_viscosity() -> Check:
    """Viscosity from the bulk curvature of U(y), extrapolated to g* -> 0, against Enskog's dilute value.

    Navier-Stokes is the limit g* -> 0: at finite g* the curvature carries rarefaction corrections
    (the same that make T(y) bimodal). Two runs that differ only in the walls' beta_w (g* = 0.019 and
    0.008) measure the curvature viscosity; a straight line in g* through both gives the limit.
    """
    (r1, e1, g1), (r2, e2, g2) = _curvature_viscosity(0.0), _curvature_viscosity(-0.9)
    w1, w2 = g2 / (g2 - g1), g1 / (g1 - g2)  # linear extrapolation to g* = 0: limit = w1 r1 + w2 r2
    limit, err = w1 * r1 + w2 * r2, math.hypot(w1 * e1, w2 * e2)
    quad = (r2 * g1 ** 2 - r1 * g2 ** 2) / (g1 ** 2 - g2 ** 2)  # the same limit if the correction ~ g*^2
    nu = POISEUILLE["nu"]
    expected = enskog_viscosity_factor(nu)
    return Check("poiseuille_viscosity", "2D channel, elastic, nu = 0.02, W = 190 d, L = 100 d (anchors §4.3 P1), "
                 f"beta_w = 0 (g* = {g1:.4f}) and beta_w = -0.9 (g* = {g2:.4f})",
                 f"beta_w = 0 as poiseuille_bimodality, beta_w = -0.9 to t = 40000; fit U = u0 - rho g y^2 / (2 "
                 f"eta) over |y| <= W/2 - 2 lambda0: eta/eta0 = {r1:.4f} +- {e1:.2g} (g* = {g1:.4f}) and "
                 f"{r2:.4f} +- {e2:.2g} (g* = {g2:.4f}); measured: the straight-line limit g* -> 0 "
                 f"(a g*^2 law would give {quad:.4f})", limit, err, expected, math.hypot(0.05, 3 * err),
                 "Enskog's dilute hard-disk viscosity (1 + nu chi)^2/chi x eta0, eta0 = (1/2d) sqrt(mT/pi) x "
                 "1.022 (anchors §4.1, P1): 5 % for the higher Sonine factor, the extrapolation law (line or "
                 "g*^2 differ by ~2.5 %) and the 2D long-time tail, +3 standard errors").judge()


# --- TC model and collapse (anchors §6) ------------------------------------------------------
def _tc_fraction_check(omega_tc: float) -> Check:
    """TC2 (anchors §6): the share of collisions the TC rule leaves inelastic, kappa(t_c)/kappa(0),
    against exp(-2 omega t_c); and the rule's count audited against the logged collision times."""
    dim, n, nu = 2, 1000, 0.01  # dilute: inter-collision times closest to Poissonian
    s = _periodic(dim, n, nu)
    _advance(s, pairs=20 * n)
    omega = enskog_frequency(nu, dim, _temperature(s))
    t_c = omega_tc / omega
    s.params[codes.P_TC] = t_c  # elastic gas: the rule only counts, the dynamics are unchanged
    blocks, per_block = 10, 20 * n
    last = s.P[s.slot_of(), codes.TLAST].copy()  # each particle's last collision, by original id
    s.log = np.zeros((blocks * per_block + 1, 4))  # every pair collision of the measurement
    s.counts[codes.C_LOG] = 0
    elastic0, fractions = int(s.counts[codes.C_TC_ELASTIC]), []
    for _ in range(blocks):
        c0, e0 = int(s.counts[codes.C_PAIR]), int(s.counts[codes.C_TC_ELASTIC])
        _advance(s, pairs=per_block)
        fractions.append((int(s.counts[codes.C_TC_ELASTIC]) - e0) / (int(s.counts[codes.C_PAIR]) - c0))
    audit = _tc_count_from_log(s.log[:int(s.counts[codes.C_LOG])], last, t_c)
    counted = int(s.counts[codes.C_TC_ELASTIC]) - elastic0
    f = float(np.mean(fractions))
    err = float(np.std(fractions, ddof=1) / math.sqrt(blocks))
    expected = math.exp(-2.0 * omega_tc)
    measured = 1.0 - f if audit == counted else math.inf
    return Check(f"tc_fraction_wtc{omega_tc}", f"2D periodic, elastic, N = {n}, nu = {nu}, t_c = {omega_tc}/omega_E",
                 f"20 + 200 collisions per particle; made elastic: {f:.5g} of the collisions (Poisson: "
                 f"{1 - expected:.5g}), {counted} by the rule's count and {audit} from the logged collision times; "
                 "measured: the share left inelastic, kappa(t_c)/kappa(0)", measured, err, expected,
                 math.hypot(0.05 * expected, 3 * err),
                 "TC rule: a collision is elastic when either partner collided less than t_c ago, so with "
                 "Poissonian inter-collision times the cooling rate is biased by exp(-2 omega t_c) (anchors §6, "
                 "TC2, whose 5 % allows for non-Poissonian free times), +3 standard errors. The elastic share itself "
                 "runs 5-7 % below the Poisson value at omega t_c = 0.01: free times under ~0.03/omega (a flight "
                 "shorter than d) are rarer than exponential (0.95 / 0.97 / 0.99 of it below 0.005 / 0.01 / "
                 "0.02/omega, from 8e5 logged free times), likely because the partner just left still screens "
                 "part of the path. Exact part: the rule's count must equal the count of collisions whose "
                 "partners' previous logged collisions lie within t_c (else inf)").judge()


def _tc_count_from_log(log: np.ndarray, last: np.ndarray, t_c: float) -> int:
    """Collisions of the log whose partners' previous collisions lie within t_c (the TC rule, recomputed)."""
    count = 0
    for t, _, i, j in log:
        i, j = int(i), int(j)
        count += (t - last[i] < t_c) or (t - last[j] < t_c)
        last[i] = last[j] = t
    return count


for _wtc in (0.01, 0.1):
    def _make(wtc=_wtc):
        return _tc_fraction_check(wtc)
    _make.__name__ = f"check_tc_fraction_wtc{_wtc}"
    check(quick=True)(_make)


def _pile(t_c: float) -> System:
    """A dense, strongly inelastic 2D pile under gravity: channel walls, rough bottom... (see check)."""
    keys = dict(geometry="channel", nu=0.6, W_d=12.0, L_W=1.0, e_n=0.3, e_w=0.5, beta_w=0.5, g=1.0, t_c=t_c,
                T0=0.01)
    return initial_system(from_dict(keys))


@check(quick=True)
def check_collapse() -> Check:
    """t_c = 0: a dense e = 0.3 channel collapses and is detected; t_c > 0 runs 1e7 events."""
    from .engine.loop import advance

    s = _pile(0.0)
    status, n = advance(s.state, math.inf, 5 * 10**7, 2**62)
    detected = status == codes.ST_COLLAPSE
    s2 = _pile(1e-4)
    status2, n2 = advance(s2.state, math.inf, 10**7, 2**62)
    survived = status2 == codes.ST_MAX_EVENTS and n2 == 10**7
    return Check("collapse", "2D channel nu = 0.6, W = 12, e_n = 0.3, e_w = 0.5, beta_w = 0.5, g = 1",
                 f"t_c = 0: stopped after {n} events ({codes.STATUS_NAMES.get(status)}); "
                 f"t_c = 1e-4: {n2} events ({codes.STATUS_NAMES.get(status2)}) to t = {s2.t:.3g}",
                 float(detected and survived), 0.0, 1.0, 0.0,
                 "inelastic collapse must be detected, not hang or go NaN, without TC; the TC model must hold "
                 "it off (anchors §6, TC3)").judge()


# --- round-off (anchors §7) ----------------------------------------------------------------
ROOT_CASES = 10**6


def _near_contact(n: int, seed: int):
    """n approaching pairs just outside contact: gaps 1e-13..1e-1 d, speeds 1e-3..1e3, any direction."""
    rng = np.random.default_rng(seed)
    gap = 10.0 ** rng.uniform(-13.0, -1.0, n)
    u = rng.normal(size=(n, 3))
    dr = u / np.linalg.norm(u, axis=1)[:, None] * (1.0 + gap)[:, None]
    w = rng.normal(size=(n, 3))
    dv = w / np.linalg.norm(w, axis=1)[:, None] * (10.0 ** rng.uniform(-3.0, 3.0, n))[:, None]
    approaching = (dr * dv).sum(axis=1) < 0
    dv[~approaching] *= -1.0
    return dr, dv


def _exact_root(f0: float, b: float, v2: float) -> float:
    """First root of v2 t^2 + 2 b t + f0 = 0 for these (float) coefficients, in 50-digit arithmetic."""
    from decimal import Decimal, localcontext

    with localcontext() as ctx:
        ctx.prec = 50
        f0, b, v2 = Decimal(f0), Decimal(b), Decimal(v2)
        disc = b * b - v2 * f0
        return float(f0 / (-b + disc.sqrt())) if disc >= 0 else math.inf


@check(quick=True)
def check_roots_high_precision() -> Check:
    """The engine's pair root against a 50-digit root of its own coefficients on 1e6 near-contact pairs."""
    from .engine.roots import pair_time

    dr, dv = _near_contact(ROOT_CASES, seed=7)
    # the coefficients rounded as the kernel rounds them (same operation order), so the check sees the
    # formula's error, not the conditioning of r^2 - 1 near contact
    b = dr[:, 0] * dv[:, 0] + dr[:, 1] * dv[:, 1] + dr[:, 2] * dv[:, 2]
    f0 = dr[:, 0] * dr[:, 0] + dr[:, 1] * dr[:, 1] + dr[:, 2] * dr[:, 2] - 1.0
    v2 = dv[:, 0] * dv[:, 0] + dv[:, 1] * dv[:, 1] + dv[:, 2] * dv[:, 2]
    worst, negative, missed = 0.0, 0, 0
    for k in range(ROOT_CASES):
        t = pair_time(*dr[k], *dv[k])
        exact = _exact_root(float(f0[k]), float(b[k]), float(v2[k]))
        if t < 0.0:
            negative += 1
        if math.isinf(t) != math.isinf(exact):
            missed += 1
        elif math.isfinite(exact) and exact > 0.0:
            worst = max(worst, abs(t - exact) / exact)
    bad = negative + missed
    return Check("roots_high_precision", f"{ROOT_CASES:.0e} approaching pairs, gaps 1e-13..1e-1 d, speeds "
                 "1e-3..1e3, random directions (3D)", f"worst relative error; {negative} negative times, {missed} "
                 "hit/miss disagreements", worst if bad == 0 else math.inf, 0.0, 0.0, 1e-12,
                 "the stable root form costs a few ulp (sqrt, one sum of positives, one division); 1e-12 leaves "
                 "a factor ~1e3 over double rounding, while the textbook formula loses up to 1e-4 here "
                 "(tests/test_roots.py)").judge()


STRESS_RUN = dict(geometry="channel", nu=0.7, W_d=30.0, L_W=1.0, e_n=0.3, e_w=0.9, beta_w=0.3, g=1.0, t_c=1e-4,
                  T0=1.0)
STRESS_EVENTS = 2 * 10**7
STRESS_OVERLAP_TOL = 1e-9


def _min_gap(r: np.ndarray, box: np.ndarray) -> float:
    """Smallest centre distance minus d over all pairs (x periodic, y walled); O(N^2) for N ~ 700."""
    worst = math.inf
    for i in range(len(r) - 1):
        d = r[i + 1:] - r[i]
        d[:, 0] -= box[0] * np.round(d[:, 0] / box[0])
        worst = min(worst, float(np.sqrt((d * d).sum(axis=1)).min()) - 1.0)
    return worst


@check(quick=True)
def check_dense_inelastic_stress_run() -> Check:
    """nu = 0.7, e_n = 0.3, gravity, rough-ish walls, TC on: 2e7 events with no past event, no overlap
    beyond 1e-9 d (the engine stops at the first), the ledgers closed."""
    from .engine.loop import advance

    s = initial_system(from_dict(STRESS_RUN))
    s.params[codes.P_OVERLAP_TOL] = STRESS_OVERLAP_TOL  # any collision found deeper than this stops the run
    start = _ledger_start(s)
    box = np.asarray(s.box[: s.dim])
    gaps, status, done = [], 0, 0
    for _ in range(20):  # 20 legs; the state between legs is sampled for the closest pair
        status, n = advance(s.state, math.inf, STRESS_EVENTS // 20, 2**62)
        done += n
        if status >= 10:
            break
        gaps.append(_min_gap(s.positions_at(s.t)[0], box))
    t = s.t
    energy, momentum = _ledger_closure(s, start)
    overlap = max(0.0, -min(gaps)) if gaps else math.inf
    ok = status < 10 and done == STRESS_EVENTS
    measured = max(energy, momentum) if ok and overlap < STRESS_OVERLAP_TOL else math.inf
    return Check("dense_inelastic_stress_run",
                 f"2D channel nu = 0.7, W = 30, e_n = 0.3, e_w = 0.9, beta_w = 0.3, g = 1, t_c = 1e-4, N = {s.n}",
                 f"{done:.3g} events to t = {t:.4g} ({s.counts[codes.C_PAIR]:.3g} pair collisions, "
                 f"{s.counts[codes.C_TC_ELASTIC]:.3g} made elastic by TC), engine status "
                 f"'{codes.STATUS_NAMES.get(status)}'; overlap guard {STRESS_OVERLAP_TOL:g} d at every collision, "
                 f"largest overlap in 20 sampled states {overlap:.2g} d; energy ledger {energy:.2g}, momentum "
                 f"ledger {momentum:.2g} (measured: the worse ledger)", measured, 0.0, 0.0, 1e-10,
                 "double-precision round-off accumulated over 2e7 events in a dense, strongly inelastic flow; "
                 "any event into the past, overlap deeper than 1e-9 d or lost energy would show as inf or "
                 ">= 1e-6").judge()


THESIS_CASE = "configs/validation_2d.toml"
# E(t) of this dense flow still creeps up by ~1 % after its relaxation (t ~ 50) and fluctuates on
# scales of 10-20 time units: to the config's t = 200, 10 blocks of ~15 time units under-state the
# error, and the halves' test failed for seeds 2 and 3 (drift 2.9 +- 0.7, 6.4 +- 0.9); to t = 600
# seeds 1-3 all settle before mid-run and pass (drift -2.3 +- 1.7, 0.6 +- 0.9, -0.4 +- 0.8).
THESIS_T_END = 600.0


@check(quick=True)
def check_thesis_validation_case() -> Check:
    """Thesis §2.6: E(t) of the nu = 0.565, N = 900 channel reaches a steady state; its value and when."""
    import tempfile
    from pathlib import Path

    from .analysis import profiles
    from .analysis.frames import open_run
    from .config import load
    from .simulation import Run

    config = load(Path(__file__).resolve().parent.parent / THESIS_CASE, [f"t_end={THESIS_T_END}"])
    with tempfile.TemporaryDirectory(prefix="granpois-validate-") as tmp:
        Run.create(config, Path(tmp) / "run").advance(quiet=True)
        run = open_run(Path(tmp) / "run")
        t, E = profiles.read_energy(run)
    i0, rule = profiles.detect_transient(t, E)
    steady = E[i0:]
    means = np.array([b.mean() for b in np.array_split(steady, 10)])  # 10 blocks: errors from their spread
    err = float(means.std(ddof=1) / math.sqrt(len(means)))
    drift = float(means[5:].mean() - means[:5].mean())
    drift_err = float(math.hypot(means[:5].std(ddof=1) / math.sqrt(5), means[5:].std(ddof=1) / math.sqrt(5)))
    steady_ok = i0 < len(E) // 2
    return Check("thesis_validation_case", f"thesis §2.6 ({THESIS_CASE}): 2D channel nu = 0.565, e_n = 0.99, "
                 f"beta_w = -0.9, W = 31 d, L/W = 1.3, N = {run.n}", f"t = 0 .. {t[-1]:g}, E(0) = {E[0]:.4g}; "
                 f"steady from t = {t[i0]:.4g}: E = {steady.mean():.5g} +- {err:.2g} ({rule}); measured: the "
                 "change of E between the halves of the steady window", drift if steady_ok else math.inf,
                 drift_err, 0.0, 3 * drift_err,
                 "no published number to compare with (the thesis matched a curve of Alam & Chikkadi 2010 to "
                 "0.1 %, which we do not have): E(t) must settle before half the run, and the means of the two "
                 "halves of the steady window must agree within 3 standard errors; run to "
                 f"t = {THESIS_T_END:g}, not the config's t = 200, since E(t) fluctuates on scales of "
                 "10-20 time units").judge()


FRAME_CASE = "configs/demo.toml"
FRAME_RUN = dict(t_end=3000.0, frame_dt=2.0)
FRAME_FROM = 300.0


@check(quick=True)
def check_comoving_frame_statistics() -> Check:
    """The co-moving frame against the lab frame over a long driven run: Q, U_0, T_0 the same."""
    import tempfile
    from pathlib import Path

    from .analysis import profiles
    from .config import load
    from .simulation import Run

    config = load(Path(__file__).resolve().parent.parent / FRAME_CASE).replace(**FRAME_RUN)
    out, cpu = {}, {}
    with tempfile.TemporaryDirectory(prefix="granpois-validate-") as tmp:
        for frame in ("lab", "comoving"):
            tick = time.process_time()
            Run.create(config.replace(reference_frame=frame), Path(tmp) / frame).advance(quiet=True)
            cpu[frame] = time.process_time() - tick
            r = profiles.compute(Path(tmp) / frame, profiles.BinOptions(t_from=FRAME_FROM))
            out[frame] = {k: (r.whole[k], r.whole_err[k]) for k in ("Q", "U_0", "T_0")}
    z = {k: (out["comoving"][k][0] - out["lab"][k][0]) / math.hypot(out["comoving"][k][1], out["lab"][k][1])
         for k in out["lab"]}
    worst = max(z, key=lambda k: abs(z[k]))
    table = "; ".join(f"{k}: {out['lab'][k][0]:.4g} +- {out['lab'][k][1]:.2g} (lab) vs {out['comoving'][k][0]:.4g} "
                      f"+- {out['comoving'][k][1]:.2g} (comoving)" for k in out["lab"])
    return Check("comoving_frame_statistics", f"{FRAME_CASE} (2D channel, nu = 0.1, e_n = 0.9, beta_w = -0.5, "
                 f"N = {config.n_particles}), run twice: reference_frame = lab and comoving",
                 f"t = 0 .. {FRAME_RUN['t_end']:g}, binned from t = {FRAME_FROM:g}; {table}; CPU {cpu['lab']:.1f} s "
                 f"(lab) vs {cpu['comoving']:.1f} s (comoving); measured: the largest difference in combined "
                 f"standard errors ({worst})", z[worst], 1.0, 0.0, 3.0,
                 "the two frames are the same dynamics (Galilean invariance; tests/test_frame.py checks it event "
                 "by event over short runs), so over a long run, where round-off has made the trajectories "
                 "independent, the steady-state profiles must agree within 3 combined standard errors").judge()


def run(names: list[str] | None = None, quick_only: bool = False) -> list[Check]:
    results = []
    for name, (fn, quick) in CHECKS.items():
        if names and name not in names:
            continue
        if quick_only and not quick:
            continue
        tick = time.perf_counter()
        result = fn()
        result.wall_s = time.perf_counter() - tick
        results.append(result)
    return results


def report(results: list[Check]) -> str:
    """docs/VALIDATION.md: one row per check, measured against expected."""
    lines = ["# Validation report", "",
             "Generated by `granpois validate` (`make validate`); every number below comes from a real run of",
             "this engine. Theory: `../shared/reference/validation-anchors.md`. Pass: |measured - expected| <=",
             "tolerance, the theory's own uncertainty combined with 3 standard errors of the measurement.", "",
             "| check | case | run | measured ± error | expected | tolerance | pass | wall s |",
             "|---|---|---|---|---|---|---|---|"]
    for r in results:
        expected = f">= {r.expected:.6g}" if r.one_sided else f"{r.expected:.6g}"
        tolerance = "(one-sided)" if r.one_sided else f"{r.tolerance:.3g}"
        lines.append(f"| `{r.name}` | {r.case} | {r.run} | {r.measured:.6g} ± {r.error:.2g} | {expected} | "
                     f"{tolerance} | {'pass' if r.passed else '**FAIL**'} | {r.wall_s:.1f} |")
    lines += ["", "## Why each tolerance is that size", ""]
    lines += [f"- `{r.name}`: {r.why}." for r in results]
    return "\n".join(lines) + "\n"
