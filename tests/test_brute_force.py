"""The engine's fast path (cells, candidate caching, calendar, delayed updates) against brute force.

Event by event: from the engine's own state projected to its current time, tests/naive.py finds the
next collision by trying every pair (minimum image and, if needed, neighbouring images) and every
wall; then the engine is stepped one event at a time (crossings and stale events are not logged)
until its log grows by one collision, which must be the same (kind, partners) at the same time.
Comparing long trajectories would be meaningless (chaos); comparing from the engine's own state
each time is exact, so a single missed or spurious event fails the test.

Tolerance: both sides compute the same contact time from the same state, by different formulas and
different projections to the common time; their difference is round-off amplified by at most
~1/|relative normal speed|, far below 1e-9 * max(1, t) except in a graze. Events closer than that
to each other count as ties (either order is right).

Systems: random non-overlapping placements (no lattice symmetry, so no exact ties), Gaussian
velocities, e_n = 0.8, rough-ish walls, t_c = 0. Per dimension > 2 x 10^4 collisions are compared.
"""

import pytest

import naive
from granpois.engine import codes
from granpois.testing import advance, random_system

TOL = 1e-9

# (geometry, dim, N, g): 2D channel 8 x 12 (nu ~ 0.25), periodic 12 x 12 (nu ~ 0.22); 3D plates and
# duct 9 x 6 x 6 (nu ~ 0.1), periodic 7^3 (nu ~ 0.14). Each with auto cells and with cells of side
# 1 (many crossings: the candidate kept across a crossing and the layer scan get exercised).
CASES = [(geom, dim, n, g) for geom, dim, n in [("channel", 2, 30), ("periodic", 2, 40), ("plates", 3, 60),
                                                ("duct", 3, 60), ("periodic", 3, 90)]
         for g in (0.0, 1.0)]
COLLISIONS = {2: 2600, 3: 1800}  # per (case, cell size): 2D 4 x 2 x 2600, 3D 6 x 2 x 1800 >= 2 x 10^4


def no_ops(system):
    """Events that were neither a collision, a crossing nor stale: pair/wall events dropped as a
    graze lost to round-off (the rule found the pair no longer approaching)."""
    c = system.counts
    return int(c[codes.C_EVENTS] - c[codes.C_PAIR] - c[codes.C_WALL] - c[codes.C_CROSS] - c[codes.C_STALE])


def step_to_next_collision(system, t_limit):
    """Advance one event at a time until the log grows; returns the new row (t, kind, i, j)."""
    logged = system.counts[codes.C_LOG]
    while system.counts[codes.C_LOG] == logged:
        status, n = advance(system, max_events=1)
        assert (status, n) == (codes.ST_MAX_EVENTS, 1), (status, system.info)
        # the engine must not move on past the brute-force collision without processing it
        assert system.t <= t_limit, f"engine at t = {system.t} passed the brute-force event at {t_limit}"
    t, kind, i, j = system.log[logged]
    return float(t), int(kind), int(i), int(j)


def key(kind, i, j):
    return (kind, min(i, j), max(i, j)) if kind == codes.PAIR else (kind, i, j)


def compare(system, n_collisions, tally):
    """Compare the next n_collisions of `system` with brute force; count kinds and skips in `tally`."""
    t_prev = system.t
    for _ in range(n_collisions):
        window = TOL * max(1.0, system.t)
        candidates = naive.system_candidates(system, window)
        assert candidates, "brute force finds no collision ever"
        dropped = no_ops(system)
        t, kind, i, j = step_to_next_collision(system, candidates[0][0] + window)
        assert t >= t_prev  # time never goes back
        t_prev = t
        if no_ops(system) != dropped:
            tally["skipped"] += 1  # a graze the rule dropped: brute force saw a collision that did not happen
            continue
        matches = [c for c in candidates if key(*c[1:]) == key(kind, i, j)]
        assert matches, f"engine: {(t, kind, i, j)}; brute force: {candidates}"
        assert abs(t - matches[0][0]) <= window, (t, matches[0])
        tally[kind] += 1


@pytest.mark.parametrize("cell_size", [None, 1.0], ids=["auto-cells", "unit-cells"])
@pytest.mark.parametrize("geometry, dim, n, g", CASES)
def test_engine_matches_brute_force_event_by_event(geometry, dim, n, g, cell_size):
    # Several short runs (4 N collisions each, ~8 per particle) rather than one long one: at
    # e_n = 0.8 a long run cools to nearly nothing (and under g a periodic box just free-falls),
    # where events are few and far apart.
    n_collisions = COLLISIONS[dim]
    walls = {} if geometry == "periodic" else dict(e_w=0.9, beta_w=0.3)
    if dim == 3 and geometry != "periodic":
        walls["beta_w_span"] = -0.2
    tally = {codes.PAIR: 0, codes.WALL: 0, "skipped": 0}
    crossings = 0
    seed = 1000 * dim + 100 * (geometry == "periodic") + 10 * (cell_size is None) + int(g)
    done = 0
    while done < n_collisions:
        per_run = min(4 * n, n_collisions - done)
        s = random_system(geometry, n, seed + 10000 * done, dim=dim, e_n=0.8, g=g, t_c=0.0,
                          cell_size=cell_size, log_capacity=per_run + 1, **walls)
        compare(s, per_run, tally)
        crossings += s.counts[codes.C_CROSS]
        done += per_run
    assert tally["skipped"] <= n_collisions // 1000  # grazes lost to round-off are rare
    assert tally[codes.PAIR] > n_collisions // 2
    if geometry != "periodic":
        assert tally[codes.WALL] > 50
    assert crossings > n_collisions // 10
