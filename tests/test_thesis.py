"""The thesis-reproduction tools on synthetic data with known answers: normalised wall slip, power-law
fits across a sweep, iso-surfaces, multi-slice pattern labels and the findings report."""

import csv
import importlib.util
import math

import numpy as np
import pytest
from click.testing import CliRunner

from granpois.analysis import output, profiles, stats
from granpois.cli import main
from granpois.config import from_dict, tomllib
from granpois.errors import ConfigError
from sweeps import fake_sweep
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
    assert r.whole["y_low.T_w_over_T0"] == pytest.approx(r.fields["T"][0] / r.whole["T_0"], rel=ROUNDOFF)
    assert r.whole["y_low.dT_dn_over_T0"] == pytest.approx(r.whole["y_low.dT_dn"] / r.whole["T_0"], rel=ROUNDOFF)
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


# --- 2. power-law fits across a sweep --------------------------------------------------------------
def test_power_law_recovers_a_known_exponent_within_its_error():
    """y = 0.3 x^0.87 with 5 % Gaussian noise on 12 points (x from 0.01 to 0.32, the thesis' range):
    over 200 noise draws alpha lies within 3 sigma of 0.87 in >= 99 % (Gaussian: 99.7 %), the spread of
    alpha matches the reported error within 15 % (200 draws: the spread is known to 5 %), and chi^2/dof
    averages 1 within 0.05 (its mean over 200 x 10 dof has sd 0.022)."""
    rng = np.random.default_rng(11)
    x = np.geomspace(0.01, 0.32, 12)
    alphas, errs, chi2 = [], [], []
    for _ in range(200):
        y_true = 0.3 * x**0.87
        sigma = 0.05 * y_true
        y = y_true + sigma * rng.normal(size=x.size)
        f = stats.power_law(x, y, sigma)
        alphas.append(f.alpha)
        errs.append(f.alpha_err)
        chi2.append(f.chi2_dof)
    alphas, errs = np.array(alphas), np.array(errs)
    assert np.mean(np.abs(alphas - 0.87) < 3 * errs) >= 0.99
    assert np.std(alphas, ddof=1) == pytest.approx(np.mean(errs), rel=0.15)
    assert np.mean(chi2) == pytest.approx(1.0, abs=0.05)


def test_power_law_exact_and_bad_input():
    f = stats.power_law([1.0, 2.0, 4.0, 8.0], [2.0, 2.0 * 2**-0.5, 1.0, 2.0 * 8**-0.5])
    assert f.alpha == pytest.approx(-0.5, abs=1e-12) and f.A == pytest.approx(2.0, rel=1e-12)
    assert f.alpha_err == pytest.approx(0.0, abs=1e-10)  # no residual, equal weights: scaled covariance 0
    with pytest.raises(ValueError, match="x > 0 and y > 0"):
        stats.power_law([1.0, 2.0], [1.0, -1.0])


def test_fit_command_on_a_fake_sweep(tmp_path):
    """Two e_n groups with exponents 0.87 and 0.73 and 2 % noise, 8 widths, one point beyond the range
    and one without a summary: `granpois fit --by e_n --range` recovers each exponent within 3 sigma,
    leaves those points out and says why."""
    rng = np.random.default_rng(5)
    points = []
    exps = {0.99: 0.87, 0.9: 0.73}
    for e_n, a in exps.items():
        for W in (3.0, 5.0, 10.0, 20.0, 40.0, 80.0, 160.0, 320.0, 1.0):
            kn = 3.2 / W
            U = 2.0 * kn**a * (1 + 0.02 * rng.normal())
            points.append(({"e_n": e_n, "W_d": W}, {"Kn_enskog_mean": kn, "y_walls.U_w": U, "y_walls.U_w_err": 0.02 * U}))
    points.append(({"e_n": 0.99, "W_d": 640.0}, None))
    sweep = fake_sweep(tmp_path / "s", points, ("e_n", "W_d"))
    res = CliRunner().invoke(main, ["fit", str(sweep), "--y", "y_walls.U_w", "--x", "Kn_enskog_mean",
                                    "--by", "e_n", "--range", "0.005,0.7"])
    assert res.exit_code == 0, res.output
    doc = tomllib.loads((sweep / "fit_y_walls.U_w_vs_Kn_enskog_mean.toml").read_text())
    rows = list(csv.DictReader(l for l in (sweep / "fit_y_walls.U_w_vs_Kn_enskog_mean.csv").open() if not l.startswith("#")))
    assert len(rows) == 2 and len(doc["fit"]) == 2
    for r in doc["fit"]:
        assert abs(r["alpha"] - exps[r["e_n"]]) < 3 * r["alpha_err"], r
        assert r["n"] == 7 and r["weighted"]  # W = 1 and 3 (Kn = 3.2, 1.07) are outside the range
        assert any("outside" in s for s in r["skipped"])
    assert any("no summary yet" in s for s in doc["fit"][0]["skipped"])
    assert float(rows[0]["alpha"]) == pytest.approx(doc["fit"][0]["alpha"])
    bad = CliRunner().invoke(main, ["fit", str(sweep), "--y", "nope", "--x", "Kn_enskog_mean"])
    assert bad.exit_code == 2 and "--y 'nope'" in bad.output


# --- 3. iso-surfaces -------------------------------------------------------------------------------
def test_isosurface_of_a_gaussian_is_the_sphere_of_radius_sqrt_ln2():
    """f = exp(-r^2) on a grid of spacing h = 0.1 over [-2, 2]^3: the surface at 0.5 max is the sphere
    r = sqrt(ln 2). Marching cubes interpolates linearly along grid edges; the error of a linear
    interpolation of exp(-r^2) over one edge is <= h^2 max|f''| / 8 / |f'| ~ 2e-3 here, so every vertex
    radius is within 0.01 (a tenth of h) of sqrt(ln 2), and the vertices cover the whole sphere."""
    pytest.importorskip("skimage", reason="scikit-image (extra 'thesis') is not installed")
    from granpois.analysis import isosurface

    h = 0.1
    ax = np.arange(-2.0, 2.0 + h / 2, h)
    X, Y, Z = np.meshgrid(ax, ax, ax, indexing="ij")
    f = np.exp(-(X**2 + Y**2 + Z**2))
    s = isosurface.isosurface(f, spacing=(h, h, h), origin=(ax[0],) * 3)
    assert s.level == pytest.approx(0.5 * f.max())
    r = np.linalg.norm(s.vertices, axis=1)
    np.testing.assert_allclose(r, math.sqrt(math.log(2.0)), atol=0.01)
    assert len(s.faces) > 500
    np.testing.assert_allclose(s.vertices.mean(axis=0), 0.0, atol=0.01)  # centred: the sphere is whole
    with pytest.raises(ValueError, match="outside the field's range"):
        isosurface.isosurface(f, level=2.0)
    with pytest.raises(ValueError, match="must be 3D"):
        isosurface.isosurface(f[0])


def test_density_field_counts_particles_per_cell():
    """Two frames, 3 and 1 particles in cell (0, 0, 0) of a 2 x 2 x 2 grid of a 4^3 box (cells of 8 d^3):
    nu = 2 per frame x (pi/6) / 8 there, 0 elsewhere."""
    from granpois.analysis import isosurface

    pos = np.array([[[0.5, 0.5, 0.5], [1.0, 1.0, 1.0], [1.5, 0.2, 0.3]],
                    [[0.1, 0.1, 0.1], [3.0, 3.0, 3.0], [3.5, 3.5, 3.5]]])
    nu = isosurface.density_field(pos, (4.0, 4.0, 4.0), (2, 2, 2))
    assert nu[0, 0, 0] == pytest.approx(2.0 * math.pi / 6 / 8.0)
    assert nu[1, 1, 1] == pytest.approx(1.0 * math.pi / 6 / 8.0)
    assert nu.sum() == pytest.approx(3.0 * math.pi / 6 / 8.0)


def test_run_density_field_of_a_synthetic_3d_run(tmp_path):
    """A plates run (16 x 8 x 8 d) whose 2 frames hold a slab 3 < y < 5 of 20 000 spheres: on 8 x 4 x 4
    cells (2 d each) every particle is counted and only the y-cells 1 and 2 (centres y = 3, 5) hold
    any. The iso-surface at half the maximum interpolates between the empty centres y = 1, 7 and the full
    ones y = 3, 5, so it lies at y = 1 + 2 (nu_max / 2) / nu_cell ~ 2 (and ~ 6); with ~310 particles
    per cell and frame nu_max / nu_cell <= 1.25 (6 sigma of Poisson), so within 0.25 of y = 2 or 6."""
    from granpois.analysis import isosurface

    rng = np.random.default_rng(1)
    cfg = from_dict({"geometry": "plates", "W_d": 8.0, "L_W": 2.0, "D_W": 1.0, "nu": 0.05})
    n = 20000
    pos = np.stack([rng.random((2, n)) * 16, 3.0 + 2.0 * rng.random((2, n)), rng.random((2, n)) * 8], -1)
    run_dir = write_run(tmp_path / "r", cfg, np.array([0.0, 1.0]), pos, np.zeros_like(pos))
    nu, spacing, origin = isosurface.run_density_field(run_dir, 0.0, 1.0, bins=(8, 4, 4))
    np.testing.assert_allclose(spacing, 2.0)
    np.testing.assert_allclose(origin, 1.0)
    assert nu.sum() * 8.0 == pytest.approx(n * math.pi / 6)  # cell volume 8 d^3: every particle counted
    assert nu[:, [0, 3], :].sum() == 0.0
    one, _, _ = isosurface.run_density_field(run_dir, 0.9)  # the frame nearest t = 0.9, default bins
    assert one.sum() * np.prod(np.array(cfg.box) / one.shape) == pytest.approx(n * math.pi / 6)
    if importlib.util.find_spec("skimage") is not None:
        s = isosurface.isosurface(nu, spacing, origin)
        y = s.vertices[:, 1]
        assert np.all((np.abs(y - 2.0) < 0.25) | (np.abs(y - 6.0) < 0.25)), (y.min(), y.max())
    with pytest.raises(ConfigError, match="no frame"):
        isosurface.run_density_field(run_dir, 5.0, 6.0)


def test_isosurface_without_scikit_image_names_the_extra(monkeypatch):
    import sys

    from granpois.analysis import isosurface
    from granpois.optional import MissingDependency

    monkeypatch.setitem(sys.modules, "skimage.measure", None)  # import of it raises ImportError
    f = np.zeros((4, 4, 4))
    f[1:3, 1:3, 1:3] = 1.0
    with pytest.raises(MissingDependency, match=r"granpois\[thesis\]"):
        isosurface.isosurface(f)


# --- 4. pattern labels from every slice ------------------------------------------------------------
def _gauss(u, c, s):
    return np.exp(-((u - c) ** 2) / (2 * s**2))


# 3D fields over the span coordinates s = (x, y, z) in [0, 1)^3 (x along the stream, y across the
# plates, z the depth). All but the last two are the same in every XY slice.
PLATES_PATTERNS = {
    "homogeneous": lambda s: np.ones(len(s)),
    "plug": lambda s: _gauss(s[:, 1], 0.5, 0.1),
    "double wave": lambda s: _gauss(s[:, 1], 0.25, 1 / 16) + _gauss(s[:, 1], 0.75, 1 / 16),
    "slug": lambda s: _gauss(s[:, 0], 0.5, 0.1) * _gauss(s[:, 1], 0.5, 0.1),
    "symmetric wave": lambda s: 0.5 * (1 - np.cos(2 * np.pi * s[:, 1]) * (0.5 + 0.5 * np.cos(2 * np.pi * s[:, 0]))),
    # sinuous in x, the same in every slice: leading (1, 1) in the central slice already
    "asymmetric wave (sinuous)": lambda s: _gauss(s[:, 1], 0.5 + 0.25 * np.sin(2 * np.pi * s[:, 0]), 1 / 12),
    # a plug whose place across the channel changes with the depth: the central slice alone is a plug
    "asymmetric wave (between slices)": lambda s: _gauss(s[:, 1], 0.5 + 0.2 * np.sin(2 * np.pi * s[:, 2]), 1 / 12),
}


def _sample3(field, n, config, rng):
    lo = np.array([0.5 if w else 0.0 for w in config.walls])
    hi = np.array(config.box) - lo
    out = np.empty((0, 3))
    while len(out) < n:
        u = rng.random((4 * n, 3))
        out = np.vstack([out, lo + u[rng.random(4 * n) < field(u)] * (hi - lo)])
    return out[:n]


@pytest.mark.parametrize("name", list(PLATES_PATTERNS))
def test_every_pattern_between_plates_is_labelled_from_all_slices(name):
    """40 000 spheres between plates (28 x 14 x 14 d, z periodic), XY slabs z3, z5, z7 of 9: each field
    gets its label; the depth-dependent plug is an asymmetric wave decided by the differences between
    the slices (the central slice alone reads a plug), the others keep their one-slice labels."""
    from granpois.analysis import spectrum as sp
    from granpois.config import from_dict

    config = from_dict({"geometry": "plates", "W_d": 14.0, "L_W": 2.0, "D_W": 1.0})
    layout = sp.make_layout(config.box, config.walls, "plates")
    r = _sample3(PLATES_PATTERNS[name], 40000, config, np.random.default_rng(list(PLATES_PATTERNS).index(name)))
    res = sp.analyse_positions(layout, r[None])
    label, read, deciding, modes, _ = sp.read_labels(layout, res, 0.2, 10.0)[0]
    assert label == name.split(" (")[0], (name, label, modes, deciding)
    if name.endswith("(between slices)"):
        assert read == "xy@z3+xy@z5+xy@z7" and modes[0] == (0, 1) and (0, 1) in deciding
        ref = sp.Reading(layout.reference, modes)  # the reference slice alone: a plug
        assert sp.classify(ref)[0] == "plug"
    else:
        assert read != "xy@z3+xy@z5+xy@z7"


def test_duct_compares_mirror_slices_so_a_centred_rod_stays_a_plug():
    """In a duct (walls in y and z) the XY slices near a wall hold less of a centred rod than the
    central one; that is symmetric, so the mirror pair z3/z7 must agree (plug). A rod whose place in y
    changes with z (tilted) differs between z3 and z7: asymmetric wave."""
    from granpois.analysis import spectrum as sp
    from granpois.config import from_dict

    config = from_dict({"geometry": "duct", "W_d": 14.0, "L_W": 2.0, "D_W": 1.0})
    layout = sp.make_layout(config.box, config.walls, "duct")
    assert sp.slice_pairs(layout, "xy") == ((0, 2),)
    rng = np.random.default_rng(8)
    fields = {"plug": lambda s: _gauss(s[:, 1], 0.5, 0.1) * _gauss(s[:, 2], 0.5, 0.3),
              "asymmetric wave": lambda s: _gauss(s[:, 1], 0.5 + 0.5 * (s[:, 2] - 0.5), 0.08) * _gauss(s[:, 2], 0.5, 0.3)}
    for label, field in fields.items():
        r = _sample3(field, 60000, config, rng)
        got = sp.read_labels(layout, sp.analyse_positions(layout, r[None]), 0.2, 10.0)[0]
        assert got[0] == label, (label, got)


# --- 5. the findings report -----------------------------------------------------------------------
FAKE_FINDINGS = """
[[finding]]
id = "slip-alpha"
section = "4.1"
figure = "4.5"
sweep = "slip"
parameters = "e_n = 0.99"
claim = "U_w ~ Kn^0.87"
check = { kind = "power_law", y = "y_walls.U_w", x = "Kn_enskog_mean", where = { e_n = 0.99 }, range = [0.01, 0.32], value = 0.87, tol = 0.02 }

[[finding]]
id = "slip-alpha-wrong"
section = "4.1"
figure = "4.5"
sweep = "slip"
parameters = "e_n = 0.9"
claim = "U_w ~ Kn^0.5 (deliberately not the synthetic 0.73)"
check = { kind = "power_law", y = "y_walls.U_w", x = "Kn_enskog_mean", where = { e_n = 0.9 }, range = [0.01, 0.32], value = 0.5 }

[[finding]]
id = "slip-en"
section = "4.1"
figure = "4.4"
sweep = "slip"
parameters = "W/d = 100"
claim = "U_w larger for e_n = 0.99 than 0.9"
check = { kind = "compare", y = "y_walls.U_w", a = { e_n = 0.99, W_d = 100.0 }, b = { e_n = 0.9, W_d = 100.0 }, expect = ">" }

[[finding]]
id = "slip-trend-wrong"
section = "4.1"
figure = "4.4"
sweep = "slip"
parameters = "e_n = 0.99"
claim = "U_w decreases with Kn (false for the synthetic data)"
check = { kind = "trend", y = "y_walls.U_w", x = "Kn_enskog_mean", log = true, where = { e_n = 0.99 }, expect = "decreasing" }

[[finding]]
id = "low-kn"
section = "4.2"
figure = "4.10"
sweep = "slip"
parameters = "e_n = 0.99"
claim = "T_w = 0.6 at Kn <= 0.001"
check = { kind = "value", y = "y_walls.T_w", where = { e_n = 0.99 }, value = 0.6, tol = 0.1, kn_max = 0.001 }

[[finding]]
id = "tw-value"
section = "4.2"
figure = "4.10"
sweep = "slip"
parameters = "e_n = 0.99"
claim = "T_w = 0.6"
check = { kind = "value", y = "y_walls.T_w", where = { e_n = 0.99 }, value = 0.6, tol = 0.01 }

[[finding]]
id = "waves"
section = "5.4"
figure = "5.13"
sweep = "plates"
parameters = "plates"
claim = "an asymmetric wave forms"
check = { kind = "label", label = "asymmetric wave", where = { e_n = 0.85 } }

[[finding]]
id = "missing"
section = "3.2"
figure = "3.2"
sweep = "absent"
parameters = "-"
claim = "anything"
check = { kind = "value", y = "Q", value = 1.0 }
"""


def test_report_verdicts_on_a_fake_sweep(tmp_path):
    """Synthetic summaries (U_w = 2 Kn^0.87 for e_n = 0.99 and 1.6 Kn^0.73 for 0.9, 1 % noise, T_w = 0.6
    exactly with error 0.005; one point not run) and one spectrum summary: every finding gets the
    verdict its construction implies, and the report has one row per finding."""
    from granpois.thesis import findings as thesis, report

    rng = np.random.default_rng(2)
    points = []
    for e_n, (A, a) in {0.99: (2.0, 0.87), 0.9: (1.6, 0.73)}.items():
        for W in (100.0, 200.0, 400.0, 800.0, 1600.0):
            kn = 27.3 / W
            U = A * kn**a * (1 + 0.01 * rng.normal())
            points.append(({"e_n": e_n, "W_d": W}, {"Q": 0.1, "Kn_enskog_mean": kn, "y_walls.U_w": U,
                                                     "y_walls.U_w_err": 0.01 * U, "y_walls.T_w": 0.6,
                                                     "y_walls.T_w_err": 0.005}))
    points.append(({"e_n": 0.99, "W_d": 3200.0}, None))
    points[0][1]["warnings"] = ["the window is too short for the blocking criterion"]
    runs = tmp_path / "runs"
    fake_sweep(runs / "slip", points, ("e_n", "W_d"))
    plates = fake_sweep(runs / "plates", [({"e_n": 0.85}, {"Q": 0.2}), ({"e_n": 0.9}, {"Q": 0.2})], ("e_n",))
    (plates / "e_n=0.85" / "spectrum_summary.toml").write_text(
        output.toml_text({"label_counts": {"plug": 30, "asymmetric wave": 4, "slug": 0}}))
    (plates / "e_n=0.9" / "spectrum_summary.toml").write_text(  # not at the finding's e_n: left out
        output.toml_text({"label_counts": {"plug": 10, "asymmetric wave": 9}}))
    findings = tmp_path / "findings.toml"
    findings.write_text(FAKE_FINDINGS)
    out = tmp_path / "thesis.md"
    assert report.main(["--findings", str(findings), "--runs", str(runs), "--out", str(out)]) == 0
    got = {f["id"]: thesis.evaluate(f, runs) for f in thesis.load_findings(findings)}
    assert got["slip-alpha"]["verdict"] == "agrees", got["slip-alpha"]
    assert got["slip-alpha"]["points"] == "10/11"
    assert "1 of 10 points' bin warns" in got["slip-alpha"]["why"]
    assert got["slip-alpha-wrong"]["verdict"] == "differs"
    assert got["slip-en"]["verdict"] == "agrees"  # 2 x 0.273^0.87 = 0.65 against 1.6 x 0.273^0.73 = 0.62, 1 % errors
    assert got["slip-trend-wrong"]["verdict"] == "differs"
    assert got["low-kn"]["verdict"] == "not comparable" and "Kn <= 0.001" in got["low-kn"]["why"]
    assert got["tw-value"]["verdict"] == "agrees"
    assert got["waves"]["verdict"] == "agrees" and got["waves"]["ours"].startswith("4 of 34 frames")
    assert got["missing"]["verdict"] == "not yet run"
    text = out.read_text()
    rows = [line for line in text.splitlines() if line.startswith("| 4.") or line.startswith("| 5.") or line.startswith("| 3.")]
    assert len(rows) == 8
    assert "not yet run 1" in text and "differs 2" in text


def test_the_thesis_findings_file_is_valid_and_names_existing_sweeps(tmp_path):
    """configs/thesis/findings.toml: >= 28 findings with unique ids, each naming a sweep config of
    configs/thesis/; an unknown check kind is refused naming the file and the finding."""
    from pathlib import Path

    from granpois.errors import ConfigError
    from granpois.thesis import findings as thesis

    path = Path(__file__).parents[1] / "configs" / "thesis" / "findings.toml"
    findings = thesis.load_findings(path)
    assert len(findings) >= 28
    assert len({f["id"] for f in findings}) == len(findings)
    for f in findings:
        assert (path.parent / f"{f['sweep']}.toml").exists(), f["id"]
    bad = tmp_path / "findings.toml"
    bad.write_text(path.read_text().replace('kind = "trend"', 'kind = "guess"', 1))
    with pytest.raises(ConfigError, match=r"findings.toml: finding 3.1-slip-kn: check kind 'guess'"):
        thesis.load_findings(bad)
