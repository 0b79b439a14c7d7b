"""Slow, obviously correct references for the engine's fast paths (plain numpy, no numba).

The engine predicts with cells, a calendar, delayed updates and cancellation-free roots; here every
particle is projected to one common time and every pair and every wall is tried, with the textbook
quadratic formula. Shapes: r, v (N, dim); box (dim,); walls (dim,) bool.

Physics used (validation-anchors §0): both partners of a pair feel the same g, so relative motion is
straight and pair times solve |dr + dv t|^2 = 1; walls are parallel to g (along x), so wall times are
linear in the wall-normal coordinate.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from granpois.engine import codes

PAIR, WALL = codes.PAIR, codes.WALL


def project(system, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Every particle's free flight from its local time to t: (r, v), both (N, dim); r not wrapped.

    r = r0 + v0 dt + g dt^2/2 x, v = v0 + g dt x, dt = t - tloc (read straight from the P table, then
    moved from the simulation frame to the lab).
    Rows are in original particle order (row k = particle k of the initial state, the ids of the
    event log), whatever order the engine stores them in (slot s holds particle pid[s]).
    """
    dim = system.dim
    g = float(system.params[codes.P_G])
    P = np.empty_like(system.P)
    P[system.pid] = system.P
    dt = t - P[:, codes.TLOC]
    r = P[:, :dim] + P[:, codes.VX:codes.VX + dim] * dt[:, None]
    v = P[:, codes.VX:codes.VX + dim].copy()
    offset, wraps, u = system.frame_at(t)  # the engine's co-moving frame -> the lab
    r[:, 0] += 0.5 * g * dt * dt + offset + wraps * system.box[0]
    v[:, 0] += g * dt + u
    return r, v


def minimum_image(d: np.ndarray, box: np.ndarray, walls: np.ndarray) -> np.ndarray:
    """Separation vectors d (..., dim) folded into [-L/2, L/2] along the periodic axes."""
    d = d.copy()
    for a in range(d.shape[-1]):
        if not walls[a]:
            d[..., a] -= box[a] * np.round(d[..., a] / box[a])
    return d


def pair_times_textbook(dr: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """Time until |dr + dv t| = 1 for arrays of pairs (M, dim); inf if never. Textbook formula.

    Contact or overlap while approaching (|dr| <= 1, dr.dv < 0) collides now (t = 0); receding,
    parallel or missing pairs never collide.
    """
    a = np.einsum("ij,ij->i", dv, dv)
    b = np.einsum("ij,ij->i", dr, dv)
    c = np.einsum("ij,ij->i", dr, dr) - 1.0
    t = np.full(len(dr), np.inf)
    approaching = b < 0.0
    now = approaching & (c <= 0.0)
    t[now] = 0.0
    disc = b * b - a * c
    hit = approaching & (c > 0.0) & (disc > 0.0)
    t[hit] = (-b[hit] - np.sqrt(disc[hit])) / a[hit]
    return t


def wall_times(r: np.ndarray, v: np.ndarray, box: np.ndarray, walls: np.ndarray):
    """Wall events of every particle: (times (N, dim, 2), codes (dim, 2)); inf along periodic axes.

    A centre meets the wall at 0 at y = 1/2 and the wall at W at y = W - 1/2; code = 2*axis + side.
    """
    n, dim = r.shape
    t = np.full((n, dim, 2), np.inf)
    code = np.array([[2 * a, 2 * a + 1] for a in range(dim)])
    for a in range(dim):
        if not walls[a]:
            continue
        down, up = v[:, a] < 0.0, v[:, a] > 0.0
        t[down, a, 0] = np.maximum(0.0, (r[down, a] - 0.5) / -v[down, a])
        t[up, a, 1] = np.maximum(0.0, (box[a] - 0.5 - r[up, a]) / v[up, a])
    return t, code


def collision_candidates(r: np.ndarray, v: np.ndarray, box, walls, window: float = 0.0) -> list[tuple]:
    """All collisions (dt, kind, i, j) with dt <= dt_min + window, earliest first, for synchronized
    positions r (N, dim) and velocities v (N, dim). kind PAIR: i < j particles; kind WALL: j = 2*axis+side.

    Pairs are tried in the minimum image and, when some pair could travel far enough before dt_min,
    in the neighbouring images along periodic axes too (pairs that travel up to a box length to meet
    are still found); then all walls.
    """
    box = np.asarray(box, dtype=np.float64)
    walls = np.asarray(walls, dtype=bool)
    n, dim = r.shape
    ii, jj = np.triu_indices(n, 1)
    dr0 = minimum_image(r[ii] - r[jj], box, walls)
    dv = v[ii] - v[jj]
    best = pair_times_textbook(dr0, dv)
    tw, code = wall_times(r, v, box, walls)
    dt_min = min(best.min(initial=np.inf), tw.min(initial=np.inf))
    # A contact through another image needs |dv_a| t >= L_a/2 - 1 along some periodic axis a (the
    # minimum image has |dr_a| <= L_a/2): only when some pair could travel that far in time do the
    # neighbouring images have to be tried.
    reach = np.sqrt(np.einsum("ij,ij->i", dv, dv)).max(initial=0.0) * (dt_min + window)
    periodic = [a for a in range(dim) if not walls[a]]
    if periodic and not reach < min(box[a] / 2 - 1.0 for a in periodic):
        shifts = [(-1, 0, 1) if not walls[a] else (0,) for a in range(dim)]
        for s in itertools.product(*shifts):
            best = np.minimum(best, pair_times_textbook(dr0 + np.array(s) * box, dv))
        dt_min = min(best.min(initial=np.inf), tw.min(initial=np.inf))
    if not math.isfinite(dt_min):
        return []
    limit = dt_min + window
    events = [(float(best[k]), PAIR, int(ii[k]), int(jj[k])) for k in np.flatnonzero(best <= limit)]
    for p, a, side in zip(*np.nonzero(tw <= limit)):
        events.append((float(tw[p, a, side]), WALL, int(p), int(code[a, side])))
    return sorted(events)


def next_collision(r: np.ndarray, v: np.ndarray, box, walls) -> tuple | None:
    """The earliest collision (dt, kind, i, j) of synchronized r, v (N, dim), or None if none ever."""
    events = collision_candidates(r, v, box, walls)
    return events[0] if events else None


def system_candidates(system, window: float = 0.0) -> list[tuple]:
    """collision_candidates of an engine System projected to its current time; times are absolute."""
    t = system.t
    r, v = project(system, t)
    dim = system.dim
    return [(t + dt, kind, i, j)
            for dt, kind, i, j in collision_candidates(r, v, system.box[:dim], system.walls[:dim], window)]


def all_pair_distances(r: np.ndarray, box, walls) -> np.ndarray:
    """Minimum-image distances of all pairs i < j, (N(N-1)/2,)."""
    ii, jj = np.triu_indices(len(r), 1)
    d = minimum_image(r[ii] - r[jj], np.asarray(box, dtype=np.float64), np.asarray(walls, dtype=bool))
    return np.sqrt(np.einsum("ij,ij->i", d, d))
