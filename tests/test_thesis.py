"""The thesis-reproduction tools on synthetic data with known answers: normalised wall slip, power-law
fits across a sweep, iso-surfaces, multi-slice pattern labels and the findings report."""

import math

import numpy as np
import pytest

from granpois.analysis import profiles
from test_bin import H, PROFILES, channel, exact_frames, write_run

ROUNDOFF = 1e-10


# --- 1. normalised slip U_w/U_0 and d(U/U_0)/dy at the wall ---------------------------------------
def test_normalised_slip_of_an_exact_parabola(tmp_path):
    """Exact parabolic frames (test_bin's construction): U_w/U_0 and the wall gradient over U_0 follow
    from the exact bin values (the quadratic wall fit is exact for a parabola) to round-off."""
    U, dU = PROFILES["parabola"]
    yc, pos, vel = exact_frames(U, n_frames=16)
    F = pos.shape[0]
    run_dir = write_run(tmp_path / "r", channel(), np.arange(F) * 0.5, pos, vel)
    r = profiles.compute(run_dir, profiles.BinOptions(bins=(6,), t_from=0.0))
    exp_U = 0.5 * (U(yc - H) + U(yc + H))
    U_0 = 0.5 * (exp_U[2] + exp_U[3])  # 6 bins: the centre is the mean of the 2 central ones
    assert r.whole["U_0"] == pytest.approx(U_0, rel=ROUNDOFF)
    assert r.whole["y_low.U_w_over_U0"] == pytest.approx(exp_U[0] / U_0, rel=ROUNDOFF)
    assert r.whole["y_high.U_w_over_U0"] == pytest.approx(exp_U[-1] / U_0, rel=ROUNDOFF)
    assert r.whole["y_low.dUx_dn_over_U0"] == pytest.approx(dU(yc[0]) / U_0, rel=1e-8)
    assert r.whole["y_high.dUx_dn_over_U0"] == pytest.approx(-dU(yc[-1]) / U_0, rel=1e-8)
    assert r.whole["y_walls.U_w_over_U0"] == pytest.approx(exp_U[0] / U_0, rel=ROUNDOFF)  # symmetric flow
    # every frame has the same bin sums up to the +-delta offset, so the jackknife error is finite and small
    assert math.isfinite(r.whole_err["y_walls.U_w_over_U0"])


def test_normalised_slip_error_is_the_jackknife_of_the_ratio(tmp_path):
    """Random frames: the error of U_w/U_0 matches first-order propagation of the errors of U_w and U_0
    within 30 % (they are nearly uncorrelated here: independent noise per bin), and the summary carries it."""
    rng = np.random.default_rng(7)
    F, n, W = 400, 240, 12.0
    y = rng.random((F, n)) * W
    vx = 0.1 * y * (W - y) + 1.0 + rng.normal(size=(F, n))
    pos = np.stack([rng.random((F, n)) * W, y], -1)
    vel = np.stack([vx, rng.normal(size=(F, n))], -1)
    run_dir = write_run(tmp_path / "r", channel(), np.arange(F) * 1.0, pos, vel, bulk=True)
    r = profiles.compute(run_dir, profiles.BinOptions(bins=(6,), t_from=0.0, block=10))
    Uw, U0 = r.whole["y_low.U_w"], r.whole["U_0"]
    prop = abs(Uw / U0) * math.hypot(r.whole_err["y_low.U_w"] / Uw, r.whole_err["U_0"] / U0)
    assert r.whole_err["y_low.U_w_over_U0"] == pytest.approx(prop, rel=0.3)
    text = profiles.summary_toml(r, "granpois bin r")
    assert "U_w_over_U0_err" in text and "dUx_dn_over_U0" in text
