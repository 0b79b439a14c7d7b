"""What every plot shares: the lazy matplotlib import, the figure sizes, the thesis style, table readers.

Figures are drawn on matplotlib's Agg canvas directly (`Figure` + `FigureCanvasAgg`, never pyplot),
so plotting is headless, changes no global backend or rcParams, and works the same in a batch job,
a test and a notebook. Every figure has a fixed size in inches at DPI dots per inch, so a PNG's pixel
size is known from its kind (`pixels`), and is written atomically (temporary file + rename).
"""

from __future__ import annotations

import contextlib
import csv
from pathlib import Path

import numpy as np

from ..io.files import replacing
from ..optional import PLOT_HINT, require

DPI = 120

# Figure sizes in inches, by kind; pixels = inches x DPI.
SIZES = {
    "fields": (10.0, 3.4),  # U_x, T, nu across the channel (duct: y-z maps)
    "profiles": (10.0, 3.4),  # duct: profiles through the centre of the other axis
    "energy": (6.0, 3.6),
    "vdf": (9.0, 6.0),  # per bin: components x (linear, log)
    "moments": (9.0, 3.6),  # skewness and kurtosis per bin (duct: maps, taller)
    "moments_map": (9.0, 6.0),
    "labels": (8.0, 5.0),  # spectrum label time series + significance of the key modes
    "spectrum2d": (10.0, 4.0),  # one 2D frame: density and (k1, k2) map
    "spectrum3d": (10.0, 6.5),  # one plane of a 3D frame: densities and maps of its slices
    "snapshot2d": (10.0, 5.6),
    "snapshot3d": (10.0, 7.0),
    "density3d": (10.0, 7.0),
    "sweep": (6.0, 4.2),
}

STYLE = {
    "font.family": "serif",
    "font.size": 9,
    "axes.labelsize": 10,
    "axes.titlesize": 9,
    "legend.fontsize": 8,
    "mathtext.fontset": "cm",
    "axes.formatter.use_mathtext": True,
    "xtick.direction": "in",
    "ytick.direction": "in",
    "xtick.top": True,
    "ytick.right": True,
    "legend.frameon": False,
    "lines.linewidth": 1.2,
    "lines.markersize": 3.5,
    "errorbar.capsize": 2.0,
    "savefig.facecolor": "white",
    "figure.facecolor": "white",
    "image.cmap": "viridis",
}

AXES = ("x", "y", "z")

# Axis labels, thesis notation; d = m = g = 1 units written out (lengths in d, velocities in sqrt(g d)).
LABEL = {
    "x": r"$x/d$", "y": r"$y/d$", "z": r"$z/d$", "t": r"$t\,/\sqrt{d/g}$",
    "Ux": r"$U_x/\sqrt{gd}$", "Uy": r"$U_y/\sqrt{gd}$", "Uz": r"$U_z/\sqrt{gd}$",
    "T": r"$T/(gd)$", "nu": r"$\nu$", "E": r"$E/(gd)$", "n": r"$n\,d^{\,D}$",
}


def require_matplotlib():
    """The matplotlib module, or MissingDependency with the install hint (call before doing work)."""
    mpl = require("matplotlib", PLOT_HINT)
    require("matplotlib.figure", PLOT_HINT)
    require("matplotlib.backends.backend_agg", PLOT_HINT)
    return mpl


def pixels(kind: str) -> tuple:
    """(width, height) in pixels of a PNG of this kind."""
    w, h = SIZES[kind]
    return round(w * DPI), round(h * DPI)


@contextlib.contextmanager
def figure(path: Path, kind: str, size: tuple | None = None, dpi: int = DPI):
    """A constrained-layout Figure of SIZES[kind] (or `size`, inches) in the thesis style, saved to `path`
    as PNG at `dpi` on exit."""
    mpl = require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    with mpl.rc_context(STYLE):
        fig = Figure(figsize=size or SIZES[kind], dpi=dpi, layout="constrained")
        FigureCanvasAgg(fig)
        yield fig
        with replacing(path) as tmp:
            fig.savefig(tmp, format="png", dpi=dpi)


def read_csv(path: Path, text: str | None = None) -> dict:
    """A granpois CSV (`#` comment lines, then a header row): column -> array (float; strings kept as str).

    `text` names a free-text column: a row with more fields than the header (an unquoted comma in
    that column) has its surplus fields joined back into it.
    """
    with open(path, newline="") as f:
        lines = [line for line in f if not line.startswith("#")]
    rows = list(csv.reader(lines))
    if not rows:
        return {}
    names, body = rows[0], rows[1:]
    if text in names:
        k = names.index(text)
        extra = lambda r: len(r) - len(names)  # noqa: E731
        body = [r[:k] + [",".join(r[k:k + extra(r) + 1])] + r[k + extra(r) + 1:] if extra(r) > 0 else r for r in body]
    cols = list(zip(*body)) if body else [()] * len(names)
    out = {}
    for name, col in zip(names, cols):
        try:
            out[name] = np.array([float(v) if v != "" else np.nan for v in col], dtype=np.float64)
        except ValueError:
            out[name] = np.array(col, dtype=object)
    return out


def read_toml(path: Path) -> dict | None:
    """A TOML file as a dict, or None if it is missing or unreadable."""
    from ..config import tomllib

    try:
        return tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError):
        return None


def time_tag(t: float) -> str:
    """A frame time as it appears in file names: snapshot_t45.3.png."""
    return f"t{t:.6g}"


def nearest_frames(times: np.ndarray, at) -> list:
    """Sorted distinct indices of the frames nearest each time in `at`; ConfigError for a time outside the run."""
    from ..errors import ConfigError

    times = np.asarray(times, dtype=np.float64)
    if len(times) == 0:
        return []
    step = float(np.median(np.diff(times))) if len(times) > 1 else 0.0
    out = set()
    for t in at:
        if not np.isfinite(t):  # inf: the last frame
            out.add(len(times) - 1)
            continue
        if t < times[0] - step or t > times[-1] + step:
            raise ConfigError(f"--at {t:g}: outside the run's frames (t = {times[0]:.6g} .. {times[-1]:.6g})")
        out.add(int(np.argmin(np.abs(times - t))))
    return sorted(out)


def errorbar(ax, x, y, err, **kw):
    """Error bars that skip nan errors (a value without an error is still drawn)."""
    err = None if err is None else np.where(np.isfinite(err), err, 0.0)
    return ax.errorbar(x, y, yerr=err, **kw)


def minor(*axes):
    """Minor ticks on line plots (off by default: on maps and colour bars they cost time and say nothing)."""
    for ax in axes:
        ax.minorticks_on()


def colorbar(fig, mappable, ax, label: str):
    cb = fig.colorbar(mappable, ax=ax, shrink=0.85, pad=0.01)
    cb.set_label(label)
    return cb
