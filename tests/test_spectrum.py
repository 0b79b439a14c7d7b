"""`granpois spectrum`: eq. 5.1 against hand-computed and explicit-DFT values, synthetic density patterns
placed as particles and recovered with the right modes and labels, 3D slices in all three planes,
error paths as one-line messages, and the command end to end on short real runs."""

import csv
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import click
import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from granpois import __version__
from granpois.analysis import spectrum as sp
from granpois.cli.analyses import spectrum
from granpois.config import from_dict
from granpois.errors import ConfigError, RunDirError
from granpois.io import h5md

CLI = click.Group(commands=[spectrum])


# --- helpers ------------------------------------------------------------------------------------

def make_run(run_dir, config, frames, times=None):
    """A run directory holding `frames` (each (N, dim) positions) as run.h5 frames at `times`."""
    run_dir.mkdir(parents=True)
    (run_dir / "config.toml").write_text(config.to_toml())
    n = frames[0].shape[0] if frames else 10
    h5md.create(run_dir / "run.h5", n=n, dim=config.dim, edges=config.box, walls=config.walls, observables={},
                parameters={"config_toml": config.to_toml(), "geometry": config.geometry, "dim": config.dim,
                            "n_particles": n, "granpois_version": __version__})
    times = range(len(frames)) if times is None else times
    for i, (t, r) in enumerate(zip(times, frames)):
        h5md.append_frame(run_dir / "run.h5", i, float(t), {"position": r, "velocity": np.zeros_like(r),
                                                            "image": np.zeros(r.shape, np.int32)}, {})
    return run_dir


def sample(field, n, config, rng):
    """n particle centres drawn from a density `field(s)` (values in [0, 1]) of the span coordinates s in [0, 1)^dim.

    The span is where centres can be: [d/2, W - d/2] across walls, [0, L) along periodic axes.
    """
    lo = np.array([0.5 if w else 0.0 for w in config.walls])
    hi = np.array(config.box) - lo
    out = np.empty((0, config.dim))
    while len(out) < n:
        s = rng.random((4 * n, config.dim))
        keep = rng.random(4 * n) < field(s)
        out = np.vstack([out, lo + s[keep] * (hi - lo)])
    return out[:n]


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def gauss(u, centre, sigma):
    return np.exp(-((u - centre) ** 2) / (2 * sigma**2))


CHANNEL = from_dict({"geometry": "channel", "W_d": 20.0, "L_W": 2.0})  # L = 40, W = 20
PATTERNS = {  # label -> density over the span coordinates (s_x, s_y); x along the stream, y across
    "homogeneous": lambda s: np.ones(len(s)),
    "plug": lambda s: gauss(s[:, 1], 0.5, 0.1),
    "double wave": lambda s: gauss(s[:, 1], 0.25, 1 / 16) + gauss(s[:, 1], 0.75, 1 / 16),
    "asymmetric wave": lambda s: gauss(s[:, 1], 0.5 + 0.25 * np.sin(2 * np.pi * s[:, 0]), 1 / 12),
    "slug": lambda s: gauss(s[:, 0], 0.5, 0.1) * gauss(s[:, 1], 0.5, 0.1),
    "symmetric wave": lambda s: 0.5 * (1 - np.cos(2 * np.pi * s[:, 1]) * (0.5 + 0.5 * np.cos(2 * np.pi * s[:, 0]))),
}
LEAD = {"plug": (0, 1), "double wave": (0, 2), "asymmetric wave": (1, 1), "symmetric wave": (0, 1)}


@pytest.fixture(scope="module")
def pattern_run(tmp_path_factory):
    """A 2D channel run whose frames are the PATTERNS in turn (4000 particles each), frame i at t = 0.5 i."""
    rng = np.random.default_rng(5)
    frames = [sample(field, 4000, CHANNEL, rng) for field in PATTERNS.values()]
    run_dir = make_run(tmp_path_factory.mktemp("patterns") / "run", CHANNEL, frames, 0.5 * np.arange(len(frames)))
    sp.run_spectrum(run_dir, sp.Options(at=(1.0,)), command="test")
    return run_dir, frames


# --- eq. 5.1: normalisation, wave numbers, folding, shot noise -----------------------------------

def test_power_spectrum_equals_explicit_fourier_sum_in_the_thesis_convention():
    rng = np.random.default_rng(0)
    for n1, n2 in ((4, 4), (3, 5)):
        rho = rng.random((n1, n2))
        P = sp.power_spectrum(rho)
        j1, j2 = np.meshgrid(np.arange(n1), np.arange(n2), indexing="ij")
        for i1, k1 in enumerate(sp.wave_numbers(n1)):
            for i2, k2 in enumerate(sp.wave_numbers(n2)):
                # coefficient of exp[+i 2 pi (k1 x1 / L1 + k2 x2 / L2)], x = j L / N: the sign does not change P
                a = np.sum(rho * np.exp(2j * np.pi * (k1 * j1 / n1 + k2 * j2 / n2)))
                expected = 0.0 if k1 == k2 == 0 else 2 * abs(a) ** 2 / (n1 * n2) ** 2
                assert P[i1, i2] == pytest.approx(expected, rel=1e-12, abs=1e-15), (n1, n2, k1, k2)
        # Parseval: the folded powers sum to twice the variance of the field over the cells
        assert sp.fold(P).sum() == pytest.approx(2 * rho.var(), rel=1e-12)
    np.testing.assert_array_equal(sp.wave_numbers(4), [0, 1, -2, -1])
    np.testing.assert_array_equal(sp.wave_numbers(5), [0, 1, 2, -2, -1])


@pytest.mark.parametrize("wall_span, cell_area", [("centres", 20.0 * 9.5), ("walls", 20.0 * 10.0)])
def test_hand_computed_2x2_spectrum_from_particles(wall_span, cell_area):
    # Counts [[2, 0], [1, 1]] (rows x, columns y) on a 2 x 2 grid of the L = 40, W = 20 channel:
    # X(0,1) = sum c (-1)^j2 = 2, X(1,0) = 0, X(1,1) = 2 (in units of 1 / cell area), so with
    # P = 2 |X|^2 / 4^2: P(0,1) = P(1,1) = 0.5 / a^2, P(1,0) = 0; nothing in (0,0).
    layout = sp.make_layout(CHANNEL.box, CHANNEL.walls, "channel", grid=("2,2",), wall_span=wall_span)
    r = np.array([[5.0, 3.0], [15.0, 8.0], [30.0, 4.0], [25.0, 15.0]])
    res = sp.analyse_positions(layout, r[None])["xy"]
    np.testing.assert_array_equal(res.counts[0, 0], [[2, 0], [1, 1]])
    a = cell_area
    np.testing.assert_allclose(res.power[0, 0], np.array([[0.0, 0.5], [0.0, 0.5]]) / a**2, rtol=1e-12)
    np.testing.assert_allclose(res.density[0, 0].sum() * a, 4.0)
    # expected power of 4 randomly placed particles per FFT cell: 2 N / (a N1 N2)^2
    assert res.noise[0, 0] == pytest.approx(2 * 4 / (a * 4) ** 2)


def test_fold_sums_sign_equivalent_modes():
    np.testing.assert_array_equal(sp.multiplicity((4, 3)), [[1, 2], [2, 4], [1, 2]])
    rng = np.random.default_rng(1)
    P = sp.power_spectrum(rng.random((6, 5)))
    F = sp.fold(P)
    k1, k2 = sp.wave_numbers(6), sp.wave_numbers(5)
    assert F[1, 2] == pytest.approx(P[k1 == 1][:, np.abs(k2) == 2].sum() + P[k1 == -1][:, np.abs(k2) == 2].sum())
    assert F[3, 0] == pytest.approx(P[3, 0])  # the Nyquist row is its own mirror
    assert F.sum() == pytest.approx(P.sum())


def test_randomly_placed_particles_have_unit_significance_on_average():
    rng = np.random.default_rng(2)
    layout = sp.make_layout(CHANNEL.box, CHANNEL.walls, "channel")
    r = sample(PATTERNS["homogeneous"], 3000, CHANNEL, rng)
    res = sp.analyse_positions(layout, np.stack([r, sample(PATTERNS["homogeneous"], 3000, CHANNEL, rng)]))["xy"]
    snr = res.snr.reshape(2, -1)[:, 1:]  # without (0, 0)
    assert 0.85 < snr.mean() < 1.15
    assert snr.max() < sp.DEFAULT_MIN_SNR


def test_wall_to_wall_grid_sees_the_excluded_wall_layer_as_a_mode():
    # Why walled axes are gridded over [d/2, W - d/2] by default: centres cannot reach the outer d/2, and
    # a wall-to-wall grid reads that empty layer as a (0, k_y) modes of significance ~ 1 + N (d/W)^2 (56 here).
    config = from_dict({"geometry": "channel", "W_d": 30.0, "L_W": 2.0})
    r = sample(PATTERNS["homogeneous"], 50000, config, np.random.default_rng(7))
    got = {}
    for span in sp.WALL_SPANS:
        layout = sp.make_layout(config.box, config.walls, "channel", wall_span=span)
        res = sp.analyse_positions(layout, r[None])
        label, _, _, dominant, _ = sp.read_labels(layout, res, 0.2, 10.0)[0]
        got[span] = (res["xy"].snr[0, 0, 0, 1], label, dominant)
    assert got["centres"][0] < 5 and got["centres"][1] == "homogeneous"
    # the thin empty layer has power in every (0, k_y) alike: a spurious plug or double wave
    assert got["walls"][0] > 20 and got["walls"][1] != "homogeneous" and (0, 1) in got["walls"][2]
    assert all(k1 == 0 for k1, _ in got["walls"][2])


# --- synthetic patterns recovered -----------------------------------------------------------------

def test_patterns_are_recovered_with_their_modes_and_labels(pattern_run):
    run_dir, _ = pattern_run
    labels = read_csv(run_dir / "spectrum_labels.csv")
    assert [row["label"] for row in labels] == list(PATTERNS)
    modes = read_csv(run_dir / "spectrum_modes.csv")
    by_time = {row["time"]: row for row in labels}
    for t, name in zip(("0", "0.5", "1", "1.5", "2", "2.5"), PATTERNS):
        row = by_time[t]
        dominant = row["dominant_modes"].split()
        if name == "homogeneous":
            assert dominant == [] and row["deciding_modes"] == ""
            assert not any(m["primary"] == "1" for m in modes if m["time"] == t)
            continue
        first = next(m for m in modes if m["time"] == t and m["rank"] == "1")
        if name in LEAD:
            assert (int(first["k1"]), int(first["k2"])) == LEAD[name], name
            assert dominant[0] == "({},{})".format(*LEAD[name])
        if name == "plug":
            assert all(m.startswith("(0,") for m in dominant)  # nothing varies along the stream
        if name == "double wave":
            assert "(0,1)" not in dominant  # the two layers cancel the single-band mode
        if name == "asymmetric wave":
            assert "(0,1)" in dominant and "(1,0)" not in dominant
        if name == "symmetric wave":
            assert "(1,1)" in dominant and "(1,0)" not in dominant
        if name == "slug":
            assert {"(1,0)", "(0,1)", "(1,1)"} <= set(dominant)
            assert row["deciding_modes"] == "(1,0) (0,1) (1,1)"
    # key-mode time series: the double wave's power sits in (0,2), the plug's in (0,1)
    key = {row["time"]: row for row in read_csv(run_dir / "spectrum_keymodes.csv")}
    assert float(key["1"]["P_0_2"]) > 20 * float(key["1"]["P_0_1"])
    assert float(key["0.5"]["P_0_1"]) > 3 * float(key["0.5"]["P_0_2"])
    assert int(key["0"]["n_particles"]) == 4000


def test_spectrum_h5_holds_the_fields_of_the_at_frame(pattern_run):
    run_dir, frames = pattern_run
    with h5py.File(run_dir / "spectrum.h5", "r") as f:
        g = f["frames/0"]
        assert g.attrs["time"] == 1.0 and g.attrs["label"] == "double wave"
        density, power = g["xy/density"][()], g["xy/power"][()]
        s = f["slices/xy"]
        k1, k2 = s["k1"][()], s["k2"][()]
        assert density.sum() * s.attrs["cell_volume"] == pytest.approx(len(frames[2]))
        # the stored spectrum is eq. 5.1 of the stored density, rows and columns ordered by wave number
        np.testing.assert_allclose(power, np.fft.fftshift(sp.power_spectrum(density)), rtol=1e-12)
        i, j = np.unravel_index(np.argmax(power), power.shape)
        assert (abs(k1[i]), abs(k2[j])) == (0, 2)
        assert np.all(np.diff(k1) == 1) and np.all(np.diff(k2) == 1)


def test_chunked_streaming_gives_the_same_outputs(pattern_run, tmp_path):
    _, frames = pattern_run
    run_dir = make_run(tmp_path / "run", CHANNEL, frames, 0.5 * np.arange(len(frames)))
    sp.run_spectrum(run_dir, sp.Options(chunk_frames=1), command="test")
    one = {n: (run_dir / f"spectrum_{n}.csv").read_text() for n in ("modes", "keymodes", "labels")}
    sp.run_spectrum(run_dir, sp.Options(chunk_frames=4), command="test")
    for name, text in one.items():
        assert (run_dir / f"spectrum_{name}.csv").read_text() == text, name


def test_square_wave_in_a_duct_cross_section():
    # Dense layers on all four walls: (k_y, k_z) = (2, 0) and (0, 2) in the YZ slice. The same field
    # between plates has no cross-section rule and reads as a double wave from its XY slice.
    rng = np.random.default_rng(3)
    field = lambda s: (1 + 0.45 * np.cos(4 * np.pi * s[:, 1]) + 0.45 * np.cos(4 * np.pi * s[:, 2])) / 1.9
    for geometry, label in (("duct", "square wave"), ("plates", "double wave")):
        config = from_dict({"geometry": geometry, "W_d": 14.0, "L_W": 2.0, "D_W": 1.0})
        layout = sp.make_layout(config.box, config.walls, geometry)
        r = sample(field, 24000, config, rng)
        got = sp.read_labels(layout, sp.analyse_positions(layout, r[None]), 0.2, 10.0)[0]
        assert got[0] == label, (geometry, got)
        if geometry == "duct":
            assert got[1] == layout.cross and got[2] == ((2, 0), (0, 2))


# --- the label rule table -------------------------------------------------------------------------

@pytest.mark.parametrize("modes, cross, label", [
    ((), (), "homogeneous"),
    (((0, 2), (0, 1)), ((2, 0), (0, 2)), "square wave"),
    (((0, 2), (0, 1)), ((2, 0),), "double wave"),
    (((1, 1), (1, 0), (0, 1)), (), "slug"),
    (((1, 1), (0, 1)), (), "asymmetric wave"),
    (((0, 1), (2, 1)), (), "symmetric wave"),
    (((0, 1), (0, 2)), (), "plug"),
    (((1, 0),), (), "unclassified"),
    (((0, 3), (0, 1)), (), "unclassified"),
])
def test_rule_table(modes, cross, label):
    reading = sp.Reading("xy@z5", modes, "yz@x5" if cross else None, cross)
    assert sp.classify(reading)[0] == label
    assert [r.label for r in sp.RULES][-1] == "unclassified" and len(set(sp.LABELS)) == len(sp.LABELS)


def test_docs_rule_table_is_the_code_table():
    text = (Path(__file__).parents[1] / "docs" / "spectrum.md").read_text()
    rows = re.findall(r"^\| (\d) \| ([a-z ]+) \|", text, re.M)
    assert [label for _, label in rows] == list(sp.LABELS)


# --- 3D slices ------------------------------------------------------------------------------------

def test_3d_field_sliced_in_all_three_planes():
    # n ~ 1 + 0.4 cos(2 pi x/L) + 0.3 cos(4 pi y'/W') + 0.25 cos(6 pi z/D): each plane sees the modes
    # of its own two axes, (k1, k2) = xy: (1,0), (0,2); xz: (1,0), (0,3); yz: (2,0), (0,3).
    config = from_dict({"geometry": "plates", "W_d": 14.0, "L_W": 2.0, "D_W": 1.0})
    field = lambda s: (1 + 0.4 * np.cos(2 * np.pi * s[:, 0]) + 0.3 * np.cos(4 * np.pi * s[:, 1])
                       + 0.25 * np.cos(6 * np.pi * s[:, 2])) / 1.95
    r = sample(field, 48000, config, np.random.default_rng(4))
    layout = sp.make_layout(config.box, config.walls, "plates")
    # default slabs: an odd count per eq. 2.22 (9 for each axis here), the centre and two equidistant
    assert [s.name for s in layout.slices] == ["xy@z3", "xy@z5", "xy@z7", "xz@y3", "xz@y5", "xz@y7",
                                               "yz@x6", "yz@x10", "yz@x14"]
    assert layout.reference == "xy@z5"
    for s in layout.slices:
        assert 1.0 <= s.width <= 2.0
    results = sp.analyse_positions(layout, r[None])
    expected = {"xy": [(1, 0), (0, 2)], "xz": [(1, 0), (0, 3)], "yz": [(2, 0), (0, 3)]}
    for plane, res in results.items():
        for i, s in enumerate(layout.slices_of(plane)):
            inside = (r[:, s.normal] >= s.lo) & (r[:, s.normal] < s.hi)
            assert res.n_particles[0, i] == inside.sum() > 0
            lm = sp.leading_modes(res.folded[:, i], res.snr[:, i], 5, 0.2, 10.0)
            got = [(int(a), int(b)) for a, b, p in zip(lm["k1"][0], lm["k2"][0], lm["primary"][0]) if p]
            assert got == expected[plane], s.name
    centre = layout.slices_of("xy")[1]
    assert (centre.lo + centre.hi) / 2 == pytest.approx(config.box[2] / 2)


def test_slices_spec_in_thesis_bins():
    config = from_dict({"geometry": "plates", "W_d": 14.0, "L_W": 2.0, "D_W": 1.0})
    layout = sp.make_layout(config.box, config.walls, "plates", slices=("30:7,15,22", "yz=20:10"),
                            grid=("xz=8,6",))
    xz = layout.slices_of("xz")
    assert [s.bin for s in xz] == [7, 15, 22] and all(s.n_bins == 30 for s in xz)
    assert xz[0].lo == pytest.approx(0.5 + 6 * 13.0 / 30)  # y is walled: slabs over [d/2, W - d/2]
    assert [s.name for s in layout.slices_of("yz")] == ["yz@x10"]
    assert layout.cells["xz"] == (8, 6) and layout.cells["xy"] == (19, 9)
    # N alone: the default positions, centre and two equidistant slabs (thesis: 7, 15, 22 of 30)
    layout = sp.make_layout(config.box, config.walls, "plates", slices=("xy=30",))
    assert [s.bin for s in layout.slices_of("xy")] == [8, 15, 22]
    assert [b + 1 for b in sp.default_bins(41)] == [11, 21, 31] and sp.default_bins(1) == (0,)
    # eq. 2.22: widths closest to 1.5 d within [d, 2d]; slab counts odd so that one slab is centred
    assert sp.eq222_count(60.0) == 40 and sp.eq222_count(59.0, odd=True) == 39 and sp.eq222_count(13.0) == 9
    assert sp.eq222_count(0.8) == 1 and sp.eq222_count(2.5, odd=True) in (1, 3)


@pytest.mark.parametrize("kwargs, message", [
    ({"slices": ("30:0,15",)}, "slab 0 is not in 1..30"),
    ({"slices": ("30:7,7",)}, "listed twice"),
    ({"slices": ("xy=seven",)}, "expected N or N:I,J"),
    ({"grid": ("0,4",)}, "at least 1 cell"),
    ({"grid": ("4x4",)}, "expected N1,N2"),
    ({"wall_span": "middle"}, "--wall-span"),
])
def test_bad_layout_specs_raise_config_errors(kwargs, message):
    config = from_dict({"geometry": "plates", "W_d": 14.0, "L_W": 2.0, "D_W": 1.0})
    with pytest.raises(ConfigError, match=message):
        sp.make_layout(config.box, config.walls, "plates", **kwargs)


# --- command line: errors and end to end ----------------------------------------------------------

def one_line_error(result, text):
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("granpois: error:") and text in lines[0], result.output


@pytest.fixture
def small_synthetic(tmp_path):
    rng = np.random.default_rng(6)
    return make_run(tmp_path / "run", CHANNEL, [sample(PATTERNS["plug"], 200, CHANNEL, rng) for _ in range(3)])


@pytest.mark.parametrize("args, text", [
    (["--from", "2", "--to", "1"], "ends before it starts"),
    (["--from", "10"], "no frames in [10, inf]"),
    (["--slices", "30:7,15,22"], "slices are for 3D runs"),
    (["--grid", "xz=4,4"], "only the xy plane"),
    (["--at", "50"], "--at 50: no analysed frame near it"),
    (["--peak-fraction", "1.5"], "--peak-fraction"),
])
def test_bad_options_give_one_line_errors(small_synthetic, args, text):
    result = CliRunner().invoke(CLI, ["spectrum", str(small_synthetic), *args])
    one_line_error(result, text)
    assert not (small_synthetic / "spectrum_labels.csv").exists()


def test_bad_run_dirs_give_one_line_errors(tmp_path):
    one_line_error(CliRunner().invoke(CLI, ["spectrum", str(tmp_path / "missing")]), "no such directory")
    empty = make_run(tmp_path / "empty", CHANNEL, [])
    one_line_error(CliRunner().invoke(CLI, ["spectrum", str(empty)]), "holds no frames yet")
    with pytest.raises(RunDirError):
        sp.run_spectrum(empty)


def test_help_does_not_import_numpy():
    code = "import sys, granpois.cli.analyses; assert 'numpy' not in sys.modules and 'h5py' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def real_run(run_dir, **keys):
    from granpois.simulation import Run

    config = from_dict({"e_n": 0.9, "frame_dt": 1.0, "checkpoint_dt": 2.0, "t_end": 4.0, **keys})
    Run.create(config, run_dir).advance(quiet=True)
    return config


def test_cli_end_to_end_on_a_short_2d_run(tmp_path):
    run_dir = tmp_path / "run"
    config = real_run(run_dir, geometry="channel", nu=0.2, W_d=16.0, L_W=2.0)
    result = CliRunner().invoke(CLI, ["spectrum", str(run_dir), "--from", "1", "--at", "3", "--top", "3"])
    assert result.exit_code == 0, result.output
    assert "heuristic" in result.output
    labels = read_csv(run_dir / "spectrum_labels.csv")
    assert [float(row["time"]) for row in labels] == [1.0, 2.0, 3.0, 4.0]
    assert all(row["label"] in sp.LABELS for row in labels)
    modes = read_csv(run_dir / "spectrum_modes.csv")
    assert len(modes) == 4 * 3 and {row["rank"] for row in modes} == {"1", "2", "3"}
    for row in modes:  # ranks are ordered by power and relative to rank 1
        assert 0.0 < float(row["relative_power"]) <= 1.0
    summary = tomllib.loads((run_dir / "spectrum_summary.toml").read_text())
    assert summary["spectrum"]["command"] == f"granpois spectrum {run_dir} --from 1 --at 3 --top 3"
    assert summary["spectrum"]["granpois_version"] == __version__ and summary["spectrum"]["frames"] == 4
    assert summary["spectrum"]["config_hash"] == config.hash() and summary["spectrum"]["written"]  # provenance
    assert sorted(summary["spectrum"]["outputs"]) == sorted(["spectrum_modes.csv", "spectrum_keymodes.csv",
                                                             "spectrum_labels.csv", "spectrum.h5",
                                                             "spectrum_summary.toml"])
    assert not list(run_dir.glob(".*.tmp"))  # every file moved into place, no temporary left
    assert summary["grid"]["xy"]["cells"] == [21, 10]  # cells of 1.52 d and 1.5 d (eq. 2.22)
    assert [r["label"] for r in summary["rules"]] == list(sp.LABELS)
    assert sum(summary["label_counts"].values()) == 4
    with h5py.File(run_dir / "spectrum.h5", "r") as f:
        counts = f["frames/0/xy/counts"][()]
        assert f["frames/0"].attrs["time"] == 3.0 and counts.sum() == config.n_particles
        assert f["frames/0"].attrs["label"] == labels[2]["label"]
        with h5py.File(run_dir / "run.h5", "r") as run:
            r = run["particles/all/position/value"][3]
        layout = sp.make_layout(config.box, config.walls, "channel")
        np.testing.assert_array_equal(counts, sp.deposit(layout, "xy", r[None])[0, 0])


def test_cli_end_to_end_on_a_short_3d_duct_run(tmp_path):
    run_dir = tmp_path / "run"
    real_run(run_dir, geometry="duct", nu=0.1, W_d=8.0, L_W=2.0, D_W=1.0, t_end=2.0)
    result = CliRunner().invoke(CLI, ["spectrum", str(run_dir), "--slices", "yz=10:3,5"])
    assert result.exit_code == 0, result.output
    summary = tomllib.loads((run_dir / "spectrum_summary.toml").read_text())
    names = [s["name"] for s in summary["slices"]]
    assert names == ["xy@z2", "xy@z3", "xy@z4", "xz@y2", "xz@y3", "xz@y4", "yz@x3", "yz@x5"]
    assert summary["spectrum"]["label_slice"] == "xy@z3" and summary["spectrum"]["label_cross_slice"] == "yz@x5"
    key = read_csv(run_dir / "spectrum_keymodes.csv")
    assert len(key) == 3 * len(names) and {row["slice"] for row in key} == set(names)
    assert len(read_csv(run_dir / "spectrum_labels.csv")) == 3
