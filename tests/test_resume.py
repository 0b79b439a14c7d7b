"""Resume and interruption: bitwise continuation, SIGTERM/Ctrl-C checkpoints, SIGKILL, atomic files."""

import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from h5files import assert_same_datasets
from granpois.config import from_dict
from granpois.io import checkpoint
from granpois.simulation import EXIT_INTERRUPTED, Run

# stress_bins on: the stress accumulators (state/acc) must continue bit for bit too
KEYS = dict(geometry="channel", nu=0.2, W_d=16.0, L_W=1.5, e_n=0.9, beta_w=0.2, t_end=30.0, frame_dt=1.0,
            stress_bins=8, checkpoint_dt=7.0)


def final_state(run_dir):
    with h5py.File(run_dir / "checkpoint.h5") as f:
        return {name: f["state"][name][()] for name in f["state"]}


def assert_same_state(a, b):
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run every interrupted one must reproduce bit for bit."""
    run_dir = tmp_path_factory.mktemp("ref") / "run"
    Run.create(from_dict(KEYS), run_dir).advance(quiet=True)
    return run_dir


def test_resume_from_mid_run_checkpoint_is_bitwise_equal(reference, tmp_path):
    run_dir = tmp_path / "run"
    Run.create(from_dict({**KEYS, "t_end": 11.5, "frame_dt": 0.3}), run_dir).advance(quiet=True)
    run = Run.open(run_dir)
    run.extend_to(30.0)
    run.advance(quiet=True)
    assert_same_state(final_state(reference), final_state(run_dir))


def test_resume_drops_frames_newer_than_the_checkpoint(tmp_path):
    run_dir = tmp_path / "run"
    run = Run.create(from_dict({**KEYS, "t_end": 10.0}), run_dir)
    run.advance(quiet=True)
    # Pretend the process died after writing frames 8..10 but before the checkpoint at t = 10:
    # go back to the checkpoint at t = 7 (prev) by making the newest unreadable.
    (run_dir / "checkpoint.h5").write_bytes(b"not hdf5")
    reopened = Run.open(run_dir)
    assert reopened.loaded_from.name == "checkpoint.prev.h5" and reopened.system.t == 7.0
    assert reopened.dropped_frames == 3
    with h5py.File(run_dir / "run.h5") as f:
        assert f["particles/all/position/time"][-1] == 7.0
        assert f["observables/kinetic_energy/time"][-1] == 7.0


def test_checkpoint_write_is_atomic(tmp_path, monkeypatch):
    run_dir = tmp_path / "run"
    run = Run.create(from_dict({**KEYS, "t_end": 2.0}), run_dir)
    before = final_state(run_dir)

    def crash(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(checkpoint.os, "replace", crash)
    with pytest.raises(OSError):
        run._checkpoint()
    assert_same_state(before, final_state(run_dir))  # the old checkpoint is intact


def _start(config_path, run_dir):
    return subprocess.Popen([sys.executable, "-m", "granpois", "run", str(config_path), "--out", str(run_dir)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_running(proc, run_dir, t_min):
    """Wait until the run has passed simulation time t_min (it has checkpointed by then)."""
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        path = run_dir / "run.h5"
        if path.exists():
            try:
                with h5py.File(path, "r", locking=False) as f:
                    times = f["particles/all/position/time"][()]
                if len(times) and times[-1] >= t_min:
                    return
            except OSError:
                pass  # being written
        time.sleep(0.05)
    raise AssertionError("run did not progress")


def _resume_and_compare(run_dir, reference):
    """`granpois resume` to the end; the run must end bitwise equal to the uninterrupted reference."""
    res = subprocess.run([sys.executable, "-m", "granpois", "resume", str(run_dir), "-q"], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert_same_state(final_state(reference), final_state(run_dir))
    assert_same_datasets(reference / "run.h5", run_dir / "run.h5")  # every frame and observable sample


# Long enough (~4 s) that a signal sent once the run has passed t = 25 or 45 finds it still running
LONG = {**KEYS, "t_end": 2000.0, "checkpoint_dt": 20.0, "frame_dt": 5.0}


@pytest.fixture(scope="module")
def long_reference(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("long") / "run"
    Run.create(from_dict(LONG), run_dir).advance(quiet=True)
    return run_dir


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_checkpoints_exits_75_and_resumes_bitwise(long_reference, tmp_path, sig):
    config_path = tmp_path / "long.toml"
    config_path.write_text(from_dict(LONG).to_toml())
    run_dir = tmp_path / "run"
    proc = _start(config_path, run_dir)
    _wait_for_running(proc, run_dir, 25.0)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == EXIT_INTERRUPTED, err
    assert "granpois resume" in err
    t_stop = Run.open(run_dir).system.t
    assert 25.0 <= t_stop < LONG["t_end"]
    _resume_and_compare(run_dir, long_reference)


def test_sigkill_resumes_from_last_checkpoint(long_reference, tmp_path):
    config_path = tmp_path / "long.toml"
    config_path.write_text(from_dict(LONG).to_toml())
    run_dir = tmp_path / "run"
    proc = _start(config_path, run_dir)
    _wait_for_running(proc, run_dir, 45.0)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate()
    _resume_and_compare(run_dir, long_reference)


def test_state_arrays_start_on_cache_lines_after_a_checkpoint(reference):
    # h5py (like numpy) hands back P 16 bytes past a cache line; the System repacks every array on a
    # line (state.pack: a row straddling two lines costs two misses per scanned neighbour) without
    # changing a value.
    system, _, _ = checkpoint.read(reference)
    with h5py.File(reference / "checkpoint.h5") as f:
        for name, array in system.arrays().items():
            assert array.ctypes.data % 64 == 0, name
            np.testing.assert_array_equal(array, f["state"][name][()], err_msg=name)
