"""Mean fields of `granpois bin` (fields.csv): U_x, T and nu across the channel with error bars.

Channel and plates: three panels against y (T with its components T_xx, T_yy (, T_zz)). Duct: y-z colour
maps of the three fields (fields.png) and their profiles through the duct's centre along y and along
z (fields_profiles.png). A periodic box binned as one bin has no profile to draw.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._common import LABEL, colorbar, errorbar, figure, minor, read_csv

FIELDS = ("Ux", "T", "nu")
COMPONENT_STYLE = {"Txx": ("--", r"$T_{xx}$"), "Tyy": (":", r"$T_{yy}$"), "Tzz": ("-.", r"$T_{zz}$")}


def _box(run_dir: Path):
    from ..config import load
    from ..errors import GranpoisError

    try:
        return load(Path(run_dir) / "config.toml").box
    except (OSError, GranpoisError):  # a table without its config still plots, with the axes the data give
        return None


def _profiles(fig, table: dict, coord: str, box_len, title: str | None = None) -> None:
    axes = fig.subplots(1, 3)
    y = table[coord]
    for ax, name in zip(axes, FIELDS):
        errorbar(ax, y, table[name], table.get(name + "_err"), fmt="o-", ms=3, color="k",
                 label=r"$T$" if name == "T" else None)
        if name == "T":
            for comp, (ls, lab) in COMPONENT_STYLE.items():
                if comp in table:
                    ax.plot(y, table[comp], ls, color="0.45", lw=1.0, label=lab)
            ax.legend(loc="best")
        ax.set_xlabel(LABEL[coord])
        ax.set_ylabel(LABEL[name])
        if box_len is not None:
            ax.set_xlim(0.0, box_len)
        minor(ax)
    if title:
        fig.suptitle(title)


def _grid(table: dict):
    """Unique y, z centres and a function reshaping a column to (ny, nz) (rows run over z fastest)."""
    ys, zs = np.unique(table["y"]), np.unique(table["z"])
    ny, nz = len(ys), len(zs)
    return ys, zs, (lambda col: np.asarray(col, dtype=np.float64).reshape(ny, nz))


def centre_line(table: dict, along: str):
    """The profile along `along` through the centre of the other axis: the central row, or the mean of two."""
    ys, zs, grid = _grid(table)
    other = zs if along == "y" else ys
    n = len(other)
    rows = [n // 2] if n % 2 else [n // 2 - 1, n // 2]
    out = {along: ys if along == "y" else zs}
    for name in FIELDS:
        v, e = grid(table[name]), grid(table.get(name + "_err", np.full(len(table[name]), np.nan)))
        if along == "y":
            v, e = v[:, rows], e[:, rows]
        else:
            v, e = v[rows, :].T, e[rows, :].T
        out[name] = v.mean(axis=1)
        out[name + "_err"] = np.sqrt((e**2).sum(axis=1)) / len(rows)  # an upper bound if the rows correlate
    return out, other[rows].mean()


def draw(run_dir: Path) -> list:
    """fields.png (and fields_profiles.png in the duct) from fields.csv; [] if there is none or one bin."""
    run_dir = Path(run_dir)
    path = run_dir / "fields.csv"
    if not path.exists():
        return []
    table = read_csv(path)
    if not table or len(table.get("nu", ())) < 2:
        return []
    box = _box(run_dir)
    out = run_dir / "fields.png"
    if "z" not in table:
        with figure(out, "fields") as fig:
            _profiles(fig, table, "y", box[1] if box else None)
        return [out]

    ys, zs, grid = _grid(table)
    with figure(out, "fields") as fig:
        axes = fig.subplots(1, 3)
        for ax, name in zip(axes, FIELDS):
            mesh = ax.pcolormesh(ys, zs, grid(table[name]).T, shading="nearest", cmap="viridis")
            ax.set_aspect("equal")
            if box:
                ax.set_xlim(0.0, box[1])
                ax.set_ylim(0.0, box[2])
            ax.set_xlabel(LABEL["y"])
            ax.set_ylabel(LABEL["z"])
            colorbar(fig, mesh, ax, LABEL[name])
    paths = [out]
    prof = run_dir / "fields_profiles.png"
    with figure(prof, "profiles") as fig:
        axes = fig.subplots(1, 3)
        for along, style, other in (("y", "o-", "z"), ("z", "s--", "y")):
            line, at = centre_line(table, along)
            for ax, name in zip(axes, FIELDS):
                errorbar(ax, line[along], line[name], line[name + "_err"], fmt=style, ms=3,
                         label=f"along ${along}$ at ${other}/d = {at:.3g}$")
        for ax, name in zip(axes, FIELDS):
            ax.set_xlabel(r"$y/d$, $z/d$")
            ax.set_ylabel(LABEL[name])
            minor(ax)
        axes[0].legend(loc="best")
    paths.append(prof)
    return paths
