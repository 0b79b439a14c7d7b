"""The length-scale investigations (granpois.thesis.inv_lengths): mean free path formulas against hand
values, Table 3.1's widths, the normalisation fit on synthetic points, the shape of a sequence, and
NOT_RUN without sweeps."""

import math
from pathlib import Path

import pytest

from granpois.thesis import inv_lengths as L
from granpois.thesis.investigations import NOT_RUN, OPEN
from granpois.thesis.registry import registry

REAL_RUNS = Path("/work/wt-thesis/runs/thesis")


def test_lambda_formulas_match_hand_values():
    # nu = 0.01: n = 4 nu / pi = 0.0127324 per d^2; hand values to 1e-4 relative (rounding of the numbers below)
    lam = L.lambda_formulas(0.01)
    n = 0.04 / math.pi
    assert lam["2D Boltzmann 1/(2√2 n d)"] == pytest.approx(27.768, rel=1e-4)
    assert lam["2D Boltzmann 1/(2√2 n d)"] == pytest.approx(1 / (2 * math.sqrt(2) * n), rel=1e-12)
    # Henderson g(d) = (1 - 0.004375) / 0.9801 = 1.015840
    assert lam["2D Enskog, Henderson g(d) (ours)"] == pytest.approx(27.768 / 1.015840, rel=1e-4)
    assert lam["3D formula 1/(√2 π n d²), 2D n"] == pytest.approx(17.676, rel=1e-4)
    assert lam["3D formula, 3D n = 6ν/π"] == pytest.approx(1 / (math.sqrt(2) * math.pi * 0.06 / math.pi), rel=1e-12)
    assert lam["no √2: 1/(2 n d)"] == pytest.approx(39.270, rel=1e-4)
    # Verlet-Levesque differs from Henderson by nu^3/128/(1-nu)^4 = 8.1e-9 at nu = 0.01
    assert L.contact_value_2d(0.01, "henderson") - L.contact_value_2d(0.01, "verlet_levesque") == pytest.approx(
        1e-6 / 128 / 0.99**4, rel=1e-9)
    with pytest.raises(ValueError, match="allowed"):
        L.contact_value_2d(0.01, "bogus")


def test_table_widths_and_ratios():
    # N pi / (4 nu L): N = 200, nu = 0.01, L = 500 -> 10 pi = 31.4159
    assert L.table_width(200) == pytest.approx(10 * math.pi, rel=1e-12)
    assert L.table_width(10000) == pytest.approx(500 * math.pi, rel=1e-12)
    # a lambda that gives Kn exactly over W - d reproduces on that length only
    widths = [50.0, 100.0]
    kn = [30.0 / 49.0, 30.0 / 99.0]
    r = L.kn_ratios([30.0, 30.0], widths, kn)
    assert r["W - d"] == pytest.approx([1.0, 1.0], rel=1e-12)
    assert L.reproduces(r["W - d"]) and not L.reproduces(r["W/2"])
    assert not L.reproduces([1.0, math.nan])
    # one constant factor: mean 0.8, largest deviation 0.84 / 0.8 - 1 = 5 %
    c, dev = L.common_factor([0.76, 0.8, 0.84])
    assert c == pytest.approx(0.8) and dev == pytest.approx(0.05)
    assert math.isnan(L.common_factor([1.0, math.nan])[0])


def _synthetic_rows(alpha_true=0.8):
    """Points built so that U_w / sqrt(T_0) = 2 Kn^alpha_true exactly, with T_0 and U_0 that are no power
    laws of Kn (so raw U_w and U_w/U_0 are not that power law)."""
    rows = []
    for i, W in enumerate([85.0, 110.0, 140.0, 190.0, 270.0, 380.0, 500.0]):
        kn = 27.3 / W
        T0 = 100.0 * (1.0 + 30.0 * kn**2)
        U0 = 5.0 + 40.0 * kn
        uw = 2.0 * kn**alpha_true * math.sqrt(T0)
        rows.append({"name": f"p{i}", "has_summary": True, "e_n": 0.99, "W_d": W, "Kn_enskog_mean": kn,
                     "y_walls.U_w": uw, "y_walls.U_w_err": 0.01 * uw, "T_0": T0, "T_0_err": 1e-9 * T0,
                     "y_walls.U_w_over_U0": uw / U0, "y_walls.U_w_over_U0_err": 0.01 * uw / U0,
                     "y_walls.T_w": T0, "y_walls.T_w_err": 1e-9 * T0})
    return rows


def test_normalisation_fit_recovers_the_exponent_of_its_own_normalisation_only():
    rows = L.normalised_rows(_synthetic_rows(0.8), L.NORMALISATIONS)
    got = L.exponents(rows, "U_w/√T_0", "Kn_enskog_mean")[0.99]
    assert got["n"] == 6  # W = 85 has Kn = 0.321, outside the thesis range 0.01-0.32
    assert got["alpha"] == pytest.approx(0.8, abs=1e-9)  # exact power law: the estimator must return it
    assert got["chi2_dof"] == pytest.approx(0.0, abs=1e-12)
    for other in ("U_w (units √(g d))", "U_w/U_0"):
        assert abs(L.exponents(rows, other, "Kn_enskog_mean")[0.99]["alpha"] - 0.8) > 0.1
    # the error of a quotient: relative errors in quadrature
    q, e = L._quotient({"a": 4.0, "a_err": 0.4, "b": 4.0, "b_err": 0.8}, "a", "b", 0.5)
    assert q == pytest.approx(2.0) and e == pytest.approx(2.0 * math.hypot(0.1, 0.1))


def test_local_slopes_and_slope_crossing_of_a_curved_law():
    # log y = 0.5 log x - 0.1 log^2 x: local slope 0.5 - 0.2 log x equals 0.9 at x = exp(-2)
    rows = [{"name": str(i), "x": x, "y": math.exp(0.5 * math.log(x) - 0.1 * math.log(x) ** 2), "y_err": 1e-3}
            for i, x in enumerate([0.05, 0.08, 0.12, 0.2, 0.3])]
    for i, r in enumerate(rows):
        r["y_err"] = 1e-3 * r["y"]
    assert L.kn_for_slope(rows, "y", "x", 0.9) == pytest.approx(math.exp(-2.0), rel=1e-6)
    slopes = L.local_slopes(rows, "y", "x")
    assert len(slopes) == 3
    assert all(a1 > a2 for (_, a1, _), (_, a2, _) in zip(slopes, slopes[1:]))  # slope falls as x grows
    # a straight power law never reaches another slope: nan, not an overflow
    straight = [{"name": str(i), "x": x, "y": x**0.5, "y_err": 1e-3 * x**0.5} for i, x in enumerate([0.05, 0.1, 0.2, 0.3])]
    assert math.isnan(L.kn_for_slope(straight, "y", "x", 0.9))


def test_shape_of_a_sequence():
    assert L.shape([1, 2, 3], [0.1] * 3) == "rising"
    assert L.shape([3, 2, 1], [0.1] * 3) == "falling"
    assert L.shape([1, 1.05, 1.1], [0.1] * 3) == "flat"  # steps within 2 sigma
    assert L.shape([3, 2, 1, 2, 3], [0.1] * 5) == "minimum at 2"
    assert L.shape([1, 2, 1], [0.1] * 3) == "maximum at 1"
    assert L.shape([1, 2, 1, 2], [0.1] * 4) == "non-monotonic"


def test_scale_fit_finds_a_common_factor():
    ours, errs, thesis = [1.0, 2.0, 4.0], [0.1, 0.2, 0.4], [1.5, 3.0, 6.0]
    s = L.scale_fit(ours, errs, thesis)
    assert s["c"] == pytest.approx(1.5) and s["chi2_c"] == pytest.approx(0.0, abs=1e-20)
    assert s["chi2_1"] == pytest.approx(25 + 25 + 25)


def test_y_max_averages_interior_peaks_only():
    r = {"y_low.peak": "interior", "y_low.y_max": 10.0, "y_low.y_max_err": 3.0,
         "y_high.peak": "wall", "y_high.y_max": 0.0, "y_high.y_max_err": 0.0}
    assert L.y_max(r) == (10.0, 3.0)
    r.update({"y_high.peak": "interior", "y_high.y_max": 14.0, "y_high.y_max_err": 4.0})
    assert L.y_max(r) == (12.0, 2.5)


def test_not_run_without_sweeps(tmp_path):
    res = {inv.id: inv.run(tmp_path) for inv in L.INVESTIGATIONS}
    for key in ("fig-3-13-lambda0", "fig-3-6-shape", "fig-4-5-normalisation"):
        assert res[key].status == NOT_RUN
    # Table 3.1's closed forms need no runs: an answer, with the measured part marked as not run
    assert res["table-3-1-kn"].status == OPEN
    assert "ch3_table_kn (not yet run" in res["table-3-1-kn"].text
    assert [inv.id for inv in registry() if inv.id in res] == list(res)


@pytest.mark.skipif(not (REAL_RUNS / "ch4_slip_kn_en" / "index.csv").exists(), reason="no reduced campaign here")
def test_reads_a_real_sweep():
    res = L.fig_4_5(REAL_RUNS)
    assert res.status != NOT_RUN and "| U_w/U_0 | Kn_enskog_mean |" in res.text


def test_bin_mean_lambda_averages_the_local_enskog_path(tmp_path):
    f = tmp_path / "fields.csv"
    f.write_text("# comment\ny,nu,T\n0.5,0.01,1\n1.5,0.02,1\n2.5,0,1\n")  # an empty bin (nu = 0) is left out
    want = (L.lambda_formulas(0.01)["2D Enskog, Henderson g(d) (ours)"]
            + L.lambda_formulas(0.02)["2D Enskog, Henderson g(d) (ours)"]) / 2
    assert L.bin_mean_lambda(f) == pytest.approx(float(want), rel=1e-12)
    assert math.isnan(L.bin_mean_lambda(tmp_path / "missing.csv"))


def _fake_sweep(root: Path, name: str, base: dict, points: list[dict]):
    """A sweep directory as granpois sweep + bin leave it: sweep.toml ([base] and the swept keys), index.csv
    and per point a summary.toml with [centre], [mean_free_path] and [walls.y_low] / [walls.y_high]."""
    d = root / name
    d.mkdir(parents=True)
    keys = list(points[0]["swept"])
    base_text = "\n".join(f"{k} = {v}" for k, v in base.items())
    (d / "sweep.toml").write_text(f"keys = {keys!r}\n\n[base]\n{base_text}\n".replace("'", '"'))
    lines = ["index,name," + ",".join(keys) + ",config_hash"]
    for i, p in enumerate(points):
        pname = "_".join(f"{k}={v:g}" for k, v in p["swept"].items())
        lines.append(f"{i},{pname}," + ",".join(str(v) for v in p["swept"].values()) + ",0")
        (d / pname).mkdir()
        text = "[centre]\n" + "".join(f"{k} = {v}\n" for k, v in p["centre"].items())
        text += "[mean_free_path]\n" + "".join(f"{k} = {v}\n" for k, v in p["mfp"].items())
        for side in p.get("sides", ("y_low", "y_high")):
            text += f"[walls.{side}]\n" + "".join(
                f"{k} = {v!r}\n".replace("'", '"') for k, v in p["wall"].items())
        (d / pname / "summary.toml").write_text(text)
    (d / "index.csv").write_text("\n".join(lines) + "\n")


def test_fig_3_13_explained_when_a_lambda0_gives_the_thesis_ratios(tmp_path):
    # y_max / lambda_path = 2.4, 3.3, 4.8 exactly, with 5 % errors; the other lambdas do not give them
    points = []
    for nu, want in L.FIG_3_13.items():
        lam = 0.6 / nu  # no closed form: 1/(2 n_0 d) = 0.39 / nu, the Boltzmann one 0.28 / nu
        points.append({"swept": {"nu": nu},
                       "centre": {"nu_0": nu, "nu_0_err": 0.0},
                       "mfp": {"lambda_path": lam, "lambda_path_err": 0.0, "lambda_enskog_centre": 0.2 / nu,
                               "lambda_enskog_centre_err": 0.0, "lambda_enskog_mean": 0.2 / nu,
                               "lambda_path_with_walls": 0.3 / nu, "lambda_peculiar": 0.25 / nu},
                       "wall": {"peak": "interior", "y_max": want * lam, "y_max_err": 0.05 * want * lam}})
    _fake_sweep(tmp_path, "ch3_bimodality_nu", {"e_n": 0.9, "beta_w": 0.0, "W_d": 1570.0, "L_W": 0.63694,
                                                      "collisions_per_particle": 300.0},
                points)
    res = L.fig_3_13(tmp_path)
    assert res.status == L.EXPLAINED
    assert res.text.endswith("All three agree with: measured path length (lab frame).")


def test_fig_4_5_explained_when_u_w_over_u0_follows_the_thesis_exponents(tmp_path):
    # U_w/U_0 = 0.5 Kn^alpha_thesis exactly (1 % errors) at 6 widths per e_n; raw U_w = U_0 (U_w/U_0) with
    # U_0 = 100 / Kn is no such power law
    points = []
    for e_n, alpha in L.FIG_4_5.items():
        for W in (100.0, 140.0, 190.0, 270.0, 380.0, 500.0):
            kn = 27.34 / W
            ratio, u0 = 0.5 * kn**alpha, 100.0 / kn
            points.append({"swept": {"e_n": e_n, "W_d": W, "L_W": 500.0 / W}, "sides": ("y_walls",),
                           "centre": {"U_0": u0, "U_0_err": 0.0, "T_0": 100.0, "T_0_err": 1.0},
                           "mfp": {k: kn for k in L.KN_KEYS},
                           "wall": {"U_w_over_U0": ratio, "U_w_over_U0_err": 0.01 * ratio, "U_w": ratio * u0,
                                    "U_w_err": 0.01 * ratio * u0, "T_w": 100.0, "T_w_err": 1.0,
                                    "dUx_dn": 1.0, "dUx_dn_err": 0.1, "dUx_dn_over_U0": 1.0 / u0,
                                    "dUx_dn_over_U0_err": 0.1 / u0}})
    _fake_sweep(tmp_path, "ch4_slip_kn_en", {"nu": 0.01, "beta_w": -0.1}, points)
    res = L.fig_4_5(tmp_path)
    assert res.status == L.EXPLAINED
    follows = res.text.rsplit("follow from: ", 1)[1]
    assert "U_w/U_0 against Kn_enskog_mean" in follows and "U_w (units" not in follows
