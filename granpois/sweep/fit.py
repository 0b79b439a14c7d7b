"""`granpois fit`: power laws y = A x^alpha across the points of a sweep (thesis ch. 4: U_w ~ Kn^alpha,
dU_w/dy ~ Kn^alpha_bar), by weighted least squares in log-log (granpois.analysis.stats.power_law).

Reads each point's swept values (index.csv) and its summary.toml numbers (the names of `collect`:
`Q`, `Kn_enskog_mean`, `y_walls.U_w`, ...); y's error is the column `<y>_err` when the summary has it.
Writes fit_<y>_vs_<x>.csv (one row per group of --by values) and fit_<y>_vs_<x>.toml (the same with
the command, the points used and those left out, and why).
"""

from __future__ import annotations

import math
from pathlib import Path

from ..analysis import output, stats
from ..config import tomllib
from ..errors import ConfigError
from ..io.files import atomic_write_text
from .collect import flatten_summary
from .expand import read_sweep_dir


def _number(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return text


def point_rows(sweep_dir: str | Path) -> list[dict]:
    """One dict per point, in index order: index, name, has_summary (a readable summary.toml), the
    swept values (numbers where they parse) and every number of the point's summary.toml
    (flatten_summary; none if it has no summary yet)."""
    sweep_dir = Path(sweep_dir)
    doc, rows = read_sweep_dir(sweep_dir)
    out = []
    for row in rows:
        values = {"index": int(row["index"]), "name": row["name"], "has_summary": False}
        values.update({k: _number(row.get(k)) for k in doc.get("keys", [])})
        path = sweep_dir / row["name"] / "summary.toml"
        if path.exists():
            try:
                values.update(flatten_summary(tomllib.loads(path.read_text())), has_summary=True)
            except tomllib.TOMLDecodeError:
                pass
        out.append(values)
    return out


def _usable(row: dict, key: str):
    v = row.get(key)
    return v if isinstance(v, (int, float)) and math.isfinite(v) and v > 0 else None


def fit_rows(rows: list[dict], y: str, x: str, by: tuple = (), x_range: tuple | None = None) -> list[dict]:
    """Power-law fits of y against x over `rows` (point_rows), one per distinct combination of the `by`
    keys, on the points with lo <= x <= hi (x_range) and x, y > 0. Each result: the by values, A, A_err,
    alpha, alpha_err, chi2_dof, n, weighted (y had errors), used and skipped (point names, with why).
    ConfigError when no row has y or x at all."""
    if not any(y in r for r in rows):
        raise ConfigError(f"--y {y!r}: no point has it (allowed: a swept key or a summary.toml number, e.g. Q, "
                          "y_walls.U_w; points without summary.toml have none yet)")
    if not any(x in r for r in rows):
        raise ConfigError(f"--x {x!r}: no point has it (a swept key or a summary.toml number, e.g. Kn_enskog_mean)")
    groups: dict = {}
    for r in rows:
        groups.setdefault(tuple(r.get(k) for k in by), []).append(r)
    results = []
    for key, members in groups.items():
        used, skipped = [], []
        for r in members:
            xv, yv = _usable(r, x), _usable(r, y)
            if xv is None or yv is None:
                skipped.append(f"{r['name']}: " + ("no summary yet" if not r["has_summary"] else
                                                   f"{x} = {r.get(x)}, {y} = {r.get(y)} (need both > 0)"))
            elif x_range and not x_range[0] <= xv <= x_range[1]:
                skipped.append(f"{r['name']}: {x} = {xv:.4g} outside {x_range[0]:g} .. {x_range[1]:g}")
            else:
                used.append(r)
        res = {**dict(zip(by, key)), "n": len(used), "A": math.nan, "A_err": math.nan, "alpha": math.nan,
               "alpha_err": math.nan, "chi2_dof": math.nan, "weighted": False}
        errs = [r.get(y + "_err") for r in used]
        weighted = bool(used) and all(isinstance(e, (int, float)) and math.isfinite(e) and e > 0 for e in errs)
        if len(used) >= 2:
            fit = stats.power_law([r[x] for r in used], [r[y] for r in used], errs if weighted else None)
            res.update(A=fit.A, A_err=fit.A_err, alpha=fit.alpha, alpha_err=fit.alpha_err, chi2_dof=fit.chi2_dof,
                       weighted=weighted)
        res["used"] = [r["name"] for r in used]
        res["skipped"] = skipped
        results.append(res)
    return results


def file_stem(y: str, x: str) -> str:
    return f"fit_{y}_vs_{x}".replace("/", "_")


def write_fit(sweep_dir: str | Path, results: list[dict], y: str, x: str, by: tuple, command: str,
              out_dir: str | Path | None = None) -> list[Path]:
    """fit_<y>_vs_<x>.csv and .toml into out_dir (default: the sweep directory); returns the paths."""
    out_dir = Path(out_dir) if out_dir else Path(sweep_dir)
    stem = file_stem(y, x)
    cols = [*by, "A", "A_err", "alpha", "alpha_err", "chi2_dof", "n", "weighted"]
    comments = [f"granpois fit of {sweep_dir}: {y} = A {x}^alpha, weighted least squares in log-log "
                "(sigma_log = sigma/y); errors: standard errors; see " + stem + ".toml"]
    csv = output.csv_text(comments, cols, ([r[c] if c != "weighted" else int(r[c]) for c in cols] for r in results))
    doc = {"granpois_fit": {"command": command, "sweep_dir": str(sweep_dir), "written": output.now(),
                            "y": y, "x": x, "by": list(by), "model": f"{y} = A {x}^alpha",
                            "outputs": [stem + ".csv", stem + ".toml"]},
           "fit": [{k: v for k, v in r.items()} for r in results]}
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in ((stem + ".csv", csv), (stem + ".toml", output.toml_text(doc))):
        atomic_write_text(out_dir / name, text)
        paths.append(out_dir / name)
    return paths
