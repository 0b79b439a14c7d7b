"""The engine's collisional stress profile (config stress_bins) and the stress columns of `bin`.

Scripted collisions have exact answers: a pair collision puts dp_i,a r_ij,b into the bins its
segment r_j -> r_i crosses, in proportion to the length inside each; a wall collision does the same
along the half diameter between the centre and the wall. Summed over all bins, the pair part must be
the engine's virial to round-off. Tolerances 1e-12: a few floating-point operations per value.
"""

import math

import numpy as np
import pytest

from granpois.config import from_dict
from granpois.engine import codes
from granpois.engine.loop import advance as kernel
from granpois.errors import ConfigError
from granpois.state import initial_system
from granpois.testing import run_until, scripted_system

TOL = 1e-12


def stress(system) -> np.ndarray:
    return system.acc[codes.NACC:].reshape(-1, codes.NSTRESS)


def test_pair_collision_splits_its_transfer_by_the_segment_length_in_each_bin():
    # W = 8 in 4 bins of 2. j rests at (3, 3.7); i at (4.8, 4.3) flies along -x at speed 1 and touches j
    # at t = 1 with r_ij = (0.8, 0.6). e = 0.5: dp_i = -(1+e)/2 (u_ij.n) n = 0.6 n = (0.48, 0.36).
    # The segment y in [3.7, 4.3] lies half in bin 1 [2, 4) and half in bin 2 [4, 6).
    sys_ = scripted_system("channel", [[4.8, 4.3], [3.0, 3.7]], [[-1.0, 0.0], [0.0, 0.0]], stress_bins=4, e_n=0.5)
    run_until(sys_, 1.5)
    assert sys_.counts[codes.C_PAIR] == 1
    S = stress(sys_)
    for k in (1, 2):
        assert S[k, codes.S_XX] == pytest.approx(0.5 * 0.48 * 0.8, rel=TOL)
        assert S[k, codes.S_XY] == pytest.approx(0.5 * 0.48 * 0.6, rel=TOL)
        assert S[k, codes.S_YY] == pytest.approx(0.5 * 0.36 * 0.6, rel=TOL)
    assert np.all(S[[0, 3]] == 0.0)


def test_wall_collision_adds_its_transfer_along_the_half_diameter():
    # one particle hits the lower wall (y = 0) with v = (2, -1), e_w = 0.5, beta_w = 0.25; 8 stress bins of 1
    sys_ = scripted_system("channel", [[3.0, 1.5]], [[2.0, -1.0]], stress_bins=8, e_w=0.5, beta_w=0.25)
    run_until(sys_, 1.5)
    S = stress(sys_)
    dpx, dpy = -0.25 * 2.0 - 2.0, 0.5 * 1.0 + 1.0
    ry = 0.5  # centre minus wall
    assert S[0, codes.S_XY] == pytest.approx(dpx * ry, rel=TOL)
    assert S[0, codes.S_YY] == pytest.approx(dpy * ry, rel=TOL)
    assert S[0, codes.S_XX] == 0.0
    assert np.all(S[1:] == 0.0)


@pytest.mark.parametrize("geometry", ["channel", "plates", "duct"])
def test_pair_stress_summed_over_bins_is_the_virial(geometry):
    # smooth walls (beta = -1) give no dp_x and have r_x = 0: they add nothing to the xx and xy sums,
    # which must then be the pair virial's
    cfg = from_dict(dict(geometry=geometry, nu=0.3, W_d=14.0, L_W=1.0, stress_bins=7, e_n=0.9, beta_w=-1.0,
                         beta_w_span=-1.0, g=0.0, t_end=20.0))
    s = initial_system(cfg)
    status, _ = kernel(s.state, 20.0, 10**6, 2**62)
    assert status == codes.ST_REACHED
    total = stress(s).sum(axis=0)
    vir = s.acc[codes.A_VIRIAL:codes.A_VIRIAL + 9].reshape(3, 3)  # [a, c] = r_a dp_c
    assert s.counts[codes.C_PAIR] > 500
    assert total[codes.S_XX] == pytest.approx(vir[0, 0], rel=1e-12)
    assert total[codes.S_XY] == pytest.approx(vir[1, 0], rel=1e-12)


def test_stress_bins_off_keeps_the_accumulators_small():
    s = initial_system(from_dict(dict(geometry="channel", nu=0.1, W_d=10.0)))
    assert s.acc.shape == (codes.NACC,)


def test_stress_bins_need_walls():
    with pytest.raises(ConfigError, match="stress_bins"):
        from_dict(dict(geometry="periodic", stress_bins=10))
    with pytest.raises(ConfigError, match="stress_bins"):
        from_dict(dict(geometry="channel", stress_bins=-1))


def test_bin_momentum_balance_in_a_driven_channel(tmp_path):
    """Steady driven channel: the total shear stress of `bin` balances gravity, dP_xy/dy = n g.

    Dense enough (nu = 0.25) that the collisional part is ~40 % of the stress (checked > 20 %): without it
    the slope is 0.61. Tolerance 3 %: the slope's standard error on this run is ~1 % (three seeds gave
    0.9996, 0.9995, 0.9993).
    """
    from granpois.analysis import profiles
    from granpois.simulation import Run

    cfg = from_dict(dict(geometry="channel", nu=0.25, W_d=24.0, L_W=1.0, e_n=0.95, beta_w=0.0, g=0.1,
                         stress_bins=24, t_end=600.0, frame_dt=1.0, checkpoint_dt=1e9))
    Run.create(cfg, tmp_path / "run").advance(quiet=True)
    r = profiles.compute(tmp_path / "run", profiles.BinOptions(bins=(12,), t_from=150.0))
    y, n, P, Pc = r.coords["y"], r.fields["n"], r.fields["Pxy"], r.fields["Pxy_coll"]
    h = 24.0 / 12
    G = 0.1 * (np.cumsum(n) * h - n * h / 2)  # g int_0^y n at the bin centres
    G -= 0.1 * n.sum() * h / 2  # from the centreline
    bulk = slice(1, -1)  # the wall bins hold the contact layer: a bin average is not a point value there
    slope = np.polyfit(G[bulk], P[bulk], 1)[0]
    assert slope == pytest.approx(1.0, abs=0.03)
    assert np.mean(np.abs(Pc[bulk])) > 0.2 * np.mean(np.abs(P[bulk]))
    assert math.isfinite(r.errors["Pxy"][3])
    np.testing.assert_allclose(r.fields["N1"], r.fields["Pxx"] - r.fields["Pyy"], rtol=1e-12, atol=1e-15)
    profiles.write(r, "granpois bin")
    header = [line for line in (tmp_path / "run" / "fields.csv").read_text().splitlines() if not line.startswith("#")][0]
    assert {"Txy", "Pxy_coll", "Pxy", "Pxx", "Pyy", "N1", "N1_err"} <= set(header.split(","))
