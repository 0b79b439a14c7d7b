"""Figures of `granpois vdf`'s tables (docs/vdf.md): the velocity distributions per chosen bin, and the
skewness and kurtosis per bin (thesis §3.3, §5.2, eqs. 3.5-3.7).

P(c_i), c = u_i/sigma_i, is drawn on linear and log scales with the unit Gaussian and the fitted
stretched-exponential tails.

vdf_<bin>.png per vdf_<bin>.csv: one column per velocity component, linear scale on top, log below;
error bars are the block-jackknife errors (P_<i>_err_block, the Poisson ones if absent); the tails
P = C exp(-gamma |c|^alpha) of vdf_tails.csv are drawn over their fitted ranges (direct fit solid,
double-log fit dashed). vdf_moments.png: skewness and kurtosis against y (duct: y-z maps).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._common import AXES, LABEL, colorbar, errorbar, figure, minor, read_csv, read_toml

NOT_BINS = ("vdf_moments.csv", "vdf_tails.csv")
METHOD_STYLE = {"direct": ("-", "C3", "direct fit"), "double_log": ("--", "C0", "double-log fit")}


def _bins(run_dir: Path, summary: dict | None) -> list:
    """[(label, csv path, title)] of the bins with distributions."""
    out = []
    if summary and summary.get("bins"):
        for b in summary["bins"]:
            path = run_dir / b.get("file", f"vdf_{b['label']}.csv")
            if path.exists():
                where = ", ".join(f"${a}/d = {b[a]:.3g}$" for a in ("y", "z") if a in b)
                out.append((b["label"], path, f"{b['label']} (bin {b.get('index', '?')}{', ' + where if where else ''})"))
        return out
    for path in sorted(run_dir.glob("vdf_*.csv")):
        if path.name not in NOT_BINS:
            label = path.stem[len("vdf_"):]
            out.append((label, path, label))
    return out


def _tail_curve(row: dict, side: str):
    c_from, c_to = row["c_from"], row["c_to"]
    if not (np.isfinite(c_from) and np.isfinite(c_to)) or c_to <= c_from:
        return None
    a = np.linspace(c_from, c_to, 60)
    p = row["C"] * np.exp(-row["gamma"] * a ** row["alpha"])
    return (-a[::-1], p[::-1]) if side == "left" else (a, p)


def _tails_for(tails: dict, label: str, comp: str) -> list:
    if not tails or "bin" not in tails:
        return []
    rows = []
    for i in range(len(tails["bin"])):
        if str(tails["bin"][i]) == label and str(tails["component"][i]) == comp and str(tails["status"][i]) == "fitted":
            rows.append({k: tails[k][i] for k in tails})
    return rows


def _draw_bin(path: Path, out: Path, title: str, label: str, tails: dict) -> None:
    table = read_csv(path)
    comps = [a for a in AXES if f"P_{a}" in table]
    c = table["c"]
    with figure(out, "vdf") as fig:
        axes = fig.subplots(2, len(comps), squeeze=False)
        for j, comp in enumerate(comps):
            P = table[f"P_{comp}"]
            err = table.get(f"P_{comp}_err_block", table.get(f"P_{comp}_err"))
            counts = table.get(f"n_{comp}", P)
            seen = counts > 0
            lo, hi = (c[seen].min() - 0.5, c[seen].max() + 0.5) if seen.any() else (-4.0, 4.0)
            for row, ax in enumerate(axes[:, j]):
                show = seen if row == 1 else np.ones_like(seen)
                errorbar(ax, c[show], P[show], err[show] if err is not None else None, fmt="o", ms=2.2, color="k",
                         elinewidth=0.6, label="data")
                if "gauss" in table:
                    ax.plot(c, table["gauss"], "-", color="0.5", lw=1.0, label="Gaussian")
                for fit in _tails_for(tails, label, comp):
                    curve = _tail_curve(fit, str(fit["side"]))
                    if curve is None:
                        continue
                    ls, colour, name = METHOD_STYLE.get(str(fit["method"]), ("-.", "C2", str(fit["method"])))
                    ax.plot(*curve, ls, color=colour, lw=1.3,
                            label=f"{name} {fit['side']}: $\\alpha = {fit['alpha']:.3g}\\pm{fit['alpha_err']:.2g}$")
                ax.set_xlabel(rf"$c_{comp} = u_{comp}/\sigma_{comp}$")
                ax.set_ylabel(rf"$P(c_{comp})$")
                if row == 0:
                    ax.set_xlim(max(lo, -5.0), min(hi, 5.0))
                    ax.set_ylim(bottom=0.0)
                    minor(ax)
                else:
                    ax.set_yscale("log")
                    ax.set_xlim(lo, hi)
                    positive = P[P > 0]
                    if positive.size:
                        ax.set_ylim(positive.min() / 3.0, positive.max() * 3.0)
            axes[1, j].legend(loc="lower center", fontsize=6)
        fig.suptitle(f"velocity distributions, {title}")


def _draw_moments(run_dir: Path, out: Path) -> bool:
    table = read_csv(run_dir / "vdf_moments.csv")
    if not table or len(table.get("y", ())) == 0:
        return False
    comps = [a for a in AXES if (table["component"] == a).any()]
    if "z" not in table:
        if len(np.unique(table["y"])) < 2:
            return False
        with figure(out, "moments") as fig:
            axes = fig.subplots(1, 2)
            for k, comp in enumerate(comps):
                sel = table["component"] == comp
                for ax, name in zip(axes, ("skewness", "kurtosis")):
                    errorbar(ax, table["y"][sel], table[name][sel], table[name + "_err"][sel], fmt="os^"[k] + "-",
                             ms=3.5, color=f"C{k}", label=f"${comp}$", mfc="none" if k else None)
            axes[0].axhline(0.0, color="0.5", lw=0.8)
            axes[1].axhline(3.0, color="0.5", lw=0.8, label="Gaussian")
            axes[0].set_ylabel(r"skewness $s_i$ (eq. 3.6)")
            axes[1].set_ylabel(r"kurtosis $\kappa_i$ (eq. 3.5)")
            for ax in axes:
                ax.set_xlabel(LABEL["y"])
                ax.legend(loc="best")
                minor(ax)
        return True
    ys, zs = np.unique(table["y"]), np.unique(table["z"])
    with figure(out, "moments_map") as fig:
        axes = fig.subplots(2, len(comps), squeeze=False)
        for j, comp in enumerate(comps):
            sel = table["component"] == comp
            iy, iz = np.searchsorted(ys, table["y"][sel]), np.searchsorted(zs, table["z"][sel])
            for i, (name, centre, cmap) in enumerate((("skewness", 0.0, "RdBu_r"), ("kurtosis", 3.0, "RdBu_r"))):
                grid = np.full((len(ys), len(zs)), np.nan)
                grid[iy, iz] = table[name][sel]
                span = np.nanmax(np.abs(grid - centre)) if np.isfinite(grid).any() else 1.0
                mesh = axes[i, j].pcolormesh(ys, zs, grid.T, shading="nearest", cmap=cmap,
                                             vmin=centre - span, vmax=centre + span)
                axes[i, j].set_aspect("equal")
                axes[i, j].set_xlabel(LABEL["y"])
                axes[i, j].set_ylabel(LABEL["z"])
                symbol = "s" if i == 0 else r"\kappa"
                colorbar(fig, mesh, axes[i, j], f"${symbol}_{comp}$")
        fig.suptitle(r"skewness $s_i$ (top; 0 for a Gaussian) and kurtosis $\kappa_i$ (bottom; 3) per bin (eqs. 3.5-3.6)")
    return True


def draw(run_dir: Path) -> list:
    """vdf_<bin>.png per distribution file and vdf_moments.png; [] if vdf has not been run."""
    run_dir = Path(run_dir)
    summary = read_toml(run_dir / "vdf_summary.toml")
    tails = read_csv(run_dir / "vdf_tails.csv", text="status") if (run_dir / "vdf_tails.csv").exists() else {}
    paths = []
    for label, path, title in _bins(run_dir, summary):
        out = path.with_suffix(".png")
        _draw_bin(path, out, title, label, tails)
        paths.append(out)
    if (run_dir / "vdf_moments.csv").exists():
        out = run_dir / "vdf_moments.png"
        if _draw_moments(run_dir, out):
            paths.append(out)
    return paths
