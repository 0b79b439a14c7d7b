"""docs/lammps_speed_error.png: relative standard error against CPU seconds, granpois and LAMMPS at
each stiffness, for the HCS cooling coefficient and the channel's key quantities (matplotlib, headless)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

FIGURE = Path("docs/lammps_speed_error.png")


def _line(ax, cpu_points, rel_points, a, label, color, marker):
    ax.loglog(cpu_points, rel_points, marker, color=color, ms=4, label=label)
    grid = np.geomspace(min(cpu_points) / 3, max(max(cpu_points), (a / 0.01) ** 2) * 1.5, 50)
    ax.loglog(grid, a / np.sqrt(grid), "-", lw=0.8, color=color)


def _hcs_panel(ax, hcs: dict, colors) -> None:
    entries = [("granpois", hcs["granpois"], "k")] + [
        (f"LAMMPS t_c/t_free = {e['stiffness']:g}", e, c) for e, c in zip(hcs["lammps"], colors)]
    for label, e, color in entries:
        z = e["zeta"]
        a = z["sd"] / abs(z["value"]) * np.sqrt(e["cpu_per_replica"])
        _line(ax, [e["cpu_s"]], [z["se"] / abs(z["value"])], a, label, color, "o")
    ax.set_title(f"HCS (3D, N = {hcs['N']}): cooling coefficient zeta*", fontsize=9)


def _wall_panel(ax, scene: dict, key: str, title: str, colors) -> None:
    entries = [("granpois", scene["granpois"], "k")] + [
        (f"LAMMPS t_c/t_free = {e['stiffness']:g}", e, c) for e, c in zip(scene["lammps"], colors)]
    for label, e, color in entries:
        cpu = [lv["cpu_s"] for lv in e["levels"]]
        rel = [lv[key] for lv in e["levels"]]
        k = e["key"][key]
        a = k["se"] / abs(k["value"]) * np.sqrt(e["cpu_s"])  # the whole run's prefactor, as bench.speed_error
        _line(ax, cpu, rel, a, label, color, "o")
    ax.set_title(title, fontsize=9)


def draw(data: dict, path: Path = FIGURE) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .scenes import KEY

    colors = ["tab:blue", "tab:orange", "tab:red", "tab:purple"]
    scenes = list(data["wall_scenes"].items())
    panels = 1 + len(KEY) * len(scenes)
    cols = 2
    rows = (panels + 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(10, 4 * rows), squeeze=False)
    axes = axes.ravel()
    _hcs_panel(axes[0], data["hcs"], colors)
    i = 1
    for name, scene in scenes:
        for key, label in KEY.items():
            _wall_panel(axes[i], scene, key, f"{name} (N = {scene['N']}): {label}", colors)
            i += 1
    for ax in axes[:i]:
        ax.axhline(0.01, color="grey", lw=0.6, ls="--")
        ax.set_xlabel("CPU seconds (one core)")
        ax.set_ylabel("relative standard error")
        ax.legend(fontsize=6)
    for ax in axes[i:]:
        ax.axis("off")
    fig.suptitle(f"granpois (event-driven) and LAMMPS {data['lammps']['lammps']} granular (dt = t_c/50): "
                 "points measured, lines a/sqrt(CPU), dashed 1 %", fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
