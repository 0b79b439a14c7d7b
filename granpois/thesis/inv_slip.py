"""Three investigations for docs/THESIS.md: chapter 4's slip against e_n (Fig. 4.2a), the thesis'
contradictions with the values our configs take, and the findings' coverage of chapters 3-5.

The slip investigation compares measures of U_w (raw, over U_0 or sqrt(T), extrapolated to the wall) at
fixed W and at fixed Kn; the contradictions are a table (ERRATA) with the arithmetic that decides them;
the coverage maps every figure of chapters 3-5 to the rows of configs/thesis/findings.toml.

Each `run_*` reads sweeps under `runs` (point_rows of granpois.sweep.fit, the points' fields.csv) and
the committed configs/findings; none runs a simulation. The helpers above them are pure functions.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..analysis import kinetic, stats
from ..config import tomllib
from ..errors import ConfigError
from ..plots._common import read_csv
from ..sweep.fit import point_rows
from .findings import FINDINGS, SIGMAS, evaluate, load_findings
from .investigations import EXPLAINED, NOT_RUN, OPEN, Result

CONFIGS = Path("configs/thesis")
DILUTE_NU = 0.05  # the thesis' "dilute" curves of Fig. 4.2a are nu = 0.003 and 0.015
EN_SWEEPS = ("ch4_wall_en_nu", "ch4_slip_en_dilute")  # W/d = 31, beta_w = -0.1, e_n swept at fixed nu
KN_SWEEP = "ch4_slip_kn_en"  # nu = 0.01, W/d swept for e_n = 0.99, 0.95, 0.9
WALL_FIT_BINS = 5  # bins of each half in the extrapolation to the wall (as granpois bin's --wall-fit)


# --- helpers (pure) -------------------------------------------------------------------------------
def weighted_slope(x, y, err) -> tuple[float, float]:
    """Slope of the weighted least-squares line through (x, y), weights 1/err^2, and its standard
    error from the weights alone (errors taken as right); (nan, nan) with < 2 points or an error that
    is not finite and positive. With exactly 2 points the line goes through both."""
    x, y, err = (np.asarray(v, dtype=np.float64) for v in (x, y, err))
    if len(x) < 2 or not np.all(np.isfinite(err) & (err > 0)) or len(set(x.tolist())) < 2:
        return math.nan, math.nan
    coef, cov = stats.polyfit(x, y, 1, sigma=err, cov=True)
    return float(coef[0]), float(math.sqrt(cov[0, 0]))


def ratio(v, ev, w, ew, power: float = 1.0) -> tuple[float, float]:
    """v / w^power and its first-order standard error, the errors of v and w taken as independent."""
    r = v / w**power
    return r, abs(r) * math.hypot(ev / v if v else math.inf, power * ew / w)


def sign_word(slope: float, se: float) -> str:
    """'thesis' (positive beyond SIGMAS errors: U_w falls with the dissipation, as the thesis says),
    'opposite' (negative beyond), 'within errors' or 'no error bar'."""
    if not (math.isfinite(slope) and math.isfinite(se)):
        return "no error bar"
    if abs(slope) <= SIGMAS * se:
        return "within errors"
    return "thesis" if slope > 0 else "opposite"


def wall_extrapolation(y, U, U_err, W: float, k: int = WALL_FIT_BINS) -> tuple[float, float]:
    """U extrapolated to the walls: per wall the weighted quadratic (linear with 2 bins) through the k
    bins nearest it (y the bin centres, 0 < y < W), evaluated at the wall; the mean of the two walls and
    its standard error (bin errors independent). nan with fewer than 2 bins or an error not > 0."""
    y, U, U_err = (np.asarray(v, dtype=np.float64) for v in (y, U, U_err))
    n = min(k, len(y) // 2)
    if n < 2 or not np.all(np.isfinite(U_err) & (U_err > 0)):
        return math.nan, math.nan
    vals, vars_ = [], []
    for s, u, e in ((y[:n], U[:n], U_err[:n]), (W - y[::-1][:n], U[::-1][:n], U_err[::-1][:n])):
        coef, cov = stats.polyfit(s, u, min(2, n - 1), sigma=e, cov=True)  # s: distance from the wall
        vals.append(float(coef[-1]))
        vars_.append(float(cov[-1, -1]))
    return 0.5 * (vals[0] + vals[1]), 0.5 * math.sqrt(vars_[0] + vars_[1])


def interp_log(x, y, err, x0: float) -> tuple[float, float]:
    """y at x0 by linear interpolation in log x between the two neighbouring points (x > 0, any order),
    with the error (1-t)^2 e1^2 + t^2 e2^2 under the root; (nan, nan) outside the points' range."""
    order = np.argsort(x)
    x, y, err = (np.asarray(v, dtype=np.float64)[order] for v in (x, y, err))
    if len(x) < 2 or not (x[0] <= x0 <= x[-1]):
        return math.nan, math.nan
    i = int(min(np.searchsorted(x, x0, side="right"), len(x) - 1))
    i = max(i, 1)
    t = (math.log(x0) - math.log(x[i - 1])) / (math.log(x[i]) - math.log(x[i - 1]))
    return float((1 - t) * y[i - 1] + t * y[i]), float(math.hypot((1 - t) * err[i - 1], t * err[i]))


def _fmt(v, e=None, digits=3):
    if v is None or not math.isfinite(v):
        return "nan"
    return f"{v:.{digits}g} ± {e:.2g}" if e is not None and math.isfinite(e) else f"{v:.{digits}g}"


# --- 1. the slip against e_n (Fig. 4.2a) ----------------------------------------------------------
MEASURES = ("U_w", "U_w/U_0", "U_w/sqrt(T_w)", "U_w/sqrt(T_0)", "U(wall), extrapolated", "U(wall)/U_0")


def point_measures(row: dict, fields: dict | None, W: float) -> dict[str, tuple[float, float]]:
    """The slip of one point (a point_rows row) in each of MEASURES: (value, standard error). The wall
    bin's U_w (both walls' mean, as y_walls of granpois bin) raw, over the centre velocity U_0 (the
    jackknife ratio of granpois bin) and over sqrt(T_w) or sqrt(T_0); and the extrapolation of U(y) to
    the walls from fields.csv as written (nan without it; a smoothed profile if the sweep's bin smooths),
    raw and over U_0."""
    def g(k):
        return row.get(k, math.nan), row.get(k + "_err", math.nan)

    (uw, euw), (u0, eu0), (tw, etw), (t0, et0) = g("y_walls.U_w"), g("U_0"), g("y_walls.T_w"), g("T_0")
    out = {"U_w": (uw, euw), "U_w/U_0": g("y_walls.U_w_over_U0"),
           "U_w/sqrt(T_w)": ratio(uw, euw, tw, etw, 0.5), "U_w/sqrt(T_0)": ratio(uw, euw, t0, et0, 0.5)}
    ext = wall_extrapolation(fields["y"], fields["Ux"], fields["Ux_err"], W) if fields else (math.nan, math.nan)
    out["U(wall), extrapolated"] = ext
    out["U(wall)/U_0"] = ratio(ext[0], ext[1], u0, eu0)
    return out


def _points(sweep_dir: Path) -> list[dict]:
    """Done points of a sweep with their measures and W (from the point's config.toml)."""
    out = []
    for r in point_rows(sweep_dir):
        if not r["has_summary"]:
            continue
        d = sweep_dir / r["name"]
        cfg = tomllib.loads((d / "config.toml").read_text()) if (d / "config.toml").exists() else {}
        W = float(cfg.get("W_d", r.get("W_d", math.nan)))
        fields = read_csv(d / "fields.csv") if (d / "fields.csv").exists() else None
        out.append({**r, "nu": float(cfg.get("nu", r.get("nu", math.nan))), "e_n": float(cfg.get("e_n", r.get("e_n"))),
                    "beta_w": cfg.get("beta_w"), "W": W, "measures": point_measures(r, fields, W)})
    return out


def en_slopes(points: list[dict]) -> list[dict]:
    """Per volume fraction of the points (>= 2 e_n values): the slope d(measure)/de_n of every measure
    (weighted_slope) and its sign word, with the e_n and Kn_path ranges."""
    out = []
    for nu in sorted({round(p["nu"], 9) for p in points}):
        pts = sorted((p for p in points if round(p["nu"], 9) == nu), key=lambda p: p["e_n"])
        if len({p["e_n"] for p in pts}) < 2:
            continue
        row = {"nu": nu, "n": len(pts), "e_n": (pts[0]["e_n"], pts[-1]["e_n"]), "W": pts[0]["W"],
               "beta_w": pts[0]["beta_w"], "Kn_path": [p.get("Kn_path", math.nan) for p in pts], "slopes": {},
               "values": {m: [p["measures"][m] for p in pts] for m in MEASURES}, "e_n_list": [p["e_n"] for p in pts],
               "U_0": [(p.get("U_0", math.nan), p.get("U_0_err", math.nan)) for p in pts]}
        for m in MEASURES:
            v = np.array([p["measures"][m] for p in pts])
            s, se = weighted_slope([p["e_n"] for p in pts], v[:, 0], v[:, 1])
            row["slopes"][m] = (s, se, sign_word(s, se))
        out.append(row)
    return out


def fixed_kn(points: list[dict], kn_key: str, measure: str) -> dict | None:
    """The measure at one common Kn for every e_n of the points (interp_log along each e_n's widths, at
    the geometric centre of the Kn range all e_n share) and its slope against e_n; None without an
    overlap of >= 2 e_n values."""
    series = {}
    for p in points:
        kn = p.get(kn_key, math.nan)
        if math.isfinite(kn) and kn > 0:
            series.setdefault(p["e_n"], []).append((kn,) + tuple(p["measures"][measure]))
    series = {e: np.array(sorted(s)) for e, s in series.items() if len(s) >= 2}
    if len(series) < 2:
        return None
    lo, hi = max(s[0, 0] for s in series.values()), min(s[-1, 0] for s in series.values())
    if lo >= hi:
        return None
    kn0 = math.sqrt(lo * hi)
    at = {e: interp_log(s[:, 0], s[:, 1], s[:, 2], kn0) for e, s in sorted(series.items())}
    e_ns = sorted(at)
    slope, se = weighted_slope(e_ns, [at[e][0] for e in e_ns], [at[e][1] for e in e_ns])
    return {"kn": kn0, "range": (lo, hi), "at": at, "slope": (slope, se, sign_word(slope, se))}


def _slope_table(rows: list[dict], sweep: str) -> list[str]:
    lines = []
    for r in rows:
        cells = [f"{_fmt(s, se)} ({w})" for s, se, w in (r["slopes"][m] for m in MEASURES)]
        kn = [k for k in r["Kn_path"] if math.isfinite(k)]
        kn_txt = f"{min(kn):.3g}-{max(kn):.3g}" if kn else "nan"
        lines.append(f"| {sweep} | {r['nu']:g} | {r['e_n'][0]:g}-{r['e_n'][1]:g} ({r['n']}) | {kn_txt} | "
                     + " | ".join(cells) + " |")
    return lines


def _values_table(tables: dict[str, list[dict]]) -> list[str]:
    lines = ["| sweep | nu | e_n | U_0 | " + " | ".join(MEASURES) + " |", "|---|---|---|---|" + "---|" * len(MEASURES)]
    for sweep, rows in tables.items():
        for r in rows:
            for i, e in enumerate(r["e_n_list"]):
                lines.append(f"| {sweep} | {r['nu']:g} | {e:g} | {_fmt(*r['U_0'][i])} | "
                             + " | ".join(_fmt(*r["values"][m][i]) for m in MEASURES) + " |")
    return lines


def slip_status(dilute: list[dict]) -> str:
    """EXPLAINED when, over the dilute en_slopes rows, the raw U_w has the opposite sign to the thesis'
    somewhere while U_w/U_0 has the thesis' sign somewhere and the opposite nowhere; else OPEN."""
    words = {m: {r["slopes"][m][2] for r in dilute} for m in ("U_w", "U_w/U_0")}
    over_u0 = "thesis" in words["U_w/U_0"] and "opposite" not in words["U_w/U_0"]
    return EXPLAINED if "opposite" in words["U_w"] and over_u0 else OPEN


def run_slip_en(runs: Path) -> Result:
    """Investigation 1: which definition of U_w, if any, gives the thesis' sign of dU_w/de_n (Fig. 4.2a)."""
    runs = Path(runs)
    tables, dilute = {}, []
    for sweep in EN_SWEEPS:
        if (runs / sweep / "index.csv").exists():
            tables[sweep] = en_slopes(_points(runs / sweep))
            dilute += [r for r in tables[sweep] if r["nu"] <= DILUTE_NU]
    if not dilute:
        return Result(NOT_RUN, f"No done points of {' or '.join(EN_SWEEPS)} under `{runs}/` with >= 2 values of e_n "
                               f"at a dilute volume fraction (nu <= {DILUTE_NU:g}).")
    head = ("| sweep | nu | e_n (points) | Kn_path | " + " | ".join(f"d({m})/de_n" for m in MEASURES) + " |\n"
            "|---|---|---|---|" + "---|" * len(MEASURES))
    body = [line for sweep, rows in tables.items() for line in _slope_table(rows, sweep)]
    words = {m: {r["slopes"][m][2] for r in dilute} for m in MEASURES}
    dense = [r for rows in tables.values() for r in rows if r["nu"] > DILUTE_NU]
    kn_part, kn_words = _fixed_kn_text(runs)
    text = [
        "The thesis (§4.1, Fig. 4.2a; W/d = 31, beta_w = -0.1, e_w = 1, nu = 0.003 and 0.015 dilute, 0.15 and 0.4 "
        "in the inset) says the slip velocity decreases with increasing dissipation in dilute flow and rises only "
        "slightly, insignificantly, in dense flow. It defines U_w as the velocity in the wall bin (bins of width d < w < 2d, "
        "eq. 2.22; no extrapolation to the wall), at fixed W (the length sets nu), so its Kn (Fig. 4.1a) changes with "
        "e_n; the running mean of eq. 4.7 (1.5 % of the bins) is for its wide, low-Kn channels (Fig. 4.4a) and "
        "is less than one bin at W/d = 31 (16 to 31 bins of d < w < 2d). It states no unit for U_w, but its abstract and chapter 1 "
        "name the slip gradient d(U_w/U_0)/dy, in units of the centre velocity U_0. Our sweeps use the thesis' "
        "beta_w = -0.1, W/d = 31 and e_w = 1 (L/d = 200 at nu = 0.015; configs/thesis/ch4_wall_en_nu.toml, "
        "ch4_slip_en_dilute.toml), U_w = the wall bin's mean velocity (granpois bin, 21 bins of 1.48 d, both walls "
        "averaged), in units of sqrt(g d).",
        "",
        "Slopes against e_n (weighted least squares over the points; positive = the thesis' sign, U_w falling as "
        f"e_n falls; the word says whether the slope is beyond {SIGMAS:g} standard errors). The ratios' errors "
        "combine the errors of numerator and denominator as independent, except U_w/U_0 (jackknife of the ratio); "
        f"the extrapolation is the weighted quadratic through the {WALL_FIT_BINS} bins nearest each wall, at the wall.",
        "",
        head, *body, "",
        "The points (U_0 the centre velocity, sqrt(g d)):", "", *_values_table(tables), "",
        kn_part,
    ]
    if dense:
        d = dense[0]
        (u_lo, _), (u_hi, _) = d["values"]["U_w"][0], d["values"]["U_w"][-1]
        (r_lo, _), (r_hi, _) = d["values"]["U_w/U_0"][0], d["values"]["U_w/U_0"][-1]
        text += ["", f"Dense flow (nu = {d['nu']:g}): as e_n falls from {d['e_n'][1]:g} to {d['e_n'][0]:g} the raw U_w "
                     f"changes by a factor {u_lo / u_hi:.2f} ({u_hi:.3g} to {u_lo:.3g}), U_w/U_0 by a factor "
                     f"{r_lo / r_hi:.2f} (slope: {d['slopes']['U_w/U_0'][2]}); the thesis sees a slight, insignificant rise."]
    status = slip_status(dilute)
    if status == EXPLAINED:
        d = max(dilute, key=lambda r: r["e_n"][1] - r["e_n"][0])
        (u0_lo, _), (u0_hi, _) = d["U_0"][0], d["U_0"][-1]
        dense_ok = bool(dense) and all(r["slopes"]["U_w/U_0"][2] == "within errors"
                                       and r["slopes"]["U_w"][2] == "opposite" for r in dense)
        text += ["", "**Conclusion.** The raw wall-bin velocity grows as e_n falls because the whole flow speeds up: "
                     f"at nu = {d['nu']:g} the centre velocity U_0 grows by a factor {u0_lo / u0_hi:.2f} from e_n = "
                     f"{d['e_n'][1]:g} to {d['e_n'][0]:g} (a cooler gas is less viscous). In units of the centre velocity, "
                     "U_w/U_0, the slope against e_n has the thesis' sign beyond the errors in the dilute sweeps that "
                     "resolve it and the opposite sign in none"
                     + ("; in dense flow U_w/U_0 does not change beyond the errors, as the thesis says of its inset, while "
                        "the raw U_w rises steeply" if dense_ok else "") +
                     ". The thesis names the slip gradient d(U_w/U_0)/dy (abstract, chapter 1), the same "
                     "normalisation"
                     + (", and at a fixed measured Kn (its Fig. 4.4b statement) U_w/U_0 is again higher for the "
                        "quasi-elastic flow, beyond the errors (table above)" if kn_words.get(("Kn_path", "U_w/U_0")) == "thesis"
                        else "") + ". We read the U_w of Fig. 4.2a as U_w/U_0: finding 4.2-slip-en "
                     "checks the raw U_w and would agree with the thesis on y_walls.U_w_over_U0 (a change of its row "
                     "for the reader to decide)."]
    else:
        signs = "; ".join(f"{m}: {', '.join(sorted(words[m]))}" for m in MEASURES)
        text += ["", "**Open question.** No measure of the slip tested here has the thesis' sign beyond the errors in "
                     f"a dilute sweep without the opposite sign in another (signs per measure over the dilute rows: {signs}). "
                     "Precisely: at W/d = 31, beta_w = -0.1, e_w = 1 and nu <= 0.015, does the wall-bin velocity fall as "
                     "e_n falls in some unit the thesis used (it states none), or is Fig. 4.2a's sign a property of its "
                     "longer runs (10^4 collisions per particle and e_n down to 0.1)? The raw U_w grows as e_n falls, "
                     "with the slopes above."]
        if words["U_w/U_0"] <= {"within errors", "thesis"} and EN_SWEEPS[1] not in tables:
            text += ["", f"U_w/U_0 does not contradict the thesis here, but these points do not resolve its slope: "
                         f"{EN_SWEEPS[1]} (configs/thesis/{EN_SWEEPS[1]}.toml: longer runs, e_n down to 0.3) is not "
                         f"run under `{runs}/`."]
    return Result(status, "\n".join(text))


def _fixed_kn_text(runs: Path) -> tuple[str, dict]:
    """At fixed Kn instead of fixed W: the KN_SWEEP's e_n at one common Kn, for Kn_enskog_mean (a fixed
    W: it is set by the mean volume fraction) and the measured Kn_path, Kn_path_with_walls (they grow as
    e_n falls). The text and the sign word per (Kn, measure)."""
    if not (runs / KN_SWEEP / "index.csv").exists():
        return f"At fixed Kn: {KN_SWEEP} not run under `{runs}/`.", {}
    pts = _points(runs / KN_SWEEP)
    lines = [f"At fixed Kn instead of fixed W ({KN_SWEEP}: nu = 0.01, L/d = 500, beta_w = -0.1, widths swept for each "
             "e_n; each e_n's values interpolated linearly in log Kn to one Kn that all e_n reach). Kn_enskog_mean is "
             "set by W and the mean nu (so it is the fixed-W comparison); Kn_path and Kn_path_with_walls, measured "
             "free paths (lab-frame distance over pair collisions, or over pair and wall collisions) over W, grow as "
             "e_n falls at fixed W, as the thesis' Kn does (Fig. 4.1a; §4.1: \"for a given width of the channel, "
             "Knudsen number is higher for lower values of e_n\"); they are also the closest to its Table 3.1 "
             "(next investigation):", "",
             "| Kn | at Kn | measure | per e_n | slope d/de_n |", "|---|---|---|---|---|"]
    words = {}
    for kn_key in ("Kn_enskog_mean", "Kn_path", "Kn_path_with_walls"):
        for m in ("U_w", "U_w/U_0"):
            res = fixed_kn(pts, kn_key, m)
            if res is None:
                lines.append(f"| {kn_key} | — | {m} | no common Kn | — |")
                continue
            per = ", ".join(f"{e:g}: {_fmt(*v)}" for e, v in res["at"].items())
            s, se, w = res["slope"]
            words[(kn_key, m)] = w
            lines.append(f"| {kn_key} | {res['kn']:.3g} | {m} | {per} | {_fmt(s, se)} ({w}) |")
    return "\n".join(lines), words


# --- 2. the thesis against itself ---------------------------------------------------------------
def n_disks(nu: float, L: float, W: float) -> float:
    """Disks of diameter d = 1 in an L x W channel at area fraction nu: nu L W / (pi/4) (thesis eq. 3.2)."""
    return nu * L * W / (math.pi / 4.0)


def n_spheres(nu: float, L: float, W: float, D: float) -> float:
    """Spheres of diameter d = 1 in an L x W x D box at volume fraction nu: nu L W D / (pi/6)."""
    return nu * L * W * D / (math.pi / 6.0)


def kn_enskog(nu: float, W: float, dim: int = 2) -> float:
    """Kn = lambda_Enskog(nu) / W (granpois.analysis.kinetic; d = 1), the findings' Kn_enskog_mean."""
    return float(kinetic.mean_free_path_enskog(nu, dim)) / W


# (figure, nu, L/d, W/d, D/d or None, N the thesis states); L, W, D as the caption or its section gives them
CAPTION_SIZES = (
    ("Fig. 2.10 (§2.6)", 0.565, 1.3 * 31.0, 31.0, None, 900),
    ("Fig. 3.6 (L/d = \"589.1.0\")", 0.01, 589.1, 200.0, None, 1500),
    ("Fig. 3.8", 0.1, 187.0, 63.0, None, 1500),
    ("Fig. 3.10", 0.3, 107.6, 36.5, None, 1500),
    ("Fig. 3.12", 0.001, 1000.0, 1570.0, None, 2000),
    ("Table 3.1, O(1): W/L = 0.0608", 0.01, 500.0, 0.0608 * 500, None, 200),
    ("Table 3.1, O(0.1): W/L = 0.782", 0.01, 500.0, 0.782 * 500, None, 2500),
    ("Table 3.1, O(0.01): W/L = 3.14", 0.01, 500.0, 3.14 * 500, None, 10000),
    ("Figs. 5.1-5.7 (L:W:D = 2:1:1, W/d = 60)", 0.15, 120.0, 60.0, 60.0, 125000),
    ("Fig. 5.16 read as L:W:D = 15:1:1", 0.06, 300.0, 20.0, 20.0, 14000),
    ("Fig. 5.16 as printed, L:W:D = 1:15:1", 0.06, 20.0 / 15.0, 20.0, 20.0, 14000),
)

TABLE_3_1 = (("O(1)", 0.0608, 1.204), ("O(0.1)", 0.782, 0.101), ("O(0.01)", 3.14, 0.039))  # (order, W/L, Kn)


def caption_rows() -> list[tuple]:
    """(figure, nu, L, W, D, N stated, N from nu and the sizes, relative difference) per CAPTION_SIZES."""
    out = []
    for fig, nu, L, W, D, n in CAPTION_SIZES:
        calc = n_spheres(nu, L, W, D) if D else n_disks(nu, L, W)
        out.append((fig, nu, L, W, D, n, calc, calc / n - 1.0))
    return out


def power_interp(x, y, x0: float) -> float:
    """y at x0 on the straight line in log-log through the two points of x nearest x0 in log x (so an
    extrapolation outside the points); nan with fewer than 2 positive points."""
    pts = sorted((abs(math.log(a / x0)), a, b) for a, b in zip(x, y) if a > 0 and b > 0)
    if len(pts) < 2:
        return math.nan
    (_, x1, y1), (_, x2, y2) = pts[:2]
    k = math.log(y2 / y1) / math.log(x2 / x1)
    return y1 * (x0 / x1) ** k


# (place, what the thesis says, the contradiction, the value we take and why, config check or None);
# a config check is (config file, key, the less plausible value) or (config file, None, a text in it)
ERRATA = (
    ("Fig. 3.15 caption", "beta = 0.9", "§3.3.1 sets beta_w = -0.9 for these VDFs, and §3.3.2 calls Fig. 3.15 the "
     "case of 'a smoothness beta = 0.9'", "-0.9: the section's value; +0.9 is a nearly perfectly rough wall",
     ("ch3_vdf_beta_w.toml", "beta_w", 0.9)),
    ("Fig. 3.17 caption", "beta = 0.9", "§3.3.1 and the captions of Figs. 3.16, 3.18, 3.19 (the same runs) give "
     "-0.9", "-0.9", ("ch3_vdf_en.toml", "beta_w", 0.9)),
    ("§3.3.2 text on Fig. 3.20", "beta_w = 0.5", "the caption of Fig. 3.20 gives -0.5, and §3.3.2 probes "
     "beta_w <= 0 only", "-0.5", ("ch3_vdf_beta_w.toml", "beta_w", 0.5)),
    ("Figs. 3.15, 3.17 captions", "open circles = centre bin, stars = wall bin", "§3.3.1's text: open circles = "
     "wall bin, stars = centre bin", "the text's: the lower exponents (1.84-1.9) are the wall bin's, as the text "
     "attributes them to the wall roughness", None),
    ("§3.1", "'in all simulations in this chapter the length is kept constant (L/d = 500)'", "§3.2.1 uses L/d = 200 "
     "and 60 for nu = 0.1 and 0.3, §3.2.2 L/d = 589.1, 187, 107.6 and 1000, Fig. 3.23 L/d = 1000", "each "
     "figure's own L/d (L/d = 500 for Figs. 3.1, 3.2, 3.14-3.22)", None),
    ("Fig. 3.6 caption", "L/d = 589.1.0", "a typo; N = 1500 at nu = 0.01, W/d = 200 needs L/d = 589.05, and §3.2.2's "
     "L:W = 2.94:1 gives 588", "L/d = 589.1 (L_W = 2.9455)", ("ch3_bimodality_nu0.01.toml", "L_W", None)),
    ("§3.2.2", "L:W = 2.94:1 for nu = 0.01, 0.1, 0.3", "Fig. 3.8's L/d = 187, W/d = 63 is L:W = 2.97:1 (Fig. 3.10: "
     "2.95:1); the captions' sizes give N = 1500 (table below)", "the captions' L/d (N = 1500)", None),
    ("Table 3.1", "a column headed L/W: 0.0608, 0.782, 3.14", "with L/d = 500 (§3.1) these are W/L: W/d = 30.4, 391, "
     "1570 give the table's N = 200, 2500, 10000 at nu = 0.01 (table below); L/W would give W/d = 8224, 639, 159",
     "W/d = 30.4, 391, 1570 for Kn ~ O(1), O(0.1), O(0.01). Our configs' comments give the thesis' sizes as "
     "W/d = 25, 250, 2500 (N = 159, 1592, 15915; ch3_profiles_kn, ch3_vdf_en, ch3_vdf_beta_w)",
     ("ch3_vdf_en.toml", None, "2500.0")),
    ("Table 3.1 / Fig. 3.23 Kn", "Kn = 1.204 at W/d = 30.4 (beta_w = -0.5); Kn = 1.16 at W/d = 19.63 "
     "(beta_w = 0)", "a narrower channel with a smaller Kn, and both differ from lambda_Enskog/W (0.90 and 1.39): "
     "the thesis' Kn is a measured free path that depends on the walls (as its Figs. 3.2, 4.1 say)",
     "a measured free path (table below); the findings' kn_max/kn_min use Kn_enskog_mean, for which the "
     "thesis' O(0.01) (Kn = 0.039) is 0.017", None),
    ("Fig. 3.23 caption", "peak value and position of P(u_x)", "the figure's title and §3.3.2: P(u_y) is the "
     "bimodal one", "u_y (finding 3.23-bimodal-vdf)", None),
    ("§2.6 / Fig. 2.10", "beta_w = 0.9 (text), -0.9 (caption)", "the validation case against the 2010 paper of "
     "Alam and Chikkadi", "not compared (chapter 2)", None),
    ("§4 intro, §4.1", "'all simulations are done for nu = 0.01'; Fig. 4.1a's nu = 0.003, 0.015, 0.1, 0.4", "Figs. "
     "4.1b, 4.2a's inset and chapter 6 name nu = 0.15 as the moderately dense case; nu = 0.01 holds for §4.1's "
     "Kn sweeps (Figs. 4.4-4.7, 4.10, 4.11) only", "nu = 0.15 (named three times) and 0.015 at W/d = 31",
     ("ch4_wall_en_nu.toml", "nu", 0.1)),
    ("§4.1 on Fig. 4.2b", "slips most for smooth walls (beta_w ~ 1)", "smooth is beta_w = -1 (§2.3)", "-1",
     None),
    ("Figs. 4.4, 4.6 captions; §4.1", "Fig. 4.4(b): 'at different values beta_w'; Fig. 4.6: 'slip velocity'; the "
     "text points to Fig. 4.7b for the gradient against Kn at several e_n", "the text: Fig. 4.4b is e_n = 0.99, "
     "0.9, 0.8, 0.7; Fig. 4.6 is the slip gradient; Fig. 4.7 is against beta_w", "the text's reading (findings "
     "4.5-*, 4.6-gradient-kn at several e_n, 4.7-slip-smooth at several beta_w)", None),
    ("§4.1, Figs. 4.4-4.6", "beta_w of the Kn sweeps not stated", "—", "-0.1, the value of §4.1's fixed-W figures "
     "(an assumption)", None),
    ("§4.2 on Fig. 4.10a", "'at different densities'", "the caption: at different e_n, nu = 0.01", "the caption's",
     None),
    ("Abstract", "d(T_w/y_0)/dy", "T_0 (the slip gradient beside it is d(U_w/U_0)/dy)", "T/T_0", None),
    ("§5.4.1 / Fig. 5.7 caption (plates)", "beta_w = -0.6, 'smooth walls' (text); beta_wz = 0.6 (caption)",
     "the caption's subscript may name the span-wise coefficient beta_z of eq. 2.20 (then beta_x = -0.6, "
     "beta_z = +0.6) or lose a minus sign as Figs. 3.15 and 3.17 do", "-0.6 for both (the text)",
     ("ch5_plates.toml", "beta_w", 0.6)),
    ("§5.4.2 / Fig. 5.17 caption (square duct)", "beta_w = 0.6 (text); beta_w = -0.6 (caption)", "the thesis drops "
     "minus signs elsewhere (Figs. 3.15, 3.17, 5.7, the text on Fig. 3.20) but adds none; the text compares the "
     "duct with the plates (-0.6); Fig. 5.26 (rectangular duct) gives 0.6", "undecided: our configs take the text's "
     "+0.6; the caption's -0.6 is at least as plausible", ("ch5_duct_square.toml", "beta_w", 0.6)),
    ("Fig. 5.16 caption", "L:W:D = 1:15:1, W/d = 20, N = 14000, nu = 0.06", "1:15:1 gives L/d = 1.3, room for 61 "
     "spheres at nu = 0.06; 15:1:1 (L/d = 300) gives N = 13751 and the text's 'as the length is increased'", "15:1:1 (no sweep)",
     None),
    ("§5.1 / Fig. 5.7", "N = 125000 at nu = 0.15, W/d = 60, L:W:D = 2:1:1", "nu L W D/(pi/6) = 123759 (1 % fewer; "
     "125000 needs W/d = 60.2)", "N from nu and the sizes: 123759", None),
    ("Chapter 5 times", "t = 3.9 ... 225.3 with no unit", "§2 sets d = m = 1 but names no time unit", "sqrt(d/g) "
     "(an assumption: t_end = 250 for the thesis' 225.3)", None),
    ("§2.5 / §3.2", "'run for N*30000 collisions' / 'averaged over at least N*5000 collisions'", "our configs' "
     "comments (every chapter 3-4 config) give the thesis size as collisions_per_particle = 10000",
     "30000 collisions per particle run, >= 5000 averaged (a thesis-size comment; the reduced runs are shorter)",
     ("ch4_wall_en_nu.toml", None, "collisions_per_particle = 10000.0")),
)


def _config_values(path: Path, key: str) -> list:
    """The values a config takes for key: its base value and every value of a [sweep]/[sweep.zip] list."""
    doc = tomllib.loads(path.read_text())
    vals = [doc[key]] if key in doc else []
    sweep = doc.get("sweep", {})
    for table in (sweep, sweep.get("zip", {})):
        if isinstance(table.get(key), list):
            vals += table[key]
    return list(dict.fromkeys(vals))


def config_check(check, configs: Path = CONFIGS) -> tuple[str, bool]:
    """(what the config has, flagged): flagged when the config takes the less plausible value (or holds
    the text); a check without a bad value only reports the config's values."""
    name, key, bad = check
    path = Path(configs) / name
    if not path.exists():
        return f"{name}: missing", False
    if key is None:
        return (f"{name}: comments say '{bad}'", True) if bad in path.read_text() else (f"{name}: —", False)
    vals = _config_values(path, key)
    shown = ", ".join(f"{v:g}" if isinstance(v, (int, float)) else str(v) for v in vals) or "unset"
    flagged = bad is not None and any(isinstance(v, (int, float)) and math.isclose(v, bad) for v in vals)
    return f"{name}: {key} = {shown}", flagged


KN_DEFINITIONS = ("Kn_enskog_mean", "Kn_path", "Kn_path_with_walls", "Kn_peculiar")


def log_misfit(ours, theirs) -> float:
    """Root-mean-square of log(ours/theirs) over the finite pairs: 0 for a perfect match, 0.69 for a
    factor 2 throughout; nan without a finite pair."""
    logs = [math.log(a / b) for a, b in zip(ours, theirs) if a > 0 and b > 0 and math.isfinite(a)]
    return math.sqrt(sum(v * v for v in logs) / len(logs)) if logs else math.nan


def _kn_rows(runs: Path) -> list[str]:
    """Table 3.1's Kn beside Kn_enskog and our measured Kn (ch3_profiles_kn: the thesis' Fig. 3.1 case,
    beta_w = -0.5, nu = 0.01, L/d = 500) at its widths (power_interp in W), and each definition's
    log_misfit against the thesis."""
    pts = [r for r in point_rows(runs / "ch3_profiles_kn") if r["has_summary"]] \
        if (runs / "ch3_profiles_kn" / "index.csv").exists() else []
    lines = ["| Table 3.1 | W/d | thesis Kn | " + " | ".join(KN_DEFINITIONS) + " |", "|---|---|---|" + "---|" * len(KN_DEFINITIONS)]
    cols = {k: [] for k in KN_DEFINITIONS}
    for order, w_l, kn in TABLE_3_1:
        W = w_l * 500.0
        cols["Kn_enskog_mean"].append(kn_enskog(0.01, W))
        for k in KN_DEFINITIONS[1:]:
            cols[k].append(power_interp([r["W_d"] for r in pts], [r.get(k, math.nan) for r in pts], W))
        lines.append(f"| {order} | {W:.4g} | {kn:g} | " + " | ".join(_fmt(cols[k][-1]) for k in KN_DEFINITIONS) + " |")
    thesis = [kn for _, _, kn in TABLE_3_1]
    misfit = {k: log_misfit(cols[k], thesis) for k in KN_DEFINITIONS}
    lines.append("| rms log(ours/thesis) | | | " + " | ".join(_fmt(misfit[k]) for k in KN_DEFINITIONS) + " |")
    good = [k for k in KN_DEFINITIONS if math.isfinite(misfit[k])]
    if len(good) > 1:
        best = min(good, key=misfit.get)
        lines += ["", f"Closest to the thesis' Kn: {best} (rms log ratio {misfit[best]:.2f}, a factor "
                      f"{math.exp(misfit[best]):.2f}); Kn_enskog_mean, the findings' Kn, is off by a factor "
                      f"{math.exp(misfit['Kn_enskog_mean']):.2f}."]
    return lines


def run_errata(runs: Path, configs: Path = CONFIGS) -> Result:
    """Investigation 2: the thesis' contradictions, the value we take for each and the value our configs use."""
    lines = ["Places where the thesis contradicts itself in a way that changes what we compare, the value we take "
             "and why, and what configs/thesis/ uses (**flagged**: the config takes the less plausible value; "
             "the choice is the reader's).", "",
             "| place | the thesis says | against | we take | configs/thesis |", "|---|---|---|---|---|"]
    flagged = []
    for place, says, against, take, check in ERRATA:
        cfg = "—"
        if check:
            cfg, bad = config_check(check, configs)
            if bad:
                flagged.append(place)
                cfg = f"**flagged**: {cfg}"
        lines.append(f"| {place} | {says} | {against} | {take} | {cfg} |")
    lines += ["", "Particle numbers against nu and the sizes (2D: N = nu L W/(pi d^2/4); 3D: nu L W D/(pi d^3/6)):", "",
              "| figure | nu | L/d | W/d | D/d | N stated | N computed | difference |", "|---|---|---|---|---|---|---|---|"]
    for fig, nu, L, W, D, n, calc, rel in caption_rows():
        lines.append(f"| {fig} | {nu:g} | {L:.4g} | {W:.4g} | {D if D else '—'} | {n} | {calc:.0f} | {100 * rel:+.1f} % |")
    lines += ["", "The thesis' Kn (Table 3.1, e_n = 0.99, beta_w = -0.5, nu = 0.01, L/d = 500) against our "
              "definitions; ours from the ch3_profiles_kn points (W/d = 10, 50, 250), interpolated or extrapolated "
              "in log-log through the two widths nearest:", "", *_kn_rows(Path(runs))]
    status = OPEN if flagged else EXPLAINED
    lines += ["", ("**Flagged for a decision:** " + "; ".join(flagged) + ".") if flagged else
              "Every config takes the more plausible value."]
    return Result(status, "\n".join(lines))


# --- 3. coverage of chapters 3-5 --------------------------------------------------------------------
FIGURES = {3: 23, 4: 11, 5: 27}  # the figures of chapters 3, 4 and 5
# every figure of chapters 3-5 that states a result -> the findings (configs/thesis/findings.toml) on it
COVERAGE = {
    "3.1": ("3.1-slip-kn", "3.1-density-centre", "3.1-bimodal-kn"),
    "3.2": ("3.2-roughness-Q", "3.2-Q-kn-rough", "3.2-kn-roughness", "3.2-Q-smooth-shape", "3.2-Q-nu"),
    "3.3": ("3.3-Q-density", "3.2-Q-nu"),
    "3.4": ("3.4-Q-dense", "3.4-Q-low-kn", "3.2-Q-nu"),
    "3.5": ("3.5-no-knudsen-paradox",),
    "3.6": ("3.6-Tmax-en", "3.6-T0-en", "3.6-ymax-en", "3.6-lambda0-en"),
    "3.7": ("3.7-plug-slug-2d",),
    "3.8": ("3.8-Tmax-en", "3.8-T0-en"),
    "3.9": ("3.7-plug-slug-2d",),
    "3.10": ("3.10-Tmax-en", "3.10-T0-en"),
    "3.11": ("3.7-plug-slug-2d",),
    "3.12": ("3.12-peak-roughness", "3.12-peak-rough"),
    "3.13": ("3.13-peak-nu", "3.13-ymax-nu", "3.13-peak-nu0.002", "3.13-peak-nu0.005", "3.13-Tmax-nu"),
    "3.14": ("3.14-slip-en", "3.14-overlap-kn1"),
    "3.15": ("3.15-gauss-elastic", "3.15-alpha-wall"),
    "3.16": ("3.16-skewed",),
    "3.17": ("3.17-alpha-inelastic", "3.17-alpha-wall-inelastic", "3.17-alpha-kn1", "3.17-alpha-kn0.1",
             "3.17-tail-asymmetry", "3.19-alpha-wall-centre"),
    "3.18": ("3.18-kurtosis-kn1", "3.18-kurtosis-kn0.1", "3.18-kurtosis-kn0.01", "3.18-skewness"),
    "3.19": ("3.19-alpha-0.85", "3.19-alpha-kn0.1", "3.19-alpha-kn0.01", "3.19-alpha-wall-centre"),
    "3.20": ("3.20-uy-gauss", "3.20-peak-negative"),
    "3.21": ("3.20-peak-negative",),
    "3.22": ("3.22-kurtosis-rough", "3.22-kurtosis-cross", "3.22-kurtosis-centre-kn0.1"),
    "3.23": ("3.23-bimodal-vdf", "3.23-peak-height-kn", "3.23-bimodal-all-bins"),
    "4.1": ("4.1-kn-en", "4.1-kn-roughness"),
    "4.2": ("4.2-slip-roughness", "4.2-slip-dilute", "4.2-roughness-dense", "4.2-slip-en", "4.2-slip-en-u0",
            "4.2-slip-en-u0-nu0.003", "4.2-slip-en-dense"),
    "4.3": ("4.3-gradient-en", "4.3-gradient-roughness"),
    "4.4": ("4.4-kn-en", "4.4-slip-en"),
    "4.5": ("4.5-alpha-0.99", "4.5-alpha-0.95", "4.5-alpha-0.9", "4.5-merge"),
    "4.6": ("4.6-gradient-kn", "4.6-gradient-kn-low"),
    "4.7": ("4.7-slip-smooth", "4.7-slip-kn-smooth", "4.7-gradient-roughness"),
    "4.8": ("4.8-Tw-roughness", "4.8-Tw-en", "4.8-Tw-en-rise"),
    "4.9": ("4.9-dTw-en-dense", "4.9-dTw-en-dilute", "4.9-dTw-roughness-dense"),
    "4.10": ("4.10-Tw-kn", "4.10-dTw-kn", "4.10-dTw-en"),
    "4.11": ("4.11-Tw-kn-roughness", "4.11-dTw-kn-roughness"),
    "5.1": ("5.1-centre-dense",),
    "5.2": ("5.2-duct-corners",),
    "5.4": ("5.4-vdf-plates",),
    "5.6": ("5.6-vdf-duct",),
    "5.8": ("5.8-plates-double",),
    "5.9": ("5.4-plates-waves",),
    "5.10": ("5.10-plates-symmetric",),
    "5.11": ("5.10-plates-symmetric",),
    "5.12": ("5.10-plates-symmetric",),
    "5.13": ("5.4-plates-asymmetric",),
    "5.14": ("5.14-plates-slug",),
    "5.15": ("5.14-plates-slug",),
    "5.16": ("5.16-multiple-clumps",),
    "5.18": ("5.4-duct-square",),
    "5.19": ("5.4-duct-square",),
    "5.20": ("5.4-duct-square",),
    "5.21": ("5.21-duct-plug",),
    "5.22": ("5.22-duct-symmetric",),
    "5.23": ("5.23-duct-corners",),
    "5.24": ("5.24-duct-asymmetric",),
    "5.25": ("5.4-duct-slug",),
    "5.26": ("5.5-rect-double", "5.26-rect-regions"),
    "5.27": ("5.27-rect-migration",),
}
NO_RESULT = {  # figures of chapters 3-5 that state no result, and what they show
    "5.3": "where the VDF bins of the plates sit (a schematic)",
    "5.5": "where the VDF bins of the duct sit (a schematic)",
    "5.7": "the plates' kinetic energy against time, marking the snapshot times of Figs. 5.8-5.15",
    "5.17": "the duct's kinetic energy against time, marking the snapshot times of Figs. 5.18-5.25",
}


def coverage(findings: list[dict]) -> dict:
    """What COVERAGE and NO_RESULT leave out against the figures of chapters 3-5 and the findings:
    `unlisted` figures (in neither), `missing` (figure, id) pairs (an id with no row), `extra` row ids
    no figure lists (rows added since), and `rows` (id -> finding)."""
    rows = {f["id"]: f for f in findings}
    figures = [f"{ch}.{i}" for ch, n in FIGURES.items() for i in range(1, n + 1)]
    listed = {i for ids in COVERAGE.values() for i in ids}
    return {"unlisted": [f for f in figures if f not in COVERAGE and f not in NO_RESULT],
            "missing": [(fig, i) for fig, ids in COVERAGE.items() for i in ids if i not in rows],
            "extra": [i for i in rows if i not in listed], "rows": rows}


def run_coverage(runs: Path, findings_path: Path = FINDINGS) -> Result:
    """Investigation 3: does every stated result of chapters 3-5 (with a figure) have a findings row?"""

    try:
        cov = coverage(load_findings(findings_path))
    except ConfigError as exc:
        return Result(NOT_RUN, f"No findings to read: {exc}.")
    rows = cov["rows"]
    verdicts = {i: evaluate(f, runs)["verdict"] for i, f in rows.items()}
    lines = [f"The figures of chapters 3-5 (3.1-3.{FIGURES[3]}, 4.1-4.{FIGURES[4]}, 5.1-5.{FIGURES[5]}) against the rows "
             f"of `{findings_path}`: each figure that states a result (in the text of chapters 3-5 or in chapter 6's "
             "summary) is mapped to the rows on it, and a result our sweeps cannot check has a `qualitative` row that "
             "says why. Figures without a result: " + "; ".join(f"{k}: {v}" for k, v in NO_RESULT.items()) + ".", "",
             "| chapter | figures with a result | rows | checked against our sweeps | qualitative | verdicts |",
             "|---|---|---|---|---|---|"]
    for ch in FIGURES:
        ids = sorted({i for fig, v in COVERAGE.items() if fig.startswith(f"{ch}.") for i in v if i in rows})
        qual = sum(rows[i]["check"]["kind"] == "qualitative" for i in ids)
        counts = {}
        for i in ids:
            counts[verdicts[i]] = counts.get(verdicts[i], 0) + 1
        n_fig = sum(fig.startswith(f"{ch}.") for fig in COVERAGE)
        lines.append(f"| {ch} | {n_fig} | {len(ids)} | {len(ids) - qual} | {qual} | "
                     + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) + " |")
    problems = []
    if cov["unlisted"]:
        problems.append("figures neither covered nor listed as without a result: " + ", ".join(cov["unlisted"]))
    if cov["missing"]:
        problems.append("rows the coverage names but the findings lack: "
                        + ", ".join(f"{i} (Fig. {fig})" for fig, i in cov["missing"]))
    if cov["extra"]:
        lines += ["", "Rows no figure of the coverage list names (added since; they are in the table above): "
                  + ", ".join(cov["extra"]) + "."]
    if problems:
        return Result(OPEN, "\n".join(lines + ["", "**Not covered:** " + "; ".join(problems) + "."]))
    return Result(EXPLAINED, "\n".join(lines + ["", "Every figure with a result has its rows."]))
