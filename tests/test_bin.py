"""`granpois bin`: bins, fields, whole-run quantities and error bars, on synthetic and real runs.

Synthetic run directories are written with the run-file writer (granpois.io.h5md) and a resolved
config; their frames have known densities, mean flows and temperatures. Deterministic ones are built
so that every bin's sums are known exactly (particles placed in pairs symmetric about the bin centre,
fluctuations of +-sigma summing to zero per bin and frame), so the results must match to round-off.
Random ones test the statistics: means within a few standard errors and error bars against the
scatter of independent realisations.
"""

import math

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from granpois.analysis import kinetic, profiles, stats
from granpois.analysis.binning import default_count, make_grid, per_frame_sums
from granpois.analysis.frames import chunk_frames_for, open_run
from granpois.cli import main
from granpois.config import from_dict, tomllib
from granpois.errors import ConfigError, RunDirError
from granpois.io import h5md
from granpois.simulation import OBSERVABLES

ROUNDOFF = 1e-10  # relative; sums over a few hundred samples of O(1) numbers


# --- writing synthetic runs ------------------------------------------------------------------
def write_run(run_dir, config, times, pos, vel, observables=None, bulk=False):
    """A run directory with frames (F, N, dim) and observables (default: kinetic energy from vel,
    zeros for the others). bulk=True writes whole datasets at once (same layout as append_frame)."""
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.toml").write_text(config.to_toml())
    F, n, dim = pos.shape
    path = run_dir / "run.h5"
    specs = {k: (shape(dim), dt) for k, (shape, dt) in OBSERVABLES.items()}
    h5md.create(path, n=n, dim=dim, edges=config.box, walls=config.walls, observables=specs,
                parameters={"granpois_version": "test", "seed": config.seed, "config_hash": config.hash(),
                            "config_toml": config.to_toml(), "n_particles": n, "geometry": config.geometry,
                            "dim": dim})
    obs = {k: np.zeros((F,) + tuple(shape), dtype=dt) for k, (shape, dt) in specs.items()}
    obs["kinetic_energy"] = 0.5 * (vel**2).sum(axis=(1, 2))
    obs.update(observables or {})
    image = np.zeros((F, n, dim), dtype=np.int32)
    if not bulk:
        for k, t in enumerate(times):
            h5md.append_frame(path, k, float(t), {"position": pos[k], "velocity": vel[k], "image": image[k]},
                              {name: value[k] for name, value in obs.items()})
        return run_dir
    with h5py.File(path, "a", locking=False) as f:
        groups = [(f["particles/all"][name], data) for name, data in
                  (("position", pos), ("velocity", vel), ("image", image))]
        groups += [(f["observables"][name], value) for name, value in obs.items()]
        for group, data in groups:
            for name in ("step", "time", "value"):
                group[name].resize(F, axis=0)
            group["step"][:] = np.arange(F)
            group["time"][:] = times
            group["value"][:] = data
    return run_dir


def channel(W=12.0, L=12.0, **kw):
    return from_dict({"geometry": "channel", "W_d": W, "L_W": L / W, "nu": 0.05, "g": 1.0, **kw})


# Exact channel frames: bins of width 2 (W = 12, 6 bins, centres 1, 3, ..., 11); per bin and frame 4
# particles at y_c -+ H (two each) with v_x = U(y) + sigma*eps + delta_t, v_y = tau*eta, where eps and
# eta are +-1 patterns with zero sum and zero correlation with y - y_c in every bin. Over the frames
# delta_t = +-delta alternates (zero mean). Then per bin, exactly:
#   Ux = mean of U(y_c -+ H), Uy = 0, Tyy = tau^2,
#   Txx = sigma^2 + var_within + delta^2 (fluct mean) or sigma^2 + var_within (fluct instant),
# with var_within = ((U(y_c + H) - U(y_c - H))/2)^2.
H, SIGMA, TAU, DELTA = 0.5, 0.7, 0.4, 0.3
EPS = np.array([1.0, -1.0, 1.0, -1.0])  # at y_c - H, y_c - H, y_c + H, y_c + H
ETA = np.array([1.0, -1.0, -1.0, 1.0])
PROFILES = {
    "linear shear": (lambda y: 0.8 * y - 2.0, lambda y: 0.8 + 0 * y),
    "parabola": (lambda y: 0.25 * y * (12.0 - y), lambda y: 0.25 * (12.0 - 2.0 * y)),
}


def exact_frames(U, n_frames=4, n_bins=6, W=12.0, L=12.0, rng=None):
    rng = rng or np.random.default_rng(3)
    yc = (np.arange(n_bins) + 0.5) * (W / n_bins)
    y = (yc[:, None] + np.array([-H, -H, H, H])[None, :]).ravel()
    n = len(y)
    pos = np.zeros((n_frames, n, 2))
    vel = np.zeros((n_frames, n, 2))
    for t in range(n_frames):
        delta = DELTA if t % 2 == 0 else -DELTA
        perm = rng.permutation(n)  # the particle order must not matter
        pos[t, :, 0] = rng.random(n) * L
        pos[t, :, 1] = y
        vel[t, :, 0] = U(y) + SIGMA * np.tile(EPS, n_bins) + delta
        vel[t, :, 1] = TAU * np.tile(ETA, n_bins)
        pos[t], vel[t] = pos[t][perm], vel[t][perm]
    return yc, pos, vel


# --- bins ------------------------------------------------------------------------------------
@pytest.mark.parametrize("W", [1.2, 2.0, 2.2, 3.0, 4.7, 6.0, 20.0, 31.0, 200.0, 1570.0])
def test_default_bin_width_is_between_d_and_2d(W):
    n = default_count(W)
    assert 1.0 <= W / n <= 2.0
    if W >= 3.0:  # wide enough that a width near 1.5 d is available
        assert abs(W / n - 1.5) <= 0.25


def test_grid_axes_per_geometry_and_bad_bins():
    assert make_grid((40, 20), (False, True)).axes == (1,)
    assert make_grid((12, 6, 6), (False, True, False)).axes == (1,)
    g = make_grid((9, 6, 3), (False, True, True))
    assert g.axes == (1, 2) and g.counts == (4, 2)
    assert make_grid((12, 12), (False, False)).n_bins == 1
    assert make_grid((12, 12), (False, False), (5,)).counts == (5,)
    assert make_grid((9, 6, 6), (False, True, True), (3,)).counts == (3, 3)
    with pytest.raises(ValueError, match="give N or NY"):
        make_grid((40, 20), (False, True), (3, 4))
    with pytest.raises(ValueError, match="at least 1"):
        make_grid((40, 20), (False, True), (0,))


def test_assign_and_per_frame_sums_match_brute_force():
    rng = np.random.default_rng(1)
    grid = make_grid((9.0, 6.0, 4.0), (False, True, True), (5, 3))
    pos = rng.random((3, 200, 3)) * np.array([9.0, 6.0, 4.0])
    pos[0, 0, 1:] = [6.0, 4.0]  # exactly on the far walls: last bins
    idx = grid.assign(pos)
    wy, wz = 6.0 / 5, 4.0 / 3
    for t in range(3):
        for i in range(200):
            iy = min(int(pos[t, i, 1] // wy), 4)
            iz = min(int(pos[t, i, 2] // wz), 2)
            assert idx[t, i] == iy * 3 + iz
    w = rng.normal(size=(3, 200))
    count, (s,) = per_frame_sums(idx, grid.n_bins, [w])
    for t in range(3):
        for b in range(grid.n_bins):
            assert count[t, b] == np.sum(idx[t] == b)
            assert s[t, b] == pytest.approx(w[t][idx[t] == b].sum(), abs=1e-12)


def test_memory_is_bounded_whatever_the_run_length(tmp_path):
    """The sub-block table and a chunk stay within their budgets for 10^7 frames of 10^5 particles."""
    cfg = from_dict({"geometry": "duct", "W_d": 75.0, "L_W": 1.0, "D_W": 1.0, "nu": 0.05})
    run = open_run(write_run(tmp_path / "r", cfg, np.arange(2.0), np.full((2, 1, 3), 1.0), np.zeros((2, 1, 3))))
    grid = make_grid(run.edges, run.walls, (50, 50))
    for opts in (profiles.BinOptions(), profiles.BinOptions(fluct="instant", average="literal")):
        acc = profiles.Accumulator(run, grid, 0, 10**7, opts)
        assert sum(v.nbytes for v in acc.sums.values()) <= profiles.ACC_BYTES
    assert chunk_frames_for(10**5, 3) * 2 * 8 * 10**5 * 3 <= 32 * 2**20
    with pytest.raises(ConfigError, match="--block 10: 1000000 blocks"):  # too many blocks to hold
        profiles.Accumulator(run, grid, 0, 10**7, profiles.BinOptions(block=10))


# --- exact fields ------------------------------------------------------------------------------
@pytest.mark.parametrize("name", list(PROFILES))
@pytest.mark.parametrize("fluct", ["mean", "instant"])
def test_exact_profiles_are_recovered(tmp_path, name, fluct):
    U, dU = PROFILES[name]
    yc, pos, vel = exact_frames(U)
    n = pos.shape[1]
    F = pos.shape[0]
    # observables with known increments per frame: path 60, pair collisions 10, wall collisions 4
    obs = {"path_length": 60.0 * np.arange(F), "pair_collisions": 10 * np.arange(F),
           "wall_collisions": 4 * np.arange(F)}
    run_dir = write_run(tmp_path / "r", channel(), np.arange(F) * 0.5, pos, vel, obs)
    r = profiles.compute(run_dir, profiles.BinOptions(bins=(6,), fluct=fluct, t_from=0.0))
    exp_U = 0.5 * (U(yc - H) + U(yc + H))
    within = (0.5 * (U(yc + H) - U(yc - H))) ** 2
    exp_Txx = SIGMA**2 + within + (DELTA**2 if fluct == "mean" else 0.0)
    np.testing.assert_allclose(r.coords["y"], yc, rtol=ROUNDOFF)
    np.testing.assert_allclose(r.fields["count"], 4.0, rtol=ROUNDOFF)
    np.testing.assert_allclose(r.fields["n"], 4.0 / (2.0 * 12.0), rtol=ROUNDOFF)
    np.testing.assert_allclose(r.fields["nu"], 4.0 / 24.0 * math.pi / 4, rtol=ROUNDOFF)
    np.testing.assert_allclose(r.fields["Ux"], exp_U, rtol=ROUNDOFF)
    np.testing.assert_allclose(r.fields["Uy"], 0.0, atol=ROUNDOFF)
    np.testing.assert_allclose(r.fields["Txx"], exp_Txx, rtol=ROUNDOFF)
    np.testing.assert_allclose(r.fields["Tyy"], TAU**2, rtol=ROUNDOFF)
    np.testing.assert_allclose(r.fields["T"], 0.5 * (exp_Txx + TAU**2), rtol=ROUNDOFF)
    # whole run: Q (eq. 3.3) = int nu U dy / (nu_mean sqrt(g) W^1.5), nu uniform here
    assert r.whole["Q"] == pytest.approx(np.mean(exp_U) * 12.0 / 12.0**1.5, rel=ROUNDOFF)
    assert r.whole["nu_mean"] == pytest.approx(n * math.pi / 4 / 144.0, rel=ROUNDOFF)
    assert r.whole["lambda_enskog_mean"] == pytest.approx(kinetic.mean_free_path_enskog(r.whole["nu_mean"], 2))
    assert r.whole["Kn_enskog_mean"] == pytest.approx(r.whole["lambda_enskog_mean"] / 12.0)
    assert r.whole["lambda_path"] == pytest.approx(60.0 / 20.0, rel=ROUNDOFF)
    assert r.whole["lambda_path_with_walls"] == pytest.approx(60.0 / 24.0, rel=ROUNDOFF)
    free_time = n * 0.5 / 20.0  # N dt / (2 pair collisions) per frame interval
    assert r.whole["free_time"] == pytest.approx(free_time, rel=ROUNDOFF)
    # peculiar speed about the instantaneous bin mean; exact where U is the same at y_c -+ H
    if name == "linear shear":
        speed = np.sqrt((SIGMA * EPS + 0.8 * H * np.array([-1, -1, 1, 1])) ** 2 + TAU**2).mean()
        assert r.whole["mean_peculiar_speed"] == pytest.approx(speed, rel=ROUNDOFF)
        assert r.whole["lambda_peculiar"] == pytest.approx(speed * free_time, rel=ROUNDOFF)
    # wall values are the wall bins'; a quadratic fit of quadratic data gives the exact gradient at
    # the wall bin's centre, along the inward normal (so -dU/dy at the upper wall)
    assert r.whole["y_low.U_w"] == pytest.approx(exp_U[0], rel=ROUNDOFF)
    assert r.whole["y_high.U_w"] == pytest.approx(exp_U[-1], rel=ROUNDOFF)
    assert r.whole["y_low.T_w"] == pytest.approx(r.fields["T"][0], rel=ROUNDOFF)
    assert r.whole["y_low.dUx_dn"] == pytest.approx(dU(yc[0]), rel=1e-8)
    assert r.whole["y_high.dUx_dn"] == pytest.approx(-dU(yc[-1]), rel=1e-8)


def test_instant_fluctuations_exclude_the_wandering_bin_mean(tmp_path):
    """T(mean) - T(instant) = delta^2/2 exactly: the bin mean's frame-to-frame wandering (in x)."""
    yc, pos, vel = exact_frames(PROFILES["parabola"][0])
    run_dir = write_run(tmp_path / "r", channel(), np.arange(4.0), pos, vel)
    T = {fl: profiles.compute(run_dir, profiles.BinOptions(fluct=fl, bins=(6,), t_from=0)).fields["T"]
         for fl in ("mean", "instant")}
    np.testing.assert_allclose(T["mean"] - T["instant"], DELTA**2 / 2, rtol=1e-9)


def test_weighted_and_literal_averages_differ_as_defined(tmp_path):
    """Two frames, two bins of width 6: bin 0 holds 2 then 6 particles, bin 1 holds 4 then none."""
    cfg = channel()
    pos = np.zeros((2, 6, 2))
    vel = np.zeros((2, 6, 2))
    pos[:, :, 0] = np.arange(6)
    pos[0, :, 1] = [1, 2, 8, 9, 10, 11]  # frame 0: 2 in bin 0 (v_x 0, 2), 4 in bin 1
    vel[0, :, 0] = [0, 2, 7, 7, 7, 7]
    pos[1, :, 1] = [1, 2, 3, 4, 5, 5.5]  # frame 1: all 6 in bin 0 (v_x 3, 5, 3, 5, 3, 5)
    vel[1, :, 0] = [3, 5, 3, 5, 3, 5]
    run_dir = write_run(tmp_path / "r", cfg, np.array([0.0, 1.0]), pos, vel)
    res = {(fl, av): profiles.compute(run_dir, profiles.BinOptions(bins=(2,), fluct=fl, average=av))
           for fl in ("mean", "instant") for av in ("weighted", "literal")}
    # bin 0 samples: frame 0 {0, 2} (mean 1, variance 1), frame 1 {3,5,3,5,3,5} (mean 4, variance 1)
    w, lit = res["mean", "weighted"].fields, res["mean", "literal"].fields
    assert w["Ux"][0] == pytest.approx((0 + 2 + 24) / 8)  # sum of v_x over all 8 samples / 8
    assert lit["Ux"][0] == pytest.approx((1 + 4) / 2)  # mean of the two frame means
    assert w["Txx"][0] == pytest.approx((0 + 4 + 3 * 9 + 3 * 25) / 8 - (26 / 8) ** 2)
    assert lit["Txx"][0] == pytest.approx(((0 + 4) / 2 + (9 + 25) / 2) / 2 - 2.5**2)
    assert res["instant", "weighted"].fields["Txx"][0] == pytest.approx(1.0)
    assert res["instant", "literal"].fields["Txx"][0] == pytest.approx(1.0)
    # bin 1 is empty in frame 1: the literal average skips that frame, the count does not
    assert w["count"][1] == pytest.approx(2.0) and lit["count"][1] == pytest.approx(2.0)
    assert lit["Ux"][1] == pytest.approx(7.0) and w["empty_frac"][1] == pytest.approx(0.5)


def test_smoothing_is_the_running_mean_of_eq_3_4(tmp_path):
    yc, pos, vel = exact_frames(PROFILES["parabola"][0], n_frames=8)
    run_dir = write_run(tmp_path / "r", channel(), np.arange(8.0), pos, vel)
    raw = profiles.compute(run_dir, profiles.BinOptions(bins=(6,), t_from=0))
    sm = profiles.compute(run_dir, profiles.BinOptions(bins=(6,), t_from=0, smooth=3))
    run3 = lambda x: np.convolve(x, np.ones(3) / 3, mode="valid")  # noqa: E731
    np.testing.assert_allclose(sm.coords["y"], run3(yc), rtol=ROUNDOFF)
    for k in ("Ux", "T", "n"):
        np.testing.assert_allclose(sm.fields[k], run3(raw.fields[k]), rtol=ROUNDOFF)
    # wall values stay the raw wall bin's (the smoothed first row sits one bin away from the wall)
    assert sm.whole["y_low.U_w"] == pytest.approx(raw.fields["Ux"][0], rel=ROUNDOFF)


def test_bimodality_peak_and_ratio(tmp_path):
    """A prescribed T profile per bin (U = 0, v = +-sqrt(T_b) in x and y) with peaks on both sides."""
    T_bins = np.array([3.0, 4.0, 6.0, 5.0, 4.0, 5.0, 6.0, 4.0, 3.0])  # symmetric, centre T_0 = 4
    W = 18.0
    yc = (np.arange(9) + 0.5) * 2.0
    y = np.repeat(yc, 4)
    s = np.repeat(np.sqrt(T_bins), 4)
    pos = np.zeros((2, 36, 2))
    vel = np.zeros((2, 36, 2))
    for t in range(2):
        pos[t, :, 0] = np.arange(36) * 0.5
        pos[t, :, 1] = y
        vel[t, :, 0] = s * np.tile(EPS, 9)
        vel[t, :, 1] = s * np.tile(ETA, 9)
    run_dir = write_run(tmp_path / "r", channel(W=W, L=18.0), np.array([0.0, 1.0]), pos, vel)
    r = profiles.compute(run_dir, profiles.BinOptions(bins=(9,)))
    np.testing.assert_allclose(r.fields["T"], T_bins, rtol=ROUNDOFF)
    # the parabola through (4, 6, 5) at y = 3, 5, 7 peaks at y = 5 + 2/6 with T = 6 + 1/24
    assert r.labels == {"y_low": "interior", "y_high": "interior"}
    assert r.whole["T_0"] == pytest.approx(4.0)
    assert r.whole["y_low.T_max_over_T0"] == pytest.approx((6 + 1 / 24) / 4)
    assert r.whole["y_low.y_max"] == pytest.approx(9.0 - (5.0 + 1 / 3))
    assert r.whole["y_high.y_max"] == pytest.approx(r.whole["y_low.y_max"])
    lam0 = kinetic.mean_free_path_enskog(r.whole["nu_0"], 2)
    assert r.whole["y_low.y_max_over_lambda0"] == pytest.approx((9.0 - 16 / 3) / lam0)


def test_duct_bins(tmp_path):
    """A 3 x 2 y-z grid: counts, densities per bin volume and a U_x(y, z) per bin, in y-major order."""
    cfg = from_dict({"geometry": "duct", "W_d": 6.0, "L_W": 1.5, "D_W": 1.0, "nu": 0.05})
    yc, zc = np.array([1.0, 3.0, 5.0]), np.array([1.5, 4.5])
    pos, vel = [], []
    for iy, y in enumerate(yc):
        for iz, z in enumerate(zc):
            k = 2 * (1 + iy + 3 * iz)  # a different, even count per bin
            for j in range(k):
                pos.append([j, y + 0.3 * (-1) ** j, z])
                vel.append([10 * iy + iz, 0.0, 0.5 * (-1) ** j])
    pos = np.array([pos, pos])
    vel = np.array([vel, vel])
    run_dir = write_run(tmp_path / "r", cfg, np.array([0.0, 1.0]), pos, vel)
    r = profiles.compute(run_dir, profiles.BinOptions(bins=(3, 2)))
    np.testing.assert_allclose(r.coords["y"], np.repeat(yc, 2))
    np.testing.assert_allclose(r.coords["z"], np.tile(zc, 3))
    counts = np.array([2 * (1 + iy + 3 * iz) for iy in range(3) for iz in range(2)], dtype=float)
    np.testing.assert_allclose(r.fields["count"], counts)
    np.testing.assert_allclose(r.fields["n"], counts / (2.0 * 3.0 * 9.0))
    np.testing.assert_allclose(r.fields["Ux"], [10 * iy + iz for iy in range(3) for iz in range(2)], atol=1e-12)
    np.testing.assert_allclose(r.fields["Tzz"], 0.25, rtol=ROUNDOFF)
    assert {"y_low.U_w", "y_high.U_w", "z_low.U_w", "z_high.U_w"} <= set(r.whole)
    # the y profile through the centre averages the two central z bins
    assert r.whole["y_low.U_w"] == pytest.approx(0.5)
    default = make_grid(cfg.box, cfg.walls)
    assert all(1.0 <= default.width(a) <= 2.0 for a in (1, 2))
    profiles.write(r, "granpois bin test")
    header = [line for line in (run_dir / "fields.csv").read_text().splitlines() if not line.startswith("#")][0]
    assert header.split(",")[:4] == ["y", "z", "count", "count_err"] and "Uz" in header and "Tzz_err" in header


def test_chunked_reading_gives_the_same_result(tmp_path):
    rng = np.random.default_rng(5)
    F, n = 40, 50
    pos = rng.random((F, n, 2)) * np.array([12.0, 11.0]) + np.array([0.0, 0.5])
    vel = rng.normal(size=(F, n, 2)) + np.array([2.0, 0.0])
    run_dir = write_run(tmp_path / "r", channel(), np.arange(F) * 1.0, pos, vel, bulk=True)
    base = profiles.compute(run_dir, profiles.BinOptions(t_from=0.0))
    for chunk in (1, 7):
        other = profiles.compute(run_dir, profiles.BinOptions(t_from=0.0, chunk_frames=chunk))
        for k in base.fields:
            np.testing.assert_allclose(other.fields[k], base.fields[k], rtol=1e-12)
            np.testing.assert_allclose(other.errors[k], base.errors[k], rtol=1e-9)


# --- statistics --------------------------------------------------------------------------------
def random_realisation(rng, F=2000, n=200, W=20.0, L=20.0, rho=0.8, A=0.5):
    """Frames with density n(y) ~ 1 + 0.5 cos(2 pi y / W), U(y) parabolic, sigma_x(y) varying, and a
    per-bin offset of U_x that is an AR(1) series in time (correlation rho per frame, amplitude A)."""
    grid_y = np.linspace(0.5, W - 0.5, 20001)
    dens = 1 + 0.5 * np.cos(2 * np.pi * grid_y / W)
    cdf = np.cumsum(dens)
    cdf /= cdf[-1]
    y = np.interp(rng.random((F, n)), cdf, grid_y)
    x = rng.random((F, n)) * L
    bins = np.minimum((y // 2.0).astype(int), 9)
    ar = np.zeros((F, 10))
    ar[0] = rng.normal(size=10)
    for t in range(1, F):
        ar[t] = rho * ar[t - 1] + math.sqrt(1 - rho**2) * rng.normal(size=10)
    U = 0.05 * y * (W - y)
    sx = 1.0 + 0.3 * ((2 * y / W - 1) ** 2)
    vx = U + sx * rng.normal(size=(F, n)) + A * np.take_along_axis(ar, bins, axis=1)
    vy = 0.8 * rng.normal(size=(F, n))
    return np.stack([x, y], -1), np.stack([vx, vy], -1)


def expected_bins(W=20.0, A=0.5):
    """Exact bin averages of the random_realisation model (density-weighted within each bin)."""
    trapz = getattr(np, "trapezoid", None) or np.trapz  # numpy 2 renamed it
    out = {"Ux": [], "Txx": [], "count": []}
    yy = np.linspace(0.5, W - 0.5, 400001)
    norm = trapz(1 + 0.5 * np.cos(2 * np.pi * yy / W), yy)
    for b in range(10):
        yy = np.linspace(max(2.0 * b, 0.5), min(2.0 * b + 2, W - 0.5), 200001)
        d = 1 + 0.5 * np.cos(2 * np.pi * yy / W)
        mass = trapz(d, yy)
        U = 0.05 * yy * (W - yy)
        Ub = trapz(d * U, yy) / mass
        sx2 = (1.0 + 0.3 * ((2 * yy / W - 1) ** 2)) ** 2
        out["Ux"].append(Ub)
        out["Txx"].append(trapz(d * (sx2 + (U - Ub) ** 2), yy) / mass + A**2)
        out["count"].append(200 * mass / norm)
    return {k: np.array(v) for k, v in out.items()}


@pytest.fixture(scope="module")
def realisations(tmp_path_factory):
    """16 independent random runs (bulk-written), each binned with the automatic block length."""
    rng = np.random.default_rng(2024)
    cfg = channel(W=20.0, L=20.0)
    results = []
    for k in range(16):
        pos, vel = random_realisation(rng)
        run_dir = write_run(tmp_path_factory.mktemp(f"real{k}"), cfg, np.arange(2000) * 1.0, pos, vel, bulk=True)
        results.append(profiles.compute(run_dir, profiles.BinOptions(bins=(10,), t_from=0.0)))
    return results


def test_random_profiles_are_recovered_within_their_errors(realisations):
    """Realisation means of count, Ux, Txx against the exact model values, within 4 standard errors
    of that mean (the model's Txx includes A^2: fluct mean counts the bin mean's wandering)."""
    exp = expected_bins()
    for k in ("count", "Ux", "Txx"):
        vals = np.array([r.fields[k] for r in realisations])
        se = vals.std(axis=0, ddof=1) / math.sqrt(len(vals))
        z = (vals.mean(axis=0) - exp[k]) / se
        assert np.all(np.abs(z) < 4.0), (k, z)


def test_error_bars_match_the_scatter_of_independent_runs(realisations):
    """Reported standard errors of count, Ux and T against the spread of 16 independent realisations,
    pooled over the 10 bins: within a factor 1.3 (the spread itself is known to ~6%, 150 degrees of freedom). The
    time correlation (AR(1), rho = 0.8: 2 tau_int = 9 frames) makes error bars that ignore it too
    small by a factor ~2.5 for Ux, so this fails if the blocks are too short."""
    for k in ("count", "Ux", "T"):
        vals = np.array([r.fields[k] for r in realisations])
        errs = np.array([r.errors[k] for r in realisations])
        ratio = math.sqrt(np.mean(vals.var(axis=0, ddof=1)) / np.mean(errs**2))
        assert 1 / 1.3 < ratio < 1.3, (k, ratio, realisations[0].block)
    # one whole-run number, Q: its spread over 16 runs is known to ~18% only, hence a factor 1.6
    q = np.array([r.whole["Q"] for r in realisations])
    q_err = np.array([r.whole_err["Q"] for r in realisations])
    assert 1 / 1.6 < q.std(ddof=1) / math.sqrt(np.mean(q_err**2)) < 1.6
    assert realisations[0].block["frames"] >= 16  # blocks much longer than 2 tau_int


def test_q_error_bars_follow_the_slow_mean_flow(tmp_path):
    """A slow common mode of U_x (AR(1), rho = 0.95: 2 tau_int ~ 40 frames) under fast per-bin noise.
    Each bin's own error is dominated by the fast part, so blocks chosen from the bins alone stay short
    (32 frames) and Q's error bar comes out at 0.59 of its spread; the block choice must follow the mean
    flow. 16 realisations: the spread is known to ~18 %, hence a factor 1.6."""
    rng = np.random.default_rng(99)
    cfg = channel(W=20.0, L=20.0)
    F, q, q_err = 3000, [], []
    for k in range(16):
        pos, vel = random_realisation(rng, F=F, rho=0.0, A=0.0)
        g = np.zeros(F)
        for t in range(1, F):
            g[t] = 0.95 * g[t - 1] + math.sqrt(1 - 0.95**2) * rng.normal()
        vel[..., 0] += 0.05 * g[:, None]
        run_dir = write_run(tmp_path / f"slow{k}", cfg, np.arange(F) * 1.0, pos, vel, bulk=True)
        r = profiles.compute(run_dir, profiles.BinOptions(bins=(10,), t_from=0.0))
        q.append(r.whole["Q"])
        q_err.append(r.whole_err["Q"])
    ratio = np.std(q, ddof=1) / math.sqrt(np.mean(np.square(q_err)))
    assert 1 / 1.6 < ratio < 1.6, (ratio, r.block)


def test_a_window_short_against_the_mean_flow_is_flagged(tmp_path):
    """300 frames of a mean flow correlated over ~20 frames: 8 blocks of 20 tau_int do not fit, and the
    warning says that the mean flow is the reason (and how long its blocks must be)."""
    rng = np.random.default_rng(3)
    pos, vel = random_realisation(rng, F=300, rho=0.0, A=0.0)
    g = np.zeros(300)
    for t in range(1, 300):
        g[t] = 0.95 * g[t - 1] + math.sqrt(1 - 0.95**2) * rng.normal()
    vel[..., 0] += 0.5 * g[:, None]
    run_dir = write_run(tmp_path / "short", channel(W=20.0, L=20.0), np.arange(300) * 1.0, pos, vel, bulk=True)
    r = profiles.compute(run_dir, profiles.BinOptions(bins=(10,), t_from=0.0))
    assert any("too short" in w and "mean flow" in w for w in r.warnings), r.warnings


def test_integrated_time_of_known_series():
    """White noise: 1/2. AR(1) with rho: (1 + rho) / (2 (1 - rho)), 9.5 at rho = 0.9; within 20 %
    (the estimate's own noise at 2e4 samples is ~10 %)."""
    rng = np.random.default_rng(5)
    assert stats.integrated_time(rng.normal(size=20000)) < 0.6
    x = np.zeros(20000)
    for t in range(1, len(x)):
        x[t] = 0.9 * x[t - 1] + rng.normal()
    assert stats.integrated_time(x) == pytest.approx(9.5, rel=0.2)


def test_weighted_fits_and_the_jackknife_of_stats():
    """stats.polyfit: a weight set per row gives numpy.polyfit's coefficients and unscaled covariance
    (to 1e-10), a row holding a nan gives nan and leaves the others alone, and sigma = inf drops a
    point; slope_at is the derivative of the fit. The jackknife of a mean of independent blocks is the
    standard error of the mean (SE^2 = var / M, exactly for the mean)."""
    rng = np.random.default_rng(21)
    x = np.linspace(0.0, 2.0, 7)
    y = rng.normal(size=(4, 7)) + 3.0 * x - x**2
    sigma = rng.uniform(0.5, 2.0, size=(4, 7))
    coef, cov = stats.polyfit(x, y, 2, sigma=sigma, cov=True)
    for r in range(4):
        c, v = np.polyfit(x, y[r], 2, w=1.0 / sigma[r], cov="unscaled")
        np.testing.assert_allclose(coef[r], c, rtol=1e-10)
        np.testing.assert_allclose(cov[r], v, rtol=1e-10)
    holed = y.copy()
    holed[1, 3] = np.nan
    shared = stats.polyfit(x, holed, 1)
    assert np.isnan(shared[1]).all() and np.allclose(shared[0], np.polyfit(x, y[0], 1), rtol=1e-12)
    dropped = sigma.copy()
    dropped[:, 0] = np.inf
    np.testing.assert_allclose(stats.polyfit(x, y, 2, sigma=dropped)[2],
                               np.polyfit(x[1:], y[2, 1:], 2, w=1.0 / sigma[2, 1:]), rtol=1e-10)
    line = 2.0 - 0.5 * x + 0.25 * x**2
    assert stats.slope_at(x, line[None], 2, 1.0)[0] == pytest.approx(-0.5 + 0.5 * 1.0, rel=1e-12)
    blocks = rng.normal(size=(40, 3))
    sums = stats.delete_one(blocks)
    means = np.concatenate([sums[:1] / 40, sums[1:] / 39])
    np.testing.assert_allclose(stats.jackknife_se(means), blocks.std(axis=0, ddof=1) / math.sqrt(40), rtol=1e-12)
    assert stats.blocking_levels(100, 1, 8) == [1, 2, 4, 8] and stats.blocking_plateau([1, 2, 4], [1.0, 1.0, 1.0], 10) == 4


# --- transient ---------------------------------------------------------------------------------
def test_transient_detection():
    rng = np.random.default_rng(7)
    t = np.arange(200.0)
    E = 10 + 90 * np.exp(-t / 5) + rng.normal(size=200)
    i0, rule = profiles.detect_transient(t, E)
    # 90 exp(-t/5) falls below the 3-sigma band (3) at t = 5 ln 30 = 17
    assert 14 <= t[i0] <= 22 and "steady band" in rule
    i0, _ = profiles.detect_transient(t, 10 + rng.normal(size=200))
    assert i0 == 0  # a stationary series keeps every frame
    E_over = np.concatenate([np.linspace(0, 120, 20), np.linspace(120, 100, 10), 100 + rng.normal(size=170)])
    i0, _ = profiles.detect_transient(t, E_over)
    assert 27 <= t[i0] <= 29  # the overshoot (E >= 106 until t = 26) is part of the transient


# --- errors ------------------------------------------------------------------------------------
def test_no_frames_and_bad_windows_are_clear_errors(tmp_path):
    cfg = channel()
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "config.toml").write_text(cfg.to_toml())
    h5md.create(empty / "run.h5", n=4, dim=2, edges=cfg.box, walls=cfg.walls,
                observables={"kinetic_energy": ((), np.float64)}, parameters={"geometry": "channel"})
    with pytest.raises(RunDirError, match="no frames"):
        profiles.compute(empty)
    result = CliRunner().invoke(main, ["bin", str(empty)])
    assert result.exit_code == 2 and "no frames" in result.output

    yc, pos, vel = exact_frames(PROFILES["parabola"][0])
    run_dir = write_run(tmp_path / "r", cfg, np.arange(4.0), pos, vel)
    for opts, needle in [(dict(t_from=3.0, t_to=1.0), "the window is empty"),
                         (dict(t_from=10.0), "after the last frame (frames cover t = 0 .. 3)"),
                         (dict(t_to=-1.0), "before the first frame"),
                         (dict(t_from=1.2, t_to=1.8), "holds 0 frame(s); need >= 2"),
                         (dict(smooth=9), "--smooth 9: more than the 8 bins"), (dict(bins=(2, 2)), "give N or NY")]:
        with pytest.raises(ConfigError) as info:
            profiles.compute(run_dir, profiles.BinOptions(**opts))
        assert needle in str(info.value)
    with pytest.raises(RunDirError, match="no run.h5"):
        profiles.compute(tmp_path)


def test_bins_finer_than_the_data_are_refused(tmp_path):
    """--bins narrower than d/4, or with fewer than one particle per bin and frame on average, is a
    ConfigError (exit 2) naming --bins, the value and the limit, not a table of nan. W = 12, N = 24:
    48 bins are 0.25 d wide (allowed), 49 are narrower; 24 bins hold 1 particle each on average
    (allowed), 25 hold 0.96."""
    yc, pos, vel = exact_frames(PROFILES["parabola"][0])
    run_dir = write_run(tmp_path / "r", channel(), np.arange(4.0), pos, vel)
    assert profiles.compute(run_dir, profiles.BinOptions(bins=(24,))).grid.counts == (24,)
    for bins, needles in [(100000, ["--bins 100000", "0.00012 d wide along y", "d/4 = 0.25 d", "at most 48 bins"]),
                          (49, ["--bins 49", "d/4 = 0.25 d"]),
                          (25, ["--bins 25", "24 particles in 25 bins is 0.96 per bin per frame", "at least 1",
                                "at most 24 bins"])]:
        with pytest.raises(ConfigError) as info:
            profiles.compute(run_dir, profiles.BinOptions(bins=(bins,)))
        assert all(n in str(info.value) for n in needles), str(info.value)
    result = CliRunner().invoke(main, ["bin", str(run_dir), "--bins", "100000"])
    assert result.exit_code == 2 and "--bins 100000" in result.output and "d/4" in result.output, result.output
    assert not (run_dir / "fields.csv").exists()


# --- a real run --------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def real_run(tmp_path_factory):
    """A short 2D channel run: nu = 0.1, W = 20, L = 40, e_n = 0.9, 200 frames (~2 s)."""
    from granpois.simulation import Run

    run_dir = tmp_path_factory.mktemp("real") / "run"
    cfg = from_dict({"geometry": "channel", "nu": 0.1, "W_d": 20.0, "L_W": 2.0, "e_n": 0.9, "t_end": 100.0,
                     "frame_dt": 0.5})
    Run.create(cfg, run_dir).advance(quiet=True)
    return run_dir


def test_real_channel_profiles_are_symmetric_about_the_centreline(real_run):
    """Mirror pairs f(y), f(W - y) agree within errors: mean z^2 over 6 pairs x 6 fields below 3
    (1 expected; fields and neighbouring bins are correlated and the ~10-block error bars are rough,
    so the bound is loose), every |z| < 5. A bin assignment off by one bin would give |z| > 5 in n
    (wall bins hold ~30% fewer centres). U_y is antisymmetric."""
    r = profiles.compute(real_run)
    h = len(r.fields["n"]) // 2
    z2 = []
    for k in ("n", "Ux", "T", "Txx", "Tyy", "Uy"):
        f, e = r.fields[k], r.errors[k]
        sign = -1.0 if k == "Uy" else 1.0
        z = (f - sign * f[::-1]) / np.sqrt(e**2 + e[::-1] ** 2)
        assert np.all(np.abs(z[:h]) < 5.0), (k, z)
        z2 += list(z[:h] ** 2)
    assert np.mean(z2) < 3.0
    np.testing.assert_allclose(r.coords["y"] + r.coords["y"][::-1], 20.0)
    # physics sanity: the flow is fastest in the middle and wall bins hold fewer centres
    assert r.fields["Ux"][h] > r.fields["Ux"][0] + 3 * r.errors["Ux"][0]
    assert r.fields["count"][0] < 0.85 * r.fields["count"][h]
    assert r.window["chosen"] == "auto" and r.window["t_from"] > 0.0


def test_cli_end_to_end(real_run):
    result = CliRunner().invoke(main, ["bin", str(real_run)])
    assert result.exit_code == 0, result.output
    assert "window: t = " in result.output and "wrote fields.csv, energy.csv, summary.toml" in result.output
    lines = (real_run / "fields.csv").read_text().splitlines()
    comments = [line for line in lines if line.startswith("#")]
    header, rows = lines[len(comments)], lines[len(comments) + 1:]
    assert header.split(",") == ["y", "count", "count_err", "n", "n_err", "nu", "nu_err", "Ux", "Ux_err", "Uy",
                                 "Uy_err", "T", "T_err", "Txx", "Txx_err", "Tyy", "Tyy_err", "Txy", "Txy_err",
                                 "empty_frac"]
    assert "Ux [sqrt(g d)]" in comments[1] and "n [d^-2]" in comments[1]
    table = np.array([[float(x) for x in row.split(",")] for row in rows])
    assert table.shape == (13, 20) and np.all(np.isfinite(table))
    assert table[:, 1].sum() == pytest.approx(102.0)  # counts per frame add up to N
    summary = tomllib.loads((real_run / "summary.toml").read_text())
    assert summary["granpois_bin"]["command"] == f"granpois bin {real_run}"
    assert summary["granpois_bin"]["granpois_version"]
    assert summary["blocks"]["frames"] >= 1 and summary["window"]["chosen"] == "auto"
    assert 0 < summary["mean_free_path"]["Kn_enskog_mean"] < 1 and "Q" in summary["flow"]
    assert {"U_w", "T_w", "dUx_dn", "dT_dn", "U_w_err"} <= set(summary["walls"]["y_low"])
    energy = np.loadtxt(real_run / "energy.csv", delimiter=",", comments="#", skiprows=3)
    assert energy.shape == (201, 3)
    t_in = energy[energy[:, 2] == 1, 0]
    assert t_in[0] == summary["window"]["t_from"] and len(t_in) == summary["window"]["frames"]

    # another bin with other options replaces all three files and says so
    again = CliRunner().invoke(main, ["bin", str(real_run), "--bins", "8", "--from", "20", "--fluct", "instant"])
    assert again.exit_code == 0, again.output
    assert "replaced fields.csv, energy.csv, summary.toml" in again.output
    summary = tomllib.loads((real_run / "summary.toml").read_text())
    assert summary["options"]["fluct"] == "instant" and summary["options"]["bins"] == [8]
    assert summary["window"]["t_from"] == 20.0
    assert len((real_run / "fields.csv").read_text().splitlines()) == 2 + 1 + 8

    for args, needle in [(["--bins", "0"], "at least 1"), (["--bins", "a"], "expected N or NY,NZ"),
                         (["--smooth", "0"], "--smooth 0"), (["--from", "500"], "after the last frame")]:
        bad = CliRunner().invoke(main, ["bin", str(real_run)] + args)
        assert bad.exit_code == 2 and needle in bad.output, (args, bad.output)


def test_kinetic_theory_anchors():
    """validation-anchors.md §1.5: g(d) (Henderson 2D, Carnahan-Starling 3D) and lambda_E."""
    for dim, nu, g, lam in [(2, 0.01, 1.015840, 27.335), (2, 0.15, 1.293253, 1.4314), (2, 0.30, 1.772959, 0.5221),
                            (3, 0.01, 1.025457, 11.4925), (3, 0.15, 1.506208, 0.5216), (3, 0.30, 2.478134, 0.1585)]:
        assert kinetic.contact_value(nu, dim) == pytest.approx(g, rel=1e-6)
        assert kinetic.mean_free_path_enskog(nu, dim) == pytest.approx(lam, rel=2e-4)
        # lambda_E = <|c|> / omega (validation-anchors §1.4)
        lam_omega = kinetic.mean_speed(1.0, dim) / kinetic.collision_frequency(nu, 1.0, dim)
        assert lam_omega == pytest.approx(kinetic.mean_free_path_enskog(nu, dim), rel=1e-12)
