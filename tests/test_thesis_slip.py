"""The investigations of granpois/thesis/inv_slip.py on synthetic data with known answers: the slip's slope
against e_n and its measures, the fixed-Kn comparison, the thesis' arithmetic (N from nu and the sizes,
the Enskog Kn), the config checks of the contradictions, the coverage of chapters 3-5 and the
findings' `qualitative` check kind."""

import math
from pathlib import Path

import numpy as np
import pytest

from granpois.errors import ConfigError
from granpois.thesis import findings as thesis
from granpois.thesis import inv_slip
from granpois.thesis.investigations import EXPLAINED, NOT_RUN, OPEN
from granpois.thesis.registry import registry

ROUNDOFF = 1e-10
FINDINGS = Path(__file__).parents[1] / "configs" / "thesis" / "findings.toml"
RUNS = Path(__file__).parents[1] / "runs" / "thesis"  # make thesis writes its sweeps here


# --- 1. the slip against e_n ------------------------------------------------------------------------
def test_weighted_slope_of_an_exact_line_and_its_error():
    """y = 2x + 1 exactly, equal errors sigma: slope 2 to round-off; its standard error sigma/sqrt(Sxx)
    (the textbook least-squares result, Sxx = sum (x - mean x)^2 = 5 for x = 0..3)."""
    s, se = inv_slip.weighted_slope([0, 1, 2, 3], [1, 3, 5, 7], [0.1] * 4)
    assert s == pytest.approx(2.0, rel=ROUNDOFF)
    assert se == pytest.approx(0.1 / math.sqrt(5.0), rel=ROUNDOFF)
    assert all(math.isnan(v) for v in inv_slip.weighted_slope([0, 1], [1, 2], [0.1, math.nan]))
    assert all(math.isnan(v) for v in inv_slip.weighted_slope([0.5], [1], [0.1]))


def test_ratio_propagates_relative_errors():
    """4 (10 %) / sqrt(16 (10 %)) = 1 with a relative error hypot(0.1, 0.05)."""
    r, e = inv_slip.ratio(4.0, 0.4, 16.0, 1.6, 0.5)
    assert r == pytest.approx(1.0, rel=ROUNDOFF)
    assert e == pytest.approx(math.hypot(0.1, 0.05), rel=ROUNDOFF)


def test_sign_word_uses_two_standard_errors():
    assert inv_slip.sign_word(1.0, 0.4) == "thesis"
    assert inv_slip.sign_word(-1.0, 0.4) == "opposite"
    assert inv_slip.sign_word(1.0, 0.6) == "within errors"
    assert inv_slip.sign_word(1.0, math.nan) == "no error bar"


def _bins(W=31.0, n=21):
    return (np.arange(n) + 0.5) * W / n


def test_wall_extrapolation_is_exact_for_a_parabola_and_a_line():
    """U = 1 + y (W - y): a quadratic through 5 bins is exact, so both walls extrapolate to U(0) = 1. U = y
    (no symmetry): the low wall gives 0, the high wall W, the mean W/2: each wall is read from its side."""
    W = 31.0
    y = _bins(W)
    err = np.full_like(y, 0.05)
    v, e = inv_slip.wall_extrapolation(y, 1.0 + y * (W - y), err, W)
    assert v == pytest.approx(1.0, abs=1e-9)
    v_line, _ = inv_slip.wall_extrapolation(y, y.copy(), err, W)
    assert v_line == pytest.approx(W / 2, rel=1e-12)
    # the error: half the root of the two walls' intercept variances, sigma^2 [inv(A^T A)]_const
    s = y[:5]
    A = np.vander(s, 3)
    var = 0.05**2 * np.linalg.inv(A.T @ A)[2, 2]
    assert e == pytest.approx(0.5 * math.sqrt(2 * var), rel=1e-9)
    assert all(math.isnan(x) for x in inv_slip.wall_extrapolation(y, y, np.zeros_like(y), W))


def test_interp_log_is_exact_for_y_linear_in_log_x():
    """y = log10 x: at x = 10^1.5 the value is 1.5, halfway between the points 10 and 100 (errors 0.2,
    0.4 -> hypot(0.1, 0.2)); outside the points it is nan."""
    v, e = inv_slip.interp_log([100.0, 1.0, 10.0], [2.0, 0.0, 1.0], [0.4, 0.1, 0.2], 10**1.5)
    assert v == pytest.approx(1.5, rel=ROUNDOFF)
    assert e == pytest.approx(math.hypot(0.1, 0.2), rel=ROUNDOFF)
    assert math.isnan(inv_slip.interp_log([1.0, 10.0], [0.0, 1.0], [0.1, 0.1], 20.0)[0])


def _point(nu, e_n, U_w, U_0, T_w=25.0, T_0=25.0, kn=None, W=31.0):
    row = {"y_walls.U_w": U_w, "y_walls.U_w_err": 0.01, "U_0": U_0, "U_0_err": 0.01,
           "y_walls.U_w_over_U0": U_w / U_0, "y_walls.U_w_over_U0_err": 0.001,
           "y_walls.T_w": T_w, "y_walls.T_w_err": 0.1, "T_0": T_0, "T_0_err": 0.1, "Kn_path": kn or 0.8}
    return {**row, "nu": nu, "e_n": e_n, "W": W, "beta_w": -0.1,
            "measures": inv_slip.point_measures(row, None, W)}


def test_en_slopes_separate_raw_slip_from_the_slip_over_U0():
    """A flow that speeds up as e_n falls: U_0 = 20 - 10 e_n, U_w = 0.5 U_0 + 0.1 e_n. The raw U_w falls with
    e_n (slope -4.9), U_w/U_0 = 0.5 + 0.1 e_n/U_0 rises (thesis' sign); U_w/sqrt(T_w) at T_w = 25 is U_w/5."""
    pts = [_point(0.015, e, 0.5 * (20 - 10 * e) + 0.1 * e, 20 - 10 * e) for e in (0.6, 0.8, 0.99)]
    (row,) = inv_slip.en_slopes(pts)
    s, se, word = row["slopes"]["U_w"]
    assert s == pytest.approx(-4.9, rel=1e-9) and word == "opposite"
    assert row["slopes"]["U_w/U_0"][0] > 0 and row["slopes"]["U_w/U_0"][2] == "thesis"
    assert row["slopes"]["U_w/sqrt(T_w)"][0] == pytest.approx(-4.9 / 5.0, rel=1e-9)
    assert math.isnan(row["slopes"]["U(wall), extrapolated"][0])  # no fields.csv: not estimated
    assert row["e_n"] == (0.6, 0.99) and row["n"] == 3
    assert inv_slip.slip_status([row]) == EXPLAINED
    # the slip a fixed fraction of U_0 less a constant: U_w/U_0 also grows as e_n falls, against the thesis
    flat = [_point(0.015, e, 0.5 * (20 - 10 * e) - 0.5, 20 - 10 * e) for e in (0.6, 0.8, 0.99)]
    assert inv_slip.slip_status(inv_slip.en_slopes(flat)) == OPEN


def test_fixed_kn_interpolates_each_e_n_to_a_common_kn():
    """y = log10 Kn + 2 e_n along each e_n's widths: at the common Kn the values differ by 2 per unit e_n,
    so the slope is 2 exactly (the interpolation is exact for y linear in log Kn)."""
    pts = []
    for e_n, kns in ((0.9, (0.1, 0.2, 0.4)), (0.99, (0.05, 0.1, 0.2))):
        for kn in kns:
            p = _point(0.01, e_n, 1.0, 2.0, kn=kn)
            p["measures"]["U_w"] = (math.log10(kn) + 2 * e_n, 0.01)
            pts.append(p)
    res = inv_slip.fixed_kn(pts, "Kn_path", "U_w")
    assert res["kn"] == pytest.approx(math.sqrt(0.1 * 0.2), rel=ROUNDOFF)
    assert res["slope"][0] == pytest.approx(2.0, rel=1e-9)
    assert res["at"][0.9][0] == pytest.approx(math.log10(res["kn"]) + 1.8, rel=1e-9)
    assert inv_slip.fixed_kn(pts[:3], "Kn_path", "U_w") is None  # one e_n: nothing to compare


def test_the_slip_investigation_without_sweeps_is_not_run(tmp_path):
    res = inv_slip.run_slip_en(tmp_path)
    assert res.status == NOT_RUN and "ch4_wall_en_nu" in res.text


@pytest.mark.skipif(not (RUNS / "ch4_wall_en_nu" / "index.csv").exists(), reason="make thesis has not run here")
def test_the_slip_investigation_reads_a_real_sweep():
    """make thesis's ch4_wall_en_nu and ch4_slip_kn_en are read: the slope table has the nu = 0.015 row with a
    verdict word per measure, and the fixed-Kn part its Kn_path rows."""
    res = inv_slip.run_slip_en(RUNS)
    assert res.status in (EXPLAINED, OPEN)
    row = next(line for line in res.text.splitlines() if line.startswith("| ch4_wall_en_nu | 0.015 |"))
    assert row.count("(") == len(inv_slip.MEASURES) + 1  # the points' count and one word per measure
    assert "| Kn_path |" in res.text


# --- 2. the thesis against itself -------------------------------------------------------------------
def test_particle_numbers_from_nu_and_the_sizes():
    """By hand: Fig. 3.6, 0.01 x 589.05 x 200 / (pi/4) = 1500.0; Table 3.1's O(1) row, 0.01 x 500 x 30.4 /
    (pi/4) = 193.5; chapter 5's box, 0.15 x 120 x 60 x 60 / (pi/6) = 123759."""
    assert inv_slip.n_disks(0.01, 589.05, 200.0) == pytest.approx(1500.0, abs=0.05)
    assert inv_slip.n_disks(0.01, 500.0, 30.4) == pytest.approx(193.54, abs=0.01)
    assert inv_slip.n_spheres(0.15, 120.0, 60.0, 60.0) == pytest.approx(123758.9, abs=0.1)
    rows = {r[0]: r for r in inv_slip.caption_rows()}
    assert rows["Fig. 3.8"][6] == pytest.approx(0.1 * 187 * 63 / (math.pi / 4), rel=ROUNDOFF)
    assert abs(rows["Fig. 5.16 as printed, L:W:D = 1:15:1"][7]) > 0.9  # the printed ratio cannot hold N = 14000


def test_enskog_kn_tends_to_the_dilute_disk_gas():
    """At nu -> 0, lambda = 1/(2 sqrt(2) n d) with n = 4 nu/(pi d^2) (the contact value g(d) -> 1)."""
    nu = 1e-7
    assert inv_slip.kn_enskog(nu, 1.0) == pytest.approx(math.pi / (8 * math.sqrt(2) * nu), rel=1e-5)


def test_power_interp_and_log_misfit():
    """y = 3 x^-0.5 exactly: the log-log line through the two nearest points gives it inside and outside;
    ours twice theirs everywhere is a misfit of log 2."""
    x = [10.0, 50.0, 250.0]
    y = [3 * v**-0.5 for v in x]
    for x0 in (30.4, 391.0, 1570.0):
        assert inv_slip.power_interp(x, y, x0) == pytest.approx(3 * x0**-0.5, rel=1e-12)
    assert inv_slip.log_misfit([2.0, 0.2], [1.0, 0.1]) == pytest.approx(math.log(2.0), rel=ROUNDOFF)


def test_config_check_flags_the_less_plausible_value(tmp_path):
    (tmp_path / "a.toml").write_text('beta_w = 0.5\n# thesis size: W_d = [25.0, 250.0, 2500.0]\n'
                                     '[sweep]\nbeta_w = [-0.9, 0.9]\n')
    shown, flagged = inv_slip.config_check(("a.toml", "beta_w", 0.9), tmp_path)
    assert flagged and "-0.9, 0.9" in shown
    assert not inv_slip.config_check(("a.toml", "beta_w", 0.3), tmp_path)[1]
    assert inv_slip.config_check(("a.toml", None, "2500.0"), tmp_path)[1]
    assert inv_slip.config_check(("missing.toml", "beta_w", 0.9), tmp_path) == ("missing.toml: missing", False)


def test_errata_are_open_while_a_config_takes_the_less_plausible_value(tmp_path):
    """Only the square duct's config present: beta_w = -0.6 (the caption's) flags nothing, +0.6 (the text's,
    as plausible as the caption's) is flagged for a decision."""
    (tmp_path / "ch5_duct_square.toml").write_text("beta_w = -0.6\n")
    assert inv_slip.run_errata(tmp_path / "runs", tmp_path).status == EXPLAINED
    (tmp_path / "ch5_duct_square.toml").write_text("beta_w = 0.6\n")
    res = inv_slip.run_errata(tmp_path / "runs", tmp_path)
    assert res.status == OPEN and "**flagged**: ch5_duct_square.toml: beta_w = 0.6" in res.text


# --- 3. coverage ---------------------------------------------------------------------------------------
def test_every_figure_of_chapters_3_to_5_is_covered_by_findings_rows():
    """The committed findings: every figure 3.1-5.27 is mapped (or listed as without a result) and every
    mapped row exists; deleting a row makes it missing and the investigation open."""
    cov = inv_slip.coverage(thesis.load_findings(FINDINGS))
    assert cov["unlisted"] == [] and cov["missing"] == []
    assert set(inv_slip.COVERAGE).isdisjoint(inv_slip.NO_RESULT)
    fewer = [f for f in thesis.load_findings(FINDINGS) if f["id"] != "4.2-slip-en"]
    assert ("4.2", "4.2-slip-en") in inv_slip.coverage(fewer)["missing"]


def test_the_coverage_investigation_reports_a_deleted_row(tmp_path):
    text = FINDINGS.read_text()
    start = text.index('[[finding]]\nid = "4.5-merge"')
    cut = tmp_path / "findings.toml"
    cut.write_text(text[:start] + text[text.index("[[finding]]", start + 5):])
    res = inv_slip.run_coverage(tmp_path / "runs", cut)
    assert res.status == OPEN and "4.5-merge (Fig. 4.5)" in res.text
    assert inv_slip.run_coverage(tmp_path / "runs", FINDINGS).status == EXPLAINED
    assert inv_slip.run_coverage(tmp_path / "runs", tmp_path / "none.toml").status == NOT_RUN


def test_the_registry_holds_the_three_investigations():
    ids = [inv.id for inv in registry()]
    assert {"slip-en", "thesis-errata", "coverage"} <= set(ids)


# --- the findings' qualitative check kind -------------------------------------------------------------
def test_a_qualitative_finding_needs_a_reason_and_reads_no_points(tmp_path):
    row = ('[[finding]]\nid = "x"\nsection = "4.1"\nfigure = "4.7a"\nsweep = "no_such_sweep"\nparameters = "p"\n'
           'claim = "c"\ncheck = { kind = "qualitative", reason = "a shape" }\n')
    path = tmp_path / "f.toml"
    path.write_text(row)
    (f,) = thesis.load_findings(path)
    got = thesis.evaluate(f, tmp_path)
    assert (got["verdict"], got["why"], got["points"]) == ("not comparable", "a shape", "—")
    path.write_text(row.replace(', reason = "a shape"', ""))
    with pytest.raises(ConfigError, match=r"f.toml: finding x: a qualitative check needs a reason"):
        thesis.load_findings(path)
