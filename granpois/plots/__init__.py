"""Figures of every table granpois writes, and particle snapshots: PNGs next to the tables in the run directory.

One module per family of tables; each `draw(run_dir, ...)` returns the paths it wrote, [] when its
tables are not there:

| module | reads | writes |
|---|---|---|
| `fields` | fields.csv (bin) | fields.png (duct: + fields_profiles.png) |
| `energy` | energy.csv (bin), else run.h5 | energy.png |
| `vdf` | vdf_<bin>.csv, vdf_moments.csv, vdf_tails.csv (vdf) | vdf_<bin>.png, vdf_moments.png |
| `spectrum` | spectrum_*.csv, spectrum.h5 (spectrum), run.h5 | spectrum_labels.png, spectrum_<t>_<plane>.png |
| `snapshot` | run.h5 | snapshot_<t>.png (3D: + density_<t>.png) |
| `sweep` | config.toml, summary.toml of the runs below a directory | sweep_<y>_vs_<x>[_by_<key>].png |

matplotlib is an optional extra (`pip install 'granpois[plot]'`), imported only when a figure is drawn;
without it every entry point raises granpois.optional.MissingDependency (exit code 1 on the command
line) before doing any work. Figures are drawn on the Agg canvas (headless), with fixed sizes
(`_common.SIZES`, `pixels(kind)`).
"""

from __future__ import annotations

from pathlib import Path

from ._common import SIZES, pixels, require_matplotlib  # noqa: F401

FAMILIES = ("fields", "energy", "vdf", "spectrum", "snapshot")


def plot_bin(run_dir) -> list:
    """fields.png (+ fields_profiles.png in the duct) and energy.png from bin's tables."""
    from . import energy, fields

    require_matplotlib()
    return fields.draw(Path(run_dir)) + energy.draw(Path(run_dir))


def plot_vdf(run_dir) -> list:
    """vdf_<bin>.png per distribution and vdf_moments.png from vdf's tables."""
    from . import vdf

    require_matplotlib()
    return vdf.draw(Path(run_dir))


def plot_spectrum(run_dir, at=()) -> list:
    """spectrum_labels.png and the (k1, k2) maps (spectrum.h5's frames, `at`, or the last analysed frame)."""
    from . import spectrum

    require_matplotlib()
    return spectrum.draw(Path(run_dir), at=tuple(at))


def plot_snapshots(run_dir, at=(), colour: str = "speed") -> list:
    """snapshot_<t>.png (3D: + density_<t>.png) at the frames nearest `at` (default: the last frame)."""
    from . import snapshot

    require_matplotlib()
    return snapshot.draw(Path(run_dir), at=tuple(at), colour=colour)


# a table of each analysis, and the command that writes it again
TABLES = (("fields.csv", "bin"), ("vdf_summary.toml", "vdf"), ("spectrum_summary.toml", "spectrum"))


def stale_tables(run_dir) -> list[str]:
    """A warning for each analysis whose tables were written before run.h5 last changed (the run
    went on, or was run again, after the analysis), naming the command that refreshes them."""
    run_dir = Path(run_dir)
    try:
        run_written = (run_dir / "run.h5").stat().st_mtime_ns
    except OSError:
        return []
    out = []
    for table, command in TABLES:
        path = run_dir / table
        if path.exists() and path.stat().st_mtime_ns < run_written:
            out.append(f"{table} is older than run.h5's last frames (the run went on after `granpois {command}`): its "
                       f"figures show the earlier frames; refresh with `granpois {command} {run_dir}`")
    return out


def plot_run(run_dir, *, only=FAMILIES, at=(), colour: str = "speed") -> list:
    """Every figure whose tables exist in run_dir (families in `only`); returns the PNG paths.
    Tables older than run.h5's last frames are drawn, with a warning on stderr (stale_tables)."""
    import sys

    require_matplotlib()
    run_dir = Path(run_dir)
    for text in stale_tables(run_dir):
        print(f"granpois plot: warning: {text}", file=sys.stderr, flush=True)
    paths = []
    if "fields" in only or "energy" in only:
        from . import energy, fields

        paths += fields.draw(run_dir) if "fields" in only else []
        paths += energy.draw(run_dir) if "energy" in only else []
    if "vdf" in only:
        paths += plot_vdf(run_dir)
    if "spectrum" in only:
        paths += plot_spectrum(run_dir, at=at)
    if "snapshot" in only:
        paths += plot_snapshots(run_dir, at=at, colour=colour)
    return paths


def plot_sweep(sweep_dir, x: str, y: str, by: str | None = None, logx: bool | None = None, logy: bool = False):
    """A summary quantity against a swept key over the runs below sweep_dir: (png path, notes)."""
    from . import sweep

    require_matplotlib()
    return sweep.draw(Path(sweep_dir), x, y, by=by, logx=logx, logy=logy)
