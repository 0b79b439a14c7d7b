"""Exact ledgers (anchors §0): energy and momentum closed to round-off in every geometry."""

from __future__ import annotations

import numpy as np

from ..config import from_dict
from ..engine import codes
from ..state import System, initial_system
from .core import Check, check, evolve


LEDGER_CASES = {
    "channel": dict(geometry="channel", nu=0.2, W_d=20.0, L_W=1.5),
    "plates": dict(geometry="plates", nu=0.15, W_d=10.0, L_W=1.5, D_W=1.0),
    "duct": dict(geometry="duct", nu=0.15, W_d=10.0, L_W=1.5, D_W=0.8),
    "periodic2d": dict(geometry="periodic", dim=2, nu=0.2, W_d=20.0, L_W=1.5),
    "periodic3d": dict(geometry="periodic", dim=3, nu=0.15, W_d=10.0, L_W=1.5, D_W=1.0),
}


def _ledger_run(keys: dict, collisions_per_particle: float) -> tuple[float, float]:
    """Relative closure of the energy and momentum ledgers after the run."""
    s = initial_system(from_dict(keys))
    start = ledger_start(s)
    # A periodic box with gravity free-falls and cools: collisions dry up while crossings pile up,
    # so the run is also capped in events.
    evolve(s, pairs=int(collisions_per_particle * s.n), max_events=2 * 10**6)
    return ledger_closure(s, start)


def ledger_start(s: System) -> tuple:
    """(kinetic energy, momentum, sum of x) now: the opening balance of the ledgers."""
    t = s.t
    return s.kinetic_energy_at(t), s.velocities_at(t).sum(axis=0), s.unwrapped_positions_at(t)[:, 0].sum()


def ledger_closure(s: System, start: tuple) -> tuple[float, float]:
    """Relative closure of the energy ledger (E - E0 = work of g - losses) and the momentum ledger
    (P - P0 = wall impulse + N g t along x) since `start`, which must be taken at t = 0."""
    e0, p0, x0 = start
    g, t = s.params[codes.P_G], s.t
    e, p = s.kinetic_energy_at(t), s.velocities_at(t).sum(axis=0)
    work = g * (s.unwrapped_positions_at(t)[:, 0].sum() - x0)
    lost = s.acc[codes.A_ELOSS_PAIR] + s.acc[codes.A_ELOSS_WALL]
    energy = abs(e - e0 - work + lost) / max(e, e0, abs(work))
    expected_p = p0 + s.acc[codes.A_WALL_IMPULSE:codes.A_WALL_IMPULSE + s.dim]
    expected_p[0] += s.n * g * t
    momentum = float(np.max(np.abs(p - expected_p))) / max(1.0, float(np.max(np.abs(p))), s.n * g * t)
    return energy, momentum


@check(quick=True)
def check_ledgers() -> Check:
    """Energy and momentum ledgers in every geometry, with gravity and dissipation, and without."""
    worst, runs = 0.0, 0
    for name, keys in LEDGER_CASES.items():
        for physics in (dict(e_n=0.8, e_w=0.9, beta_w=0.3, g=1.0), dict(e_n=1.0, e_w=1.0, beta_w=-1.0, g=0.0),
                        dict(e_n=1.0, e_w=1.0, beta_w=1.0, g=1.0)):
            if name.startswith("periodic"):
                physics = {k: v for k, v in physics.items() if k not in ("e_w", "beta_w")}
            energy, momentum = _ledger_run({**keys, **physics, "t_c": 0.0}, 200.0)
            worst = max(worst, energy, momentum)
            runs += 1
    return Check("ledgers", f"{runs} runs: 5 geometries x (dissipative+gravity, elastic smooth g=0, elastic rough+gravity)",
                 "200 collisions per particle or 2e6 events each", worst, 0.0, 0.0, 1e-10,
                 "double precision round-off over ~1e5 collisions: a missed or double-counted loss or impulse "
                 "shows at 1e-3 or above").judge()
