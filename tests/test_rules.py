"""Collision rules and single events on scripted tiny systems, run through the real event loop.

Every case has an analytic answer: the event time, the partners, the velocities after. Pair rule
u_i' = u_i - (1+e)/2 (u_ij.n) n; wall rule u_n' = -e_w u_n, u_x' = -beta_w u_x, span-wise
u' = -beta_w_span u; TC: a collision within t_c of either partner's previous one is elastic (and
smooth at walls). Free flight under g along +x: x = x0 + v t + g t^2/2.

Tolerances: the scripted numbers are chosen so that times and velocities come out of a handful of
floating-point operations; rel/abs 1e-12 allows those roundings and nothing else.
"""

import math

import numpy as np
import pytest

from granpois.engine import codes
from granpois.testing import TINY_SIZES, advance, event_log, run_until, scripted_system

PAIR, WALL = codes.PAIR, codes.WALL
TOL = 1e-12

GEOMETRIES = [("channel", 2), ("periodic", 2), ("plates", 3), ("duct", 3), ("periodic", 3)]


def box_of(geometry, dim):
    s = TINY_SIZES[(geometry, dim)]
    W = s["W_d"]
    return np.array([s["L_W"] * W, W, s.get("D_W", 1.0) * W][:dim])


def walls_of(geometry, dim):
    return {"channel": (False, True), "plates": (False, True, False), "duct": (False, True, True),
            "periodic": (False,) * dim}[geometry]


def axis_vec(dim, a, value=1.0):
    v = np.zeros(dim)
    v[a] = value
    return v


def assert_log(system, expected):
    """The event log equals `expected` rows (t, kind, i, j); pair partners in any order."""
    log = event_log(system)
    assert len(log) == len(expected), log
    for row, (t, kind, i, j) in zip(log, expected):
        assert row[0] == pytest.approx(t, rel=TOL, abs=TOL)
        assert int(row[1]) == kind
        got = (int(row[2]), int(row[3]))
        assert (got if kind == WALL else tuple(sorted(got))) == ((i, j) if kind == WALL else tuple(sorted((i, j))))


def pair_rule(u_i, u_j, n, e):
    """The smooth pair rule, for the expected values: n = (r_i - r_j)/|r_i - r_j| at contact."""
    f = 0.5 * (1.0 + e) * np.dot(u_i - u_j, n)
    return u_i - f * n, u_j + f * n


# --- pair collisions ---------------------------------------------------------------------------
@pytest.mark.parametrize("e", [1.0, 0.5])
@pytest.mark.parametrize("g", [0.0, 1.0])
@pytest.mark.parametrize("geometry, dim, axis", [
    (geom, dim, a) for geom, dim in GEOMETRIES for a in range(dim)])
def test_head_on_pair(geometry, dim, axis, g, e):
    # A at c - 1.25 moving +1, B at c + 1.25 moving -0.5 along `axis`: gap 1.5 closed at 1.5 -> t = 1.
    # Both share a transverse velocity 0.1 (must be untouched: smooth spheres).
    c = box_of(geometry, dim) / 2
    ea = axis_vec(dim, axis)
    common = np.full(dim, 0.1) - 0.1 * ea
    r = np.array([c - 1.25 * ea, c + 1.25 * ea])
    v = np.array([ea + common, -0.5 * ea + common])
    s = scripted_system(geometry, r, v, e_n=e, g=g)
    run_until(s, 2.0)
    assert_log(s, [(1.0, PAIR, 0, 1)])
    gx = g * axis_vec(dim, 0)
    after_a = (1.0 - 0.75 * (1.0 + e)) * ea + common + 2.0 * gx
    after_b = (-0.5 + 0.75 * (1.0 + e)) * ea + common + 2.0 * gx
    np.testing.assert_allclose(s.velocities_at(2.0), [after_a, after_b], rtol=0, atol=TOL)
    # ledgers of the one collision: loss (1 - e^2)/4 g_n^2, virial r_ij.dp_i = (1+e)/2 d |g_n|
    assert s.acc[codes.A_ELOSS_PAIR] == pytest.approx(0.25 * (1.0 - e * e) * 1.5 ** 2, abs=TOL)
    virial = s.acc[codes.A_VIRIAL:codes.A_VIRIAL + 9].reshape(3, 3)
    expected_virial = np.zeros((3, 3))
    expected_virial[axis, axis] = 0.5 * (1.0 + e) * 1.5
    np.testing.assert_allclose(virial, expected_virial, rtol=0, atol=TOL)
    assert s.ncoll.tolist() == [1, 1] and s.counts[codes.C_PAIR] == 1


def test_event_at_exactly_t_stop_is_processed_and_stopping_moves_nothing():
    # advance processes events with time <= t_stop: the head-on collision at t = 1 with t_stop = 1.
    s = scripted_system("periodic", [[4.75, 6.0], [7.25, 6.0]], [[1.0, 0.0], [-0.5, 0.0]])
    P0 = s.P.copy()
    assert advance(s, t_stop=0.5) == (codes.ST_REACHED, 0)
    assert s.t == 0.5
    np.testing.assert_array_equal(s.P, P0)  # reaching t_stop moves no particle
    run_until(s, 1.0)
    assert_log(s, [(1.0, PAIR, 0, 1)])
    assert s.t == 1.0


@pytest.mark.parametrize("e", [1.0, 0.5])
@pytest.mark.parametrize("dim", [2, 3])
def test_oblique_pair(dim, e):
    # A moving +x at speed 1 towards B at rest, offset sideways by 0.5 (in 3D by (0.3, 0.4)):
    # contact when (3 - t)^2 + 0.5^2 = 1, t = 3 - sqrt(3/4); n = (r_A - r_B) at contact.
    side = np.array([0.5]) if dim == 2 else np.array([0.3, 0.4])
    rA = np.r_[2.0, np.full(dim - 1, 3.0)]
    rB = rA + np.r_[3.0, side]
    vA = axis_vec(dim, 0)
    s = scripted_system("periodic", [rA, rB], [vA, np.zeros(dim)], e_n=e, W_d=7.0, L_W=1.0 + 5.0 / 7.0)
    t_hit = 3.0 - math.sqrt(0.75)
    run_until(s, t_hit + 0.1)
    assert_log(s, [(t_hit, PAIR, 0, 1)])
    n = (rA + vA * t_hit) - rB
    assert np.linalg.norm(n) == pytest.approx(1.0)
    after = pair_rule(vA, np.zeros(dim), n, e)
    np.testing.assert_allclose(s.velocities_at(t_hit + 0.1), after, rtol=0, atol=TOL)


def periodic_axes():
    return [(geom, dim, a) for geom, dim in GEOMETRIES for a in range(dim) if not walls_of(geom, dim)[a]]


@pytest.mark.parametrize("cell_size", [None, 1.0])
@pytest.mark.parametrize("geometry, dim, axis", periodic_axes())
def test_pair_across_the_periodic_boundary(geometry, dim, axis, cell_size):
    # A at 0.8 moving -1, B at L - 0.7 moving +1 along a periodic axis: 1.5 apart through the
    # boundary, they touch at t = 0.25. n = r_A - r_B = +1 (A is B's upper image), so with e = 0.5
    # A leaves at +e and B at -e. Under g (axis x) both gain g t alike: same time, same jump.
    g = 1.0 if axis == 0 else 0.0
    box = box_of(geometry, dim)
    c = box / 2
    ea = axis_vec(dim, axis)
    rA = c.copy()
    rB = c.copy()
    rA[axis], rB[axis] = 0.8, box[axis] - 0.7
    s = scripted_system(geometry, [rA, rB], [-ea, ea], e_n=0.5, g=g, cell_size=cell_size)
    assert s.cellc[0, axis] == 0 and s.cellc[1, axis] == s.ncell[axis] - 1  # far apart as cells go
    run_until(s, 0.25)
    assert_log(s, [(0.25, PAIR, 0, 1)])
    r, _ = s.positions_at(0.25)
    shift = 0.5 * g * 0.25 ** 2
    assert r[0, axis] == pytest.approx(0.55 + shift * (axis == 0), abs=TOL)
    assert r[1, axis] == pytest.approx(box[axis] - 0.45 + shift * (axis == 0), abs=TOL)
    gx = 0.25 * g * axis_vec(dim, 0)
    np.testing.assert_allclose(s.velocities_at(0.25), [0.5 * ea + gx, -0.5 * ea + gx], rtol=0, atol=TOL)


# --- walls -------------------------------------------------------------------------------------
WALL_CASES = [("channel", 1, 0), ("channel", 1, 1), ("plates", 1, 0), ("plates", 1, 1),
              ("duct", 1, 0), ("duct", 1, 1), ("duct", 2, 0), ("duct", 2, 1)]


@pytest.mark.parametrize("g", [0.0, 1.0])
@pytest.mark.parametrize("geometry, axis, side", WALL_CASES)
def test_particle_onto_a_wall(geometry, axis, side, g):
    # 2 from the contact plane, moving towards the wall at 1: hits at t = 2.5 whatever g (walls are
    # parallel to g). Normal -> -e_w u_n; x (with the g t it gained) -> -beta_w u_x; the other
    # tangential component (3D) -> -beta_w_span u. e_w, beta_w and beta_w_span all differ.
    dim = 2 if geometry == "channel" else 3
    box = box_of(geometry, dim)
    e_w, beta, beta_span = 0.7, 0.3, -0.4
    r = box / 2
    r[axis] = 3.0 if side == 0 else box[axis] - 3.0
    v = np.zeros(dim)
    v[0] = 0.5
    v[axis] = -1.0 if side == 0 else 1.0
    span = 3 - axis if dim == 3 else None  # z on a y-wall, y on a z-wall
    cfg = dict(e_w=e_w, beta_w=beta, g=g)
    if dim == 3:
        v[span] = 0.2
        cfg["beta_w_span"] = beta_span
    s = scripted_system(geometry, [r], [v], **cfg)
    run_until(s, 3.0)
    assert_log(s, [(2.5, WALL, 0, 2 * axis + side)])
    before = v.copy()
    before[0] += 2.5 * g
    after = before.copy()
    after[axis] = -e_w * before[axis]
    after[0] = -beta * before[0]
    rule = [e_w if c == axis else (beta if c == 0 else beta_span) for c in range(dim)]
    if dim == 3:
        after[span] = -beta_span * before[span]
    expected_v = after.copy()
    expected_v[0] += 0.5 * g
    np.testing.assert_allclose(s.velocities_at(3.0)[0], expected_v, rtol=0, atol=TOL)
    contact = 0.5 if side == 0 else box[axis] - 0.5
    assert s.positions_at(3.0)[0][0, axis] == pytest.approx(contact + 0.5 * after[axis], abs=TOL)
    # wall ledgers: impulse = the velocity jump, loss = sum (1 - rule^2) u^2 / 2
    np.testing.assert_allclose(s.acc[codes.A_WALL_IMPULSE:codes.A_WALL_IMPULSE + dim], after - before,
                               rtol=0, atol=TOL)
    loss = 0.5 * sum((1.0 - k * k) * u * u for k, u in zip(rule, before))
    assert s.acc[codes.A_ELOSS_WALL] == pytest.approx(loss, abs=TOL)
    assert s.ncoll[0] == 1 and s.counts[codes.C_WALL] == 1


def test_wall_rule_at_both_walls_of_a_narrow_channel():
    # W = 3: bounces between y = 0.5 and 2.5 every 2 time units at |v_y| = 1, elastic and rough
    # (beta_w = +1 reverses u_x each time): 5 bounces by t = 10, sides alternating.
    s = scripted_system("channel", [[6.0, 1.5]], [[0.25, 1.0]], W_d=3.0, L_W=4.0, beta_w=1.0)
    run_until(s, 10.0)
    assert_log(s, [(1.0 + 2 * k, WALL, 0, 3 - (k % 2)) for k in range(5)])
    np.testing.assert_allclose(s.velocities_at(10.0)[0], [-0.25, -1.0], rtol=0, atol=TOL)


@pytest.mark.parametrize("beta_span", [0.5, -0.5])
@pytest.mark.parametrize("vz", [0.3, -0.3])
def test_duct_corner_contact_ends(beta_span, vz):
    # A centre exactly in a duct corner (touching y = 0 and z = 0) moving into the y-wall. Applied
    # one wall at a time with beta_span > 0, the span rule reverses u_z into the z-wall, whose span
    # rule reverses u_y into the y-wall, ... at zero time until the velocities underflow (the
    # particle is left glued to the corner). Whatever the corner rule, the contact must end after
    # at most one collision with each wall, with the particle leaving both walls, energy booked.
    v0 = np.array([0.3, -1.0, vz])
    s = scripted_system("duct", [[4.5, 0.5, 0.5]], [v0], e_w=0.9, beta_w=0.3, beta_w_span=beta_span)
    run_until(s, 0.5)
    log = event_log(s)
    assert 1 <= len(log) <= 2 and np.all(log[:, 0] == 0.0) and np.all(log[:, 1] == WALL)
    v = s.velocities_at(0.5)[0]
    assert v[1] > 0.1 and v[2] > 0.01, v  # leaving both walls, not glued to the corner
    ke0, ke = 0.5 * np.dot(v0, v0), 0.5 * np.dot(v, v)
    assert ke + s.acc[codes.A_ELOSS_WALL] == pytest.approx(ke0, abs=TOL)
    np.testing.assert_allclose(s.acc[codes.A_WALL_IMPULSE:codes.A_WALL_IMPULSE + 3], v - v0, rtol=0, atol=TOL)


# --- cell crossings ----------------------------------------------------------------------------
@pytest.mark.parametrize("geometry", ["periodic", "channel"])
@pytest.mark.parametrize("x0, vx, g, up", [
    (2.3, 0.4, 0.7, True),  # moving up
    (2.3, -0.7, 1.0, True),  # moving down, turns before x = 2 (0.49 < 2 g 0.3), leaves through 3
    (2.3, -0.9, 1.0, False),  # moving down fast enough to leave through x = 2
    (11.6, 0.5, 1.0, True),  # through x = L: wraps to 0, image +1
    (0.3, -2.0, 1.0, False),  # through x = 0: wraps to L, image -1
])
def test_streamwise_crossing_under_gravity(geometry, x0, vx, g, up):
    # Cells of side 1 in a 12-long box; the crossing time is the first root of the parabola at the
    # cell edge: x0 + vx t + g t^2/2 = edge.
    W = 12.0 if geometry == "periodic" else 8.0
    s = scripted_system(geometry, [[x0, 3.5]], [[vx, 0.0]], g=g, W_d=W, L_W=12.0 / W, cell_size=1.0,
                        cell_aspect=1.0)
    L, cell = 12.0, math.floor(x0)
    assert s.ncell[0] == 12 and s.cellc[0, 0] == cell
    edge = cell + 1.0 if up else float(cell)
    disc = vx * vx - 2.0 * g * (x0 - edge)
    t_cross = (-vx + math.sqrt(disc)) / g if up else (-vx - math.sqrt(disc)) / g
    status, n = advance(s, max_events=1)
    assert (status, n) == (codes.ST_MAX_EVENTS, 1)
    assert s.counts[codes.C_CROSS] == 1 and s.counts[codes.C_LOG] == 0  # a crossing is not logged
    assert s.t == pytest.approx(t_cross, rel=1e-13)
    new_cell = (cell + (1 if up else -1)) % 12
    wrap = (cell + (1 if up else -1)) // 12  # +1 through L, -1 through 0
    assert s.cellc[0, 0] == new_cell and s.image[0, 0] == wrap
    # the stored x is the edge in the new cell's frame: [0, L) after a wrap
    assert s.P[0, codes.X] == pytest.approx(edge - wrap * L, abs=1e-12)
    x_unwrapped = s.unwrapped_positions_at(s.t)[0, 0]
    assert x_unwrapped == pytest.approx(edge, abs=1e-12)


def test_many_crossings_follow_the_parabola():
    # x0 = 2.3, vx = -3, g = 1: down to x = -2.2 at t = 3 (crosses 2, 1, 0, -1, -2), then up to
    # x(10) = 22.3 (crosses -2 ... 22: 25 edges). y: 6.5 -> 10.2 at v_y = 0.37 (7, 8, 9, 10).
    s = scripted_system("periodic", [[2.3, 6.5]], [[-3.0, 0.37]], g=1.0, cell_size=1.0)
    run_until(s, 10.0)
    assert s.counts[codes.C_CROSS] == 5 + 25 + 4
    r, image = s.positions_at(10.0)
    assert image.tolist() == [[1, 0]]
    np.testing.assert_allclose(r, [[22.3 - 12.0, 10.2]], rtol=0, atol=1e-12)
    assert s.cellc[0, :2].tolist() == [10, 10]
    np.testing.assert_allclose(s.velocities_at(10.0), [[7.0, 0.37]], rtol=0, atol=1e-12)


# --- TC model ----------------------------------------------------------------------------------
TC = 0.2  # large, so that scripted gaps can sit 1% either side of it


@pytest.mark.parametrize("factor, elastic", [(0.99, True), (1.01, False)])
def test_tc_pair_after_pair_recent_partner_predicts(factor, elastic):
    # A (speed 1) hits B at t1 = 1 (e = 0.5: A 0.25, B 0.75); B hits resting C at t2 = t1 + delta.
    # delta < t_c: elastic, B stops and C takes 0.75; else C gets (1+e)/2 0.75, B (1-e)/2 0.75.
    delta = factor * TC
    s = scripted_system("periodic", [[3.5, 6.5], [5.5, 6.5], [6.5 + 0.75 * delta, 6.5]],
                        [[1.0, 0.0], [0.0, 0.0], [0.0, 0.0]], e_n=0.5, t_c=TC)
    t2 = 1.0 + delta
    run_until(s, t2 + 0.05)
    assert_log(s, [(1.0, PAIR, 0, 1), (t2, PAIR, 1, 2)])
    assert event_log(s)[1, 2] == 1  # B, whose previous collision is recent, processed the event
    vB, vC = (0.0, 0.75) if elastic else (0.1875, 0.5625)
    np.testing.assert_allclose(s.velocities_at(s.t)[1:, 0], [vB, vC], rtol=0, atol=TOL)
    assert s.counts[codes.C_TC_ELASTIC] == int(elastic)
    loss = 0.1875 + (0.0 if elastic else 0.25 * 0.75 * 0.75 ** 2)
    assert s.acc[codes.A_ELOSS_PAIR] == pytest.approx(loss, abs=TOL)


@pytest.mark.parametrize("factor, elastic", [(0.99, True), (1.01, False)])
def test_tc_pair_after_pair_other_partner_predicts(factor, elastic):
    # As above, but C comes in fast (-3) from two cells away: at t1, B's rescan cannot see C, and
    # C finds B only when it crosses into B's neighbourhood. So C (no recent collision) processes
    # the event and its partner B is the recent one: the rule must look at both partners.
    delta = factor * TC
    s = scripted_system("periodic", [[3.5, 6.5], [5.5, 6.5], [9.5 + 3.75 * delta, 6.5]],
                        [[1.0, 0.0], [0.0, 0.0], [-3.0, 0.0]], e_n=0.5, t_c=TC, cell_size=1.0)
    t2 = 1.0 + delta
    run_until(s, t2 + 0.01)
    assert_log(s, [(1.0, PAIR, 0, 1), (t2, PAIR, 1, 2)])
    assert event_log(s)[1, 2] == 2  # C processed the event
    vB, vC = (-3.0, 0.75) if elastic else (-2.0625, -0.1875)
    np.testing.assert_allclose(s.velocities_at(s.t)[1:, 0], [vB, vC], rtol=0, atol=TOL)
    assert s.counts[codes.C_TC_ELASTIC] == int(elastic)


@pytest.mark.parametrize("factor, elastic", [(0.99, True), (1.01, False)])
def test_tc_pair_after_wall(factor, elastic):
    # B bounces off y = 0 at t1 = 0.1 (e_w = 0.6: up at 0.6), then meets resting C at t1 + delta.
    delta = factor * TC
    s = scripted_system("channel", [[6.0, 0.6], [6.0, 1.5 + 0.6 * delta]], [[0.0, -1.0], [0.0, 0.0]],
                        e_n=0.5, e_w=0.6, beta_w=0.3, t_c=TC)
    t2 = 0.1 + delta
    run_until(s, t2 + 0.01)
    assert_log(s, [(0.1, WALL, 0, 2), (t2, PAIR, 0, 1)])
    vB, vC = (0.0, 0.6) if elastic else (0.15, 0.45)
    np.testing.assert_allclose(s.velocities_at(s.t)[:, 1], [vB, vC], rtol=0, atol=TOL)
    assert s.counts[codes.C_TC_ELASTIC] == int(elastic)


@pytest.mark.parametrize("factor, elastic", [(0.99, True), (1.01, False)])
def test_tc_wall_after_pair(factor, elastic):
    # A hits B (both drifting at u_x = 0.3) at t1 = 0.5 and sends it down at 0.75; B reaches the
    # wall at t1 + delta. Within t_c the wall is elastic and smooth (u_y -> +0.75, u_x kept),
    # otherwise e_w = 0.6 and beta_w = 0.3 (u_y -> 0.45, u_x -> -0.09).
    delta = factor * TC
    yB = 0.5 + 0.75 * delta
    s = scripted_system("channel", [[6.0, yB + 1.5], [6.0, yB]], [[0.3, -1.0], [0.3, 0.0]],
                        e_n=0.5, e_w=0.6, beta_w=0.3, t_c=TC)
    t2 = 0.5 + delta
    run_until(s, t2 + 0.01)
    assert_log(s, [(0.5, PAIR, 0, 1), (t2, WALL, 1, 2)])
    expected = [0.3, 0.75] if elastic else [-0.09, 0.45]
    np.testing.assert_allclose(s.velocities_at(s.t)[1], expected, rtol=0, atol=TOL)
    assert s.counts[codes.C_TC_ELASTIC] == int(elastic)
    assert (s.acc[codes.A_ELOSS_WALL] == 0.0) == elastic


@pytest.mark.parametrize("t_c, elastic", [(TC, True), (0.0, False)])
def test_tc_zero_switches_the_rule_off(t_c, elastic):
    # The first TC case with delta = 0.01, far inside t_c = 0.2: elastic with the rule, inelastic
    # (B keeps (1-e)/2 0.75, C gets (1+e)/2 0.75) with t_c = 0.
    delta = 0.01
    s = scripted_system("periodic", [[3.5, 6.5], [5.5, 6.5], [6.5 + 0.75 * delta, 6.5]],
                        [[1.0, 0.0], [0.0, 0.0], [0.0, 0.0]], e_n=0.5, t_c=t_c)
    run_until(s, 1.0 + delta + 0.01)
    assert_log(s, [(1.0, PAIR, 0, 1), (1.0 + delta, PAIR, 1, 2)])
    vB, vC = (0.0, 0.75) if elastic else (0.1875, 0.5625)
    np.testing.assert_allclose(s.velocities_at(s.t)[1:, 0], [vB, vC], rtol=0, atol=TOL)
    assert s.counts[codes.C_TC_ELASTIC] == int(elastic)
