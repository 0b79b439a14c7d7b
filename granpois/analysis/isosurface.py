"""Iso-surfaces of a 3D density field (the chapter-5 figures of the thesis draw nu = 0.5 nu_max).

`density_field` bins particle positions (one frame or several) into a volume-fraction field nu(x, y, z)
on a regular grid, `run_density_field` does it for the frames of a run directory in a time window;
`isosurface` returns the marching-cubes surface of any 3D field at a level (default
half its maximum) in box coordinates. Marching cubes is scikit-image's (`skimage.measure.marching_cubes`),
an optional dependency (extra `thesis`), imported when called; without it MissingDependency names the
extra. Only numpy is imported at module level.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import ConfigError
from ..optional import SKIMAGE_HINT, require
from . import kinetic
from .binning import default_count


@dataclasses.dataclass(frozen=True)
class Surface:
    """A triangulated iso-surface: vertices (V, 3) in box coordinates, faces (F, 3) vertex indices,
    outward normals (V, 3) (towards lower values), and the level it was drawn at."""

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    level: float


def density_field(position: np.ndarray, edges, bins) -> np.ndarray:
    """Volume fraction per cell, nu = (particles per frame in the cell) v_p / cell volume, of positions
    (frames, N, 3) or (N, 3) in the box [0, edges) cut into `bins` = (nx, ny, nz) cells; spheres of
    diameter 1 (d = 1). Cell (i, j, k) is centred at ((i + 1/2) edges[0]/nx, ...)."""
    pos = np.asarray(position, dtype=np.float64).reshape(-1, 3)
    frames = 1 if np.ndim(position) == 2 else np.shape(position)[0]
    edges = np.asarray(edges, dtype=np.float64)
    counts, _ = np.histogramdd(pos, bins=tuple(int(b) for b in bins), range=[(0.0, e) for e in edges])
    cell = float(np.prod(edges / np.asarray(bins)))
    return counts / frames * kinetic.particle_volume(3) / cell


def run_density_field(run_dir, t_from: float, t_to: float | None = None, bins=None) -> tuple:
    """nu(x, y, z) of the frames of a 3D run with t_from <= t <= t_to (t_to None: the one frame nearest
    t_from), on `bins` cells (default: eq. 2.22 per axis, widths d..2d). Returns (field, spacing, origin)
    with origin = the first cell centre, as `isosurface` takes them. ConfigError for a 2D run or an
    empty window."""
    from .frames import iter_frames, open_run

    run = open_run(run_dir)
    if run.dim != 3:
        raise ConfigError(f"{run.dir}: a {run.dim}D run; iso-surfaces need a 3D density")
    if t_to is None:
        i0 = int(np.argmin(np.abs(run.times - t_from))) if run.n_frames else 0
        i1 = i0 + 1 if run.n_frames else 0
    else:
        i0, i1 = run.window(t_from, t_to)
    if i1 <= i0:
        raise ConfigError(f"{run.dir}: no frame in t = {t_from:g} .. {t_to if t_to is not None else t_from:g}")
    bins = tuple(int(b) for b in bins) if bins is not None else tuple(default_count(float(e)) for e in run.edges)
    total, frames = 0.0, 0
    for chunk in iter_frames(run, i0, i1):
        k = len(chunk.times)
        total = total + density_field(chunk.position, run.edges, bins) * k
        frames += k
    spacing = np.asarray(run.edges, dtype=np.float64) / np.asarray(bins)
    return total / frames, spacing, spacing / 2.0


def isosurface(field: np.ndarray, spacing=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0), fraction: float = 0.5,
               level: float | None = None) -> Surface:
    """The marching-cubes iso-surface of a 3D field sampled at origin + index * spacing (cell centres:
    origin = spacing / 2), at `level` or, if None, at fraction * max(field) (0.5 nu_max). ValueError if
    the field is not 3D or the level is outside its range (no surface); MissingDependency without
    scikit-image. The vertices are linear interpolations along grid edges, so they lie within one
    spacing of the true surface of a smooth field."""
    field = np.asarray(field, dtype=np.float64)
    if field.ndim != 3:
        raise ValueError(f"iso-surface: the field must be 3D, got shape {field.shape}")
    lv = float(fraction * np.nanmax(field)) if level is None else float(level)
    lo, hi = float(np.nanmin(field)), float(np.nanmax(field))
    if not lo < lv < hi:
        raise ValueError(f"iso-surface: level {lv:.6g} is outside the field's range {lo:.6g} .. {hi:.6g}")
    measure = require("skimage.measure", SKIMAGE_HINT)
    verts, faces, normals, _ = measure.marching_cubes(field, level=lv, spacing=tuple(float(s) for s in spacing))
    return Surface(verts + np.asarray(origin, dtype=np.float64), faces, normals, lv)
