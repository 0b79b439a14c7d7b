"""Iso-surfaces of a 3D density field (the chapter-5 figures of the thesis draw nu = 0.5 nu_max).

`density_field` bins particle positions (one frame or several) into a volume-fraction field nu(x, y, z)
on a regular grid; `isosurface` returns the marching-cubes surface of any 3D field at a level (default
half its maximum) in box coordinates. Marching cubes is scikit-image's (`skimage.measure.marching_cubes`),
an optional dependency (extra `thesis`), imported when called; without it MissingDependency names the
extra. Only numpy is imported at module level.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..optional import SKIMAGE_HINT, require
from . import kinetic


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
