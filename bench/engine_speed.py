"""Engine speed: events and collisions per second on the benchmark cases, and JIT compile times.

`make bench` runs this. Each case is built from the lattice, warmed up (a few collisions per particle,
so the lattice has melted and caches are warm), then timed for MEASURE_S wall seconds. Rates are also
reported as a ratio to a small in-cache baseline (3D periodic, N = 4000, nu = 0.15) measured in the
same run: the machine is shared and drifts, ratios drift less than absolute rates.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MEASURE_S = float(os.environ.get("GRANPOIS_BENCH_S", "5"))
WARMUP_COLLISIONS_PER_PARTICLE = 2.0


def _cube_edge(n, nu, dim):
    vol = n * (math.pi / 4 if dim == 2 else math.pi / 6) / nu
    return vol ** (1 / dim)


def cases() -> dict[str, dict]:
    """name -> config keys. Sizes chosen so that N matches the case's nominal N."""
    w2_01 = math.sqrt(1e4 * math.pi / 4 / 0.1 / 2)  # 2D, L/W = 2
    w2_001 = math.sqrt(1e4 * math.pi / 4 / 0.01 / 2)
    return {
        "baseline: 3D periodic N=4000 nu=0.15 elastic": dict(geometry="periodic", dim=3, nu=0.15, e_n=1.0, g=0.0,
                                                               W_d=_cube_edge(4000, 0.15, 3), L_W=1.0, D_W=1.0),
        "2D channel N=1e4 nu=0.1": dict(geometry="channel", nu=0.1, e_n=0.99, beta_w=-0.5, W_d=w2_01, L_W=2.0),
        "2D channel N=1e4 nu=0.01": dict(geometry="channel", nu=0.01, e_n=0.99, beta_w=-0.5, W_d=w2_001, L_W=2.0),
        "3D periodic N=125000 nu=0.15 elastic g=0": dict(geometry="periodic", dim=3, nu=0.15, e_n=1.0, g=0.0,
                                                          W_d=_cube_edge(125000, 0.15, 3), L_W=1.0, D_W=1.0),
        "3D duct (thesis ch.5) N~124000 nu=0.15": dict(geometry="duct", nu=0.15, e_n=0.85, beta_w=0.6, W_d=60.0,
                                                       L_W=2.0, D_W=1.0),
    }


def measure(keys: dict) -> dict:
    from granpois.config import from_dict
    from granpois.engine import codes
    from granpois.engine.loop import advance
    from granpois.state import initial_system

    cfg = from_dict(keys)
    tick = time.perf_counter()
    s = initial_system(cfg)
    init_s = time.perf_counter() - tick
    args = s.kernel_args()
    target = int(WARMUP_COLLISIONS_PER_PARTICLE * s.n)
    while s.counts[codes.C_PAIR] < target:
        status, _ = advance(*args, math.inf, 10**6, target)
        if status >= 10:
            raise RuntimeError(codes.STATUS_NAMES[status])
    ev0, pc0, t_sim0 = int(s.counts[codes.C_EVENTS]), int(s.counts[codes.C_PAIR]), s.t
    chunk, elapsed = 10**5, 0.0
    while elapsed < MEASURE_S:
        tick = time.perf_counter()
        status, _ = advance(*args, math.inf, chunk, 2**62)
        elapsed += time.perf_counter() - tick
        if status >= 10:
            raise RuntimeError(codes.STATUS_NAMES[status])
    events = int(s.counts[codes.C_EVENTS]) - ev0
    pairs = int(s.counts[codes.C_PAIR]) - pc0
    return {"N": s.n, "events_per_s": events / elapsed, "collisions_per_s": pairs / elapsed,
            "crossings_per_collision": (s.counts[codes.C_CROSS]) / max(1, s.counts[codes.C_PAIR]),
            "sim_time_per_s": (s.t - t_sim0) / elapsed, "init_s": init_s, "measured_s": elapsed,
            "cells": [int(c) for c in s.ncell[: s.dim]]}


def compile_times() -> dict:
    """First call of the engine in a fresh process: with an empty numba cache, then with it filled."""
    code = ("import time; t = time.perf_counter();"
            "from granpois.config import from_dict; from granpois.state import initial_system;"
            "from granpois.engine.loop import advance;"
            "s = initial_system(from_dict(dict(geometry='channel', nu=0.1, W_d=10.0, L_W=1.0)));"
            "advance(*s.kernel_args(), 1.0, 10, 2**62); print(time.perf_counter() - t)")
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for label in ("cold", "cached"):
            res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
            out[label] = float(res.stdout.strip().splitlines()[-1])
    return out


def main() -> None:
    results = {"compile_s": compile_times(), "cases": {}}
    print(f"JIT compile (first engine call in a new process): cold {results['compile_s']['cold']:.1f} s, "
          f"cached {results['compile_s']['cached']:.2f} s")
    print(f"{'case':48s} {'N':>7s} {'events/s':>10s} {'coll/s':>10s} {'ratio':>6s} {'cross/coll':>10s} cells")
    base = None
    for name, keys in cases().items():
        r = measure(keys)
        base = base or r["collisions_per_s"]
        r["collision_ratio_to_baseline"] = r["collisions_per_s"] / base
        results["cases"][name] = r
        print(f"{name:48s} {r['N']:7d} {r['events_per_s'] / 1e6:9.3f}M {r['collisions_per_s'] / 1e6:9.3f}M "
              f"{r['collision_ratio_to_baseline']:6.2f} {r['crossings_per_collision']:10.2f} {r['cells']}", flush=True)
    out = Path("bench/results")
    out.mkdir(parents=True, exist_ok=True)
    (out / "engine_speed.json").write_text(json.dumps(results, indent=2))
    print(f"written: {out / 'engine_speed.json'}")


if __name__ == "__main__":
    main()
