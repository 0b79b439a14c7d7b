"""`granpois export`: a run's frames in the formats particle viewers read (OVITO, ASE, HOOMD-blue, freud).

Extended XYZ (`xyz`, text, no extra dependency): one block per frame,

    N
    Lattice="L 0 0 0 W 0 0 0 D" Origin="0 0 0" pbc="T F F" Properties=species:S:1:pos:R:3:velo:R:3:radius:R:1:id:I:1:map_shift:I:3 Time=t Step=s ...
    G x y z vx vy vz 0.5 id ix iy iz

with positions wrapped into the box [0, L) x [0, W) (x [0, D)) as run.h5 stores them, velocities, the
radius d/2 (OVITO reads `radius` into its Radius property, so disks and spheres are drawn to scale),
the particle index and the periodic image counts (`map_shift`, OVITO's Periodic Image: unwrapped =
pos + map_shift * edges). `pbc` is T along periodic axes and F across walls. A 2D run is written
with z = 0 in a cell one diameter thick (Origin z = -0.5, pbc z = F).

GSD (`gsd`, binary, needs the `gsd` package: extra `export`): the HOOMD schema, one frame per run
frame. HOOMD boxes are centred on the origin and periodic along every axis, so positions are
shifted by -edges/2 (stored in log `granpois/shift`: run positions = GSD positions + shift) and the
true periodicity is in log `granpois/periodic` (1 periodic, 0 walls per axis); `configuration/step`
is the event count, log `granpois/time` the simulation time. 2D runs have Lz = 0 and dimensions = 2
(HOOMD's 2D convention). Positions are float32, as GSD stores them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import ConfigError, RunDirError
from .io.files import replacing
from .optional import GSD_HINT, require

FORMATS = ("xyz", "gsd")
RADIUS = 0.5  # d / 2
XYZ_PROPERTIES = "species:S:1:pos:R:3:velo:R:3:radius:R:1:id:I:1:map_shift:I:3"
SPECIES = "G"  # one kind of grain; OVITO shows it as particle type "G"


def frame_indices(run, every: int = 1, t_from: float | None = None, t_to: float | None = None) -> np.ndarray:
    """Indices of the frames to export: t_from <= t <= t_to, every `every`-th from the first of them."""
    if every < 1:
        raise ConfigError(f"--every {every}: must be >= 1")
    if t_from is not None and t_to is not None and t_from > t_to:
        raise ConfigError(f"--from {t_from:g} --to {t_to:g}: the window ends before it starts")
    if run.n_frames == 0:
        raise RunDirError(f"{run.path}: the run has no frames yet (nothing to export)")
    i0, i1 = run.window(t_from, t_to)
    if i1 <= i0:
        raise ConfigError(f"--from/--to: no frames in the window; frames cover t = {run.times[0]:.6g} .. "
                          f"{run.times[-1]:.6g}")
    return np.arange(i0, i1, every)


def _frames(run, indices: np.ndarray, chunk: int):
    """Yield (time, step, position, velocity, image) per frame, reading `chunk` frames at a time
    (`indices` evenly spaced, as frame_indices makes them, so each chunk is one strided slice)."""
    import h5py

    from .analysis.frames import read_at

    def read(dataset, sel):
        try:
            return dataset[sel]
        except OSError:  # read frame by frame for the error naming the first damaged one
            return read_at(dataset, range(sel.start, sel.stop, sel.step), run.times)

    with h5py.File(run.path, "r", locking=False) as f:
        part = f["particles/all"]
        has_image = "image" in part
        for start in range(0, len(indices), chunk):
            idx = indices[start:start + chunk]
            sel = slice(int(idx[0]), int(idx[-1]) + 1, int(idx[1] - idx[0]) if len(idx) > 1 else 1)
            pos = read(part["position/value"], sel)
            vel = read(part["velocity/value"], sel)
            steps = read(part["position/step"], sel)
            img = read(part["image/value"], sel) if has_image else np.zeros(pos.shape, dtype=np.int32)
            for j, i in enumerate(idx):
                yield float(run.times[i]), int(steps[j]), pos[j], vel[j], img[j]


def _to3(a: np.ndarray) -> np.ndarray:
    """(N, dim) -> (N, 3), z = 0 in 2D."""
    return a if a.shape[1] == 3 else np.hstack([a, np.zeros((a.shape[0], 3 - a.shape[1]), dtype=a.dtype)])


def xyz_header(run, time: float, step: int) -> str:
    """The extended-XYZ comment line of one frame."""
    edges = list(run.edges) + ([1.0] if run.dim == 2 else [])
    periodic = [not w for w in run.walls] + ([False] if run.dim == 2 else [])
    origin = [0.0, 0.0, -RADIUS if run.dim == 2 else 0.0]
    lattice = " ".join(f"{edges[i] if i == j else 0.0:.17g}" for i in range(3) for j in range(3))
    return (f'Lattice="{lattice}" Origin="{" ".join(f"{o:.17g}" for o in origin)}" '
            f'pbc="{" ".join("T" if p else "F" for p in periodic)}" Properties={XYZ_PROPERTIES} '
            f'Time={time:.17g} Step={step} dimension={run.dim} geometry={run.geometry} units="d=m=g=1"')


def _write_xyz(run, indices, path: Path, chunk: int) -> int:
    n = 0
    ids = np.arange(run.n)
    row = f"{SPECIES} %.10g %.10g %.10g %.10g %.10g %.10g {RADIUS:g} %d %d %d %d\n"
    with open(path, "w") as fh:
        for t, step, pos, vel, img in _frames(run, indices, chunk):
            fh.write(f"{run.n}\n{xyz_header(run, t, step)}\n")
            table = np.column_stack([_to3(pos), _to3(vel)]).tolist()
            image = _to3(img).tolist()
            fh.write("".join(row % (*r, i, *m) for r, i, m in zip(table, ids.tolist(), image)))
            n += 1
    return n


def _write_gsd(run, indices, path: Path, chunk: int) -> int:
    require("gsd", GSD_HINT)
    hoomd = require("gsd.hoomd", GSD_HINT)

    edges3 = np.array(list(run.edges) + ([0.0] if run.dim == 2 else []), dtype=np.float64)
    shift = edges3 / 2.0
    n = 0
    with hoomd.open(str(path), mode="w") as traj:
        for t, step, pos, vel, img in _frames(run, indices, chunk):
            frame = hoomd.Frame()
            frame.configuration.step = step
            frame.configuration.dimensions = run.dim
            frame.configuration.box = [*edges3, 0.0, 0.0, 0.0]
            frame.particles.N = run.n
            frame.particles.types = ["disk" if run.dim == 2 else "sphere"]
            frame.particles.typeid = np.zeros(run.n, dtype=np.uint32)
            frame.particles.position = (_to3(pos) - shift).astype(np.float32)
            frame.particles.velocity = _to3(vel).astype(np.float32)
            frame.particles.image = _to3(img).astype(np.int32)
            frame.particles.diameter = np.full(run.n, 2 * RADIUS, dtype=np.float32)
            frame.log = {"granpois/time": np.array([t], dtype=np.float64),
                         "granpois/shift": shift.astype(np.float64),
                         "granpois/periodic": np.array([not w for w in run.walls] + ([0] if run.dim == 2 else []),
                                                       dtype=np.uint8)}
            traj.append(frame)
            n += 1
    return n


def export(run_dir, fmt: str, *, every: int = 1, t_from: float | None = None, t_to: float | None = None,
           out: Path | None = None) -> tuple:
    """Write the chosen frames of run_dir as `fmt` (xyz or gsd); returns (path, frames written).

    The file is written under a temporary name and renamed when complete, so a failed export leaves
    no partial file behind.
    """
    from .analysis.frames import chunk_frames_for, open_run

    if fmt not in FORMATS:
        raise ConfigError(f"--format {fmt!r}: one of {', '.join(FORMATS)}")
    if fmt == "gsd":
        require("gsd.hoomd", GSD_HINT)  # before reading anything
    run = open_run(run_dir)
    indices = frame_indices(run, every, t_from, t_to)
    path = Path(out) if out is not None else run.dir / f"frames.{fmt}"
    if path.parent and not path.parent.is_dir():
        raise ConfigError(f"--out {path}: no such directory {path.parent}")
    chunk = chunk_frames_for(run.n, run.dim)
    with replacing(path) as tmp:
        n = (_write_xyz if fmt == "xyz" else _write_gsd)(run, indices, tmp, chunk)
    return path, n
