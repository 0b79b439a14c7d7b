"""Kinetic theory that the validation checks compare with and that the analyses do not use.

Contact values, collision frequencies, densities and mean free paths are granpois.analysis.kinetic's
(one place for each formula); here are the homogeneous cooling state's Sonine coefficient and cooling
rate (van Noije & Ernst), Haff's time scale and Enskog's dilute viscosity factor. Units d = m = 1;
references: docs/references.md (the § numbers below are its sections).
"""

from __future__ import annotations

from ..analysis import kinetic


def sonine_a2(e: float, dim: int) -> float:
    """First Sonine coefficient of the HCS (van Noije & Ernst; anchors §2.2)."""
    return 16 * (1 - e) * (1 - 2 * e * e) / (9 + 24 * dim - e * (41 - 8 * dim) + 30 * e * e * (1 - e))


def kappa_tau(e: float, dim: int) -> float:
    """-d ln T / d tau with tau = collisions per particle (anchors §2.1), with the Sonine corrections."""
    a2 = sonine_a2(e, dim)
    return (1 - e * e) / dim * (1 + 3 * a2 / 16) / (1 - a2 / 16)


def haff_time(nu: float, e: float, dim: int, T0: float = 1.0) -> float:
    """Haff's t0 = 2D / [(1 - e^2) omega_E(T0) (1 + 3 a2/16)] of T = T0 / (1 + t/t0)^2 (anchors §2.1, H2)."""
    a2 = sonine_a2(e, dim)
    return 2 * dim / ((1 - e * e) * float(kinetic.collision_frequency(nu, T0, dim)) * (1 + 3 * a2 / 16))


def enskog_viscosity_factor(nu: float) -> float:
    """eta_Enskog / eta_0 of elastic hard disks, kinetic + collisional transfer: (1 + nu chi)^2 / chi.

    (The bulk-viscosity-like term, ~ nu^2 chi, is left out: 4e-4 at nu = 0.02.)
    """
    chi = float(kinetic.contact_value(nu, 2))
    return (1.0 + nu * chi) ** 2 / chi
