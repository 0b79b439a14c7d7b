"""Investigations of chapter 5: the plates' wave times against T0 and size, the square duct's sign of
beta_w, and its corners' density against its centre."""

from __future__ import annotations

import math
from pathlib import Path

from ..config import tomllib
from ..sweep.fit import point_rows
from .findings import SIGMAS, corner_and_centre, read_rows
from .investigations import EXPLAINED, NOT_RUN, OPEN, Result

# The thesis' times of its plates snapshots (§5.4.1, Figs. 5.8-5.14) and its square duct's (§5.4.2,
# Figs. 5.18-5.25), in sqrt(d/g).
PLATES_TIMES = {"double wave": 3.9, "plug": 6.4, "symmetric wave": 20.79, "asymmetric wave": 45.3, "slug": 225.3}
DUCT_TIMES = {"square wave": 5.9, "plug": 10.9, "symmetric wave": 36.9, "asymmetric wave": 38.9, "slug": 70.2}
NEAR = 2.0  # a first time "matches" the thesis' when within this factor of it


def label_times(point_dir: Path) -> dict | None:
    """{label: [times of the frames so labelled]} from a point's spectrum_labels.csv; None without it."""
    path = point_dir / "spectrum_labels.csv"
    if not path.exists():
        return None
    out: dict = {}
    for row in read_rows(path):
        out.setdefault(row["label"], []).append(float(row["time"]))
    return out


def first_times(times: dict, labels) -> dict:
    """{label: the first time it is seen, or nan}."""
    return {k: min(times[k]) if times.get(k) else math.nan for k in labels}


def _cell(t: float) -> str:
    return "—" if not math.isfinite(t) else f"{t:.0f}"


def _points(runs: Path, sweep: str):
    """(the point's config.toml, its label times) of every point of the sweep with spectrum labels."""
    sweep_dir = Path(runs) / sweep
    if not (sweep_dir / "index.csv").exists():
        return []
    out = []
    for r in point_rows(sweep_dir):
        times = label_times(sweep_dir / r["name"])
        if times is not None:
            cfg = tomllib.loads((sweep_dir / r["name"] / "config.toml").read_text())
            out.append((cfg, times))
    return out


def matched(first: dict, thesis: dict) -> list[str]:
    """The labels whose first time is within a factor NEAR of the thesis' time."""
    return [k for k, t in thesis.items() if math.isfinite(first[k]) and 1 / NEAR <= first[k] / t <= NEAR]


def in_order(first: dict, thesis: dict) -> bool:
    """Are all of the thesis' labels seen, their first times rising in the order of the thesis' times?"""
    times = [first[k] for k in sorted(thesis, key=thesis.get)]
    return all(math.isfinite(t) for t in times) and all(a < b for a, b in zip(times, times[1:]))


def delay(first: dict, thesis: dict) -> float:
    """The median over the labels seen of (our first time) / (the thesis' time); nan if none is seen."""
    ratios = sorted(first[k] / t for k, t in thesis.items() if math.isfinite(first[k]))
    if not ratios:
        return math.nan
    n = len(ratios)
    return ratios[n // 2] if n % 2 else 0.5 * (ratios[n // 2 - 1] + ratios[n // 2])


def _delay_cell(first: dict, thesis: dict) -> str:
    d = delay(first, thesis)
    return f"{'all, in order' if in_order(first, thesis) else 'no'}; {'—' if math.isnan(d) else f'{d:.2g}'}"


def plates_timing(runs: Path) -> Result:
    pts = [(f"T0 = {c['T0']:g}, W/d = {c['W_d']:g}, e_n = {c['e_n']:g}", t)
           for c, t in sorted(_points(runs, "ch5_plates_t0") + _points(runs, "ch5_plates"),
                              key=lambda p: (p[0]["W_d"], p[0]["T0"], p[0]["e_n"]))]
    if not pts:
        return Result(NOT_RUN, "Neither ch5_plates_t0 nor ch5_plates has spectrum labels yet.")
    labels = list(PLATES_TIMES)
    lines = ["The first frame (t in sqrt(d/g), frames every 1.0) that `granpois spectrum --from 0` labels with each "
             "pattern, plates, ν = 0.15, e_n = 0.85, β_w = −0.6, L:W:D = 2:1:1, started from a lattice with "
             "Gaussian velocities at temperature T0 (the thesis states a lattice and random velocities, no "
             "temperature). The thesis' times are those of its snapshots, so they bound its first times from above.",
             "", "| run | " + " | ".join(labels) + " | within ×2 of the thesis | thesis' sequence; median delay |",
             "|---|" + "---|" * (len(labels) + 2),
             "| the thesis | " + " | ".join(f"{PLATES_TIMES[k]:g}" for k in labels) + " | — | — |"]
    best = []
    for name, times in pts:
        first = first_times(times, labels)
        ok = matched(first, PLATES_TIMES)
        best.append((len(ok), name))
        lines.append(f"| {name} | " + " | ".join(_cell(first[k]) for k in labels) + f" | {len(ok)} of {len(labels)} | "
                     f"{_delay_cell(first, PLATES_TIMES)} |")
    n_best, who = max(best)
    lines.append("")
    if n_best >= len(labels) - 1:
        lines.append(f"{who} brings {n_best} of the {len(labels)} first times within a factor {NEAR:g} of the "
                     "thesis' snapshots: the initial temperature (with the size) explains the timing.")
        return Result(EXPLAINED, "\n".join(lines))
    lines.append(f"At best ({who}) {n_best} of the {len(labels)} first times fall within a factor {NEAR:g} of the "
                 "thesis' snapshot times; the median delay is our first time over the thesis' per label seen (labels "
                 "are a heuristic reading of the modes and come and go, so a first time can precede the stage's "
                 "main appearance). Open question: what initial state and time unit the thesis used; T0 over three "
                 "decades does not close the gap, so the initial temperature alone does not explain it.")
    return Result(OPEN, "\n".join(lines))


def duct_sign(runs: Path) -> Result:
    pts = sorted(_points(runs, "ch5_duct_square"), key=lambda p: (-p[0]["beta_w"], p[0]["e_n"]))
    if not pts:
        return Result(NOT_RUN, "ch5_duct_square has no spectrum labels yet.")
    labels = list(DUCT_TIMES)
    lines = ["The square duct (ν = 0.15, L:W:D = 2:1:1), whose β_w the thesis gives as +0.6 in §5.4.2's text and "
             "−0.6 in Fig. 5.17's caption, run at both: the first time of each label (`granpois spectrum --from "
             "0`) and how many frames carry it.", "",
             "| run | " + " | ".join(labels) + " | thesis' sequence; median delay |", "|---|" + "---|" * (len(labels) + 1),
             "| the thesis (snapshot times) | " + " | ".join(f"{DUCT_TIMES[k]:g}" for k in labels) + " | — |"]
    seen, ordered = {}, {}
    for cfg, times in pts:
        first = first_times(times, labels)
        beta = cfg["beta_w"]
        seen[beta] = max(seen.get(beta, []), matched(first, DUCT_TIMES), key=len)
        if in_order(first, DUCT_TIMES):
            ordered[beta] = first
        lines.append(f"| β_w = {beta:+g}, e_n = {cfg['e_n']:g}, W/d = {cfg['W_d']:g} | " + " | ".join(
            f"{_cell(first[k])} ({len(times.get(k, []))} frames)" if times.get(k) else "—" for k in labels)
            + f" | {_delay_cell(first, DUCT_TIMES)} |")
    lines.append("")
    if len(ordered) == 1:
        (beta, first), = ordered.items()
        ratios = [first[k] / DUCT_TIMES[k] for k in labels]
        lines.append(f"Only β_w = {beta:+g} shows the thesis' whole sequence in its order (each label's first time "
                     f"after the previous one's), every stage {min(ratios):.2g}-{max(ratios):.2g} × the thesis' "
                     f"snapshot time (median {delay(first, DUCT_TIMES):.2g}): the sign that reproduces the thesis is "
                     f"β_w = {beta:+g}. The common delay, which the plates show too, is the subject of the "
                     "plates' timing investigation.")
        return Result(EXPLAINED, "\n".join(lines))
    counts = {b: len(v) for b, v in seen.items()}
    winner = max(counts, key=counts.get)
    if counts[winner] >= 3 and all(c < counts[winner] for b, c in counts.items() if b != winner):
        lines.append(f"β_w = {winner:+g} reproduces more of the sequence ({counts[winner]} of {len(labels)} labels "
                     f"within a factor {NEAR:g} of the thesis' times): the figure's sign is the one that was run.")
        return Result(EXPLAINED, "\n".join(lines))
    lines.append("Neither sign reproduces the sequence in the thesis' order and timing ("
                 + ", ".join(f"β_w = {b:+g}: {c} of {len(labels)} labels near the thesis' times" for b, c in counts.items())
                 + f"; the whole sequence in the thesis' order: {', '.join(f'β_w = {b:+g}' for b in ordered) or 'neither'}). "
                   "Open question: whether a longer run brings the missing stages, or the labeller misses "
                   "patterns the thesis saw in its iso-surfaces; the iso-surface figures of this report show the "
                   "frames themselves.")
    return Result(OPEN, "\n".join(lines))


MEAN_FIELDS = "ch5_mean_fields"
CORNER_TOL = 0.02  # the finding's tolerance on "as dense as the centre", read off Fig. 5.2b


def corner_reach(width: float, radius: float = 0.5) -> float:
    """The fraction of a corner bin (width x width at two walls, in d) that a sphere's centre can reach:
    the centres keep `radius` from each wall."""
    return (max(width - radius, 0.0) / width) ** 2


def duct_corners(runs: Path) -> Result:
    """Fig. 5.2b's corners against the centre: the corner bins' nu over the whole bin and over the part a
    centre can reach, per e_n of the square duct in ch5_mean_fields."""
    sweep_dir = Path(runs) / MEAN_FIELDS
    rows = [r for r in (point_rows(sweep_dir) if (sweep_dir / "index.csv").exists() else [])
            if r.get("geometry") == "duct" and (sweep_dir / r["name"] / "fields.csv").exists()]
    if not rows:
        return Result(NOT_RUN, f"No square-duct fields.csv in {sweep_dir}.")
    lines = ["ν (fields.csv of `granpois bin`, its default grid) in the four corner bins and the 2 × 2 central "
             "bins of the square duct of ch5_mean_fields (β_w = 1, ν = 0.15, W/d = 30); a bin's ν counts the "
             "centres in it over the whole bin volume, but a centre keeps d/2 from each wall, so it reaches only "
             "a fraction ((w − d/2)/w)² of a corner bin of width w.", "",
             "| e_n | bin width | corner ν (whole bin) | reachable fraction | corner ν (reachable part) | centre ν | "
             "corner / centre (reachable) |", "|---|---|---|---|---|---|---|"]
    at_08 = None
    for r in sorted(rows, key=lambda r: -r["e_n"]):
        got = corner_and_centre(sweep_dir / r["name"] / "fields.csv", "nu")
        (c, ce), (m, me), width = got["corner"], got["centre"], got["width"]
        frac = corner_reach(width)
        cr, cre = c / frac, ce / frac
        lines.append(f"| {r['e_n']:g} | {width:.3g} d | {c:.4g} ± {ce:.2g} | {frac:.3f} | {cr:.4g} ± {cre:.2g} | "
                     f"{m:.4g} ± {me:.2g} | {cr / m:.3f} |")
        if math.isclose(r["e_n"], 0.8):
            at_08 = (cr, cre, m, me, c)
    if at_08 is None:
        return Result(NOT_RUN, "\n".join(lines + ["", "No point at e_n = 0.8."]))
    cr, cre, m, me, c = at_08
    ok = abs(cr - m) <= SIGMAS * math.hypot(cre, me) + CORNER_TOL
    lines += ["", f"The thesis' bins are 50 × 50 over W/d = 60 (1.2 d: a corner bin reaches {corner_reach(1.2):.2f} of "
              f"its volume). At e_n = 0.8 our corner bins hold ν = {c:.3g} over the whole bin and {cr:.3g} ± {cre:.2g} over "
              f"the part a centre reaches, against {m:.3g} ± {me:.2g} at the centre."]
    if ok:
        return Result(EXPLAINED, "\n".join(lines + ["", "Conclusion: counted over the volume the centres can reach, "
                                                   "the corners at e_n = 0.8 are as dense as the centre (within "
                                                   f"{SIGMAS:g} errors + {CORNER_TOL:g}), as the thesis says; the "
                                                   "finding's whole-bin ν is diluted by the unreachable 1 − "
                                                   "((w − d/2)/w)² of the corner bin (finding 5.2-duct-corners "
                                                   "checks the corners' rise with inelasticity on that ν)."]))
    return Result(OPEN, "\n".join(lines + ["", "Open: the corners differ from the centre at e_n = 0.8 over the whole "
                                               "bin and over its reachable part; which volume did the thesis' Fig. "
                                               "5.2b divide by, and is our W/d = 30 too narrow for its corners?"]))

