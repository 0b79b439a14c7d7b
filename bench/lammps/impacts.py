"""Single collisions measured in LAMMPS: the pair restitution and the wall's (e_w, beta_w) over impact angles.

Each impact is a two-body (or one-body) LAMMPS scene run until the contact is over; the measured
restitution is the ratio of the normal (tangential) velocity after to before. These check the
formulas of bench.lammps.contact inside LAMMPS itself (its force law, its integrator at dt = t_c/50).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .contact import Contact, contact
from .driver import Lammps, Scene


PHASES = 8  # contact starts spread over one time step


def pair_restitution(c: Contact, speed: float = 1.0, dim: int = 3) -> tuple[float, float]:
    """Head-on collisions of two particles at relative speed `speed`, the contact starting at PHASES
    points within a time step: mean and spread (standard deviation) of -g'/g."""
    e = [_head_on(c, speed, dim, 0.05 + k / PHASES * c.dt * speed) for k in range(PHASES)]
    return float(np.mean(e)), float(np.std(e))


def _head_on(c: Contact, speed: float, dim: int, gap: float) -> float:
    box = 20.0
    x = np.full((2, dim), box / 2)
    x[0, 0], x[1, 0] = box / 2 - 0.5 - gap / 2, box / 2 + 0.5 + gap / 2
    v = np.zeros((2, dim))
    v[0, 0], v[1, 0] = speed / 2, -speed / 2
    scene = Scene(dim, (box,) * dim, c, x, v)
    with Lammps(scene) as lmp:
        lmp.advance(gap / speed + 2.0 * c.t_c)
        _, v1 = lmp.state()
    return float((v1[1, 0] - v1[0, 0]) / speed)


def wall_impact(t_c: float, e_w: float, beta_w: float, angle_deg: float, speed: float = 1.0, dim: int = 2) -> dict:
    """One particle hitting the wall y = 0 at angle_deg from the normal: measured e_w and beta_w."""
    c = contact(t_c, 1.0, e_w, beta_w)
    box = 20.0
    gap = 0.05
    a = math.radians(angle_deg)
    vn, vt = speed * math.cos(a), speed * math.sin(a)
    x = np.full((1, dim), box / 2)
    x[0, 1] = 0.5 + gap
    v = np.zeros((1, dim))
    v[0, 0], v[0, 1] = vt, -vn
    scene = Scene(dim, (box,) * dim, c, x, v, walls_y=True)
    with Lammps(scene) as lmp:
        lmp.advance(gap / vn + 2.0 * t_c)
        _, v1 = lmp.state()
    out = {"angle_deg": angle_deg, "e_w": float(v1[0, 1] / vn)}
    out["beta_w"] = float(-v1[0, 0] / vt) if vt else math.nan
    return out


def calibrated(t_c: float, e_n: float, e_w: float, beta_w: float) -> tuple[Contact, dict]:
    """The contact with gamma_n of the pair rescaled so that LAMMPS' head-on collisions give e_n.

    The formula's gamma_n gives a measured e_n slightly off (the integrator at dt = t_c/50); with
    ln e ~ gamma_n t_c, one rescaling gamma_n *= ln(e_n) / ln(e_measured) removes it, and the second
    measurement checks it. Returns the contact and {formula, calibrated}: measured (mean, spread).
    """
    c = contact(t_c, e_n, e_w, beta_w)
    first = pair_restitution(c)
    if e_n >= 1.0:
        return c, {"formula": first, "calibrated": first, "gamma_scale": 1.0}
    scale = math.log(e_n) / math.log(first[0])
    omega_d = math.pi / t_c
    gamma = c.gamma_n_pair * scale
    c2 = dataclasses.replace(c, gamma_n_pair=gamma, kn_pair=0.5 * (omega_d**2 + gamma**2 / 4.0))
    return c2, {"formula": first, "calibrated": pair_restitution(c2), "gamma_scale": scale}
