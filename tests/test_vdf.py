"""`granpois vdf`: velocity distributions, moments, tail exponents and peaks, on synthetic and real runs.

Synthetic run directories (written with test_bin.write_run) hold velocities drawn from known
distributions, one per bin and component: Gaussian, stretched exponentials P ~ exp(-gamma |c|^alpha)
sampled exactly (|c|^alpha is gamma-distributed), a skewed (shifted gamma) and a bimodal one (two
Gaussians). Statistical checks use |z| < 4 (a false failure has probability ~6e-5 per check for
honest error bars) and also bound the error bar itself, so that a huge error cannot pass. A small
exact case checks the formulas against numpy; independent realisations check the error bars; a short
elastic run (equilibrium: Maxwellian) must come out Gaussian within its errors.
"""

import math

import click
import numpy as np
import pytest
from click.testing import CliRunner
from test_bin import write_run

from granpois.analysis import profiles, vdf
from granpois.analysis.binning import make_grid
from granpois.cli.analyses import vdf as vdf_command
from granpois.config import from_dict, tomllib
from granpois.errors import ConfigError

Z = 4.0  # standard errors allowed between a measured and an exact value


def channel(W, L=8.0, **kw):
    return from_dict({"geometry": "channel", "W_d": W, "L_W": L / W, "nu": 0.05, **kw})


def stretched(rng, alpha, size):
    """Unit-variance samples of P(c) = C exp(-gamma |c|^alpha): gamma |c|^alpha ~ Gamma(1/alpha, 1)."""
    gamma = (math.gamma(3 / alpha) / math.gamma(1 / alpha)) ** (alpha / 2)
    return rng.choice([-1.0, 1.0], size) * (rng.gamma(1 / alpha, 1.0, size) / gamma) ** (1 / alpha)


def stretched_params(alpha, sigma=1.0):
    """gamma, C and kurtosis of the unit-variance stretched exponential, in units of c = u / sigma
    when the sample's measured spread is sigma (P_c(c) = sigma P_u(sigma c))."""
    g = (math.gamma(3 / alpha) / math.gamma(1 / alpha)) ** (alpha / 2)
    C = alpha * g ** (1 / alpha) / (2 * math.gamma(1 / alpha))
    kurt = math.gamma(5 / alpha) * math.gamma(1 / alpha) / math.gamma(3 / alpha) ** 2
    return g * sigma**alpha, C * sigma, kurt


def frames_in_bins(rng, n_bins, per, F, width, L):
    """Positions (F, n_bins*per, 2): `per` particles in each bin of `width` along y, anywhere in x."""
    pos = np.zeros((F, n_bins * per, 2))
    pos[..., 0] = rng.random((F, n_bins * per)) * L
    pos[..., 1] = np.repeat(np.arange(n_bins) * width, per) + width * (0.05 + 0.9 * rng.random((F, n_bins * per)))
    return pos


def tails_of(r, label, comp, method):
    return {t["side"]: t for t in r.tails if t["bin"] == label and t["component"] == comp and t["method"] == method}


# --- which bins ----------------------------------------------------------------------------------
def test_named_bins_follow_the_thesis():
    """Thesis §5.2: with 50 bins the wall bin is 1, the intermediate 12, the centre 25; in the duct
    (50 x 50) corner (1,1), centre (25,25), wall (25,1) (here wall-centre: the middle of the z = 0 wall)
    and intermediate (12,12); our `wall` in the duct is the middle of the y = 0 wall, (1,25)."""
    line = make_grid((100.0, 75.0), (False, True), (50,))
    assert {k: vdf.index_label(line, v) for k, v in vdf.named_bins(line).items()} == \
        {"wall": "1", "intermediate": "12", "centre": "25"}
    duct = make_grid((120.0, 60.0, 60.0), (False, True, True), (50, 50))
    assert {k: vdf.index_label(duct, v) for k, v in vdf.named_bins(duct).items()} == \
        {"wall": "1:25", "intermediate": "12:12", "centre": "25:25", "corner": "1:1", "wall-centre": "25:1"}
    thirteen = make_grid((40.0, 20.0), (False, True))
    assert [c["index"] for c in vdf.select_bins(thirteen, None, True)] == ["1", "3", "7"]  # 13 bins of 1.54 d
    # few bins: the intermediate bin is the wall bin; one entry, both names, no repeated file
    three = make_grid((40.0, 20.0), (False, True), (3,))
    assert vdf.select_bins(three, None, True) == [
        {"label": "wall", "flat": 0, "index": "1", "names": ["wall", "intermediate"]},
        {"label": "centre", "flat": 1, "index": "2", "names": ["centre"]}]
    chosen = vdf.select_bins(duct, ("corner", "3:7", "1:1", "wall_centre"), True)
    assert [(c["label"], c["index"]) for c in chosen] == [("corner", "1:1"), ("bin3-7", "3:7"), ("wall-centre", "25:1")]
    assert [c["label"] for c in vdf.select_bins(three, ("all",), True)] == ["bin1", "bin2", "bin3"]
    assert [c["label"] for c in vdf.select_bins(make_grid((9.0, 9.0), (False, False)), None, False)] == ["centre"]
    for grid, spec, needle in [(thirteen, ("corner",), "only in a y-z grid"), (thirteen, ("14",), "(1..13)"),
                               (thirteen, ("2:3",), "takes a bin as I"), (duct, ("7",), "takes a bin as IY:IZ"),
                               (thirteen, ("middle",), "unknown bin; allowed: wall, intermediate, centre"),
                               (thirteen, ("all", "3"), "give it alone")]:
        with pytest.raises(ConfigError, match=needle.replace("(", r"\(").replace(")", r"\)")):
            vdf.select_bins(grid, spec, True)


# --- exact formulas --------------------------------------------------------------------------------
@pytest.mark.parametrize("fluct", ["mean", "instant"])
def test_moments_histograms_and_errors_match_direct_computation(tmp_path, fluct):
    """Two bins, 40 frames, blocks of 5 frames: sigma, skewness, kurtosis (eqs. 3.5-3.6 with m - 1) and
    their delete-one-block jackknife errors, the histogram counts and its normalisation, all against a
    direct numpy computation on the samples (round-off agreement)."""
    rng = np.random.default_rng(4)
    F, per, B = 40, 30, 5
    pos = frames_in_bins(rng, 2, per, F, 4.0, 8.0)
    vel = rng.gamma(3.0, 1.0, (F, 2 * per, 2)) + np.array([0.5, -1.0])  # skewed, nonzero means
    vel[:, per:, 0] += 2.0  # the second bin moves faster
    run_dir = write_run(tmp_path / "r", channel(8.0), np.arange(F) * 0.5, pos, vel)
    opts = vdf.VdfOptions(nbins=(2,), bins=("1", "2"), t_from=0.0, block=B, fluct=fluct, c_range=4.0, width=0.25)
    r = vdf.compute(run_dir, opts)
    assert r.block["frames"] == B and r.block["n_blocks"] == F // B and r.block["histogram_groups"] == F // B

    def u_of(frames, b):
        """Fluctuations of bin b in the given frames, as the analysis defines them."""
        sl = slice(b * per, (b + 1) * per)
        v = vel[:, sl]
        mean = v.mean(axis=1, keepdims=True) if fluct == "instant" else v.reshape(-1, 2).mean(axis=0)
        return (v - mean)[frames].reshape(-1, 2)

    def eqs(u):
        m, d = len(u), u - u.mean(axis=0)
        s = np.sqrt((d**2).sum(axis=0) / (m - 1))
        return s, (d**3).sum(axis=0) / (s**3 * (m - 1)), (d**4).sum(axis=0) / (s**4 * (m - 1))

    blocks = np.arange(F) // B
    for b in range(2):
        full = eqs(u_of(np.arange(F), b))
        loo = np.array([eqs(u_of(np.flatnonzero(blocks != k), b)) for k in range(F // B)])  # (M, 3, dim)
        M = F // B
        se = np.sqrt((M - 1) / M * ((loo - loo.mean(axis=0)) ** 2).sum(axis=0))
        for q, name in enumerate(("sigma", "skewness", "kurtosis")):
            np.testing.assert_allclose(r.moments[name][:, b], full[q], rtol=1e-10)
            np.testing.assert_allclose(r.errors[name][:, b], se[q], rtol=1e-7)
        # the histogram of c = u / sigma and P = n / (N width), unit area; errors Poisson and jackknife
        u = u_of(np.arange(F), b)
        for a in range(2):
            n, _ = np.histogram(u[:, a] / full[0][a], bins=r.edges)
            np.testing.assert_array_equal(r.hist[0, b, a], n)
        P, P_err, P_block = r.P(b)
        assert np.allclose((P * r.width).sum(axis=1), 1.0)
        np.testing.assert_allclose(P_err, np.sqrt(r.hist[0, b]) / (r.hist[0, b].sum(axis=1, keepdims=True) * 0.25))
        loo_P = []
        for k in range(M):
            uk = u_of(np.flatnonzero(blocks != k), b)
            nk = np.array([np.histogram(uk[:, a] / full[0][a], bins=r.edges)[0] for a in range(2)])
            loo_P.append(nk / (nk.sum(axis=1, keepdims=True) * 0.25))
        loo_P = np.array(loo_P)
        np.testing.assert_allclose(P_block, np.sqrt((M - 1) / M * ((loo_P - loo_P.mean(0)) ** 2).sum(0)), atol=1e-12)
    # bin's T_aa over the same samples (weighted, fluct as here) is sigma^2 (m - 1) / m: shared code
    fields = profiles.compute(run_dir, profiles.BinOptions(bins=(2,), t_from=0.0, fluct=fluct)).fields
    m = r.samples
    np.testing.assert_allclose(fields["Txx"], r.moments["sigma"][0] ** 2 * (m - 1) / m, rtol=1e-10)
    np.testing.assert_allclose(fields["Tyy"], r.moments["sigma"][1] ** 2 * (m - 1) / m, rtol=1e-10)
    # the samples outside [-4, 4] are counted, warned about and left out of P
    outside = [int(np.sum(np.abs(u_of(np.arange(F), b)[:, a] / r.sigma_used[a, b]) >= 4.0)) for b in range(2) for a in range(2)]
    assert list(r.outside.ravel()) == outside and sum(outside) > 0
    assert any("beyond the histogram range" in w for w in r.warnings)


def test_gaussian_reference_is_the_bin_average_of_the_unit_gaussian():
    edges = vdf.histogram_edges(10.0, 0.1)
    g = vdf.gaussian_reference(edges)
    assert len(edges) == 201 and edges[0] == pytest.approx(-10.0) and edges[100] == pytest.approx(0.0, abs=1e-12)
    assert g[100] == pytest.approx((math.erf(0.1 / math.sqrt(2)) / 2) / 0.1, rel=1e-12)  # bin [0, 0.1]
    assert (g * 0.1).sum() == pytest.approx(1.0, abs=1e-12)


# --- known distributions -----------------------------------------------------------------------------
MIX_A, MIX_S = 1.0, 0.5  # bimodal: an equal mixture of N(-a, s^2) and N(a, s^2)
GAMMA_K = 4.0  # skewed: (Gamma(k) - k) / sqrt(k): skewness 2/sqrt(k) = 1, kurtosis 3 + 6/k = 4.5
SPEC = {  # bin -> (x, y) distributions; 200k samples each
    1: ("gauss", "bimodal"), 2: ("alpha1", "skew+"), 3: ("alpha1.5", "skew-"), 4: ("gauss", "gauss"),
}


def draw(rng, kind, size):
    if kind == "gauss":
        return rng.normal(size=size)
    if kind.startswith("alpha"):
        return stretched(rng, float(kind[5:]), size)
    if kind == "bimodal":
        return rng.choice([-MIX_A, MIX_A], size) + MIX_S * rng.normal(size=size)
    sign = 1.0 if kind == "skew+" else -1.0
    return sign * (rng.gamma(GAMMA_K, 1.0, size) - GAMMA_K) / math.sqrt(GAMMA_K)


@pytest.fixture(scope="module")
def known(tmp_path_factory):
    """A channel with 4 bins of 1000 particles, 200 frames, independent samples (~1.5 s)."""
    rng = np.random.default_rng(2025)
    F, per = 200, 1000
    pos = frames_in_bins(rng, 4, per, F, 2.0, 8.0)
    vel = np.zeros((F, 4 * per, 2))
    for b, kinds in SPEC.items():
        for a, kind in enumerate(kinds):
            vel[:, (b - 1) * per:b * per, a] = draw(rng, kind, (F, per))
    vel[..., 0] += 3.0  # a mean flow, removed as the bin mean
    run_dir = write_run(tmp_path_factory.mktemp("known") / "r", channel(8.0), np.arange(F) * 1.0, pos, vel, bulk=True)
    return vdf.compute(run_dir, vdf.VdfOptions(nbins=(4,), bins=("all",), t_from=0.0))


def moment_z(r, name, b, a, exact):
    return (r.moments[name][a, b - 1] - exact) / r.errors[name][a, b - 1]


def test_gaussian_samples_have_kurtosis_3_skewness_0_and_alpha_2(known):
    """Gaussian bins and components: kurtosis 3, skewness 0 within Z errors, the errors near
    sqrt(24/m) = 0.011 and sqrt(6/m) = 0.0055 for m = 2e5 (bounded by 0.018 and 0.008, the jackknife's
    own scatter), so that an excess-kurtosis convention (0) or a missing normalisation fails by far;
    tails left and right, both methods: alpha = 2, gamma = sigma^2/2 and C = sigma/sqrt(2 pi) in units
    of c = u/sigma, within Z errors, alpha's error below 0.08."""
    for b, a in [(1, 0), (4, 0), (4, 1)]:
        assert abs(moment_z(known, "kurtosis", b, a, 3.0)) < Z and known.errors["kurtosis"][a, b - 1] < 0.018
        assert abs(moment_z(known, "skewness", b, a, 0.0)) < Z and known.errors["skewness"][a, b - 1] < 0.008
        assert known.moments["sigma"][a, b - 1] == pytest.approx(1.0, abs=Z * known.errors["sigma"][a, b - 1])
        g, C, _ = stretched_params(2.0, float(known.moments["sigma"][a, b - 1]) / 1.0)
        for method in vdf.METHODS:
            for side, fit in tails_of(known, f"bin{b}", "xy"[a], method).items():
                assert fit["status"] == "fitted" and fit["errors"].startswith("jackknife")
                assert abs(fit["alpha"] - 2.0) < Z * fit["alpha_err"] and fit["alpha_err"] < 0.08, (b, a, method, side, fit)
                assert abs(fit["gamma"] - g) < Z * fit["gamma_err"], fit
                assert abs(fit["C"] - C) < Z * fit["C_err"], fit
                assert fit["c_from"] == pytest.approx(1.0) and fit["c_to"] > 3.0


@pytest.mark.parametrize("b, alpha", [(2, 1.0), (3, 1.5)])
def test_stretched_exponential_tails_are_recovered(known, b, alpha):
    """P(c) = C exp(-gamma |c|^alpha) sampled exactly: alpha, gamma and C recovered within Z errors by both
    methods on both sides, alpha's error below 0.08, and the Gaussian alpha = 2 excluded by > 8 errors.
    The kurtosis is Gamma(5/a) Gamma(1/a) / Gamma(3/a)^2 (6 for alpha = 1), within Z errors."""
    sigma = float(known.moments["sigma"][0, b - 1])
    g, C, kurt = stretched_params(alpha, sigma)
    assert abs(moment_z(known, "kurtosis", b, 0, kurt)) < Z
    for method in vdf.METHODS:
        for side, fit in tails_of(known, f"bin{b}", "x", method).items():
            assert fit["status"] == "fitted", fit
            assert abs(fit["alpha"] - alpha) < Z * fit["alpha_err"] and fit["alpha_err"] < 0.08, (method, side, fit)
            assert abs(fit["alpha"] - 2.0) > 8 * fit["alpha_err"]
            assert abs(fit["gamma"] - g) < Z * fit["gamma_err"] and abs(fit["C"] - C) < Z * fit["C_err"], fit


def test_skewed_samples_have_the_sign_and_size_of_their_skewness(known):
    """Shifted gamma(k = 4): skewness +1 (bin 2) and -1 (bin 3, mirrored), kurtosis 4.5, within Z errors;
    the errors are small enough (< 0.05) that the sign is certain."""
    for b, sign in [(2, 1.0), (3, -1.0)]:
        assert abs(moment_z(known, "skewness", b, 1, sign * 2 / math.sqrt(GAMMA_K))) < Z
        assert known.errors["skewness"][1, b - 1] < 0.05 and np.sign(known.moments["skewness"][1, b - 1]) == sign
        assert abs(moment_z(known, "kurtosis", b, 1, 3 + 6 / GAMMA_K)) < Z


def test_bimodal_p_uy_is_found_and_the_others_are_unimodal(known):
    """Mixture of N(-+1, 0.25): two peaks at u = -+x* with x* = a tanh(a x*/s^2) (0.99933), i.e. at
    c = -+x*/sigma, heights sigma p(x*) (the exact mixture density there). Found within Z errors and
    within 0.02 in c (1/5 of a histogram bin) and 2% in height (the parabola through +-0.3 around the
    peak is biased by ~0.2%). Every other component and bin is unimodal (no false peaks)."""
    pk = known.peaks["bin1"]["y"]
    assert pk["kind"] == "bimodal" and pk["significance"] > 20
    x = 1.0
    for _ in range(50):
        x = MIX_A * math.tanh(MIX_A * x / MIX_S**2)
    sigma = float(known.moments["sigma"][1, 0])
    assert sigma == pytest.approx(math.sqrt(MIX_A**2 + MIX_S**2), rel=0.01)
    p = sum(0.5 * math.exp(-0.5 * ((x - m) / MIX_S) ** 2) / (MIX_S * math.sqrt(2 * math.pi)) for m in (-MIX_A, MIX_A))
    for k, sign in enumerate((-1.0, 1.0)):
        assert abs(pk["c"][k] - sign * x / sigma) < min(0.02, Z * pk["c_err"][k])
        assert abs(pk["H"][k] - sigma * p) < Z * pk["H_err"][k] + 0.002 * sigma * p
        assert pk["H"][k] == pytest.approx(sigma * p, rel=0.02)
        assert pk["u"][k] == pytest.approx(pk["c"][k] * sigma)
    assert pk["separation"] == pytest.approx(2 * x / sigma, abs=Z * pk["separation_err"] + 1e-3)
    # the dip at c = 0, as deep as the mixture's density there (raised ~10% by the smoothing)
    p0 = math.exp(-0.5 * (MIX_A / MIX_S) ** 2) / (MIX_S * math.sqrt(2 * math.pi))
    assert abs(pk["dip_c"]) < 0.2 and pk["dip_P"] == pytest.approx(sigma * p0, rel=0.15)
    for label, comps in known.peaks.items():
        for comp, other in comps.items():
            if (label, comp) != ("bin1", "y"):
                assert other["kind"] == "unimodal", (label, comp, other)


def noisy_groups(rng, density_of, total, groups=32, width=0.1, c_range=10.0):
    """Histogram counts (1 + groups, bins) of `total` samples of a density: per group independent Poisson
    counts with the bin integrals (Simpson over 8 sub-intervals) as means; totals, then the
    delete-one-group histograms. Returns (edges, centres, counts)."""
    from granpois.analysis import stats

    edges = vdf.histogram_edges(c_range, width)
    sub = np.linspace(0.0, 1.0, 9)
    xs = edges[:-1, None] + width * sub[None, :]
    simpson = np.array([1, 4, 2, 4, 2, 4, 2, 4, 1]) / 24.0
    mean = (density_of(xs) @ simpson) * width * total / groups
    return edges, 0.5 * (edges[1:] + edges[:-1]), stats.delete_one(rng.poisson(mean, size=(groups, len(mean))) * 1.0)


def test_tail_fits_recover_known_parameters_from_noisy_histograms():
    """Poisson-noisy histograms of 4e5 samples of P(c) = C exp(-gamma |c|^alpha) (unit variance) in 32
    jackknife groups (as vdf uses at most; the jackknife's own error is then ~13%): both methods, both sides recover alpha, gamma and C within Z errors, alpha's error
    below 0.05, for alpha = 1 and 1.5 (the scipy least-squares and Brent minimiser behind the fits)."""
    rng = np.random.default_rng(11)
    for alpha in (1.0, 1.5):
        g, C, _ = stretched_params(alpha)
        edges, _, loo = noisy_groups(rng, lambda c: C * np.exp(-g * np.abs(c) ** alpha), 4e5)
        for side in vdf.SIDES:
            for method, fit in zip(vdf.METHODS, vdf.tail_fits(edges, loo, 1.0, 10, side)):
                assert fit["status"] == "fitted" and fit["errors"] == "jackknife (32 groups)", fit
                assert abs(fit["alpha"] - alpha) < Z * fit["alpha_err"] and fit["alpha_err"] < 0.05, (method, fit)
                assert abs(fit["gamma"] - g) < Z * fit["gamma_err"] and abs(fit["C"] - C) < Z * fit["C_err"], fit


def test_peaks_are_recovered_from_a_noisy_bimodal_histogram():
    """An equal mixture of N(-+1, 0.5^2) (in c), 4e5 samples with Poisson noise in 32 groups: bimodal,
    peaks at -+x* (x* = tanh(4 x*) = 0.99933, the mixture's maxima) within Z errors and 0.03, heights
    within 2% of the density there; a single N(0, 1) of the same size is unimodal at 0 within 0.03."""
    rng = np.random.default_rng(12)
    gauss = lambda c, m, s: np.exp(-0.5 * ((c - m) / s) ** 2) / (s * math.sqrt(2 * math.pi))  # noqa: E731
    mix = lambda c: 0.5 * (gauss(c, -MIX_A, MIX_S) + gauss(c, MIX_A, MIX_S))  # noqa: E731
    _, centres, loo = noisy_groups(rng, mix, 4e5)
    pk = vdf.find_peaks(centres, loo, 0.1, 0.1, 5.0)
    x = 1.0
    for _ in range(50):
        x = MIX_A * math.tanh(MIX_A * x / MIX_S**2)
    assert pk["kind"] == "bimodal", pk
    for k, sign in enumerate((-1.0, 1.0)):
        assert abs(pk["c"][k] - sign * x) < min(0.03, Z * pk["c_err"][k]), pk
        assert pk["H"][k] == pytest.approx(float(mix(np.array(x))), rel=0.02)
    _, centres, loo = noisy_groups(rng, lambda c: gauss(c, 0.0, 1.0), 4e5)
    one = vdf.find_peaks(centres, loo, 0.1, 0.1, 5.0)
    assert one["kind"] == "unimodal" and abs(one["c"][0]) < min(0.03, Z * one["c_err"][0]), one


def test_chunked_reading_gives_the_same_result(tmp_path):
    rng = np.random.default_rng(8)
    F, per = 30, 200
    pos = frames_in_bins(rng, 2, per, F, 4.0, 8.0)
    vel = rng.normal(size=(F, 2 * per, 2))
    run_dir = write_run(tmp_path / "r", channel(8.0), np.arange(F) * 1.0, pos, vel, bulk=True)
    base = vdf.compute(run_dir, vdf.VdfOptions(nbins=(2,), t_from=0.0))
    other = vdf.compute(run_dir, vdf.VdfOptions(nbins=(2,), t_from=0.0, chunk_frames=7))
    np.testing.assert_array_equal(other.hist, base.hist)
    for k in base.moments:
        np.testing.assert_allclose(other.moments[k], base.moments[k], rtol=1e-12)
        np.testing.assert_allclose(other.errors[k], base.errors[k], rtol=1e-9)
    for t1, t2 in zip(base.tails, other.tails):
        assert t1["status"] == t2["status"]
        if t1["alpha"] is not None:
            assert t1["alpha"] == pytest.approx(t2["alpha"], rel=1e-9)


# --- error bars ----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def correlated(tmp_path_factory):
    """12 independent runs of 4 Gaussian bins x 500 particles x 200 frames whose velocities are AR(1)
    in time (correlation 0.8 per frame): u^2 has 2 tau_int = (1 + 0.64)/(1 - 0.64) = 4.6 frames."""
    rng = np.random.default_rng(77)
    rho, F, per = 0.8, 200, 500
    out = []
    for k in range(12):
        pos = frames_in_bins(rng, 4, per, F, 2.0, 8.0)
        vel = np.zeros((F, 4 * per, 2))
        vel[0] = rng.normal(size=(4 * per, 2))
        for t in range(1, F):
            vel[t] = rho * vel[t - 1] + math.sqrt(1 - rho**2) * rng.normal(size=(4 * per, 2))
        run_dir = write_run(tmp_path_factory.mktemp(f"ar{k}") / "r", channel(8.0), np.arange(F) * 1.0, pos, vel,
                            bulk=True)
        out.append(vdf.compute(run_dir, vdf.VdfOptions(nbins=(4,), bins=("all",), t_from=0.0)))
    return out


def test_error_bars_match_the_scatter_of_independent_runs(correlated):
    """The reported errors of sigma, skewness, kurtosis and of both tail fits' alpha against the spread of
    12 independent runs, pooled over 4 bins x 2 components (x 2 sides for alpha): within a factor 1.35
    (the spread of 48 values is known to ~10%). Errors that treated the samples as independent would be
    1.55 (kurtosis) to 2.1 (sigma) times too small (2 tau_int of u^4, u^3, u^2: 2.4, 3.1, 4.6 frames),
    and m / n_eff must show the correlation of u^2. For alpha, the fits' own (Poisson, chi^2-scaled)
    errors give 1.39: only the jackknife passes."""
    for name in ("sigma", "skewness", "kurtosis"):
        vals = np.array([r.moments[name] for r in correlated])
        errs = np.array([r.errors[name] for r in correlated])
        ratio = math.sqrt(np.mean(vals.var(axis=0, ddof=1)) / np.mean(errs**2))
        assert 1 / 1.35 < ratio < 1.35, (name, ratio)
    for method in vdf.METHODS:
        vals = np.array([[t["alpha"] for t in r.tails if t["method"] == method] for r in correlated], dtype=float)
        errs = np.array([[t["alpha_err"] for t in r.tails if t["method"] == method] for r in correlated], dtype=float)
        ratio = math.sqrt(np.mean(vals.var(axis=0, ddof=1)) / np.mean(errs**2))
        assert 1 / 1.35 < ratio < 1.35, (method, ratio)
        assert abs(vals.mean() - 2.0) < 4 * math.sqrt(np.mean(errs**2) / vals.size)  # no bias either
    ineff = np.mean([r.samples[None, :] / r.n_eff for r in correlated])
    assert 3.0 < ineff < 6.5, ineff  # 4.6 expected; blocks of 16 frames catch most of it


# --- a real run -----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def elastic_run(tmp_path_factory):
    """An elastic 2D channel at equilibrium: g = 0, e_n = e_w = 1, smooth walls, nu = 0.1, W = 20, L = 40
    (102 disks), 200 frames over t = 200 (~2.5 s). The velocities are Maxwellian in every bin. Longer
    than the thesis-free minimum because the lattice start leaves sound waves that decay over ~50 time
    units and correlate the samples: 12 blocks of 16 frames are needed for honest error bars."""
    from granpois.simulation import Run

    run_dir = tmp_path_factory.mktemp("elastic") / "run"
    cfg = from_dict({"geometry": "channel", "e_n": 1.0, "e_w": 1.0, "beta_w": -1.0, "g": 0.0, "nu": 0.1, "W_d": 20.0,
                     "L_W": 2.0, "t_end": 200.0, "frame_dt": 1.0, "seed": 1})
    Run.create(cfg, run_dir).advance(quiet=True)
    return run_dir


def test_elastic_run_is_gaussian_within_errors(elastic_run):
    """4 bins of 5 d, all analysed (~5000 samples each): every skewness and kurtosis - 3 within 5 errors
    and their mean z^2 below 3 (1 expected; the error bars from 12 blocks are rough and a finite system
    of 102 disks has kurtosis 3 (1 - 1/N) and slow sound modes, hence the loose bounds); per tail-fit
    method, at least 12 of the 16 tails fitted, each alpha within 5 errors of 2 and the mean of
    (alpha - 2)/error within 1.5 (16 values: a bias of a third of an error bar is visible); the histogram
    agrees with the Gaussian reference where it holds >= 20 counts: chi^2 per point with the block errors
    below 2.5 (1.4-1.9 over 8 seeds: errors from 12 groups; sigma off by 5% would give ~3 or more).
    Seeds 2-8 of the same run pass all of these too. A wrong
    normalisation (c not divided by sigma), a missing mean subtraction or an excess-kurtosis convention
    would each fail by far."""
    r = vdf.compute(elastic_run, vdf.VdfOptions(nbins=(4,), bins=("all",)))
    assert r.window["t_from"] == 0.0 and r.samples.min() > 4000
    z2 = []
    for name, exact in (("skewness", 0.0), ("kurtosis", 3.0)):
        z = (r.moments[name] - exact) / r.errors[name]
        assert np.all(np.abs(z) < 5.0), (name, z)
        z2 += list(z.ravel() ** 2)
    assert np.mean(z2) < 3.0
    np.testing.assert_allclose(r.moments["sigma"], 1.0, atol=0.1)  # T0 = 1, energy conserved
    for method in vdf.METHODS:
        fitted = [t for t in r.tails if t["method"] == method and t["alpha"] is not None]
        assert len(fitted) >= 12, method  # of 16 tails
        z = np.array([(t["alpha"] - 2.0) / t["alpha_err"] for t in fitted])
        assert np.all(np.abs(z) < 5.0) and abs(z.mean()) < 1.5, (method, z)
    gauss = vdf.gaussian_reference(r.edges)
    for slot in range(len(r.chosen)):
        P, _, P_block = r.P(slot)
        filled = r.hist[0, slot] >= 20  # |c| < ~2.5: Gaussian errors
        chi2 = ((P - gauss) / np.where(filled, P_block, np.inf)) ** 2
        assert np.sum(chi2) / np.sum(filled) < 2.5, (slot, chi2.sum(axis=1) / filled.sum(axis=1))
    assert all(p["kind"] == "unimodal" for comps in r.peaks.values() for p in comps.values())


def test_cli_end_to_end(elastic_run):
    group = click.Group(commands=[vdf_command])
    runner = CliRunner()
    result = runner.invoke(group, ["vdf", str(elastic_run), "--bins", "4", "--pick", "all", "--width", "0.2"])
    assert result.exit_code == 0, result.output
    assert "window: t = 0 .. 200" in result.output and "bin1 (bin 1," in result.output
    assert "wrote vdf_bin1.csv, vdf_bin2.csv, vdf_bin3.csv, vdf_bin4.csv, vdf_moments.csv" in result.output
    lines = (elastic_run / "vdf_bin1.csv").read_text().splitlines()
    assert lines[0].startswith("# granpois vdf of") and lines[1].startswith("# units: c [1]")
    assert lines[2].split(",") == ["c", "P_x", "P_x_err", "P_x_err_block", "n_x", "P_y", "P_y_err", "P_y_err_block",
                                   "n_y", "gauss"]
    table = np.array([[float(x) for x in row.split(",")] for row in lines[3:]])
    assert table.shape == (100, 10)  # --width 0.2 over [-10, 10]
    assert np.sum(table[:, 1]) * 0.2 == pytest.approx(1.0) and np.sum(table[:, 5]) * 0.2 == pytest.approx(1.0)
    moments = [line for line in (elastic_run / "vdf_moments.csv").read_text().splitlines() if not line.startswith("#")]
    assert moments[0] == ("bin,y,component,samples,n_eff,sigma,sigma_err,skewness,skewness_err,kurtosis,"
                          "kurtosis_err")
    assert len(moments) == 1 + 4 * 2 and moments[1].startswith("1,2.5,x,") and moments[8].startswith("4,17.5,y,")
    tails = [line.split(",") for line in (elastic_run / "vdf_tails.csv").read_text().splitlines()
             if not line.startswith("#")]
    assert tails[0] == list(vdf.TAIL_COLUMNS) and len(tails) == 1 + 4 * 2 * 2 * 2
    summary = tomllib.loads((elastic_run / "vdf_summary.toml").read_text())
    head = summary["granpois_vdf"]
    assert head["command"] == f"granpois vdf {elastic_run} --bins 4 --pick all --width 0.2"
    assert head["granpois_version"] and "--block 16" in head["resolved_command"]
    assert head["outputs"] == ["vdf_bin1.csv", "vdf_bin2.csv", "vdf_bin3.csv", "vdf_bin4.csv", "vdf_moments.csv",
                               "vdf_tails.csv", "vdf_summary.toml"]
    assert summary["window"]["frames"] == 201 and summary["tails"]["threshold"] == 1.0
    assert summary["grid"]["named"] == {"wall": "1", "intermediate": "1", "centre": "2"}
    assert summary["peaks"]["bin1"]["y"]["kind"] == "unimodal"

    # the default bins, again: replaces the earlier outputs and removes the files it does not write
    again = runner.invoke(group, ["vdf", str(elastic_run), "--bins", "4", "--fluct", "instant", "-q"])
    assert again.exit_code == 0, again.output
    assert "replaced vdf_bin1.csv" in again.output and "window:" not in again.output
    assert sorted(p.name for p in elastic_run.glob("vdf_*")) == ["vdf_centre.csv", "vdf_moments.csv",
                                                                  "vdf_summary.toml", "vdf_tails.csv", "vdf_wall.csv"]
    summary = tomllib.loads((elastic_run / "vdf_summary.toml").read_text())
    assert [b["names"] for b in summary["bins"]] == [["wall", "intermediate"], ["centre"]]
    assert summary["options"]["fluct"] == "instant"

    for args, needle in [(["--pick", "middle"], "unknown bin"), (["--range", "0"], "--range 0"),
                         (["--threshold", "20"], "below --range 10"), (["--bins", "1,2,3"], "this box bins 1 axis"),
                         (["--bins", "0"], "--bins: 0 bins along y"), (["--from", "500"], "after the last frame"),
                         (["--pick", "wall,,centre"], "an empty entry"),
                         (["--bins", "4", "--nbins", "4"], "give one")]:
        bad = runner.invoke(group, ["vdf", str(elastic_run)] + args)
        assert bad.exit_code == 2 and needle in bad.output, (args, bad.output)
    missing = runner.invoke(group, ["vdf", str(elastic_run / "nope")])
    assert missing.exit_code == 2 and "no such directory" in missing.output


def test_the_old_option_names_still_work_and_warn(elastic_run, tmp_path):
    """--nbins (the grid before it was --bins) and --bins with bin names (the bins to write, now --pick)
    give the same tables as the new names, with a deprecation warning each."""
    group = click.Group(commands=[vdf_command])
    runner = CliRunner()
    new, old = tmp_path / "new", tmp_path / "old"
    r = runner.invoke(group, ["vdf", str(elastic_run), "--bins", "4", "--pick", "wall,centre", "-q", "--out", str(new)])
    assert r.exit_code == 0 and "deprecated" not in r.output and "--pick now" not in r.output, r.output
    r = runner.invoke(group, ["vdf", str(elastic_run), "--nbins", "4", "--bins", "wall,centre", "-q", "--out", str(old)])
    assert r.exit_code == 0, r.output
    assert "--nbins is deprecated: the bin grid is --bins" in r.output
    assert "--bins wall,centre: bins to write are --pick now" in r.output
    assert sorted(p.name for p in old.iterdir()) == sorted(p.name for p in new.iterdir())
    for name in ("vdf_wall.csv", "vdf_centre.csv", "vdf_moments.csv"):
        assert (old / name).read_text() == (new / name).read_text()
    resolved = tomllib.loads((old / "vdf_summary.toml").read_text())["granpois_vdf"]["resolved_command"]
    assert " --bins 4 " in resolved and " --pick wall,centre " in resolved and "--nbins" not in resolved


# --- error paths and the duct ---------------------------------------------------------------------------
def test_empty_and_thin_bins_are_not_estimated_and_thin_tails_are_not_fitted(tmp_path):
    """A chosen bin without particles, without spread, or with fewer than 100 samples is written as "not
    estimated" with its reason (tails, summary, a warning; no distribution file), and the other chosen
    bins are analysed as usual; the command exits 0."""
    rng = np.random.default_rng(3)
    F = 10
    pos = frames_in_bins(rng, 3, 20, F, 2.0, 8.0)
    pos[..., 1] += 2.0  # bins 2..4 of width 2 (bin 1, the wall bin, stays empty)
    pos[:, 40:, 1] = 7.0  # 20 in bin 4, 0 in bin 3
    pos[:, 20:40, 1] = 3.0  # 40 in bin 2
    pos[:, :20, 1] = 3.5
    vel = rng.normal(size=(F, 60, 2))
    vel[:, 40:, 1] = 0.7  # bin 4: u_y = 0 in every sample
    run_dir = write_run(tmp_path / "r", channel(8.0), np.arange(F) * 1.0, pos, vel)
    r = vdf.compute(run_dir, vdf.VdfOptions(nbins=(4,), bins=("wall", "2", "3", "4"), t_from=0.0))
    reasons = {c["label"]: c.get("not_estimated") for c in r.chosen}
    assert reasons["wall"].startswith("no particles in the window t = 0 .. 9")
    assert reasons["bin3"].startswith("no particles")
    assert reasons["bin4"].startswith("u_y is the same in every sample (sigma = 0)")
    assert reasons["bin2"] is None and r.samples[1] == 400
    for label in ("wall", "bin3", "bin4"):
        assert any(f"bin {label} (bin " in w and "is not estimated: " + reasons[label] in w for w in r.warnings)
        rows = [t for t in r.tails if t["bin"] == label]
        assert len(rows) == 2 * 2 * 2 and all(t["status"] == "not estimated: " + reasons[label] for t in rows)
        assert all(t["alpha"] is None for t in rows)
        assert r.peaks[label]["x"]["kind"] == "not estimated"
    # a bin of 400 samples is enough for moments but not for tails: they are "not fitted", not numbers
    tails2 = [t for t in r.tails if t["bin"] == "bin2"]
    assert all(t["status"].startswith("not fitted: ") and t["alpha"] is None for t in tails2)
    assert "histogram bins with >= 10 counts from |c| = 1 outward (need 4)" in tails2[0]["status"]
    assert any("fewer than 100 samples" in n for n in r.notes)  # the empty and the other thin bins
    assert np.isnan(r.moments["kurtosis"][:, 0]).all()  # the empty bin's moments are nan
    paths, _ = vdf.write(r, "granpois vdf test")
    assert sorted(p.name for p in paths if p.name.startswith("vdf_bin") or p.name == "vdf_wall.csv") == ["vdf_bin2.csv"]
    rows = [line.split(",") for line in (run_dir / "vdf_tails.csv").read_text().splitlines() if not line.startswith("#")]
    assert rows[1][0] == "wall" and rows[1][5].startswith("not estimated: no particles") and rows[1][6] == ""
    summary = tomllib.loads((run_dir / "vdf_summary.toml").read_text())
    entry = {b["label"]: b for b in summary["bins"]}
    assert entry["wall"]["estimated"] is False and entry["wall"]["not_estimated"] == reasons["wall"]
    assert "file" not in entry["wall"] and entry["bin2"]["file"] == "vdf_bin2.csv"
    # too few samples for a distribution: not estimated, through the command too (exit 0, a warning)
    thin = write_run(tmp_path / "thin", channel(8.0), np.arange(2) * 1.0, pos[:2], vel[:2])
    r = vdf.compute(thin, vdf.VdfOptions(nbins=(4,), bins=("2",), t_from=0.0))
    assert r.chosen[0]["not_estimated"].startswith("only 80 samples (particle-frames) in the window t = 0 .. 1; "
                                                   "a distribution needs >= 100")
    result = CliRunner().invoke(click.Group(commands=[vdf_command]), ["vdf", str(thin), "--bins", "4", "--pick", "2",
                                                                        "--from", "0"])
    assert result.exit_code == 0, result.output
    assert "warning: bin bin2 (bin 2, y = 3) is not estimated: only 80 samples" in result.output
    assert "bin2 (bin 2, 80 samples): not estimated (only 80 samples" in result.output  # not "unimodal"
    assert (thin / "vdf_tails.csv").exists() and not (thin / "vdf_bin2.csv").exists()


@pytest.fixture(scope="module")
def dilute_run(tmp_path_factory):
    """A short run of a wide dilute channel like configs/bimodality_nu0.01.toml (nu = 0.01, W = 200, e_n =
    0.9, beta_w = 0) but short: L = 60 (153 disks), t_end = 20 (21 frames): about 3200 samples in all,
    ~24 per bin of the default 133-bin grid (eq. 2.22)."""
    from granpois.simulation import Run

    run_dir = tmp_path_factory.mktemp("dilute") / "run"
    cfg = from_dict({"geometry": "channel", "e_n": 0.9, "e_w": 1.0, "beta_w": 0.0, "nu": 0.01, "W_d": 200.0,
                     "L_W": 0.3, "t_end": 20.0, "frame_dt": 1.0, "seed": 1})
    Run.create(cfg, run_dir).advance(quiet=True)
    return run_dir


def test_a_short_dilute_run_gets_a_coarser_default_grid(dilute_run):
    """By default vdf coarsens the grid until the named bins hold >= 100 samples (a note says so) and
    analyses them; with the fine grid asked for, the thin named bins are not estimated (a warning each),
    the command still exits 0 and writes its tables."""
    r = vdf.compute(dilute_run, vdf.VdfOptions())
    assert r.grid.counts[0] < 133 and any("vdf uses" in n and "--bins" in n for n in r.notes), r.notes
    assert [c["label"] for c in r.chosen] == ["wall", "intermediate", "centre"]
    assert all("not_estimated" not in c and r.samples[c["flat"]] >= vdf.MIN_SAMPLES for c in r.chosen)
    group = click.Group(commands=[vdf_command])
    result = CliRunner().invoke(group, ["vdf", str(dilute_run), "--bins", "133"])
    assert result.exit_code == 0, result.output
    assert "is not estimated: only" in result.output and "wrote " in result.output
    rows = (dilute_run / "vdf_tails.csv").read_text().splitlines()
    assert any(',"not estimated: only ' in line for line in rows)  # quoted: the reason holds a comma
    assert not (dilute_run / "vdf_wall.csv").exists()


def test_duct_bins_components_and_files(tmp_path):
    """A 12 x 12 duct on an 8 x 8 grid: the five default bins, three components, y and z columns."""
    rng = np.random.default_rng(9)
    cfg = from_dict({"geometry": "duct", "W_d": 12.0, "L_W": 0.75, "D_W": 1.0, "nu": 0.05})
    F, per = 20, 10
    yz = np.array([(iy, iz) for iy in range(8) for iz in range(8)], dtype=float)
    n = 64 * per
    pos = np.zeros((F, n, 3))
    pos[..., 0] = rng.random((F, n)) * 9.0
    pos[..., 1:] = (np.repeat(yz, per, axis=0) + 0.05 + 0.9 * rng.random((F, n, 2))) * 1.5
    vel = rng.normal(size=(F, n, 3))
    run_dir = write_run(tmp_path / "duct", cfg, np.arange(F) * 1.0, pos, vel, bulk=True)
    r = vdf.compute(run_dir, vdf.VdfOptions(nbins=(8, 8), t_from=0.0))
    assert [(c["label"], c["index"]) for c in r.chosen] == [("wall", "1:4"), ("intermediate", "2:2"),
                                                             ("centre", "4:4"), ("corner", "1:1"),
                                                             ("wall-centre", "4:1")]
    assert r.components == ("x", "y", "z") and r.moments["kurtosis"].shape == (3, 64)
    vdf.write(r, "granpois vdf duct")
    head = (run_dir / "vdf_corner.csv").read_text().splitlines()
    assert "at y = 0.75, z = 0.75" in head[0] and head[2].endswith("P_z,P_z_err,P_z_err_block,n_z,gauss")
    moments = [line.split(",") for line in (run_dir / "vdf_moments.csv").read_text().splitlines()
               if not line.startswith("#")]
    assert moments[0][:4] == ["bin", "y", "z", "component"] and len(moments) == 1 + 64 * 3
    assert moments[1][:4] == ["1:1", "0.75", "0.75", "x"] and moments[-1][:4] == ["8:8", "11.25", "11.25", "z"]
    summary = tomllib.loads((run_dir / "vdf_summary.toml").read_text())
    assert summary["bins"][4] | {"sigma": None, "samples": None} == {
        "label": "wall-centre", "index": "4:1", "names": ["wall-centre"], "file": "vdf_wall-centre.csv",
        "y": 5.25, "z": 0.75, "samples": None, "sigma": None, "outside_range": [0, 0, 0]}


def test_the_command_module_imports_only_click():
    """`granpois --help` stays instant: granpois.cli.analyses imports numpy, h5py and the analysis only when
    the command runs."""
    import subprocess
    import sys

    code = "import sys, granpois.cli.analyses; print(sorted(m for m in ('numpy', 'h5py', 'numba') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
