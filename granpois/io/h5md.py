"""run.h5: frames and observables in the H5MD layout, appended one frame at a time.

Layout: /h5md (version, creator), /particles/all/{position,velocity,image}/{step,time,value} with
value shaped (frames, N, dim), /particles/all/box (dimension, boundary per axis, edges),
/observables/<name>/{step,time,value}, /parameters (config TOML, hash, seed, version as attributes).
A run keeps its frames in a FrameBuffer and appends them together, in one opening of the file, before
every checkpoint, every few seconds of wall time and when they fill FLUSH_BYTES: per frame, opening
the file and resizing its 48 datasets costs ~15 ms, more than the engine's work between two frames of
a small system. The file is closed after each flush, so a killed run leaves it consistent up to its
last flush; the frames it loses are all newer than the last checkpoint, and a resume, which drops
frames newer than the checkpoint it starts from (`truncate_after`), writes them again.
HDF5 file locking is off for the writer: a researcher reading run.h5 during a run must not make the
run fail to open its own file (readers may see the frame being appended as incomplete).
"""

from __future__ import annotations

import time as clock
from pathlib import Path

import h5py
import numpy as np

from .. import __version__
from . import FLUSH_BYTES
from .checksums import FILTERS, read

SCHEMA = "granpois-run"
# 2: every dataset checksummed (fletcher32; io/checksums.py). Version 1 files read as before.
SCHEMA_VERSION = 2
PARTICLE_GROUPS = ("position", "velocity", "image")
FLUSH_AGE_S = 5.0  # wall seconds a frame waits at most, so a reader of a live run.h5 sees it soon


def _series(parent: h5py.Group, name: str, shape: tuple, dtype) -> None:
    """An H5MD time-dependent element: step, time and value, all growing along the first axis."""
    group = parent.create_group(name)
    group.create_dataset("step", shape=(0,), maxshape=(None,), dtype=np.int64, chunks=(1024,), **FILTERS)
    group.create_dataset("time", shape=(0,), maxshape=(None,), dtype=np.float64, chunks=(1024,), **FILTERS)
    chunks = (1,) + shape if shape and int(np.prod(shape)) > 64 else (256,) + shape
    group.create_dataset("value", shape=(0,) + shape, maxshape=(None,) + shape, dtype=dtype, chunks=chunks, **FILTERS)


def create(path: Path, *, n: int, dim: int, edges, walls, observables: dict, parameters: dict) -> None:
    """Write an empty run.h5 for n particles; `observables` maps name -> (shape, dtype)."""
    with h5py.File(path, "w", locking=False) as f:
        h5md = f.create_group("h5md")
        h5md.attrs["version"] = np.array([1, 1])
        h5md.attrs["schema"] = SCHEMA
        h5md.attrs["schema_version"] = SCHEMA_VERSION
        creator = h5md.create_group("creator")
        creator.attrs["name"] = "granpois"
        creator.attrs["version"] = __version__
        part = f.create_group("particles/all")
        box = part.create_group("box")
        box.attrs["dimension"] = dim
        box.attrs["boundary"] = np.array(["none" if w else "periodic" for w in walls], dtype="S8")
        box.create_dataset("edges", data=np.asarray(edges, dtype=np.float64), **FILTERS)
        _series(part, "position", (n, dim), np.float64)
        _series(part, "velocity", (n, dim), np.float64)
        _series(part, "image", (n, dim), np.int32)
        obs = f.create_group("observables")
        for name, (shape, dtype) in observables.items():
            _series(obs, name, tuple(shape), dtype)
        params = f.create_group("parameters")
        for key, value in parameters.items():
            params.attrs[key] = value


def _append(group: h5py.Group, steps: np.ndarray, times: np.ndarray, values: np.ndarray) -> None:
    """Append len(steps) samples to an H5MD element: each dataset resized once, written as one slab."""
    k, n = group["time"].shape[0], len(steps)
    for name, data in (("step", steps), ("time", times), ("value", values)):
        dataset = group[name]
        dataset.resize(k + n, axis=0)
        dataset[k:k + n] = data


def append_frames(path: Path, frames: list) -> None:
    """Append frames, each (step, time, particles, observables), in one opening of the file;
    particles maps position/velocity/image -> (N, dim) arrays, observables name -> value."""
    if not frames:
        return
    steps = np.array([frame[0] for frame in frames], dtype=np.int64)
    times = np.array([frame[1] for frame in frames], dtype=np.float64)
    with h5py.File(path, "a", locking=False) as f:
        for column, parent in ((2, f["particles/all"]), (3, f["observables"])):
            for name in frames[0][column]:
                _append(parent[name], steps, times, np.stack([frame[column][name] for frame in frames]))


def append_frame(path: Path, step: int, time: float, particles: dict, observables: dict) -> None:
    """Append one frame (see append_frames)."""
    append_frames(path, [(step, time, particles, observables)])


class FrameBuffer:
    """A run's frames held in memory until `flush` appends them to run.h5 together.

    `add` flushes once the frames held reach max_bytes; the run calls `flush` before each checkpoint
    (so run.h5 always holds every frame up to the checkpoint) and `flush_if_older` between chunks.
    """

    def __init__(self, path: Path, max_bytes: int | None = None, max_age_s: float | None = None):
        self.path = Path(path)
        self.max_bytes = FLUSH_BYTES if max_bytes is None else max_bytes
        self.max_age_s = FLUSH_AGE_S if max_age_s is None else max_age_s
        self.frames: list = []
        self.nbytes = 0
        self.oldest = 0.0  # clock.monotonic() when the oldest frame held was added

    def add(self, step: int, time: float, particles: dict, observables: dict) -> None:
        if not self.frames:
            self.oldest = clock.monotonic()
        self.frames.append((step, time, particles, observables))
        self.nbytes += sum(np.asarray(v).nbytes for v in (*particles.values(), *observables.values()))
        if self.nbytes >= self.max_bytes:
            self.flush()

    def flush_if_older(self) -> None:
        if self.frames and clock.monotonic() - self.oldest >= self.max_age_s:
            self.flush()

    def flush(self) -> None:
        append_frames(self.path, self.frames)
        self.frames, self.nbytes = [], 0


def _complete_samples(group: h5py.Group, time: float) -> int:
    """How many of the element's samples are complete and not later than `time`: the leading run of
    increasing times up to `time`, within the length of each of its datasets. A run killed during a
    flush may leave a dataset resized but not yet written (its tail zero-filled, so times fall back)."""
    times = read(group["time"])
    later = np.flatnonzero((times > time) | (np.diff(times, prepend=-np.inf) <= 0))
    keep = int(later[0]) if len(later) else len(times)
    return min(keep, group["step"].shape[0], group["value"].shape[0])


def truncate_after(path: Path, time: float) -> int:
    """Drop frames and observable samples later than `time` (and any a killed flush left incomplete);
    returns how many frames were dropped. Every element keeps the same number of samples."""
    with h5py.File(path, "a", locking=False) as f:
        groups = [f["particles/all"][name] for name in PARTICLE_GROUPS]
        groups += [f["observables"][name] for name in f["observables"]]
        keep = min(_complete_samples(group, time) for group in groups)
        dropped = 0
        for group in groups:
            dropped = max(dropped, max(group[name].shape[0] for name in ("step", "time", "value")) - keep)
            for name in ("step", "time", "value"):
                if group[name].shape[0] != keep:
                    group[name].resize(keep, axis=0)
        return dropped


def check_schema(f: h5py.File, path) -> None:
    if f.get("h5md") is None or f["h5md"].attrs.get("schema") != SCHEMA:
        raise ValueError(f"{path}: not a granpois run file (no /h5md schema {SCHEMA!r})")
