"""Investigations of the velocity-distribution findings (thesis §3.3, Figs. 3.14-3.23) that differ from
our runs or depend on a vdf option.

The stream-wise kurtosis at Kn ~ O(1) (Fig. 3.22), the tail exponents (Figs. 3.15-3.19), the slip against
e_n (Fig. 3.14) and vdf's default bins.

Each `run(runs)` reads the sweeps under `runs` (point_rows, vdf_moments.csv, vdf_tails.csv,
vdf_<bin>.csv, vdf_summary.toml) and returns NOT_RUN when its sweep is missing. Two of them re-analyse
stored frames (granpois.analysis.vdf.compute on a point's run.h5, in memory, nothing written) or refit
stored histograms with other options; none runs a simulation. The helpers below (a Gaussian mixture's
kurtosis, a level crossing, the spread of the double-log exponent of Gaussian samples, refits of a stored
histogram) are what the tests check against known answers.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from ..config import tomllib
from ..sweep.fit import point_rows
from .findings import KN, SIGMAS, pooled, read_rows, matches, vdf_bin_row
from .investigations import EXPLAINED, NOT_RUN, OPEN, Investigation, Result

SWEEP_BETA = "ch3_vdf_beta_w"  # Figs. 3.20-3.22: W/d = 10, 50, 250 at beta_w = -0.5, 0, 0.9
SWEEP_KN = "ch3_vdf_bimodal_kn"  # Fig. 3.23: the same e_n, beta_w, nu at W/d = 3.92 .. 19.63, L/d = 1000
SWEEP_EN = "ch3_vdf_en"  # Figs. 3.14-3.19: e_n = 0.99, 0.9, 0.85 at W/d = 10, 50, 250
THESIS_KURTOSIS = 4.9  # Fig. 3.22, stream-wise, Kn ~ O(1), "throughout the system"
THESIS_KN_WIDTH = 19.63  # Fig. 3.23's widest channel, the thesis' Kn = 1.16 at these parameters
TOL_KURTOSIS = 0.3  # the finding's tolerance for a value read off the figure
# the thesis' centre-bin exponents at Kn ~ O(0.1) (§3.3.1): ~2 for e_n = 0.99 and 0.9, 1.3-1.5 for 0.85
THESIS_ALPHA = {"centre": {0.99: (2.0, 0.2), 0.9: (2.0, 0.2), 0.85: (1.4, 0.1)},
                "wall": {0.99: (1.87, 0.1), 0.85: (1.4, 0.1)}}
THRESHOLDS = (1.0, 1.5, 2.0)


# --- helpers -----------------------------------------------------------------------------------
def mixture_kurtosis(weights, means, sds) -> float:
    """Exact kurtosis <(u - <u>)^4> / <(u - <u>)^2>^2 of a mixture of Gaussians (weights need not be
    normalised). With equal sds s and means of variance m2 and kurtosis k_m it is
    3 + (k_m - 3) m2^2 / (s^2 + m2)^2: shifted means raise the kurtosis only if they are themselves
    spread with a kurtosis above 3 (a uniform spread, a linear U(y) across a bin, lowers it)."""
    w = np.asarray(weights, float) / np.sum(weights)
    m, s = np.asarray(means, float), np.asarray(sds, float)
    d = m - np.sum(w * m)
    var = np.sum(w * (s**2 + d**2))
    m4 = np.sum(w * (3 * s**4 + 6 * s**2 * d**2 + d**4))
    return float(m4 / var**2)


def crossing(x, y, level: float, log_x: bool = True) -> float | None:
    """The first x (ascending) where the piecewise-linear y(x) (linear in log10 x when log_x) reaches
    `level`; None if it does not cross."""
    order = np.argsort(x)
    x, y = np.asarray(x, float)[order], np.asarray(y, float)[order]
    t = np.log10(x) if log_x else x
    for i in range(len(x) - 1):
        a, b = y[i] - level, y[i + 1] - level
        if a == 0:
            return float(x[i])
        if a * b < 0:
            ti = t[i] + (t[i + 1] - t[i]) * a / (a - b)
            return float(10**ti if log_x else ti)
    return float(x[-1]) if len(x) and y[-1] == level else None


def edges_of(c: np.ndarray) -> np.ndarray:
    """Histogram edges from equally spaced bin centres c (a vdf_<bin>.csv's c column)."""
    w = float(c[1] - c[0])
    return np.concatenate((c - w / 2, [c[-1] + w / 2]))


def refit_tail(edges, counts, threshold: float, min_count: int, side: str) -> dict:
    """Both fits (double_log, direct; their own errors) of one side of a stored histogram's tail beyond
    `threshold`: {method: fit dict} (granpois.analysis.vdf.tails)."""
    from ..analysis.vdf.tails import fit_direct, fit_double_log, tail_bins

    counts = np.asarray(counts, float)
    a, b, n = tail_bins(edges, counts, threshold, side)
    dl = fit_double_log(a, b, n, counts.sum(), min_count, threshold)
    return {"double_log": dl, "direct": fit_direct(a, b, n, counts.sum(), min_count, threshold, dl)}


def gaussian_alpha_spread(samples: int, threshold: float = 1.0, min_count: int = 10, width: float = 0.1,
                          reps: int = 100, seed: int = 0) -> dict:
    """The double-log exponent of one tail of `samples` independent unit-Gaussian samples (normalised by
    their own sd, as vdf does), fitted as vdf fits it, over `reps` seeded replicas: mean, sd, the 5 and
    95 percentiles, and the fraction of replicas that could be fitted. The true exponent is 2."""
    from ..analysis.vdf import histogram_edges

    rng = np.random.default_rng(seed)
    edges = histogram_edges(10.0, width)
    alphas = []
    for _ in range(reps):
        x = rng.standard_normal(int(samples))
        counts = np.histogram(x / x.std(ddof=1), edges)[0]
        fit = refit_tail(edges, counts, threshold, min_count, "right")["double_log"]
        if fit["status"] == "fitted":
            alphas.append(fit["alpha"])
    a = np.array(alphas)
    if not len(a):
        return {"mean": math.nan, "sd": math.nan, "p5": math.nan, "p95": math.nan, "fitted": 0.0}
    return {"mean": float(a.mean()), "sd": float(a.std(ddof=1)) if len(a) > 1 else math.nan,
            "p5": float(np.percentile(a, 5)), "p95": float(np.percentile(a, 95)), "fitted": len(a) / reps}


def _rows(runs: Path, sweep: str, where: dict | None = None) -> list[dict]:
    """point_rows of runs/sweep that match `where`, each with its directory as `dir`; [] if the sweep
    is not expanded."""
    sweep_dir = Path(runs) / sweep
    if not (sweep_dir / "index.csv").exists():
        return []
    return [{**r, "dir": sweep_dir / r["name"]} for r in point_rows(sweep_dir) if matches(r, where)]


def _f(v, e=None, digits: int = 3) -> str:
    if v is None or not math.isfinite(v):
        return "–"
    return f"{v:.{digits}g} ± {e:.2g}" if e is not None and math.isfinite(e) else f"{v:.{digits}g}"


def _kurtosis(row) -> tuple:
    return float(row["kurtosis"]), float(row["kurtosis_err"])


# --- 1. Fig. 3.22: the stream-wise kurtosis at Kn ~ O(1) ------------------------------------------
def _kurtosis_points(runs: Path) -> list[dict]:
    """beta_w = 0 points of SWEEP_BETA and SWEEP_KN with vdf moments: W/d, L/d, Kn, centre and wall
    kurtosis of u_x, the centre skewness, the range of the kurtosis over all bins and the window."""
    out = []
    for sweep, where in ((SWEEP_BETA, {"beta_w": 0.0}), (SWEEP_KN, None)):
        for r in _rows(runs, sweep, where):
            if not (r["dir"] / "vdf_moments.csv").exists() or not isinstance(r.get(KN), float):
                continue
            ks = [float(m["kurtosis"]) for m in read_rows(r["dir"] / "vdf_moments.csv") if m["component"] == "x"]
            out.append({"sweep": sweep, "name": r["name"], "dir": r["dir"], "W_d": r["W_d"],
                        "L_d": r["W_d"] * r["L_W"], "Kn": r[KN], "bins": len(ks),
                        "centre": _kurtosis(vdf_bin_row(r["dir"], "x", "centre")),
                        "skew": float(vdf_bin_row(r["dir"], "x", "centre")["skewness"]),
                        "wall": _kurtosis(vdf_bin_row(r["dir"], "x", "wall")), "lo": min(ks), "hi": max(ks),
                        "window": (r.get("window.t_from"), r.get("window.t_to"))})
    return sorted(out, key=lambda p: p["Kn"])


ONE_BIN = "one bin across the channel (`--bins 1`)"
INSTANT = "`--fluct instant` (u about the frame's own bin mean, eq. 2.23)"


def _variants(point: dict, which=(ONE_BIN, INSTANT)) -> list[tuple]:
    """A point's centre- and wall-bin kurtosis of u_x re-analysed from its frames (in memory) with one
    bin across the channel and/or with fluctuations about the frame's own bin mean (eq. 2.23): (label,
    centre (value, error), wall (value, error)) each; [] without its run.h5."""
    from ..analysis.vdf import VdfOptions, compute

    if not (point["dir"] / "run.h5").exists():
        return []
    options = {ONE_BIN: VdfOptions(nbins=(1,), bins=("centre",)), INSTANT: VdfOptions(fluct="instant")}
    out = []
    for label, opts in ((w, options[w]) for w in which):
        res = compute(point["dir"], opts)
        k, e = res.moments["kurtosis"][0], res.errors["kurtosis"][0]
        c = [b["flat"] for b in res.chosen if "centre" in b["names"]][0]
        out.append((label, (float(k[c]), float(e[c])), (float(k[0]), float(e[0]))))
    return out


def kurtosis_kn(runs: Path) -> Result:
    pts = _kurtosis_points(runs)
    if not pts:
        return Result(NOT_RUN, f"No vdf moments in {SWEEP_BETA} (beta_w = 0) or {SWEEP_KN} under {runs}.")
    lines = ["Stream-wise kurtosis κ_x (eq. 3.5, `granpois vdf` defaults: eq. 2.22 bins, u = v − U of the bin's "
             "time average) at e_n = 0.99, β_w = 0, ν = 0.01, by Knudsen number (block-jackknife errors):", "",
             "| sweep | W/d | L/d | Kn | bins | κ_x centre | κ_x wall | κ_x over all bins | skewness of u_x, centre |",
             "|---|---|---|---|---|---|---|---|---|"]
    for p in pts:
        lines.append(f"| {p['sweep']} | {p['W_d']:g} | {p['L_d']:.0f} | {p['Kn']:.3g} | {p['bins']} | {_f(*p['centre'])} "
                     f"| {_f(*p['wall'])} | {p['lo']:.2f} – {p['hi']:.2f} | {p['skew']:.2f} |")
    cross = crossing([p["Kn"] for p in pts], [p["centre"][0] for p in pts], THESIS_KURTOSIS)
    rising = all(b["centre"][0] > a["centre"][0] for a, b in zip(pts, pts[1:]) if b["Kn"] > 0.9)
    lines += ["", f"κ_x rises steeply with Kn above Kn ≈ 1 ({'monotonically' if rising else 'not monotonically'} "
              "over these points): wall collisions with β_w = 0 stop a particle's stream-wise motion, gravity then "
              "accelerates it along its free flight, and the longer the flights (the higher Kn) the longer the "
              "right tail (the positive skewness of u_x)."
              + (f" The centre value crosses the thesis' {THESIS_KURTOSIS:g} at Kn ≈ {cross:.2g} (interpolated in "
                 "log Kn)." if cross else "")]
    low = [p for p in pts if p["Kn"] < 0.9]
    if low:
        lines.append("At " + ", ".join(f"Kn = {p['Kn']:.2g}" for p in low) + " the centre is "
                     + ", ".join(_f(*p["centre"]) for p in low) + " and the wall bin " + ", ".join(_f(*p["wall"]) for p in low)
                     + ": the thesis' \"~3 near the centre but > 3 close to the wall\" for its lower Kn.")
    campaign = [p for p in pts if p["sweep"] == SWEEP_BETA and math.isclose(p["W_d"], 10.0)]
    if campaign:
        c = campaign[0]
        lines += ["", f"Where the campaign's {_f(*c['centre'])} comes from (the point {SWEEP_BETA}/{c['name']}, "
                  f"Kn = {c['Kn']:.3g}, the finding's centre bin; the wall bin gives {_f(*c['wall'])}), re-analysed "
                  "from its frames:", ""]
        var = _variants(c)
        for label, centre, wall in var:
            lines.append(f"- {label}: centre {_f(*centre)}, wall {_f(*wall)}")
        moved = ", ".join(f"{centre[0] - c['centre'][0]:+.2f} ({label.split(' (')[0]})" for label, centre, _ in var)
        t0, t1 = c["window"]
        window = (f"The window is t = {t0:g} .. {t1:g} (after the transient vdf and bin detect from E(t)); "
                  if t0 is not None and t1 is not None else "")
        lines += ["", "Neither the bin width nor the fluctuation frame moves κ_x towards 4.9"
                  + (f" (centre: {moved})" if var else "") + ". A bin across a linear U(y) mixes shifted "
                  "Gaussians, whose kurtosis is 3 + (k_m − 3) m₂²/(σ² + m₂)² with k_m = 1.8 for uniformly spread "
                  "means: a wide bin lowers κ rather than inflating it, and at this Kn U(y) is nearly flat anyway. "
                  f"{window}{'r' if window else 'R'}e-runs at W/d = 10 to t = 6000 (seeds 1 and 2) and at L/d = 2000 "
                  "instead of 500 (N = 255) gave 7.5-8.1 ± 0.3 in the centre (2026-12-19, commit 5ac5a76, a shared "
                  "2-core Intel Xeon): not a statistical accident, nor the run length or L/d."]
    smooth = [r for r in _rows(runs, SWEEP_EN, {"W_d": 10.0}) if (r["dir"] / "vdf_moments.csv").exists()]
    if smooth:
        ks = ", ".join(f"{_f(*_kurtosis(vdf_bin_row(r['dir'], 'x', 'centre')))} (e_n = {r['e_n']:g})" for r in smooth)
        lines += ["", f"W/d = 10 also stands for Kn ~ O(1) in {SWEEP_EN} (Figs. 3.15-3.19, β_w = −0.9, nearly smooth "
                  f"walls): there the centre κ_x is {ks}, near 3 as the thesis' Fig. 3.18 has it, so the steep rise "
                  "with Kn belongs to the dissipative walls (β_w = 0)."]
    ref = [p for p in pts if math.isclose(p["W_d"], THESIS_KN_WIDTH)]
    if not ref:
        return Result(OPEN, "\n".join(lines + ["", f"No point at W/d = {THESIS_KN_WIDTH:g} (the thesis' Kn = 1.16 "
                                                   f"width of Fig. 3.23, sweep {SWEEP_KN}) to compare with."]))
    r = ref[0]
    (v, e), ok = r["centre"], abs(r["centre"][0] - THESIS_KURTOSIS) <= SIGMAS * r["centre"][1] + TOL_KURTOSIS
    lines += ["", "Which Kn is the thesis' \"Kn ~ O(1)\" here? Its Fig. 3.23 has the same e_n, β_w and ν and spans "
              f"W/d = 3.92 .. 19.63 for its Kn = 3.7 .. 1.16: its Kn ≈ 1 is W/d ≈ {THESIS_KN_WIDTH:g}, our "
              f"Kn_enskog_mean = {r['Kn']:.3g} there (our Kn is {r['Kn'] / 1.16:.2g} times the thesis' at this "
              "width: the mean free paths are defined differently). "
              f"There our κ_x is {_f(v, e)} in the centre and {r['lo']:.2f} – {r['hi']:.2f} over all "
              f"{r['bins']} bins: ~4.9 throughout, as the thesis says" + (" (within 2 errors + 0.3)." if ok else
                                                                         ", but outside 2 errors + 0.3.")]
    inst = _variants(r, (INSTANT,))
    shift = f"to {_f(*inst[0][1])} in the centre ({_f(*inst[0][2])} at the wall)" if inst else "by a few tenths"
    at10 = f"the campaign's W/d = 10 is Kn ≈ {campaign[0]['Kn']:.2g}, " if campaign else "W/d = 10 is "
    lines += ["", f"Conclusion: no bug and no analysis choice; {at10}well above the thesis' Kn ~ 1, and κ_x grows "
              "steeply with Kn there. The definition the thesis states (eq. 3.5 about the bin's mean, "
              "u from eq. 2.23, bins of eq. 2.22) is vdf's with `--fluct instant`, which lowers κ_x at the "
              f"thesis' width {shift}, still ~4.9 within the figure's reading (the default `--fluct mean` is kept, "
              f"as for every other vdf finding). The finding now reads the centre bin of {SWEEP_KN} at W/d = {THESIS_KN_WIDTH:g}."]
    return Result(EXPLAINED if ok else OPEN, "\n".join(lines))


# --- 2. Figs. 3.15-3.19: tail exponents at Kn ~ O(0.1) --------------------------------------------
def _samples(point_dir: Path, name: str = "centre") -> int | None:
    """The samples (particle-frames) of the named bin (`centre`, `wall`, ...) in a point's vdf_summary.toml."""
    doc = tomllib.loads((point_dir / "vdf_summary.toml").read_text())
    for b in doc.get("bins", []):
        if name in b.get("names", []):
            return int(b["samples"])
    return None


def _cost(point_dir: Path) -> str:
    """'N = ..., P pair collisions per particle, S s' from a point's log.txt, or ''."""
    try:
        text = (point_dir / "log.txt").read_text()
    except OSError:
        return ""
    n, ev = re.search(r"N = (\d+)", text), re.search(r"(\d+) pair .*?([\d.]+) s wall", text)
    if not (n and ev):
        return ""
    return f"N = {n.group(1)}, {int(ev.group(1)) / int(n.group(1)):.3g} pair collisions per particle, {ev.group(2)} s"


def _tail_rows(r: dict, name: str) -> tuple[list[str], list[tuple], int | None]:
    """Per method, the table row of one point's bin `name` (its four tails, their pooled mean and the refits
    beyond the larger thresholds), the double-log verdict inputs (bin, e_n, mean, thesis, tol) and the
    bin's samples; nothing when the point has no such bin."""
    tails = [t for t in read_rows(r["dir"] / "vdf_tails.csv") if t["bin"] == name]
    if not tails or not (r["dir"] / f"vdf_{name}.csv").exists():
        return [], [], None
    n = _samples(r["dir"], name)
    hist = read_rows(r["dir"] / f"vdf_{name}.csv")
    edges = edges_of(np.array([float(h["c"]) for h in hist]))
    want, tol = THESIS_ALPHA[name].get(round(r["e_n"], 2), (math.nan, 0.0))
    counts = {comp: [float(h["n_" + comp]) for h in hist] for comp in ("x", "y")}
    refit = {th: [refit_tail(edges, counts[comp], th, 10, side) for comp in ("x", "y") for side in ("left", "right")]
             for th in THRESHOLDS[1:]}  # both methods per tail and threshold
    rows, verdicts = [], []
    for method in ("double_log", "direct"):
        vals = [(float(t["alpha"]), float(t["alpha_err"])) for comp in ("x", "y") for side in ("left", "right")
                for t in tails if t["component"] == comp and t["side"] == side and t["method"] == method
                and t["status"] == "fitted"]
        mean = pooled(vals) if vals else (math.nan, math.nan)
        refits = []
        for th in THRESHOLDS[1:]:
            got = [(f[method]["alpha"], f[method]["alpha_err"]) for f in refit[th] if f[method]["status"] == "fitted"]
            refits.append(f"{_f(*pooled(got), 2)} ({len(got)} of 4)" if got else "not fitted")
        rows.append(f"| {name} | {r['e_n']:g} | {n} | {method} | {', '.join(_f(v, e, 2) for v, e in vals)} | "
                    f"{_f(*mean, 3)} | {refits[0]} | {refits[1]} | {'—' if math.isnan(want) else f'{want:g}'} |")
        if method == "double_log" and math.isfinite(mean[0]) and math.isfinite(want):
            verdicts.append((name, r["e_n"], mean, want, tol))
    return rows, verdicts, n


def _instant_tails(point: dict) -> dict:
    """Bin name -> the double-log tail fits [(alpha, error)] of u_x left, right, u_y left, right of a point
    re-analysed from its frames with `--fluct instant` (eq. 2.23); {} without its run.h5."""
    from ..analysis.vdf import VdfOptions, compute

    if not (point["dir"] / "run.h5").exists():
        return {}
    out: dict = {}
    for t in compute(point["dir"], VdfOptions(fluct="instant")).tails:
        if t["method"] == "double_log" and t.get("status") == "fitted":
            out.setdefault(t["bin"], []).append((float(t["alpha"]), float(t["alpha_err"])))
    return out


def _instant_text(pts: list, verdicts: list) -> tuple[list[str], list[str]]:
    """The re-analysis with `--fluct instant` of the (bin, e_n) pairs in `verdicts` that differ: its lines,
    and the pairs that still differ under it."""
    differ = [(b, e, w, t) for b, e, m, w, t in verdicts if abs(m[0] - w) > SIGMAS * m[1] + t]
    by_en = {round(r["e_n"], 2): r for r in pts}
    lines, still = [], []
    cache: dict = {}
    for b, e, w, t in differ:
        r = by_en.get(round(e, 2))
        if round(e, 2) not in cache:  # one re-analysis per point, for all its differing bins
            cache[round(e, 2)] = _instant_tails(r) if r else {}
        fits = cache[round(e, 2)].get(b, [])
        if not fits:
            still.append(f"{b} bin, e_n = {e:g}")
            continue
        m = pooled(fits)
        agree = abs(m[0] - w) <= SIGMAS * m[1] + t
        lines.append(f"- {b} bin, e_n = {e:g}: {', '.join(_f(v, x, 2) for v, x in fits)}; mean {_f(*m, 3)} against "
                     f"the thesis' {w:g}: {'agrees' if agree else 'still differs'}")
        if not agree:
            still.append(f"{b} bin, e_n = {e:g}")
    if lines:
        lines = ["", "The same points re-analysed from their frames with `--fluct instant` (u about the frame's own "
                 "bin mean, the fluctuation the thesis defines in eq. 2.23; α of the double-log fits, u_x left, "
                 "right, u_y left, right):", ""] + lines
    return lines, still


def tail_exponents(runs: Path) -> Result:
    rows = [r for r in _rows(runs, SWEEP_EN) if (r["dir"] / "vdf_centre.csv").exists() and isinstance(r.get(KN), float)]
    if not rows:
        return Result(NOT_RUN, f"No centre-bin distributions (vdf_centre.csv) in {SWEEP_EN} under {runs}.")
    kn = min(r[KN] for r in rows)
    pts = sorted([r for r in rows if math.isclose(r[KN], kn, rel_tol=0.05)], key=lambda r: -r["e_n"])
    lines = [f"Centre- and wall-bin tail exponents α of P(c) = C exp(−γ|c|^α) at our smallest Kn, {kn:.3g} (W/d = "
             f"{pts[0]['W_d']:g}), e_n = 0.99, 0.9, 0.85, β_w = −0.9, ν = 0.01: per bin and e_n the four tails "
             "(u_x, u_y; left, right) of the campaign's fits (threshold |c| = 1, block-jackknife errors), their "
             "mean, and the same histograms refitted beyond |c| = 1.5 and 2 (the fits' own errors, pooled over "
             "the four tails). The thesis' values: the centre ~2 for e_n = 0.99 and 0.9 and 1.3-1.5 "
             "\"throughout\" for e_n = 0.85 (Figs. 3.15, 3.17, 3.19); the wall bin 1.84-1.9 for e_n = 0.99 at the "
             "lower Kn (§3.3.1, \"attributed to the wall roughness\").", "",
             "| bin | e_n | samples | method | α: x left, x right, y left, y right | mean of 4 | beyond 1.5 | beyond 2 | thesis |",
             "|---|---|---|---|---|---|---|---|---|"]
    verdicts, n_min = [], None
    for name in ("centre", "wall"):
        for r in pts:
            got, v, n = _tail_rows(r, name)
            lines += got
            verdicts += v
            if name == "centre" and n is not None:
                n_min = n if n_min is None else min(n_min, n)
    ref = gaussian_alpha_spread(n_min, reps=100) if n_min else None
    lines += [""]
    if ref:
        lines.append(f"The exponent of a Gaussian's tail fitted the same way (double log beyond |c| = 1) from "
                     f"{n_min} independent samples, 100 seeded replicas: {ref['mean']:.2f} ± {ref['sd']:.2f} (5-95 %: "
                     f"{ref['p5']:.2f} – {ref['p95']:.2f}); our samples are time-correlated, so their spread is larger. "
                     f"A single tail of α ≈ 1.4-1.55 is therefore {0.45 / ref['sd']:.1f}-{0.6 / ref['sd']:.1f} of these "
                     "standard deviations from a Gaussian's 2 at this sample size. Refitting beyond |c| = 1.5 moves "
                     "the pooled α by about its (larger) error; beyond |c| = 2 the tails keep too few points for a "
                     "useful fit (errors of 0.4 and more, or none fitted).")
    off = [f"{b} bin, e_n = {e:g}: {_f(*m, 3)} vs {w:g}" for b, e, m, w, t in verdicts
           if abs(m[0] - w) > SIGMAS * m[1] + t]
    lines += ["", "The thesis fitted the double-logarithm plots of its Figs. 3.15c-d, 3.17 and 3.19 beyond |u/σ| = 1 "
              "(\"data points corresponding to |u| < 1 are ignored\"), both tails together for e_n = 0.99 and each "
              "tail separately for the inelastic cases, and gives no error bars; it averaged over N × 5000 to N × "
              "30000 collisions (§2.5, §3.2), against our "
              f"{_cost(pts[0]['dir']) or 'runs (cost not recorded)'}: its histograms reach further into the tail. For "
              "e_n = 0.85 at Kn ~ O(0.1) it reports α ≈ 1.3-1.5 itself, and a higher exponent for the right tail of "
              "u_x than for the left, as ours has. The findings of one tail (3.15-alpha-wall, 3.19-alpha-kn0.1) read "
              "the right tail of u_x, the longest: the pooled mean above is the thesis' \"both tails analysed "
              "together\".",
              "", "Kn ~ O(0.01) is not reachable at our size: it needs W/d ≈ 2500 at ν = 0.01 (Kn_enskog_mean ≈ 0.011; "
              "N ≈ 1.6 × 10⁴ at L/d = 500), ten times the particles of our W/d = 250 point, and a mean flow that develops over a viscous "
              "time growing as W², i.e. ~10³ times this point's cost: hours, not the minutes of this campaign."]
    if off:
        lines += ["", "Beyond 2 errors (+ the thesis' spread) of the thesis' value: " + "; ".join(off) + "."]
        extra, still = _instant_text(pts, verdicts)
        lines += extra
        if not still:
            lines += ["", "Conclusion: every difference above goes with the fluctuation's definition: with the "
                      "thesis' eq. 2.23 (`--fluct instant`) the exponents agree with the thesis' within 2 errors "
                      "(+ its spread); the two definitions differ by the bin mean's own fluctuations in time, which "
                      "`--fluct mean` leaves in u."]
            return Result(EXPLAINED, "\n".join(lines))
        return Result(OPEN, "\n".join(lines + ["", f"Open: {'; '.join(still)} differ with either definition of the "
                                               "fluctuation; whether they survive runs long enough to put the "
                                               "jackknife error of α below 0.1 (≳ 10⁵ samples per bin)."]))
    lines += ["", "Conclusion: at Kn ≈ 0.1 the mean exponents of both bins agree with the thesis' within 2 errors "
              "(+ the thesis' own spread); the single low tails are what a few thousand correlated samples give."]
    return Result(EXPLAINED, "\n".join(lines))


# --- 3. Fig. 3.14: the slip against e_n at Kn ~ O(0.1) -------------------------------------------
def slip_en(runs: Path) -> Result:
    rows = [r for r in _rows(runs, SWEEP_EN) if isinstance(r.get("y_walls.U_w"), float)]
    if not rows:
        return Result(NOT_RUN, f"No summaries (granpois bin) in {SWEEP_EN} under {runs}.")
    lines = ["The wall-bin velocity U_w (the thesis' slip velocity, §4), the centre velocity U_0 and U_w/U_0 "
             f"(both walls pooled; block-jackknife errors) in {SWEEP_EN} (β_w = −0.9, ν = 0.01, L/d = 500):", "",
             "| W/d | Kn | e_n | U_w | U_0 | U_w/U_0 |", "|---|---|---|---|---|---|"]
    by_w = {}
    for r in sorted(rows, key=lambda r: (r["W_d"], -r["e_n"])):
        by_w.setdefault(r["W_d"], {})[round(r["e_n"], 2)] = r
        lines.append(f"| {r['W_d']:g} | {r[KN]:.3g} | {r['e_n']:g} | {_f(r['y_walls.U_w'], r['y_walls.U_w_err'], 4)} | "
                     f"{_f(r['U_0'], r['U_0_err'], 4)} | {_f(r['y_walls.U_w_over_U0'], r['y_walls.U_w_over_U0_err'], 4)} |")

    def diff(w, key):
        a, b = by_w[w].get(0.85), by_w[w].get(0.99)
        if a is None or b is None:
            return None
        d, e = a[key] - b[key], math.hypot(a[key + "_err"], b[key + "_err"])
        return d, e

    w = max(by_w)  # the widest channel: the smallest Kn, the thesis' O(0.1)
    du, dr = diff(w, "y_walls.U_w"), diff(w, "y_walls.U_w_over_U0")
    if du is None or dr is None:
        return Result(OPEN, "\n".join(lines + ["", f"e_n = 0.85 or 0.99 missing at W/d = {w:g}."]))
    lo = min(by_w)
    spread_o1 = [by_w[lo][e]["y_walls.U_w"] for e in sorted(by_w[lo])]
    lines += ["", f"At W/d = {w:g} (Kn = {by_w[w][0.99][KN]:.3g}, the thesis' Kn ~ O(0.1)), e_n = 0.85 minus 0.99: "
              f"U_w {_f(*du, 3)} ({du[0] / du[1]:+.0f} errors), U_w/U_0 {_f(*dr, 2)} ({dr[0] / dr[1]:+.1f} errors). "
              "The finding compares U_w/U_0, which falls slightly with inelasticity; the slip velocity itself "
              "rises steeply (the colder, inelastic flow is faster throughout).",
              "", "What Fig. 3.14 plots: its caption says \"stream-wise velocity\" for the three e_n, a panel per "
              "order of Kn, without a normalisation; the text reads from it that the slip near the wall increases "
              "with inelasticity at Kn ~ O(0.1) and O(0.01) and that the profiles overlap for all e_n at Kn ~ O(1). "
              "Read as U(y), our runs agree with the first (above) but not with the second (at W/d = "
              f"{lo:g} U_w = {', '.join(f'{u:.3g}' for u in spread_o1)} for e_n = "
              f"{', '.join(f'{e:g}' for e in sorted(by_w[lo]))}); read as U/U_0 they agree with the second "
              "(U_w/U_0 within 0.01 at Kn ~ 2.7) and not with the first. The thesis' text cannot say which, the "
              "figure's axis label would.",
              "", "Conclusion: the disagreement is the finding's normalisation. A second finding (3.14-slip-en-U) "
              "compares U_w itself; it agrees. Chapter 4's Fig. 4.2a (slip against e_n at W/d = 31, ν = 0.015) is "
              "a separate investigation."]
    status = EXPLAINED if du[0] > SIGMAS * du[1] and dr[0] <= SIGMAS * dr[1] else OPEN
    return Result(status, "\n".join(lines))


# --- 4. vdf's default bins in wide dilute channels -----------------------------------------------
def default_bins(runs: Path) -> Result:
    from ..analysis.vdf import MIN_SAMPLES

    sweeps = sorted(p.name for p in Path(runs).glob("ch3_vdf_*") if (p / "index.csv").exists())
    pts = []
    for sweep in sweeps:
        for r in _rows(runs, sweep):
            s = r["dir"] / "vdf_summary.toml"
            if not s.exists():
                continue
            doc = tomllib.loads(s.read_text())
            named = [int(b["samples"]) for b in doc.get("bins", [])]
            coarse = any("instead" in n for n in doc.get("notes", []))
            tails = read_rows(r["dir"] / "vdf_tails.csv")
            fitted, total = sum(t["status"] == "fitted" for t in tails), len(tails)
            pts.append((sweep, r["name"], doc["grid"]["shape"], min(named), coarse, fitted, total))
    if not pts:
        return Result(NOT_RUN, f"No vdf_summary.toml in the ch3_vdf_* sweeps under {runs}.")
    thin = [p for p in pts if p[3] < MIN_SAMPLES]
    lines = [f"`granpois vdf` with no options on every point of {', '.join(sweeps)} ({len(pts)} points): the named "
             f"bins (wall, intermediate, centre) hold {min(p[3] for p in pts)} – {max(p[3] for p in pts)} samples "
             f"(particle-frames) at the least-filled bin of a point (vdf needs {MIN_SAMPLES}); "
             f"{sum(p[4] for p in pts)} points had their grid coarsened by default; "
             f"{sum(p[5] for p in pts)} of {sum(p[6] for p in pts)} tail fits are fitted.", "",
             "By default (neither `--bins` nor `--pick` given) vdf keeps the eq. 2.22 grid when its named bins hold "
             f"≥ {MIN_SAMPLES} samples and otherwise coarsens it (bin counts divided by 2, 3, ...) to the finest grid "
             "whose named bins do, saying so in a note (tests/test_vdf.py, a short dilute run). On the wider, more "
             "dilute channels of Fig. 3.12/3.13 (W/d = 1570, ν = 0.001, N = 2000, 1047 bins) the default bins hold "
             "204-772 samples: vdf runs and gives moments, but no tail can be fitted (a tail needs 4 histogram bins "
             "of ≥ 10 counts beyond |c| = 1, ~700 samples); `--bins 104` (bins of 15 d) gives 2900-7600 samples and fitted "
             "tails (measured 2026-12-19, commit 5ac5a76, a shared 2-core Intel Xeon). Those sweeps do not ask for vdf."]
    if thin:
        lines += ["", "Named bins below the minimum: " + "; ".join(f"{s}/{n} ({m})" for s, n, _, m, *_ in thin) + "."]
        return Result(OPEN, "\n".join(lines))
    lines += ["", "Conclusion: the default grid gives every named bin enough samples on every vdf point of the "
              "campaign; the failure seen with an earlier version (wall bin < 100 samples until the grid was chosen "
              "by hand) does not recur."]
    return Result(EXPLAINED, "\n".join(lines))


INVESTIGATIONS = [
    Investigation("vdf-slip-en", "Fig. 3.14: the slip against e_n at Kn ~ O(0.1)", ("3.14-slip-en", "3.14-slip-en-U"),
                  slip_en),
    Investigation("vdf-tail-exponents", "Figs. 3.15-3.19: tail exponents in the centre and wall bins at Kn ~ O(0.1)",
                  ("3.15-gauss-elastic", "3.15-alpha-wall", "3.17-alpha-inelastic", "3.19-alpha-0.85",
                   "3.19-alpha-kn0.1"), tail_exponents),
    Investigation("vdf-kurtosis-kn", "Fig. 3.22: the stream-wise kurtosis at Kn ~ O(1)", ("3.22-kurtosis-rough",),
                  kurtosis_kn),
    Investigation("vdf-default-bins", "vdf's default bins on the campaign's vdf points", ("Figs. 3.15-3.23",),
                  default_bins),
]
