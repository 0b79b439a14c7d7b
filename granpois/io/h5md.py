"""run.h5: frames and observables in the H5MD layout, appended one frame at a time.

Layout: /h5md (version, creator), /particles/all/{position,velocity,image}/{step,time,value} with
value shaped (frames, N, dim), /particles/all/box (dimension, boundary per axis, edges),
/observables/<name>/{step,time,value}, /parameters (config TOML, hash, seed, version as attributes).
The file is opened for each write and closed again, so a killed run leaves it consistent up to the
last complete frame; `truncate_after` drops frames newer than the checkpoint a resume starts from.
HDF5 file locking is off for the writer: a researcher reading run.h5 during a run must not make the
run fail to open its own file (readers may see the frame being appended as incomplete).
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from .. import __version__

SCHEMA = "granpois-run"
SCHEMA_VERSION = 1
PARTICLE_GROUPS = ("position", "velocity", "image")


def _series(parent: h5py.Group, name: str, shape: tuple, dtype) -> None:
    """An H5MD time-dependent element: step, time and value, all growing along the first axis."""
    group = parent.create_group(name)
    group.create_dataset("step", shape=(0,), maxshape=(None,), dtype=np.int64, chunks=(1024,))
    group.create_dataset("time", shape=(0,), maxshape=(None,), dtype=np.float64, chunks=(1024,))
    chunks = (1,) + shape if shape and int(np.prod(shape)) > 64 else (256,) + shape
    group.create_dataset("value", shape=(0,) + shape, maxshape=(None,) + shape, dtype=dtype, chunks=chunks)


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
        box.create_dataset("edges", data=np.asarray(edges, dtype=np.float64))
        _series(part, "position", (n, dim), np.float64)
        _series(part, "velocity", (n, dim), np.float64)
        _series(part, "image", (n, dim), np.int32)
        obs = f.create_group("observables")
        for name, (shape, dtype) in observables.items():
            _series(obs, name, tuple(shape), dtype)
        params = f.create_group("parameters")
        for key, value in parameters.items():
            params.attrs[key] = value


def _append(group: h5py.Group, step: int, time: float, value) -> None:
    k = group["time"].shape[0]
    for name in ("step", "time", "value"):
        group[name].resize(k + 1, axis=0)
    group["step"][k] = step
    group["time"][k] = time
    group["value"][k] = value


def append_frame(path: Path, step: int, time: float, particles: dict, observables: dict) -> None:
    """Append one frame: particles maps position/velocity/image -> (N, dim) arrays."""
    with h5py.File(path, "a", locking=False) as f:
        for name, value in particles.items():
            _append(f["particles/all"][name], step, time, value)
        for name, value in observables.items():
            _append(f["observables"][name], step, time, value)


def truncate_after(path: Path, time: float) -> int:
    """Drop frames and observable samples later than `time`; returns how many frames were dropped."""
    with h5py.File(path, "a", locking=False) as f:
        dropped = 0
        groups = [f["particles/all"][name] for name in PARTICLE_GROUPS]
        groups += [f["observables"][name] for name in f["observables"]]
        for group in groups:
            times = group["time"][()]
            keep = int(np.searchsorted(times, time, side="right"))
            if keep < len(times):
                dropped = max(dropped, len(times) - keep)
                for name in ("step", "time", "value"):
                    group[name].resize(keep, axis=0)
        return dropped


def check_schema(f: h5py.File, path) -> None:
    if f.get("h5md") is None or f["h5md"].attrs.get("schema") != SCHEMA:
        raise ValueError(f"{path}: not a granpois run file (no /h5md schema {SCHEMA!r})")
