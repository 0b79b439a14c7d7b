"""Event-time roots, written to be stable under round-off (Bannerman et al. 2014).

Every function returns a time *from now* that is >= 0, or inf when the event never happens. No
negative times: an overlapping pair that approaches collides now; one that recedes is left alone.
Pair motion is straight even under gravity (both partners feel the same g); walls are parallel to
g, so wall times are linear; only stream-wise cell crossings solve the parabola.
"""

import math

from .jit import kernel

INF = math.inf


@kernel
def pair_time(dx, dy, dz, dvx, dvy, dvz):
    """Time until |dr + dv t| = 1 (contact of unit-diameter spheres), first root only.

    dr = r_i - r_j, dv = v_i - v_j. Uses t = (r^2 - 1)/(-b + sqrt(b^2 - v^2 (r^2 - 1))), b = dr.dv,
    which has no cancellation for b < 0 (the only case that can collide).

    Without branches: every root is computed and the answer selected, as the sign tests are coin
    tosses to the branch predictor (most neighbours in a scan recede or miss).
    """
    b = dx * dvx + dy * dvy + dz * dvz
    f0 = dx * dx + dy * dy + dz * dz - 1.0
    v2 = dvx * dvx + dvy * dvy + dvz * dvz
    disc = b * b - v2 * f0  # (b * b may underflow to 0 when touching: f0 <= 0 collides whatever disc)
    root = f0 / (-b + math.sqrt(max(disc, 0.0)))  # <= 0 when touching or overlapping: collide now
    # receding or moving parallel (even if overlapping), or apart and passing by or grazing: never
    misses = (b >= 0.0) | ((f0 > 0.0) & (disc <= 0.0))
    return INF if misses else max(root, 0.0)


@kernel
def wall_time(r, v, lo, hi):
    """Time until the centre coordinate r (velocity v) reaches lo (moving down) or hi (moving up).

    lo/hi are contact planes (wall +- d/2); pass -inf/inf for a wall that cannot be reached.
    Returns (time, side) with side 0 for lo, 1 for hi.
    """
    if v < 0.0:
        return max(0.0, (r - lo) / -v), 0
    if v > 0.0:
        return max(0.0, (hi - r) / v), 1
    return INF, 0


@kernel
def linear_crossing(r, v, lo, hi):
    """Time until a straight-moving coordinate leaves [lo, hi); returns (time, direction 0 down / 1 up)."""
    if v > 0.0:
        return max(0.0, (hi - r) / v), 1
    if v < 0.0:
        return max(0.0, (lo - r) / v), 0
    return INF, 0


@kernel
def parabolic_crossing(r, v, g, lo, hi):
    """Time until x(t) = r + v t + g t^2 / 2 (g > 0) leaves [lo, hi); returns (time, direction).

    Under g > 0 the particle always reaches hi eventually; it reaches lo first only when it moves
    down fast enough (v^2 > 2 g (r - lo)). Each root is written in its cancellation-free form.
    """
    d_lo = max(0.0, r - lo)
    if v < 0.0:
        disc = v * v - 2.0 * g * d_lo
        if disc >= 0.0:
            return d_lo * 2.0 / (-v + math.sqrt(disc)), 0
    d_hi = max(0.0, hi - r)
    root = math.sqrt(v * v + 2.0 * g * d_hi)
    if v >= 0.0:
        denom = v + root
        return (2.0 * d_hi / denom) if denom > 0.0 else 0.0, 1
    return (root - v) / g, 1
