"""The two pair candidates each particle keeps (engine/predict.py), rule by rule.

A stale event is answered by the runner-up when its partner has not collided since, and otherwise
deferred to the runner-up's time as a RESCAN; a crossing's
new layer is merged into the two candidates; a runner-up that is not known (-inf) must stay not
known until a scan, or a collision that only this particle knows of could be skipped (the
brute-force comparison in test_brute_force.py covers the whole engine but meets that case too
rarely to be the only guard).
"""

import math

import numpy as np
import pytest

from granpois.engine import codes
from granpois.engine.predict import _merge_layer, predict
from granpois.testing import advance, random_system

INF = math.inf


def candidates(ev, cand_t, i=0):
    return (cand_t[i, 0], ev[i, codes.EV_CPARTNER], cand_t[i, 1], ev[i, codes.EV_C2PARTNER])


def row(best, partner, second, partner2):
    """Particle 0's candidates; ncoll[k] = 3 k, and each candidate holds its partner's count."""
    ncoll = np.arange(10, dtype=np.int64) * 3
    ev = np.zeros((1, codes.EV_COLS), dtype=np.int64)
    ev[0, codes.EV_CPARTNER], ev[0, codes.EV_C2PARTNER] = partner, partner2
    ev[0, codes.EV_CPCOUNT], ev[0, codes.EV_C2PCOUNT] = ncoll[partner], ncoll[partner2]
    return ev, np.array([[best, second]]), ncoll


@pytest.mark.parametrize("layer, expected", [
    ((1.0, 5, 3.0, 6), (1.0, 5, 2.0, 1)),  # the layer's best wins; the old best is the runner-up
    ((1.0, 5, 1.5, 6), (1.0, 5, 1.5, 6)),  # the layer has both
    ((2.5, 5, 9.0, 6), (2.0, 1, 2.5, 5)),  # the layer's best is the new runner-up
    ((4.0, 5, 9.0, 6), (2.0, 1, 3.0, 2)),  # nothing changes
    ((INF, -1, INF, -1), (2.0, 1, 3.0, 2)),  # an empty layer
])
def test_layer_merge(layer, expected):
    ev, cand_t, ncoll = row(2.0, 1, 3.0, 2)
    _merge_layer(0, *layer, ev, cand_t, ncoll)
    assert candidates(ev, cand_t) == expected
    # each candidate carries its partner's count from when it was found
    assert (ev[0, codes.EV_CPCOUNT], ev[0, codes.EV_C2PCOUNT]) == (ncoll[expected[1]], ncoll[expected[3]])


def test_layer_merge_keeps_an_unknown_runner_up_unknown():
    ev, cand_t, ncoll = row(2.0, 1, -INF, -1)
    _merge_layer(0, 2.5, 5, 9.0, 6, ev, cand_t, ncoll)  # later than the best: it may not be the runner-up
    assert candidates(ev, cand_t) == (2.0, 1, -INF, -1)
    _merge_layer(0, 1.0, 5, 9.0, 6, ev, cand_t, ncoll)  # earlier than the best: both are known again
    assert candidates(ev, cand_t) == (1.0, 5, 2.0, 1)




@pytest.fixture
def system():
    s = random_system("periodic", 90, 4242, dim=3, e_n=1.0, g=0.0, t_c=0.0)
    advance(s, max_events=3000)
    return s


def particle_with_two_candidates(s):
    """A particle whose two candidates still hold (their partners have not collided since)."""
    cp, c2 = s.ev[:, codes.EV_CPARTNER], s.ev[:, codes.EV_C2PARTNER]
    ok = np.flatnonzero((cp >= 0) & (c2 >= 0) & np.isfinite(s.cand_t[:, 1])
                        & (s.ncoll[cp] == s.ev[:, codes.EV_CPCOUNT]) & (s.ncoll[c2] == s.ev[:, codes.EV_C2PCOUNT]))
    assert len(ok) > 0
    return int(ok[0])


def test_stale_event_takes_the_runner_up_while_it_holds(system):
    s = system
    i = particle_with_two_candidates(s)
    best, partner, second, partner2 = candidates(s.ev, s.cand_t, i)
    s.ncoll[partner] += 1  # the candidate's partner has collided with someone else
    t = predict(i, s.t, s.state, codes.STALE)
    assert candidates(s.ev, s.cand_t, i) == (second, partner2, -INF, -1)
    assert t <= second
    assert s.ev[i, codes.EV_PCOUNT] == s.ncoll[partner2] or s.ev[i, codes.EV_KIND] != codes.PAIR


def test_stale_event_defers_its_scan_to_the_runner_ups_time_when_that_has_collided_too(system):
    """Every pair i has not seen change collides no earlier than the old runner-up's time (the two
    that did change predicted with i themselves), so i's next event is a RESCAN at that time, or an
    earlier wall or crossing; the scan then is needless if i collides first."""
    s = system
    i = particle_with_two_candidates(s)
    _, partner, second, partner2 = candidates(s.ev, s.cand_t, i)
    s.ncoll[partner] += 1
    s.ncoll[partner2] += 1
    t = predict(i, s.t, s.state, codes.STALE)
    assert candidates(s.ev, s.cand_t, i) == (second, -1, -INF, -1)  # a bound with no partner
    assert t <= second
    assert s.ev[i, codes.EV_KIND] in (codes.RESCAN, codes.WALL, codes.CROSS)
    assert (s.ev[i, codes.EV_KIND] == codes.RESCAN) == (t == second)


def test_stale_event_scans_at_once_when_nothing_bounds_the_others(system):
    s = system
    i = particle_with_two_candidates(s)
    partner = s.ev[i, codes.EV_CPARTNER]
    s.cand_t[i, 1], s.ev[i, codes.EV_C2PARTNER] = -INF, -1  # the runner-up is not known
    s.ncoll[partner] += 1
    predict(i, s.t, s.state, codes.STALE)
    stale = candidates(s.ev, s.cand_t, i)
    predict(i, s.t, s.state, -1)  # a full scan from the same state
    assert stale == candidates(s.ev, s.cand_t, i)
    assert stale[3] != -1 or stale[2] == INF  # a scan knows its runner-up


@pytest.mark.parametrize("layer, expected", [
    ((1.0, 5, 3.0, 6), (1.0, 5, 2.0, -1)),  # the layer's best wins; the bound is the runner-up
    ((1.0, 5, 1.5, 6), (1.0, 5, 1.5, 6)),  # the layer has both
    ((2.5, 5, 9.0, 6), (2.0, -1, -INF, -1)),  # beyond the bound: it may not be the earliest
])
def test_layer_merge_keeps_a_deferred_scans_bound(layer, expected):
    ev, cand_t, ncoll = row(2.0, -1, -INF, -1)
    _merge_layer(0, *layer, ev, cand_t, ncoll)
    assert candidates(ev, cand_t) == expected


def test_crossing_drops_a_stale_candidate_before_it_merges_the_new_layer(system):
    """At a crossing whose candidate's partner has collided since, the runner-up takes its place and
    only the new layer is scanned, as if the stale event had come first."""
    s = system
    i = particle_with_two_candidates(s)
    _, partner, second, partner2 = candidates(s.ev, s.cand_t, i)
    s.ncoll[partner] += 1
    ev, cand_t = s.ev.copy(), s.cand_t.copy()
    layer = 2 * 1 + 1  # the upper layer along y
    predict(i, s.t, s.state, layer)
    crossed = candidates(s.ev, s.cand_t, i)
    s.ev[:], s.cand_t[:] = ev, cand_t
    s.cand_t[i] = second, -INF
    s.ev[i, codes.EV_CPARTNER], s.ev[i, codes.EV_CPCOUNT] = partner2, s.ev[i, codes.EV_C2PCOUNT]
    s.ev[i, codes.EV_C2PARTNER] = -1
    predict(i, s.t, s.state, layer)  # the runner-up promoted by hand, then the layer
    assert crossed == candidates(s.ev, s.cand_t, i)
    assert crossed[1] != partner
