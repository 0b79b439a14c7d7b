"""The event loop: pop the earliest event, check it is still valid, run it, re-predict, repeat.

`advance(s, t_stop, max_events, max_pairs)` runs State s (engine.bundles) until t_stop, max_events
or the pair-collision target, and never past them; stopping changes no state, so where a run is cut
into calls (frames, checkpoints, progress) does not change the trajectory. Returns (status, events
processed in this call).

The loop itself (`run_events`) is a `kernel` (no NRT, see jit.py) and so cannot call the allocating
renumbering or the calendar rebuild after a boost of the co-moving frame (frame.py); it stops when
one is due and `advance` does it and goes on, at an event count fixed in advance. Each event kind has
its handler (`_on_pair`, `_on_wall`, `_on_cross`; a RESCAN only re-predicts), inlined into the loop.
"""

import math

from numba import njit

from .bundles import Calendar, Cells, Geometry, Ledgers, Particles, State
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

NO_STATUS = -1  # a handler's "go on" (statuses > 0 stop the loop)


@njit(cache=True)
def predict_all(s, t):
    """Predict every particle's next event at time t and build the calendar."""
    event_t = s.calendar.event_t
    for i in range(s.particles.P.shape[0]):
        event_t[i] = predict(i, t, s, -1)
    cal_build(s.calendar)


@inlined
def _cross(i, code, t, s):
    """Move slot i into the neighbouring cell across face `code` (2*axis + up); wrap its position
    and image count across a periodic boundary."""
    p, cells, geo = s.particles, s.cells, s.geometry
    P, image, cellc, ncell, box = p.P, p.image, p.cellc, geo.ncell, geo.box
    move_to(P, i, t, s.ledgers.params[P_G], s.ledgers.acc)
    a = code >> 1
    cell_remove(i, flat_cell(cellc[i, 0], cellc[i, 1], cellc[i, 2], ncell), cells.chead, cells.cnext, cells.cprev)
    c = cellc[i, a] + (1 if code & 1 else -1)
    if not geo.walls[a]:
        if c >= ncell[a]:
            c = 0
            P[i, a] -= box[a]
            image[i, a] += 1
        elif c < 0:
            c = ncell[a] - 1
            P[i, a] += box[a]
            image[i, a] -= 1
    cellc[i, a] = min(max(c, 0), ncell[a] - 1)
    cell_insert(i, flat_cell(cellc[i, 0], cellc[i, 1], cellc[i, 2], ncell), cells.chead, cells.cnext, cells.cprev)


@inlined
def _prefetch_next(h, s):
    """Start loading what the next two events will read of their particles: the calendar's run is
    sorted, so they are its entries after the head h unless this event's new times come first."""
    p, cells, c = s.particles, s.cells, s.calendar
    for e in (h + 1, h + 2):
        k = c.run_id[e]
        prefetch(p.P, k)
        prefetch(p.ev, k)
        prefetch(p.cellc, k)
        prefetch(p.cand_t, k)
        prefetch(cells.cnext, k)
        prefetch(cells.cprev, k)
        prefetch(c.event_t, k)


@inlined
def _prefetch_ahead(k, s):
    """Beyond the caches, halfway through an event: start loading what the next event (slot k, the
    calendar run's next entry, whose rows `_prefetch_next` asked for) reads first: the heads of its
    3^dim cells and, for a pair event, its partner's collision count, row, cell and calendar entry."""
    p, ncell, chead = s.particles, s.geometry.ncell, s.cells.chead
    cellc, ev = p.cellc, p.ev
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
        prefetch(p.ncoll, j)
        prefetch(p.P, j)
        prefetch(cellc, j)
        prefetch(s.calendar.event_t, j)


@kernel
def _log(led, t, kind, a, b):
    """Append an event to the optional log (capacity 0: no log)."""
    log, counts = led.log, led.counts
    k = counts[C_LOG]
    if k < log.shape[0]:
        log[k, 0], log[k, 1], log[k, 2], log[k, 3] = t, kind, a, b
        counts[C_LOG] = k + 1


@inlined
def _on_pair(i, j, t, s):
    """A pair event of i with j: collide them if j has not collided since the prediction, and
    re-predict j. Returns (status or NO_STATUS, whether they collided, the layer to re-predict i with)."""
    p, led = s.particles, s.ledgers
    if p.ncoll[j] != p.ev[i, EV_PCOUNT]:
        led.counts[C_STALE] += 1  # the partner collided since: just predict again
        return NO_STATUS, False, STALE
    status = collide_pair(i, j, t, p, s.geometry, led)
    if status > 0:
        return status, False, -1
    if status == 0:
        led.counts[C_PAIR] += 1
        _log(led, t, PAIR, p.pid[i], p.pid[j])
    cal_push(j, predict(j, t, s, -1), s.calendar)
    return NO_STATUS, status == 0, -1


@inlined
def _on_wall(i, code, t, s):
    """A wall event of i on wall `code`. Returns a status or NO_STATUS."""
    status = collide_wall(i, code, t, s.particles, s.geometry, s.ledgers)
    if status > 0:
        return status
    if status == 0:
        s.ledgers.counts[C_WALL] += 1
        _log(s.ledgers, t, WALL, s.particles.pid[i], code)
    return NO_STATUS


@inlined
def _on_cross(i, code, t, s):
    """A cell crossing of i across face `code`. Returns the layer to re-predict i with: only the cells
    the crossing brought into i's neighbourhood need a scan."""
    _cross(i, code, t, s)
    s.ledgers.counts[C_CROSS] += 1
    return code


def advance(s, t_stop, max_events, max_pairs):
    """Process the events of State s in time order up to t_stop / max_events / max_pairs pair
    collisions in total; returns (status, events processed)."""
    return _advance(plain(s), t_stop, max_events, max_pairs)


def plain(s):
    """State s as a tuple of plain tuples: numba types those from a cached fingerprint of their
    arrays (a few microseconds a call), where a namedtuple is typed in Python (~100 us)."""
    return tuple(tuple(bundle) for bundle in s)


@inlined
def _named(t):
    """The State of `plain(s)` again (inside a kernel: no copy)."""
    return State(Particles(*t[0]), Cells(*t[1]), Calendar(*t[2]), Geometry(*t[3]), Ledgers(*t[4]))


@njit(cache=True)
def _advance(t, t_stop, max_events, max_pairs):
    """`advance` on `plain(s)`: the event loop, and between its stops the renumbering and the frame's
    boosts, which allocate (and so cannot run inside the loop's kernel)."""
    s = _named(t)
    done = 0
    counts, params, acc = s.ledgers.counts, s.ledgers.params, s.ledgers.acc
    while True:
        status, n = run_events(s, t_stop, max_events - done, max_pairs)
        done += n
        if status == ST_FRAME:
            if frame_check(s, acc[A_TNOW]):
                predict_all(s, acc[A_TNOW])
        elif status == ST_REORDER:
            reorder(s)
            cal_build(s.calendar)  # the slots have changed
            counts[C_SORT_AT] = counts[C_EVENTS] + int(params[P_SORT_EVERY])
        else:
            return status, done


@kernel
def run_events(s, t_stop, max_events, max_pairs):
    """The event loop of `advance`; also stops with ST_REORDER when the particles are due for
    renumbering and with ST_FRAME when the co-moving frame is due for a check."""
    p, c, led = s.particles, s.calendar, s.ledgers
    ev, counts, acc, info = p.ev, led.counts, led.acc, led.info
    sort_every = int(led.params[P_SORT_EVERY])
    frame_every = int(led.params[P_FRAME_EVERY])
    n = 0
    ahead = p.P.shape[0] >= BEYOND_CACHE_N
    while n < max_events:
        if sort_every > 0 and counts[C_EVENTS] >= counts[C_SORT_AT]:
            return ST_REORDER, n
        if frame_every > 0 and counts[C_EVENTS] >= counts[C_FRAME_AT]:
            return ST_FRAME, n
        h = cal_first(c)
        t = c.run_key[h] if h >= 0 else math.inf
        i = c.run_id[max(h, 0)]
        _prefetch_next(h, s)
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
            status, collided, layer = _on_pair(i, j, t, s)
            if status > 0:
                return status, n
        elif kind == WALL:
            status = _on_wall(i, j, t, s)
            if status > 0:
                return status, n
        elif kind == CROSS:
            layer = _on_cross(i, j, t, s)
        elif kind == RESCAN:
            counts[C_STALE] += 1  # a stale event's deferred scan (layer -1)
        if ahead:  # the next event is the run's next entry unless this one's new times undercut it
            _prefetch_ahead(c.run_id[h + 1], s)
        cal_reschedule_top(i, predict(i, t, s, layer), c)
        if collided and counts[C_PAIR] >= max_pairs:
            return ST_COLLISION_LIMIT, n
    return ST_MAX_EVENTS, n
