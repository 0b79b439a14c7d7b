"""The co-moving frame (engine/frame.py) is exact: in the lab it is the same trajectory.

The cases start with a strong mean flow (u_x = 15 on top of the thermal velocities, T0 = 1) and
check the frame every 200 events, so the frame is boosted many times in a short run; the same
system run in the lab frame is the reference. Both follow the same sequence of pair and wall
collisions; they differ by round-off only (lab and frame coordinates round differently), which
the dynamics amplifies with every collision: after 2.4-3.3 collisions per particle the two agree
to 1e-14..5e-13 in position and 3e-13..6e-12 in velocity (measured), and the tolerance is 1e-8.
"""

import math

import h5py
import numpy as np
import pytest

from granpois.config import from_dict
from granpois.engine import codes
from granpois.engine.loop import advance, predict_all
from granpois.simulation import Run
from granpois.state import initial_system
from granpois.testing import event_log

# (keys, run length: ~2 collisions per particle); the same cells in both frames (cell_aspect 1)
CASES = {
    "channel": (dict(geometry="channel", nu=0.25, W_d=14.0, L_W=3.0, e_n=0.9, e_w=0.95, beta_w=0.3,
                     cell_aspect=1.0), 1.0),
    "duct": (dict(geometry="duct", nu=0.2, W_d=7.0, L_W=1.5, D_W=1.0, e_n=0.8, e_w=0.9, beta_w=0.5,
                  beta_w_span=-0.3, cell_aspect=1.0), 0.4),
}
FLOW = 15.0
CHECK_EVERY = 200
TOL = 1e-8


def _system(keys: dict, frame: str):
    s = initial_system(from_dict({**keys, "reference_frame": frame, "t_end": 10.0}), log_capacity=200000)
    s.P[:, codes.VX] += FLOW
    if frame == "comoving":
        s.params[codes.P_FRAME_EVERY] = CHECK_EVERY
    predict_all(s.state, s.t)
    return s


def _collisions(s) -> np.ndarray:
    """The event log with each pair as (lower id, higher id), in time order: which partner's event
    came first, and the order of simultaneous events, are not part of the physics."""
    log = event_log(s).copy()
    pairs = log[:, 1] == codes.PAIR
    log[pairs, 2:4] = np.sort(log[pairs, 2:4], axis=1)
    return log[np.lexsort((log[:, 3], log[:, 2], log[:, 1], np.round(log[:, 0], 9)))]


def _lab_energy_and_momentum(s):
    v = s.velocities_at(s.t)
    return 0.5 * float(np.sum(v * v)), v.sum(axis=0)


@pytest.fixture(scope="module", params=sorted(CASES))
def pair(request):
    keys, t_end = CASES[request.param]
    lab, moving = _system(keys, "lab"), _system(keys, "comoving")
    start = {"ke": _lab_energy_and_momentum(lab), "x": lab.unwrapped_positions_at(0.0)[:, 0].sum()}
    for s in (lab, moving):
        status, _ = advance(s.state, t_end, 10**8, 2**62)
        assert status == codes.ST_REACHED
    return lab, moving, start


def test_the_frame_was_boosted_and_removed_the_mean_flows_crossings(pair):
    lab, moving, _ = pair
    assert moving.acc[codes.A_UFRAME] > FLOW / 3  # the frame follows the flow (the walls slow it down)
    assert moving.counts[codes.C_CROSS] < 0.7 * lab.counts[codes.C_CROSS]


def test_same_collisions_and_same_lab_state(pair):
    lab, moving, _ = pair
    a, b = _collisions(lab), _collisions(moving)
    assert len(a) == len(b) and len(a) > 0.8 * lab.n
    np.testing.assert_array_equal(a[:, 1:], b[:, 1:])  # kind, particle, partner: the same collisions
    np.testing.assert_allclose(a[:, 0], b[:, 0], rtol=0, atol=TOL)
    t = lab.t
    assert moving.t == t
    ra, ia = lab.positions_at(t)
    rb, ib = moving.positions_at(t)
    np.testing.assert_array_equal(ia, ib)
    np.testing.assert_allclose(ra, rb, rtol=0, atol=TOL)
    np.testing.assert_allclose(lab.velocities_at(t), moving.velocities_at(t), rtol=0, atol=TOL)
    for k in (codes.A_ELOSS_PAIR, codes.A_ELOSS_WALL):
        assert moving.acc[k] == pytest.approx(lab.acc[k], rel=1e-10), k
    # the path is a sum of chords between a particle's events, and the frame has fewer events (no
    # mean-flow crossings; but every boost is one): the same arcs in longer chords, to ~1e-8 here
    path = [s.acc[codes.A_PATH] + s.pending_path(t) for s in (lab, moving)]
    assert path[1] == pytest.approx(path[0], rel=1e-6)
    np.testing.assert_allclose(moving.acc[codes.A_WALL_IMPULSE:codes.A_VIRIAL],
                               lab.acc[codes.A_WALL_IMPULSE:codes.A_VIRIAL], rtol=1e-10, atol=1e-9)


def test_ledgers_close_in_the_lab_frame(pair):
    _, s, start = pair
    (ke0, p0), x0 = start["ke"], start["x"]
    ke, p = _lab_energy_and_momentum(s)
    g = 1.0
    work = g * (s.unwrapped_positions_at(s.t)[:, 0].sum() - x0)
    lost = s.acc[codes.A_ELOSS_PAIR] + s.acc[codes.A_ELOSS_WALL]
    assert ke - ke0 == pytest.approx(work - lost, rel=1e-10, abs=1e-9 * ke0)
    expected = p0 + s.acc[codes.A_WALL_IMPULSE:codes.A_WALL_IMPULSE + s.dim]
    expected[0] += s.n * g * s.t
    np.testing.assert_allclose(p, expected, rtol=1e-10, atol=1e-10 * s.n)


def test_cutting_a_run_into_calls_changes_nothing():
    keys = CASES["channel"][0]
    whole, cut = _system(keys, "comoving"), _system(keys, "comoving")
    advance(whole.state, math.inf, 30000, 2**62)
    rng = np.random.default_rng(3)
    done = 0
    while done < 30000:
        _, n = advance(cut.state, math.inf, min(int(rng.integers(1, 700)), 30000 - done), 2**62)
        done += n
    assert whole.acc[codes.A_UFRAME] != 0.0
    for name in ("P", "acc", "counts", "image", "event_t"):
        np.testing.assert_array_equal(getattr(whole, name), getattr(cut, name), err_msg=name)


def test_a_checkpoint_from_before_the_first_release_is_refused_in_one_line(tmp_path):
    """Checkpoint schemas 1-3 (a binary heap, one pair candidate, no co-moving frame) predate 0.1.0
    and are not read: resume names the file, its version and the versions it reads."""
    from granpois.errors import RunDirError
    from granpois.io import checkpoint

    cfg = from_dict({**CASES["channel"][0], "t_end": 2.0, "frame_dt": 1.0})
    run = Run.create(cfg, tmp_path / "r")
    run.advance(t_end=1.0, quiet=True)
    del run
    for name in (checkpoint.NAME, checkpoint.PREV):
        if (tmp_path / "r" / name).exists():
            with h5py.File(tmp_path / "r" / name, "r+") as f:
                f.attrs["schema_version"] = 3
    with pytest.raises(RunDirError, match=r"checkpoint schema version 3, from before granpois 0\.1\.0; this "
                                          r"granpois reads versions 4 to 5"):
        Run.open(tmp_path / "r")
