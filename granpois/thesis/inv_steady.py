"""Investigation: are the sweeps' windows in a steady state (collisions per particle, the drift of E(t), the
balance of gravity's work against dissipation), and does a finding change between the window's halves?"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..config import tomllib
from ..sweep.collect import flatten_summary
from ..sweep.fit import fit_rows, point_rows
from .investigations import EXPLAINED, NOT_RUN, OPEN, Result

BLOCKS = 8  # block means of E(t) over the window for the drift's standard error
DRIFT_SIGMAS = 3.0  # a drift counts when beyond this many standard errors ...
DRIFT_MIN = 0.02  # ... and beyond this fraction of the mean energy over the window
HALVES_SWEEP = "ch4_slip_kn_en"
HALVES_Y, HALVES_X, HALVES_RANGE = "y_walls.U_w_over_U0", "Kn_enskog_mean", (0.01, 0.32)


def window_stats(point_dir: Path) -> dict | None:
    """Steady-state numbers of a point's bin window (summary.toml [window]) from run.h5's observables:
    `collisions` per particle in the window (2 x pair collisions / N), `drift` = the linear change of
    the kinetic energy over the window divided by its mean, with `drift_err` (from BLOCKS block means),
    and `imbalance` = the kinetic energy gained over the window / gravity's work over it (0 in a steady
    state: the work is all dissipated). None without summary.toml or run.h5."""
    import h5py

    summary, run = point_dir / "summary.toml", point_dir / "run.h5"
    if not summary.exists() or not run.exists():
        return None
    win = tomllib.loads(summary.read_text()).get("window", {})
    with h5py.File(run, "r") as f:
        obs = f["observables"]
        t = obs["kinetic_energy/time"][:]
        ke = obs["kinetic_energy/value"][:]
        pairs = obs["pair_collisions/value"][:]
        work = obs["gravity_work/value"][:]
        n = f["particles/all/position/value"].shape[1]
    i0 = int(np.searchsorted(t, win.get("t_from", t[0]) - 1e-9))
    i1 = int(np.searchsorted(t, win.get("t_to", t[-1]) + 1e-9))
    return {"collisions": 2.0 * (pairs[i1 - 1] - pairs[i0]) / n, **energy_drift(t[i0:i1], ke[i0:i1]),
            "imbalance": float((ke[i1 - 1] - ke[i0]) / max(work[i1 - 1] - work[i0], 1e-300)),
            "duration": float(t[i1 - 1] - t[i0])}


def energy_drift(t: np.ndarray, e: np.ndarray, blocks: int = BLOCKS) -> dict:
    """Relative drift of e(t): (slope of a straight line through the `blocks` block means) x duration /
    mean e, and its standard error from the block means' scatter about the line (nan with < 3 blocks)."""
    if blocks < 3 or len(t) < blocks:
        return {"drift": math.nan, "drift_err": math.nan}
    m = len(t) // blocks
    tb = t[:m * blocks].reshape(blocks, m).mean(axis=1)
    eb = e[:m * blocks].reshape(blocks, m).mean(axis=1)
    coef, cov = np.polyfit(tb, eb, 1, cov=True)
    scale = (t[-1] - t[0]) / float(np.mean(e))
    return {"drift": float(coef[0] * scale), "drift_err": float(math.sqrt(cov[0, 0]) * scale)}


def drifting(s: dict) -> bool:
    """Does a point's energy drift beyond DRIFT_SIGMAS standard errors and DRIFT_MIN of its mean?"""
    return abs(s["drift"]) > max(DRIFT_SIGMAS * s["drift_err"], DRIFT_MIN)


def sweep_table(runs: Path) -> tuple[list[str], list[str]]:
    """Markdown rows (one per sweep with results) and the names of sweeps with a drifting point."""
    rows, bad = [], []
    for sweep_dir in sorted(p for p in Path(runs).iterdir() if (p / "index.csv").exists()):
        stats = [s for s in (window_stats(sweep_dir / r["name"]) for r in point_rows(sweep_dir)) if s]
        if not stats:
            continue
        coll = np.array([s["collisions"] for s in stats])
        drift = [s for s in stats if drifting(s)]
        worst = max(stats, key=lambda s: abs(s["drift"]))
        imb = max(abs(s["imbalance"]) for s in stats)
        if drift:
            bad.append(sweep_dir.name)
        rows.append(f"| {sweep_dir.name} | {len(stats)} | {coll.min():.3g} / {np.median(coll):.3g} | "
                    f"{100 * worst['drift']:+.2g} ± {100 * worst['drift_err']:.2g} % | {len(drift)} | "
                    f"{100 * imb:.2g} % |")
    return rows, bad


def steady_state(runs: Path) -> Result:
    rows, bad = sweep_table(runs)
    if not rows:
        return Result(NOT_RUN, "No sweep has bin results yet.")
    head = ["Per sweep, over each point's bin window (after the transient `bin` detects from E(t)): the "
            "collisions per particle in the window (fewest / median over the points); the largest relative "
            "drift of the kinetic energy across the window (a straight line through 8 block means, times the "
            "window's length, over the mean; ± its standard error); how many points drift beyond "
            f"{DRIFT_SIGMAS:g} errors and {100 * DRIFT_MIN:g} %; and the largest share of gravity's work in the "
            "window that went into kinetic energy rather than dissipation (0 in a steady state).", "",
            "| sweep | points | collisions per particle | largest E drift | drifting | largest energy imbalance |",
            "|---|---|---|---|---|---|", *rows, ""]
    if bad:
        text = ("Drifting points remain in " + ", ".join(bad) + ": their numbers are of a flow still "
                "developing, and a disagreement there may be one of run length.")
        return Result(OPEN, "\n".join(head + [text]))
    return Result(EXPLAINED, "\n".join(head + [
        "No point drifts: every window is in a steady state at this size, so run length does not explain the "
        "disagreements (their windows are long against E(t)'s drift, if not always against the mean flow's "
        "slowest correlation time, which `bin` warns of in the error bars)."]))


def half_windows(point_dir: Path, cache: Path) -> list[dict]:
    """bin's summaries of the first and the second half of the point's window, computed once into
    `cache`/first and `cache`/second (reused while newer than run.h5; the report keeps them in
    RUNS/.halves/, beside the sweeps)."""
    from ..analysis import profiles

    win = tomllib.loads((point_dir / "summary.toml").read_text())["window"]
    mid = 0.5 * (win["t_from"] + win["t_to"])
    out = []
    for name, (a, b) in {"first": (win["t_from"], mid), "second": (mid, win["t_to"])}.items():
        path = cache / name / "summary.toml"
        if not path.exists() or path.stat().st_mtime < (point_dir / "run.h5").stat().st_mtime:
            (cache / name).mkdir(parents=True, exist_ok=True)
            res = profiles.compute(point_dir, profiles.BinOptions(t_from=a, t_to=b, smooth=7))
            profiles.write(res, f"granpois bin {point_dir.name} --from {a:g} --to {b:g} --smooth 7", cache / name)
        out.append(tomllib.loads(path.read_text()))
    return out


def exponent_halves(runs: Path) -> Result:
    sweep_dir = Path(runs) / HALVES_SWEEP
    if not (sweep_dir / "index.csv").exists():
        return Result(NOT_RUN, f"{HALVES_SWEEP} has not been run.")
    rows = [r for r in point_rows(sweep_dir) if r["has_summary"]]
    if len(rows) < 6:
        return Result(NOT_RUN, f"{len(rows)} points of {HALVES_SWEEP} have results; need >= 6.")
    halves = {"whole": rows, "first": [], "second": []}
    for r in rows:
        first, second = half_windows(sweep_dir / r["name"], Path(runs) / ".halves" / HALVES_SWEEP / r["name"])
        for name, doc in (("first", first), ("second", second)):
            halves[name].append({"name": r["name"], "has_summary": True, "e_n": r["e_n"], **flatten_summary(doc)})
    lines = [f"U_w/U_0 ∝ Kn^α ({HALVES_SWEEP}, Kn in {HALVES_RANGE}), fitted over each point's whole bin "
             "window and over its first and second halves separately (bin --smooth 7, as the sweep):", "",
             "| e_n | whole window | first half | second half |", "|---|---|---|---|"]
    apart = []
    fits = {h: {f["e_n"]: f for f in fit_rows(pts, HALVES_Y, HALVES_X, ("e_n",), HALVES_RANGE)}
            for h, pts in halves.items()}
    for e_n in sorted(fits["whole"], reverse=True):
        cells = [fits[h].get(e_n) for h in ("whole", "first", "second")]
        lines.append(f"| {e_n:g} | " + " | ".join(f"{c['alpha']:.3f} ± {c['alpha_err']:.3f}" if c else "—"
                                                for c in cells) + " |")
        a, b = cells[1], cells[2]
        if a and b and abs(a["alpha"] - b["alpha"]) > 2 * math.hypot(a["alpha_err"], b["alpha_err"]):
            apart.append(f"{e_n:g}")
    if apart:
        return Result(OPEN, "\n".join(lines + ["", "The halves differ beyond two errors at e_n = "
                                               + ", ".join(apart) + ": the exponent still moves with time."]))
    return Result(EXPLAINED, "\n".join(lines + ["", "The two halves agree within two errors at every e_n: the "
                                                "exponent does not move with time, so a longer run would not "
                                                "bring it to the thesis' value."]))
