"""E(t) = sum |v|^2 / (dim N) per frame (thesis eqs. 2.28, 2.34), with bin's analysed window shaded.

From energy.csv when `granpois bin` has written it (then the window is known); otherwise straight
from the kinetic_energy observable in run.h5 (no window).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._common import LABEL, figure, minor, read_csv


def _from_run(run_dir: Path):
    from ..analysis.frames import open_run, read_observable

    if not (run_dir / "run.h5").exists():
        return None
    run = open_run(run_dir)
    ke = read_observable(run, "kinetic_energy")
    if ke is None or len(ke[0]) == 0:
        return None
    t = np.asarray(ke[0], dtype=np.float64)
    return t, 2.0 * np.asarray(ke[1], dtype=np.float64) / (run.dim * run.n), None


def draw(run_dir: Path) -> list:
    """energy.png; [] if neither energy.csv nor a run.h5 with frames is there."""
    run_dir = Path(run_dir)
    if (run_dir / "energy.csv").exists():
        table = read_csv(run_dir / "energy.csv")
        if not table or len(table.get("t", ())) == 0:
            return []
        data = table["t"], table["E"], table["in_window"].astype(bool)
    else:
        data = _from_run(run_dir)
        if data is None:
            return []
    t, E, inw = data
    out = run_dir / "energy.png"
    with figure(out, "energy") as fig:
        ax = fig.subplots()
        ax.plot(t, E, "-", color="k", lw=1.0)
        if inw is not None and inw.any():
            t0, t1 = t[inw][0], t[inw][-1]
            ax.axvspan(t0, t1, color="0.85", zorder=0, label="analysed window")
            mean = E[inw].mean()
            ax.axhline(mean, color="C3", lw=0.9, ls="--", label=rf"window mean $\langle E\rangle = {mean:.4g}$")
            ax.legend(loc="best")
        ax.set_xlabel(LABEL["t"])
        ax.set_ylabel(LABEL["E"])
        minor(ax)
        ax.set_xlim(t[0], t[-1] if t[-1] > t[0] else t[0] + 1.0)
    return [out]
