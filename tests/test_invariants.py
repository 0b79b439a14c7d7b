"""Invariants and exact ledgers after runs of a few thousand collisions, in every geometry.

Checked after every chunk of a run: no overlap, nobody inside a wall, no event scheduled in the
past, counters only grow, collision counters add up. At the end of the run: the log's times never
go back; the energy and momentum ledgers of validation-anchors §0 close:
  KE(t) - KE(0) = g sum_i [x_i(t) - x_i(0)]_unwrapped - E_loss,pair - E_loss,wall
  P(t) - P(0)   = N g t x + (momentum given by the walls),   P_x alone if the walls are smooth in x.
Tolerances: overlaps and wall distances 1e-9 (positions are ~1e-15 exact; the engine's own
overlap guard is 1e-8); ledgers 1e-10 relative to the largest term (a few thousand roundings of
O(1) terms, with the loss sums Kahan-compensated, stay near 1e-13).
"""


import numpy as np
import pytest

import naive
from granpois.engine import codes
from granpois.state import initial_system
from granpois.testing import GEOMETRY_DIMS, advance, event_log, run_collisions, run_until, tiny_config

# Boxes and densities: channel 30 x 20 at nu 0.3 (N 229), periodic 2D 24 x 24 at 0.3 (220), plates and
# duct 12 x 8 x 8 at 0.2 (293), periodic 3D 10^3 at 0.2 (382). Large enough that a few thousand
# collisions are ~10 per particle: a freely cooling or free-falling case then stays lively.
SYSTEMS = {
    ("channel", 2): dict(W_d=20.0, L_W=1.5, nu=0.3),
    ("periodic", 2): dict(W_d=24.0, L_W=1.0, nu=0.3),
    ("plates", 3): dict(W_d=8.0, L_W=1.5, D_W=1.0, nu=0.2),
    ("duct", 3): dict(W_d=8.0, L_W=1.5, D_W=1.0, nu=0.2),
    ("periodic", 3): dict(W_d=10.0, L_W=1.0, D_W=1.0, nu=0.2),
}

PHYSICS = {
    # e_w, beta_w and the span-wise beta all differ, so a mixed-up rule shows in the ledgers
    "dissipative": dict(e_n=0.8, e_w=0.9, beta_w=0.3, beta_w_span=-0.2),
    "elastic-smooth": dict(e_n=1.0, e_w=1.0, beta_w=-1.0, beta_w_span=-1.0),
    "elastic-rough": dict(e_n=1.0, e_w=1.0, beta_w=1.0, beta_w_span=-1.0),
    # smooth in x (beta_w = -1), lossy otherwise: P_x(t) = P_x(0) + N g t exactly. Nothing holds
    # the flow back, so it free-falls while it cools: mild losses and g keep the run short.
    "smooth-x": dict(e_n=0.95, e_w=0.9, beta_w=-1.0, beta_w_span=0.5, g=0.1),
}

CHUNKS, PER_CHUNK = 8, 500


def make_system(geometry, dim, physics, g=1.0, t_c=0.0, seed=3, log_capacity=0):
    keys = dict(SYSTEMS[(geometry, dim)], g=g, t_c=t_c, seed=seed)
    keys.update(PHYSICS[physics])
    if dim == 2 or geometry == "periodic":
        keys.pop("beta_w_span")
    if geometry == "periodic":
        keys["dim"] = dim
    return initial_system(tiny_config(geometry, **keys), log_capacity=log_capacity)


def original_order(system, per_slot):
    """A per-slot array in original particle order (the engine may renumber slots)."""
    out = np.empty_like(per_slot)
    out[system.pid] = per_slot
    return out


def check_state(s):
    """The invariants that hold between any two events."""
    dim, t = s.dim, s.t
    box, walls = s.box[:dim], s.walls[:dim]
    r, _ = naive.project(s, t)
    dist = naive.all_pair_distances(r, box, walls)
    assert dist.min() >= 1.0 - 1e-9, f"overlap {1.0 - dist.min():.3g} at t = {t}"
    for a in range(dim):
        if walls[a]:
            assert r[:, a].min() >= 0.5 - 1e-9 and r[:, a].max() <= box[a] - 0.5 + 1e-9, f"inside wall {a}"
    assert np.all(s.event_t >= t), "an event scheduled in the past"
    assert np.all(s.P[:, codes.TLOC] <= t), "a particle's local time is ahead of the clock"
    assert int(s.ncoll.sum()) == 2 * int(s.counts[codes.C_PAIR]) + int(s.counts[codes.C_WALL])


def energy_ledger(s, ke0, x0):
    """(residual, scale) of KE(t) - KE(0) - g sum dx + losses."""
    t, g = s.t, float(s.params[codes.P_G])
    ke = s.kinetic_energy_at(t)
    work = g * float(np.sum(s.unwrapped_positions_at(t)[:, 0] - x0))
    loss = s.acc[codes.A_ELOSS_PAIR] + s.acc[codes.A_ELOSS_WALL]
    return ke - ke0 - work + loss, max(ke, ke0, abs(work), loss)


@pytest.mark.parametrize("physics", list(PHYSICS))
@pytest.mark.parametrize("geometry, dim", GEOMETRY_DIMS)
def test_invariants_and_ledgers(geometry, dim, physics):
    s = make_system(geometry, dim, physics, log_capacity=100000)
    n = s.n
    g = float(s.params[codes.P_G])
    ke0 = s.kinetic_energy_at(0.0)
    x0 = s.unwrapped_positions_at(0.0)[:, 0].copy()
    p0 = s.velocities_at(0.0).sum(axis=0)
    check_state(s)
    ncoll = original_order(s, s.ncoll)
    counts = s.counts.copy()
    for _ in range(CHUNKS):
        run_collisions(s, PER_CHUNK)
        check_state(s)
        now = original_order(s, s.ncoll)
        assert np.all(now >= ncoll)
        assert np.all(s.counts[:codes.C_LOG] >= counts[:codes.C_LOG])
        ncoll, counts = now, s.counts.copy()
    t = s.t
    log = event_log(s)
    assert len(log) == s.counts[codes.C_PAIR] + s.counts[codes.C_WALL] < len(s.log)
    assert np.all(np.diff(log[:, 0]) >= 0.0), "the log's times go back"
    if geometry != "periodic":
        assert s.counts[codes.C_WALL] > 0

    residual, scale = energy_ledger(s, ke0, x0)
    assert abs(residual) <= 1e-10 * scale
    if physics.startswith("elastic"):
        # e_n = e_w = 1, |beta_w| = 1: no loss at all, KE(t) = KE(0) + g sum dx
        assert s.acc[codes.A_ELOSS_PAIR] == 0.0 and s.acc[codes.A_ELOSS_WALL] == 0.0
    else:
        assert s.acc[codes.A_ELOSS_PAIR] > 0.0

    dp = s.velocities_at(t).sum(axis=0) - p0
    wall = s.acc[codes.A_WALL_IMPULSE:codes.A_WALL_IMPULSE + dim]
    expected = wall.copy()
    expected[0] += n * g * t
    p_scale = np.abs(s.velocities_at(t)).sum() + n * g * t + np.abs(wall).sum()
    np.testing.assert_allclose(dp, expected, rtol=0, atol=1e-10 * p_scale)
    if geometry == "periodic":
        assert np.all(wall == 0.0)
    if PHYSICS[physics]["beta_w"] == -1.0:
        # walls smooth in x give no x momentum: P_x(t) = P_x(0) + N g t
        assert wall[0] == 0.0
        assert dp[0] == pytest.approx(n * g * t, abs=1e-10 * p_scale)


@pytest.mark.parametrize("geometry, dim", GEOMETRY_DIMS)
def test_frame_interval_does_not_change_the_trajectory(geometry, dim):
    # Stopping at t_stop changes no state, so one call to T and 40 calls with t_stop steps (each
    # followed by sampling, which only reads) must give bitwise equal arrays.
    pilot = make_system(geometry, dim, "dissipative")
    run_collisions(pilot, 3000)
    T = pilot.t
    one = make_system(geometry, dim, "dissipative")
    run_until(one, T)
    many = make_system(geometry, dim, "dissipative")
    for k in range(1, 41):
        run_until(many, T * k / 40)
        many.positions_at(many.t), many.velocities_at(many.t), many.kinetic_energy_at(many.t)
    assert many.t == one.t == T
    for name, a in one.arrays().items():
        np.testing.assert_array_equal(a, getattr(many, name), err_msg=name)


def test_max_events_chunks_do_not_change_the_trajectory():
    # The same for chunks cut by an event budget: 3000 calls of max_events = 7 vs one call.
    one = make_system("duct", 3, "dissipative")
    status, n = advance(one, max_events=21000)
    assert (status, n) == (codes.ST_MAX_EVENTS, 21000)
    many = make_system("duct", 3, "dissipative")
    for _ in range(3000):
        assert advance(many, max_events=7) == (codes.ST_MAX_EVENTS, 7)
    for name, a in one.arrays().items():
        np.testing.assert_array_equal(a, getattr(many, name), err_msg=name)


@pytest.mark.parametrize("t_c, fires", [(1e-3, True), (0.0, False)])
def test_tc_switch_in_a_dense_inelastic_channel(t_c, fires):
    # nu = 0.5, e_n = 0.5, under gravity against rough walls: collisions within 1e-3 of a particle's
    # previous one happen (the dense lattice start alone provides them); with t_c = 0 never counted.
    keys = dict(W_d=10.0, L_W=2.0, nu=0.5, e_n=0.5, e_w=0.9, beta_w=0.3, g=1.0, t_c=t_c, seed=5)
    s = initial_system(tiny_config("channel", **keys))
    run_collisions(s, 5000)
    assert (s.counts[codes.C_TC_ELASTIC] > 0) == fires
    check_state(s)


@pytest.mark.parametrize("dilute", [True, False])
@pytest.mark.parametrize("geometry, dim", GEOMETRY_DIMS)
def test_lattice_start_touches_nothing(geometry, dim, dilute):
    # The start must not begin with contacts: pairs apart (lattice gap), centres off the walls
    # (a centre at a duct corner would touch two walls at once).
    keys = dict(SYSTEMS[(geometry, dim)])
    if dilute:
        keys["nu"] = 0.05
    if geometry == "periodic":
        keys["dim"] = dim
    s = initial_system(tiny_config(geometry, **keys))
    r, _ = naive.project(s, 0.0)
    assert naive.all_pair_distances(r, s.box[:dim], s.walls[:dim]).min() > 1.0
    for a in range(dim):
        if s.walls[a]:
            assert r[:, a].min() > 0.5 and r[:, a].max() < s.box[a] - 0.5
