"""The event loop: pop the earliest event, check it is still valid, run it, re-predict, repeat.

`advance` runs until t_stop, max_events or the pair-collision target, and never past them; stopping
changes no state, so where a run is cut into calls (frames, checkpoints, progress) does not change
the trajectory. Returns (status, events processed in this call).

The event loop itself (`run_events`) is a `kernel` (no NRT, see jit.py) and so cannot call the
allocating renumbering or the calendar rebuild after a boost of the co-moving frame (frame.py); it
stops when one is due and `advance` does it and goes on, at an event count fixed in advance, so the
trajectory does not depend on how a run is cut into calls.
"""

import math

from numba import njit

from .calendar import cal_build, cal_first, cal_push, cal_reschedule_top
from .cells import cell_insert, cell_remove, flat_cell
from .codes import (A_TNOW, C_CROSS, C_EVENTS, C_FRAME_AT, C_LOG, C_PAIR, C_SORT_AT, C_STALE, C_WALL, CROSS, EV_KIND,
                    EV_PARTNER, EV_PCOUNT, P_FRAME_EVERY, P_G, P_SORT_EVERY, PAIR, RESCAN, ST_COLLISION_LIMIT,
                    ST_FRAME, ST_MAX_EVENTS, ST_NO_EVENTS, ST_NONFINITE, ST_PAST_EVENT, ST_REACHED, ST_REORDER, STALE,
                    WALL)
from .collide import collide_pair, collide_wall, move_to
from .frame import check as frame_check
from .jit import inlined, kernel, prefetch
from .predict import BEYOND_CACHE_N, predict
from .reorder import reorder


@njit(cache=True)
def predict_all(P, ev, cand_t, ncoll, cellc, chead, cnext, box, ncell, cellw, walls, wrap_cell, wrap_shift, dim,
                params, run_key, run_id, event_t, bucket, chunk, cal, cal_t, t):
    """Predict every particle's next event at time t and build the calendar."""
    for i in range(P.shape[0]):
        event_t[i] = predict(i, t, P, ev, cand_t, ncoll, cellc, chead, cnext, box, ncell, cellw, walls, wrap_cell,
                           wrap_shift, dim, params[P_G], -1)
    cal_build(run_key, run_id, event_t, bucket, chunk, cal, cal_t)


@kernel
def _cross(i, code, t, P, image, cellc, chead, cnext, cprev, box, ncell, walls, g, acc):
    """Move particle i into the neighbouring cell; wrap its position across a periodic boundary."""
    move_to(P, i, t, g, acc)
    a = code >> 1
    cell_remove(i, flat_cell(cellc[i, 0], cellc[i, 1], cellc[i, 2], ncell), chead, cnext, cprev)
    c = cellc[i, a] + (1 if code & 1 else -1)
    if not walls[a]:
        if c >= ncell[a]:
            c = 0
            P[i, a] -= box[a]
            image[i, a] += 1
        elif c < 0:
            c = ncell[a] - 1
            P[i, a] += box[a]
            image[i, a] -= 1
    cellc[i, a] = min(max(c, 0), ncell[a] - 1)
    cell_insert(i, flat_cell(cellc[i, 0], cellc[i, 1], cellc[i, 2], ncell), chead, cnext, cprev)


@inlined
def _prefetch_next(h, P, ev, cand_t, cellc, cnext, cprev, run_id, event_t):
    """Start loading what the next two events will read of their particles: the calendar's run is
    sorted, so they are its entries after the head h unless this event's new times come first.
    (With the binary heap it was the root's two children: 1.16-1.21x at N = 1e6, 1.06-1.13x at
    N = 125000, 3D, nu = 0.15, with the calendar and partner prefetches; N = 4000: 1.0x.)"""
    for c in (h + 1, h + 2):
        k = run_id[c]
        prefetch(P, k)
        prefetch(ev, k)
        prefetch(cellc, k)
        prefetch(cand_t, k)
        prefetch(cnext, k)
        prefetch(cprev, k)
        prefetch(event_t, k)


@inlined
def _prefetch_ahead(k, P, ev, ncoll, cellc, chead, ncell, event_t):
    """Beyond the caches, halfway through an event: start loading what the next event (particle k,
    the calendar run's next entry, whose rows were prefetched at this event's start) reads first and
    could not be asked for until those rows came in: the heads of its 3^dim cells and, for a pair
    event, its partner's collision count, position row, cell and calendar entry. Back to back, the
    same trajectory: 1.04-1.29x at N = 1e6 (3D), 1.12-1.39x (2D), 0.95-1.17x at N = 125000 (3D,
    nu = 0.15; median ~1.06), 0.97-1.07x at nu = 0.40. Also prefetching the next particle's own and
    its partner's collision counters and collapse counts: 0.87-1.05x, not kept."""
    n0, n1 = ncell[0], ncell[1]
    c0, c1, c2 = cellc[k, 0], cellc[k, 1], cellc[k, 2]
    nz = 3 if ncell[2] > 1 else 1
    for oz in range(nz):
        cz = min(max(c2 - 1 + oz, 0), ncell[2] - 1)
        for oy in range(3):
            cy = min(max(c1 - 1 + oy, 0), n1 - 1)
            prefetch(chead, max(c0 - 1, 0) + n0 * (cy + n1 * cz))
    if ev[k, EV_KIND] == PAIR:
        j = ev[k, EV_PARTNER]
        prefetch(ncoll, j)
        prefetch(P, j)
        prefetch(cellc, j)
        prefetch(event_t, j)


@kernel
def _log(log, counts, t, kind, i, j):
    """Append an event to the optional log (capacity 0: no log)."""
    k = counts[C_LOG]
    if k < log.shape[0]:
        log[k, 0], log[k, 1], log[k, 2], log[k, 3] = t, kind, i, j
        counts[C_LOG] = k + 1


def advance(P, ev, cand_t, ncoll, rapid, image, cellc, chead, cnext, cprev, run_key, run_id, event_t, bucket, chunk,
            cal, cal_t, pid, box, ncell, cellw, walls, wrap_cell, wrap_shift, dim, params, acc, counts, info, log,
            t_stop, max_events, max_pairs):
    """Process events in time order up to t_stop / max_events / max_pairs pair collisions in total."""
    done = 0
    while True:
        status, n = run_events(P, ev, cand_t, ncoll, rapid, image, cellc, chead, cnext, cprev, run_key, run_id,
                               event_t, bucket, chunk, cal, cal_t, pid, box, ncell, cellw, walls, wrap_cell,
                               wrap_shift, dim, params, acc, counts, info, log, t_stop, max_events - done, max_pairs)
        done += n
        if status == ST_FRAME:
            if frame_check(P, acc[A_TNOW], params, acc, counts, box, cellw):
                predict_all(P, ev, cand_t, ncoll, cellc, chead, cnext, box, ncell, cellw, walls, wrap_cell, wrap_shift,
                            dim, params, run_key, run_id, event_t, bucket, chunk, cal, cal_t, acc[A_TNOW])
        elif status == ST_REORDER:
            reorder(P, ev, cand_t, ncoll, rapid, image, cellc, chead, cnext, cprev, event_t, pid, ncell)
            cal_build(run_key, run_id, event_t, bucket, chunk, cal, cal_t)  # the ids have changed
            counts[C_SORT_AT] = counts[C_EVENTS] + int(params[P_SORT_EVERY])
        else:
            return status, done


@kernel
def run_events(P, ev, cand_t, ncoll, rapid, image, cellc, chead, cnext, cprev, run_key, run_id, event_t, bucket,
               chunk, cal, cal_t, pid, box, ncell, cellw, walls, wrap_cell, wrap_shift, dim, params, acc, counts, info,
               log, t_stop, max_events, max_pairs):
    """The event loop of `advance`; also stops with ST_REORDER when the particles are due for renumbering
    and with ST_FRAME when the co-moving frame is due for a check."""
    g = params[P_G]
    sort_every = int(params[P_SORT_EVERY])
    frame_every = int(params[P_FRAME_EVERY])
    n = 0
    ahead = P.shape[0] >= BEYOND_CACHE_N
    while n < max_events:
        if sort_every > 0 and counts[C_EVENTS] >= counts[C_SORT_AT]:
            return ST_REORDER, n
        if frame_every > 0 and counts[C_EVENTS] >= counts[C_FRAME_AT]:
            return ST_FRAME, n
        h = cal_first(run_key, run_id, event_t, bucket, chunk, cal, cal_t)
        t = run_key[h] if h >= 0 else math.inf
        i = run_id[max(h, 0)]
        _prefetch_next(h, P, ev, cand_t, cellc, cnext, cprev, run_id, event_t)
        if t > t_stop:
            acc[A_TNOW] = t_stop
            return ST_REACHED, n
        if t == math.inf:
            return ST_NO_EVENTS, n
        if not t >= acc[A_TNOW]:  # also catches NaN
            info[0], info[1] = i, -1
            return (ST_NONFINITE if t != t else ST_PAST_EVENT), n
        acc[A_TNOW] = t
        n += 1
        counts[C_EVENTS] += 1
        kind = ev[i, EV_KIND]
        j = ev[i, EV_PARTNER]
        layer = -1
        collided = False
        if kind == PAIR:
            if ncoll[j] != ev[i, EV_PCOUNT]:
                counts[C_STALE] += 1  # the partner collided since: just predict again
                layer = STALE
            else:
                status = collide_pair(i, j, t, P, ncoll, rapid, box, walls, dim, params, acc, counts, info)
                if status > 0:
                    return status, n
                if status == 0:
                    collided = True
                    counts[C_PAIR] += 1
                    _log(log, counts, t, PAIR, pid[i], pid[j])
                tj = predict(j, t, P, ev, cand_t, ncoll, cellc, chead, cnext, box, ncell, cellw, walls, wrap_cell,
                             wrap_shift, dim, g, -1)
                cal_push(j, tj, run_key, run_id, event_t, bucket, chunk, cal, cal_t)
        elif kind == WALL:
            status = collide_wall(i, j, t, P, ncoll, rapid, box, walls, dim, params, acc, counts, info)
            if status > 0:
                return status, n
            if status == 0:
                counts[C_WALL] += 1
                _log(log, counts, t, WALL, pid[i], j)
        elif kind == CROSS:
            _cross(i, j, t, P, image, cellc, chead, cnext, cprev, box, ncell, walls, g, acc)
            counts[C_CROSS] += 1
            layer = j  # only the cells the crossing brought into i's neighbourhood need a scan
        elif kind == RESCAN:
            counts[C_STALE] += 1  # a stale event's deferred scan (layer -1)
        if ahead:  # the next event is the run's next entry unless this one's new times undercut it
            _prefetch_ahead(run_id[h + 1], P, ev, ncoll, cellc, chead, ncell, event_t)
        ti = predict(i, t, P, ev, cand_t, ncoll, cellc, chead, cnext, box, ncell, cellw, walls, wrap_cell, wrap_shift,
                     dim, g, layer)
        cal_reschedule_top(i, ti, run_key, run_id, event_t, bucket, chunk, cal, cal_t)
        if collided and counts[C_PAIR] >= max_pairs:
            return ST_COLLISION_LIMIT, n
    return ST_MAX_EVENTS, n
