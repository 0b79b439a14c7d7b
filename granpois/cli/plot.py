"""`granpois plot PATH` (figures of a run's tables, or of a sweep) and `granpois export RUN_DIR` (frames for viewers).

Only click is imported here; matplotlib, gsd, numpy and h5py load when a command runs, so that
`granpois --help` stays instant. Errors print one line: exit code 2 for bad options or run
directories, 1 for other granpois errors, among them a missing optional dependency (matplotlib for
plots, gsd for GSD export), whose message says what to install. Registered by granpois.cli.
"""

from __future__ import annotations

from pathlib import Path

import click

from .common import guarded, run_dir_argument

FAMILIES = ("fields", "energy", "vdf", "spectrum", "snapshot")


def _is_sweep(path: Path) -> bool:
    return any(path.glob("*/config.toml")) or any(path.glob("*/*/config.toml")) or any(path.glob("*/*/*/config.toml"))


@click.command("plot")
@click.argument("path", type=click.Path(file_okay=False, path_type=Path))
@click.option("--only", metavar="LIST", help=f"Comma-separated families to draw: {', '.join(FAMILIES)} (default: all "
              "whose tables exist).")
@click.option("--at", "at", type=float, multiple=True, metavar="T",
              help="Snapshot (and spectrum map) at the frame nearest T (repeatable). Default: the last frame; "
                   "spectrum maps default to the frames of spectrum.h5.")
@click.option("--color", "colour", type=click.Choice(["speed", "fluct"]), default="speed", show_default=True,
              help="Colour particles in snapshots by |v| or by the fluctuation |v - U| (U from fields.csv if present).")
@click.option("--x", "x_key", metavar="KEY", help="Sweep: the swept key on the x axis (a config key such as W_d, "
              "e_n, or a summary quantity such as Kn).")
@click.option("--y", "y_key", metavar="KEY", help="Sweep: the summary quantity on the y axis, e.g. Q, T_max/T_0, U_w.")
@click.option("--by", "by_key", metavar="KEY", help="Sweep: one line per value of this key, e.g. beta_w.")
@click.option("--logx/--linx", default=None, help="Sweep: logarithmic x axis (default: if x spans more than 20x).")
@click.option("--logy", is_flag=True, help="Sweep: logarithmic y axis.")
def plot(path, only, at, colour, x_key, y_key, by_key, logx, logy):
    """Draw PNGs of every table in a run directory (fields, E(t), VDFs, moments, spectra, labels,
    particle snapshots), next to the tables; or, for a sweep directory, a summary quantity against a
    swept key (--x KEY --y KEY [--by KEY]). Prints the paths written.
    """

    def action():
        from ..errors import ConfigError, RunDirError
        from ..plots import plot_run, plot_sweep, require_matplotlib

        require_matplotlib()
        if not path.is_dir():
            raise RunDirError(f"PATH {path}: no such directory")
        sweep_opts = [name for name, v in (("--x", x_key), ("--y", y_key), ("--by", by_key)) if v]
        if (path / "run.h5").exists():
            if sweep_opts:
                raise ConfigError(f"{', '.join(sweep_opts)}: for a sweep directory; {path} is a run directory")
            families = FAMILIES
            if only:
                families = tuple(f.strip() for f in only.split(",") if f.strip())
                bad = [f for f in families if f not in FAMILIES]
                if bad:
                    raise ConfigError(f"--only {only!r}: {bad[0]!r} is not one of {', '.join(FAMILIES)}")
            paths = plot_run(path, only=families, at=at, colour=colour)
            if not paths:
                click.echo(f"granpois plot: nothing to draw in {path}", err=True)
            for p in paths:
                click.echo(f"wrote {p}")
            return
        if not _is_sweep(path):
            raise RunDirError(f"{path}: not a run directory (no run.h5) and no run directories below it")
        if not (x_key and y_key):
            raise ConfigError(f"{path} is a sweep directory: give --x KEY --y KEY (e.g. --x Kn --y Q --by beta_w)")
        out, notes = plot_sweep(path, x_key, y_key, by=by_key, logx=logx, logy=logy)
        for text in notes:
            click.echo(f"note: {text}", err=True)
        click.echo(f"wrote {out}")

    guarded(action)


@click.command("export")
@run_dir_argument()
@click.option("--format", "fmt", type=click.Choice(["xyz", "gsd"]), required=True,
              help="Extended XYZ (text; OVITO, ASE) or GSD (binary; OVITO, HOOMD-blue, freud).")
@click.option("--every", type=int, default=1, show_default=True, metavar="K", help="Write every K-th frame.")
@click.option("--from", "t_from", type=float, metavar="T0", help="First frame time (default: the first frame).")
@click.option("--to", "t_to", type=float, metavar="T1", help="Last frame time (default: the last frame).")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path),
              help="Output file (default RUN_DIR/frames.xyz or RUN_DIR/frames.gsd).")
def export(run_dir, fmt, every, t_from, t_to, out):
    """Write a run's frames for particle viewers: box, periodicity, radius d/2 and velocity of every
    particle, so that OVITO shows disks/spheres to scale in the right cell.
    """

    def action():
        from .. import export as exporter

        path, frames = exporter.export(run_dir, fmt, every=every, t_from=t_from, t_to=t_to, out=out)
        click.echo(f"wrote {path} ({frames} frames)")

    guarded(action)
