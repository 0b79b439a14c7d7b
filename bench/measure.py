"""Timing one engine case: build it, warm it up, time repeated slices of `advance`, take medians.

Rates are per CPU second of the process (time.process_time): on the shared machine the wall clock
also counts the time the scheduler gave to other processes; `cpu_over_wall` says how much that was.

`python -m bench.measure '<json spec>'` measures one case in a fresh process and prints its result
as JSON: the suites run every case that way so that each case's peak RSS is its own and one case's
heap does not shape the next one's timings. A spec is {"keys": {config keys}} or {"config": path,
"set": {overrides}}, plus optional "repeats", "seconds" and "warmup" (collisions per particle).
"""

from __future__ import annotations

import json
import math
import os
import resource
import statistics
import subprocess
import sys
import time

import numpy as np

REPEATS = int(os.environ.get("GRANPOIS_BENCH_REPEATS", "3"))
SECONDS = float(os.environ.get("GRANPOIS_BENCH_S", "3"))
WARMUP_COLLISIONS_PER_PARTICLE = 2.0
SLICE_EVENTS = 10**5  # events per advance call: the clock is read between calls only


def engine_bytes(arrays) -> int:
    """Bytes of the engine state: every array of the System (System.arrays(), the bundles' arrays)."""
    return sum(a.nbytes for a in arrays if isinstance(a, np.ndarray))


def peak_rss_bytes() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux reports KiB


def current_rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def check_status(status: int) -> None:
    from granpois.engine import codes

    if status >= 10:
        raise RuntimeError(f"engine status {codes.STATUS_NAMES.get(status, status)}")


def warm_up(system, collisions_per_particle: float) -> None:
    """Melt the lattice and fill the caches: run until that many pair collisions per particle."""
    from granpois.engine import codes
    from granpois.engine.loop import advance

    target = int(collisions_per_particle * system.n)
    while system.counts[codes.C_PAIR] < target:
        status, _ = advance(system.state, math.inf, 10**6, target)
        check_status(status)


def time_slice(system, seconds: float) -> dict:
    """Advance for about `seconds` of wall (and CPU) time; the rates of that stretch."""
    from granpois.engine import codes
    from granpois.engine.loop import advance

    c = system.counts
    ev0, pc0, cr0, t0 = int(c[codes.C_EVENTS]), int(c[codes.C_PAIR]), int(c[codes.C_CROSS]), system.t
    wall = cpu = 0.0
    while wall < seconds:
        w, p = time.perf_counter(), time.process_time()
        status, _ = advance(system.state, math.inf, SLICE_EVENTS, 2**62)
        wall += time.perf_counter() - w
        cpu += time.process_time() - p
        check_status(status)
    events, pairs = int(c[codes.C_EVENTS]) - ev0, int(c[codes.C_PAIR]) - pc0
    # per CPU second: time the scheduler gave to other processes on this shared machine does not count
    return {"wall_s": wall, "cpu_s": cpu, "events": events, "pairs": pairs, "crossings": int(c[codes.C_CROSS]) - cr0,
            "events_per_s": events / cpu, "collisions_per_s": pairs / cpu, "sim_time": system.t - t0}


def summarise(slices: list[dict]) -> dict:
    """Medians over the repeats (the machine is shared: a median shrugs off one disturbed repeat)."""
    med = lambda key: statistics.median(s[key] for s in slices)  # noqa: E731
    events = sum(s["events"] for s in slices)
    pairs = sum(s["pairs"] for s in slices)
    return {"events_per_s": med("events_per_s"), "collisions_per_s": med("collisions_per_s"),
            "ns_per_event": 1e9 / med("events_per_s"), "events_per_collision": events / max(pairs, 1),
            "crossings_per_collision": sum(s["crossings"] for s in slices) / max(pairs, 1),
            "cpu_over_wall": sum(s["cpu_s"] for s in slices) / sum(s["wall_s"] for s in slices),
            "spread": (max(s["events_per_s"] for s in slices) - min(s["events_per_s"] for s in slices))
            / med("events_per_s"),
            "repeats": slices}


def build(spec: dict):
    from granpois.config import from_dict, load
    from granpois.state import initial_system

    if "config" in spec:
        overrides = [f"{k}={json.dumps(v)}" for k, v in spec.get("set", {}).items()]
        cfg = load(spec["config"], overrides)
    else:
        cfg = from_dict(spec["keys"])
    return cfg, initial_system(cfg)


def _load_kernels() -> None:
    """Load the compiled kernels (numba cache) on a tiny system, so RSS before the case excludes them."""
    from granpois.config import from_dict
    from granpois.engine.loop import advance
    from granpois.state import initial_system

    s = initial_system(from_dict(dict(geometry="periodic", dim=3, nu=0.1, W_d=6.0, L_W=1.0, D_W=1.0)))
    advance(s.state, math.inf, 10, 2**62)


def measure_case(spec: dict) -> dict:
    """Everything one case reports: rates (medians), memory and how long building and warm-up took."""
    _load_kernels()
    rss0 = current_rss_bytes()
    tick = time.perf_counter()
    cfg, system = build(spec)
    build_s = time.perf_counter() - tick
    tick = time.perf_counter()
    warm_up(system, spec.get("warmup", WARMUP_COLLISIONS_PER_PARTICLE))
    warmup_s = time.perf_counter() - tick
    slices = [time_slice(system, spec.get("seconds", SECONDS)) for _ in range(spec.get("repeats", REPEATS))]
    nbytes = engine_bytes(system.arrays().values())
    return {"N": system.n, "dim": system.dim, "geometry": cfg.geometry, "nu": cfg.nu_realised, "e_n": cfg.e_n,
            "cells": [int(c) for c in system.ncell[:system.dim]], "build_s": build_s, "warmup_s": warmup_s,
            "t_after": system.t, "engine_bytes": nbytes, "engine_bytes_per_particle": nbytes / system.n,
            "rss_before_case_bytes": rss0, "peak_rss_bytes": peak_rss_bytes(), **summarise(slices)}


def in_subprocess(spec: dict) -> dict:
    """measure_case in a fresh Python (its own heap and peak RSS)."""
    res = subprocess.run([sys.executable, "-m", "bench.measure", json.dumps(spec)], capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"case {spec} failed:\n{res.stderr}")
    return json.loads(res.stdout.strip().splitlines()[-1])


if __name__ == "__main__":
    print(json.dumps(measure_case(json.loads(sys.argv[1]))))
