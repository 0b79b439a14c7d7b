"""Inelastic collapse: the loop must stop with ST_COLLAPSE, not hang; the TC model must prevent it.

The detector (state.COLLAPSE_DT = 1e-12, COLLAPSE_COUNT = 10000): a particle with more than
10000 consecutive collisions each within 1e-12 of its previous one. In a dense, strongly inelastic
gas (e_n = 0.1, t_c = 0) collapse sets in within ~10^4 events, from the lattice start (aligned
columns of particles) and from random placements alike. With t_c = 1e-4 the same systems run on.

The 1D three-particle case (McNamara & Young: collapse for r < 7 - 4 sqrt(3) ~ 0.0718) is checked
for its physics; the engine resolves it differently (see the test).
"""

import math
import time

import numpy as np
import pytest

import naive
from granpois import state
from granpois.engine import codes
from granpois.state import initial_system
from granpois.testing import advance, event_log, random_system, scripted_system, tiny_config

MAX_EVENTS = 5_000_000
DENSE = {
    "periodic2d-lattice": lambda t_c: initial_system(tiny_config(
        "periodic", dim=2, nu=0.5, W_d=20.0, L_W=1.0, e_n=0.1, t_c=t_c)),
    "channel-lattice-g": lambda t_c: initial_system(tiny_config(
        "channel", nu=0.5, W_d=10.0, L_W=2.0, e_n=0.1, e_w=0.9, beta_w=0.5, g=1.0, t_c=t_c)),
    "periodic3d-lattice": lambda t_c: initial_system(tiny_config(
        "periodic", dim=3, nu=0.3, W_d=8.0, L_W=1.0, D_W=1.0, e_n=0.1, t_c=t_c)),
    "periodic2d-random": lambda t_c: random_system(
        "periodic", 200, 4, W_d=20.0, L_W=1.0, e_n=0.1, t_c=t_c),
    "channel-random-g": lambda t_c: random_system(
        "channel", 150, 4, W_d=12.0, L_W=2.0, e_n=0.1, e_w=0.9, beta_w=0.5, g=1.0, t_c=t_c),
}


@pytest.mark.parametrize("name", DENSE)
def test_dense_inelastic_system_collapses_with_a_status(name):
    s = DENSE[name](0.0)
    start = time.perf_counter()
    status, n = advance(s, max_events=MAX_EVENTS)
    assert time.perf_counter() - start < 30.0
    assert status == codes.ST_COLLAPSE, (codes.STATUS_NAMES.get(status), n)
    assert n < MAX_EVENTS
    i, j = s.info[:2]
    assert i >= 0  # the collapsing particle (and its partner) are named
    assert max(s.rapid[i], s.rapid[j] if j >= 0 else 0) > state.COLLAPSE_COUNT


@pytest.mark.parametrize("name", DENSE)
def test_tc_model_prevents_the_collapse(name):
    s = DENSE[name](1e-4)
    events = 500_000
    status, n = advance(s, max_events=events)
    assert (status, n) == (codes.ST_MAX_EVENTS, events), codes.STATUS_NAMES.get(status)
    assert s.counts[codes.C_TC_ELASTIC] > 0
    assert s.counts[codes.C_PAIR] > events // 4  # it keeps colliding: not a quiet, dilute state
    r, _ = naive.project(s, s.t)
    assert naive.all_pair_distances(r, s.box[:s.dim], s.walls[:s.dim]).min() >= 1.0 - 1e-9


def three_in_a_line(e_n, t_c=0.0):
    """Three disks in a channel of width 1.5 (centres at y = 0.75, v_y = 0: strictly 1D motion along
    the 60-long periodic x): A (+1) meets B (at rest) at t = 0.5, B meets C (-1) a little later."""
    return scripted_system("channel", [[10.0, 0.75], [11.5, 0.75], [13.3, 0.75]],
                           [[1.0, 0.0], [0.0, 0.0], [-1.0, 0.0]], W_d=1.5, L_W=40.0, e_n=e_n, t_c=t_c,
                           log_capacity=100_000)


@pytest.mark.parametrize("e_n", [0.03, 0.05, 0.07])
def test_three_particles_collapse_below_the_critical_restitution(e_n):
    # Below r_c the middle particle's collisions accumulate at a finite time: the gaps shrink
    # geometrically until they vanish in round-off, then "touching and approaching collides now"
    # runs the rest at one time until the relative velocities are exactly 0. The engine does not
    # hang; it ends with the three stuck together, moving as one. (With ~600-900 collisions, fewer
    # than COLLAPSE_COUNT, the detector does not report this as a collapse.)
    assert e_n < 7.0 - 4.0 * math.sqrt(3.0)
    s = three_in_a_line(e_n)
    status, n = advance(s, t_stop=5.0, max_events=MAX_EVENTS)
    assert status in (codes.ST_REACHED, codes.ST_COLLAPSE)
    t = event_log(s)[:, 0]
    assert len(t) > 300
    assert np.sum(np.diff(t) < 1e-12) > 300  # time stopped advancing
    assert t[-1] < 1.0  # the accumulation point
    if status == codes.ST_REACHED:
        v = s.velocities_at(5.0)[:, 0]
        assert np.ptp(v) < 1e-12  # moving as one cluster


@pytest.mark.parametrize("e_n", [0.1, 0.3])
def test_three_particles_do_not_collapse_above_the_critical_restitution(e_n):
    s = three_in_a_line(e_n)
    status, n = advance(s, t_stop=5.0, max_events=MAX_EVENTS)
    assert status == codes.ST_REACHED
    t = event_log(s)[:, 0]
    assert len(t) <= 10 and np.all(np.diff(t) > 1e-3)  # a short, finite sequence
    assert np.ptp(s.velocities_at(5.0)[:, 0]) > 1e-4  # they separate


def test_tc_model_stops_the_three_particle_collapse():
    # e_n = 0.05 < r_c, t_c = 1e-4: the sequence ends after a few collisions, some made elastic.
    s = three_in_a_line(0.05, t_c=1e-4)
    status, n = advance(s, t_stop=5.0, max_events=MAX_EVENTS)
    assert status == codes.ST_REACHED
    t = event_log(s)[:, 0]
    assert len(t) <= 20 and s.counts[codes.C_TC_ELASTIC] > 0
    assert np.ptp(s.velocities_at(5.0)[:, 0]) > 1e-4
