"""Investigations of the disagreements with the thesis that turn on length scales and normalisations
(mean free paths, lambda_0, the slip velocity's units).

Which mean free path the thesis' Table 3.1 Knudsen numbers use, which lambda_0 its y_max/lambda_0 of
Fig. 3.13 and Fig. 3.6 divide by, and which normalisation of the slip velocity gives its exponents of
Figs. 4.5-4.6.

Each `run(runs)` reads sweeps under `runs` (configs/thesis/<sweep>.toml, run by `make thesis`) through
`granpois.sweep.fit.point_rows` and returns a Result; a sweep that is missing or has no results gives
NOT_RUN (Table 3.1's analytic candidates need no runs). Units d = m = g = 1.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..analysis import kinetic, stats
from ..errors import RunDirError
from ..sweep.expand import read_sweep_dir
from ..sweep.fit import fit_rows, point_rows
from .findings import read_rows
from .investigations import EXPLAINED, NOT_RUN, OPEN, Investigation, Result

SIGMAS = 2.0  # a difference counts when it exceeds this many standard errors
TOL_KN = 0.05  # a mean free path "reproduces" a Table 3.1 Kn when within 5 % on every row
TOL_ALPHA = 0.02  # the thesis prints its exponents to two digits

# --- mean free paths a reader could use (d = 1, 2D unless named) ------------------------------------


def contact_value_2d(nu, rule: str):
    """g(d) of hard disks by `rule`: "henderson" (granpois' own,
    kinetic.contact_value), "verlet_levesque" (Henderson - nu^3 / (128 (1 - nu)^4), Verlet & Levesque
    1982), "carnahan_starling_3d" (the spheres' formula used for disks by mistake)."""
    nu = np.asarray(nu, dtype=np.float64)
    if rule == "henderson":
        return kinetic.contact_value(nu, 2)
    if rule == "verlet_levesque":
        return kinetic.contact_value(nu, 2) - nu**3 / (128.0 * (1.0 - nu) ** 4)
    if rule == "carnahan_starling_3d":
        return kinetic.contact_value(nu, 3)
    raise ValueError(f"contact value rule {rule!r}: allowed henderson, verlet_levesque, carnahan_starling_3d")


def lambda_formulas(nu) -> dict:
    """Every closed-form mean free path at area fraction nu a reader could take for the thesis' lambda,
    name -> lambda / d: the 2D Boltzmann 1/(2 sqrt2 n d), Enskog with three contact values, the 3D
    formula 1/(sqrt2 pi n d^2) on the 2D number density and on a 3D one n = 6 nu / pi, and 1/(2 n d)
    (2D without the sqrt2 of the relative speed: a particle among fixed scatterers)."""
    n = kinetic.number_density(nu, 2)
    boltz = kinetic.mean_free_path_dilute(nu, 2)
    return {
        "2D Boltzmann 1/(2√2 n d)": boltz,
        "2D Enskog, Henderson g(d) (ours)": boltz / contact_value_2d(nu, "henderson"),
        "2D Enskog, Verlet-Levesque g(d)": boltz / contact_value_2d(nu, "verlet_levesque"),
        "2D Enskog, Carnahan-Starling (3D) g(d)": boltz / contact_value_2d(nu, "carnahan_starling_3d"),
        "3D formula 1/(√2 π n d²), 2D n": 1.0 / (math.sqrt(2.0) * math.pi * n),
        "3D formula, 3D n = 6ν/π": kinetic.mean_free_path_dilute(nu, 3),
        "no √2: 1/(2 n d)": 1.0 / (2.0 * n),
    }


LENGTHS = {"W": lambda W: W, "W - d": lambda W: W - 1.0, "W/2": lambda W: W / 2.0}

# --- Table 3.1 ---------------------------------------------------------------------------------------
# the thesis' rows: N, the printed "L/W" (= W/L), Kn, number of bins (the first row prints none);
# nu = 0.01, L/d = 500, e_n = 0.99, beta_w = -0.5 (§3.2)
TABLE_3_1 = ({"N": 200, "W_over_L": 0.0608, "Kn": 1.204, "bins": None},
             {"N": 2500, "W_over_L": 0.782, "Kn": 0.101, "bins": 300},
             {"N": 10000, "W_over_L": 3.14, "Kn": 0.039, "bins": 1000})
TABLE_NU, TABLE_L = 0.01, 500.0
TABLE_SWEEP = "ch3_table_kn"
MEASURED = ("lambda_enskog_centre", "lambda_path", "lambda_path_with_walls", "lambda_peculiar")
CENTRE_FORMS = ("boltzmann_centre", "half_centre")  # closed forms at the measured centre-line density (LAMBDA0)


def table_width(N: int, nu: float = TABLE_NU, L: float = TABLE_L) -> float:
    """W/d of a 2D channel of N disks at area fraction nu and length L: N pi / (4 nu L)."""
    return N * math.pi / (4.0 * nu * L)


def kn_ratios(lambdas: list, widths: list, kn_thesis: list) -> dict:
    """Per length definition (LENGTHS): the ratios Kn_thesis / (lambda / length) row by row."""
    return {name: [k / (lam / f(W)) for lam, W, k in zip(lambdas, widths, kn_thesis)]
            for name, f in LENGTHS.items()}


def reproduces(ratios: list, tol: float = TOL_KN) -> bool:
    """Every ratio within tol of 1 (and all finite)."""
    return all(math.isfinite(r) and abs(r - 1.0) <= tol for r in ratios)


def common_factor(ratios: list) -> tuple[float, float]:
    """The mean of ratios and the largest relative deviation from it: how well one constant factor maps
    a lambda onto all rows (nan when a ratio is not finite)."""
    if not ratios or not all(math.isfinite(r) for r in ratios):
        return math.nan, math.nan
    c = float(np.mean(ratios))
    return c, max(abs(r / c - 1.0) for r in ratios)


def bin_mean_lambda(fields_csv: Path) -> float:
    """The channel average (equal-width bins) of the local Enskog mean free path lambda_E(nu(y)) of a
    fields.csv (granpois bin); nan for an unreadable file or no bins with nu > 0."""
    try:
        nus = [float(r["nu"]) for r in read_rows(fields_csv)]
    except (OSError, KeyError, ValueError):
        return math.nan
    nus = np.array([v for v in nus if math.isfinite(v) and v > 0])
    return float(np.mean(kinetic.mean_free_path_enskog(nus, 2))) if len(nus) else math.nan


def diffusion_collisions(W, lam) -> float:
    """Collisions per disk for heat to diffuse across a channel of width W with mean free path lam: a
    random walk of steps lam crosses W in ~ (W / lam)^2 steps (an order of magnitude, no prefactor)."""
    return (W / lam) ** 2


def _rows(sweep_dir: Path) -> list[dict]:
    """point_rows of a sweep with results, [] when it is missing or has none."""
    if not (sweep_dir / "index.csv").exists():
        return []
    return [r for r in point_rows(sweep_dir) if r["has_summary"]]


def _num(r: dict, key: str) -> float:
    v = r.get(key)
    return float(v) if isinstance(v, (int, float)) else math.nan


def _pm(v, e=None, digits: int = 3) -> str:
    if not math.isfinite(v):
        return "—"
    return f"{v:.{digits}g} ± {e:.2g}" if e is not None and math.isfinite(e) else f"{v:.{digits}g}"


def _table_measured(runs: Path, widths: list) -> dict:
    """name -> per-row (lambda, err) measured at Table 3.1's points (sweep ch3_table_kn, matched by
    W_d within 1 %), the closed forms at the measured centre-line density, the bin-averaged local Enskog
    lambda, and each point's run length and bin warnings; {} when the sweep has no results."""
    sweep = runs / TABLE_SWEEP
    rows = _rows(sweep)
    if not rows:
        return {}
    out = {k: [] for k in (*MEASURED, *(LAMBDA0[c] for c in CENTRE_FORMS), "bin-averaged local λ_E",
                           "collisions per disk", "bin warnings")}
    for W in widths:
        match = [r for r in rows if math.isclose(_num(r, "W_d"), W, rel_tol=0.01)]
        r = match[0] if match else {}
        out["collisions per disk"].append(_num(r, "collisions_per_particle"))
        out["bin warnings"].append(_num(r, "bin_warnings"))
        for k in MEASURED:
            out[k].append((_num(r, k), _num(r, k + "_err")))
        for k in CENTRE_FORMS:
            out[LAMBDA0[k]].append(lambda0(r, k) if r else (math.nan, math.nan))
        out["bin-averaged local λ_E"].append(
            (bin_mean_lambda(sweep / r["name"] / "fields.csv") if r else math.nan, math.nan))
    return out


def _closed_form_lines(widths: list, kn_t: list) -> tuple[list, list]:
    """Table lines of Kn_thesis / (lambda / length) for every closed form and length, and those that reproduce."""
    lines = ["Ratios Kn_thesis / (λ / length) for every closed-form λ at ν = 0.01 (1 = reproduced; within "
             f"{TOL_KN:.0%} on all rows counts):", "",
             "| λ | λ/d | length | row N = 200 | N = 2500 | N = 10000 |", "|---|---|---|---|---|---|"]
    found = []
    for name, lam in lambda_formulas(TABLE_NU).items():
        lam = float(lam)
        for length, ratios in kn_ratios([lam] * 3, widths, kn_t).items():
            lines.append(f"| {name} | {lam:.2f} | {length} | " + " | ".join(f"{x:.3f}" for x in ratios) + " |")
            if reproduces(ratios):
                found.append(f"{name} over {length}")
    return lines + [""], found


def _measured_lines(measured: dict, widths: list, kn_t: list) -> tuple[list, list, str]:
    """Table lines of the measured lambdas (_table_measured) and their ratios, those that reproduce, and a
    sentence on the one closest to the table's W-dependence up to a constant factor ("" without runs)."""
    if not measured:
        return [f"The measured mean free paths need the sweep {TABLE_SWEEP} (not yet run here).", ""], [], ""
    coll, warn = measured.pop("collisions per disk"), measured.pop("bin warnings")
    lines = ["Measured at Table 3.1's three points (sweep ch3_table_kn: " + ", ".join(_pm(c, digits=4) for c in coll)
             + " pair collisions per disk against the thesis' ≥ 5000; bin warnings per point: "
             + ", ".join(_pm(w) for w in warn) + "), λ and the same ratio over W:", "",
             "| λ | row N = 200 | N = 2500 | N = 10000 |", "|---|---|---|---|"]
    found, shapes = [], {}
    for name, vals in measured.items():
        lines.append(f"| {name} | " + " | ".join(
            f"{_pm(v, e)} d → {k / (v / W):.3f}" if math.isfinite(v) else "—"
            for (v, e), W, k in zip(vals, widths, kn_t)) + " |")
        for length, ratios in kn_ratios([v for v, _ in vals], widths, kn_t).items():
            if reproduces(ratios):
                found.append(f"measured {name} over {length}")
        shapes[name] = common_factor(kn_ratios([v for v, _ in vals], widths, kn_t)["W"])
    best = min((k for k in shapes if math.isfinite(shapes[k][1])), key=lambda k: shapes[k][1], default=None)
    closest = ""
    if best:
        c, dev = shapes[best]
        closest = f"{c:.3f} × our measured {best}/W fits all three rows to ±{dev:.1%}"
        lines += ["", f"Closest in its dependence on W: {best}, whose ratios are one factor {c:.3f} to ±{dev:.1%} on "
                  "all three rows (the table's Kn would be that factor × our " + best + "/W); the others spread by "
                  + ", ".join(f"±{shapes[k][1]:.0%}" for k in shapes if k != best) + "."]
    return lines + [""], found, closest


def table_3_1(runs: Path) -> Result:
    """Which mean free path and which length reproduce Table 3.1's Kn = lambda / W."""
    widths = [table_width(r["N"]) for r in TABLE_3_1]
    kn_t = [r["Kn"] for r in TABLE_3_1]
    n = float(kinetic.number_density(TABLE_NU, 2))
    implied = [k * W for k, W in zip(kn_t, widths)]
    printed = ", ".join(f"{r['W_over_L']:g}" for r in TABLE_3_1)
    bins = [(W / r["bins"], r["bins"]) for r, W in zip(TABLE_3_1, widths) if r["bins"]]
    lines = [
        "Table 3.1 lists, for ν = 0.01, L/d = 500 (e_n = 0.99, β_w = -0.5), N = "
        + ", ".join(str(r["N"]) for r in TABLE_3_1) + f" disks, a column printed \"L/W\" = {printed} and Kn = "
        + ", ".join(f"{k:g}" for k in kn_t) + ". N π/(4 ν L) gives W/d = "
        + ", ".join(f"{W:.1f}" for W in widths) + " (W/L = " + ", ".join(f"{W / TABLE_L:.4f}" for W in widths)
        + f"), so the column is W/L ((W - d)/L = {(widths[0] - 1) / TABLE_L:.4f} for the first row; the others "
        f"match W/L to {max(abs(r['W_over_L'] / (W / TABLE_L) - 1) for r, W in zip(TABLE_3_1[1:], widths[1:])):.1%}); "
        "its bins (" + ", ".join(f"{b} bins of {w:.2f} d" for w, b in bins) + ") keep the thesis' rule d < w < 2d "
        "at these widths. The table's Kn × W implies λ = " + ", ".join(f"{v:.1f}" for v in implied) + " d, i.e. "
        "λ n = " + ", ".join(f"{v * n:.3f}" for v in implied) + ": not one function of the mean density, which all "
        "three rows share.", ""]
    more, found = _closed_form_lines(widths, kn_t)
    lines += more
    more, found_m, closest = _measured_lines(_table_measured(runs, widths), widths, kn_t)
    lines += more
    found += found_m
    vals = lambda_formulas(TABLE_NU)
    enskog, half = float(vals["2D Enskog, Henderson g(d) (ours)"]), float(vals["no √2: 1/(2 n d)"])
    r_e = [k / (enskog / W) for k, W in zip(kn_t, widths)]
    r_h = [k / (half / W) for k, W in zip(kn_t, widths)]
    g_spread = max(float(contact_value_2d(TABLE_NU, r)) for r in ("henderson", "verlet_levesque",
                                                                 "carnahan_starling_3d")) - 1.0
    off = max(abs(x / math.sqrt(2.0) - 1.0) for x in r_e[:2])
    lines.append(
        f"The contact value cannot matter at ν = 0.01: every g(d) above is within {g_spread:.1%} of 1. Against our "
        "Enskog λ/W the table's Kn is " + ", ".join(f"{x:.2f}" for x in r_e) + " times larger; the first two "
        f"rows are √2 = {math.sqrt(2):.3f} times ours to {off:.1%}, i.e. they match 1/(2 n d) over W (ratios "
        + ", ".join(f"{x:.3f}" for x in r_h) + "), the mean free path that leaves out the √2 of the relative "
        f"speed. The third row is then still {r_h[2]:.2f} times too large: λ = {implied[2]:.1f} d = "
        f"{implied[2] / half:.2f} × 1/(2 n d). 1/(2 n d) over a length of 1000 d would give {half / 1000:.4f} "
        "(1000 d is neither this channel's W nor its L; it is the L/d of Fig. 3.13's channels). Heat needs ~ (W/λ)² = "
        + ", ".join(f"{diffusion_collisions(W, enskog):.0f}" for W in widths) + " collisions per disk to diffuse "
        "across the three channels, so a measured λ of the widest depends on how long it ran.")
    if found:
        return Result(EXPLAINED, "\n".join(lines) + "\n\nReproduced on all three rows by: " + "; ".join(found) + ".")
    return Result(OPEN, "\n".join(lines) + (
        f"\n\nNo λ (closed form at the mean density, or measured) with W, W - d or W/2 reproduces all three rows "
        f"within {TOL_KN:.0%}. Open: the N = 10000 row's Kn = 0.039 is {r_h[2]:.2f} × (1/(2 n d))/W and "
        f"{r_e[2]:.2f} × our Enskog Kn, while the other two rows are √2 × ours; is the thesis' third row computed "
        "with another width (1000 d?) or another λ?" + (f" Of the measured paths, {closest}, but no definition we "
        "know carries that factor, and the widest channel's path length depends on how steady it is (above)."
        if closest else "")))


# --- y_max / lambda_0 (Figs. 3.13, 3.6) -------------------------------------------------------------
LAMBDA0 = {  # name -> (how it is got from a point row: key or callable, label)
    "lambda_enskog_centre": "Enskog at the centre-line ν_0 (ours)",
    "lambda_enskog_mean": "Enskog at the mean ν",
    "boltzmann_centre": "Boltzmann 1/(2√2 n_0 d) at ν_0",
    "half_centre": "1/(2 n_0 d) at ν_0 (no √2)",
    "lambda_path": "measured path length (lab frame)",
    "lambda_path_with_walls": "measured path length, wall collisions counted",
    "lambda_peculiar": "measured, peculiar speed × free time",
}


def lambda0(r: dict, name: str) -> tuple[float, float]:
    """(lambda_0, error) of a point row by the definition `name` (LAMBDA0); the centre-line closed forms
    carry the error of nu_0 (lambda ∝ 1/nu_0 at these densities)."""
    if name in ("boltzmann_centre", "half_centre"):
        nu0, e = _num(r, "nu_0"), _num(r, "nu_0_err")
        lam = float(kinetic.mean_free_path_dilute(nu0, 2)) * (math.sqrt(2.0) if name == "half_centre" else 1.0)
        return lam, lam * e / nu0 if math.isfinite(e) else math.nan
    return _num(r, name), _num(r, name + "_err")


def y_max(r: dict) -> tuple[float, float]:
    """The peak's distance from the centre line: mean of the two walls' y_max where both peaks are
    interior (the one interior side otherwise), with its standard error (sides taken as independent)."""
    sides = [s for s in ("y_low", "y_high") if r.get(f"{s}.peak") == "interior" and math.isfinite(_num(r, f"{s}.y_max"))]
    if not sides:
        return math.nan, math.nan
    v = [_num(r, f"{s}.y_max") for s in sides]
    e = [_num(r, f"{s}.y_max_err") for s in sides]
    return float(np.mean(v)), math.sqrt(sum(x * x for x in e)) / len(e)


def ratio(a, ea, b, eb) -> tuple[float, float]:
    """a / b with its first-order error (a, b independent)."""
    q = a / b
    return q, abs(q) * math.sqrt((ea / a) ** 2 + (eb / b) ** 2) if a and b else math.nan


def scale_fit(ours: list, errs: list, thesis: list) -> dict:
    """How far ours (with errs) is from thesis: chi2 of ours = thesis (chi2_1, dof = n), the best common
    factor c with ours * c = thesis (weighted) and its chi2 per dof (n - 1)."""
    o, e, t = (np.asarray(x, dtype=np.float64) for x in (ours, errs, thesis))
    chi2_1 = float(np.sum(((o - t) / e) ** 2))
    c_i = t / o  # sigma(c_i) = c_i e_i / o_i
    wi = 1.0 / (c_i * e / o) ** 2
    c = float(np.sum(wi * c_i) / np.sum(wi))
    chi2_c = float(np.sum(((o * c - t) / (e * c)) ** 2)) / max(len(o) - 1, 1)
    return {"chi2_1": chi2_1, "dof_1": len(o), "c": c, "c_err": float(1.0 / math.sqrt(np.sum(wi))), "chi2_c": chi2_c}


FIG_3_13 = {0.001: 2.4, 0.002: 3.3, 0.005: 4.8}


def _lambda0_table(rows: list[dict], ys: list, t: list) -> tuple[list, list, dict]:
    """Per lambda_0 definition (LAMBDA0): our y_max/lambda_0 against the thesis' ratios t, as table lines;
    the definitions within SIGMAS of all three, and each one's scale_fit."""
    nus = [_num(r, "nu") for r in rows]
    lines = ["| λ_0 | λ_0/d at ν = " + ", ".join(f"{v:g}" for v in nus) + " | y_max/λ_0 (thesis "
             + ", ".join(f"{k:g}" for k in t) + ") | χ² of ours = thesis (dof) | best factor c (ours × c = thesis) "
             "| χ²/dof with c |", "|---|---|---|---|---|---|"]
    agree, fits = [], {}
    for name, label in LAMBDA0.items():
        lams = [lambda0(r, name) for r in rows]
        if not all(math.isfinite(v) for v, _ in lams):
            continue
        q = [ratio(y, ey, lam, el if math.isfinite(el) else 0.0) for (y, ey), (lam, el) in zip(ys, lams)]
        s = fits[label] = scale_fit([v for v, _ in q], [e for _, e in q], t)
        lines.append(f"| {label} | " + ", ".join(f"{v:.0f}" for v, _ in lams) + " | "
                     + ", ".join(_pm(v, e, 2) for v, e in q) + f" | {s['chi2_1']:.1f} ({s['dof_1']}) | "
                     f"{_pm(s['c'], s['c_err'])} | {s['chi2_c']:.2f} |")
        if all(abs(v - k) <= SIGMAS * e for (v, e), k in zip(q, t)):
            agree.append(label)
    return lines, agree, fits


def fig_3_13(runs: Path) -> Result:
    """Which lambda_0 makes our y_max / lambda_0 of Fig. 3.13 (ch3_bimodality_nu) the thesis' 2.4, 3.3, 4.8."""
    rows = sorted((r for r in _rows(runs / "ch3_bimodality_nu") if _num(r, "nu") in FIG_3_13),
                  key=lambda r: _num(r, "nu"))
    rows = [r for r in rows if math.isfinite(y_max(r)[0])]
    if len(rows) < 2:
        return Result(NOT_RUN, "Needs the sweep ch3_bimodality_nu (ν = 0.001, 0.002, 0.005) with interior peaks.")
    nus = [_num(r, "nu") for r in rows]
    t = [FIG_3_13[v] for v in nus]
    ys = [y_max(r) for r in rows]
    base = _base(runs / "ch3_bimodality_nu")
    lines = [f"Sweep ch3_bimodality_nu: e_n = {base.get('e_n')}, β_w = {base.get('beta_w')}, W/d = {base.get('W_d')}, "
             f"L/d = {base.get('W_d', math.nan) * base.get('L_W', math.nan):.0f}, ν = "
             + ", ".join(f"{v:g}" for v in nus) + f" ({_coll(runs / 'ch3_bimodality_nu')}). The peak's distance "
             "from the centre line (mean of both walls) is y_max = " + ", ".join(f"{_pm(v, e)}" for v, e in ys)
             + " d; the thesis' ratios imply λ_0 = y_max/ratio = " + ", ".join(f"{v / k:.0f}" for (v, _), k in zip(ys, t))
             + " d. Its text says y_max grows with ν.", ""]
    more, agree, fits = _lambda0_table(rows, ys, t)
    lines += more
    lines += ["", "χ² counts each point's y_max error (block jackknife) and λ_0's; a definition makes all three "
              f"agree when every ratio is within {SIGMAS:g} standard errors of the thesis'."]
    nu0 = [_num(r, "nu_0") / _num(r, "nu") for r in rows]
    width = _base(runs / "ch3_bimodality_nu").get("W_d", math.nan)
    steps = [diffusion_collisions(width, _num(r, "lambda_enskog_mean")) for r in rows]
    short = _base(runs / "ch3_bimodality_nu").get("collisions_per_particle", 0.0) < steps[-1]
    lines += ["", "Our centre-line density is " + ", ".join(f"{v:.2f}" for v in nu0) + " × the mean: at ν = "
              f"{nus[-1]:g} the denser centre (ν_0 = {_num(rows[-1], 'nu_0'):.4f}) shrinks the centre-line λ_0 and so "
              "raises our ratio against the mean-density one. Heat needs ~ (W/λ)² = "
              + ", ".join(f"{v:.0f}" for v in steps) + " collisions per disk to diffuse across these channels "
              f"(ours ran {_coll(runs / 'ch3_bimodality_nu')})"
              + (", so the densest of our points may not be steady." if short else ".")]
    if agree:
        return Result(EXPLAINED, "\n".join(lines) + "\n\nAll three agree with: " + "; ".join(agree) + ".")
    grow = (ys[-1][0] / t[-1] * nus[-1]) / (ys[0][0] / t[0] * nus[0])
    best = min(fits, key=lambda k: fits[k]["chi2_c"])
    b = fits[best]
    y_shape = shape([v for v, _ in ys], [e for _, e in ys])
    return Result(OPEN, "\n".join(lines) + "\n\nNo single λ_0 (closed form at the centre or the mean density, or "
                  "measured) gives all three of the thesis' ratios within the errors. Open: at our y_max the thesis' "
                  f"ratios need a λ_0 whose product with ν grows {grow:.1f}-fold from ν = {nus[0]:g} to {nus[-1]:g}, "
                  f"while the thesis says y_max itself grows with ν (ours: {y_shape}, at {SIGMAS:g} standard errors). "
                  f"Closest in its ν-dependence: {best} (χ²/dof = {b['chi2_c']:.2f} with a common factor), but the "
                  f"thesis' ratios need it divided by c = {_pm(b['c'], b['c_err'])}. Which λ_0 and which y_max did the "
                  "thesis use" + (f", and is our ν = {nus[-1]:g} plug a transient of runs shorter than its heat-diffusion "
                                  "time?" if short else "?"))


def _base(sweep_dir: Path) -> dict:
    """The base point of an expanded sweep (sweep.toml's [base]); {} when unreadable."""
    try:
        return read_sweep_dir(sweep_dir)[0].get("base", {})
    except RunDirError:
        return {}


def _coll(sweep_dir: Path) -> str:
    """How long the sweep's points ran, from its sweep.toml (collisions per disk or t_end)."""
    base = _base(sweep_dir)
    if base.get("collisions_per_particle"):
        return f"{base['collisions_per_particle']:g} pair collisions per disk"
    return f"t_end = {base['t_end']:g}" if "t_end" in base else "run length unknown"


def shape(values: list, errs: list, sigmas: float = SIGMAS) -> str:
    """The shape of a sequence (in the order given) from its significant steps (|step| > sigmas x the
    error of the step): "rising", "falling", "flat", "minimum at i", "maximum at i" (the index of the
    turning point when the significant steps change sign once) or "non-monotonic" (more turns)."""
    steps = []
    for i in range(1, len(values)):
        d = values[i] - values[i - 1]
        e = math.hypot(errs[i], errs[i - 1])
        if abs(d) > sigmas * e:
            steps.append((i, 1 if d > 0 else -1))
    if not steps:
        return "flat"
    turns = [(i, s) for (i, s), (_, p) in zip(steps[1:], steps[:-1]) if s != p]
    if not turns:
        return "rising" if steps[0][1] > 0 else "falling"
    if len(turns) == 1:
        # the extreme lies between the last step of the first sign and the first of the other
        i = turns[0][0] - 1
        return ("minimum at " if turns[0][1] > 0 else "maximum at ") + str(i)
    return "non-monotonic"


def _shape_table(rows: list[dict], ys: list, ens: list) -> tuple[list, dict]:
    """Per lambda_0 definition: lambda_0 and y_max/lambda_0 against e_n with their shapes, as table lines,
    and label -> (shape of lambda_0, shape of y_max/lambda_0)."""
    lines = ["| λ_0 | λ_0/d | shape of λ_0 | y_max/λ_0 | shape of y_max/λ_0 |", "|---|---|---|---|---|"]
    shapes = {}
    for name, label in LAMBDA0.items():
        lams = [lambda0(r, name) for r in rows]
        if not all(math.isfinite(v) for v, _ in lams):
            continue
        le = [e if math.isfinite(e) else 0.0 for _, e in lams]
        q = [ratio(y, ey, lam, e) for (y, ey), (lam, _), e in zip(ys, lams, le)]
        sl = shape([v for v, _ in lams], le)
        sq = shape([v for v, _ in q], [e for _, e in q])
        shapes[label] = (sl, sq)
        lines.append(f"| {label} | " + ", ".join(_pm(v, e) for (v, _), e in zip(lams, le)) + f" | {_named(sl, ens)} | "
                     + ", ".join(_pm(v, e, 2) for v, e in q) + f" | {_named(sq, ens)} |")
    return lines, shapes


def fig_3_6(runs: Path) -> Result:
    """Our y_max / lambda_0 and lambda_0 against e_n (ch3_bimodality_nu0.01) and their shapes, with errors."""
    rows = sorted(_rows(runs / "ch3_bimodality_nu0.01"), key=lambda r: -_num(r, "e_n"))
    rows = [r for r in rows if math.isfinite(y_max(r)[0])]
    if len(rows) < 3:
        return Result(NOT_RUN, "Needs the sweep ch3_bimodality_nu0.01 (ν = 0.01, W/d = 200, β_w = 0, e_n varied).")
    ens = [_num(r, "e_n") for r in rows]
    ys = [y_max(r) for r in rows]
    lines = ["The thesis' Fig. 3.6a top right inset plots the place of the temperature peak, (y/λ_0)_Tmax, "
             "against e_n, and Fig. 3.6b the centre-line mean free path λ_0 and T_0 (caption: β_w = 0, ν = 0.01, "
             "W/d = 200, N = 1500). Its text: the place \"initially decreases slightly, reaches a minima and "
             "increases further on\", fast below e_n ≈ 0.3 for ν = 0.01; λ_0 \"increases initially as e_n is "
             "decreased, reaches a maxima and decreases\" (plug, then slug flow). The thesis does not define λ_0 "
             "beyond \"centre-line mean free path\".", "",
             f"Ours (sweep ch3_bimodality_nu0.01, {_coll(runs / 'ch3_bimodality_nu0.01')}), e_n = "
             + ", ".join(f"{v:g}" for v in ens)
             + "; y_max = " + ", ".join(_pm(v, e) for v, e in ys) + " d (mean of both walls).", ""]
    more, shapes = _shape_table(rows, ys, ens)
    lines += more
    sy = shape([v for v, _ in ys], [e for _, e in ys])
    steps = [(ys[i][0] - ys[i - 1][0]) / math.hypot(ys[i][1], ys[i - 1][1]) for i in range(1, len(ys))]
    q0 = [ratio(y, ey, *lambda0(r, "lambda_enskog_centre")) for (y, ey), r in zip(ys, rows)]
    dips = [(q0[i - 1][0] - q0[i][0]) for i in range(1, len(q0))]
    resolved = [SIGMAS * math.hypot(q0[i][1], q0[i - 1][1]) for i in range(1, len(q0))]
    hidden = min(resolved)
    lines += ["", f"Shapes from the steps that exceed {SIGMAS:g} standard errors, in the order e_n falls. y_max itself: "
              f"{_named(sy, ens)} (steps of " + ", ".join(f"{s:+.1f}" for s in steps) + " standard errors). With our "
              "λ_0 (Enskog at ν_0) the steps of y_max/λ_0 are " + ", ".join(f"{-d:+.2f}" for d in dips) + "."]
    thesis_like = [k for k, (sl, sq) in shapes.items() if sq.startswith("minimum") and sl.startswith("maximum")]
    falling = [f"{k} (y_max/λ_0 {_named(sq, ens)}, λ_0 {_named(sl, ens)})" for k, (sl, sq) in shapes.items()
               if sq.startswith(("maximum", "falling"))]
    partly = [k for k, (sl, _) in shapes.items() if sl.startswith("maximum")]
    warned = sum(1 for r in rows if _num(r, "bin_warnings") > 0)
    coarse = [f"{a:g} to {b:g}" for a, b in zip(ens, ens[1:]) if a - b > 0.05 + 1e-9]
    tail = (f"Our e_n stops at {ens[-1]:g}" + (": the thesis' fast rise below e_n ≈ 0.3 is outside it" if ens[-1] > 0.3
                                               else "") + ". "
            + (f"Our steps of e_n ({', '.join(coarse)}) are coarser than the thesis' 0.05, so a minimum within them is "
               "not excluded. " if coarse else "")
            + f"{warned} of our {len(rows)} points' bin warns that its errors may be underestimates.")
    if thesis_like:
        return Result(EXPLAINED, "\n".join(lines) + "\n\nThe thesis' shapes (a minimum of the place, a maximum of "
                      "λ_0) follow with λ_0 = " + "; ".join(thesis_like) + ". " + tail)
    return Result(OPEN, "\n".join(lines) + "\n\n" + (
        ("A maximum of λ_0, as the thesis has, appears only with: " + "; ".join(partly) + ", and no definition "
         "gives a minimum of y_max/λ_0. ") if partly else "No definition gives the thesis' maximum of λ_0 or "
        "minimum of y_max/λ_0. ") + ("A falling place, the thesis' \"initially decreases\", appears only with "
        + "; ".join(falling) + ": its minimum would lie below our smallest e_n. " if falling else "")
        + f"One run's errors on our y_max/λ_0 are {min(e for _, e in q0):.2g}-{max(e for _, e in q0):.2g}: a dip "
        f"between neighbouring e_n larger than {hidden:.2g}-{max(resolved):.2g} would show at {SIGMAS:g} standard "
        f"errors; our data show {sum(d > r for d, r in zip(dips, resolved))}. Unless the thesis' \"slight\" decrease "
        "is smaller than that (its figure shows no error bars), it is more than a single run's scatter at our run "
        "lengths; whether it is at the thesis' cannot be told from its text. "
        + tail)


def _named(s: str, ens: list) -> str:
    """A shape with the turning point's index replaced by its e_n."""
    if s.startswith(("minimum at ", "maximum at ")):
        head, i = s.rsplit(" ", 1)
        return f"{head} e_n = {ens[int(i)]:g}"
    return s


# --- Figs. 4.5-4.6: U_w ~ Kn^alpha --------------------------------------------------------------------
FIG_4_5 = {0.99: 0.87, 0.95: 0.83, 0.9: 0.73}
KN_RANGE = (0.01, 0.32)
KN_EXTRAPOLATE = (1e-3, 10.0)  # an extrapolated Kn outside this is reported as not reached
KN_KEYS = ("Kn_enskog_mean", "Kn_enskog_centre", "Kn_path", "Kn_path_with_walls", "Kn_peculiar")


def _quotient(r: dict, a: str, b: str, power: float = 1.0) -> tuple[float, float]:
    """r[a] / r[b]**power with its first-order error (a, b independent)."""
    va, ea, vb, eb = _num(r, a), _num(r, a + "_err"), _num(r, b), _num(r, b + "_err")
    q = va / vb**power
    return q, abs(q) * math.hypot(ea / va, power * eb / vb) if math.isfinite(ea) and math.isfinite(eb) else math.nan


NORMALISATIONS = {  # label -> function of a point row giving (value, error)
    "U_w (units √(g d))": lambda r: (_num(r, "y_walls.U_w"), _num(r, "y_walls.U_w_err")),
    "U_w/U_0": lambda r: (_num(r, "y_walls.U_w_over_U0"), _num(r, "y_walls.U_w_over_U0_err")),
    "U_w/√T_w": lambda r: _quotient(r, "y_walls.U_w", "y_walls.T_w", 0.5),
    "U_w/√T_0": lambda r: _quotient(r, "y_walls.U_w", "T_0", 0.5),
    "U_w/√(g W)": lambda r: (_num(r, "y_walls.U_w") / math.sqrt(_num(r, "W_d")),
                             _num(r, "y_walls.U_w_err") / math.sqrt(_num(r, "W_d"))),
}
GRADIENTS = {
    "dU/dn at the wall (units √(g/d))": lambda r: (_num(r, "y_walls.dUx_dn"), _num(r, "y_walls.dUx_dn_err")),
    "d(U/U_0)/dn": lambda r: (_num(r, "y_walls.dUx_dn_over_U0"), _num(r, "y_walls.dUx_dn_over_U0_err")),
    "W d(U/U_0)/dn": lambda r: (_num(r, "y_walls.dUx_dn_over_U0") * _num(r, "W_d"),
                                _num(r, "y_walls.dUx_dn_over_U0_err") * _num(r, "W_d")),
}


def normalised_rows(rows: list[dict], norms: dict) -> list[dict]:
    """Copies of point rows with each normalisation's value under its label (and label_err)."""
    out = []
    for r in rows:
        r = dict(r)
        for label, f in norms.items():
            r[label], r[label + "_err"] = f(r)
        out.append(r)
    return out


def exponents(rows: list[dict], y: str, x: str, x_range=KN_RANGE, by: str = "e_n") -> dict:
    """granpois fit's estimator (fit_rows) of y = A x^alpha per value of `by` within x_range:
    by value -> the fit result (alpha, alpha_err, chi2_dof, n)."""
    return {res[by]: res for res in fit_rows(rows, y, x, (by,), x_range)}


def local_slopes(rows: list[dict], y: str, x: str, window: int = 3) -> list[tuple]:
    """(geometric-mean x, alpha, alpha_err) of power laws over each run of `window` consecutive points
    (sorted by x) with y, x > 0."""
    pts = sorted((r for r in rows if _num(r, x) > 0 and _num(r, y) > 0), key=lambda r: _num(r, x))
    out = []
    for i in range(len(pts) - window + 1):
        sub = pts[i:i + window]
        errs = [_num(r, y + "_err") for r in sub]
        fit = stats.power_law([_num(r, x) for r in sub], [_num(r, y) for r in sub],
                              errs if all(math.isfinite(e) and e > 0 for e in errs) else None)
        out.append((math.exp(np.mean([math.log(_num(r, x)) for r in sub])), fit.alpha, fit.alpha_err))
    return out


def kn_for_slope(rows: list[dict], y: str, x: str, target: float) -> float:
    """The x at which the local slope of a quadratic in log-log (log y = a + b log x + c log^2 x, weighted
    by y's errors) equals target; nan when the curvature is nil or that x lies outside KN_EXTRAPOLATE."""
    pts = [r for r in rows if _num(r, x) > 0 and _num(r, y) > 0]
    if len(pts) < 4:
        return math.nan
    lx = np.log([_num(r, x) for r in pts])
    ly = np.log([_num(r, y) for r in pts])
    s = np.array([_num(r, y + "_err") / _num(r, y) for r in pts])
    s = s if np.all(np.isfinite(s) & (s > 0)) else np.ones_like(ly)
    c, b, _ = stats.polyfit(lx, ly, 2, sigma=s)
    if c == 0:
        return math.nan
    log_k = (target - b) / (2.0 * c)
    ok = math.log(KN_EXTRAPOLATE[0]) <= log_k <= math.log(KN_EXTRAPOLATE[1])
    return float(math.exp(log_k)) if ok else math.nan


def _exponent_lines(rows: list[dict], ens: list) -> tuple[list, list]:
    """The table of alpha per normalisation and Kn definition (with the distance from the thesis' alpha),
    a sentence on the closest, and the combinations that give all three of the thesis' exponents."""
    lines = ["| U_w normalised as | Kn | " + " | ".join(f"α (e_n = {e:g}; thesis {FIG_4_5[e]:g})" for e in ens)
             + " | largest distance (σ) |", "|---|---|" + "---|" * len(ens) + "---|"]
    matches, worst_of = [], {}
    for label in NORMALISATIONS:
        for x in KN_KEYS:
            fits = exponents(rows, label, x)
            cells, dist = [], []
            for e in ens:
                f = fits.get(e)
                if not f or not math.isfinite(f["alpha"]):
                    cells.append("—")
                    continue
                cells.append(f"{_pm(f['alpha'], f['alpha_err'])} (χ²/dof {f['chi2_dof']:.2g}, {f['n']} pts)")
                dist.append(max(abs(f["alpha"] - FIG_4_5[e]) - TOL_ALPHA, 0.0) / f["alpha_err"])
            worst = max(dist) if dist else math.nan
            worst_of[(label, x)] = (worst, [fits[e]["alpha"] for e in ens if e in fits])
            lines.append(f"| {label} | {x} | " + " | ".join(cells) + f" | {worst:.1f} |")
            if dist and len(dist) == len(ens) and worst <= SIGMAS:
                matches.append(f"{label} against {x}")
    raw = [a for a in worst_of.get(("U_w (units √(g d))", "Kn_enskog_mean"), (0, []))[1] if math.isfinite(a)]
    best = min((k for k in worst_of if math.isfinite(worst_of[k][0])), key=lambda k: worst_of[k][0], default=None)
    lines += ["", f"(Distance: |α - α_thesis| less {TOL_ALPHA:g} for the printed digits, in standard errors; worst of "
              "the e_n.)" + (" Raw U_w falls as Kn grows (α < 0): at fixed ν a wider channel flows faster, so a U_w "
                             "that grows with Kn, as the thesis', is a normalised one." if raw and max(raw) < 0 else "")
              + (f" Closest: {best[0]} against {best[1]}, α = " + ", ".join(f"{a:.2f}" for a in worst_of[best][1])
                 + " for e_n = " + ", ".join(f"{e:g}" for e in ens) + f" ({worst_of[best][0]:.1f} σ off at worst)."
                 if best else "")]
    return lines, matches


def _local_lines(rows: list[dict], ens: list) -> tuple[list, list]:
    """The table of local exponents over neighbouring widths and the Kn where the slope would be the
    thesis' alpha, for raw U_w and U_w/U_0; and those Kn."""
    lines = ["Local exponents over three neighbouring widths (Kn_enskog_mean at their geometric mean), and the Kn "
             "where a quadratic in log-log reaches the thesis' slope:", "",
             "| U_w normalised as | e_n | local α at Kn | Kn where the slope is the thesis' α |", "|---|---|---|---|"]
    need = []
    for label in ("U_w (units √(g d))", "U_w/U_0"):
        for e in ens:
            sub = [r for r in rows if _num(r, "e_n") == e]
            loc = local_slopes(sub, label, "Kn_enskog_mean")
            k = kn_for_slope(sub, label, "Kn_enskog_mean", FIG_4_5[e])
            reach = f"{k:.3g}" if math.isfinite(k) else "not reached"
            lines.append(f"| {label} | {e:g} | " + ", ".join(f"{_pm(a, ae, 2)} at {x:.3f}" for x, a, ae in loc)
                         + f" | {reach} |")
            if math.isfinite(k):
                need.append(k)
    return lines, need


def fig_4_5(runs: Path) -> Result:
    """Which normalisation of U_w and which Kn give the thesis' alpha = 0.87, 0.83, 0.73 (ch4_slip_kn_en),
    how alpha depends on the Kn range, and the sign of the slip gradient's exponent (Fig. 4.6)."""
    rows = [r for r in _rows(runs / "ch4_slip_kn_en") if _num(r, "e_n") in FIG_4_5]
    if len(rows) < 3:
        return Result(NOT_RUN, "Needs the sweep ch4_slip_kn_en (ν = 0.01, e_n = 0.99, 0.95, 0.9, W varied).")
    rows = normalised_rows(rows, {**NORMALISATIONS, **GRADIENTS})
    ens = sorted({_num(r, "e_n") for r in rows}, reverse=True)
    kn = sorted(_num(r, "Kn_enskog_mean") for r in rows)
    base = _base(runs / "ch4_slip_kn_en")
    nu, L = base.get("nu", math.nan), rows[0]["W_d"] * rows[0]["L_W"]
    w_max = max(_num(r, "W_d") for r in rows)
    lines = [f"Sweep ch4_slip_kn_en: ν = {nu}, L/d = {L:.0f}, β_w = {base.get('beta_w')}, W/d = "
             f"{min(_num(r, 'W_d') for r in rows):g}-{w_max:g} (Kn_enskog_mean {kn[0]:.3f}-{kn[-1]:.3f}; the thesis "
             f"fits Kn {KN_RANGE[0]:g}-{KN_RANGE[1]:g}). The thesis' text fits the inset of Fig. 4.5, \"log10(U_w) "
             "versus log10(Kn)\", i.e. U_w itself; its abstract normalises only the gradient, d(U_w/U_0)/dy. Fits: "
             "granpois fit's estimator (weighted least squares in log-log) over our points within its Kn range. A "
             "rescaling of Kn by a constant (W/2 for W, 1/(2 n d) for the Boltzmann λ) leaves α unchanged.", ""]
    more, matches = _exponent_lines(rows, ens)
    lines += more + [""]
    lo, hi = KN_RANGE[0] / math.sqrt(2.0), KN_RANGE[1] / math.sqrt(2.0)
    scaled = exponents(rows, "U_w/U_0", "Kn_enskog_mean", (lo, hi))
    lines += [f"If the thesis' Kn is √2 × ours, as Table 3.1's first two rows are, its range is our Kn_enskog_mean "
              f"{lo:.4f}-{hi:.3f}; there U_w/U_0 gives α = " + ", ".join(
                  f"{_pm(scaled[e]['alpha'], scaled[e]['alpha_err'])} ({scaled[e]['n']} pts)" if e in scaled else "—"
                  for e in ens) + " for e_n = " + ", ".join(f"{e:g}" for e in ens) + ".", ""]
    more, need = _local_lines(rows, ens)
    lines += more
    lam = float(kinetic.mean_free_path_enskog(nu, 2))

    def disks(W):  # N of a channel of width W
        return 4.0 * nu * L * W / math.pi

    w_thesis = lam / KN_RANGE[0]
    lines += ["", f"The thesis' range down to Kn = {KN_RANGE[0]:g} needs W/d = λ_E/Kn = {w_thesis:.0f} (N ≈ "
              f"{disks(w_thesis):.0f} disks at L/d = {L:.0f}); our widest channel reaches Kn = {kn[0]:.3f}."]
    if need:
        lines[-1] += (f" To see whether the local slope reaches the thesis' α where the extrapolation puts it (Kn ≈ "
                      f"{min(need):.2g}-{max(need):.2g}), widths up to W/d ≈ {lam / min(need):.0f} (N ≈ "
                      f"{disks(lam / min(need)):.0f}) would do.")
    lines += _gradient_lines(rows, ens)
    if matches:
        return Result(EXPLAINED, "\n".join(lines) + "\n\nThe thesis' three exponents (within 2 standard errors + "
                      f"{TOL_ALPHA:g}) follow from: " + "; ".join(matches) + ".")
    return Result(OPEN, "\n".join(lines) + "\n\nNo normalisation of U_w with any of our Kn gives all three of the "
                  "thesis' exponents over our Kn range. Open: whether the thesis' α is the slope at Kn below our "
                  f"{kn[0]:.3f} (the quadratic extrapolations above: Kn ≈ "
                  + (", ".join(f"{k:.2g}" for k in need) if need else "none") + f"); widths beyond our {w_max:g} d "
                  f"test that reading, and the thesis' own fit range needs W/d ≈ {w_thesis:.0f}.")


def weighted_mean(vals: list, errs: list) -> tuple[float, float]:
    """Inverse-variance weighted mean and its standard error (finite, positive errors only)."""
    pairs = [(v, e) for v, e in zip(vals, errs) if math.isfinite(v) and math.isfinite(e) and e > 0]
    if not pairs:
        return math.nan, math.nan
    w = np.array([1.0 / e**2 for _, e in pairs])
    return float(np.sum(w * np.array([v for v, _ in pairs])) / np.sum(w)), float(1.0 / math.sqrt(np.sum(w)))


def _gradient_lines(rows: list[dict], ens: list) -> list[str]:
    """Fig. 4.6: exponent of the slip gradient for Kn > 0.1 (and Kn < 0.07 where there are points), per
    normalisation, per e_n and pooled."""
    out = ["", "Fig. 4.6, dU_w/dy ~ Kn^ᾱ (thesis: ᾱ < 0 for Kn > 0.1, ≈ 0 for 0.07-0.1, > 0 below 0.07), the "
           "gradient at the wall bin along the inward normal, against Kn_enskog_mean:", "",
           "| gradient | " + " | ".join(f"ᾱ (e_n = {e:g}), Kn > 0.1" for e in ens) + " | pooled over e_n | Kn < 0.07 |",
           "|---|" + "---|" * len(ens) + "---|---|"]
    pooled_of = {}
    for label in GRADIENTS:
        hi = exponents(rows, label, "Kn_enskog_mean", (0.1, math.inf))
        lo = exponents(rows, label, "Kn_enskog_mean", (0.0, 0.07))
        fits = [hi[e] for e in ens if e in hi and math.isfinite(hi[e]["alpha"])]
        cells = [_pm(hi[e]["alpha"], hi[e]["alpha_err"]) + f" ({hi[e]['n']} pts)" if e in hi and
                 math.isfinite(hi[e]["alpha"]) else "—" for e in ens]
        pooled = pooled_of[label] = weighted_mean([f["alpha"] for f in fits], [f["alpha_err"] for f in fits])
        n_lo = max((f["n"] for f in lo.values()), default=0)
        out.append(f"| {label} | " + " | ".join(cells) + f" | {_pm(*pooled)} | {n_lo} point(s) per e_n" +
                   (": no fit" if n_lo < 2 else ": " + ", ".join(_pm(f["alpha"], f["alpha_err"]) for f in lo.values()))
                   + " |")
    out += ["", "At fixed ν, Kn ∝ 1/W, so measuring the gradient in units of U_0/W instead of U_0/d lowers ᾱ by "
            "exactly 1: the sign of ᾱ above Kn = 0.1 turns on the thesis' unit of y, which it does not state. Pooled, "
            "ᾱ is " + "; ".join(f"{v:+.2f} ± {e:.2f} ({v / e:+.1f} σ) for {k}" for k, (v, e) in pooled_of.items()
                               if math.isfinite(v)) + " (thesis: < 0). Below Kn = 0.07 our widths give at most "
            f"{max((f['n'] for f in lo.values()), default=0)} point(s) per e_n."]
    return out


INVESTIGATIONS = [  # in the thesis' order; granpois.thesis.registry lists them
    Investigation("table-3-1-kn", "Table 3.1's Knudsen numbers: which mean free path?",
                  ("Table 3.1", "3.1-density-centre"), table_3_1),
    Investigation("fig-3-6-shape", "Fig. 3.6: the place of the temperature peak and λ_0 against e_n",
                  ("3.6-ymax-en", "3.6-lambda0-en"), fig_3_6),
    Investigation("fig-3-13-lambda0", "Fig. 3.13: which λ_0 gives y_max/λ_0 = 2.4, 3.3, 4.8?",
                  ("3.13-peak-nu", "3.13-peak-nu0.002", "3.13-peak-nu0.005", "3.13-ymax-nu"),
                  fig_3_13),
    Investigation("fig-4-5-normalisation", "Figs. 4.5-4.6: which normalisation gives U_w ~ Kn^α with α = 0.87, "
                  "0.83, 0.73?", ("4.5-alpha-0.99", "4.5-alpha-0.95", "4.5-alpha-0.9", "4.6-gradient-kn"), fig_4_5),
]
