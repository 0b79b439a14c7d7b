"""Round-off (anchors §7): the pair root against 50-digit arithmetic; a dense inelastic stress run."""

from __future__ import annotations

import math

import numpy as np

from ..config import from_dict
from ..engine import codes
from ..state import initial_system
from .core import Check, check, run_engine
from .ledgers import ledger_closure, ledger_start


ROOT_CASES = 10**6


def _near_contact(n: int, seed: int):
    """n approaching pairs just outside contact: gaps 1e-13..1e-1 d, speeds 1e-3..1e3, any direction."""
    rng = np.random.default_rng(seed)
    gap = 10.0 ** rng.uniform(-13.0, -1.0, n)
    u = rng.normal(size=(n, 3))
    dr = u / np.linalg.norm(u, axis=1)[:, None] * (1.0 + gap)[:, None]
    w = rng.normal(size=(n, 3))
    dv = w / np.linalg.norm(w, axis=1)[:, None] * (10.0 ** rng.uniform(-3.0, 3.0, n))[:, None]
    approaching = (dr * dv).sum(axis=1) < 0
    dv[~approaching] *= -1.0
    return dr, dv


def _exact_root(f0: float, b: float, v2: float) -> float:
    """First root of v2 t^2 + 2 b t + f0 = 0 for these (float) coefficients, in 50-digit arithmetic."""
    from decimal import Decimal, localcontext

    with localcontext() as ctx:
        ctx.prec = 50
        f0, b, v2 = Decimal(f0), Decimal(b), Decimal(v2)
        disc = b * b - v2 * f0
        return float(f0 / (-b + disc.sqrt())) if disc >= 0 else math.inf


@check(quick=True)
def check_roots_high_precision() -> Check:
    """The engine's pair root against a 50-digit root of its own coefficients on 1e6 near-contact pairs."""
    from ..engine.roots import pair_time

    dr, dv = _near_contact(ROOT_CASES, seed=7)
    # the coefficients rounded as the kernel rounds them (same operation order), so the check sees the
    # formula's error, not the conditioning of r^2 - 1 near contact
    b = dr[:, 0] * dv[:, 0] + dr[:, 1] * dv[:, 1] + dr[:, 2] * dv[:, 2]
    f0 = dr[:, 0] * dr[:, 0] + dr[:, 1] * dr[:, 1] + dr[:, 2] * dr[:, 2] - 1.0
    v2 = dv[:, 0] * dv[:, 0] + dv[:, 1] * dv[:, 1] + dv[:, 2] * dv[:, 2]
    worst, negative, missed = 0.0, 0, 0
    for k in range(ROOT_CASES):
        t = pair_time(*dr[k], *dv[k])
        exact = _exact_root(float(f0[k]), float(b[k]), float(v2[k]))
        if t < 0.0:
            negative += 1
        if math.isinf(t) != math.isinf(exact):
            missed += 1
        elif math.isfinite(exact) and exact > 0.0:
            worst = max(worst, abs(t - exact) / exact)
    bad = negative + missed
    return Check("roots_high_precision", f"{ROOT_CASES:.0e} approaching pairs, gaps 1e-13..1e-1 d, speeds "
                 "1e-3..1e3, random directions (3D)", f"worst relative error; {negative} negative times, {missed} "
                 "hit/miss disagreements", worst if bad == 0 else math.inf, 0.0, 0.0, 1e-12,
                 "the stable root form costs a few ulp (sqrt, one sum of positives, one division); 1e-12 leaves "
                 "a factor ~1e3 over double rounding, while the textbook formula loses up to 1e-4 here "
                 "(tests/test_roots.py)").judge()


STRESS_RUN = dict(geometry="channel", nu=0.7, W_d=30.0, L_W=1.0, e_n=0.3, e_w=0.9, beta_w=0.3, g=1.0, t_c=1e-4,
                  T0=1.0)
STRESS_EVENTS = 2 * 10**7
STRESS_OVERLAP_TOL = 1e-9


def _min_gap(r: np.ndarray, box: np.ndarray) -> float:
    """Smallest centre distance minus d over all pairs (x periodic, y walled); O(N^2) for N ~ 700."""
    worst = math.inf
    for i in range(len(r) - 1):
        d = r[i + 1:] - r[i]
        d[:, 0] -= box[0] * np.round(d[:, 0] / box[0])
        worst = min(worst, float(np.sqrt((d * d).sum(axis=1)).min()) - 1.0)
    return worst


@check(quick=True)
def check_dense_inelastic_stress_run() -> Check:
    """nu = 0.7, e_n = 0.3, gravity, rough-ish walls, TC on: 2e7 events with no past event, no overlap
    beyond 1e-9 d (the engine stops at the first), the ledgers closed."""
    s = initial_system(from_dict(STRESS_RUN))
    s.params[codes.P_OVERLAP_TOL] = STRESS_OVERLAP_TOL  # any collision found deeper than this stops the run
    start = ledger_start(s)
    box = np.asarray(s.box[: s.dim])
    gaps, status, done = [], 0, 0
    for _ in range(20):  # 20 legs; the state between legs is sampled for the closest pair
        status, n = run_engine(s, math.inf, STRESS_EVENTS // 20, 2**62)
        done += n
        if status >= 10:
            break
        gaps.append(_min_gap(s.positions_at(s.t)[0], box))
    t = s.t
    energy, momentum = ledger_closure(s, start)
    overlap = max(0.0, -min(gaps)) if gaps else math.inf
    ok = status < 10 and done == STRESS_EVENTS
    measured = max(energy, momentum) if ok and overlap < STRESS_OVERLAP_TOL else math.inf
    return Check("dense_inelastic_stress_run",
                 f"2D channel nu = 0.7, W = 30, e_n = 0.3, e_w = 0.9, beta_w = 0.3, g = 1, t_c = 1e-4, N = {s.n}",
                 f"{done:.3g} events to t = {t:.4g} ({s.counts[codes.C_PAIR]:.3g} pair collisions, "
                 f"{s.counts[codes.C_TC_ELASTIC]:.3g} made elastic by TC), engine status "
                 f"'{codes.STATUS_NAMES.get(status)}'; overlap guard {STRESS_OVERLAP_TOL:g} d at every collision, "
                 f"largest overlap in 20 sampled states {overlap:.2g} d; energy ledger {energy:.2g}, momentum "
                 f"ledger {momentum:.2g} (measured: the worse ledger)", measured, 0.0, 0.0, 1e-10,
                 "double-precision round-off accumulated over 2e7 events in a dense, strongly inelastic flow; "
                 "any event into the past, overlap deeper than 1e-9 d or lost energy would show as inf or "
                 ">= 1e-6").judge()
