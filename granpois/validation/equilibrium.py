"""Elastic equilibrium (anchors §1): collision frequency, virial pressure, Maxwellian kurtosis, wall contact."""

from __future__ import annotations

import functools
import math

import numpy as np

from ..analysis import kinetic
from ..config import from_dict
from ..engine import codes
from ..state import initial_system
from .core import Check, check, evolve, periodic, temperature


@functools.lru_cache(maxsize=8)
def _equilibrium(dim: int, nu: float, n: int, equil: float, measure: float, blocks: int = 10):
    """Measured collision frequency, pressure and their g(d) in an elastic periodic box."""
    s = periodic(dim, n, nu)
    evolve(s, pairs=int(equil * n / 2))
    T = temperature(s)
    V = float(np.prod(s.box[:dim]))
    omegas, pressures = [], []
    for _ in range(blocks):
        t0, c0 = s.t, int(s.counts[codes.C_PAIR])
        vir0 = s.acc[codes.A_VIRIAL:codes.A_VIRIAL + 9].reshape(3, 3)[:dim, :dim].trace()
        evolve(s, pairs=int(measure * n / 2 / blocks))
        dt = s.t - t0
        omegas.append(2.0 * (int(s.counts[codes.C_PAIR]) - c0) / (n * dt))
        vir = s.acc[codes.A_VIRIAL:codes.A_VIRIAL + 9].reshape(3, 3)[:dim, :dim].trace() - vir0
        pressures.append(((n - 1) * T + vir / (dim * dt)) / V)
    omega, d_omega = float(np.mean(omegas)), float(np.std(omegas, ddof=1) / math.sqrt(blocks))
    p, d_p = float(np.mean(pressures)), float(np.std(pressures, ddof=1) / math.sqrt(blocks))
    return s, T, omega, d_omega, p, d_p


def _frequency_check(dim: int, nu: float, n: int) -> Check:
    s, T, omega, d_omega, _, _ = _equilibrium(dim, nu, n, 50.0, 500.0)
    expected = float(kinetic.collision_frequency(nu, T, dim))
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
    expected = 1.0 + 2 ** (dim - 1) * nu * float(kinetic.contact_value(nu, dim))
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
    s = periodic(dim, n, 0.15)
    evolve(s, pairs=20 * n)
    samples = []
    for _ in range(snapshots):
        evolve(s, pairs=n)  # one collision per particle between snapshots: nearly independent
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
    evolve(s, pairs=50 * n)
    T = temperature(s)
    blocks, p_wall, nu_centre = 10, [], []
    for _ in range(blocks):
        t0, hits0 = s.t, int(s.counts[codes.C_WALL])
        centre = 0
        for _ in range(20):  # the central density, from snapshots through the block
            evolve(s, pairs=int(2.5 * n))
            y = s.positions_at(s.t)[0][:, 1]
            centre += int(np.count_nonzero(np.abs(y - W / 2) < W / 4))
        nu_centre.append(centre / 20 / (L * W / 2) * kinetic.particle_volume(2))
        # Each elastic hit gives the wall 2|v_y|; at equilibrium the flux-weighted mean of 2|v_y| is
        # sqrt(2 pi T), so the pressure on the two walls (length L each) is rate sqrt(2 pi T) / (2 L).
        p_wall.append((int(s.counts[codes.C_WALL]) - hits0) / (s.t - t0) * math.sqrt(2 * math.pi * T) / (2 * L))
    nu_c = float(np.mean(nu_centre))
    p_bulk = float(kinetic.number_density(nu_c, 2)) * T * (1 + 2 * nu_c * float(kinetic.contact_value(nu_c, 2)))  # Henderson EoS
    d_nu = float(np.std(nu_centre, ddof=1) / math.sqrt(blocks))
    dp_dnu = (p_bulk / nu_c) * 1.6  # d ln P / d ln nu ~ 1.6 at nu = 0.15 (Henderson)
    ratio = float(np.mean(p_wall)) / p_bulk
    err = math.hypot(float(np.std(p_wall, ddof=1) / math.sqrt(blocks)) / float(np.mean(p_wall)), dp_dnu * d_nu / p_bulk)
    return Check("wall_contact", f"2D channel, elastic smooth walls, g = 0, N = {n}, nu = 0.15, W = 60",
                 "50 + 500 collisions per particle", ratio, err, 1.0, math.hypot(0.01, 3 * err),
                 "hard-wall contact theorem (anchors §0, E4): the wall pressure from the hit rate equals the bulk "
                 "pressure, here the Henderson EoS at the measured central density; 1 % for the EoS and the "
                 "Maxwellian flux factor, +3 standard errors").judge()
