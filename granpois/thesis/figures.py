"""Our figure for each figure family of the thesis, drawn as the thesis draws it (same axes and
normalisations), from the sweeps runs/thesis/<sweep>/ (`make thesis`), for docs/THESIS.md's "Figures".

A family (`Family`) names the thesis' figures, the sweeps it reads, what is plotted, a pure `data(runs)`
that returns the plotted numbers (None when its sweeps have no results yet) and `draw(data, out_dir)`
that writes the PNGs and returns their paths. The data functions read the per-point tables granpois
writes: summary.toml through granpois.sweep.fit.point_rows, fields.csv (granpois bin; the profiles are
already smoothed by bin's --smooth, eq. 3.4), vdf_<bin>.csv / vdf_tails.csv / vdf_moments.csv /
vdf_summary.toml (granpois vdf), energy.csv and spectrum_labels.csv (granpois spectrum), and for the
iso-surfaces one frame of run.h5 (granpois.analysis.isosurface). matplotlib (extra `plot`) and
scikit-image (extra `thesis`) are imported only when a figure is drawn.

Normalisations (the thesis'): T/T_0, U/U_0 with T_0, U_0 the centreline values of bin; lambda_0 the
Enskog mean free path at the centreline volume fraction (summary's lambda_enskog_centre); Kn =
Kn_enskog_mean = lambda_Enskog/W at the mean volume fraction; c_i = u_i/sigma_i for the distributions.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import sys
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import GranpoisError
from ..io.files import replacing
from ..plots._common import errorbar, figure, read_csv, read_toml
from ..sweep.fit import fit_rows, point_rows
from ..plots.fields import centre_line
from .findings import KN, NOT_RUN, middle, pooled

DPI = 100
DRAWN = "drawn"
FAILED = "not drawn"
KN_LABEL = r"Kn $=\lambda/W$"
Y_W = r"$y/W$"
Y_LAMBDA = r"$(y - W/2)/\lambda_0$"
# the thesis' colours in Fig. 3.14: e_n = 0.99 red, 0.9 black, 0.85 blue
EN_COLOURS = {0.99: "red", 0.9: "black", 0.85: "blue"}
MARKERS = "os^Dv<>ph*"
PALETTE = 64  # colours of the written PNGs
FEW = 25  # a profile with at most this many points is drawn as markers with error bars
LINE_COLOURS = ("C0", "C1", "C3", "C4", "C5", "C6", "C7", "C8", "C9")  # no green: the Gaussian is green
ISO_CELL = 4.0  # cell width (d) of the density field for the iso-surfaces


@dataclasses.dataclass(frozen=True)
class Family:
    """One family of thesis figures: `id` (file stem prefix), the thesis' figure numbers, a title, what
    is plotted (axes, normalisation, parameters), the sweeps read, `data(runs) -> object | None` and
    `draw(data, out_dir) -> [png paths]`."""
    id: str
    figures: str
    title: str
    plotted: str
    sweeps: tuple
    data: Callable
    draw: Callable


@dataclasses.dataclass
class Drawn:
    """What became of a family: status DRAWN, NOT_RUN (no results) or FAILED, its PNGs, and a note."""
    family: Family
    status: str
    paths: list
    note: str = ""


# --- reading the sweeps ---------------------------------------------------------------------------
def done_rows(runs: Path, sweep: str) -> tuple[Path, list]:
    """The sweep directory and its points with a summary.toml (point_rows), [] if not expanded."""
    d = Path(runs) / sweep
    if not (d / "index.csv").exists():
        return d, []
    return d, [r for r in point_rows(d) if r["has_summary"]]


def _num(v) -> float:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan


def point_value(row: dict, key: str, sweep_dir: Path | None = None) -> float:
    """A swept or summary number of a point; else (sweep_dir given) its config.toml's; nan if none."""
    v = _num(row.get(key))
    if math.isnan(v) and sweep_dir is not None:
        cfg = read_toml(Path(sweep_dir) / row["name"] / "config.toml") or {}
        v = _num(cfg.get(key))
    return v


def series(rows: list, x: str, y: str, by: str | None = None, absolute: bool = False) -> dict:
    """{group value (None without `by`): {"x", "y", "err"} arrays sorted by x} over the rows with finite
    x and y (`absolute`: |y|); groups in increasing order."""
    out: dict = {}
    for r in rows:
        xv, yv = _num(r.get(x)), _num(r.get(y))
        if not (math.isfinite(xv) and math.isfinite(yv)):
            continue
        g = out.setdefault(r.get(by) if by else None, [])
        g.append((xv, abs(yv) if absolute else yv, _num(r.get(y + "_err"))))
    result = {}
    for key in sorted(out, key=lambda k: (k is None, k)):
        pts = sorted(out[key])
        result[key] = {name: np.array([p[i] for p in pts]) for i, name in enumerate(("x", "y", "err"))}
    return result


def two_walls(row: dict, key: str, interior_only: bool = False) -> tuple:
    """Mean over the walls y_low, y_high of `key` and its error (independent walls); `interior_only`:
    only walls whose temperature peak is interior (a bimodal maximum). (nan, nan) if none."""
    vals = [(_num(row.get(f"{w}.{key}")), _num(row.get(f"{w}.{key}_err"))) for w in ("y_low", "y_high")
            if not interior_only or row.get(f"{w}.peak") == "interior"]
    vals = [(v, e) for v, e in vals if math.isfinite(v)]
    return pooled(vals) if vals else (math.nan, math.nan)


def profile(sweep_dir: Path, row: dict) -> dict | None:
    """fields.csv of a point with the thesis' normalisations: y/W, (y - W/2)/lambda_0, T/T_0, U/U_0 (with
    errors, the centre values' errors left out) and nu; None without fields.csv. W from the swept W_d
    or the point's config.toml."""
    path = Path(sweep_dir) / row["name"] / "fields.csv"
    if not path.exists():
        return None
    t = read_csv(path)
    W = point_value(row, "W_d", sweep_dir)
    T0, U0, lam0 = _num(row.get("T_0")), _num(row.get("U_0")), _num(row.get("lambda_enskog_centre"))
    y = t["y"]
    return {"y": y, "y_W": y / W, "y_lambda0": (y - W / 2.0) / lam0,
            "T_T0": t["T"] / T0, "T_T0_err": t["T_err"] / T0,
            "U_U0": t["Ux"] / U0, "U_U0_err": t["Ux_err"] / U0, "nu": t["nu"], "nu_err": t["nu_err"]}


def _by_kn(rows):
    return sorted(rows, key=lambda r: -_num(r.get(KN)))


def _colour(k: int, value=None, by: str = ""):
    if by == "e_n" and value in EN_COLOURS:
        return EN_COLOURS[value]
    return f"C{k % 10}"


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, (int, float)) else str(v)


@contextlib.contextmanager
def _fig(path: Path, size):
    """A figure of `size` inches at DPI saved to `path`, then re-written with a 64-colour palette (the
    figures are committed: a few tens of KB each)."""
    with figure(path, "sweep", size=size, dpi=DPI) as fig:
        yield fig
    from PIL import Image

    with Image.open(path) as im:
        small = im.convert("RGB").quantize(colors=PALETTE)
    with replacing(path) as tmp:
        small.save(tmp, format="png", optimize=True)


def _line(ax, x, y, err, colour, label=None, marker="o"):
    """A profile: error bars on markers when it has few points, else a line in a band of +-1 error."""
    if len(x) <= FEW:
        errorbar(ax, x, y, err, fmt=marker + "-", ms=3, mfc="none", color=colour, label=label, elinewidth=0.6)
        return
    ax.plot(x, y, "-", lw=1.0, color=colour, label=label)
    if err is not None and np.isfinite(err).any():
        e = np.where(np.isfinite(err), err, 0.0)
        ax.fill_between(x, y - e, y + e, color=colour, alpha=0.25, lw=0)


def _label_panels(axes):
    for k, ax in enumerate(axes):
        ax.set_title(f"({chr(ord('a') + k)})", loc="left")


def _draw_series(ax, groups: dict, by: str, symbol: str, fmt: str = "-", log: bool = False):
    for k, (g, s) in enumerate(groups.items()):
        ok = s["y"] > 0 if log else np.ones(len(s["y"]), bool)
        errorbar(ax, s["x"][ok], s["y"][ok], s["err"][ok], fmt=MARKERS[k % 10] + fmt, mfc="none",
                 color=_colour(k, g, by), label=f"{symbol} = {_fmt(g)}" if g is not None else None)


# --- Fig. 3.1: profiles at three Kn ---------------------------------------------------------------
def profiles_kn_data(runs: Path):
    """{"curves": [{"Kn", "W_d", **profile}]} from the largest Kn down; None without results."""
    d, rows = done_rows(runs, "ch3_profiles_kn")
    curves = []
    for r in _by_kn(rows):
        p = profile(d, r)
        if p is not None:
            curves.append({"Kn": _num(r.get(KN)), "W_d": point_value(r, "W_d", d), **p})
    return {"curves": curves} if curves else None


def profiles_kn_draw(data, out: Path) -> list:
    path = out / "fig3_1_profiles_vs_y.png"
    with _fig(path, (9.0, 3.0)) as fig:
        axes = fig.subplots(1, 3)
        for k, c in enumerate(data["curves"]):
            lab = f"Kn = {c['Kn']:.3g} (W/d = {c['W_d']:g})"
            for ax, (name, err) in zip(axes, (("T_T0", "T_T0_err"), ("U_U0", "U_U0_err"), ("nu", "nu_err"))):
                _line(ax, c["y_W"], c[name], c[err], f"C{k}", lab, MARKERS[k])
        for ax, lab in zip(axes, (r"$T/T_0$", r"$U/U_0$", r"$\nu$")):
            ax.set_xlabel(Y_W)
            ax.set_ylabel(lab)
        axes[0].legend(loc="best", fontsize=7)
        _label_panels(axes)
    return [path]


# --- Figs. 3.2-3.4: Q against Kn ------------------------------------------------------------------
MASS_FLOW = (("3.2", 0.01), ("3.3", 0.1), ("3.4", 0.3))


def mass_flow_data(runs: Path):
    """{(figure, nu): {beta_w: series of Q against Kn}} for the nu whose sweep has results; None if none."""
    out = {}
    for fig_no, nu in MASS_FLOW:
        _, rows = done_rows(runs, f"ch3_mass_flow_nu{nu:g}")
        groups = series(rows, KN, "Q", "beta_w")
        if groups:
            out[(fig_no, nu)] = groups
    return out or None


def mass_flow_draw(data, out: Path) -> list:
    paths = []
    for (fig_no, nu), groups in data.items():
        path = out / f"fig{fig_no.replace('.', '_')}_Q_vs_Kn.png"
        with _fig(path, (8.0, 3.2)) as fig:
            axes = fig.subplots(1, 2, sharey=True)
            for ax, pos in zip(axes, (True, False)):
                sel = {b: s for b, s in groups.items() if (b >= 0) == pos}
                _draw_series(ax, sel, "beta_w", r"$\beta_w$")
                ax.set_xscale("log")
                ax.set_xlabel(KN_LABEL)
                ax.set_title((r"(a) $\beta_w \geq 0$" if pos else r"(b) $\beta_w < 0$") + f", $\\nu = {nu:g}$",
                             loc="left")
                if sel:
                    ax.legend(loc="best")
            axes[0].set_ylabel(r"$Q$ (eq. 3.3)")
        paths.append(path)
    return paths


# --- Figs. 3.6, 3.8, 3.10: bimodality against e_n -------------------------------------------------
BIMODALITY = (("3.6", 0.01), ("3.8", 0.1), ("3.10", 0.3))


def bimodality_en_data(runs: Path):
    """Per (figure, nu) with results: the profiles T/T_0 against (y - W/2)/lambda_0 per e_n and, against
    e_n, (T/T_0)_max and (y/lambda_0)_max (mean of the walls with an interior peak), lambda_0 and T_0."""
    out = {}
    for fig_no, nu in BIMODALITY:
        d, rows = done_rows(runs, f"ch3_bimodality_nu{nu:g}")
        rows = sorted(rows, key=lambda r: -_num(r.get("e_n")))
        if not rows:
            continue
        profiles = [(r["e_n"], p) for r in rows if (p := profile(d, r)) is not None]
        en = np.array([_num(r.get("e_n")) for r in rows])
        pick = lambda f: np.array([f(r) for r in rows]).T  # noqa: E731
        out[(fig_no, nu)] = {
            "profiles": profiles, "e_n": en,
            "T_max": pick(lambda r: two_walls(r, "T_max_over_T0", interior_only=True)),
            "y_max": pick(lambda r: two_walls(r, "y_max_over_lambda0", interior_only=True)),
            "lambda_0": pick(lambda r: (_num(r.get("lambda_enskog_centre")), _num(r.get("lambda_enskog_centre_err")))),
            "T_0": pick(lambda r: (_num(r.get("T_0")), _num(r.get("T_0_err")))),
            "W_d": point_value(rows[0], "W_d", d)}
    return out or None


def bimodality_en_draw(data, out: Path) -> list:
    paths = []
    for (fig_no, nu), v in data.items():
        path = out / f"fig{fig_no.replace('.', '_')}_T_vs_y_en.png"
        with _fig(path, (9.0, 5.4)) as fig:
            ax = fig.subplot_mosaic([["a", "a", "a", "a"], ["tmax", "ymax", "lam", "t0"]], height_ratios=(1.5, 1.0))
            for k, (e_n, p) in enumerate(v["profiles"]):
                ax["a"].plot(p["y_lambda0"], p["T_T0"], "-", lw=1.0, color=f"C{k % 10}", label=f"$e_n = {e_n:g}$")
            ax["a"].set_xlabel(Y_LAMBDA)
            ax["a"].set_ylabel(r"$T/T_0$")
            ax["a"].legend(loc="best", ncols=2)
            ax["a"].set_title(f"(a) $\\nu = {nu:g}$, $W/d = {v['W_d']:g}$, $\\beta_w = 0$", loc="left")
            for key, name, lab in (("tmax", "T_max", r"$(T/T_0)_{\max}$"), ("ymax", "y_max", r"$(y/\lambda_0)_{\max}$"),
                                   ("lam", "lambda_0", r"$\lambda_0/d$"), ("t0", "T_0", r"$T_0/(gd)$")):
                errorbar(ax[key], v["e_n"], v[name][0], v[name][1], fmt="o-", mfc="none", color="k")
                ax[key].set_xlabel(r"$e_n$")
                ax[key].set_ylabel(lab)
            for key, title in (("tmax", "(a) peak"), ("ymax", "(a) its place"), ("lam", "(b)"), ("t0", "(b)")):
                ax[key].set_title(title, loc="left")
        paths.append(path)
    return paths


# --- Figs. 3.12, 3.13: bimodality against beta_w and nu --------------------------------------------
def _bimodality_by(runs: Path, sweep: str, key: str):
    d, rows = done_rows(runs, sweep)
    curves = [(r[key], p) for r in sorted(rows, key=lambda r: _num(r.get(key))) if (p := profile(d, r)) is not None]
    return {"key": key, "curves": curves} if curves else None


def bimodality_beta_w_data(runs: Path):
    """{"key": "beta_w", "curves": [(beta_w, profile)]} in increasing beta_w; None without results."""
    return _bimodality_by(runs, "ch3_bimodality_beta_w", "beta_w")


def bimodality_nu_data(runs: Path):
    """{"key": "nu", "curves": [(nu, profile)]} in increasing nu; None without results."""
    return _bimodality_by(runs, "ch3_bimodality_nu", "nu")


def _bimodality_by_draw(data, out: Path, name: str, title: str) -> list:
    path = out / name
    symbol = r"$\beta_w$" if data["key"] == "beta_w" else r"$\nu$"
    with _fig(path, (6.0, 3.6)) as fig:
        ax = fig.subplots()
        for k, (v, p) in enumerate(data["curves"]):
            ax.plot(p["y_lambda0"], p["T_T0"], "-", color=f"C{k}", label=f"{symbol} = {v:g}")
        ax.set_xlabel(Y_LAMBDA)
        ax.set_ylabel(r"$T/T_0$")
        ax.legend(loc="best")
        ax.set_title(title, loc="left")
    return [path]


def bimodality_beta_w_draw(data, out: Path) -> list:
    return _bimodality_by_draw(data, out, "fig3_12_T_vs_y_beta_w.png", r"$\nu = 0.001$, $e_n = 0.6$, $W/d = 1570$")


def bimodality_nu_draw(data, out: Path) -> list:
    return _bimodality_by_draw(data, out, "fig3_13_T_vs_y_nu.png", r"$e_n = 0.9$, $\beta_w = 0$, $W/d = 1570$")


# --- Fig. 3.14: U against y per e_n at three Kn ---------------------------------------------------
def velocity_en_data(runs: Path):
    """[(W_d, Kn, [(e_n, profile)])] from the largest Kn down; None without results."""
    d, rows = done_rows(runs, "ch3_vdf_en")
    widths = sorted({point_value(r, "W_d", d) for r in rows})
    out = []
    for W in widths:
        at = [r for r in rows if point_value(r, "W_d", d) == W]
        curves = [(r["e_n"], p) for r in sorted(at, key=lambda r: -_num(r.get("e_n"))) if (p := profile(d, r))]
        if curves:
            out.append((W, float(np.mean([_num(r.get(KN)) for r in at])), curves))
    return out or None


def velocity_en_draw(data, out: Path) -> list:
    path = out / "fig3_14_U_vs_y_en.png"
    with _fig(path, (9.0, 3.0)) as fig:
        axes = fig.subplots(1, len(data), squeeze=False)[0]
        for ax, (W, kn, curves) in zip(axes, data):
            for k, (e_n, p) in enumerate(curves):
                _line(ax, p["y_W"], p["U_U0"], p["U_U0_err"], _colour(k, e_n, "e_n"), f"$e_n = {e_n:g}$", MARKERS[k])
            ax.set_title(f"Kn = {kn:.3g} ($W/d = {W:g}$)", loc="left")
            ax.set_xlabel(Y_W)
        axes[0].set_ylabel(r"$U/U_0$")
        axes[0].legend(loc="best")
    return [path]


# --- Figs. 3.15-3.22: velocity distributions ------------------------------------------------------
BINS = ("wall", "intermediate", "centre")
COMPONENTS = ("x", "y")


def tail_points(c: np.ndarray, P: np.ndarray, side: str, C: float, c_from: float = 1.0,
                c_to: float = np.inf) -> tuple:
    """The double-log tail plot of eq. 3.7: ln|c| and ln(ln C - ln P) for the histogram bins with
    c_from <= |c| <= c_to on `side` (left: c < 0) and 0 < P < C; a stretched exponential P = C
    exp(-gamma |c|^alpha) is the line ln gamma + alpha ln|c| there."""
    a = -c if side == "left" else c
    sel = (a >= c_from) & (a <= c_to) & (P > 0) & (P < C)
    return np.log(np.abs(c[sel])), np.log(np.log(C) - np.log(P[sel]))


def _tails(d: Path):
    out = {}
    if not (d / "vdf_tails.csv").exists():
        return out
    t = read_csv(d / "vdf_tails.csv", text="status")
    for i in range(len(t.get("bin", ()))):
        if t["method"][i] == "double_log" and t["status"][i] == "fitted":
            out[(t["bin"][i], t["component"][i], t["side"][i])] = {
                k: float(t[k][i]) for k in ("alpha", "alpha_err", "gamma", "C", "c_from", "c_to")}
    return out


def vdf_point(d: Path) -> dict | None:
    """A point's distributions per bin ({bin: {c, P_x, P_y, gauss}}), double-log tails per (bin,
    component, side) with the fit (points of tail_points, alpha, gamma, C), and the moments per component
    against the bin number; None without vdf_moments.csv."""
    if not (d / "vdf_moments.csv").exists():
        return None
    bins = {b: read_csv(d / f"vdf_{b}.csv") for b in BINS if (d / f"vdf_{b}.csv").exists()}
    tails = {}
    for key, fit in _tails(d).items():
        b, comp, side = key
        if b in bins:
            x, z = tail_points(bins[b]["c"], bins[b][f"P_{comp}"], side, fit["C"], fit["c_from"], fit["c_to"])
            tails[key] = {**fit, "x": x, "z": z}
    m = read_csv(d / "vdf_moments.csv")
    moments = {comp: {k: m[k][m["component"] == comp] for k in ("bin", "y", "skewness", "skewness_err", "kurtosis",
                                                              "kurtosis_err")} for comp in COMPONENTS}
    return {"bins": bins, "tails": tails, "moments": moments}


def _vdf_data(runs: Path, sweep: str, key: str):
    d, rows = done_rows(runs, sweep)
    out = {}
    for r in _by_kn(rows):
        p = vdf_point(d / r["name"])
        if p is not None:
            W = point_value(r, "W_d", d)
            for m in p["moments"].values():
                m["y_W"] = m["y"] / W
            out.setdefault(r[key], []).append({"Kn": _num(r.get(KN)), "W_d": W, **p})
    return {"key": key, "cases": dict(sorted(out.items(), key=lambda kv: -kv[0]))} if out else None


def vdf_en_data(runs: Path):
    """{"key": "e_n", "cases": {e_n: [vdf_point + Kn, W_d per width, largest Kn first]}}; None without results."""
    return _vdf_data(runs, "ch3_vdf_en", "e_n")


def vdf_beta_w_data(runs: Path):
    """As vdf_en_data for ch3_vdf_beta_w, by beta_w."""
    return _vdf_data(runs, "ch3_vdf_beta_w", "beta_w")


def _case_title(key, value):
    if key == "e_n":
        return r"$\beta_w = -0.9$, $e_n = {:g}$, $\nu = 0.01$".format(value)
    return r"$e_n = 0.99$, $\beta_w = {:g}$, $\nu = 0.01$".format(value)


def _vdf_draw(data, out: Path) -> list:
    key, paths = data["key"], []
    for value, points in data["cases"].items():
        stem = f"fig3_vdf_{key}{value:g}"
        title = _case_title(key, value)
        paths.append(out / f"{stem}_P.png")
        with _fig(paths[-1], (9.0, 5.0)) as fig:
            axes = fig.subplots(2, 3)
            for i, comp in enumerate(COMPONENTS):
                for j, b in enumerate(BINS):
                    ax = axes[i, j]
                    have = [(k, p["bins"][b]) for k, p in enumerate(points) if b in p["bins"]]
                    for k, t in have:
                        ax.plot(t["c"], t[f"P_{comp}"], "-", lw=0.9, color=LINE_COLOURS[k % 9],
                                label=f"Kn = {points[k]['Kn']:.3g}")
                    if have:
                        ax.plot(have[0][1]["c"], have[0][1]["gauss"], "-", color="green", lw=1.2, label="Gaussian")
                    ax.set_xlim(-4.5, 4.5)
                    ax.set_ylim(bottom=0.0)
                    ax.set_title(f"({'ab'[i]}) {b} bin", loc="left")
                    ax.set_ylabel(f"$P(u_{comp}/\\sigma_{comp})$")
                    ax.set_xlabel(f"$u_{comp}/\\sigma_{comp}$")
            axes[0, 0].legend(loc="upper left", fontsize=6)
            fig.suptitle(title)
        paths.append(out / f"{stem}_tails.png")
        with _fig(paths[-1], (8.0, 5.4)) as fig:
            axes = fig.subplots(2, 2)
            for i, comp in enumerate(COMPONENTS):
                for j, side in enumerate(("left", "right")):
                    ax = axes[i, j]
                    for k, p in enumerate(points):
                        for b, mark, mfc in (("wall", "*", None), ("centre", "o", "none")):
                            t = p["tails"].get((b, comp, side))
                            if t is None:
                                continue
                            ax.plot(t["x"], t["z"], mark, ms=4, mfc=mfc, color=LINE_COLOURS[k % 9],
                                    label=f"{b}, Kn = {p['Kn']:.2g}: $\\alpha = {t['alpha']:.2f}$")
                            xs = np.array([0.0, t["x"].max()]) if t["x"].size else np.array([0.0, 1.0])
                            ax.plot(xs, np.log(t["gamma"]) + t["alpha"] * xs, "--" if b == "wall" else ":",
                                    color=LINE_COLOURS[k % 9], lw=0.9)
                    ax.set_xlabel(f"$\\ln|u_{comp}/\\sigma_{comp}|$ ({'$u<0$' if side == 'left' else '$u>0$'})")
                    ax.set_ylabel(r"$\ln(\ln C - \ln P)$")
                    ax.set_title(f"({'ab'[j] if i == 0 else 'cd'[j]})", loc="left")
                    ax.legend(loc="upper left", fontsize=5)
            fig.suptitle(title + ": tails, wall (stars) and centre (circles) bins, eq. 3.7 fits")
        paths.append(out / f"{stem}_moments.png")
        with _fig(paths[-1], (8.0, 5.0)) as fig:
            axes = fig.subplots(2, 2)
            for i, (name, ref, sym) in enumerate((("kurtosis", 3.0, r"\kappa"), ("skewness", 0.0, "s"))):
                for j, comp in enumerate(COMPONENTS):
                    ax = axes[i, j]
                    for k, p in enumerate(points):
                        m = p["moments"][comp]
                        _line(ax, m["y_W"], m[name], m[name + "_err"], LINE_COLOURS[k % 9], f"Kn = {p['Kn']:.3g}",
                              MARKERS[k])
                    ax.axhline(ref, color="0.5", lw=0.8)
                    ax.set_xlabel(Y_W + " (bin centre)")
                    ax.set_ylabel(f"${sym}_{comp}$")
                    ax.set_title(f"({'abcd'[2 * i + j]})", loc="left")
            axes[0, 0].legend(loc="best", fontsize=7)
            fig.suptitle(title + r": kurtosis (eq. 3.5) and skewness (eq. 3.6) per bin")
    return paths


# --- Fig. 3.23: bimodal P(u_y) in the wall bin ----------------------------------------------------
def vdf_bimodal_data(runs: Path):
    """[{Kn, c, P (P(c_y) of the wall bin), H (mean peak height), sep (peak separation; nan if
    unimodal), kind}] from the largest Kn down; None without results."""
    d, rows = done_rows(runs, "ch3_vdf_bimodal_kn")
    out = []
    for r in _by_kn(rows):
        pd = d / r["name"]
        if not (pd / "vdf_wall.csv").exists():
            continue
        t = read_csv(pd / "vdf_wall.csv")
        peaks = ((read_toml(pd / "vdf_summary.toml") or {}).get("peaks", {}).get("wall", {}).get("y", {}))
        H, H_err = pooled(list(zip(peaks["H"], peaks["H_err"]))) if peaks.get("H") else (math.nan, math.nan)
        out.append({"Kn": _num(r.get(KN)), "c": t["c"], "P": t["P_y"], "kind": peaks.get("kind", "not estimated"),
                    "H": H, "H_err": H_err,
                    "sep": _num(peaks.get("separation")), "sep_err": _num(peaks.get("separation_err"))})
    return out or None


def vdf_bimodal_draw(data, out: Path) -> list:
    path = out / "fig3_23_Puy_wall_vs_Kn.png"
    with _fig(path, (8.0, 3.8)) as fig:
        ax = fig.subplot_mosaic([["main", "H"], ["main", "sep"]], width_ratios=(2.0, 1.0))
        for k, p in enumerate(data):
            ax["main"].plot(p["c"], p["P"], "-", color=f"C{k}", label=f"Kn = {p['Kn']:.3g} ({p['kind']})")
        ax["main"].set_xlim(-4.0, 4.0)
        ax["main"].set_xlabel(r"$u_y/\sigma_y$")
        ax["main"].set_ylabel(r"$P(u_y/\sigma_y)$, wall bin")
        ax["main"].legend(loc="upper left", fontsize=7)
        kn = np.array([p["Kn"] for p in data])
        for key, lab in (("H", "peak height $H$"), ("sep", "peak separation")):
            errorbar(ax[key], kn, np.array([p[key] for p in data]), np.array([p[key + "_err"] for p in data]),
                     fmt="o-", mfc="none", color="k")
            ax[key].set_xlabel(KN_LABEL)
            ax[key].set_ylabel(lab)
    return [path]


# --- Figs. 4.2, 4.3, 4.8, 4.9: wall values against e_n and beta_w at two nu ------------------------
WALL = (("4.2", "U_w_over_U0", r"$U_w/U_0$", "Uw"), ("4.3", "dUx_dn_over_U0", r"$d(U/U_0)/d(y/d)|_w$", "dUw"),
        ("4.8", "T_w_over_T0", r"$T_w/T_0$", "Tw"), ("4.9", "dT_dn_over_T0", r"$d(T/T_0)/d(y/d)|_w$", "dTw"))


def wall_data(runs: Path):
    """{figure: {"e_n": series by nu, "beta_w": series by nu}} of y_walls.<quantity> (WALL); None without results."""
    _, en = done_rows(runs, "ch4_wall_en_nu")
    _, bw = done_rows(runs, "ch4_wall_beta_w_nu")
    if not en and not bw:
        return None
    return {fig_no: {"e_n": series(en, "e_n", f"y_walls.{q}", "nu"), "beta_w": series(bw, "beta_w", f"y_walls.{q}", "nu")}
            for fig_no, q, _, _ in WALL}


def wall_draw(data, out: Path) -> list:
    paths = []
    for fig_no, _, lab, stem in WALL:
        path = out / f"fig{fig_no.replace('.', '_')}_{stem}_vs_en_beta_w.png"
        with _fig(path, (8.0, 3.2)) as fig:
            axes = fig.subplots(1, 2, sharey=True)
            for ax, key, sym in zip(axes, ("e_n", "beta_w"), (r"$e_n$", r"$\beta_w$")):
                _draw_series(ax, data[fig_no][key], "nu", r"$\nu$")
                ax.set_xlabel(sym)
                if data[fig_no][key]:
                    ax.legend(loc="best")
            axes[0].set_ylabel(lab)
            axes[0].set_title(r"(a) $\beta_w = -0.1$, $W/d = 31$", loc="left")
            axes[1].set_title(r"(b) $e_n = 0.99$, $W/d = 31$", loc="left")
        paths.append(path)
    return paths


# --- Figs. 4.4-4.7, 4.10, 4.11: wall values against Kn, log-log, with the power-law fits ----------
# (quantity, axis label, fit range in Kn or None): the thesis fits U_w over 0.01 <= Kn <= 0.32 and reads
# the exponent of dU_w/dy as negative above Kn ~ 0.1
SLIP = {"U": ("U_w_over_U0", r"$U_w/U_0$", (0.01, 0.32)), "dU": ("dUx_dn_over_U0", r"$|d(U/U_0)/d(y/d)|_w$", (0.1, 10.0)),
        "T": ("T_w_over_T0", r"$T_w/T_0$", None), "dT": ("dT_dn_over_T0", r"$|d(T/T_0)/d(y/d)|_w$", None)}
MIN_FIT_POINTS = 3


def slip_kn(rows: list, by: str) -> dict:
    """{quantity of SLIP: {"series": |y_walls.<q>| against Kn by `by`, "fits": fit_rows results (n >=
    MIN_FIT_POINTS in the range; log-log, of |y|)}}."""
    out = {}
    for name, (q, _, rng) in SLIP.items():
        y = f"y_walls.{q}"
        fits = []
        if rng and any(y in r for r in rows):
            absolute = [{**r, y: abs(r[y])} if isinstance(r.get(y), (int, float)) else r for r in rows]
            fits = [f for f in fit_rows(absolute, y, KN, (by,), rng) if f["n"] >= MIN_FIT_POINTS]
        out[name] = {"series": series(rows, KN, y, by, absolute=True), "fits": fits}
    return out


def slip_en_data(runs: Path):
    """slip_kn of ch4_slip_kn_en by e_n; None without results."""
    _, rows = done_rows(runs, "ch4_slip_kn_en")
    return {"by": "e_n", **slip_kn(rows, "e_n")} if rows else None


def slip_beta_w_data(runs: Path):
    """slip_kn of ch4_slip_kn_beta_w by beta_w; None without results."""
    _, rows = done_rows(runs, "ch4_slip_kn_beta_w")
    return {"by": "beta_w", **slip_kn(rows, "beta_w")} if rows else None


def _slip_panel(ax, data, name, title):
    by = data["by"]
    sym = r"$e_n$" if by == "e_n" else r"$\beta_w$"
    groups = data[name]["series"]
    _draw_series(ax, groups, by, sym, fmt="", log=True)
    colours = {g: _colour(k, g, by) for k, g in enumerate(groups)}
    for f in data[name]["fits"]:
        kn = np.geomspace(*SLIP[name][2]) if SLIP[name][2][1] < 1 else np.geomspace(0.1, max(groups[f[by]]["x"]))
        kn = kn[(kn >= min(groups[f[by]]["x"]) / 1.5) & (kn <= max(groups[f[by]]["x"]) * 1.5)]
        ax.plot(kn, f["A"] * kn ** f["alpha"], "-", lw=0.9, color=colours.get(f[by], "k"),
                label=f"fit {sym} = {f[by]:g}: $\\alpha = {f['alpha']:.2f}\\pm{f['alpha_err']:.2f}$")
    ax.set_xscale("log")
    ax.set_yscale("log")
    _plain_log_ticks(ax)
    ax.set_xlabel(KN_LABEL)
    ax.set_ylabel(SLIP[name][1])
    ax.set_title(title, loc="left")
    if groups:
        ax.legend(loc="best", fontsize=6)


def _plain_log_ticks(ax):
    """Log-axis ticks as plain numbers (0.3, not 3 x 10^-1); on a span of less than ~1 decade the minor
    ticks at 2, 3 and 5 x 10^k are labelled too. Call after the data are drawn (it reads the limits)."""
    from matplotlib.ticker import FuncFormatter, NullFormatter

    def minor(v, _):
        lead = round(v / 10 ** math.floor(math.log10(v)), 6) if v > 0 else 0
        return f"{v:g}" if lead in (2, 3, 5) else ""

    for axis, (lo, hi) in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        short = lo > 0 and math.log10(hi / lo) < 1.2
        axis.set_minor_formatter(FuncFormatter(minor) if short else NullFormatter())


def _slip_draw(data, out: Path, layout) -> list:
    paths = []
    for stem, panels in layout:
        path = out / f"{stem}.png"
        with _fig(path, (4.2 * len(panels), 3.4)) as fig:
            axes = fig.subplots(1, len(panels), squeeze=False)[0]
            for ax, (name, title) in zip(axes, panels):
                _slip_panel(ax, data, name, title)
        paths.append(path)
    return paths


def slip_en_draw(data, out: Path) -> list:
    return _slip_draw(data, out, (("fig4_5_Uw_vs_Kn_en", (("U", r"$\nu = 0.01$, $\beta_w = -0.1$"),)),
                                  ("fig4_6_dUw_vs_Kn_en", (("dU", r"$\nu = 0.01$, $\beta_w = -0.1$"),)),
                                  ("fig4_10_Tw_vs_Kn_en", (("T", "(a)"), ("dT", "(b)")))))


def slip_beta_w_draw(data, out: Path) -> list:
    return _slip_draw(data, out, (("fig4_7_Uw_vs_Kn_beta_w", (("U", r"(a) $\nu = 0.01$, $e_n = 0.99$"), ("dU", "(b)"))),
                                  ("fig4_11_Tw_vs_Kn_beta_w", (("T", "(a)"), ("dT", "(b)")))))


# --- chapter 5: E(t), the label timeline, iso-surfaces --------------------------------------------
CH5 = (("ch5_plates", "plates", "5.7"), ("ch5_duct_square", "square duct", "5.17"),
       ("ch5_duct_rect", "rectangular duct", ""))  # no E(t) figure of the rectangular duct
MAX_LABELS = 6


def labels_of(d: Path) -> dict | None:
    """spectrum_labels.csv of a point: {"t", "label"} arrays; None without it."""
    if not (d / "spectrum_labels.csv").exists():
        return None
    t = read_csv(d / "spectrum_labels.csv", text="dominant_modes")
    return {"t": t["time"], "label": np.array([str(v) for v in t["label"]])} if len(t.get("time", ())) else None


def first_frames(labels: dict, limit: int = MAX_LABELS) -> list:
    """[(label, t)] of the first frame carrying each label, in time order (at most `limit`)."""
    seen = {}
    for t, lab in zip(labels["t"], labels["label"]):
        seen.setdefault(lab, float(t))
    return sorted(seen.items(), key=lambda kv: kv[1])[:limit]


def energy_data(runs: Path):
    """{(sweep, title, figure): [{e_n, t, E, window (t_from, t_to) or None, labels}]} per sweep with
    results; None if none."""
    out = {}
    for sweep, title, fig_no in CH5:
        d, rows = done_rows(runs, sweep)
        pts = []
        for r in rows:
            pd = d / r["name"]
            if not (pd / "energy.csv").exists():
                continue
            e = read_csv(pd / "energy.csv")
            inw = e["in_window"].astype(bool)
            pts.append({"e_n": _num(r.get("e_n")), "t": e["t"], "E": e["E"],
                        "window": (float(e["t"][inw][0]), float(e["t"][inw][-1])) if inw.any() else None,
                        "labels": labels_of(pd)})
        if pts:
            out[(sweep, title, fig_no)] = pts
    return out or None


def energy_draw(data, out: Path) -> list:
    from ..analysis.spectrum import LABELS

    paths = []
    for (sweep, title, fig_no), pts in data.items():
        path = out / f"fig5_{sweep[4:]}_E_labels_vs_t.png"
        with _fig(path, (8.0, 4.8)) as fig:
            top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(1.2, 1.0))
            order = {name: i for i, name in enumerate(LABELS)}
            for k, p in enumerate(pts):
                colour = _colour(k, p["e_n"], "e_n")
                top.plot(p["t"], p["E"], "-", lw=1.0, color=colour, label=f"$e_n = {p['e_n']:g}$")
                if p["window"]:
                    top.axvline(p["window"][0], color=colour, ls=":", lw=0.8)
                if p["labels"]:
                    y = np.array([order.get(v, len(order)) for v in p["labels"]["label"]]) + 0.15 * (k - (len(pts) - 1) / 2)
                    bottom.plot(p["labels"]["t"], y, MARKERS[k], ms=2.5, color=colour, label=f"$e_n = {p['e_n']:g}$")
            top.set_ylabel(r"$E/(gd)$")
            top.set_title(f"{title}{f' (Fig. {fig_no})' if fig_no else ''}: mean kinetic energy; dotted: start of bin's "
                          "steady window", loc="left")
            top.legend(loc="best")
            bottom.set_yticks(range(len(LABELS)), LABELS)
            bottom.tick_params(axis="y", which="minor", left=False, right=False)
            bottom.set_ylim(-0.6, len(LABELS) - 0.4)
            bottom.set_ylabel("label per frame")
            bottom.set_xlabel(r"$t/\sqrt{d/g}$")
        paths.append(path)
    return paths


# --- Figs. 5.1-5.2: mean fields of the plates and the square duct against e_n ------------------------
MEAN_FIELDS = "ch5_mean_fields"


def mean_field_profile(path: Path, W: float) -> dict:
    """U/U_0, nu and T/T_0 against y/W from a fields.csv: the profile itself between plates (bins along y),
    in the duct (a y-z grid) the mean over the one or two middle z rows; U_0, T_0 at the profile's middle."""
    t = read_csv(path)
    cols = centre_line(t, "y")[0] if "z" in t else t
    ys = cols["y"]
    mid = np.isin(ys, middle(ys))
    U0, T0 = cols["Ux"][mid].mean(), cols["T"][mid].mean()
    return {"y_W": ys / W, "U_U0": cols["Ux"] / U0, "nu": cols["nu"], "T_T0": cols["T"] / T0}


def mean_fields_data(runs: Path):
    """{geometry: [{e_n, **mean_field_profile}] by falling e_n} of ch5_mean_fields; None without results."""
    d, rows = done_rows(runs, MEAN_FIELDS)
    out: dict = {}
    for r in sorted(rows, key=lambda r: -_num(r.get("e_n"))):
        path = d / r["name"] / "fields.csv"
        if path.exists():
            out.setdefault(r.get("geometry"), []).append(
                {"e_n": _num(r.get("e_n")), **mean_field_profile(path, point_value(r, "W_d", d))})
    return out or None


def mean_fields_draw(data, out: Path) -> list:
    path = out / "fig5_1_2_mean_fields_vs_y.png"
    geoms = [g for g in ("plates", "duct") if g in data]
    with _fig(path, (9.0, 2.8 * len(geoms))) as fig:
        axes = np.atleast_2d(fig.subplots(len(geoms), 3))
        for row, g in zip(axes, geoms):
            for k, c in enumerate(data[g]):
                for ax, name in zip(row, ("U_U0", "nu", "T_T0")):
                    ax.plot(c["y_W"], c[name], "-", lw=1.0, color=LINE_COLOURS[k % len(LINE_COLOURS)],
                            label=f"$e_n = {c['e_n']:g}$")
            for ax, lab in zip(row, (r"$U/U_0$", r"$\nu$", r"$T/T_0$")):
                ax.set_xlabel(Y_W)
                ax.set_ylabel(lab)
            row[1].set_title("plates" if g == "plates" else "square duct, middle of z", fontsize=9)
            row[0].legend(loc="best", fontsize=7)
        _label_panels(axes.ravel())
    return [path]


def iso_point(rows: list) -> dict | None:
    """The point whose iso-surfaces are drawn: e_n = 0.85 (the thesis' case) if done, else the first."""
    if not rows:
        return None
    return next((r for r in rows if _num(r.get("e_n")) == 0.85), rows[0])


def isosurface_data(runs: Path):
    """{(sweep, title): {"e_n", "box", "frames": [(label, t, Surface)]}}: the iso-surface nu = 0.5 nu_max
    of the one frame that first carries each label (first_frames), on cells of about ISO_CELL d, for
    the sweeps with labels and run.h5; None if none."""
    from ..analysis import isosurface

    out = {}
    for sweep, title, _ in CH5:
        d, rows = done_rows(runs, sweep)
        labels = {r["name"]: labels_of(d / r["name"]) for r in rows if (d / r["name"] / "run.h5").exists()}
        r = iso_point([r for r in rows if labels.get(r["name"])])
        if r is None:
            continue
        pd = d / r["name"]
        frames = []
        cfg = read_toml(pd / "config.toml") or {}
        W = _num(cfg.get("W_d"))
        box = (W * _num(cfg.get("L_W")), W, W * _num(cfg.get("D_W")))
        cells = tuple(max(4, round(e / ISO_CELL)) for e in box)
        for label, t in first_frames(labels[r["name"]]):
            nu, spacing, origin = isosurface.run_density_field(pd, t, bins=cells)
            frames.append((label, t, isosurface.isosurface(nu, spacing, origin)))
        out[(sweep, title)] = {"e_n": _num(r.get("e_n")), "frames": frames, "box": box}
    return out or None


def isosurface_draw(data, out: Path) -> list:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    paths = []
    for (sweep, title), v in data.items():
        path = out / f"fig5_{sweep[4:]}_isosurfaces.png"
        n = len(v["frames"])
        cols = n if n <= 3 else -(-n // 2)
        rows = -(-n // cols)
        with _fig(path, (max(3.2 * cols, 5.0), 3.0 * rows + 0.3)) as fig:
            for k, (label, t, s) in enumerate(v["frames"]):
                ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
                order = [0, 2, 1]  # drawn as (x, z, y): the flow along the page, the walls' normal y upwards
                tri = s.vertices[:, order][s.faces]
                shade = 0.35 + 0.65 * np.abs(s.normals[:, order][s.faces].mean(axis=1) @ np.array([0.3, -0.5, 0.8]))
                ax.add_collection3d(Poly3DCollection(tri, facecolors=np.c_[0.2 * shade, 0.45 * shade, 0.85 * shade],
                                                     edgecolor="none", linewidth=0, antialiased=False))
                box = [v["box"][i] for i in order]
                ax.set_xlim(0, box[0])
                ax.set_ylim(0, box[1])
                ax.set_zlim(0, box[2])
                ax.set_box_aspect(box)
                ax.set_xlabel(r"$x/d$", labelpad=-8)
                ax.set_ylabel(r"$z/d$", labelpad=-8)
                ax.set_zlabel(r"$y/d$", labelpad=-8)
                ax.tick_params(labelsize=6, pad=-3)
                ax.set_title(f"t = {t:g}: {label}", fontsize=8)
            fig.suptitle(f"{title}, $e_n = {v['e_n']:g}$: iso-surface $\\nu = 0.5\\,\\nu_{{\\max}}$\n"
                         "of the first frame with each label")
        paths.append(path)
    return paths


# --- the registry ---------------------------------------------------------------------------------
def families() -> list[Family]:
    """Every family, in the thesis' order."""
    return [
        Family("fig3_1", "3.1", "Mean fields at three Knudsen numbers",
               "T/T_0, U/U_0 and nu against y/W at the sweep's three widths (the thesis: Kn ~ O(1), O(0.1), O(0.01); "
               "ours in the legend); nu = 0.01, e_n = 0.99, beta_w = -0.5, L/d = 500. The thesis draws T (main panel), "
               "U and nu (insets).",
               ("ch3_profiles_kn",), profiles_kn_data, profiles_kn_draw),
        Family("fig3_2", "3.2, 3.3, 3.4", "Mass flow rate against Kn",
               "Q (eq. 3.3) against Kn (log axis), one line per beta_w; panels (a) beta_w >= 0, (b) beta_w < 0; "
               "e_n = 0.99, nu = 0.01 (Fig. 3.2, L/d = 500), 0.1 (Fig. 3.3, L/d = 200), 0.3 (Fig. 3.4, L/d = 60).",
               ("ch3_mass_flow_nu0.01", "ch3_mass_flow_nu0.1", "ch3_mass_flow_nu0.3"), mass_flow_data, mass_flow_draw),
        Family("fig3_6", "3.6, 3.8, 3.10", "Temperature bimodality against e_n",
               "(a) T/T_0 against (y - W/2)/lambda_0, one line per e_n (bin's running mean of 7 bins, eq. 3.4); "
               "below, against e_n: (T/T_0)_max and (y/lambda_0)_max (the thesis' insets; mean over the walls whose "
               "maximum is interior), and (b) lambda_0 and T_0; beta_w = 0, nu = 0.01 (W/d = 200), 0.1 (63), 0.3 (36.5).",
               ("ch3_bimodality_nu0.01", "ch3_bimodality_nu0.1", "ch3_bimodality_nu0.3"),
               bimodality_en_data, bimodality_en_draw),
        Family("fig3_12", "3.12", "Temperature profiles against the wall roughness",
               "T/T_0 against (y - W/2)/lambda_0, one line per beta_w (smoothed, as the thesis' main panel; its inset of "
               "the raw profiles is not drawn: the sweep's bin writes the smoothed ones); nu = 0.001, e_n = 0.6, "
               "W/d = 1570.", ("ch3_bimodality_beta_w",),
               bimodality_beta_w_data, bimodality_beta_w_draw),
        Family("fig3_13", "3.13", "Temperature profiles against the volume fraction",
               "T/T_0 against (y - W/2)/lambda_0, one line per nu; e_n = 0.9, beta_w = 0, W/d = 1570.",
               ("ch3_bimodality_nu",), bimodality_nu_data, bimodality_nu_draw),
        Family("fig3_14", "3.14", "Stream-wise velocity for several e_n",
               "U/U_0 against y/W, one line per e_n (0.99 red, 0.9 black, 0.85 blue, the thesis' colours), one panel "
               "per width (the thesis: Kn ~ O(1), O(0.1), O(0.01) in insets and main panel); nu = 0.01, beta_w = -0.9.",
               ("ch3_vdf_en",), velocity_en_data, velocity_en_draw),
        Family("fig3_vdf_e_n", "3.15-3.19", "Velocity distributions against e_n",
               "Per e_n (0.99: Fig. 3.15; 0.9: Figs. 3.16-3.18; 0.85: Fig. 3.19), one line per Kn: P(u_x/sigma_x) and "
               "P(u_y/sigma_y) (unit area) in the wall, intermediate and centre bins against the unit Gaussian (green; "
               "the thesis: main panel and insets); the double-log tails ln(ln C - ln P) against ln|u/sigma| "
               "for |u/sigma| >= 1, left and right, wall bin stars, centre bin circles, the fitted lines of eq. 3.7 "
               "(slope alpha) over the fitted range; kurtosis (eq. 3.5) and skewness (eq. 3.6) per bin against y/W of "
               "the bin centre (the thesis: against the bin number; our widths have 7 to 167 bins); nu = 0.01, "
               "beta_w = -0.9.",
               ("ch3_vdf_en",), vdf_en_data, _vdf_draw),
        Family("fig3_vdf_beta_w", "3.15, 3.20-3.22", "Velocity distributions against beta_w",
               "As the family above, per beta_w (0.9: Fig. 3.15's caption; -0.5: Fig. 3.20; 0: Figs. 3.21-3.22), "
               "e_n = 0.99, nu = 0.01.", ("ch3_vdf_beta_w",), vdf_beta_w_data, _vdf_draw),
        Family("fig3_23", "3.23", "Bimodal cross-stream distribution in the wall bin",
               "P(u_y/sigma_y) in the wall bin, one line per Kn, with the peak height H (mean of the two peaks) and "
               "the peak separation (in u_y/sigma_y) against Kn (the thesis' insets); e_n = 0.99, beta_w = 0, nu = 0.01, "
               "W/d = 3.92 .. 19.63.", ("ch3_vdf_bimodal_kn",), vdf_bimodal_data, vdf_bimodal_draw),
        Family("fig4_2", "4.2, 4.3, 4.8, 4.9", "Wall values against e_n and beta_w",
               "U_w/U_0 (Fig. 4.2), d(U/U_0)/dy at the wall (4.3), T_w/T_0 (4.8), d(T/T_0)/dy at the wall (4.9; "
               "gradients per d along the inward normal, from bin's fit over the wall rows), (a) against e_n at "
               "beta_w = -0.1 and (b) against beta_w at e_n = 0.99, one line per nu; W/d = 31. Wall values are the "
               "wall bin's, mean of the two walls.",
               ("ch4_wall_en_nu", "ch4_wall_beta_w_nu"), wall_data, wall_draw),
        Family("fig4_5", "4.4b, 4.5, 4.6, 4.10", "Slip and wall temperature against Kn for several e_n",
               "U_w/U_0 (Figs. 4.4b, 4.5), |d(U/U_0)/dy|_w (4.6), T_w/T_0 and |d(T/T_0)/dy|_w (4.10) against Kn, "
               "log-log, one set of points per e_n, with the power laws A Kn^alpha of granpois fit drawn (U_w over "
               "0.01 <= Kn <= 0.32 as the thesis; the gradient over Kn >= 0.1, where the thesis reads alpha < 0; "
               "drawn where >= 3 points are in the range); nu = 0.01, beta_w = -0.1.",
               ("ch4_slip_kn_en",), slip_en_data, slip_en_draw),
        Family("fig4_7", "4.7, 4.11", "Slip and wall temperature against Kn for several beta_w",
               "As above, one set per beta_w: U_w/U_0 and |d(U/U_0)/dy|_w (Fig. 4.7), T_w/T_0 and |d(T/T_0)/dy|_w "
               "(4.11); e_n = 0.99, nu = 0.01.", ("ch4_slip_kn_beta_w",), slip_beta_w_data, slip_beta_w_draw),
        Family("fig5_1_2", "5.1, 5.2", "Mean fields of the plates and the square duct against e_n",
               "U/U_0, nu and T/T_0 against y/W per e_n (0.99, 0.9, 0.8), U_0 and T_0 at the centre: between the "
               "plates (Fig. 5.1) and across the square duct along the middle of z (Fig. 5.2, whose 50 x 50 bins the "
               "thesis plots as surfaces); beta_w = 1, nu = 0.15, L:W:D = 2:1:1, W/d = 30 (the thesis: 60).",
               (MEAN_FIELDS,), mean_fields_data, mean_fields_draw),
        Family("fig5_E", "5.7, 5.17", "Kinetic energy and pattern labels against time",
               "E(t)/(gd) (mean kinetic energy per degree of freedom, eqs. 2.28, 2.34) and, below, the label of "
               "every analysed frame (granpois spectrum; a heuristic reading of the dominant modes) against t, one "
               "colour per e_n; plates (Fig. 5.7), square duct (Fig. 5.17), rectangular duct (D/W = 0.25; no E(t) "
               "figure in the thesis); nu = 0.15.", ("ch5_plates", "ch5_duct_square", "ch5_duct_rect"),
               energy_data, energy_draw),
        Family("fig5_iso", "5.8-5.14, 5.18-5.25", "Density iso-surfaces of the patterns",
               "The iso-surface nu = 0.5 nu_max (as the thesis' isocontours) of the one frame that first carries each "
               "label, e_n = 0.85, from the particles of that frame binned on cells of ~4 d; x along the flow, y (the "
               "walls' normal) upwards, z the depth (walls at y = 0, W, and in the ducts at z = 0, D too).",
               ("ch5_plates", "ch5_duct_square", "ch5_duct_rect"), isosurface_data, isosurface_draw),
    ]


def draw_all(runs: Path, out_dir: Path, only: list | None = None) -> list[Drawn]:
    """Draws every family (or those whose id is in `only`) whose sweeps have results into out_dir;
    a family whose data or drawing fails (unreadable tables, matplotlib or scikit-image not installed) is
    reported FAILED with the error (and a line on stderr), not raised, so the report is still written."""
    out_dir = Path(out_dir)
    done = []
    for fam in families():
        if only is not None and fam.id not in only:
            continue
        try:
            data = fam.data(Path(runs))
            if data is None:
                done.append(Drawn(fam, NOT_RUN, [], "no results in " + ", ".join(fam.sweeps)))
                continue
            out_dir.mkdir(parents=True, exist_ok=True)
            missing = [s for s in fam.sweeps if not done_rows(Path(runs), s)[1]]
            done.append(Drawn(fam, DRAWN, fam.draw(data, out_dir),
                              f"{', '.join(missing)}: {NOT_RUN}" if missing else ""))
        except (GranpoisError, ValueError, KeyError, IndexError, OSError) as exc:  # incl. a missing extra
            print(f"granpois.thesis: figure {fam.figures} not drawn: {type(exc).__name__}: {exc}", file=sys.stderr)
            done.append(Drawn(fam, FAILED, [], f"{type(exc).__name__}: {exc}"))
    return done


def section(drawn: list[Drawn], report_dir: Path) -> str:
    """The report's "## Figures" section: per family the thesis' figure numbers, what is plotted and the
    PNGs as Markdown images relative to report_dir (or why none)."""
    import os

    lines = ["", "## Figures", "",
             "Our figure for each figure family of the thesis, drawn with the thesis' axes and normalisations from "
             "the sweeps above, so that each can be held beside the thesis' figure. Error bars are block-jackknife "
             "standard errors.", ""]
    for d in drawn:
        f = d.family
        lines += [f"### Fig. {f.figures}: {f.title}", "", f"*Plotted:* {f.plotted}", ""]
        if d.status == DRAWN:
            lines += [f"*Sweeps without results:* {d.note}.", ""] if d.note else []
            for p in d.paths:
                rel = Path(os.path.relpath(p, report_dir)).as_posix()
                lines += [f"![Fig. {f.figures}: {p.stem}]({rel})", ""]
        else:
            lines += [f"**{d.status}**: {d.note}.", ""]
    return "\n".join(lines)
