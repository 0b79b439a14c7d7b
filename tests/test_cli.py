"""The command line through click's CliRunner: runs, errors as one line with exit codes, --help."""

import subprocess
import sys

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from granpois.cli import main

SMALL = """geometry = "channel"
nu = 0.1
W_d = 12.0
L_W = 1.0
e_n = 0.9
t_end = 5.0
frame_dt = 1.0
checkpoint_dt = 2.0
"""


@pytest.fixture
def small_config(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    return path


def test_run_writes_the_run_directory(small_config, tmp_path):
    out = tmp_path / "run"
    result = CliRunner().invoke(main, ["run", str(small_config), "--out", str(out), "-q"])
    assert result.exit_code == 0, result.output
    assert {"config.toml", "run.h5", "checkpoint.h5", "log.txt"} <= {p.name for p in out.iterdir()}
    with h5py.File(out / "run.h5") as f:
        times = f["particles/all/position/time"][()]
        np.testing.assert_array_equal(times, [0, 1, 2, 3, 4, 5])
        assert f["particles/all/position/value"].shape[1:] == (f["parameters"].attrs["n_particles"], 2)
        assert list(f["particles/all/box"].attrs["boundary"]) == [b"periodic", b"none"]
        for name in ("kinetic_energy", "pair_collisions", "wall_collisions", "energy_lost_pair",
                     "energy_lost_wall", "events"):
            assert f["observables"][name]["value"].shape[0] == 6, name
        assert f["observables/pair_collisions/value"][-1] > 0
        assert f["parameters"].attrs["config_hash"]


def test_default_run_dir_is_runs_config_name(small_config, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(main, ["run", str(small_config), "-q", "--set", "t_end=1"])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "runs" / "small" / "run.h5").exists()


def test_existing_run_is_not_overwritten_without_force(small_config, tmp_path):
    out = tmp_path / "run"
    args = ["run", str(small_config), "--out", str(out), "-q", "--set", "t_end=1"]
    assert CliRunner().invoke(main, args).exit_code == 0
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2 and "already exists" in result.output and "--force" in result.output
    (out / "fields.csv").write_text("old analysis")
    (out / "notes.txt").write_text("the user's own file")
    assert CliRunner().invoke(main, args + ["--force"]).exit_code == 0
    assert not (out / "fields.csv").exists()  # no table of the old run survives next to the new one
    assert (out / "notes.txt").read_text() == "the user's own file"


@pytest.mark.parametrize("override, needle", [
    ("e_n=1.5", "e_n = 1.5: allowed range [0, 1]"),
    ("colour=3", "unknown key 'colour'"),
    ("frame_dt=-1", "frame_dt = -1.0: must be > 0"),
    ("nu=0.9", "nu = 0.9: needs N ="),
    ("beta_w=2", "beta_w = 2.0: allowed range [-1, 1]"),
])
def test_bad_config_is_one_line_exit_2_and_writes_nothing(small_config, tmp_path, override, needle):
    out = tmp_path / "run"
    result = CliRunner().invoke(main, ["run", str(small_config), "--out", str(out), "--set", override])
    assert result.exit_code == 2
    assert needle in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert not out.exists()


def test_missing_config_file(tmp_path):
    result = CliRunner().invoke(main, ["run", str(tmp_path / "nope.toml")])
    assert result.exit_code == 2 and "nope.toml: no such config file" in result.output


def test_resume_errors(tmp_path):
    result = CliRunner().invoke(main, ["resume", str(tmp_path / "nothing")])
    assert result.exit_code == 2 and "no such directory" in result.output
    result = CliRunner().invoke(main, ["resume", str(tmp_path)])
    assert result.exit_code == 2 and "not a run directory" in result.output


def test_resume_finished_run_needs_until(small_config, tmp_path):
    out = tmp_path / "run"
    CliRunner().invoke(main, ["run", str(small_config), "--out", str(out), "-q"])
    result = CliRunner().invoke(main, ["resume", str(out)])
    assert result.exit_code == 0 and "already finished" in result.output
    result = CliRunner().invoke(main, ["resume", str(out), "--until", "3"])
    assert result.exit_code == 2 and "--until 3.0: must be later" in result.output
    result = CliRunner().invoke(main, ["resume", str(out), "--until", "7", "-q"])
    assert result.exit_code == 0, result.output
    with h5py.File(out / "run.h5") as f:
        np.testing.assert_array_equal(f["particles/all/position/time"][()], np.arange(8.0))


def test_help_is_instant_no_numba_or_h5py_import():
    code = "import sys; from granpois.cli import main; print('numba' in sys.modules, 'h5py' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]
    res = subprocess.run([sys.executable, "-m", "granpois", "--help"], capture_output=True, text=True)
    assert res.returncode == 0 and "resume" in res.stdout and "run" in res.stdout
