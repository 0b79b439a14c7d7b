"""A summary quantity against a swept key over the runs of a sweep directory (thesis Figs. 3.2-3.4: Q against
Kn, one line per beta_w; Fig. 3.6: T_max/T_0 against e_n).

A sweep directory is any directory with run directories below it (up to three levels down; each holds
its resolved config.toml, and summary.toml once `granpois bin` has run in it). A key is looked up
first among the run's config keys (e_n, beta_w, W_d, nu, ...), then in its summary.toml: a dotted
path (`flow.Q`, `walls.y_low.T_w`), a name that is unique in it (`Q`, `Kn_enskog_centre`, `U_0`), a
name in the first of the sections [flow], [centre], [mean_free_path], [walls.y_walls] that has it,
the mean of the two y walls' values ([walls.y_low] and [walls.y_high]: `T_max_over_T0`, `y_max`, whose
error bar then treats the two walls as independent), or an alias (ALIASES). `<key>_err`, when the
summary has it, gives the error bar. Runs without the key (no summary.toml yet) are left out and listed.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np

from ._common import figure, minor, read_toml

PREFERRED = ("flow", "centre", "mean_free_path", "walls.y_walls")
ALIASES = {
    "Kn": "mean_free_path.Kn_enskog_mean",  # lambda of kinetic theory at the box's mean nu, over W
    "T_max/T_0": "T_max_over_T0",  # bimodality, thesis Fig. 3.6: the mean over the two walls
    "Tmax_T0": "T_max_over_T0",
    "y_max/lambda_0": "y_max_over_lambda0",
}
SYMBOL = {
    "Kn": r"Kn $= \lambda/W$ (Enskog, mean $\nu$)", "Q": r"$Q$ (eq. 3.3)", "e_n": r"$e_n$", "e_w": r"$e_w$",
    "beta_w": r"$\beta_w$", "beta_w_span": r"$\beta_{w,\rm span}$", "nu": r"$\nu$", "W_d": r"$W/d$",
    "L_W": r"$L/W$", "D_W": r"$D/W$", "g": r"$g$", "t_c": r"$t_c$", "T0": r"$T_0$ (initial)",
    "T_max/T_0": r"$T_{\max}/T_0$", "Tmax_T0": r"$T_{\max}/T_0$", "T_max_over_T0": r"$T_{\max}/T_0$",
    "U_0": r"$U_0/\sqrt{gd}$", "T_0": r"$T_0/(gd)$ (centre)", "nu_0": r"$\nu_0$", "U_w": r"$U_w/\sqrt{gd}$",
    "T_w": r"$T_w/(gd)$", "Kn_enskog_centre": r"Kn$_0$ (Enskog, centre $\nu_0$)", "Kn_peculiar": r"Kn (measured)",
    "y_max/lambda_0": r"$y_{\max}/\lambda_0$", "y_max_over_lambda0": r"$y_{\max}/\lambda_0$",
}


@dataclasses.dataclass
class Point:
    """One run of a sweep: its directory, config keys and flattened summary (None before bin)."""

    dir: Path
    config: dict
    summary: dict | None


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out[key] = float(v)
    return out


def points(sweep_dir: Path) -> list:
    """The run directories below sweep_dir (up to three levels), sorted by path."""
    sweep_dir = Path(sweep_dir)
    found = sorted({p.parent for depth in ("*/", "*/*/", "*/*/*/") for p in sweep_dir.glob(depth + "config.toml")})
    out = []
    for d in found:
        config = read_toml(d / "config.toml")
        if config is None:
            continue
        summary = read_toml(d / "summary.toml")
        out.append(Point(d, config, _flatten(summary) if summary else None))
    return out


def _summary_value(flat: dict, key: str) -> tuple | None:
    """(value, error) of a summary key by the rules of the module docstring, or None."""
    key = ALIASES.get(key, key)
    found = key if key in flat else None
    leaves = [k for k in flat if k.rsplit(".", 1)[-1] == key]
    if found is None and len(leaves) == 1:
        found = leaves[0]
    for section in PREFERRED:
        if found is None and f"{section}.{key}" in flat:
            found = f"{section}.{key}"
    if found is not None:
        return flat[found], flat.get(found + "_err", np.nan)
    walls = [f"walls.y_low.{key}", f"walls.y_high.{key}"]
    if all(k in flat for k in walls):
        errs = [flat.get(k + "_err", np.nan) for k in walls]
        return 0.5 * (flat[walls[0]] + flat[walls[1]]), 0.5 * float(np.hypot(*errs))
    return None


def value(point: Point, key: str) -> tuple | None:
    """(value, error or nan) of `key` for one run, or None if it has no such key (yet)."""
    if key in point.config and isinstance(point.config[key], (int, float)) and not isinstance(point.config[key], bool):
        return float(point.config[key]), np.nan
    if point.summary is None:
        return None
    return _summary_value(point.summary, key)


def known_keys(pts: list) -> list:
    keys = set()
    for p in pts:
        keys |= {k for k, v in p.config.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
        if p.summary:
            keys |= {k.rsplit(".", 1)[-1] for k in p.summary if not k.endswith("_err")}
    return sorted(keys | set(ALIASES))


def _safe(key: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", key)


def _label(key: str) -> str:
    return SYMBOL.get(key, SYMBOL.get(key.rsplit(".", 1)[-1], key.replace("_", r"\_")))


def draw(sweep_dir: Path, x: str, y: str, by: str | None = None, logx: bool | None = None,
         logy: bool = False) -> tuple:
    """sweep_<y>_vs_<x>[_by_<by>].png in sweep_dir; returns (path, notes). ConfigError for unknown keys."""
    from ..errors import ConfigError

    sweep_dir = Path(sweep_dir)
    pts = points(sweep_dir)
    if not pts:
        raise ConfigError(f"{sweep_dir}: no run directories (with config.toml) below it")
    rows, notes = [], []
    for key in [k for k in (x, y, by) if k]:
        if all(value(p, key) is None for p in pts):
            hint = "; no run has a summary.toml yet: run `granpois bin` in each" if all(p.summary is None for p in pts) else ""
            raise ConfigError(f"--x/--y/--by {key!r}: not a config key or summary quantity of the runs in {sweep_dir}"
                              f"{hint}; known: {', '.join(known_keys(pts))}")
    for p in pts:
        vals = [value(p, k) if k else (0.0, np.nan) for k in (x, y, by)]
        if any(v is None for v in vals):
            notes.append(f"{p.dir.relative_to(sweep_dir)}: left out (no {'summary.toml' if p.summary is None else 'value'};"
                         " run `granpois bin` in it)")
            continue
        rows.append((*vals[0], *vals[1], vals[2][0]))
    if not rows:
        raise ConfigError(f"{sweep_dir}: no run has both {x!r} and {y!r}")
    data = np.array(rows, dtype=np.float64)  # x, x_err, y, y_err, by
    name = f"sweep_{_safe(y)}_vs_{_safe(x)}" + (f"_by_{_safe(by)}" if by else "") + ".png"
    out = sweep_dir / name
    if logx is None:
        xs = data[:, 0]
        logx = bool((xs > 0).all() and xs.max() / xs.min() > 20.0)
    with figure(out, "sweep") as fig:
        ax = fig.subplots()
        groups = np.unique(data[:, 4]) if by else [0.0]
        markers = "osD^v<>ph*"
        for k, g in enumerate(groups):
            sel = data[:, 4] == g
            d = data[sel][np.argsort(data[sel][:, 0], kind="stable")]
            xerr = np.where(np.isfinite(d[:, 1]), d[:, 1], 0.0)
            yerr = np.where(np.isfinite(d[:, 3]), d[:, 3], 0.0)
            label = f"{_label(by)} = {g:g}" if by else None
            ax.errorbar(d[:, 0], d[:, 2], yerr=yerr, xerr=xerr if xerr.any() else None, fmt=markers[k % 10] + "-",
                        ms=4, mfc="none", color=f"C{k}", label=label)
        if logx:
            ax.set_xscale("log")
        if logy:
            ax.set_yscale("log")
        ax.set_xlabel(_label(x))
        ax.set_ylabel(_label(y))
        minor(ax)
        if by:
            ax.legend(loc="best")
        ax.set_title(f"{sweep_dir.name}: {len(rows)} runs")
    return out, notes
