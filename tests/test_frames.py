"""Frames reach run.h5 in batches (h5md.FrameBuffer): the same file as one frame at a time, every frame
up to a checkpoint on disk before the checkpoint, few openings of the file per run, and a resume that
cuts back what a flush killed midway left behind."""

import h5py
import numpy as np
import pytest

from h5files import assert_same_datasets
from granpois.config import from_dict
from granpois.io import checkpoint, h5md
from granpois.simulation import Run

N, DIM = 37, 2
OBS = {"kinetic_energy": ((), np.float64), "momentum": ((DIM,), np.float64), "events": ((), np.int64)}


def _empty_run_file(path):
    h5md.create(path, n=N, dim=DIM, edges=(10.0, 5.0), walls=(False, True), observables=OBS,
                parameters={"seed": 1})
    return path


def _frame(k, rng):
    particles = {"position": rng.random((N, DIM)), "velocity": rng.normal(size=(N, DIM)),
                 "image": rng.integers(-3, 3, size=(N, DIM)).astype(np.int32)}
    observables = {"kinetic_energy": rng.random(), "momentum": rng.normal(size=DIM), "events": np.int64(1000 * k)}
    return 10 * k, 0.5 * k, particles, observables


def test_buffered_frames_make_the_same_file_as_one_frame_at_a_time(tmp_path):
    rng = np.random.default_rng(5)
    frames = [_frame(k, rng) for k in range(23)]
    one = _empty_run_file(tmp_path / "one.h5")
    for frame in frames:
        h5md.append_frame(one, *frame)
    batched = _empty_run_file(tmp_path / "batched.h5")
    buffer = h5md.FrameBuffer(batched, max_age_s=1e9)
    for k, frame in enumerate(frames):
        buffer.add(*frame)
        if k in (0, 6, 7, 19):  # flushes of 1, 6, 1 and 12 frames, then the last 3
            buffer.flush()
    buffer.flush()
    assert_same_datasets(one, batched)


def test_the_buffer_flushes_when_it_holds_max_bytes(tmp_path):
    rng = np.random.default_rng(1)
    path = _empty_run_file(tmp_path / "run.h5")
    frame = _frame(0, rng)
    size = sum(np.asarray(v).nbytes for v in (*frame[2].values(), *frame[3].values()))
    buffer = h5md.FrameBuffer(path, max_bytes=3 * size, max_age_s=1e9)
    counts = []
    for k in range(7):
        buffer.add(*_frame(k, rng))
        with h5py.File(path) as f:
            counts.append(f["particles/all/position/time"].shape[0])
    assert counts == [0, 0, 3, 3, 3, 6, 6]  # full at the third frame, then at the sixth
    assert len(buffer.frames) == 1 and buffer.nbytes == size


def test_flush_if_older_writes_only_frames_past_their_age(tmp_path):
    rng = np.random.default_rng(2)
    path = _empty_run_file(tmp_path / "run.h5")
    patient = h5md.FrameBuffer(path, max_age_s=1e9)
    patient.add(*_frame(0, rng))
    patient.flush_if_older()
    assert len(patient.frames) == 1
    eager = h5md.FrameBuffer(path, max_age_s=0.0)
    eager.add(*_frame(1, rng))
    eager.flush_if_older()
    assert not eager.frames
    with h5py.File(path) as f:
        assert list(f["particles/all/position/time"][()]) == [0.5]


KEYS = dict(geometry="channel", nu=0.2, W_d=16.0, L_W=1.5, e_n=0.9, beta_w=0.2, t_end=30.0, frame_dt=0.5,
            checkpoint_dt=7.0)


@pytest.fixture
def no_age_flush(monkeypatch):
    """Only checkpoints (and the byte cap) flush, whatever the machine's speed."""
    monkeypatch.setattr(h5md, "FLUSH_AGE_S", 1e9)


def test_run_h5_holds_every_frame_up_to_each_checkpoint(tmp_path, monkeypatch, no_age_flush):
    # A resume starts from the checkpoint and writes only the frames after it: any frame before it
    # missing from run.h5 would be lost for good.
    seen = []
    real_write = checkpoint.write

    def write(run_dir, system, driver, *config_toml):
        with h5py.File(run_dir / "run.h5", "r", locking=False) as f:
            times = f["particles/all/position/time"][()]
        seen.append((system.t, driver["next_frame"], times))
        return real_write(run_dir, system, driver, *config_toml)

    monkeypatch.setattr(checkpoint, "write", write)
    Run.create(from_dict(KEYS), tmp_path / "run").advance(quiet=True)
    assert [t for t, _, _ in seen] == [0.0, 7.0, 14.0, 21.0, 28.0, 30.0]
    for t, next_frame, times in seen:
        assert len(times) == next_frame and times[-1] == t  # frames 0 .. t, every one


def test_a_run_opens_run_h5_once_per_checkpoint_not_once_per_frame(tmp_path, monkeypatch, no_age_flush):
    batches = []
    real_append = h5md.append_frames
    monkeypatch.setattr(h5md, "append_frames", lambda path, frames: (batches.append(len(frames)),
                                                                     real_append(path, frames)))
    Run.create(from_dict(KEYS), tmp_path / "run").advance(quiet=True)
    nonempty = [n for n in batches if n]
    assert sum(nonempty) == 61  # frames at t = 0, 0.5, ..., 30
    assert nonempty == [1, 14, 14, 14, 14, 4]  # frame 0 with checkpoint 0, then one batch per checkpoint


def test_resume_drops_what_a_flush_killed_midway_left_behind(tmp_path):
    # SIGKILL during a flush can leave datasets resized but not written (zero-filled: times fall back
    # to 0) and elements of different lengths. Resume must cut every element back to the frames of
    # its checkpoint, all alike, and the run must then end as one never killed.
    run_dir = tmp_path / "run"
    Run.create(from_dict({**KEYS, "t_end": 14.0}), run_dir).advance(quiet=True)
    reference = tmp_path / "reference.h5"
    reference.write_bytes((run_dir / "run.h5").read_bytes())
    with h5py.File(run_dir / "run.h5", "a") as f:
        f["particles/all/position/step"].resize(33, axis=0)  # a batch of 4 begun: step and time resized,
        f["particles/all/position/time"].resize(33, axis=0)  # the values not yet
        f["observables/kinetic_energy/value"].resize(31, axis=0)  # only this one dataset
    reopened = Run.open(run_dir)
    assert reopened.system.t == 14.0 and reopened.dropped_frames == 4
    assert_same_datasets(reference, run_dir / "run.h5")
