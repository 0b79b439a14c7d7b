"""LAMMPS frames written as a granpois run directory, so that `granpois bin` (profiles.compute) reads them.

The run file keeps granpois' schema: /h5md, /parameters and /particles/all/box are copied from a
granpois run of the same config (the template), then the LAMMPS frames go into
/particles/all/{position,velocity} and their kinetic energy into /observables/kinetic_energy.
The engine's counters (pair_collisions, path_length, ...) have no LAMMPS counterpart and are left
out; `granpois bin` then reports the measured mean free paths as nan and everything else as usual.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np


def write_run(template_dir, out_dir, times, positions, velocities, creator: str) -> Path:
    """out_dir/run.h5 (+ config.toml) holding frames (times (k,), positions and velocities (k, N, dim))."""
    import h5py

    template_dir, out_dir = Path(template_dir), Path(out_dir)
    if out_dir.exists():
        shutil.rmtree(out_dir)
    out_dir.mkdir(parents=True)
    shutil.copy(template_dir / "config.toml", out_dir / "config.toml")
    times = np.asarray(times, dtype=np.float64)
    pos, vel = np.asarray(positions, dtype=np.float64), np.asarray(velocities, dtype=np.float64)
    steps = np.arange(len(times), dtype=np.int64)
    with h5py.File(template_dir / "run.h5", "r") as src, h5py.File(out_dir / "run.h5", "w") as dst:
        for name in ("h5md", "parameters"):
            src.copy(src[name], dst, name)
        dst["h5md/creator"].attrs["name"] = creator
        dst.create_group("particles/all")
        src.copy(src["particles/all/box"], dst["particles/all"], "box")
        for name, value in (("particles/all/position", pos), ("particles/all/velocity", vel),
                            ("observables/kinetic_energy", 0.5 * (vel * vel).sum(axis=(1, 2)))):
            g = dst.create_group(name)
            g["step"], g["time"], g["value"] = steps, times, value
    return out_dir
