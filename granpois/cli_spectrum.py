"""`granpois spectrum RUN_DIR`: density-wave power spectra, dominant modes and pattern labels (docs/SPECTRUM.md).

Only click is imported here; numpy, h5py and the analysis load when the command runs, so that
`granpois --help` stays instant. Errors print one line: exit code 2 for bad options or run directories.
"""

from __future__ import annotations

import shlex
from pathlib import Path

import click

EXIT_ERROR, EXIT_USAGE = 1, 2


def _command_line(ctx: click.Context) -> str:
    """The invocation as typed (options given on the command line only), for the summary."""
    parts = ["granpois", "spectrum", str(ctx.params["run_dir"])]
    for param in ctx.command.params:
        if param.name == "run_dir" or ctx.get_parameter_source(param.name) != click.core.ParameterSource.COMMANDLINE:
            continue
        flag, value = param.opts[0], ctx.params[param.name]
        if isinstance(value, bool):  # a flag (--plot)
            parts.append(flag)
            continue
        for v in value if param.multiple else (value,):
            parts += [flag, f"{v:g}" if isinstance(v, float) else str(v)]
    return shlex.join(parts)


@click.command("spectrum")
@click.argument("run_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--from", "t_from", type=float, help="Analyse frames with t >= this time (skip the transient).")
@click.option("--to", "t_to", type=float, help="Analyse frames with t <= this time.")
@click.option("--at", "at", type=float, multiple=True, metavar="T",
              help="Write the density fields and full spectra of the frame nearest T to spectrum.h5 (repeatable).")
@click.option("--grid", "grid", multiple=True, metavar="[PLANE=]N1,N2",
              help="Cells of the density grid along the plane's two axes (xy, xz, yz; repeatable). "
                   "Default: cells of width closest to 1.5 d within [d, 2d] (eq. 2.22).")
@click.option("--slices", "slices", multiple=True, metavar="[PLANE=]N[:I,J,...]",
              help="3D: N slabs across the plane's normal axis and the 1-based slabs analysed, e.g. 30:7,15,22 "
                   "(repeatable per plane). Default: an odd N of width per eq. 2.22, the centre slab and two "
                   "equidistant from it.")
@click.option("--wall-span", type=click.Choice(["centres", "walls"]), default="centres", show_default=True,
              help="Walled axes gridded over [d/2, W-d/2] where centres can be, or wall to wall [0, W].")
@click.option("--top", type=int, default=5, show_default=True, help="Leading modes written per slice and frame.")
@click.option("--peak-fraction", type=float, default=0.2, show_default=True,
              help="Peaks below this fraction of the leading power are secondary (noise), not dominant.")
@click.option("--min-snr", type=float, default=10.0, show_default=True,
              help="A dominant mode's power is at least this many times its shot noise (randomly placed particles).")
@click.option("--plot", "plot", is_flag=True, help="Also draw spectrum_labels.png and the (k1, k2) maps of the --at "
              "frames (else of the last frame) (needs granpois[plot]).")
def spectrum(run_dir, t_from, t_to, at, grid, slices, wall_span, top, peak_fraction, min_snr, plot):
    """Density-wave power spectra of a run: dominant modes per slice and a pattern label per frame.

    Writes spectrum_modes.csv, spectrum_keymodes.csv, spectrum_labels.csv and spectrum_summary.toml
    (and spectrum.h5 with --at) into RUN_DIR. The label is a heuristic reading of the modes.
    """
    command = _command_line(click.get_current_context())

    def action():
        from .analysis.spectrum import HEURISTIC, Options, run_spectrum

        if plot:  # a missing matplotlib is reported before any work is done
            from .plots import require_matplotlib

            require_matplotlib()
        options = Options(t_from=t_from, t_to=t_to, at=tuple(at), grid=tuple(grid), slices=tuple(slices),
                          wall_span=wall_span, top=top, peak_fraction=peak_fraction, min_snr=min_snr)
        summary = run_spectrum(run_dir, options, command=command)
        info = summary["spectrum"]
        counts = ", ".join(f"{k} {v}" for k, v in summary["label_counts"].items() if v)
        click.echo(f"spectrum: {info['frames']} frames (t = {info['first_time']:.6g} to {info['last_time']:.6g}), "
                   f"{len(summary['slices'])} slice(s); labels: {counts}")
        click.echo(f"note: {HEURISTIC}")
        for name in summary["outputs"].values():
            click.echo(f"wrote {Path(run_dir) / name}")
        click.echo(f"wrote {Path(run_dir) / 'spectrum_summary.toml'}")
        if plot:
            from .plots import plot_spectrum

            for png in plot_spectrum(run_dir):
                click.echo(f"wrote {png}")

    from .cli import _guarded

    _guarded(action)

