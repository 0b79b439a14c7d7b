"""What every validation check shares: the `Check` result, the registry of checks, and the engine driven
directly (no run directory): `run_engine` is the one place that calls the engine's event loop.

The pass rule for statistical checks is |measured - expected| <= tolerance, where the tolerance is the
theory's own uncertainty combined with 3 standard errors of the measurement: a correct engine fails a
check about 0.3 % of the time, a wrong one fails whenever its error exceeds the stated size.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable

from ..analysis import kinetic
from ..config import from_dict
from ..engine import codes
from ..state import System, initial_system


@dataclasses.dataclass
class Check:
    """One check's outcome: the case and run, measured +- error against expected +- tolerance, and why."""

    name: str
    case: str
    run: str
    measured: float
    error: float
    expected: float
    tolerance: float
    why: str
    passed: bool = False
    wall_s: float = 0.0
    one_sided: bool = False  # pass when measured >= expected (a significance), not |measured - expected| <= tol

    def judge(self) -> "Check":
        if self.one_sided:
            self.passed = bool(self.measured >= self.expected)
        else:
            self.passed = bool(abs(self.measured - self.expected) <= self.tolerance)
        return self


CHECKS: dict[str, tuple[Callable[[], Check], bool]] = {}  # name -> (function, quick enough for `make test`)


def check(quick: bool):
    """Register a `check_NAME` function as check NAME (in the order the family modules define them)."""

    def register(fn):
        CHECKS[fn.__name__.removeprefix("check_")] = (fn, quick)
        return fn

    return register


def run_engine(s: System, t_stop: float, max_events: int, pair_target: int) -> tuple[int, int]:
    """Advance `s` in place with the engine's event loop until t_stop, max_events events or pair_target
    pair collisions in all; returns the engine's (status, events done). The only call of the engine here."""
    from ..engine.loop import advance

    return advance(s.state, t_stop, max_events, pair_target)


def evolve(s: System, t_stop: float = math.inf, pairs: int | None = None, max_events: int = 10**12) -> int:
    """Advance `s` until t_stop, `pairs` more pair collisions or max_events; an engine error (status >= 10)
    raises RuntimeError. Returns the status."""
    target = 2**62 if pairs is None else int(s.counts[codes.C_PAIR]) + int(pairs)
    status, _ = run_engine(s, t_stop, max_events, target)
    if status >= 10:
        raise RuntimeError(f"engine status {codes.STATUS_NAMES.get(status, status)} at t = {s.t}")
    return status


def box_edge(n: int, nu: float, dim: int) -> float:
    """Edge of the square (cubic) box holding n particles at volume fraction nu."""
    return (n * kinetic.particle_volume(dim) / nu) ** (1.0 / dim)


def periodic(dim: int, n: int, nu: float, e_n: float = 1.0, seed: int = 1, **extra) -> System:
    """A periodic box of about n particles at volume fraction nu, no gravity, no TC."""
    keys = dict(geometry="periodic", dim=dim, nu=nu, e_n=e_n, g=0.0, W_d=box_edge(n, nu, dim), L_W=1.0,
                D_W=1.0, t_c=0.0, seed=seed, **extra)
    return initial_system(from_dict(keys))


def temperature(s: System) -> float:
    """Granular temperature now: the peculiar kinetic energy per degree of freedom (n - 1 of them per axis)."""
    v = s.velocities_at(s.t)
    c = v - v.mean(axis=0)
    return float((c * c).sum()) / (s.dim * (s.n - 1))
