"""Particle snapshots of run.h5 frames at chosen times.

2D: the disks to scale (diameter d in data units, matplotlib EllipseCollection), coloured by the speed
|v| or by the fluctuation speed |u| = |v - U|; disks cut by a periodic edge are drawn on both sides.
3D: the three projections x-y, x-z and y-z of the spheres to scale, nearer spheres drawn over farther
ones (snapshot_<t>.png), and the volume fraction in the central slab of each plane as filled
iso-contours (density_<t>.png; slabs and cells as `granpois spectrum` grids them, eq. 2.22, lightly
smoothed over neighbouring cells).

U for the fluctuation is bin's time-averaged mean velocity from fields.csv when it is there (`--fluct
mean`), otherwise this frame's own mean in bins of about 1.5 d across the walls.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._common import LABEL, colorbar, figure, nearest_frames, read_csv, time_tag

COLOUR_LABEL = {"speed": r"$|\mathbf{v}|/\sqrt{gd}$", "fluct": r"$|\mathbf{u}|/\sqrt{gd}$, $\mathbf{u} = \mathbf{v} - \mathbf{U}$"}


def _mean_flow(run, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
    """U at each particle (N, dim): from fields.csv if present, else this frame's bin means."""
    from ..analysis.spectrum import eq222_count

    dim = run.dim
    comps = [f"U{a}" for a in "xyz"[:dim]]
    walled = [a for a in range(dim) if run.walls[a]]
    table = read_csv(run.dir / "fields.csv") if (run.dir / "fields.csv").exists() else {}
    if table and all(c in table for c in comps) and len(table[comps[0]]) > 1:
        if "z" not in table:
            return np.stack([np.interp(pos[:, 1], table["y"], table[c]) for c in comps], axis=1)
        ys, zs = np.unique(table["y"]), np.unique(table["z"])
        iy = np.abs(pos[:, 1:2] - ys[None, :]).argmin(axis=1)
        iz = np.abs(pos[:, 2:3] - zs[None, :]).argmin(axis=1)
        flat = iy * len(zs) + iz
        return np.stack([table[c][flat] for c in comps], axis=1)
    if not walled:
        return np.broadcast_to(vel.mean(axis=0), vel.shape)
    key = np.zeros(len(pos), dtype=np.int64)
    size = 1
    for a in walled:
        n = eq222_count(run.edges[a])
        k = np.clip((pos[:, a] / run.edges[a] * n).astype(np.int64), 0, n - 1)
        key = key * n + k
        size *= n
    count = np.bincount(key, minlength=size)
    sums = np.stack([np.bincount(key, weights=vel[:, a], minlength=size) for a in range(dim)], axis=1)
    return sums[key] / count[key, None]


def _colour(run, pos, vel, colour: str) -> np.ndarray:
    if colour == "fluct":
        vel = vel - _mean_flow(run, pos, vel)
    return np.sqrt((vel**2).sum(axis=1))


def _with_ghosts(xy: np.ndarray, values: np.ndarray, lengths, periodic) -> tuple:
    """Copies of the disks that a periodic edge cuts, on the other side, so that every edge looks whole."""
    parts, vals = [xy], [values]
    for a, (length, per) in enumerate(zip(lengths, periodic)):
        if not per:
            continue
        base, bval = np.concatenate(parts), np.concatenate(vals)
        for sel, shift in ((base[:, a] < 0.5, length), (base[:, a] > length - 0.5, -length)):
            ghost = base[sel].copy()
            ghost[:, a] += shift
            parts.append(ghost)
            vals.append(bval[sel])
    return np.concatenate(parts), np.concatenate(vals)


def _disks(ax, xy: np.ndarray, values: np.ndarray, norm, cmap: str = "viridis"):
    """Disks of diameter d (= 1) centred at xy, in data units: they keep their size whatever the zoom."""
    from matplotlib.collections import EllipseCollection

    n = len(xy)
    coll = EllipseCollection(np.ones(n), np.ones(n), np.zeros(n), units="xy", offsets=xy,
                             offset_transform=ax.transData, cmap=cmap, norm=norm, edgecolors="k", linewidths=0.15)
    coll.set_array(values)
    ax.add_collection(coll)
    return coll


def _frame(ax, lengths, walls):
    """Box limits, walls drawn as thick grey lines."""
    ax.set_xlim(0.0, lengths[0])
    ax.set_ylim(0.0, lengths[1])
    ax.set_aspect("equal")
    if walls[1]:
        for y in (0.0, lengths[1]):
            ax.axhline(y, color="0.3", lw=2.0)
    if walls[0]:
        for x in (0.0, lengths[0]):
            ax.axvline(x, color="0.3", lw=2.0)


def _snapshot_2d(run, pos, vel, t: float, colour: str, out: Path) -> None:
    from matplotlib.colors import Normalize

    values = _colour(run, pos, vel, colour)
    xy, vals = _with_ghosts(pos, values, run.edges, [not w for w in run.walls])
    with figure(out, "snapshot2d") as fig:
        ax = fig.subplots()
        coll = _disks(ax, xy, vals, Normalize(vmin=0.0, vmax=float(values.max()) or 1.0))
        _frame(ax, run.edges, run.walls)
        ax.set_xlabel(LABEL["x"] + (r"  (gravity $\rightarrow$)" if run.config.g > 0 else ""))
        ax.set_ylabel(LABEL["y"])
        ax.set_title(f"{run.geometry}, N = {run.n}, t = {t:.6g}: disks to scale")
        colorbar(fig, coll, ax, COLOUR_LABEL[colour])


PROJECTIONS = (("xy", 0, 1, 2), ("xz", 0, 2, 1), ("yz", 1, 2, 0))


def _snapshot_3d(run, pos, vel, t: float, colour: str, out: Path) -> None:
    from matplotlib.colors import Normalize

    values = _colour(run, pos, vel, colour)
    norm = Normalize(vmin=0.0, vmax=float(values.max()) or 1.0)
    with figure(out, "snapshot3d") as fig:
        L, W, D = run.edges
        axes = fig.subplot_mosaic([["xy", "yz"], ["xz", "yz"]], width_ratios=[L, max(W, 0.35 * L)])
        for name, a1, a2, depth in PROJECTIONS:
            ax = axes[name]
            order = np.argsort(pos[:, depth], kind="stable")  # nearer to the viewer (larger coordinate) on top
            lengths, periodic = (run.edges[a1], run.edges[a2]), (not run.walls[a1], not run.walls[a2])
            xy, vals = _with_ghosts(pos[order][:, [a1, a2]], values[order], lengths, periodic)
            coll = _disks(ax, xy, vals, norm)
            _frame(ax, lengths, (run.walls[a1], run.walls[a2]))
            ax.set_xlabel(LABEL["xyz"[a1]])
            ax.set_ylabel(LABEL["xyz"[a2]])
            ax.set_title(f"projection on ${name[0]}$-${name[1]}$ (seen from $+{'xyz'[depth]}$)")
        colorbar(fig, coll, [axes["xy"], axes["xz"], axes["yz"]], COLOUR_LABEL[colour])
        fig.suptitle(f"{run.geometry}, N = {run.n}, t = {t:.6g}: spheres to scale")


def _smooth(a: np.ndarray, periodic) -> np.ndarray:
    """Two passes of the 1-2-1 kernel per axis (about a Gaussian of one cell); wrapped along periodic axes."""
    for axis, per in enumerate(periodic):
        for _ in range(2):
            pad = [(0, 0), (0, 0)]
            pad[axis] = (1, 1)
            p = np.pad(a, pad, mode="wrap" if per else "edge")
            lo = np.take(p, range(0, a.shape[axis]), axis=axis)
            mid = np.take(p, range(1, a.shape[axis] + 1), axis=axis)
            hi = np.take(p, range(2, a.shape[axis] + 2), axis=axis)
            a = 0.25 * lo + 0.5 * mid + 0.25 * hi
    return a


def _density_3d(run, pos, t: float, out: Path) -> None:
    from ..analysis import spectrum as sp

    layout = sp.make_layout(run.edges, run.walls, run.geometry)
    with figure(out, "density3d") as fig:
        L, W, D = run.edges
        axes = fig.subplot_mosaic([["xy", "yz"], ["xz", "yz"]], width_ratios=[L, max(W, 0.35 * L)])
        for plane in ("xy", "xz", "yz"):
            a1, a2 = sp.PLANE_AXES[plane]
            normal = sp.PLANE_NORMAL[plane]
            centre = 0.5 * sum(layout.span[normal])
            k, s = min(enumerate(layout.slices_of(plane)), key=lambda ks: abs(0.5 * (ks[1].lo + ks[1].hi) - centre))
            counts = sp.deposit(layout, plane, pos[None])[0, k]
            nu = _smooth(counts / layout.cell_volume(plane) * np.pi / 6.0, (not run.walls[a1], not run.walls[a2]))
            e1 = np.linspace(*layout.span[a1], s.cells[0] + 1)
            e2 = np.linspace(*layout.span[a2], s.cells[1] + 1)
            c1, c2 = 0.5 * (e1[1:] + e1[:-1]), 0.5 * (e2[1:] + e2[:-1])
            ax = axes[plane]
            top = max(float(nu.max()), 1e-3)
            levels = np.linspace(0.0, top, 9)
            filled = ax.contourf(c1, c2, nu.T, levels=levels, cmap="magma_r")
            ax.contour(c1, c2, nu.T, levels=levels[1:-1], colors="k", linewidths=0.4)
            ax.set_xlim(0.0, run.edges[a1])
            ax.set_ylim(0.0, run.edges[a2])
            ax.set_aspect("equal")
            ax.set_xlabel(LABEL["xyz"[a1]])
            ax.set_ylabel(LABEL["xyz"[a2]])
            ax.set_title(f"slab ${s.lo:.3g} \\leq {'xyz'[normal]}/d < {s.hi:.3g}$")
            colorbar(fig, filled, ax, r"$\nu$")
        fig.suptitle(f"{run.geometry}, t = {t:.6g}: volume fraction iso-contours in the central slabs")


def draw(run_dir: Path, at=(), colour: str = "speed") -> list:
    """snapshot_<t>.png (and density_<t>.png in 3D) for the frames nearest `at` (default: the last frame)."""
    import h5py

    from ..analysis.frames import open_run, read_at

    run_dir = Path(run_dir)
    if not (run_dir / "run.h5").exists():
        return []
    run = open_run(run_dir)
    if run.n_frames == 0:
        return []
    idx = nearest_frames(run.times, tuple(at) or (np.inf,))
    with h5py.File(run.path, "r", locking=False) as f:
        positions = np.asarray(read_at(f["particles/all/position/value"], idx, run.times), dtype=np.float64)
        velocities = np.asarray(read_at(f["particles/all/velocity/value"], idx, run.times), dtype=np.float64)
    paths = []
    for j, i in enumerate(idx):
        t = float(run.times[i])
        out = run_dir / f"snapshot_{time_tag(t)}.png"
        if run.dim == 2:
            _snapshot_2d(run, positions[j], velocities[j], t, colour, out)
            paths.append(out)
        else:
            _snapshot_3d(run, positions[j], velocities[j], t, colour, out)
            dens = run_dir / f"density_{time_tag(t)}.png"
            _density_3d(run, positions[j], t, dens)
            paths += [out, dens]
    return paths
