"""Faults a run directory must survive: a run directory holds correct data or a one-line error.

Real processes (`python -m granpois`), real signals, real flipped bytes inside datasets' chunks on
disk, a real second writer. Exit codes: 2 bad input or run directory, 1 failed run, 75 interrupted.
"""

import os
import shutil
import signal
import socket
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from granpois import integrity, resources, simulation
from granpois.config import from_dict
from granpois.engine import codes
from granpois.errors import EngineError
from granpois.io import checkpoint, lock
from granpois.simulation import EXIT_INTERRUPTED, Run
from granpois.state import from_particles, initial_system

# N = 64 disks: each case runs in well under a second once compiled
KEYS = dict(geometry="channel", nu=0.2, W_d=8.0, L_W=2.0, e_n=0.9, beta_w=0.2, t_end=40.0, frame_dt=1.0,
            checkpoint_dt=10.0)
ENDLESS = {**KEYS, "t_end": 1e9, "frame_dt": 10.0, "checkpoint_dt": 100.0}  # runs until stopped


def granpois(*args, timeout=120, **kwargs):
    return subprocess.run([sys.executable, "-m", "granpois", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, **kwargs)


def start(*args):
    return subprocess.Popen([sys.executable, "-m", "granpois", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def one_error_line(result, code, *needles):
    """The command failed with `code` and said so in one line containing every needle, no traceback."""
    lines = result.stderr.strip().splitlines()
    assert result.returncode == code, result.stderr
    assert len(lines) == 1 and lines[0].startswith("granpois: error: "), result.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def write_config(tmp_path, keys, name="c.toml"):
    path = tmp_path / name
    path.write_text(from_dict(keys).to_toml())
    return path


def wait_for_lock(proc, run_dir, frames=1):
    """Wait until the process holds run_dir's lock and run.h5 holds `frames` frames."""
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        if lock.holder(run_dir) and (run_dir / "checkpoint.h5").exists():
            try:
                with h5py.File(run_dir / "run.h5", "r", locking=False) as f:
                    if f["particles/all/position/time"].shape[0] >= frames:
                        return
            except (OSError, KeyError):
                pass  # being written
        time.sleep(0.05)
    raise AssertionError("the run did not start")


def flip_byte(path, dataset, coord, at=40):
    """Flip one bit inside the stored chunk of `dataset` that holds element `coord`."""
    with h5py.File(path, "r") as f:
        ds = f[dataset]
        assert ds.fletcher32
        info = ds.id.get_chunk_info_by_coord(tuple(coord))
    data = bytearray(path.read_bytes())
    data[info.byte_offset + at] ^= 0x04
    path.write_bytes(bytes(data))


def state(path):
    with h5py.File(path, "r") as f:
        return {name: f["state"][name][()] for name in f["state"]}


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A run to t = 40 (checkpoints every 10): the reference every damaged copy is compared with."""
    run_dir = tmp_path_factory.mktemp("finished") / "run"
    Run.create(from_dict(KEYS), run_dir).advance(quiet=True)
    return run_dir


def copy_run(src, tmp_path):
    dst = tmp_path / "run"
    shutil.copytree(src, dst)
    return dst


# --- one writer per run directory ---------------------------------------------------------------
def test_a_second_writer_is_refused_and_changes_nothing(tmp_path):
    config = write_config(tmp_path, ENDLESS)
    run_dir = tmp_path / "run"
    proc = start("run", config, "--out", run_dir, "-q")
    try:
        wait_for_lock(proc, run_dir, frames=30)
        holder = f"host {socket.gethostname()}, PID {proc.pid}"
        assert (run_dir / ".lock").read_text().split() == [socket.gethostname(), str(proc.pid)]
        for args in (("run", config, "--out", run_dir, "--force"), ("resume", run_dir), ("run", config, "--out", run_dir)):
            one_error_line(granpois(*args), 2, str(run_dir), holder)
        assert {"config.toml", "run.h5", "checkpoint.h5", "log.txt"} <= {p.name for p in run_dir.iterdir()}
        with h5py.File(run_dir / "run.h5", "r", locking=False) as f:  # --force deleted nothing
            assert f["particles/all/position/time"].shape[0] >= 30
        assert proc.poll() is None  # the first run goes on
        res = granpois("bin", run_dir, "-q")  # analyses read a live run
        assert res.returncode == 0, res.stderr
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=60)
    assert proc.returncode == EXIT_INTERRUPTED
    assert lock.holder(run_dir) is None


def test_two_runs_started_at_once_into_a_new_directory_one_wins(tmp_path):
    config = write_config(tmp_path, {**KEYS, "t_end": 5.0})
    run_dir = tmp_path / "new" / "run"
    procs = [start("run", config, "--out", run_dir, "-q") for _ in range(2)]
    results = [(p.wait(timeout=120), p.communicate()[1]) for p in procs]
    codes_ = sorted(code for code, _ in results)
    assert codes_ == [0, 2], results
    loser = next(err for code, err in results if code == 2)
    assert "Traceback" not in loser and len(loser.strip().splitlines()) == 1
    assert "in use by another granpois process" in loser or "already exists" in loser
    assert Run.open(run_dir).system.t == 5.0  # the winner's run is whole


def test_sigkill_leaves_no_stale_lock(tmp_path):
    config = write_config(tmp_path, ENDLESS)
    run_dir = tmp_path / "run"
    proc = start("run", config, "--out", run_dir, "-q")
    wait_for_lock(proc, run_dir)
    proc.kill()
    proc.communicate()
    assert lock.holder(run_dir) is None
    res = granpois("resume", run_dir, "--until", 3.0, "-q")
    assert res.returncode == 0, res.stderr


def test_dirlock_is_shared_within_a_process_and_released_by_the_last(tmp_path):
    a, b = lock.DirLock(tmp_path).acquire(), lock.DirLock(tmp_path).acquire()
    probe = "import sys; from granpois.io.lock import DirLock; DirLock(sys.argv[1]).acquire()"
    other = lambda: subprocess.run([sys.executable, "-c", probe, str(tmp_path)], capture_output=True, text=True)  # noqa: E731
    a.release()
    assert "in use by another granpois process" in other().stderr  # b still holds it
    b.release()
    assert other().returncode == 0 and lock.holder(tmp_path) is None


# --- checksums ------------------------------------------------------------------------------
def test_every_dataset_is_checksummed_and_the_schema_says_so(finished):
    for name in ("run.h5", "checkpoint.h5"):
        with h5py.File(finished / name, "r") as f:
            datasets = []
            f.visititems(lambda _, obj: datasets.append(obj) if isinstance(obj, h5py.Dataset) else None)
            assert datasets and all(ds.fletcher32 for ds in datasets), name
    with h5py.File(finished / "checkpoint.h5", "r") as f:
        assert f.attrs["schema_version"] == checkpoint.SCHEMA_VERSION == 5
    with h5py.File(finished / "run.h5", "r") as f:
        assert f["h5md"].attrs["schema_version"] == 2


def test_resume_falls_back_past_a_flipped_checkpoint_byte_and_ends_bitwise_equal(finished, tmp_path):
    run_dir = tmp_path / "mid"
    Run.create(from_dict({**KEYS, "t_end": 25.0}), run_dir).advance(quiet=True)  # checkpoints at 20 (prev), 25
    flip_byte(run_dir / "checkpoint.h5", "state/P", (0, 0))
    res = granpois("resume", run_dir, "--until", 40.0, "-q")
    assert res.returncode == 0, res.stderr
    note = "checkpoint.h5: checksum mismatch in state/P; resuming from checkpoint.prev.h5 at t = 20"
    assert note in res.stderr and note in (run_dir / "log.txt").read_text()
    ref, got = state(finished / "checkpoint.h5"), state(run_dir / "checkpoint.h5")
    for name in ref:
        np.testing.assert_array_equal(ref[name], got[name], err_msg=name)


def test_a_nan_in_a_checkpoint_falls_back_to_the_previous_one(tmp_path):
    run_dir = tmp_path / "run"
    Run.create(from_dict({**KEYS, "t_end": 25.0}), run_dir).advance(quiet=True)
    with h5py.File(run_dir / "checkpoint.h5", "a") as f:  # valid checksums: a bad state, not bad bytes
        P = f["state/P"][()]
        P[3, codes.X] = np.nan
        f["state/P"][...] = P
        pid = int(f["state/pid"][3])
    res = granpois("resume", run_dir, "--until", 30.0, "-q")
    assert res.returncode == 0, res.stderr
    assert (f"checkpoint.h5: state check 'finite' failed: non-finite position, velocity or time: particles {pid} "
            f"at t = 25; resuming from checkpoint.prev.h5 at t = 20") in res.stderr


def test_both_checkpoints_damaged_is_one_line_exit_2(tmp_path):
    run_dir = tmp_path / "run"
    Run.create(from_dict({**KEYS, "t_end": 25.0}), run_dir).advance(quiet=True)
    flip_byte(run_dir / "checkpoint.h5", "state/P", (0, 0))
    flip_byte(run_dir / "checkpoint.prev.h5", "state/ev", (0, 0))
    one_error_line(granpois("resume", run_dir, "--until", 30.0), 2, "no readable checkpoint",
                   "checkpoint.h5: checksum mismatch in state/P", "checkpoint.prev.h5: checksum mismatch in state/ev")


def test_analyses_name_the_damaged_dataset_and_frames(finished, tmp_path):
    run_dir = copy_run(finished, tmp_path)
    flip_byte(run_dir / "run.h5", "particles/all/position/value", (17, 0, 0))
    for command in (("bin", "-q"), ("vdf", "-q"), ("spectrum", "-q"), ("export", "--format", "xyz")):
        one_error_line(granpois(command[0], run_dir, *command[1:]), 2,
                       "run.h5: checksum mismatch in particles/all/position/value", "frames 17 (t = 17)")
    assert granpois("bin", run_dir, "-q", "--from", 20.0).returncode == 0  # a window without the frame reads


def test_old_files_without_checksums_still_resume(tmp_path):
    run_dir = tmp_path / "run"
    Run.create(from_dict({**KEYS, "t_end": 20.0}), run_dir).advance(quiet=True)
    for name in ("checkpoint.h5", "checkpoint.prev.h5"):  # rewrite as schema 4: no filter, no config
        path = run_dir / name
        old = state(path)
        with h5py.File(path, "r") as f:
            attrs, driver = dict(f.attrs), dict(f["driver"].attrs)
        with h5py.File(path, "w") as f:
            f.attrs.update({**attrs, "schema_version": 4})
            del f.attrs["config_toml"]
            for key, value in old.items():
                f.create_dataset(f"state/{key}", data=value)
            f.create_group("driver").attrs.update(driver)
    res = granpois("resume", run_dir, "--until", 40.0, "-q")
    assert res.returncode == 0 and "warning" not in res.stderr, res.stderr


# --- the state check ----------------------------------------------------------------------------
def small_system(**changes):
    return initial_system(from_dict({**KEYS, **changes}))


def test_real_states_pass_the_check(finished, tmp_path):
    for k, keys in enumerate((dict(geometry="duct", nu=0.15, W_d=6.0, L_W=2.0, D_W=1.0, e_n=0.8),
                              dict(geometry="periodic", dim=3, nu=0.3, W_d=8.0, L_W=1.0, D_W=1.0, g=0.0),
                              dict(geometry="plates", nu=0.2, W_d=6.0, L_W=1.0, D_W=1.0, beta_w=0.5))):
        run = Run.create(from_dict({**keys, "t_end": 20.0, "checkpoint_dt": 1.0}), tmp_path / str(k))
        run.advance(quiet=True)  # the state is checked at each of its 21 checkpoints
        assert integrity.scan(run.system)[0] == integrity.OK, keys
    loaded = checkpoint.load(finished)
    assert loaded.system.t == 40.0 and integrity.scan(loaded.system)[0] == integrity.OK


@pytest.mark.parametrize("check, damage", [
    ("finite", lambda s: s.P.__setitem__((5, codes.VY), np.inf)),
    ("times", lambda s: s.event_t.__setitem__(5, s.t - 1e-3)),
    ("walls", lambda s: s.P.__setitem__((5, codes.Y), 0.4)),
    ("cells", lambda s: s.cellc.__setitem__((5, 0), (s.cellc[5, 0] + 1) % s.ncell[0])),
    ("cell lists", lambda s: s.chead.__setitem__(int(np.flatnonzero(s.chead >= 0)[0]), -1)),
])
def test_each_check_catches_its_damage(check, damage):
    system = small_system()
    damage(system)
    with pytest.raises(integrity.InvalidState) as err:
        integrity.check(system)
    assert err.value.check == check


def test_overlap_is_found_across_a_periodic_edge():
    config = from_dict(dict(geometry="periodic", dim=2, nu=0.05, W_d=10.0, L_W=1.0))
    pos = np.array([[0.2, 5.0], [9.6, 5.0], [5.0, 2.0]])  # 0 and 1 are 0.6 apart through x = 0
    system = from_particles(config, pos, np.zeros_like(pos))
    with pytest.raises(integrity.InvalidState, match="overlapping pairs 0-1 at t = 0") as err:
        integrity.check(system)
    assert err.value.check == "overlap" and err.value.particles == [(0, 1)]
    system = from_particles(config, pos + [[0.0, 0.0], [-0.5, 0.0], [0.0, 0.0]], np.zeros_like(pos))
    integrity.check(system)  # 1.1 apart: fine


def test_a_bad_live_state_stops_the_run_and_keeps_the_good_checkpoint_even_on_sigterm(tmp_path):
    # a real SIGTERM to a real process whose live state holds a NaN: exit 1 naming the check, and
    # checkpoint.h5 / run.h5 are the ones of the last good state (the NaN state is never saved)
    run_dir = tmp_path / "run"
    script = f"""
import os, signal, sys, threading
import numpy as np
from granpois.config import from_dict
from granpois.errors import EngineError
from granpois.simulation import Run
run = Run.create(from_dict({ENDLESS!r}), {str(run_dir)!r})
run.advance(t_end=10.0, quiet=True)
run.system.P[7, 3] = np.nan  # VX: the engine then spins at (nearly) frozen time
threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGTERM)).start()
try:
    run.advance(quiet=True)
except EngineError as exc:
    print(exc, file=sys.stderr)
    sys.exit(1)
"""
    proc = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE, text=True)
    err = proc.communicate(timeout=120)[1]
    assert proc.returncode == 1, err
    assert "state check" in err or "stuck" in err
    assert "not saved: the last good checkpoint" in err
    loaded = checkpoint.load(run_dir)
    assert loaded.path.name == "checkpoint.h5" and loaded.skipped == [] and loaded.system.t == 10.0
    with h5py.File(run_dir / "run.h5", "r") as f:
        assert f["particles/all/position/time"][-1] == 10.0


@pytest.mark.parametrize("step", [0.0, 1e-12])
def test_frozen_time_stops_the_run(tmp_path, monkeypatch, step):
    # the driver's guard, whatever freezes the time: here an event loop that counts events without
    # advancing t (step 0) or advancing it a million times slower than the run did (step 1e-12)
    from granpois.engine import loop

    monkeypatch.setattr(simulation, "STALL_EVENTS_MIN", 20_000)
    run = Run.create(from_dict(ENDLESS), tmp_path / "run")
    run.advance(t_end=5.0, quiet=True)
    s = run.system

    def frozen(*args):
        max_events = args[-2]
        s.counts[codes.C_EVENTS] += max_events
        s.acc[codes.A_TNOW] += step
        return codes.ST_MAX_EVENTS, max_events

    monkeypatch.setattr(loop, "advance", frozen)
    before = (tmp_path / "run" / "checkpoint.h5").read_bytes()
    with pytest.raises(EngineError, match="simulation time (nearly )?stuck at t = 5"):
        run.advance(t_end=50.0, quiet=True)
    assert (tmp_path / "run" / "checkpoint.h5").read_bytes() == before


# --- refusal before harm ------------------------------------------------------------------------
@pytest.mark.parametrize("text, needle", [
    ("e_n = 0.9\n[sweep]\ne_n = [0.9, 0.8]\n", "this is a sweep config: granpois sweep "),
    (b"e_n = 0.9\xff\n", "not UTF-8"),
    ("e_n = = 0.9\n", "not valid TOML"),
    ("e_nn = 0.9\n", "unknown key 'e_nn' (did you mean 'e_n'?)"),
])
def test_bad_config_files_are_one_line(tmp_path, text, needle):
    path = tmp_path / "c.toml"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    one_error_line(granpois("run", path, "--out", tmp_path / "run"), 2, str(path), needle)
    assert not (tmp_path / "run").exists()


def test_set_errors_name_set_not_the_file(tmp_path):
    config = write_config(tmp_path, KEYS)
    line = one_error_line(granpois("run", config, "--out", tmp_path / "run", "--set", "e_n=2"), 2,
                          "--set: e_n = 2.0: allowed range [0, 1]")
    assert str(config) not in line


def test_memory_refusal_names_the_numbers(tmp_path):
    config = write_config(tmp_path, KEYS)
    one_error_line(granpois("run", config, "--out", tmp_path / "run", "--set", "max_memory_gb=0.00001"), 2,
                   f"N = {from_dict(KEYS).n_particles} needs about", "more than max_memory_gb = 1e-05")
    one_error_line(granpois("run", config, "--out", tmp_path / "run", "--set", "W_d=40000"), 2,
                   "more than the", "memory")
    assert not (tmp_path / "run").exists()


def test_bytes_per_particle_covers_a_real_system():
    # N in the thousands: small systems' fixed-size arrays (calendar, parameters) weigh more per particle
    for keys in (dict(geometry="channel", nu=0.1, W_d=100.0, L_W=2.0), dict(geometry="duct", nu=0.05, W_d=40.0, L_W=2.0),
                 dict(geometry="periodic", dim=3, nu=0.15, W_d=40.0, L_W=1.0, D_W=1.0)):
        system = initial_system(from_dict(keys))
        per_particle = sum(a.nbytes for a in system.arrays().values()) / system.n
        assert 0.8 * resources.BYTES_PER_PARTICLE <= per_particle <= resources.BYTES_PER_PARTICLE, (keys, per_particle)


def test_disk_estimate_warns_and_is_in_the_start_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(resources, "_free_bytes", lambda path: 1000)
    run = Run.create(from_dict(KEYS), tmp_path / "run")
    run.advance(quiet=True)
    log = (tmp_path / "run" / "log.txt").read_text()
    assert "warning: " in capsys.readouterr().err and "more than the 1 kB free there" in log
    assert "memory ~" in log and "run.h5 ~" in log  # the start line


@pytest.mark.parametrize("where", ["below a file", "immutable directory"])
def test_an_unwritable_run_directory_is_one_line(tmp_path, where):
    config = write_config(tmp_path, KEYS)
    if where == "below a file":
        out = config / "run"
    else:
        parent = tmp_path / "ro"
        parent.mkdir()
        if subprocess.run(["chattr", "+i", str(parent)], capture_output=True).returncode != 0:
            pytest.skip("chattr +i not available here")
        out = parent / "run"
    try:
        one_error_line(granpois("run", config, "--out", out), 2, str(out))
    finally:
        if where != "below a file":
            subprocess.run(["chattr", "-i", str(parent)])


def test_resume_refuses_an_edited_config(finished, tmp_path):
    run_dir = copy_run(finished, tmp_path)
    path = run_dir / "config.toml"
    path.write_text(path.read_text().replace("e_n = 0.9\n", "e_n = 0.8\n").replace("frame_dt = 1.0\n", "frame_dt = 2.0\n"))
    one_error_line(granpois("resume", run_dir, "--until", 50.0), 2, "config.toml: edited since the run started",
                   "e_n = 0.8 (the run's: 0.9)", "frame_dt = 2.0 (the run's: 1.0)")
    path.write_text(path.read_text().replace("e_n = 0.8\n", "e_n = 0.9\n").replace("frame_dt = 2.0\n", "frame_dt = 1.0\n")
                    .replace("t_end = 40.0\n", "t_end = 45.0\n"))  # the run's end may change (sweep --extend)
    assert Run.open(run_dir).config.t_end == 45.0


# --- what the user sees ---------------------------------------------------------------------
def test_a_cold_cache_is_announced(tmp_path):
    code = "from granpois.simulation import engine_cold; print(engine_cold())"
    cold = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)})
    warm = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert cold.stdout.split() == ["True"] and warm.stdout.split() == ["False"], (cold.stderr, warm.stderr)


def test_gsd_export_follows_the_umask(finished, tmp_path):
    pytest.importorskip("gsd.hoomd")
    run_dir = copy_run(finished, tmp_path)
    res = subprocess.run(f"umask 022 && {sys.executable} -m granpois export {run_dir} --format gsd", shell=True,
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert (run_dir / "frames.gsd").stat().st_mode & 0o777 == 0o644


def test_plot_says_which_tables_are_stale(finished, tmp_path):
    from granpois.plots import stale_tables

    run_dir = copy_run(finished, tmp_path)
    assert granpois("bin", run_dir, "-q").returncode == 0
    assert stale_tables(run_dir) == []
    assert granpois("resume", run_dir, "--until", 45.0, "-q").returncode == 0
    (warning,) = stale_tables(run_dir)
    assert "fields.csv is older than run.h5" in warning and f"granpois bin {run_dir}" in warning
