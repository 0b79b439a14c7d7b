"""Kinetic theory of elastic hard disks (dim = 2) and spheres (dim = 3): contact values, mean free paths.

Units d = m = 1. Every function takes the volume (area) fraction nu and works elementwise on arrays.
Formulas: docs/references.md, Enskog theory (checked against tabulated values in the tests).
  - contact value g(d): Henderson (1975) for disks, (1 - 7 nu/16)/(1 - nu)^2;
    Carnahan-Starling (1969) for spheres, (1 - nu/2)/(1 - nu)^3;
  - dilute (Boltzmann) mean free path: 1/(2 sqrt 2 n d) in 2D, 1/(sqrt 2 pi n d^2) in 3D;
  - Enskog mean free path lambda_E = lambda_dilute / g(d) = <|c|>/omega, with the Enskog collision
    frequency omega = 2^(dim-1) n d^(dim-1) g(d) sqrt(pi T) and the Maxwellian mean speed <|c|>.
"""

from __future__ import annotations

import math

import numpy as np


def particle_volume(dim: int) -> float:
    """Area (2D) or volume (3D) of one particle of diameter 1."""
    return math.pi / 4 if dim == 2 else math.pi / 6


def number_density(nu, dim: int):
    """Number density n = nu / v_p."""
    return np.asarray(nu, dtype=np.float64) / particle_volume(dim)


def contact_value(nu, dim: int):
    """Pair correlation at contact g(d): Henderson (2D) or Carnahan-Starling (3D)."""
    nu = np.asarray(nu, dtype=np.float64)
    if dim == 2:
        return (1.0 - 7.0 * nu / 16.0) / (1.0 - nu) ** 2
    return (1.0 - nu / 2.0) / (1.0 - nu) ** 3


def mean_free_path_dilute(nu, dim: int):
    """Boltzmann mean free path of a dilute gas at volume fraction nu (no g(d))."""
    n = number_density(nu, dim)
    with np.errstate(divide="ignore"):
        if dim == 2:
            return 1.0 / (2.0 * math.sqrt(2.0) * n)
        return 1.0 / (math.sqrt(2.0) * math.pi * n)


def mean_free_path_enskog(nu, dim: int):
    """Enskog mean free path lambda_dilute / g(d)."""
    return mean_free_path_dilute(nu, dim) / contact_value(nu, dim)


def mean_speed(T, dim: int):
    """Mean speed <|c|> of a Maxwellian at granular temperature T = <c.c>/dim."""
    T = np.asarray(T, dtype=np.float64)
    return np.sqrt(math.pi * T / 2.0) if dim == 2 else np.sqrt(8.0 * T / math.pi)


def collision_frequency(nu, T, dim: int):
    """Enskog collision frequency per particle, 2^(dim-1) n g(d) sqrt(pi T) (d = m = 1)."""
    return 2.0 ** (dim - 1) * number_density(nu, dim) * contact_value(nu, dim) * np.sqrt(math.pi * np.asarray(T))
