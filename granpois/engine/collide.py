"""Resolution: "run the event" -- move the particles it touches to its time and apply the rule.

Each rule returns a status code (0 = fine); the loop passes errors up to Python.
"""

import math

from .codes import (A_ELOSS_PAIR, A_PATH, A_ELOSS_WALL, A_UFRAME, A_VIRIAL, A_WALL_IMPULSE, C_TC_ELASTIC, P_BETA,
                    NACC, NSTRESS, P_BETA_SPAN, P_COLLAPSE_COUNT, P_COLLAPSE_DT, P_EN, P_EW, P_G, P_OVERLAP_TOL, P_TC,
                    S_XX, S_XY, S_YY, ST_COLLAPSE, ST_NONFINITE, ST_OVERLAP, ST_WALL_PENETRATION, TLAST, TLOC, VX, X)
from .jit import kernel
from .predict import state_at


@kernel
def move_to(P, i, t, g, acc):
    """Bring particle i's stored state to time t (the delayed update); add the distance to the path sum.

    The path is the lab-frame chord between events; cell crossings split long parabolic flights, so
    the sum approaches the arc length (the measured mean free path uses it).
    """
    x, y, z, vx, vy, vz = state_at(P, i, t, g)
    dx, dy, dz = x - P[i, 0] + acc[A_UFRAME] * (t - P[i, TLOC]), y - P[i, 1], z - P[i, 2]
    acc[A_PATH] += math.sqrt(dx * dx + dy * dy + dz * dz)
    P[i, 0], P[i, 1], P[i, 2], P[i, 3], P[i, 4], P[i, 5], P[i, TLOC] = x, y, z, vx, vy, vz, t


@kernel
def _kahan_add(acc, k, value):
    """acc[k] += value with the compensation kept in acc[k + 1]: ledgers close to round-off."""
    y = value - acc[k + 1]
    s = acc[k] + y
    acc[k + 1] = (s - acc[k]) - y
    acc[k] = s


@kernel
def _note_collision(P, i, t, rapid, params):
    """Record a collision of i for the TC rule and collapse detection; True if i is collapsing."""
    if t - P[i, TLAST] < params[P_COLLAPSE_DT]:
        rapid[i] += 1
    else:
        rapid[i] = 0
    P[i, TLAST] = t
    return rapid[i] > params[P_COLLAPSE_COUNT]


@kernel
def _within_tc(P, i, t, params):
    tc = params[P_TC]
    return tc > 0.0 and t - P[i, TLAST] < tc


@kernel
def _stress_profile(acc, y_i, dy, px, py, rx, width):
    """Add one collision's momentum transfer to the collisional stress bins across y.

    Particle i (at y_i) gained (px, py) from j at y_i - dy; the transfer flows along the segment
    between them, so each bin gets dp_a r_b times the fraction of the segment inside it.
    """
    nb = (acc.shape[0] - NACC) // NSTRESS
    h = width / nb
    lo, hi = min(y_i, y_i - dy), max(y_i, y_i - dy)
    k0 = min(max(int(lo / h), 0), nb - 1)
    k1 = min(max(int(hi / h), 0), nb - 1)
    for k in range(k0, k1 + 1):
        frac = 1.0 if k0 == k1 else (min(hi, (k + 1) * h) - max(lo, k * h)) / (hi - lo)
        base = NACC + NSTRESS * k
        acc[base + S_XX] += frac * px * rx
        acc[base + S_XY] += frac * px * dy
        acc[base + S_YY] += frac * py * dy


@kernel
def collide_pair(i, j, t, p, geo, led):
    """Smooth inelastic pair collision of slots i and j at time t: u_i' = u_i - (1+e)/2 (u_ij.n) n,
    and the opposite for j. Moves both to t and writes their P rows, ncoll, rapid, and the ledgers'
    accumulators and counters. Returns 0, -1 (no approach: nothing done) or an error status (then
    led.info holds the slots)."""
    P, ncoll, rapid = p.P, p.ncoll, p.rapid
    box, walls, dim = geo.box, geo.walls, geo.dim
    params, acc, counts, info = led.params, led.acc, led.counts, led.info
    g = params[P_G]
    move_to(P, i, t, g, acc)
    move_to(P, j, t, g, acc)
    dr0 = P[i, 0] - P[j, 0]
    dr0 -= box[0] * round(dr0 / box[0])  # x is periodic in every geometry
    dr1 = P[i, 1] - P[j, 1]
    if not walls[1]:
        dr1 -= box[1] * round(dr1 / box[1])
    dr2 = 0.0
    if dim == 3:
        dr2 = P[i, 2] - P[j, 2]
        if not walls[2]:
            dr2 -= box[2] * round(dr2 / box[2])
    d = (dr0, dr1, dr2)
    r2 = dr0 * dr0 + dr1 * dr1 + dr2 * dr2
    tol = 1.0 - params[P_OVERLAP_TOL]
    if r2 < tol * tol:
        info[0], info[1] = i, j
        return ST_OVERLAP
    b = 0.0
    for a in range(dim):
        b += d[a] * (P[i, VX + a] - P[j, VX + a])
    if b >= 0.0:
        return -1  # grazing contact lost to round-off: nothing to do, both are re-predicted
    e = params[P_EN]
    if _within_tc(P, i, t, params) or _within_tc(P, j, t, params):
        e = 1.0  # TC model: a collision within t_c of either partner's last one is elastic
        counts[C_TC_ELASTIC] += 1
    # Impulse with the actual |r|^2 (not d^2): momentum conserved exactly even at a round-off overlap.
    f = 0.5 * (1.0 + e) * b / r2
    for a in range(dim):
        P[i, VX + a] -= f * d[a]
        P[j, VX + a] += f * d[a]
        for c in range(dim):
            acc[A_VIRIAL + 3 * a + c] += -d[a] * f * d[c]  # r_ij (x) dp_i, dp_i = -f r_ij
    if acc.shape[0] > NACC:
        _stress_profile(acc, P[i, 1], dr1, -f * dr0, -f * dr1, dr0, box[1])
    _kahan_add(acc, A_ELOSS_PAIR, 0.25 * (1.0 - e * e) * b * b / r2)
    ncoll[i] += 1
    ncoll[j] += 1
    collapse_i = _note_collision(P, i, t, rapid, params)
    collapse_j = _note_collision(P, j, t, rapid, params)
    for a in range(dim):
        if not (abs(P[i, VX + a]) < 1e300 and abs(P[j, VX + a]) < 1e300):
            info[0], info[1] = i, j
            return ST_NONFINITE
    if collapse_i or collapse_j:
        info[0], info[1] = i, j
        return ST_COLLAPSE
    return 0


@kernel
def _corner_side(P, i, c, box, walls, tol):
    """-1 if particle i also touches a wall across axis c (a duct corner): 0 lower, 1 upper wall."""
    if not walls[c]:
        return -1
    if abs(P[i, X + c] - 0.5) <= tol:
        return 0
    if abs(P[i, X + c] - (box[c] - 0.5)) <= tol:
        return 1
    return -1


@kernel
def collide_wall(i, code, t, p, geo, led):
    """Wall rule for slot i at time t on wall `code` (2*axis + side): normal component -> -e_w u_n;
    stream-wise -> -beta_w u_x; span-wise -> -beta_span u. Writes what `collide_pair` writes, for i;
    returns 0, -1 (already leaving) or an error status.

    In a duct corner (touching the other wall too, within the overlap tolerance) the span-wise
    component is the other wall's normal: it is reflected away from that wall with e_w instead.
    Otherwise, with beta_span > 0, the rule would send the particle back into the other wall, and
    that wall back into this one, at zero time, for ever.
    """
    P, ncoll, rapid = p.P, p.ncoll, p.rapid
    box, walls, dim = geo.box, geo.walls, geo.dim
    params, acc, counts, info = led.params, led.acc, led.counts, led.info
    move_to(P, i, t, params[P_G], acc)
    a = code >> 1
    side = code & 1
    tol = params[P_OVERLAP_TOL]
    contact = 0.5 if side == 0 else box[a] - 0.5
    if abs(P[i, X + a] - contact) > tol:
        info[0], info[1] = i, code
        return ST_WALL_PENETRATION
    vn = P[i, VX + a]
    if (side == 0 and vn >= 0.0) or (side == 1 and vn <= 0.0):
        return -1  # already leaving the wall (round-off): nothing to do
    e_w, beta, beta_span = params[P_EW], params[P_BETA], params[P_BETA_SPAN]
    if _within_tc(P, i, t, params):
        e_w, beta, beta_span = 1.0, -1.0, -1.0  # TC model: elastic and smooth
        counts[C_TC_ELASTIC] += 1
    ux, uy = P[i, VX], P[i, VX + 1]
    loss = 0.0
    for c in range(dim):
        frame = acc[A_UFRAME] if c == 0 else 0.0  # the rule acts on the velocity relative to the wall: the lab's
        u = P[i, VX + c] + frame
        r = e_w if c == a else (beta if c == 0 else beta_span)
        new = -r * u
        corner = -1 if c == a or c == 0 else _corner_side(P, i, c, box, walls, tol)
        if corner >= 0:
            r = e_w
            new = e_w * abs(u) if corner == 0 else -e_w * abs(u)  # away from the other wall
        P[i, VX + c] = new - frame
        acc[A_WALL_IMPULSE + c] += new - u
        loss += 0.5 * (1.0 - r * r) * u * u
    _kahan_add(acc, A_ELOSS_WALL, loss)
    if a == 1 and acc.shape[0] > NACC:  # the wall's push reaches the centre across the half diameter
        _stress_profile(acc, P[i, 1], P[i, 1] - (0.0 if side == 0 else box[1]), P[i, VX] - ux, P[i, VX + 1] - uy,
                        0.0, box[1])
    ncoll[i] += 1
    if _note_collision(P, i, t, rapid, params):
        info[0], info[1] = i, -1
        return ST_COLLAPSE
    return 0
