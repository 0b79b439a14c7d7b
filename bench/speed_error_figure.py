"""docs/speed_error.png: the figure of `make speed-error` (matplotlib, headless)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

FIGURE = Path("docs/speed_error.png")


def _law_panel(ax, law: dict, names: list[str], title: str) -> None:
    """Relative standard error against CPU time, the fitted a/sqrt(cpu), and the 1 % and 0.1 % lines."""
    for name in names:
        for obs, s in law[name]["observables"].items():
            cpu = np.array([lv["cpu_s"] for lv in s["levels"]])
            key = "se_jackknife" if "se_jackknife" in s["levels"][0] else "se_spread"
            rel = np.array([lv[key] for lv in s["levels"]], float) / abs(s["value"])
            line, = ax.loglog(cpu, rel, "o", ms=4, label=f"{name}: {obs}")
            spread = np.array([np.nan if lv.get("se_spread") is None else lv["se_spread"] for lv in s["levels"]], float)
            if key == "se_jackknife":
                ax.loglog(cpu, spread / abs(s["value"]), "x", ms=5, color=line.get_color())
            grid = np.geomspace(cpu.min(), max(cpu.max(), s["cpu_0.1pct"] or cpu.max()), 50)
            ax.loglog(grid, s["fit"]["a_fixed"] / np.sqrt(grid) / abs(s["value"]), "-", lw=0.8, color=line.get_color())
    for level in (0.01, 0.001):
        ax.axhline(level, color="grey", lw=0.6, ls="--")
    ax.set_xlabel("CPU time [s]")
    ax.set_ylabel("relative standard error")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=6)


def _tc_panel(ax, tc: dict) -> None:
    rows = [r for r in tc["rows"][1:] if "speedup" in r]
    for obs in ("E", "U", "omega"):
        ax.errorbar([r["speedup"] for r in rows], [100 * r[obs + "_bias"] for r in rows],
                    yerr=[100 * r[obs + "_bias_err"] for r in rows], fmt="o-", ms=4, label=obs)
    for r in rows:
        ax.annotate(f"{r['t_c']:g}", (r["speedup"], 100 * r["omega_bias"]), fontsize=6)
    ax.axhline(0, color="grey", lw=0.6)
    ax.set_xlabel("speed-up (CPU per unit time at t_c = 1e-9 / at t_c)")
    ax.set_ylabel("bias against t_c = 1e-9 [%]")
    ax.set_title("TC model: bias against speed (labels: t_c)", fontsize=9)
    ax.legend(fontsize=6)


def _frames_panel(ax, fr: dict) -> None:
    rows = fr["rows"]
    dt = [r["frame_dt"] for r in rows]
    ax.semilogx(dt, [100 * r["T_profile_rel_err_at_budget"] for r in rows], "o-", ms=4, label="T(y) profile (rms)")
    ax.semilogx(dt, [100 * r["T_0_rel_err_at_budget"] for r in rows], "s-", ms=4, label="T_0")
    ax.set_xlabel("frame interval")
    ax.set_ylabel(f"relative error at {fr['budget_s']:g} s CPU [%]")
    twin = ax.twinx()
    twin.semilogx(dt, [100 * r["frame_cost_fraction"] for r in rows], "k--", lw=0.8)  # from the cost fit
    twin.set_ylabel("share of CPU spent on frames [%] (dashed)")
    ax.set_title("frame interval: error for fixed CPU time", fontsize=9)
    ax.legend(fontsize=6)


def _n_panel(ax, kn: dict) -> None:
    for dim, rows in kn["dims"].items():
        ax.errorbar([r["N"] for r in rows], [100 * r["vs_enskog"] for r in rows],
                    yerr=[100 * r["vs_enskog_err"] for r in rows], fmt="o-", ms=4, label=f"{dim}D, against Enskog")
    ax.set_xscale("log")
    ax.axhline(0, color="grey", lw=0.6)
    ax.set_xlabel("N")
    ax.set_ylabel("collision frequency / Enskog - 1 [%]")
    ax.set_title(f"finite size: periodic box, nu = {kn['nu']}", fontsize=9)
    ax.legend(fontsize=6)


def _bins_panel(ax, kb: dict, names: tuple, where: str) -> None:
    rows = kb["rows"]
    w = [r["width"] for r in rows]
    for obs, mark in zip(names, "os^"):
        c0 = kb["fits"][obs]["limit"]
        line, = ax.loglog(w, [abs(r[obs + "_bias"]) / abs(c0) for r in rows], mark + "-", ms=4, label=f"|bias| {obs}")
        ax.loglog(w, [r[obs + "_err"] / abs(c0) for r in rows], mark + ":", ms=3, color=line.get_color())
    ax.set_xlabel("bin width [d]")
    ax.set_ylabel("relative |bias| (solid), noise (dotted)")
    ax.set_title(f"bin width, {where}: bias and noise at {kb['cpu_s']:.0f} s CPU", fontsize=9)
    ax.legend(fontsize=6)


def draw(data: dict, path: Path | None = None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 4, figsize=(20, 9))
    law, knobs = data["law"], data["knobs"]
    flows = [n for n in law if "periodic" not in n]
    for ax, name in zip(axes[0, :2], flows):
        _law_panel(ax, law, [name], f"{name}: o jackknife, x spread of windows; lines a/sqrt(cpu)")
    _law_panel(axes[0, 2], law, [n for n in law if "periodic" in n], "periodic box: collision frequency")
    _tc_panel(axes[0, 3], knobs["t_c"])
    _frames_panel(axes[1, 0], knobs["frame_dt"])
    _n_panel(axes[1, 1], knobs["N"])
    _bins_panel(axes[1, 2], knobs["bin_width"], ("U_0", "T_0"), "centreline")
    _bins_panel(axes[1, 3], knobs["bin_width"], ("y_walls.U_w",), "wall bin")
    fig.tight_layout()
    path = path or FIGURE
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
