"""Reading a run directory for analysis: metadata, frame windows, and frames streamed in chunks.

`open_run(run_dir)` reads what an analysis needs to know (geometry, box, N, frame times, config)
without touching the frames; `iter_frames(run, i0, i1)` then yields the frames i0 <= i < i1 in
chunks of at most `max_bytes` of positions + velocities, so memory stays bounded for any run length.
Shapes: a chunk's position and velocity are (k, N, dim) float64, times (k,).

run.h5 is opened read-only without HDF5 file locking, so a run that is still writing is readable;
the frame being appended at that moment (datasets resized but not yet written) is left out.
A dataset that fails its checksum (io/checksums.py) is a RunDirError naming it and the frames hit.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Iterator

import h5py
import numpy as np

from ..errors import RunDirError
from ..io.checksums import damaged_rows, describe

CHUNK_BYTES = 32 * 2**20  # positions + velocities per chunk


@dataclasses.dataclass(frozen=True)
class RunInfo:
    """What an analysis needs to know about a run; the frames stay in the file."""

    dir: Path
    path: Path  # run.h5
    geometry: str
    dim: int
    n: int
    edges: np.ndarray  # (dim,) box edges L, W (, D)
    walls: tuple  # per axis: True if bounded by walls
    times: np.ndarray  # (frames,) frame times
    config: object  # granpois.config.Config
    parameters: dict  # /parameters attributes

    @property
    def n_frames(self) -> int:
        return len(self.times)

    def window(self, t_from: float | None, t_to: float | None) -> tuple[int, int]:
        """Frame index range [i0, i1) of the frames with t_from <= t <= t_to (None: open end)."""
        lo = 0 if t_from is None else int(np.searchsorted(self.times, t_from - 1e-9 * max(1.0, abs(t_from)), "left"))
        hi = self.n_frames if t_to is None else int(np.searchsorted(self.times, t_to + 1e-9 * max(1.0, abs(t_to)), "right"))
        return lo, hi


def _complete_frames(f: h5py.File, names) -> int:
    """Number of frames every named series holds completely (a writer may be appending one)."""
    counts = []
    for name in names:
        group = f[name]
        counts += [group["time"].shape[0], group["value"].shape[0]]
    k = min(counts) if counts else 0
    if k >= 2:  # a resized but unwritten last frame has time 0 (the fill value), not a later time
        t = f[names[0]]["time"][k - 2:k]
        if not t[1] > t[0]:
            k -= 1
    return k


def open_run(run_dir) -> RunInfo:
    """Read run metadata; RunDirError if run_dir is not a granpois run directory."""
    from ..config import from_dict, load, tomllib
    from ..io.h5md import check_schema

    run_dir = Path(run_dir)
    path = run_dir / "run.h5"
    if not run_dir.is_dir():
        raise RunDirError(f"RUN_DIR {run_dir}: no such directory")
    if not path.exists():
        raise RunDirError(f"{run_dir}: not a run directory (no run.h5)")
    try:
        f = h5py.File(path, "r", locking=False)
    except OSError as exc:
        raise RunDirError(f"{path}: cannot be read as HDF5 ({exc})") from None
    with f:
        try:
            check_schema(f, path)
        except ValueError as exc:
            raise RunDirError(str(exc)) from None
        box = f["particles/all/box"]
        dim = int(box.attrs["dimension"])
        edges = np.asarray(read_rows(box["edges"], 0, len(box["edges"]), frames=False), dtype=np.float64)
        walls = tuple(b.decode() if isinstance(b, bytes) else str(b) for b in box.attrs["boundary"])
        walls = tuple(b == "none" for b in walls)
        params = {k: (v.item() if hasattr(v, "item") else v) for k, v in f["parameters"].attrs.items()}
        series = ["particles/all/position", "particles/all/velocity"] + [f"observables/{name}" for name in f["observables"]]
        k = _complete_frames(f, series)
        times = read_rows(f["particles/all/position/time"], 0, k)
        n = int(f["particles/all/position/value"].shape[1])
    if (run_dir / "config.toml").exists():
        config = load(run_dir / "config.toml")
    else:
        config = from_dict(tomllib.loads(params["config_toml"]), source=f"{path}:/parameters/config_toml")
    geometry = str(params.get("geometry", config.geometry))
    return RunInfo(run_dir, path, geometry, dim, n, edges, walls, np.asarray(times, dtype=np.float64), config, params)


@dataclasses.dataclass
class FrameChunk:
    """Frames start <= i < start + len(times) of a run."""

    start: int
    times: np.ndarray  # (k,)
    position: np.ndarray  # (k, N, dim)
    velocity: np.ndarray  # (k, N, dim)
    observables: dict  # name -> (k, ...) values at the same frames


def chunk_frames_for(n: int, dim: int, max_bytes: int = CHUNK_BYTES) -> int:
    """Frames per chunk so that positions + velocities of a chunk take at most max_bytes."""
    return max(1, int(max_bytes // (2 * 8 * n * dim)))


def iter_frames(run: RunInfo, i0: int, i1: int, *, chunk_frames: int | None = None,
                observables: tuple = ()) -> Iterator[FrameChunk]:
    """Yield frames i0 <= i < i1 in chunks of `chunk_frames` (default from CHUNK_BYTES)."""
    k = chunk_frames or chunk_frames_for(run.n, run.dim)
    with h5py.File(run.path, "r", locking=False) as f:
        pos = f["particles/all/position/value"]
        vel = f["particles/all/velocity/value"]
        obs = {name: f["observables"][name]["value"] for name in observables if name in f["observables"]}
        for start in range(i0, i1, k):
            stop = min(start + k, i1)
            yield FrameChunk(start, run.times[start:stop], read_rows(pos, start, stop, run.times),
                             read_rows(vel, start, stop, run.times), {name: read_rows(ds, start, stop, run.times)
                                                                  for name, ds in obs.items()})


def read_observable(run: RunInfo, name: str, i0: int = 0, i1: int | None = None):
    """Times and values of one observable for frames i0 <= i < i1; None if the run has none."""
    with h5py.File(run.path, "r", locking=False) as f:
        group = f["observables"].get(name)
        if group is None:
            return None
        i1 = min(run.n_frames if i1 is None else i1, group["value"].shape[0], group["time"].shape[0])
        return read_rows(group["time"], i0, i1, run.times), read_rows(group["value"], i0, i1, run.times)


def read_at(dataset, indices, times=None) -> np.ndarray:
    """dataset at the frame indices given (a few: one read each), with read_rows' errors."""
    return np.stack([read_rows(dataset, int(i), int(i) + 1, times)[0] for i in indices])


def read_rows(dataset, i0: int, i1: int, times=None, frames: bool = True) -> np.ndarray:
    """dataset[i0:i1] (rows: frames); RunDirError naming the dataset and the frames (and their times,
    if given) it cannot return, e.g. for a checksum mismatch."""
    try:
        return dataset[i0:i1]
    except OSError as exc:
        what = f"{dataset.file.filename}: {describe(exc)} in {dataset.name.lstrip('/')}"
        if not frames:
            raise RunDirError(what) from None
        spans = _spans(damaged_rows(dataset, i0, i1))
        hit = ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in spans)
        if times is not None and spans:
            hit += " (t = " + ", ".join(f"{times[a]:.6g}" if a == b else f"{times[a]:.6g}..{times[b]:.6g}"
                                        for a, b in spans if b < len(times)) + ")"
        raise RunDirError(f"{what}, frames {hit}: damaged on disk; analyse a window without them (--from/--to) "
                          f"or run that range again") from None


def _spans(indices) -> list[tuple[int, int]]:
    """Runs of consecutive sorted integers as (first, last)."""
    spans = []
    for i in indices:
        if spans and i == spans[-1][1] + 1:
            spans[-1] = (spans[-1][0], i)
        else:
            spans.append((i, i))
    return spans
