"""The LAMMPS side of `make bench-lammps` (bench.lammps): the contact mapping and one short scene.

Needs the `lammps` wheel (and `mpich`): `make bench-lammps` installs both into .venv-lammps; run
these there with `.venv-lammps/bin/python -m pytest -q tests/test_lammps.py`. Elsewhere they are
skipped, saying so.
"""

import math

import numpy as np
import pytest

from bench.lammps import contact

try:
    from bench.lammps.driver import load_lammps

    load_lammps()
    MISSING = None
except ImportError as exc:  # LammpsMissing is an ImportError
    MISSING = str(exc)

needs_lammps = pytest.mark.skipif(MISSING is not None, reason=f"LAMMPS not installed: {MISSING}")


@pytest.mark.parametrize("e", [0.5, 0.9, 0.99, 1.0])
def test_spring_dashpot_formula_inverts(e):
    kn, gamma = contact.spring_dashpot(0.01, e, 0.5)
    assert contact.restitution(kn, gamma, 0.5) == pytest.approx(e, rel=1e-12)
    # the damped half period is the contact time
    assert math.pi / math.sqrt(kn / 0.5 - gamma**2 / 4) == pytest.approx(0.01, rel=1e-12)


def test_wall_damping_limits():
    assert contact.wall_gamma_t(-1.0, 0.01) == 0.0
    assert math.exp(-contact.wall_gamma_t(-0.6, 0.01) * 0.01) == pytest.approx(0.6, rel=1e-12)
    with pytest.raises(ValueError, match="beta_w = 0.5"):
        contact.wall_gamma_t(0.5, 0.01)


@needs_lammps
@pytest.mark.parametrize("e_n", [0.9, 0.7])
def test_binary_collision_restitution_in_lammps(e_n):
    """Head-on collisions at dt = t_c/50: the formula's e_n to 1e-3 (the step grid moves it by a few
    1e-4), and to 1e-5 after the one-step calibration (the same collisions, so deterministic)."""
    from bench.lammps import impacts

    mean, spread = impacts.pair_restitution(contact.contact(0.01, e_n, 1.0, -1.0))
    assert abs(mean - e_n) < 1e-3
    c, cal = impacts.calibrated(0.01, e_n, 1.0, -1.0)
    assert abs(cal["calibrated"][0] - e_n) < 1e-5
    # linear spring: the restitution does not depend on the impact speed
    assert impacts.pair_restitution(c, speed=10.0)[0] == pytest.approx(cal["calibrated"][0], abs=2e-4)


@needs_lammps
@pytest.mark.parametrize("angle", [10.0, 45.0, 80.0])
def test_wall_impact_matches_beta_w(angle):
    """beta_w = -0.6 to 0.01 (one time step more or less of damping), e_w = 1 run as E_W_MAX to 1e-4."""
    from bench.lammps import impacts

    r = impacts.wall_impact(0.01, 1.0, -0.6, angle)
    assert r["beta_w"] == pytest.approx(-0.6, abs=0.01)
    assert r["e_w"] == pytest.approx(contact.E_W_MAX, abs=1e-4)


@needs_lammps
def test_short_hcs_cools_at_the_enskog_haff_rate():
    """N = 400 spheres, nu = 0.1, e_n = 0.9 from a cubic lattice at T = 1, t = 0 .. 3 in LAMMPS:
    zeta* = 2 d(T^-1/2)/dt within 15 % of (1 - e^2) omega_E / 3 (one replica of N = 400 scatters by
    about 4 %; the lattice start and a2 move it by a few %), and kinetic energy only ever decreases."""
    from bench.lammps.driver import Lammps, Scene
    from bench.lammps.impacts import calibrated
    from bench.lammps.scenes import hcs_observables

    nu, n_side = 0.1, 8
    n = n_side**3  # 512
    edge = (n * math.pi / 6 / nu) ** (1 / 3)
    grid = (np.arange(n_side) + 0.5) * edge / n_side
    x = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), axis=-1).reshape(-1, 3)
    rng = np.random.default_rng(3)
    v = rng.normal(size=(n, 3))
    v -= v.mean(axis=0)
    v /= math.sqrt((v * v).mean())
    omega = 24 * nu * (1 - nu / 2) / (1 - nu) ** 3 / math.sqrt(math.pi)
    c, _ = calibrated(0.01 / omega, 0.9, 1.0, -1.0)
    times, vs = [0.0], []
    with Lammps(Scene(3, (edge,) * 3, c, x, v)) as lmp:
        vs.append(lmp.state()[1])
        for k in range(1, 31):
            lmp.advance(0.1 * k)
            times.append(0.1 * k)
            vs.append(lmp.state()[1])
    vs = np.array(vs)
    energy = (vs**2).sum(axis=(1, 2))
    assert np.all(np.diff(energy) <= 1e-9 * energy[0])
    obs = hcs_observables(np.array(times), vs)
    assert obs["zeta"] == pytest.approx((1 - 0.81) * omega / 3, rel=0.15)
