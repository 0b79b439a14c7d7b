"""`make bench`: engine speed on nine cases, start-up times, and docs/performance.md.

Each case runs in a fresh process (bench.measure): built from the lattice, warmed up (2 collisions
per particle, so the lattice has melted and the caches are warm), then timed REPEATS x SECONDS; the
rates are medians of the repeats. They are also given as ratios to a small in-cache baseline (3D
periodic, N = 4000, nu = 0.15) measured first and again last in the same run: the machine is shared
and drifts, ratios drift less than absolute rates, and the two baseline measurements show the drift.
"""

from __future__ import annotations

import math
import statistics

from . import machine, results, startup
from .measure import REPEATS, SECONDS, in_subprocess

BASELINE = "baseline: 3D periodic, N = 4000, nu = 0.15, elastic, g = 0"


def cube_edge(n: int, nu: float, dim: int) -> float:
    """Edge of the periodic cube (square) that holds n particles at volume fraction nu."""
    return (n * (math.pi / 4 if dim == 2 else math.pi / 6) / nu) ** (1 / dim)


def periodic(dim: int, n: int, nu: float) -> dict:
    return {"keys": dict(geometry="periodic", dim=dim, nu=nu, e_n=1.0, g=0.0, W_d=cube_edge(n, nu, dim), L_W=1.0,
                         D_W=1.0)}


def channel_2d(n: int, nu: float) -> dict:
    """2D channel of L/W = 2 holding about n disks (e_n = 0.99, beta_w = -0.5, as the old benchmark)."""
    width = math.sqrt(n * math.pi / 4 / nu / 2)
    return {"keys": dict(geometry="channel", nu=nu, e_n=0.99, beta_w=-0.5, W_d=width, L_W=2.0)}


def cases() -> dict[str, dict]:
    """Case name -> measure spec."""
    return {
        BASELINE: periodic(3, 4000, 0.15),
        "3D periodic, nu = 0.15, elastic, g = 0": periodic(3, 125000, 0.15),
        "3D periodic, nu = 0.40, elastic, g = 0": periodic(3, 125000, 0.40),
        "2D channel, nu = 0.01, e_n = 0.99": channel_2d(10**4, 0.01),
        "2D channel, nu = 0.1, e_n = 0.99": channel_2d(10**4, 0.1),
        "2D channel, nu = 0.3, e_n = 0.99": channel_2d(10**4, 0.3),
        "3D plates (thesis ch. 5), plates_ch5.toml": {"config": "configs/plates_ch5.toml"},
        "3D square duct (thesis ch. 5), duct_square_ch5.toml": {"config": "configs/duct_square_ch5.toml"},
        "2D dense channel, nu = 0.565 (thesis §2.6), validation_2d.toml": {"config": "configs/validation_2d.toml"},
    }


def csv_row(name: str, r: dict) -> dict:
    return {"case": name, "N": r["N"], "dim": r["dim"], "geometry": r["geometry"], "nu": round(r["nu"], 5),
            "e_n": r["e_n"], "collisions_per_s": round(r["collisions_per_s"]), "events_per_s": round(r["events_per_s"]),
            "events_per_collision": round(r["events_per_collision"], 3), "ns_per_event": round(r["ns_per_event"], 1),
            "ratio_events_per_s": round(r["ratio_events_per_s"], 3),
            "ratio_collisions_per_s": round(r["ratio_collisions_per_s"], 3),
            "engine_bytes_per_particle": round(r["engine_bytes_per_particle"], 1), "peak_rss_bytes": r["peak_rss_bytes"],
            "spread": round(r["spread"], 3)}


def main() -> None:
    info = machine.describe()
    print(f"{info['cpu']}, {info['cores']} cores, load {info['loadavg_at_start']}; {REPEATS} x {SECONDS:g} s per case")
    measured = {}
    for name, spec in cases().items():
        measured[name] = in_subprocess(spec)
        r = measured[name]
        print(f"{name:62s} N={r['N']:7d} {r['events_per_s'] / 1e6:6.3f} M events/s {r['collisions_per_s'] / 1e6:6.3f} "
              f"M coll/s {r['ns_per_event']:6.0f} ns/event {r['engine_bytes_per_particle']:5.0f} B/particle", flush=True)
    again = in_subprocess(cases()[BASELINE])
    base = statistics.median(s["events_per_s"] for s in measured[BASELINE]["repeats"] + again["repeats"])
    base_c = statistics.median(s["collisions_per_s"] for s in measured[BASELINE]["repeats"] + again["repeats"])
    for r in measured.values():
        r["ratio_events_per_s"] = r["events_per_s"] / base
        r["ratio_collisions_per_s"] = r["collisions_per_s"] / base_c
    data = {"machine": info, "repeats": REPEATS, "seconds": SECONDS, "baseline": BASELINE,
            "baseline_drift": again["events_per_s"] / measured[BASELINE]["events_per_s"],
            "baseline_events_per_s": base, "baseline_collisions_per_s": base_c, "cases": measured}
    results.save("engine_speed", data, [csv_row(n, r) for n, r in measured.items()])
    startup.main()  # start-up and JIT times, then the document


if __name__ == "__main__":
    main()
