"""The velocity-distribution investigations (granpois/thesis/inv_vdf.py) on synthetic data with known
answers: a Gaussian mixture's kurtosis (the inflation or deflation a wide bin across U(y) brings), level
crossings, tail refits of known exponents, the spread of a Gaussian's double-log exponent, and each
investigation on synthetic sweep directories of the campaign's file formats."""

import math

import numpy as np
import pytest

from granpois.analysis.vdf import VdfOptions, compute, histogram_edges, moments
from granpois.thesis import inv_vdf
from granpois.thesis.investigations import EXPLAINED, NOT_RUN, OPEN
from granpois.thesis.registry import registry
from sweeps import fake_sweep
from test_bin import channel, write_run


def _sample_kurtosis(u):
    S = np.array([[[len(u)]], [[u.sum()]], [[(u**2).sum()]], [[(u**3).sum()]], [[(u**4).sum()]]], float)
    return float(moments(S)["kurtosis"][0, 0])


# --- helpers ----------------------------------------------------------------------------------------
def test_mixture_kurtosis_exact_cases():
    """A single Gaussian has 3; two equal spikes at +-m have 1 (sds -> 0); equal sds with shifted means
    obey 3 + (k_m - 3) m2^2 / (s^2 + m2)^2, k_m and m2 of the means (round-off)."""
    assert inv_vdf.mixture_kurtosis([1.0], [5.0], [2.0]) == pytest.approx(3.0, rel=1e-12)
    assert inv_vdf.mixture_kurtosis([1, 1], [-1.0, 1.0], [1e-9, 1e-9]) == pytest.approx(1.0, rel=1e-9)
    means = np.linspace(-2.0, 2.0, 9)
    d = means - means.mean()
    m2, k_m = np.mean(d**2), np.mean(d**4) / np.mean(d**2) ** 2
    s = 0.7
    want = 3 + (k_m - 3) * m2**2 / (s**2 + m2) ** 2
    assert inv_vdf.mixture_kurtosis(np.ones(9), means, np.full(9, s)) == pytest.approx(want, rel=1e-12)
    assert want < 3  # uniformly spread means (a linear U across a bin) lower the kurtosis


def test_mixture_kurtosis_matches_sampled_moments():
    """Samples of a two-Gaussian mixture (weights 0.7/0.3, means 0/3, sds 1/2): vdf's kurtosis (eq. 3.5
    from power sums) equals the exact mixture kurtosis within 4 standard errors, the error from the
    spread of 20 independent sub-samples."""
    rng = np.random.default_rng(7)
    n = 400_000
    pick = rng.random(n) < 0.7
    u = np.where(pick, rng.normal(0.0, 1.0, n), rng.normal(3.0, 2.0, n))
    exact = inv_vdf.mixture_kurtosis([0.7, 0.3], [0.0, 3.0], [1.0, 2.0])
    parts = [_sample_kurtosis(p) for p in np.array_split(u, 20)]
    se = np.std(parts, ddof=1) / math.sqrt(20)
    assert abs(_sample_kurtosis(u) - exact) < 4 * se
    assert exact > 3.5  # a leptokurtic mixture: the test would see a wrong formula


def test_vdf_kurtosis_of_a_wide_bin_across_a_linear_profile(tmp_path):
    """Frames with U(y) = 0.5 y and Gaussian thermal noise (sd 1) around it, particles uniform in y:
    vdf's kurtosis of u_x in one bin across the channel is the exact mixture kurtosis of Gaussians
    centred on U(y_j) of the samples (platykurtic, ~2.5), and so is each of 6 bins (~2.99); tolerance 4
    standard errors of the kurtosis of independent samples, sqrt(24/m) (the mixture is near-Gaussian)."""
    rng = np.random.default_rng(11)
    F, n, W = 200, 200, 12.0
    pos = np.stack([rng.uniform(0, 12.0, (F, n)), rng.uniform(0.5, W - 0.5, (F, n))], axis=-1)
    vel = np.stack([0.5 * pos[..., 1] + rng.normal(0, 1, (F, n)), rng.normal(0, 1, (F, n))], axis=-1)
    run = write_run(tmp_path / "r", channel(), np.arange(F) * 1.0, pos, vel, bulk=True)
    one = compute(run, VdfOptions(nbins=(1,), bins=("centre",), t_from=0.0))
    exact = inv_vdf.mixture_kurtosis(np.ones(F * n), 0.5 * pos[..., 1].ravel(), np.ones(F * n))
    tol = 4 * math.sqrt(24 / (F * n))
    assert one.moments["kurtosis"][0, 0] == pytest.approx(exact, abs=tol)
    assert exact < 2.7
    variants = {label: (centre, wall) for label, centre, wall in inv_vdf._variants({"dir": run})}
    assert variants[inv_vdf.ONE_BIN][0][0] == pytest.approx(one.moments["kurtosis"][0, 0], abs=tol)
    assert inv_vdf.INSTANT in variants  # the window is vdf's default there: after the detected transient
    inst = compute(run, VdfOptions(fluct="instant"))
    c = [b["flat"] for b in inst.chosen if "centre" in b["names"]][0]
    assert variants[inv_vdf.INSTANT][0][0] == pytest.approx(float(inst.moments["kurtosis"][0][c]), rel=1e-12)
    six = compute(run, VdfOptions(nbins=(6,), bins=("centre",), t_from=0.0))
    y = pos[..., 1].ravel()
    for b in range(6):  # bins of width 2: U spreads by 1 sd-unit, kurtosis 3 - 1.2 (1/12)^2 / (13/12)^2
        m = (y >= 2 * b) & (y < 2 * b + 2)
        exact_b = inv_vdf.mixture_kurtosis(np.ones(m.sum()), 0.5 * y[m], np.ones(m.sum()))
        assert six.moments["kurtosis"][0, b] == pytest.approx(exact_b, abs=4 * math.sqrt(24 / m.sum()))
        assert exact_b > 2.98


def test_crossing():
    """y = 2 log10 x + 1 crosses 2 at x = 10^0.5 (interpolated in log x), in any input order; a level
    never reached gives None; linear interpolation without log_x."""
    x = [100.0, 1.0, 10.0]
    y = [2 * math.log10(v) + 1 for v in x]
    assert inv_vdf.crossing(x, y, 2.0) == pytest.approx(10**0.5, rel=1e-12)
    assert inv_vdf.crossing(x, y, 9.0) is None
    assert inv_vdf.crossing([0.0, 2.0], [1.0, 3.0], 2.5, log_x=False) == pytest.approx(1.5, rel=1e-12)


def test_edges_of_centres():
    edges = histogram_edges(10.0, 0.1)
    assert np.allclose(inv_vdf.edges_of(0.5 * (edges[1:] + edges[:-1])), edges, atol=1e-12)


@pytest.mark.parametrize("alpha", [1.0, 1.5])
def test_refit_tail_recovers_a_known_exponent(alpha):
    """3e5 samples of P(c) ~ exp(-|c|^alpha) (|c|^alpha ~ Gamma(1/alpha)), histogram as vdf's: both
    refits of the right tail beyond |c| = 1 give alpha within 4 of their own errors + 0.02."""
    rng = np.random.default_rng(5)
    c = rng.gamma(1.0 / alpha, 1.0, 300_000) ** (1.0 / alpha) * rng.choice([-1.0, 1.0], 300_000)
    edges = histogram_edges(10.0, 0.1)
    counts = np.histogram(c / c.std(ddof=1), edges)[0]
    for method, fit in inv_vdf.refit_tail(edges, counts, 1.0, 10, "right").items():
        assert fit["status"] == "fitted", method
        assert abs(fit["alpha"] - alpha) < 4 * fit["alpha_err"] + 0.02, method


def test_gaussian_alpha_spread_shrinks_with_samples():
    """A Gaussian's double-log exponent: centred on 2 within 0.1 and spread < 0.15 at 5e4 samples (the
    method's bias is < 0.05, docs/vdf.md), and at 2000 samples spread more than twice as wide (at least
    sqrt(25) x in principle, more as the fitted tail gets shorter) with 2 inside its 5-95 % range."""
    big = inv_vdf.gaussian_alpha_spread(50_000, reps=30, seed=1)
    small = inv_vdf.gaussian_alpha_spread(2_000, reps=30, seed=1)
    assert abs(big["mean"] - 2.0) < 0.1 and big["fitted"] == 1.0
    assert big["sd"] < 0.15 and small["sd"] > 2.0 * big["sd"]
    assert small["p5"] < 2.0 < small["p95"]


# --- the investigations on synthetic sweeps -----------------------------------------------------------
def _sweep(root, name, keys, points):
    """tests/sweeps.fake_sweep under root/name, each point a dict: values (swept), summary (flat numbers:
    Kn_enskog_mean, U_0, y_walls.U_w, ...) and files (name -> text) written into its directory."""
    d = fake_sweep(root / name, [(p["values"], p.get("summary", {})) for p in points], keys)
    for p in points:
        pdir = d / "_".join(f"{k}={p['values'][k]:g}" for k in keys)
        for fname, content in p.get("files", {}).items():
            (pdir / fname).write_text(content)
    return d


def _moments_csv(ys, kurt, err=0.1):
    lines = ["# vdf moments", "# units", "bin,y,component,samples,skewness,kurtosis,kurtosis_err"]
    for i, (y, k) in enumerate(zip(ys, kurt)):
        lines += [f"{i + 1},{y},x,5000,1.5,{k},{err}", f"{i + 1},{y},y,5000,0.0,3.0,{err}"]
    return "\n".join(lines) + "\n"


def test_every_investigation_is_not_run_without_its_sweeps(tmp_path):
    assert [i.id for i in registry() if i.id.startswith("vdf-")] == [i.id for i in inv_vdf.INVESTIGATIONS]
    for inv in inv_vdf.INVESTIGATIONS:
        assert inv.run(tmp_path).status == NOT_RUN, inv.id


@pytest.mark.parametrize("centre, status", [(4.85, EXPLAINED), (7.0, OPEN)])
def test_kurtosis_kn_reads_the_thesis_width(tmp_path, centre, status):
    """Fig. 3.23's W/d = 19.63 point decides: 4.85 +- 0.1 in the centre agrees with 4.9 (EXPLAINED),
    7.0 does not (OPEN); the table lists every point by Kn and the crossing of 4.9 is interpolated."""
    mfp = lambda kn: {"Kn_enskog_mean": kn}  # noqa: E731
    _sweep(tmp_path, inv_vdf.SWEEP_KN, ["W_d", "L_W"], [
        {"values": {"W_d": 19.63, "L_W": 50.942}, "summary": mfp(1.39),
         "files": {"vdf_moments.csv": _moments_csv([1, 5, 9, 13, 18], [4.6, 4.7, centre, 4.7, 4.6])}},
        {"values": {"W_d": 7.0, "L_W": 142.857}, "summary": mfp(3.9),
         "files": {"vdf_moments.csv": _moments_csv([1, 3.5, 6], [8.5, 11.4, 8.5])}}])
    _sweep(tmp_path, inv_vdf.SWEEP_BETA, ["beta_w", "W_d", "L_W"], [
        {"values": {"beta_w": 0.0, "W_d": 10.0, "L_W": 50.0}, "summary": mfp(2.72),  # no run.h5: no re-analysis
         "files": {"vdf_moments.csv": _moments_csv([0.7, 5, 9.3], [6.2, 7.6, 6.2])}},
        {"values": {"beta_w": 0.9, "W_d": 10.0, "L_W": 50.0}, "summary": mfp(2.72),
         "files": {"vdf_moments.csv": _moments_csv([0.7, 5, 9.3], [3, 3, 3])}}])
    res = inv_vdf.kurtosis_kn(tmp_path)
    assert res.status == status
    assert res.text.count("| ch3_vdf_") == 3  # beta_w = 0.9 is not listed
    assert "7.6 ± 0.1" in res.text and f"{centre:g} ± 0.1" in res.text
    if status == EXPLAINED:
        assert "crosses the thesis' 4.9 at Kn ≈ 1.4" in res.text


def _en_point(e_n, W, kn, U_w, U_0, ratio):
    return {"values": {"e_n": e_n, "W_d": W, "L_W": 500 / W},
            "summary": {"U_0": U_0, "U_0_err": 0.3, "Kn_enskog_mean": kn, "y_walls.U_w": U_w, "y_walls.U_w_err": 0.3,
                        "y_walls.U_w_over_U0": ratio, "y_walls.U_w_over_U0_err": 0.002}}


@pytest.mark.parametrize("U_w_85, status", [(224.7, EXPLAINED), (100.0, OPEN)])
def test_slip_en_compares_U_w_and_its_ratio(tmp_path, U_w_85, status):
    """EXPLAINED when U_w rises with inelasticity at the widest channel while U_w/U_0 does not; OPEN when
    U_w falls too."""
    _sweep(tmp_path, inv_vdf.SWEEP_EN, ["e_n", "W_d", "L_W"], [
        _en_point(0.99, 10.0, 2.7, 20.3, 20.5, 0.985), _en_point(0.85, 10.0, 2.7, 26.0, 26.3, 0.988),
        _en_point(0.99, 250.0, 0.11, 119.9, 137.2, 0.8736), _en_point(0.85, 250.0, 0.11, U_w_85, 259.6, 0.8655)])
    res = inv_vdf.slip_en(tmp_path)
    assert res.status == status
    assert "| 250 | 0.11 | 0.85 |" in res.text


def _tail_point(e_n, alphas, rng):
    """A point whose bins (name -> alpha of its four tails, +- 0.1) hold Gaussian histograms of 5000 samples."""
    edges = histogram_edges(10.0, 0.1)
    c = 0.5 * (edges[1:] + edges[:-1])
    files = {}
    for name in alphas:
        nx, ny = (np.histogram(rng.standard_normal(5000), edges)[0] for _ in range(2))
        files[f"vdf_{name}.csv"] = "# bin\n# units\nc,n_x,n_y\n" + "".join(f"{a:.6g},{x},{y}\n" for a, x, y in zip(c, nx, ny))
    files["vdf_tails.csv"] = "# tails\n# units\nbin,index,component,side,method,status,alpha,alpha_err\n" + "".join(
        f"{name},5,{comp},{side},{m},fitted,{alpha},0.1\n" for name, alpha in alphas.items() for comp in "xy"
        for side in ("left", "right") for m in ("double_log", "direct"))
    files["vdf_summary.toml"] = "[grid]\nshape = [9]\n" + "".join(
        f'[[bins]]\nlabel = "{name}"\nnames = ["{name}"]\nsamples = 5000\n' for name in alphas)
    return {"values": {"e_n": e_n, "W_d": 250.0, "L_W": 2.0}, "summary": {"Kn_enskog_mean": 0.11}, "files": files}


@pytest.mark.parametrize("centre, wall, status, off", [(2.0, 1.9, EXPLAINED, None), (1.0, 1.9, OPEN, "centre"),
                                                       (2.0, 2.5, OPEN, "wall")])
def test_tail_exponents_against_the_thesis(tmp_path, centre, wall, status, off):
    """At e_n = 0.99 the thesis has ~2 in the centre bin (within 0.2) and 1.84-1.9 in the wall bin (1.87
    within 0.1): four tails of 2.0 and 1.9 (+- 0.1, so pooled +- 0.05) agree (EXPLAINED); a centre of 1.0
    or a wall of 2.5 does not (OPEN, naming the bin). The refits beyond |c| = 1.5 and 2 of Gaussian
    histograms are reported."""
    rng = np.random.default_rng(2)
    _sweep(tmp_path, inv_vdf.SWEEP_EN, ["e_n", "W_d", "L_W"], [_tail_point(0.99, {"centre": centre, "wall": wall}, rng)])
    res = inv_vdf.tail_exponents(tmp_path)
    assert res.status == status
    for name, alpha, thesis in (("centre", centre, "2"), ("wall", wall, "1.87")):
        assert (f"| {name} | 0.99 | 5000 | double_log | {', '.join([f'{alpha:g} ± 0.1'] * 4)} | {alpha:g} ± 0.05 |"
                in res.text)
        assert res.text.count(f"| {name} | 0.99 | 5000 |") == 2 and f"| {thesis} |" in res.text
    assert "from 5000 independent samples" in res.text
    # the refits beyond |c| = 1.5 of Gaussian histograms: all four tails fitted, pooled alpha near 2
    refit = res.text.split(f"| {centre:g} ± 0.05 | ")[1].split(" |")[0]
    assert refit.endswith("(4 of 4)") and abs(float(refit.split(" ±")[0]) - 2.0) < 0.5
    if off:
        assert f"{off} bin, e_n = 0.99:" in res.text


@pytest.mark.parametrize("thesis, still", [(2.0, False), (1.0, True)])
def test_tail_exponents_refit_with_instant_fluctuations(tmp_path, thesis, still):
    """A differing (bin, e_n) is re-analysed from the point's frames with --fluct instant: frames of
    Gaussian velocities (sd 1) give tail exponents near a Gaussian's 2, so a thesis value of 2 (tolerance
    0.3: the spread of a double-log fit from a few thousand samples) agrees and 1.0 still differs; a point
    without run.h5 keeps the pair as still differing."""
    rng = np.random.default_rng(5)
    F, n, W = 200, 200, 12.0
    pos = np.stack([rng.uniform(0, 12.0, (F, n)), rng.uniform(0.5, W - 0.5, (F, n))], axis=-1)
    run = write_run(tmp_path / "r", channel(), np.arange(F) * 1.0, pos, rng.normal(0, 1, (F, n, 2)), bulk=True)
    verdicts = [("wall", 0.99, (3.0, 0.05), thesis, 0.3)]
    lines, left = inv_vdf._instant_text([{"e_n": 0.99, "dir": run}], verdicts)
    assert (left == ["wall bin, e_n = 0.99"]) is still
    assert any(line.startswith("- wall bin, e_n = 0.99:") and ("still differs" in line) is still for line in lines)
    assert inv_vdf._instant_text([{"e_n": 0.99, "dir": tmp_path / "none"}], verdicts) == ([], ["wall bin, e_n = 0.99"])


@pytest.mark.parametrize("samples, status", [(2314, EXPLAINED), (50, OPEN)])
def test_default_bins_checks_every_named_bin(tmp_path, samples, status):
    summary = ("notes = []\n[grid]\nshape = [7]\n" + "".join(
        f'[[bins]]\nlabel = "{b}"\nnames = ["{b}"]\nsamples = {s}\n'
        for b, s in (("wall", samples), ("intermediate", 6000), ("centre", 6000))))
    tails = "# t\n# u\nbin,status\nwall,fitted\nwall,not fitted: few\n"
    _sweep(tmp_path, "ch3_vdf_en", ["e_n"], [{"values": {"e_n": 0.9}, "files": {"vdf_summary.toml": summary,
                                                                              "vdf_tails.csv": tails}}])
    res = inv_vdf.default_bins(tmp_path)
    assert res.status == status
    assert f"hold {samples} – {samples} samples" in res.text and "1 of 2 tail fits" in res.text
