"""Event-time roots (engine.roots) against analytic and 60-digit references.

Rules under test (validation-anchors §7, Bannerman et al. 2014): never a negative time; touching or
overlapping and approaching collides now; receding never collides, even when overlapping; grazing
(discriminant 0) is a miss; the roots are written without catastrophic cancellation.
"""

import math
from decimal import Decimal, localcontext

import numpy as np
import pytest

from granpois.engine.roots import linear_crossing, pair_time, parabolic_crossing, wall_time

INF = math.inf


def D(x):
    """The exact value of a float as a Decimal."""
    return Decimal(float(x))


def exact_pair_root_from_coefficients(f0, b, v2):
    """First root of v2 t^2 + 2 b t + f0 = 0 with the given (float) coefficients, to 60 digits."""
    with localcontext() as ctx:
        ctx.prec = 60
        f0, b, v2 = D(f0), D(b), D(v2)
        disc = b * b - v2 * f0
        return float(f0 / (-b + disc.sqrt()))


def exact_pair_root(dr, dv):
    """First contact time of |dr + dv t| = 1 for the exact (float) inputs, to 60 digits."""
    with localcontext() as ctx:
        ctx.prec = 60
        dr = [D(x) for x in dr]
        dv = [D(x) for x in dv]
        b = sum(x * y for x, y in zip(dr, dv))
        f0 = sum(x * x for x in dr) - 1
        v2 = sum(y * y for y in dv)
        disc = b * b - v2 * f0
        return float(f0 / (-b + disc.sqrt()))


def kernel_coefficients(dr, dv):
    """f0 = r^2 - 1, b = r.v, v2 = v^2 rounded exactly as the kernel rounds them (same operation order)."""
    dx, dy, dz = (np.float64(x) for x in dr)
    dvx, dvy, dvz = (np.float64(x) for x in dv)
    b = dx * dvx + dy * dvy + dz * dvz
    f0 = dx * dx + dy * dy + dz * dz - 1.0
    v2 = dvx * dvx + dvy * dvy + dvz * dvz
    return float(f0), float(b), float(v2)


def naive_root_from_coefficients(f0, b, v2):
    """The textbook (-b - sqrt(b^2 - v^2 f0)) / v^2: cancels when v^2 f0 << b^2 (near contact)."""
    return (-b - math.sqrt(b * b - v2 * f0)) / v2


def pt(dr, dv):
    return pair_time(*(float(x) for x in dr), *(float(x) for x in dv))


# --- pair_time: the scripted cases -------------------------------------------------------------
def test_head_on_pair():
    # |(2,0,0) + (-1,0,0) t| = 1 at t = 1; every step of the formula is exact in binary
    assert pt((2, 0, 0), (-1, 0, 0)) == 1.0
    assert pt((0, -3, 0), (0, 2, 0)) == 1.0
    assert pt((0, 0, 1.5), (0, 0, -0.25)) == 2.0


def test_oblique_pair_matches_analytic():
    # (3 - t)^2 + 0.5^2 = 1  =>  t = 3 - sqrt(3/4); a few ulp of round-off allowed
    assert pt((3.0, 0.5, 0.0), (-1.0, 0.0, 0.0)) == pytest.approx(3.0 - math.sqrt(0.75), rel=1e-15)
    # 3D, relative velocity not along an axis: dr = (2, 0.3, -0.4), dv = -(1, 0.1, -0.1) * 2
    dr, dv = (2.0, 0.3, -0.4), (-2.0, -0.2, 0.2)
    assert pt(dr, dv) == pytest.approx(exact_pair_root(dr, dv), rel=1e-15)


def test_grazing_pair_misses():
    # impact parameter exactly 1: b^2 - v^2 (r^2 - 1) = 9 - 9 = 0 -> a graze is not a collision
    assert pt((3.0, 1.0, 0.0), (-1.0, 0.0, 0.0)) == INF
    assert pt((3.0, 1.5, 0.0), (-1.0, 0.0, 0.0)) == INF  # passes by


def test_receding_and_parallel_pairs_never_collide():
    assert pt((2.0, 0.0, 0.0), (1.0, 0.0, 0.0)) == INF
    assert pt((2.0, 0.0, 0.0), (0.0, 1.0, 0.0)) == INF  # b = 0: moving sideways
    assert pt((2.0, 0.0, 0.0), (0.0, 0.0, 0.0)) == INF  # at rest


def test_touching_pair():
    assert pt((1.0, 0.0, 0.0), (-1.0, 0.0, 0.0)) == 0.0  # approaching: now
    assert pt((0.6, 0.8, 0.0), (-1.0, -1.0, 0.0)) == 0.0  # 0.6^2 + 0.8^2 rounds to <= 1
    assert pt((1.0, 0.0, 0.0), (1.0, 0.0, 0.0)) == INF  # receding: never


def test_touching_pair_approaching_slower_than_round_off_still_collides_now():
    # In an inelastic collapse relative speeds fall towards 1e-160 and below; b^2 then underflows to
    # 0, so the discriminant is 0 too, and only the test on the distance says "collide now".
    assert pt((1.0, 0.0, 0.0), (-1e-170, 0.0, 0.0)) == 0.0
    assert pt((1.0 - 1e-12, 0.0, 0.0), (-1e-170, 0.0, 0.0)) == 0.0
    assert pt((1.0 + 1e-12, 0.0, 0.0), (-1e-170, 0.0, 0.0)) == INF  # apart: b^2 - v^2 f0 < 0, a miss


def test_overlapping_pair_collides_now_only_when_approaching():
    r = 1.0 - 1e-12
    assert pt((r, 0.0, 0.0), (-1.0, 0.0, 0.0)) == 0.0
    assert pt((0.0, r, 0.0), (0.3, -2.0, 0.1)) == 0.0
    assert pt((r, 0.0, 0.0), (1.0, 0.0, 0.0)) == INF
    assert pt((0.5, 0.0, 0.0), (1e-3, 5.0, 0.0)) == INF  # deep overlap, receding: left alone


def test_pair_time_is_never_negative():
    rng = np.random.default_rng(7)
    for _ in range(3000):
        dr = rng.normal(size=3) * rng.choice([0.3, 1.0, 3.0])
        dv = rng.normal(size=3) * 10.0 ** rng.uniform(-6, 6)
        t = pt(dr, dv)
        assert t >= 0.0
        if math.isfinite(t) and np.dot(dr, dr) > 1.0:
            end = dr + dv * t  # contact really is reached there, to round-off
            assert np.dot(end, end) == pytest.approx(1.0, abs=1e-9)


# --- pair_time against 60-digit roots ---------------------------------------------------------
def near_contact_cases(n, seed, gap_range=(-15.0, 0.0), speed_range=(-8.0, 8.0)):
    """n approaching, hitting pairs: |dr| - 1 log-uniform in 10^gap_range, |dv| in 10^speed_range,
    impact parameter u|dr| with u <= 0.95 (clear of grazing, where the root is ill-conditioned)."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(n):
        normal = rng.normal(size=3)
        normal /= np.linalg.norm(normal)
        side = rng.normal(size=3)
        side -= np.dot(side, normal) * normal
        side /= np.linalg.norm(side)
        r = 1.0 + 10.0 ** rng.uniform(*gap_range)
        sin = rng.uniform(0.0, 0.95) / r
        speed = 10.0 ** rng.uniform(*speed_range)
        dr = r * normal
        dv = speed * (-math.sqrt(1.0 - sin * sin) * normal + sin * side)
        cases.append((dr, dv))
    return cases


def test_pair_time_matches_high_precision_root_of_its_coefficients():
    # Near contact, r^2 - 1 itself carries a rounding error ~eps/(|r|-1) relative: that is the
    # conditioning of the input, not of the formula. So the formula is checked on the coefficients
    # (f0, b, v2) the kernel computes: its only further roundings are b^2 - v^2 f0, sqrt, a sum of
    # two positives and a division, a few ulp in all -> rel 1e-12 leaves a factor 1e3 of margin.
    # The textbook formula on the same coefficients loses ~eps b^2/(v^2 f0) to cancellation.
    worst_stable, worst_naive = 0.0, 0.0
    for dr, dv in near_contact_cases(3000, seed=11):
        f0, b, v2 = kernel_coefficients(dr, dv)
        exact = exact_pair_root_from_coefficients(f0, b, v2)
        stable = pt(dr, dv)
        worst_stable = max(worst_stable, abs(stable - exact) / exact)
        worst_naive = max(worst_naive, abs(naive_root_from_coefficients(f0, b, v2) - exact) / exact)
    assert worst_stable <= 1e-12
    assert worst_naive > 1e-4  # the cancellation the stable form avoids is real, and large


def test_pair_time_matches_high_precision_root_of_exact_inputs():
    # End to end from the exact float inputs, for gaps |r| - 1 >= 1e-3 where rounding r^2 - 1 costs
    # at most ~eps/1e-3 ~ 1e-13 relative: rel 1e-12.
    worst = 0.0
    for dr, dv in near_contact_cases(2000, seed=12, gap_range=(-3.0, 0.0)):
        exact = exact_pair_root(dr, dv)
        worst = max(worst, abs(pt(dr, dv) - exact) / exact)
    assert worst <= 1e-12


def test_naive_formula_fails_visibly_in_a_cancellation_case():
    # Gap 2^-40 ~ 1e-12, fast: the naive root keeps ~4 significant digits, the stable one ~12.
    # (r^2 - 1 = 2^-39 + 2^-80 rounds to 2^-39: an input error of 2^-41 ~ 5e-13 relative, which
    # bounds what any formula can do from these inputs.)
    dr, dv = (1.0 + 2.0 ** -40, 0.0, 0.0), (-3000.0, 1000.0, 500.0)
    exact = exact_pair_root(dr, dv)
    f0, b, v2 = kernel_coefficients(dr, dv)
    naive = naive_root_from_coefficients(f0, b, v2)
    assert abs(pt(dr, dv) - exact) / exact < 1e-12
    assert abs(naive - exact) / exact > 1e-6


# --- walls and cell crossings ------------------------------------------------------------------
def test_wall_time():
    # contact planes lo = 0.5, hi = W - 0.5 = 7.5
    assert wall_time(3.0, -1.0, 0.5, 7.5) == (2.5, 0)
    assert wall_time(3.0, 0.5, 0.5, 7.5) == (9.0, 1)
    assert wall_time(3.0, 0.0, 0.5, 7.5)[0] == INF
    assert wall_time(3.0, 1.0, 0.5, INF)[0] == INF  # no wall on that side (not in the last cell)
    # a round-off step past the contact plane: collide now, never in the past
    assert wall_time(0.5 - 1e-15, -1.0, 0.5, 7.5) == (0.0, 0)
    assert wall_time(7.5 + 1e-15, 2.0, 0.5, 7.5) == (0.0, 1)


def test_linear_crossing():
    assert linear_crossing(2.25, 0.5, 2.0, 3.0) == (1.5, 1)
    assert linear_crossing(2.25, -0.5, 2.0, 3.0) == (0.5, 0)
    assert linear_crossing(2.25, 0.0, 2.0, 3.0)[0] == INF
    assert linear_crossing(3.0 + 1e-15, 1.0, 2.0, 3.0) == (0.0, 1)  # past the edge: now
    assert linear_crossing(2.0 - 1e-15, -1.0, 2.0, 3.0) == (0.0, 0)
    assert linear_crossing(2.5, 1.0, -INF, INF)[0] == INF  # a walled end cell: nothing to cross


def exact_parabola_roots(r, v, g, level):
    """Real roots t of r + v t + g t^2/2 = level (60 digits), ascending; [] if none."""
    with localcontext() as ctx:
        ctx.prec = 60
        r, v, g, level = D(r), D(v), D(g), D(level)
        disc = v * v - 2 * g * (r - level)
        if disc < 0:
            return []
        s = disc.sqrt()
        return sorted([float((-v - s) / g), float((-v + s) / g)])


@pytest.mark.parametrize("r, v, g, lo, hi, direction", [
    (2.3, 0.4, 0.7, 2.0, 3.0, 1),  # moving up
    (2.3, 0.0, 1.0, 2.0, 3.0, 1),  # from rest
    (2.3, -0.7, 1.0, 2.0, 3.0, 1),  # moving down, turns around before lo (0.49 < 2 g 0.3)
    (2.3, -0.9, 1.0, 2.0, 3.0, 0),  # moving down fast enough to leave through lo (0.81 > 0.6)
    (2.3, -1e-3, 1e-5, 2.0, 3.0, 1),  # slow: turns before lo (1e-6 < 2 g 0.3 = 6e-6) ...
    (2.3, -1e-3, 1e-6, 2.0, 3.0, 0),  # ... unless gravity is weaker (1e-6 > 6e-7)
    (2.999999999, 50.0, 1.0, 2.0, 3.0, 1),  # near the edge, fast: 2 d/(v + sqrt) avoids cancellation
    (2.000000001, -50.0, 1.0, 2.0, 3.0, 0),  # same at lo
    (1e6 + 0.25, 1e-8, 1.0, 1e6, 1e6 + 1.0, 1),  # far from the origin: only offsets enter
])
def test_parabolic_crossing_matches_analytic(r, v, g, lo, hi, direction):
    t, d = parabolic_crossing(r, v, g, lo, hi)
    assert d == direction
    level = hi if direction == 1 else lo
    roots = [x for x in exact_parabola_roots(r, v, g, level) if x >= 0.0]
    # the crossing is the first non-negative root at that level (the upper level has exactly one);
    # the inputs r - lo, hi - r are exact here, so the roots are well conditioned: rel 1e-13
    expected = roots[0]
    assert t == pytest.approx(expected, rel=1e-13)
    if direction == 1:
        lower = [x for x in exact_parabola_roots(r, v, g, lo) if x >= 0.0]
        assert not lower or lower[0] > t  # it does not reach lo first


def test_parabolic_crossing_edges():
    # at the lower edge moving down: now; at the upper edge moving up: now
    assert parabolic_crossing(2.0, -1.0, 1.0, 2.0, 3.0) == (0.0, 0)
    assert parabolic_crossing(3.0, 1.0, 1.0, 2.0, 3.0) == (0.0, 1)
    # a round-off step outside the cell: never a negative time
    assert parabolic_crossing(2.0 - 1e-15, -1.0, 1.0, 2.0, 3.0) == (0.0, 0)
    assert parabolic_crossing(3.0 + 1e-15, 1.0, 1.0, 2.0, 3.0) == (0.0, 1)
    # at the lower edge at rest (turning point): gravity takes it up, through hi at sqrt(2/g)
    t, d = parabolic_crossing(2.0, 0.0, 1.0, 2.0, 3.0)
    assert d == 1 and t == pytest.approx(math.sqrt(2.0), rel=1e-15)


def test_parabolic_crossing_never_negative_and_lands_on_the_edge():
    rng = np.random.default_rng(3)
    for _ in range(3000):
        lo = rng.uniform(-50, 50)
        w = rng.uniform(1.0, 5.0)
        r = lo + w * rng.uniform(0.0, 1.0)
        v = rng.normal() * 10.0 ** rng.uniform(-4, 2)
        g = 10.0 ** rng.uniform(-6, 1)
        t, d = parabolic_crossing(r, v, g, lo, lo + w)
        assert 0.0 <= t < INF
        x = r + v * t + 0.5 * g * t * t
        # the landing point is the edge to round-off of the terms (|r|, |v t|, g t^2/2)
        scale = abs(r) + abs(v * t) + 0.5 * g * t * t
        assert x == pytest.approx(lo + w if d == 1 else lo, abs=1e-12 * scale)
