"""The TC model and inelastic collapse (anchors §6): the share of collisions made elastic; collapse detected."""

from __future__ import annotations

import math

import numpy as np

from ..analysis import kinetic
from ..config import from_dict
from ..engine import codes
from ..state import System, initial_system
from .core import Check, check, evolve, periodic, run_engine, temperature


def _tc_fraction_check(omega_tc: float) -> Check:
    """TC2 (anchors §6): the share of collisions the TC rule leaves inelastic, kappa(t_c)/kappa(0),
    against exp(-2 omega t_c); and the rule's count audited against the logged collision times."""
    dim, n, nu = 2, 1000, 0.01  # dilute: inter-collision times closest to Poissonian
    s = periodic(dim, n, nu)
    evolve(s, pairs=20 * n)
    omega = float(kinetic.collision_frequency(nu, temperature(s), dim))
    t_c = omega_tc / omega
    s.params[codes.P_TC] = t_c  # elastic gas: the rule only counts, the dynamics are unchanged
    blocks, per_block = 10, 20 * n
    last = s.P[s.slot_of(), codes.TLAST].copy()  # each particle's last collision, by original id
    s.log = np.zeros((blocks * per_block + 1, 4))  # every pair collision of the measurement
    s.counts[codes.C_LOG] = 0
    elastic0, fractions = int(s.counts[codes.C_TC_ELASTIC]), []
    for _ in range(blocks):
        c0, e0 = int(s.counts[codes.C_PAIR]), int(s.counts[codes.C_TC_ELASTIC])
        evolve(s, pairs=per_block)
        fractions.append((int(s.counts[codes.C_TC_ELASTIC]) - e0) / (int(s.counts[codes.C_PAIR]) - c0))
    audit = _tc_count_from_log(s.log[:int(s.counts[codes.C_LOG])], last, t_c)
    counted = int(s.counts[codes.C_TC_ELASTIC]) - elastic0
    f = float(np.mean(fractions))
    err = float(np.std(fractions, ddof=1) / math.sqrt(blocks))
    expected = math.exp(-2.0 * omega_tc)
    measured = 1.0 - f if audit == counted else math.inf
    return Check(f"tc_fraction_wtc{omega_tc}", f"2D periodic, elastic, N = {n}, nu = {nu}, t_c = {omega_tc}/omega_E",
                 f"20 + 200 collisions per particle; made elastic: {f:.5g} of the collisions (Poisson: "
                 f"{1 - expected:.5g}), {counted} by the rule's count and {audit} from the logged collision times; "
                 "measured: the share left inelastic, kappa(t_c)/kappa(0)", measured, err, expected,
                 math.hypot(0.05 * expected, 3 * err),
                 "TC rule: a collision is elastic when either partner collided less than t_c ago, so with "
                 "Poissonian inter-collision times the cooling rate is biased by exp(-2 omega t_c) (anchors §6, "
                 "TC2, whose 5 % allows for non-Poissonian free times), +3 standard errors. The elastic share itself "
                 "runs 5-7 % below the Poisson value at omega t_c = 0.01: free times under ~0.03/omega (a flight "
                 "shorter than d) are rarer than exponential (0.95 / 0.97 / 0.99 of it below 0.005 / 0.01 / "
                 "0.02/omega, from 8e5 logged free times), likely because the partner just left still screens "
                 "part of the path. Exact part: the rule's count must equal the count of collisions whose "
                 "partners' previous logged collisions lie within t_c (else inf)").judge()


def _tc_count_from_log(log: np.ndarray, last: np.ndarray, t_c: float) -> int:
    """Collisions of the log whose partners' previous collisions lie within t_c (the TC rule, recomputed)."""
    count = 0
    for t, _, i, j in log:
        i, j = int(i), int(j)
        count += (t - last[i] < t_c) or (t - last[j] < t_c)
        last[i] = last[j] = t
    return count


for _wtc in (0.01, 0.1):
    def _make(wtc=_wtc):
        return _tc_fraction_check(wtc)
    _make.__name__ = f"check_tc_fraction_wtc{_wtc}"
    check(quick=True)(_make)


def _pile(t_c: float) -> System:
    """A dense, strongly inelastic 2D pile under gravity: channel walls, rough bottom... (see check)."""
    keys = dict(geometry="channel", nu=0.6, W_d=12.0, L_W=1.0, e_n=0.3, e_w=0.5, beta_w=0.5, g=1.0, t_c=t_c,
                T0=0.01)
    return initial_system(from_dict(keys))


@check(quick=True)
def check_collapse() -> Check:
    """t_c = 0: a dense e = 0.3 channel collapses and is detected; t_c > 0 runs 1e7 events."""
    s = _pile(0.0)
    status, n = run_engine(s, math.inf, 5 * 10**7, 2**62)
    detected = status == codes.ST_COLLAPSE
    s2 = _pile(1e-4)
    status2, n2 = run_engine(s2, math.inf, 10**7, 2**62)
    survived = status2 == codes.ST_MAX_EVENTS and n2 == 10**7
    return Check("collapse", "2D channel nu = 0.6, W = 12, e_n = 0.3, e_w = 0.5, beta_w = 0.5, g = 1",
                 f"t_c = 0: stopped after {n} events ({codes.STATUS_NAMES.get(status)}); "
                 f"t_c = 1e-4: {n2} events ({codes.STATUS_NAMES.get(status2)}) to t = {s2.t:.3g}",
                 float(detected and survived), 0.0, 1.0, 0.0,
                 "inelastic collapse must be detected, not hang or go NaN, without TC; the TC model must hold "
                 "it off (anchors §6, TC3)").judge()
