"""The soft-sphere contact that stands in for an instantaneous collision: pure formulas, no LAMMPS.

Linear spring-dashpot (LAMMPS `pair_style gran/hooke`, `fix wall/gran hooke`): during an overlap
delta > 0 the normal force is F_n = k_n delta - m_eff gamma_n v_n (gamma_n in 1/time; m_eff =
m1 m2 / (m1 + m2) for a pair, m for a wall), so the overlap obeys delta'' + gamma_n delta' +
omega_0^2 delta = 0 with omega_0^2 = k_n / m_eff. The contact lasts t_c = pi / omega_d with
omega_d = sqrt(omega_0^2 - gamma_n^2 / 4) (gran/hooke does not clip the force when it would turn
attractive), and the normal restitution is

    e_n = exp(-pi gamma_n / sqrt(4 omega_0^2 - gamma_n^2)) = exp(-gamma_n t_c / 2),

whatever the impact speed. For a chosen t_c and e_n: gamma_n = -2 ln(e_n) / t_c and
k_n = m_eff (omega_d^2 + gamma_n^2 / 4), omega_d = pi / t_c.

Walls, granpois' rule u_n' = -e_w u_n, u_t' = -beta_w u_t: the normal part as above with m_eff = m.
The tangential force of `fix wall/gran hooke` (no history) is F_t = -m gamma_t v_t, capped at
xmu F_n; uncapped, v_t decays as exp(-gamma_t t) through the contact, so u_t'/u_t = exp(-gamma_t t_c)
and beta_w = -exp(-gamma_t t_c). Damping thus reaches beta_w in [-1, 0) (gamma_t = 0: a smooth
wall, beta_w = -1); beta_w = 0 (no tangential velocity kept) is the limit gamma_t -> infinity,
approached to |beta_w| = BETA_ZERO_RESIDUAL; beta_w > 0 (reversal) needs a tangential spring and
is not matched here. LAMMPS' wall/gran hooke stores gamma_t as a multiple of gamma_n (the
GRANULAR package's x_gamma_t), so gamma_n = 0 gives NaN forces: e_w = 1 is run as E_W_MAX.
"""

from __future__ import annotations

import dataclasses
import math

BETA_ZERO_RESIDUAL = 1e-3  # beta_w = 0 is run as beta_w = -1e-3
STEPS_PER_CONTACT = 50  # time step dt = t_c / 50
E_W_MAX = 0.9999  # the elastic wall, as close to 1 as LAMMPS' hooke wall allows
XMU = 1.0e4  # the largest friction coefficient LAMMPS accepts: the damping is never capped in practice


@dataclasses.dataclass(frozen=True)
class Contact:
    """LAMMPS parameters for contact duration t_c (mass 1 particles)."""

    t_c: float
    kn_pair: float
    gamma_n_pair: float
    kn_wall: float
    gamma_n_wall: float
    gamma_t_wall: float

    @property
    def dt(self) -> float:
        return self.t_c / STEPS_PER_CONTACT


def spring_dashpot(t_c: float, e: float, m_eff: float) -> tuple[float, float]:
    """(k_n, gamma_n) giving contact duration t_c and normal restitution e for reduced mass m_eff."""
    if not (t_c > 0 and 0 < e <= 1):
        raise ValueError(f"t_c = {t_c}, e = {e}: need t_c > 0 and 0 < e <= 1")
    gamma = 2.0 * math.log(1.0 / e) / t_c  # +0.0 for e = 1 (LAMMPS rejects -0.0)
    omega_d = math.pi / t_c
    return m_eff * (omega_d**2 + gamma**2 / 4.0), gamma


def restitution(kn: float, gamma_n: float, m_eff: float) -> float:
    """e_n of the spring-dashpot (the inverse of spring_dashpot)."""
    w0sq = kn / m_eff
    return math.exp(-math.pi * gamma_n / math.sqrt(4.0 * w0sq - gamma_n**2))


def wall_gamma_t(beta_w: float, t_c: float) -> float:
    """gamma_t for granpois' beta_w in [-1, 0] (0 approached to BETA_ZERO_RESIDUAL); ValueError above 0."""
    if not -1.0 <= beta_w <= 0.0:
        raise ValueError(f"beta_w = {beta_w}: a damped tangential contact reaches only -1 <= beta_w <= 0")
    kept = max(-beta_w, BETA_ZERO_RESIDUAL)
    return math.log(1.0 / kept) / t_c


def contact(t_c: float, e_n: float, e_w: float, beta_w: float) -> Contact:
    """Pair (m_eff = 1/2) and wall (m_eff = 1) parameters, both of contact duration t_c."""
    kn_p, gn_p = spring_dashpot(t_c, e_n, 0.5)
    kn_w, gn_w = spring_dashpot(t_c, min(e_w, E_W_MAX), 1.0)
    return Contact(t_c, kn_p, gn_p, kn_w, gn_w, wall_gamma_t(beta_w, t_c))
