"""The thesis' findings (configs/thesis/findings.toml) checked against the sweep points that are done.

Per finding: our number with its standard error from the points' summary.toml (granpois bin),
vdf_tails.csv / vdf_moments.csv / vdf_summary.toml (granpois vdf) or spectrum_summary.toml (granpois
spectrum), and a verdict: agrees, differs, not comparable (our points do not span what the claim needs,
or the difference is within the errors), not yet run (no results).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ..analysis import stats
from ..config import tomllib
from ..errors import ConfigError
from ..sweep.fit import fit_rows, point_rows

FINDINGS = Path("configs/thesis/findings.toml")
RUNS = Path("runs/thesis")
SIGMAS = 2.0  # a difference counts when it exceeds this many standard errors (plus the finding's tol)
NOT_RUN = "not yet run"
KN = "Kn_enskog_mean"


def load_findings(path: Path = FINDINGS) -> list[dict]:
    """The [[finding]] tables of a findings file; ConfigError naming the file and the entry if one lacks
    a key or has an unknown check kind."""
    try:
        doc = tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read the findings ({exc})") from None
    out = doc.get("finding", [])
    for i, f in enumerate(out):
        missing = [k for k in ("id", "section", "figure", "sweep", "parameters", "claim", "check") if k not in f]
        if missing:
            raise ConfigError(f"{path}: finding {i + 1} ({f.get('id', '?')}) lacks {', '.join(missing)}")
        if f["check"].get("kind") not in CHECKS:
            raise ConfigError(f"{path}: finding {f['id']}: check kind {f['check'].get('kind')!r}; allowed: "
                              + ", ".join(CHECKS))
        if f["check"]["kind"] == "qualitative" and not str(f["check"].get("reason", "")).strip():
            raise ConfigError(f"{path}: finding {f['id']}: a qualitative check needs a reason (why our sweeps cannot check it)")
    return out


def matches(row: dict, where: dict) -> bool:
    """Does a point (point_rows row) have every value of `where` (numbers equal to 1e-9 relative)?"""
    for key, want in (where or {}).items():
        have = row.get(key)
        if isinstance(want, (int, float)) and isinstance(have, (int, float)):
            if not math.isclose(have, want, rel_tol=1e-9, abs_tol=1e-12):
                return False
        elif str(have) != str(want):
            return False
    return True


def _with(rows, key):
    return [r for r in rows if isinstance(r.get(key), (int, float)) and math.isfinite(r[key])]


def pooled(pairs) -> tuple:
    """Mean of (value, error) pairs and its standard error (the errors combined as independent)."""
    return (float(np.mean([v for v, _ in pairs])),
            float(math.sqrt(sum(e * e for _, e in pairs)) / len(pairs)))


def _mean(rows, y):
    """Mean of y over rows (point_rows) and its standard error, from y and y_err."""
    return pooled([(r[y], r.get(y + "_err", math.nan)) for r in rows])


def _signed(diff, err, expect_positive: bool, tol: float = 0.0):
    """Verdict of a signed difference expected positive (or negative)."""
    if not math.isfinite(err):
        return "not comparable", "no error bar"
    if abs(diff) <= SIGMAS * err + tol:
        return "not comparable", f"the difference is within {SIGMAS:g} standard errors at this size"
    return ("agrees", "") if (diff > 0) == expect_positive else ("differs", "the opposite sign, beyond the errors")


def _kn_scope(check, rows):
    """None, or why the points do not reach the Kn the claim is about (kn_max / kn_min)."""
    kns = [r[KN] for r in _with(rows, KN)]
    if not kns:
        return None
    if "kn_max" in check and min(kns) > check["kn_max"]:
        return f"the claim is about Kn <= {check['kn_max']:g}; our smallest Kn here is {min(kns):.3g} (a reduced size)"
    if "kn_min" in check and max(kns) < check["kn_min"]:
        return f"the claim is about Kn >= {check['kn_min']:g}; our largest Kn here is {max(kns):.3g}"
    return None


def _fmt(v, e=None):
    if v is None or not math.isfinite(v):
        return "nan"
    return f"{v:.4g} ± {e:.2g}" if e is not None and math.isfinite(e) else f"{v:.4g}"


# --- the checks: (finding's check, point rows, sweep dir) -> (ours, verdict, why) -------------------
def check_compare(c, rows, sweep_dir):
    a, b = _with([r for r in rows if matches(r, c["a"])], c["y"]), _with([r for r in rows if matches(r, c["b"])], c["y"])
    if not a or not b:
        return "", NOT_RUN, f"no results at {c['a'] if not a else c['b']}"
    (ma, ea), (mb, eb) = _mean(a, c["y"]), _mean(b, c["y"])
    verdict, why = _signed(ma - mb, math.hypot(ea, eb), c.get("expect", ">") == ">")
    return f"{c['y']}: {_fmt(ma, ea)} vs {_fmt(mb, eb)}", verdict, why


def _in_range(rows, c):
    lo, hi = c.get("range", (-math.inf, math.inf))
    return [r for r in rows if lo <= r[c["x"]] <= hi]


def check_trend(c, rows, sweep_dir):
    pts = _in_range(_with(_with([r for r in rows if matches(r, c.get("where"))], c["y"]), c["x"]), c)
    if len(pts) < 2:
        return "", NOT_RUN if len(pts) == 0 else "not comparable", f"{len(pts)} point(s) with results; need >= 2"
    x = np.array([math.log10(r[c["x"]]) if c.get("log") else r[c["x"]] for r in pts])
    y = np.array([abs(r[c["y"]]) if c.get("abs") else r[c["y"]] for r in pts])
    err = np.array([r.get(c["y"] + "_err", math.nan) for r in pts])
    sigma = err if np.all(np.isfinite(err) & (err > 0)) else None
    coef, cov = stats.polyfit(x, y, 1, sigma=sigma if sigma is not None else np.ones_like(y), cov=True)
    slope = float(coef[0])
    se = math.sqrt(cov[0, 0]) if sigma is not None else math.nan
    verdict, why = _signed(slope, se, c.get("expect") == "increasing")
    per = "log10 " + c["x"] if c.get("log") else c["x"]
    of = f"|{c['y']}|" if c.get("abs") else c["y"]
    return f"d {of} / d {per} = {_fmt(slope, se)} ({len(pts)} points)", verdict, why


def check_power_law(c, rows, sweep_dir):
    pts = [r for r in rows if matches(r, c.get("where"))]
    if not _with(pts, c["y"]):
        return "", NOT_RUN, "no results"
    res = fit_rows(pts, c["y"], c["x"], (), tuple(c["range"]) if "range" in c else None)[0]
    if res["n"] < 3:
        return (f"{res['n']} point(s) in Kn {c.get('range')}", "not comparable",
                "need >= 3 points in the range for an exponent and its chi^2")
    diff = res["alpha"] - c["value"]
    ok = abs(diff) <= SIGMAS * res["alpha_err"] + c.get("tol", 0.0)
    ours = f"alpha = {_fmt(res['alpha'], res['alpha_err'])}, chi2/dof = {res['chi2_dof']:.3g} ({res['n']} points)"
    return ours, "agrees" if ok else "differs", "" if ok else f"{abs(diff) / res['alpha_err']:.1f} standard errors apart"


def _value_verdict(v, e, c):
    if not math.isfinite(v):
        return "not comparable", "not estimated"
    tol = c.get("tol", 0.0)
    ok = abs(v - c["value"]) <= SIGMAS * (e if math.isfinite(e) else 0.0) + tol
    return ("agrees", "") if ok else ("differs", f"|ours - thesis| > {SIGMAS:g} errors + {tol:g}")


def check_value(c, rows, sweep_dir):
    pts = _with([r for r in rows if matches(r, c.get("where"))], c["y"])
    if not pts:
        return "", NOT_RUN, "no results"
    v, e = _mean(pts, c["y"])
    verdict, why = _value_verdict(v, e, c)
    return f"{c['y']} = {_fmt(v, e)}", verdict, why


def read_rows(path) -> list[dict]:
    """The rows of a granpois CSV (`#` comment lines, then a header row) as dicts of strings."""
    with open(path) as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def _vdf_points(c, rows, sweep_dir, name):
    return [sweep_dir / r["name"] for r in rows if matches(r, c.get("where")) and (sweep_dir / r["name"] / name).exists()]


def check_vdf_alpha(c, rows, sweep_dir):
    dirs = _vdf_points(c, rows, sweep_dir, "vdf_tails.csv")
    if not dirs:
        return "", NOT_RUN, "no vdf_tails.csv"
    vals = [(float(t["alpha"]), float(t["alpha_err"])) for d in dirs for t in read_rows(d / "vdf_tails.csv")
            if t["bin"] == c["bin"] and t["component"] == c["component"] and t["side"] == c["side"]
            and t["method"] == "double_log" and t["status"] == "fitted"]
    if not vals:
        return "", "not comparable", f"no fitted {c['side']} tail of u_{c['component']} in the {c['bin']} bin"
    return _pooled_row("alpha", vals, c)


def vdf_bin_row(point_dir: Path, component: str, which: str) -> dict:
    """The vdf_moments.csv row (strings) of a point's wall bin (the smallest y) or centre bin (the bin
    centre nearest the median y: bins are symmetric about the channel's centre) for one component."""
    m = [r for r in read_rows(Path(point_dir) / "vdf_moments.csv") if r["component"] == component]
    ys = np.array([float(r["y"]) for r in m])
    return m[int(np.argmin(ys))] if which == "wall" else m[int(np.argmin(np.abs(ys - np.median(ys))))]


def check_vdf_kurtosis(c, rows, sweep_dir):
    dirs = _vdf_points(c, rows, sweep_dir, "vdf_moments.csv")
    if not dirs:
        return "", NOT_RUN, "no vdf_moments.csv"
    vals = []
    for d in dirs:
        row = vdf_bin_row(d, c["component"], c["bin"])
        vals.append((float(row["kurtosis"]), float(row["kurtosis_err"])))
    return _pooled_row("kurtosis", vals, c)


def _pooled_row(name, vals, c):
    """(ours, verdict, why) for the points' (value, error) pairs pooled into one value."""
    v, e = pooled(vals)
    verdict, why = _value_verdict(v, e, c)
    return f"{name} = {_fmt(v, e)}", verdict, why


def check_vdf_bimodal(c, rows, sweep_dir):
    dirs = _vdf_points(c, rows, sweep_dir, "vdf_summary.toml")
    if not dirs:
        return "", NOT_RUN, "no vdf_summary.toml"
    kinds = [tomllib.loads((d / "vdf_summary.toml").read_text()).get("peaks", {}).get("wall", {})
             .get(c["component"], {}).get("kind", "not estimated") for d in dirs]
    ok = all(k == "bimodal" for k in kinds)
    return ", ".join(kinds), "agrees" if ok else "differs", "" if ok else "not bimodal at the 5-sigma dip criterion"


def check_label(c, rows, sweep_dir):
    counts, n = {}, 0
    for r in rows:
        if not matches(r, c.get("where")):
            continue
        path = sweep_dir / r["name"] / "spectrum_summary.toml"
        if path.exists():
            n += 1
            for k, v in tomllib.loads(path.read_text()).get("label_counts", {}).items():
                counts[k] = counts.get(k, 0) + v
    if not n:
        return "", NOT_RUN, "no spectrum_summary.toml"
    total = sum(counts.values())
    got = counts.get(c["label"], 0)
    seen = ", ".join(f"{k} {v}" for k, v in sorted(counts.items(), key=lambda kv: -kv[1]) if v)
    return (f"{got} of {total} frames ({seen})", "agrees" if got else "differs",
            "" if got else f"no frame labelled {c['label']} (labels are a heuristic reading of the modes)")


def profile_across(path: Path, y: str, across: str) -> tuple:
    """(positions, values, errors) of column `y` of a fields.csv against the column `across`, averaged
    over the other binned axes (the errors combined as independent)."""
    groups: dict = {}
    for row in read_rows(path):
        groups.setdefault(float(row[across]), []).append((float(row[y]), float(row.get(y + "_err", "nan"))))
    pos = np.array(sorted(groups))
    vals = np.array([np.mean([v for v, _ in groups[p]]) for p in pos])
    errs = np.array([math.sqrt(sum(e * e for _, e in groups[p])) / len(groups[p]) for p in pos])
    return pos, vals, errs


def twin_peaks(pos, vals, errs) -> dict:
    """The maximum of each half of a profile across a channel, its distance from its wall (the profile's
    ends are one half-bin from the walls), and the centre's value (the middle bin or two): `symmetric`
    when the two distances differ by at most one bin, `dip` when both peaks exceed the centre by more
    than SIGMAS standard errors."""
    n = len(pos)
    half_bin = 0.5 * (pos[1] - pos[0])
    lo, hi = slice(0, n // 2), slice((n + 1) // 2, n)
    i_lo = int(np.argmax(vals[lo]))
    i_hi = (n + 1) // 2 + int(np.argmax(vals[hi]))
    mid = [n // 2] if n % 2 else [n // 2 - 1, n // 2]
    centre = float(np.mean(vals[mid]))
    centre_err = float(math.sqrt(np.sum(errs[mid] ** 2)) / len(mid))
    d_lo = pos[i_lo] - (pos[0] - half_bin)
    d_hi = (pos[-1] + half_bin) - pos[i_hi]
    excess = [(vals[i] - centre) / math.hypot(errs[i], centre_err) for i in (i_lo, i_hi)]
    return {"d_low": float(d_lo), "d_high": float(d_hi), "peaks": (float(vals[i_lo]), float(vals[i_hi])),
            "centre": centre, "centre_err": centre_err, "symmetric": abs(d_lo - d_hi) <= 2 * half_bin + 1e-9,
            "dip": min(excess) > SIGMAS}


def check_twin_peaks(c, rows, sweep_dir):
    dirs = _vdf_points(c, rows, sweep_dir, "fields.csv")
    if not dirs:
        return "", NOT_RUN, "no fields.csv"
    res = [twin_peaks(*profile_across(d / "fields.csv", c["y"], c["across"])) for d in dirs]
    ours = "; ".join(f"{c['y']} peaks {r['peaks'][0]:.4g} and {r['peaks'][1]:.4g} at {r['d_low']:.3g} and "
                     f"{r['d_high']:.3g} d from the walls, centre {_fmt(r['centre'], r['centre_err'])}" for r in res)
    ok = all(r["symmetric"] and r["dip"] for r in res)
    why = "" if ok else "no two peaks equidistant from the centre with a dip between them beyond the errors"
    return ours, "agrees" if ok else "differs", why


def middle(values):
    """The one or two middle values of a sorted grid axis (a list or an array)."""
    n = len(values)
    return values[n // 2:n // 2 + 1] if n % 2 else values[n // 2 - 1:n // 2 + 1]


def corner_and_centre(path: Path, y: str) -> dict:
    """Column `y` of a duct's fields.csv (a y-z grid) in its four corner bins (the bins at both walls of
    both axes) and at its centre (the middle bin or two of each axis), each averaged and its error
    combined as independent, and the bins' width along y (the first bin starts at the wall):
    {"corner": (value, error), "centre": (value, error), "width": w}."""
    cells = {(float(r["y"]), float(r["z"])): (float(r[y]), float(r.get(y + "_err", "nan"))) for r in read_rows(path)}
    ys, zs = sorted({k[0] for k in cells}), sorted({k[1] for k in cells})

    def mean(keys):
        vals = [cells[k] for k in keys]
        return (float(np.mean([v for v, _ in vals])), math.sqrt(sum(e * e for _, e in vals)) / len(vals))

    return {"corner": mean([(a, b) for a in (ys[0], ys[-1]) for b in (zs[0], zs[-1])]),
            "centre": mean([(a, b) for a in middle(ys) for b in middle(zs)]), "width": 2 * ys[0]}


def check_corner(c, rows, sweep_dir):
    """A duct's corner value of `y` (fields.csv) at the points `a` against the corners at `b`, or against
    the centre of the same points (`against = "centre"`): expect ">" or "<" beyond the errors, or "="
    (within SIGMAS errors + `tol`)."""
    def at(where, region):
        dirs = _vdf_points({"where": where}, rows, sweep_dir, "fields.csv")
        return pooled([corner_and_centre(d / "fields.csv", c["y"])[region] for d in dirs]) if dirs else None

    a = at(c["a"], "corner")
    b = at(c["a"], "centre") if c.get("against") == "centre" else at(c["b"], "corner")
    if a is None or b is None:
        return "", NOT_RUN, "no fields.csv"
    other = f"centre at {c['a']}" if c.get("against") == "centre" else f"corners at {c['b']}"
    ours = f"{c['y']} in the corners at {c['a']}: {_fmt(*a)} vs {other}: {_fmt(*b)}"
    diff, err = a[0] - b[0], math.hypot(a[1], b[1])
    if c.get("expect", ">") == "=":
        ok = abs(diff) <= SIGMAS * err + c.get("tol", 0.0)
        return ours, "agrees" if ok else "differs", "" if ok else f"|difference| > {SIGMAS:g} errors + {c.get('tol', 0.0):g}"
    return (ours, *_signed(diff, err, c.get("expect", ">") == ">"))


def check_qualitative(c, rows, sweep_dir):
    """A claim our sweeps cannot check (a shape, an equality, parameters no sweep has): why, from the row."""
    return "", "not comparable", c["reason"]


CHECKS = {"compare": check_compare, "trend": check_trend, "power_law": check_power_law, "value": check_value,
          "vdf_alpha": check_vdf_alpha, "vdf_kurtosis": check_vdf_kurtosis, "vdf_bimodal": check_vdf_bimodal,
          "label": check_label, "twin_peaks": check_twin_peaks, "corner": check_corner,
          "qualitative": check_qualitative}


def evaluate(finding: dict, runs: Path = RUNS) -> dict:
    """The finding with `ours`, `verdict`, `why` and `points` (done / all of its sweep) added."""
    sweep_dir = Path(runs) / finding["sweep"]
    out = dict(finding)
    if finding["check"]["kind"] == "qualitative":  # reads no points
        ours, verdict, why = check_qualitative(finding["check"], [], sweep_dir)
        return {**out, "ours": ours, "verdict": verdict, "why": why, "points": "—"}
    if not (sweep_dir / "index.csv").exists():
        return {**out, "ours": "", "verdict": NOT_RUN, "why": f"{sweep_dir} not expanded", "points": "0/0"}
    rows = point_rows(sweep_dir)
    have = sum(1 for r in rows if r["has_summary"])
    c = finding["check"]
    ours, verdict, why = CHECKS[c["kind"]](c, rows, sweep_dir)
    scope = _kn_scope(c, [r for r in rows if matches(r, c.get("where"))])
    if scope and verdict != NOT_RUN:
        verdict, why = "not comparable", scope + (f"; {why}" if why else "")
    warned = sum(1 for r in rows if r.get("bin_warnings", 0))
    if warned and verdict != NOT_RUN:
        why = (f"{why}; " if why else "") + (f"{warned} of {have} points' bin warns (e.g. a window short against the "
                                             "mean flow's correlation time: error bars may be underestimates)")
    return {**out, "ours": ours, "verdict": verdict, "why": why, "points": f"{have}/{len(rows)}"}
