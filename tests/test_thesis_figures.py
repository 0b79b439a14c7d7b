"""The thesis figures (granpois.thesis.figures) on fake sweeps with known values: the plotted data of
each family, the PNGs written, a family without results listed as not yet run, and the report's
Figures section."""

import math

import numpy as np
import pytest

from granpois.analysis import output
from granpois.thesis import figures as F
from sweeps import fake_sweep

ROUNDOFF = 1e-9


def _mass_flow_points():
    """Q = 2 - beta_w - 0.5 log10 Kn at Kn = 27.3 / W (the point order shuffled); one point not run."""
    pts = []
    for W in (250.0, 10.0, 50.0):
        for b in (1.0, -0.9, 0.0):
            kn = 27.3 / W
            pts.append(({"beta_w": b, "W_d": W}, {"Kn_enskog_mean": kn, "Q": 2.0 - b - 0.5 * math.log10(kn),
                                                   "Q_err": 0.01}))
    pts.append(({"beta_w": 0.0, "W_d": 500.0}, None))
    return pts


def _slip_points():
    """U_w/U_0 = 0.3 Kn^0.87 (e_n = 0.99) and 0.2 Kn^0.73 (0.9) exactly, the slip gradient
    -0.05 Kn^-0.4 (negative: the figure draws its magnitude), T_w/T_0 = 0.6; Kn from 0.02 to 2."""
    pts = []
    for e_n, (A, a) in {0.99: (0.3, 0.87), 0.9: (0.2, 0.73)}.items():
        for W in (13.65, 27.3, 54.6, 136.5, 273.0, 546.0, 1365.0):
            kn = 27.3 / W
            pts.append(({"e_n": e_n, "W_d": W}, {"Kn_enskog_mean": kn, "y_walls.U_w_over_U0": A * kn**a,
                                                  "y_walls.U_w_over_U0_err": 0.01 * A * kn**a,
                                                  "y_walls.dUx_dn_over_U0": -0.05 * kn**-0.4,
                                                  "y_walls.T_w_over_T0": 0.6, "y_walls.dT_dn_over_T0": 0.01}))
    return pts


def test_mass_flow_data_is_q_against_kn_sorted_by_beta_w(tmp_path):
    """Only the nu = 0.01 sweep exists: one entry (Fig. 3.2); the groups are the beta_w in increasing
    order, each Q against Kn sorted by Kn, equal to the summaries' values; the point without a summary is
    left out."""
    fake_sweep(tmp_path / "ch3_mass_flow_nu0.01", _mass_flow_points(), ("beta_w", "W_d"))
    data = F.mass_flow_data(tmp_path)
    assert list(data) == [("3.2", 0.01)]
    groups = data[("3.2", 0.01)]
    assert list(groups) == [-0.9, 0.0, 1.0]
    for b, s in groups.items():
        np.testing.assert_allclose(s["x"], 27.3 / np.array([250.0, 50.0, 10.0]), rtol=ROUNDOFF)
        np.testing.assert_allclose(s["y"], 2.0 - b - 0.5 * np.log10(s["x"]), rtol=ROUNDOFF)
        np.testing.assert_allclose(s["err"], 0.01)


def test_slip_fits_recover_the_exponents(tmp_path):
    """Exact power laws: granpois fit's exponents of U_w/U_0 over 0.01 <= Kn <= 0.32 (4 of 7 points) are
    0.87 and 0.73 to round-off; the gradient's magnitude over Kn >= 0.1 gives -0.4; T_w has no fit."""
    fake_sweep(tmp_path / "ch4_slip_kn_en", _slip_points(), ("e_n", "W_d"))
    data = F.slip_en_data(tmp_path)
    fits = {f["e_n"]: f for f in data["U"]["fits"]}
    assert fits[0.99]["alpha"] == pytest.approx(0.87, abs=ROUNDOFF)
    assert fits[0.9]["alpha"] == pytest.approx(0.73, abs=ROUNDOFF)
    assert fits[0.99]["A"] == pytest.approx(0.3, rel=ROUNDOFF) and fits[0.99]["n"] == 4
    (g,) = [f for f in data["dU"]["fits"] if f["e_n"] == 0.99]
    assert g["alpha"] == pytest.approx(-0.4, abs=ROUNDOFF) and g["n"] == 5  # Kn = 0.1 .. 2
    assert data["T"]["fits"] == [] and data["dT"]["fits"] == []
    assert np.all(data["dU"]["series"][0.99]["y"] > 0)  # |gradient| on the log axis
    assert list(data["U"]["series"]) == [0.9, 0.99]


def test_two_walls_and_profile_normalisation(tmp_path):
    """The wall mean and its error over the walls (interior peaks only when asked); fields.csv scaled to
    y/W, (y - W/2)/lambda_0, T/T_0 and U/U_0 with W from the point's config.toml."""
    row = {"y_low.T_max_over_T0": 1.2, "y_low.T_max_over_T0_err": 0.03, "y_low.peak": "interior",
           "y_high.T_max_over_T0": 1.4, "y_high.T_max_over_T0_err": 0.04, "y_high.peak": "wall"}
    v, e = F.two_walls(row, "T_max_over_T0")
    assert v == pytest.approx(1.3) and e == pytest.approx(0.025)
    assert F.two_walls(row, "T_max_over_T0", interior_only=True) == pytest.approx((1.2, 0.03))
    assert all(math.isnan(x) for x in F.two_walls({}, "T_max_over_T0"))

    sweep = fake_sweep(tmp_path / "s", [({"e_n": 0.9}, {"T_0": 2.0, "U_0": 4.0, "lambda_enskog_centre": 5.0})], ("e_n",))
    (sweep / "e_n=0.9" / "config.toml").write_text('W_d = 20.0\n')
    y = np.array([2.5, 7.5, 12.5, 17.5])
    cols = {"y": y, "nu": np.full(4, 0.1), "nu_err": np.full(4, 0.001), "Ux": 4.0 - 0.01 * (y - 10) ** 2,
            "Ux_err": np.full(4, 0.04), "T": 2.0 + 0.1 * np.abs(y - 10), "T_err": np.full(4, 0.02)}
    (sweep / "e_n=0.9" / "fields.csv").write_text(output.csv_text(["fake"], list(cols), zip(*cols.values())))
    _, rows = F.done_rows(tmp_path, "s")
    p = F.profile(sweep, rows[0])
    np.testing.assert_allclose(p["y_W"], y / 20.0)
    np.testing.assert_allclose(p["y_lambda0"], (y - 10.0) / 5.0)
    np.testing.assert_allclose(p["T_T0"], cols["T"] / 2.0)
    np.testing.assert_allclose(p["U_U0"], cols["Ux"] / 4.0)
    np.testing.assert_allclose(p["T_T0_err"], 0.01)


def test_tail_points_of_a_stretched_exponential_lie_on_the_line():
    """P = C exp(-gamma |c|^alpha): ln(ln C - ln P) = ln gamma + alpha ln|c| exactly, on the chosen side
    and within c_from .. c_to only."""
    c = np.arange(-5.95, 6.0, 0.1)
    C, gamma, alpha = 0.6, 0.7, 1.4
    P = C * np.exp(-gamma * np.abs(c) ** alpha)
    x, z = F.tail_points(c, P, "left", C, 1.0, 3.0)
    np.testing.assert_allclose(z, np.log(gamma) + alpha * x, atol=1e-9)
    assert np.exp(x).min() >= 1.0 and np.exp(x).max() <= 3.0 and len(x) == 20
    xr, _ = F.tail_points(c, np.where(c > 0, P, 0.0), "right", C)
    assert len(xr) == np.count_nonzero(c >= 1.0)


def test_first_frame_of_each_label(tmp_path):
    d = tmp_path / "p"
    d.mkdir()
    d.joinpath("spectrum_labels.csv").write_text(
        "# labels\ntime,label,slice,deciding_modes,dominant_modes,lead_snr\n"
        '4,plug,xy,"(0,1)","(0,1)",9\n5,slug,xy,"(1,0)","(1,0),(0,1)",9\n6,plug,xy,"(0,1)","(0,1)",9\n'
        '7,symmetric wave,xy,"(1,1)","(1,1)",9\n')
    labels = F.labels_of(d)
    assert list(labels["label"]) == ["plug", "slug", "plug", "symmetric wave"]
    assert F.first_frames(labels) == [("plug", 4.0), ("slug", 5.0), ("symmetric wave", 7.0)]
    assert F.first_frames(labels, limit=1) == [("plug", 4.0)]
    assert F.labels_of(tmp_path) is None


def test_draw_all_writes_pngs_and_lists_families_without_results(tmp_path):
    """The mass-flow sweep has results: its family is drawn (a valid PNG of the stated size, under 100 KB);
    the others asked for are not yet run (one sweep expanded with no point done, the others absent); the
    section links the PNG relative to the report."""
    from PIL import Image

    runs = tmp_path / "runs"
    fake_sweep(runs / "ch3_mass_flow_nu0.01", _mass_flow_points(), ("beta_w", "W_d"))
    fake_sweep(runs / "ch3_profiles_kn", [({"W_d": 10.0}, None)], ("W_d",))  # expanded, nothing run
    out = tmp_path / "docs" / "thesis"
    drawn = {d.family.id: d for d in F.draw_all(runs, out, only=["fig3_1", "fig3_2", "fig4_7", "fig5_E"])}
    assert drawn["fig3_2"].status == F.DRAWN and [p.name for p in drawn["fig3_2"].paths] == ["fig3_2_Q_vs_Kn.png"]
    for name in ("fig3_1", "fig4_7", "fig5_E"):
        assert drawn[name].status == F.NOT_RUN and drawn[name].paths == []
    for p in drawn["fig3_2"].paths:
        with Image.open(p) as im:
            im.verify()
        with Image.open(p) as im:
            assert im.format == "PNG"
            w, h = im.size
        assert 300 <= w <= 1000 and 200 <= h <= 700, (p.name, im.size)
        assert p.stat().st_size < 100_000, (p.name, p.stat().st_size)
    assert Image.open(out / "fig3_2_Q_vs_Kn.png").size == (800, 320)  # 8 x 3.2 in at 100 dpi
    text = F.section(list(drawn.values()), tmp_path / "docs")
    assert "## Figures" in text
    assert "![Fig. 3.2, 3.3, 3.4: fig3_2_Q_vs_Kn](thesis/fig3_2_Q_vs_Kn.png)" in text
    assert "### Fig. 3.1: Mean fields at three Knudsen numbers" in text
    assert "**not yet run**: no results in ch3_profiles_kn" in text
    assert drawn["fig3_2"].note == "ch3_mass_flow_nu0.1, ch3_mass_flow_nu0.3: not yet run"
    assert "*Sweeps without results:* ch3_mass_flow_nu0.1, ch3_mass_flow_nu0.3: not yet run." in text


def test_report_has_the_figures_after_the_findings(tmp_path):
    """`python -m granpois.thesis --out DIR/THESIS.md`: the PNGs go to DIR/thesis/ by default, or to
    --figures; the Figures section follows the findings table."""
    from granpois.thesis import report

    runs = tmp_path / "runs"
    fake_sweep(runs / "ch3_mass_flow_nu0.01", _mass_flow_points(), ("beta_w", "W_d"))
    findings = tmp_path / "findings.toml"
    findings.write_text('[[finding]]\nid = "q"\nsection = "3.2.1"\nfigure = "3.2"\nsweep = "ch3_mass_flow_nu0.01"\n'
                        'parameters = "-"\nclaim = "Q falls with Kn"\n'
                        'check = { kind = "trend", y = "Q", x = "Kn_enskog_mean", log = true, where = { beta_w = 1.0 }, '
                        'expect = "decreasing" }\n')
    out = tmp_path / "docs" / "THESIS.md"
    assert report.main(["--findings", str(findings), "--runs", str(runs), "--out", str(out)]) == 0
    assert (tmp_path / "docs" / "thesis" / "fig3_2_Q_vs_Kn.png").exists()
    text = out.read_text()
    table_end = text.rindex("| 3.2.1 |")
    assert text.index("## Figures") > table_end
    assert "(thesis/fig3_2_Q_vs_Kn.png)" in text
    other = tmp_path / "figs"
    assert report.main(["--findings", str(findings), "--runs", str(runs), "--out", str(out),
                        "--figures", str(other)]) == 0
    assert (other / "fig3_2_Q_vs_Kn.png").exists() and "(../figs/fig3_2_Q_vs_Kn.png)" in out.read_text()


def test_vdf_point_reads_distributions_tails_and_moments(tmp_path):
    """A point's vdf tables: the wall bin's P, its double-log tail (P an exact stretched exponential, so
    the points lie on the fitted line), and the moments per component with y/W of the bin centres."""
    sweep = fake_sweep(tmp_path / "ch3_vdf_en", [({"e_n": 0.9, "W_d": 20.0}, {"Kn_enskog_mean": 1.4})], ("e_n", "W_d"))
    d = sweep / "e_n=0.9_W_d=20"
    c = np.arange(-4.95, 5.0, 0.1)
    C, gamma, alpha = 0.5, 0.6, 1.5
    P = C * np.exp(-gamma * np.abs(c) ** alpha)
    cols = {"c": c, "P_x": P, "P_y": P, "gauss": np.exp(-c * c / 2) / math.sqrt(2 * math.pi)}
    d.joinpath("vdf_wall.csv").write_text(output.csv_text(["fake"], list(cols), zip(*cols.values())))
    d.joinpath("vdf_tails.csv").write_text(
        "# tails\nbin,index,component,side,method,status,alpha,alpha_err,gamma,gamma_err,C,C_err,c_from,c_to,"
        "points,counts,chi2_dof,errors\n"
        f"wall,1,x,right,double_log,fitted,{alpha},0.1,{gamma},0.1,{C},0.1,1,3,20,500,1.0,jackknife\n"
        f"wall,1,x,left,direct,fitted,1.9,0.1,{gamma},0.1,{C},0.1,1,3,20,500,1.0,jackknife\n")
    rows = [[b, 2.0 + 4.0 * (b - 1), comp, 100, 100, 1.0, 0.1, 0.1 * b, 0.01, 3.0 + b, 0.1]
            for b in (1, 2, 3) for comp in ("x", "y")]
    d.joinpath("vdf_moments.csv").write_text(output.csv_text(
        ["fake"], ["bin", "y", "component", "samples", "n_eff", "sigma", "sigma_err", "skewness", "skewness_err",
                   "kurtosis", "kurtosis_err"], rows))
    data = F.vdf_en_data(tmp_path)
    (p,) = data["cases"][0.9]
    assert p["Kn"] == 1.4 and list(p["bins"]) == ["wall"]
    assert list(p["tails"]) == [("wall", "x", "right")]  # only double-log fits are drawn
    t = p["tails"][("wall", "x", "right")]
    np.testing.assert_allclose(t["z"], np.log(gamma) + alpha * t["x"], atol=1e-9)
    assert len(t["x"]) == 20  # 1 <= c <= 3
    m = p["moments"]["y"]
    np.testing.assert_allclose(m["y_W"], [0.1, 0.3, 0.5])
    np.testing.assert_allclose(m["kurtosis"], [4.0, 5.0, 6.0])


def test_bimodality_insets_from_the_summaries(tmp_path):
    """Against e_n, from the largest down: (T/T_0)_max and (y/lambda_0)_max over the interior peaks,
    lambda_0 and T_0 with their errors."""
    pts = [({"e_n": e}, {"T_0": 10.0 * e, "T_0_err": 0.1, "lambda_enskog_centre": 20.0 * e,
                         "y_low.T_max_over_T0": 2.0 - e, "y_low.peak": "interior",
                         "y_high.T_max_over_T0": 5.0, "y_high.peak": "centre",
                         "y_low.y_max_over_lambda0": 3.0 * e, "y_high.y_max_over_lambda0": 0.0})
           for e in (0.8, 0.99, 0.9)]
    fake_sweep(tmp_path / "ch3_bimodality_nu0.1", pts, ("e_n",))
    (v,) = F.bimodality_en_data(tmp_path).values()
    np.testing.assert_allclose(v["e_n"], [0.99, 0.9, 0.8])
    np.testing.assert_allclose(v["T_max"][0], [1.01, 1.1, 1.2])
    np.testing.assert_allclose(v["y_max"][0], [2.97, 2.7, 2.4])
    np.testing.assert_allclose(v["lambda_0"][0], [19.8, 18.0, 16.0])
    np.testing.assert_allclose(v["T_0"], [[9.9, 9.0, 8.0], [0.1, 0.1, 0.1]])
    assert v["profiles"] == []  # no fields.csv


def test_isosurface_of_the_first_frame_of_each_label(tmp_path):
    """A plates run (32 x 16 x 16 d) whose frame at t = 0 holds a slab 4 < y < 8 of 20 000 spheres and
    at t = 1 a slab 8 < y < 12, labelled plug and slug: one surface per label, from its own frame. On
    cells of 4 d (y-centres 2, 6, 10, 14) the surface at half the maximum lies half-way between an empty
    and a full cell centre, y = 4 and 8 (then 8 and 12), within 0.5 d: ~625 particles per cell and frame
    (sd 4 %) move it by <= 4 d x 0.5 x 12 % (3 sd)."""
    pytest.importorskip("skimage", reason="scikit-image (extra 'thesis') is not installed")
    from PIL import Image

    from granpois.config import from_dict
    from test_bin import write_run

    runs = tmp_path / "runs"
    sweep = fake_sweep(runs / "ch5_plates", [({"e_n": 0.85}, {"Q": 0.1})], ("e_n",))
    cfg = from_dict({"geometry": "plates", "W_d": 16.0, "L_W": 2.0, "D_W": 1.0, "nu": 0.05, "e_n": 0.85})
    rng = np.random.default_rng(3)
    n = 20000
    pos = np.stack([rng.random((2, n)) * 32, np.stack([4.0, 8.0])[:, None] + 4.0 * rng.random((2, n)),
                    rng.random((2, n)) * 16], -1)
    d = write_run(sweep / "e_n=0.85", cfg, np.array([0.0, 1.0]), pos, np.zeros_like(pos))
    d.joinpath("spectrum_labels.csv").write_text("time,label,slice,deciding_modes,dominant_modes,lead_snr\n"
                                                 '0,plug,xy,"(0,1)","(0,1)",9\n1,slug,xy,"(1,0)","(1,0)",9\n')
    data = F.isosurface_data(runs)
    v = data[("ch5_plates", "plates")]
    assert v["box"] == (32.0, 16.0, 16.0) and v["e_n"] == 0.85
    assert [(lab, t) for lab, t, _ in v["frames"]] == [("plug", 0.0), ("slug", 1.0)]
    for (_, _, s), planes in zip(v["frames"], ((4.0, 8.0), (8.0, 12.0))):
        y = s.vertices[:, 1]
        assert np.all(np.min([np.abs(y - p) for p in planes], axis=0) < 0.5), (y.min(), y.max())
    (path,) = F.isosurface_draw(data, tmp_path)
    with Image.open(path) as im:
        assert im.format == "PNG" and im.size == (640, 330)  # 2 panels of 3.2 x 3 in (+ the title) at 100 dpi


def test_mean_fields_of_plates_and_duct(tmp_path):
    """Plates: a 1D fields.csv, U = y (W - y), T = 1 + (y - W/2)^2: U/U_0 and T/T_0 are 1 at the middle bin.
    Duct: a 4 x 4 grid whose middle z rows (z = 1.5, 2.5) hold U = y and the outer rows 100: the profile is
    the mean over the middle rows only. The family is drawn from a sweep holding both geometries."""
    import csv

    W = 4.0
    plates, duct = tmp_path / "plates.csv", tmp_path / "duct.csv"
    with open(plates, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["y", "Ux", "nu", "T"])
        for y in (0.5, 1.5, 2.0, 2.5, 3.5):
            w.writerow([y, y * (W - y), 0.1, 1 + (y - W / 2) ** 2])
    with open(duct, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["y", "z", "Ux", "nu", "T"])
        for y in (0.5, 1.5, 2.5, 3.5):
            for z in (0.5, 1.5, 2.5, 3.5):
                w.writerow([y, z, y if z in (1.5, 2.5) else 100.0, 0.2, 1.0])
    p = F.mean_field_profile(plates, W)
    assert p["U_U0"][2] == 1.0 and p["T_T0"][2] == 1.0 and p["T_T0"][0] == pytest.approx(1 + 1.5**2)
    assert list(p["y_W"]) == [0.125, 0.375, 0.5, 0.625, 0.875]
    d = F.mean_field_profile(duct, W)
    assert list(d["U_U0"]) == pytest.approx([0.5 / 2, 1.5 / 2, 2.5 / 2, 3.5 / 2])  # U_0 = mean of y = 1.5, 2.5
    runs = tmp_path / "runs"
    sweep = fake_sweep(runs / F.MEAN_FIELDS, [({"geometry": g, "e_n": 0.8, "W_d": W}, {"Q": 1.0})
                                              for g in ("plates", "duct")], ("geometry", "e_n", "W_d"))
    for g, src in (("plates", plates), ("duct", duct)):
        (sweep / f"geometry={g}_e_n=0.8_W_d=4" / "fields.csv").write_text(src.read_text())
    data = F.mean_fields_data(runs)
    assert sorted(data) == ["duct", "plates"] and data["duct"][0]["e_n"] == 0.8
    drawn = F.draw_all(runs, tmp_path / "out", only=["fig5_1_2"])
    assert drawn[0].status == F.DRAWN and drawn[0].paths[0].exists()
