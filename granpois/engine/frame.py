"""The co-moving frame: simulate a driven channel in a frame that follows its mean flow.

Gravity drives the gas along x, and in the lab frame most events of a developed flow are cell
crossings of the mean flow itself (the thesis' 3D plates at t = 143: 4.9 events per collision with
the best lab-frame cells, mean u_x = 92 against a thermal speed of 11), not the collisions the run is
for. In a frame moving
with the mean velocity the cells move with the gas, and those crossings are gone.

Galilean invariance makes this exact: pair collisions depend on relative positions and velocities
only, gravity is the same in every frame moving at constant velocity, and the walls are planes
along x, so their contact times do not change either; only the wall rule needs the velocity
relative to the wall, which is the lab velocity (collide.collide_wall adds the frame's). P holds
frame positions and velocities; the lab is one offset away (codes.A_UFRAME..A_TFRAME), and every
projection Python reads (state.System) is in the lab frame.

The mean flow accelerates, so the frame is boosted now and then: every params[P_FRAME_EVERY]
events the loop stops (ST_FRAME) and `check` estimates the stream-wise crossings the frame's lag
has caused since the last boost (|mean u_x| x time / cell length, per particle). A boost moves
every particle to the current time and re-predicts all events, which costs about as much as
BOOST_COST crossings per particle; it happens once the lag has cost that much (the ski-rental
rule: never more than twice the best schedule's cost). Checks and boosts happen at event counts,
so the trajectory does not depend on how a run is cut into calls.
"""

import math

from .codes import (A_FRAME_CHECKED, A_FRAME_LAG, A_TFRAME, A_UFRAME, A_XFRAME, A_XWRAPS, C_EVENTS, C_FRAME_AT, P_G,
                    P_FRAME_EVERY, VX)
from .collide import move_to
from .jit import kernel
from .predict import state_at

FIXED_SCALE = 2.0 ** 24
FIXED_MAX = 1e5  # |v| clipped in the mean only (any frame velocity is exact): sums stay in int64 for N < 5e6
BOOST_COST = 2.0  # a full re-prediction of every particle, in units of one crossing per particle


@kernel
def mean_vx(P, t, g):
    """Mean x velocity of all particles at time t, in the simulation frame.

    Summed in fixed point (2^-24 per particle, integer additions are exact), so the result does
    not depend on the order the particles are stored in: renumbering (reorder.py) must not change
    the trajectory, and a boost changes every velocity by this mean.
    """
    s = 0
    for i in range(P.shape[0]):
        v = state_at(P, i, t, g)[3]
        s += int(round(min(max(v, -FIXED_MAX), FIXED_MAX) * FIXED_SCALE))
    return s / FIXED_SCALE / P.shape[0]


@kernel
def boost(P, t, g, du, acc, box_x):
    """Move every particle to time t and let the frame's velocity along x grow by du."""
    for i in range(P.shape[0]):
        move_to(P, i, t, g, acc)
        P[i, VX] -= du
    x = acc[A_XFRAME] + acc[A_UFRAME] * (t - acc[A_TFRAME])
    wraps = math.floor(x / box_x)
    acc[A_XFRAME] = x - wraps * box_x
    acc[A_XWRAPS] += wraps
    acc[A_TFRAME] = t
    acc[A_UFRAME] += du


@kernel
def check(s, t):
    """Add the lag's crossings since the last check of State s at time t; boost once they pay for it
    (True: the caller must re-predict every event, loop.predict_all)."""
    P, box, cellw = s.particles.P, s.geometry.box, s.geometry.cellw
    params, acc, counts = s.ledgers.params, s.ledgers.acc, s.ledgers.counts
    g = params[P_G]
    u = mean_vx(P, t, g)
    acc[A_FRAME_LAG] += abs(u) * (t - acc[A_FRAME_CHECKED]) / cellw[0]
    acc[A_FRAME_CHECKED] = t
    counts[C_FRAME_AT] = counts[C_EVENTS] + int(params[P_FRAME_EVERY])
    if acc[A_FRAME_LAG] < BOOST_COST:
        return False
    boost(P, t, g, u, acc, box[0])
    acc[A_FRAME_LAG] = 0.0
    return True
