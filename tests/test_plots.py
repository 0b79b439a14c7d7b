"""Plots and export on short real runs: every figure is a non-empty PNG of its kind's pixel size, exported
XYZ and GSD frames read back (plain parser, gsd reader) to run.h5's positions, box and periodicity, and a
missing optional dependency gives the one-line message that says what to install."""

import importlib.util
import shlex
import shutil
import struct
import subprocess
import sys

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from granpois.cli import main
from granpois.config import from_dict
from granpois.optional import GSD_HINT, PLOT_HINT
from granpois.simulation import Run

needs_mpl = pytest.mark.skipif(importlib.util.find_spec("matplotlib") is None, reason="needs granpois[plot]")
needs_gsd = pytest.mark.skipif(importlib.util.find_spec("gsd") is None, reason="needs granpois[export]")


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def ok(*args):
    result = invoke(*args)
    assert result.exit_code == 0, result.output
    return result


def make_run(run_dir, **config):
    Run.create(from_dict(config), run_dir).advance(quiet=True)
    return run_dir


def png_size(path):
    """(width, height) from a PNG's IHDR chunk."""
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR", path
    return struct.unpack(">II", head[16:24])


def check_pngs(run_dir, kinds: dict, output: str):
    from granpois.plots import pixels

    for name, kind in kinds.items():
        path = run_dir / name
        assert f"wrote {path}" in output, (name, output)
        assert path.stat().st_size > 5000, name  # a drawn figure, not an empty canvas
        assert png_size(path) == pixels(kind), name


@pytest.fixture(scope="module")
def channel(tmp_path_factory):
    """2D channel, 102 disks, 81 frames; bin, vdf and spectrum (with the fields of t = 20) run on it."""
    d = make_run(tmp_path_factory.mktemp("plots") / "channel", geometry="channel", nu=0.1, W_d=20, L_W=2, e_n=0.9,
                 t_end=40, frame_dt=0.5)
    ok("bin", d, "-q")
    ok("vdf", d, "-q")
    ok("spectrum", d, "--at", 20)
    return d


@pytest.fixture(scope="module")
def duct(tmp_path_factory):
    """3D square duct, 196 spheres, 41 frames; bin, vdf of the centre bin and spectrum (fields of t = 10)."""
    d = make_run(tmp_path_factory.mktemp("plots") / "duct", geometry="duct", nu=0.1, W_d=8, L_W=2, e_n=0.9,
                 beta_w=0.5, t_end=20, frame_dt=0.5)
    ok("bin", d, "-q")
    ok("vdf", d, "-q", "--pick", "centre")
    ok("spectrum", d, "--at", 10)
    return d


# --- plots -------------------------------------------------------------------------------------

@needs_mpl
def test_plot_channel_draws_every_table(channel):
    result = ok("plot", channel)
    check_pngs(channel, {"fields.png": "fields", "energy.png": "energy", "vdf_wall.png": "vdf",
                         "vdf_intermediate.png": "vdf", "vdf_centre.png": "vdf", "vdf_moments.png": "moments",
                         "spectrum_labels.png": "labels", "spectrum_t20_xy.png": "spectrum2d",
                         "snapshot_t40.png": "snapshot2d"}, result.output)


@needs_mpl
def test_plot_duct_maps_projections_and_slices(duct):
    result = ok("plot", duct)
    check_pngs(duct, {"fields.png": "fields", "fields_profiles.png": "profiles", "energy.png": "energy",
                      "vdf_centre.png": "vdf", "vdf_moments.png": "moments_map", "spectrum_labels.png": "labels",
                      "spectrum_t10_xy.png": "spectrum3d", "spectrum_t10_xz.png": "spectrum3d",
                      "spectrum_t10_yz.png": "spectrum3d", "snapshot_t20.png": "snapshot3d",
                      "density_t20.png": "density3d"}, result.output)


@needs_mpl
def test_plot_snapshots_at_chosen_times(channel):
    result = ok("plot", channel, "--only", "snapshot,spectrum", "--at", 10, "--at", 30.1, "--color", "fluct")
    check_pngs(channel, {"snapshot_t10.png": "snapshot2d", "snapshot_t30.png": "snapshot2d",
                         "spectrum_t10_xy.png": "spectrum2d", "spectrum_t30_xy.png": "spectrum2d"}, result.output)
    assert "fields.png" not in result.output


@needs_mpl
def test_plot_flags_on_bin_and_spectrum(channel, tmp_path):
    d = tmp_path / "copy"
    shutil.copytree(channel, d)
    for png in d.glob("*.png"):
        png.unlink()
    result = ok("bin", d, "-q", "--plot")
    check_pngs(d, {"fields.png": "fields", "energy.png": "energy"}, result.output)
    result = ok("spectrum", d, "--at", 39, "--plot")
    check_pngs(d, {"spectrum_labels.png": "labels", "spectrum_t39_xy.png": "spectrum2d"}, result.output)
    assert "--plot" in (d / "spectrum_summary.toml").read_text()  # the command line as typed, a flag without a value
    ok("spectrum", d)  # no --at: spectrum.h5 (of --at 39) is now older than the summary and is not used
    result = ok("plot", d, "--only", "spectrum")
    check_pngs(d, {"spectrum_t40_xy.png": "spectrum2d"}, result.output)
    assert "spectrum_t39" not in result.output


@needs_mpl
def test_sweep_plot_quantity_against_swept_key(tmp_path):
    sweep = tmp_path / "sweep"
    for beta in (-0.5, 0.5):
        for w in (10, 14):
            d = make_run(sweep / f"beta_w={beta}_W_d={w}", geometry="channel", nu=0.1, W_d=w, L_W=1, e_n=0.9,
                         beta_w=beta, t_end=12, frame_dt=0.5)
            ok("bin", d, "-q")
    make_run(sweep / "not_binned", geometry="channel", nu=0.1, W_d=10, L_W=1, t_end=1, frame_dt=0.5)
    result = ok("plot", sweep, "--x", "Kn", "--y", "Q", "--by", "beta_w")
    check_pngs(sweep, {"sweep_Q_vs_Kn_by_beta_w.png": "sweep"}, result.output)
    assert "not_binned: left out" in result.output
    result = ok("plot", sweep, "--x", "W_d", "--y", "T_max/T_0")  # a config key against a summary alias
    check_pngs(sweep, {"sweep_T_max_T_0_vs_W_d.png": "sweep"}, result.output)
    bad = invoke("plot", sweep, "--x", "Kn", "--y", "nonsense")
    assert bad.exit_code == 2 and "'nonsense': not a config key or summary quantity" in bad.output
    assert "Kn_enskog_centre" in bad.output  # the keys it knows
    bare = invoke("plot", sweep)
    assert bare.exit_code == 2 and "give --x KEY --y KEY" in bare.output


@needs_mpl
def test_plot_errors_are_one_line(channel, tmp_path):
    for args, needle in [((tmp_path / "missing",), "no such directory"),
                         ((tmp_path,), "not a run directory (no run.h5) and no run directories below it"),
                         ((channel, "--x", "Kn", "--y", "Q"), "for a sweep directory"),
                         ((channel, "--only", "fields,bogus"), "'bogus' is not one of"),
                         ((channel, "--at", 1000), "--at 1000: outside the run's frames")]:
        result = invoke("plot", *args)
        assert result.exit_code == 2 and needle in result.output, (args, result.output)


# --- export ------------------------------------------------------------------------------------

def read_xyz(path):
    """A plain extended-XYZ parser: [(header dict, rows as lists of strings)] per frame."""
    frames, lines = [], path.read_text().splitlines()
    i = 0
    while i < len(lines):
        n = int(lines[i])
        header = dict(kv.split("=", 1) for kv in shlex.split(lines[i + 1]))
        frames.append((header, [line.split() for line in lines[i + 2:i + 2 + n]]))
        i += 2 + n
    return frames


def run_frames(run_dir):
    with h5py.File(run_dir / "run.h5", "r") as f:
        p = f["particles/all"]
        return (p["position/time"][()], p["position/value"][()], p["velocity/value"][()], p["image/value"][()],
                p["box/edges"][()], [b.decode() if isinstance(b, bytes) else b for b in p["box"].attrs["boundary"]])


@pytest.mark.parametrize("which", ["channel", "duct"])
def test_export_xyz_reads_back(which, request, tmp_path):
    run_dir = request.getfixturevalue(which)
    out = tmp_path / "frames.xyz"
    result = ok("export", run_dir, "--format", "xyz", "--every", 3, "--from", 5, "--to", 15, "--out", out)
    times, pos, vel, img, edges, boundary = run_frames(run_dir)
    want = np.flatnonzero((times >= 5) & (times <= 15))[::3]
    frames = read_xyz(out)
    assert f"({len(want)} frames)" in result.output and len(frames) == len(want)
    dim = len(edges)
    for (header, rows), i in zip(frames, want):
        assert float(header["Time"]) == pytest.approx(times[i])
        lattice = np.array(header["Lattice"].split(), dtype=float).reshape(3, 3)
        assert np.allclose(lattice, np.diag(list(edges) + [1.0] * (3 - dim)))
        assert header["pbc"].split() == ["T" if b == "periodic" else "F" for b in boundary] + ["F"] * (3 - dim)
        assert header["Properties"] == "species:S:1:pos:R:3:velo:R:3:radius:R:1:id:I:1:map_shift:I:3"
        table = np.array([r[1:] for r in rows], dtype=float)
        assert np.allclose(table[:, 0:dim], pos[i], rtol=0, atol=1e-8 * edges.max())
        assert np.allclose(table[:, 3:3 + dim], vel[i], rtol=1e-8, atol=1e-10)
        assert np.all(table[:, 6] == 0.5) and np.array_equal(table[:, 7], np.arange(len(rows)))
        assert np.array_equal(table[:, 8:8 + dim], img[i])
        assert {r[0] for r in rows} == {"G"}


@needs_gsd
@pytest.mark.parametrize("which", ["channel", "duct"])
def test_export_gsd_reads_back(which, request):
    import gsd.hoomd

    run_dir = request.getfixturevalue(which)
    ok("export", run_dir, "--format", "gsd", "--every", 4)
    times, pos, vel, img, edges, boundary = run_frames(run_dir)
    dim = len(edges)
    with gsd.hoomd.open(str(run_dir / "frames.gsd"), "r") as traj:
        assert len(traj) == len(range(0, len(times), 4))
        for frame, i in zip(traj, range(0, len(times), 4)):
            box = frame.configuration.box
            assert np.allclose(box[:dim], edges) and np.all(box[3:] == 0) and (dim == 3 or box[2] == 0)
            assert frame.configuration.dimensions == dim
            assert frame.log["granpois/time"][0] == pytest.approx(times[i])
            assert list(frame.log["granpois/periodic"][:dim]) == [b == "periodic" for b in boundary]
            back = frame.particles.position[:, :dim] + frame.log["granpois/shift"][:dim]
            assert np.allclose(back, pos[i], rtol=0, atol=2e-6 * edges.max())  # float32
            inside = np.abs(frame.particles.position[:, :dim]) <= edges / 2  # HOOMD: a box centred on 0
            assert inside.all()
            assert np.allclose(frame.particles.velocity[:, :dim], vel[i], rtol=1e-6, atol=1e-6)
            assert np.array_equal(frame.particles.image[:, :dim], img[i])
            assert np.all(frame.particles.diameter == 1.0)


def test_export_errors(channel, tmp_path):
    for args, needle in [(("--every", 0), "--every 0: must be >= 1"),
                         (("--from", 100), "no frames in the window"),
                         (("--from", 20, "--to", 10), "the window ends before it starts"),
                         (("--out", tmp_path / "no" / "f.xyz"), "no such directory")]:
        result = invoke("export", channel, "--format", "xyz", *args)
        assert result.exit_code == 2 and needle in result.output, (args, result.output)
    assert invoke("export", tmp_path, "--format", "xyz").exit_code == 2  # not a run directory


# --- optional dependencies ---------------------------------------------------------------------

def test_missing_matplotlib_says_how_to_get_it(channel, monkeypatch):
    for name in ("matplotlib", "matplotlib.figure", "matplotlib.backends.backend_agg"):
        monkeypatch.setitem(sys.modules, name, None)  # `import matplotlib` now raises ImportError
    before = (channel / "summary.toml").read_text()
    for args in (("plot", channel), ("bin", channel, "--plot", "-q"), ("spectrum", channel, "--plot")):
        result = invoke(*args)
        assert result.exit_code == 1, (args, result.output)
        assert result.output.strip() == f"granpois: error: {PLOT_HINT}", args
    assert (channel / "summary.toml").read_text() == before  # checked before any work is done
    ok("export", channel, "--format", "xyz")  # the core needs no plotting


def test_missing_gsd_says_how_to_get_it(channel, monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "gsd", None)
    monkeypatch.setitem(sys.modules, "gsd.hoomd", None)
    result = invoke("export", channel, "--format", "gsd", "--out", tmp_path / "f.gsd")
    assert result.exit_code == 1 and result.output.strip() == f"granpois: error: {GSD_HINT}"
    assert not list(tmp_path.iterdir())


def test_help_imports_neither_matplotlib_nor_gsd():
    code = "import sys; from granpois.cli import main; print('matplotlib' in sys.modules, 'gsd' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]
