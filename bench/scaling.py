"""`make bench-scaling`: cost per event and memory from N = 1e3 to 1e6 (2D and 3D periodic, elastic).

The cost per event of an event-driven code should not grow with N beyond the heap's log N and the
caches: the goal is at most 1.5x over the three decades, and engine state O(N) at under 300
bytes per particle. Each N is a fresh process (bench.measure), timed REPEATS x SECONDS after the
usual warm-up, at nu = 0.15 with g = 0.
"""

from __future__ import annotations

import numpy as np

from . import machine, results
from .engine_speed import periodic
from .measure import REPEATS, SECONDS, in_subprocess

NS = (10**3, 10**4, 10**5, 10**6)
NU = 0.15


def memory_fit(ns, nbytes) -> tuple[float, float]:
    """Least-squares bytes = fixed + per_particle * N; returns (per_particle, fixed)."""
    per, fixed = np.polyfit(np.asarray(ns, float), np.asarray(nbytes, float), 1)
    return float(per), float(fixed)


def growth(rows: list[dict]) -> float:
    """ns per event at the largest N over that at the smallest."""
    by_n = sorted(rows, key=lambda r: r["N"])
    return by_n[-1]["ns_per_event"] / by_n[0]["ns_per_event"]


def main() -> None:
    info = machine.describe()
    data = {"machine": info, "nu": NU, "repeats": REPEATS, "seconds": SECONDS, "dims": {}}
    rows = []
    for dim in (2, 3):
        measured = []
        for n in NS:
            r = in_subprocess(periodic(dim, n, NU))
            measured.append(r)
            print(f"{dim}D N={r['N']:8d} {r['ns_per_event']:6.0f} ns/event {r['events_per_collision']:.2f} events/coll "
                  f"{r['engine_bytes_per_particle']:6.1f} B/particle, peak RSS {r['peak_rss_bytes'] / 2**20:.0f} MiB",
                  flush=True)
            rows.append({"dim": dim, "N": r["N"], "ns_per_event": round(r["ns_per_event"], 1),
                         "events_per_s": round(r["events_per_s"]), "events_per_collision": round(r["events_per_collision"], 3),
                         "engine_bytes_per_particle": round(r["engine_bytes_per_particle"], 1),
                         "peak_rss_bytes": r["peak_rss_bytes"], "rss_before_case_bytes": r["rss_before_case_bytes"],
                         "spread": round(r["spread"], 3)})
        per, fixed = memory_fit([r["N"] for r in measured], [r["engine_bytes"] for r in measured])
        rss_per, _ = memory_fit([r["N"] for r in measured], [r["peak_rss_bytes"] for r in measured])
        data["dims"][str(dim)] = {"cases": measured, "growth": growth(measured), "engine_bytes_per_particle_fit": per,
                                  "engine_bytes_fixed_fit": fixed, "peak_rss_bytes_per_particle_fit": rss_per}
        print(f"{dim}D: ns/event grows {growth(measured):.2f}x from N = 1e3 to 1e6; engine state {per:.1f} B/particle "
              f"(+{fixed / 1024:.0f} KiB); peak RSS {rss_per:.0f} B/particle", flush=True)
    results.publish("scaling", data, rows)


if __name__ == "__main__":
    main()
