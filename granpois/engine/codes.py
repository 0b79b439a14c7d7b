"""Integer codes shared by the kernels and the Python driver: event kinds, statuses, array columns.

Module-level ints are frozen into numba's compiled code as constants, which is what we want here.
"""

# --- event kinds (ev[i, EV_KIND]) -------------------------------------------------------------
PAIR = 0  # partner = other particle
WALL = 1  # partner = 2*axis + side (side 0: wall at 0, side 1: wall at box[axis])
CROSS = 2  # partner = 2*axis + direction (0: down, 1: up)
NONE = 3  # nothing will ever happen (time = inf)
RESCAN = 4  # partner -1: scan the neighbourhood again (a stale event's deferred scan, see predict.predict)

# --- columns of the event table ev (N, 5) int64 -------------------------------------------------
EV_KIND = 0
EV_PARTNER = 1
EV_PCOUNT = 2  # partner's collision counter when the event was predicted
EV_CPARTNER = 3  # partner of the earliest pair collision found by the last scans (-1: none) ...
EV_CPCOUNT = 4  # ... and its collision counter then; the candidate's time is cand_t[i, 0]
EV_C2PARTNER = 5  # the runner-up of those scans (-1: not known) ...
EV_C2PCOUNT = 6  # ... and its partner's collision counter then; its time is cand_t[i, 1]
EV_COLS = 7
STALE = -2  # `layer` of a prediction after a stale event (predict.predict): the runner-up may answer it

# --- columns of the particle table P (N, 8) float64: one 64-byte row per particle ---------------
# Hot fields of a particle share a cache line: position, velocity, local time, last-collision time.
X, Y, Z = 0, 1, 2
VX, VY, VZ = 3, 4, 5
TLOC = 6  # the particle's own time: position/velocity are valid at this time (delayed update)
TLAST = 7  # time of its last collision (pair or wall), for the TC model and collapse detection
PCOLS = 8

# --- params float64 array ----------------------------------------------------------------------
P_G = 0  # gravity along +x
P_EN = 1  # particle-particle normal restitution
P_EW = 2  # wall normal restitution
P_BETA = 3  # wall tangential restitution, stream-wise component
P_BETA_SPAN = 4  # wall tangential restitution, span-wise component (3D)
P_TC = 5  # TC-model duration (0: off)
P_OVERLAP_TOL = 6  # relative overlap beyond which a collision is an error
P_COLLAPSE_DT = 7  # collisions of one particle closer than this in time count as "rapid"
P_COLLAPSE_COUNT = 8  # this many consecutive rapid collisions of one particle = inelastic collapse
P_SORT_EVERY = 9  # events between renumberings of the particles in cell order (0: never)
P_FRAME_EVERY = 10  # events between checks of the co-moving frame (0: the lab frame, never boosted)
NPARAMS = 11

# --- acc float64 accumulators (Kahan-compensated where they are long sums) --------------------
A_TNOW = 0  # current simulation time
A_ELOSS_PAIR = 1
A_ELOSS_PAIR_C = 2  # Kahan compensation
A_ELOSS_WALL = 3
A_ELOSS_WALL_C = 4
A_WALL_IMPULSE = 5  # 3 components: sum of momentum given to particles by walls
A_VIRIAL = 8  # 9 components: sum over pair collisions of r_ij (x) dp_i  (row-major a, b)
A_PATH = 17  # total distance travelled by all particles (sum of straight chords between their events)
# The simulation frame (engine/frame.py) moves along x with velocity A_UFRAME: P holds frame positions
# and frame velocities, lab x = frame x + A_XFRAME + A_XWRAPS * L + A_UFRAME * (t - A_TFRAME), lab v_x =
# frame v_x + A_UFRAME. All zero: the lab frame.
A_UFRAME = 18
A_XFRAME = 19  # frame offset at time A_TFRAME, kept in [0, L) ...
A_XWRAPS = 20  # ... with the whole box lengths it has travelled counted here
A_TFRAME = 21
A_FRAME_LAG = 22  # estimated stream-wise cell crossings per particle caused by the frame's lag since the last boost
A_FRAME_CHECKED = 23  # time of the last check
NACC = 24
# acc[NACC:] (optional, stress_bins > 0): the collisional stress profile across y, 3 sums per bin
# (xx, xy, yy) of dp_i,a r_ij,b x the fraction of the segment r_j -> r_i inside the bin (Irving-Kirkwood).
S_XX, S_XY, S_YY = 0, 1, 2
NSTRESS = 3

# --- counts int64 -------------------------------------------------------------------------------
C_EVENTS = 0  # processed events of any kind (collisions, crossings, stale re-predictions)
C_PAIR = 1
C_WALL = 2
C_CROSS = 3
C_STALE = 4
C_TC_ELASTIC = 5  # collisions made elastic by the TC rule
C_LOG = 6  # entries written to the event log
C_SORT_AT = 7  # event count at which the particles are next renumbered in cell order
C_FRAME_AT = 8  # event count at which the co-moving frame is next checked
NCOUNTS = 9

# --- status codes returned by advance ------------------------------------------------------------
ST_REACHED = 0  # reached t_stop
ST_MAX_EVENTS = 1  # processed max_events events
ST_COLLISION_LIMIT = 2  # reached the pair-collision target
ST_NO_EVENTS = 3  # nothing left to happen and t_stop = inf
ST_REORDER = 4  # the particles are due for renumbering (handled by loop.advance, never returned by it)
ST_FRAME = 5  # the co-moving frame is due for a check (handled by loop.advance, never returned by it)
ST_OVERLAP = 10
ST_NONFINITE = 11
ST_COLLAPSE = 12
ST_PAST_EVENT = 13
ST_WALL_PENETRATION = 14

STATUS_NAMES = {
    ST_REACHED: "reached t_stop",
    ST_MAX_EVENTS: "max events",
    ST_COLLISION_LIMIT: "collision limit",
    ST_NO_EVENTS: "no events",
    ST_REORDER: "renumbering due",
    ST_FRAME: "frame check due",
    ST_OVERLAP: "overlap",
    ST_NONFINITE: "non-finite value",
    ST_COLLAPSE: "inelastic collapse",
    ST_PAST_EVENT: "event in the past",
    ST_WALL_PENETRATION: "particle inside a wall",
}
