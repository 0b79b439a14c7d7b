"""Prediction: "when is particle i's next event?" -- no side effects on the dynamics.

A particle's next event is the earliest of: a collision with a particle in the 3^dim neighbouring
cells, a wall collision (only for particles in a cell next to a wall), and leaving its cell.
Only the particle's own event row `ev[i]` is written; the caller updates the calendar.
"""

import math

from .codes import (CROSS, EV_C2PARTNER, EV_C2PCOUNT, EV_CPARTNER, EV_CPCOUNT, EV_KIND, EV_PARTNER, EV_PCOUNT, NONE,
                    P_G, PAIR, RESCAN, TLOC, VX, VY, VZ, WALL, X, Y, Z)
from .jit import inlined, kernel, prefetch, stack_floats, stack_ints
from .roots import linear_crossing, pair_time, parabolic_crossing, wall_time

INF = math.inf
SCAN_BATCH = 64  # neighbours collected before their pair times are computed (stack space: 8 bytes each)
REL_SIZE = 6 * SCAN_BATCH  # their relative positions and velocities (see _earliest_of)
SHIFT_SIZE = 3 * SCAN_BATCH  # their periodic image shifts, at the box's faces (see _scan)
# from here on the state outgrows the caches: the prefetching scan and the loop's prefetch one event
# ahead (loop._prefetch_ahead) take over (docs/engine.md)
BEYOND_CACHE_N = 32768
GATHER, PREFETCH = 1, 2  # modes of _scan_interior


@inlined
def _scan_mode(n, dim):
    """How `_scan_interior` walks the cells for n particles in dim dimensions."""
    if n >= BEYOND_CACHE_N or dim == 2:
        return PREFETCH
    return GATHER


@kernel
def state_at(P, i, t, g):
    """Position and velocity of particle i at time t >= its local time (free flight, g along +x)."""
    dt = t - P[i, TLOC]
    vx = P[i, VX]
    return (P[i, X] + dt * (vx + 0.5 * g * dt), P[i, Y] + dt * P[i, VY], P[i, Z] + dt * P[i, VZ],
            vx + g * dt, P[i, VY], P[i, VZ])


@inlined
def _axis_event(i, a, r, v, cellc, box, ncell, cellw, walls, g):
    """Earliest wall or cell-crossing event of particle i along axis a: (time from now, kind, code)."""
    c = cellc[i, a]
    lo = c * cellw[a]
    hi = lo + cellw[a]
    if walls[a]:
        best, kind, code = INF, NONE, -1
        first, last = c == 0, c == ncell[a] - 1
        if first or last:
            tw, side = wall_time(r, v, 0.5 if first else -INF, box[a] - 0.5 if last else INF)
            best, kind, code = tw, WALL, 2 * a + side
        tc, up = linear_crossing(r, v, -INF if first else lo, INF if last else hi)
        if tc < best:
            best, kind, code = tc, CROSS, 2 * a + up
        return best, kind, code
    if a == 0 and g > 0.0:
        tc, up = parabolic_crossing(r, v, g, lo, hi)
    else:
        tc, up = linear_crossing(r, v, lo, hi)
    return tc, CROSS, 2 * a + up


@inlined
def _top_two(best, partner, tk, k):
    """(best, partner, second, partner2) once a candidate at tk (known to beat the second) is in."""
    if tk < best:
        return tk, k, best, partner
    return best, partner, tk, k


@inlined
def _scan(i, t, x, y, z, vx, vy, vz, p, cells, geo, g, layer):
    """The two earliest pair collisions of i with the particles of its neighbour cells:
    (time, partner, second time, second partner).

    layer = -1 scans the whole 3^dim block; layer = 2*axis + dir scans only the far layer of the block
    that a crossing along `axis` (dir 1: up, 0: down) brought into the neighbourhood. Neighbour
    cells and their periodic image shifts come from the wrap tables (see cells.wrap_tables), so the
    scan has no boundary branches. At the box's faces the neighbours are collected with their
    shifts and merged like the interior's (`_merge_batch`).
    """
    P, cellc, chead, cnext = p.P, p.cellc, cells.chead, cells.cnext
    ncell, wrap_cell, wrap_shift, dim = geo.ncell, geo.wrap_cell, geo.wrap_shift, geo.dim
    lo0, hi0, lo1, hi1, lo2, hi2 = 0, 2, 0, 2, 0, 2  # offsets -1..1, shifted by one to index the tables
    if dim == 2:
        lo2, hi2 = 1, 1
    if layer >= 0:
        o = 2 if layer & 1 else 0
        a = layer >> 1
        if a == 0:
            lo0, hi0 = o, o
        elif a == 1:
            lo1, hi1 = o, o
        else:
            lo2, hi2 = o, o
    n0, n1 = ncell[0], ncell[1]
    c0, c1, c2 = cellc[i, 0], cellc[i, 1], cellc[i, 2]
    if 0 < c0 < n0 - 1 and 0 < c1 < n1 - 1 and (dim == 2 or 0 < c2 < ncell[2] - 1):
        corner = c0 - 1 + n0 * (c1 - 1 + n1 * (c2 - 1))
        return _scan_interior(i, t, x, y, z, vx, vy, vz, P, corner, chead, cnext, n0, n1, lo0, hi0, lo1, hi1, lo2,
                              hi2, g, _scan_mode(P.shape[0], dim))
    best, partner, second, partner2 = INF, -1, INF, -1
    found = stack_ints(SCAN_BATCH)
    shift = stack_floats(SHIFT_SIZE)  # each one's image shift: one row of SCAN_BATCH per axis
    b = SCAN_BATCH
    m = 0
    for oz in range(lo2, hi2 + 1):
        cz = wrap_cell[2, c2 + oz]
        if cz < 0:
            continue  # beyond a wall
        sz = wrap_shift[2, c2 + oz]
        for oy in range(lo1, hi1 + 1):
            cy = wrap_cell[1, c1 + oy]
            if cy < 0:
                continue
            sy = wrap_shift[1, c1 + oy]
            row = n0 * (cy + n1 * cz)
            for ox in range(lo0, hi0 + 1):
                k = chead[wrap_cell[0, c0 + ox] + row]
                sx = wrap_shift[0, c0 + ox]
                while k >= 0:
                    if k != i:
                        found[m], shift[m], shift[m + b], shift[m + 2 * b] = k, sx, sy, sz
                        m += 1
                        if m == SCAN_BATCH:
                            best, partner, second, partner2 = _merge_batch(t, x, y, z, vx, vy, vz, P, found, shift,
                                                                           True, m, best, partner, second, partner2,
                                                                           g)
                            m = 0
                    k = cnext[k]
    if m < 4:
        for q in range(m):
            best, partner, second, partner2 = _consider(found[q], t, x, y, z, vx, vy, vz, shift[q], shift[q + b],
                                                        shift[q + 2 * b], P, g, best, partner, second, partner2)
        return best, partner, second, partner2
    return _merge_batch(t, x, y, z, vx, vy, vz, P, found, shift, True, m, best, partner, second, partner2, g)


@inlined
def _scan_interior(i, t, x, y, z, vx, vy, vz, P, corner, chead, cnext, n0, n1, lo0, hi0, lo1, hi1, lo2, hi2, g,
                   mode):
    """`_scan` for a cell away from the box's faces: the neighbour cells by plain index arithmetic
    from the block's lowest cell `corner`, no image shifts (one dependent load less per cell).

    mode (see _scan_mode): both walk the lists first, collecting the neighbours in batches, and then
    compute the pair times (`_earliest_of`). PREFETCH (beyond the caches, and 2D) starts the load of
    each one's row as it is found; GATHER (in cache, 3D) takes each cell's head without a branch
    (stored always, counted if it is a particle other than i), so only a second member takes one.
    Why each mode where: docs/engine.md."""
    best, partner, second, partner2 = INF, -1, INF, -1
    found = stack_ints(SCAN_BATCH)
    m = 0
    for oz in range(lo2, hi2 + 1):
        for oy in range(lo1, hi1 + 1):
            row = corner + n0 * (oy + n1 * oz)
            for ox in range(lo0, hi0 + 1):
                k = chead[row + ox]
                if mode == PREFETCH:
                    while k >= 0:
                        if k != i:
                            prefetch(P, k)
                            m, best, partner, second, partner2 = _collect(k, 1, t, x, y, z, vx, vy, vz, P, found, m,
                                                                          best, partner, second, partner2, g)
                        k = cnext[k]
                    continue
                # GATHER: the head without a branch, collected always and kept if a particle other than i
                m, best, partner, second, partner2 = _collect(max(k, 0), (k >= 0) & (k != i), t, x, y, z, vx, vy, vz,
                                                              P, found, m, best, partner, second, partner2, g)
                nxt = cnext[max(k, 0)]
                k = nxt if k >= 0 else -1
                while k >= 0:  # a second member (rare in 3D): this branch is mostly not taken
                    m, best, partner, second, partner2 = _collect(k, k != i, t, x, y, z, vx, vy, vz, P, found, m, best,
                                                                  partner, second, partner2, g)
                    k = cnext[k]
    return _earliest_of(t, x, y, z, vx, vy, vz, P, found, m, best, partner, second, partner2, g)


@inlined
def _collect(k, keep, t, x, y, z, vx, vy, vz, P, found, m, best, partner, second, partner2, g):
    """Put k into the batch found[m] (counted only if keep); a full batch is merged and emptied."""
    found[m] = k
    m += keep
    if m == SCAN_BATCH:
        best, partner, second, partner2 = _earliest_of(t, x, y, z, vx, vy, vz, P, found, m, best, partner, second,
                                                       partner2, g)
        m = 0
    return m, best, partner, second, partner2


@inlined
def _earliest_of(t, x, y, z, vx, vy, vz, P, found, m, best, partner, second, partner2, g):
    """Merge the pair collisions with found[:m] into the two earliest so far, in the order found:
    one by one below a vector's 4 lanes, else by `_merge_batch`."""
    if m < 4:
        for q in range(m):
            best, partner, second, partner2 = _consider(found[q], t, x, y, z, vx, vy, vz, 0.0, 0.0, 0.0, P, g,
                                                        best, partner, second, partner2)
        return best, partner, second, partner2
    unshifted = stack_floats(SHIFT_SIZE)  # never read: away from the box's faces there are no image shifts
    return _merge_batch(t, x, y, z, vx, vy, vz, P, found, unshifted, False, m, best, partner, second, partner2, g)


@kernel
def _merge_batch(t, x, y, z, vx, vy, vz, P, found, shift, shifted, m, best, partner, second, partner2, g):
    """`_earliest_of` for a batch: the neighbours' states relative to i are first copied into
    columns (the gather), then all their pair times are computed in one loop without branches,
    which LLVM vectorises (4 lanes of sqrt and division at once; the batch is padded with pairs
    that miss), and merged last, in the order found. IEEE sqrt and division are exact in every
    lane, so the times, and the trajectory, are those of the loop one by one. A call, not inlined
    (docs/engine.md)."""
    b = SCAN_BATCH
    rel = stack_floats(REL_SIZE)  # one row of SCAN_BATCH per component: x, y, z, vx, vy, vz
    for q in range(m):
        xk, yk, zk, vxk, vyk, vzk = state_at(P, found[q], t, g)
        rel[q], rel[q + b], rel[q + 2 * b] = x - xk, y - yk, z - zk
        rel[q + 3 * b], rel[q + 4 * b], rel[q + 5 * b] = vx - vxk, vy - vyk, vz - vzk
    if shifted:  # the periodic images of a block at the box's faces, as `_consider` takes them
        for row in range(0, 3 * b, b):
            for q in range(row, row + m):
                rel[q] -= shift[q]
    padded = (m + 7) & ~7  # whole vectors of the unrolled loop; a pair 2 apart at rest never collides
    for q in range(m, padded):
        rel[q] = 2.0
        for row in range(b, 6 * b, b):
            rel[row + q] = 0.0
    tk = stack_floats(SCAN_BATCH)
    for q in range(padded):
        tk[q] = t + pair_time(rel[q], rel[q + b], rel[q + 2 * b], rel[q + 3 * b], rel[q + 4 * b], rel[q + 5 * b])
    for q in range(m):
        if tk[q] < second:
            best, partner, second, partner2 = _top_two(best, partner, tk[q], found[q])
    return best, partner, second, partner2


@kernel
def _consider(k, t, x, y, z, vx, vy, vz, sx, sy, sz, P, g, best, partner, second, partner2):
    """Merge the pair collision of (x, v) at time t with particle k, seen shifted by the periodic image
    shift (sx, sy, sz), into the two earliest so far (x - xk - 0.0 compiles to x - xk). A `kernel`,
    not `inlined`: as fast, and a shorter cold compile."""
    xk, yk, zk, vxk, vyk, vzk = state_at(P, k, t, g)
    tk = t + pair_time(x - xk - sx, y - yk - sy, z - zk - sz, vx - vxk, vy - vyk, vz - vzk)
    if tk < second:
        return _top_two(best, partner, tk, k)
    return best, partner, second, partner2


@inlined
def _set_candidate(i, rank, tk, k, ev, cand_t, ncoll):
    """i's best (rank 0) or runner-up (rank 1) pair candidate: time, partner and its collision count."""
    cand_t[i, rank] = tk
    ev[i, EV_CPARTNER + 2 * rank] = k
    ev[i, EV_CPCOUNT + 2 * rank] = ncoll[k] if k >= 0 else 0


@inlined
def _merge_layer(i, tp, kp, tq, kq, ev, cand_t, ncoll):
    """Merge the two earliest collisions in a crossing's new layer into i's two candidates.

    The best candidate is valid (checked by the caller). The runner-up may not be (its partner may
    have collided since), and that is checked only when it is used: an invalid runner-up is kept only
    if it is earlier than the layer's best, and then it is found invalid and a scan follows; if the
    layer's best is earlier, it is the true runner-up, since every other old candidate was later.
    """
    if tp < cand_t[i, 0]:
        if cand_t[i, 0] < tq:  # the old best becomes the runner-up
            cand_t[i, 1], ev[i, EV_C2PARTNER], ev[i, EV_C2PCOUNT] = cand_t[i, 0], ev[i, EV_CPARTNER], ev[i, EV_CPCOUNT]
        else:
            _set_candidate(i, 1, tq, kq, ev, cand_t, ncoll)
        _set_candidate(i, 0, tp, kp, ev, cand_t, ncoll)
    elif tp < cand_t[i, 1]:
        _set_candidate(i, 1, tp, kp, ev, cand_t, ncoll)


@inlined
def _drop_best(i, t, ev, cand_t, ncoll):
    """i's best candidate's partner has collided since: the runner-up takes its place. Any pair whose
    partner has moved since i's scans was predicted by that partner, with i; the rest collide no
    earlier than the runner-up. So the runner-up is i's next pair collision if its own partner has
    not collided either; if it has (or it is only a bound), its time is still a bound, and i's scan
    waits until then: the candidate becomes that bound with no partner, a RESCAN event, needless if
    i collides first. False if nothing bounds the rest (the runner-up not known): scan now."""
    c2 = ev[i, EV_C2PARTNER]
    if c2 >= 0 and ncoll[c2] == ev[i, EV_C2PCOUNT]:
        cand_t[i, 0], ev[i, EV_CPARTNER], ev[i, EV_CPCOUNT] = cand_t[i, 1], c2, ev[i, EV_C2PCOUNT]
    elif cand_t[i, 1] > t:
        cand_t[i, 0], ev[i, EV_CPARTNER], ev[i, EV_CPCOUNT] = cand_t[i, 1], -1, 0
    else:
        return False
    cand_t[i, 1], ev[i, EV_C2PARTNER] = -INF, -1  # not known (-inf: no layer can claim it)
    return True


@inlined
def predict(i, t, s, layer):
    """Find particle i's next event at or after time t in State s, store it in its event row
    s.particles.ev[i] and candidates, return its time. Writes nothing else.

    layer = -1: a full scan of the 3^dim neighbour cells (after a collision); layer = 2*axis + dir:
    only the cells a crossing brought in (i's trajectory has not changed); STALE: the best
    candidate's partner has collided since. The earliest pair collision found is kept as i's
    candidate (cand_t[i, 0], ev[i, EV_CPARTNER]) and the runner-up too (cand_t[i, 1],
    ev[i, EV_C2PARTNER]; time -inf: not known); a stale best gives way to the runner-up or to a
    bound on the rest, a RESCAN event (`_drop_best`). Inlined into its callers (docs/engine.md).
    """
    p, geo = s.particles, s.geometry
    P, ev, cand_t, ncoll = p.P, p.ev, p.cand_t, p.ncoll
    g = s.ledgers.params[P_G]
    x, y, z, vx, vy, vz = state_at(P, i, t, g)
    best, kind, partner = INF, NONE, -1
    for a in range(geo.dim):
        r = x if a == 0 else (y if a == 1 else z)
        v = vx if a == 0 else (vy if a == 1 else vz)
        tau, k, code = _axis_event(i, a, r, v, p.cellc, geo.box, geo.ncell, geo.cellw, geo.walls, g)
        if tau < best:
            best, kind, partner = tau, k, code
    best += t
    cp = ev[i, EV_CPARTNER]
    scan = layer
    if layer != -1 and cp >= 0 and ncoll[cp] != ev[i, EV_CPCOUNT] and not _drop_best(i, t, ev, cand_t, ncoll):
        scan = -1
    if scan == -1:
        tp, kp, tq, kq = _scan(i, t, x, y, z, vx, vy, vz, p, s.cells, geo, g, -1)
        _set_candidate(i, 0, tp, kp, ev, cand_t, ncoll)
        _set_candidate(i, 1, tq, kq, ev, cand_t, ncoll)
    elif scan >= 0:
        tp, kp, tq, kq = _scan(i, t, x, y, z, vx, vy, vz, p, s.cells, geo, g, layer)
        _merge_layer(i, tp, kp, tq, kq, ev, cand_t, ncoll)
    if cand_t[i, 0] < best:
        partner = ev[i, EV_CPARTNER]
        best, kind = cand_t[i, 0], (PAIR if partner >= 0 else RESCAN)
    ev[i, EV_KIND] = kind
    ev[i, EV_PARTNER] = partner
    ev[i, EV_PCOUNT] = ncoll[partner] if kind == PAIR else 0
    return best
