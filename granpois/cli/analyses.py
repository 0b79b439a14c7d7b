"""`granpois bin`, `vdf` and `spectrum RUN_DIR`: the analyses of a run directory, as commands.

bin: mean fields per bin and whole-run quantities; vdf: velocity distributions per bin (docs/vdf.md);
spectrum: density-wave power spectra and pattern labels (docs/spectrum.md). Their options and what
they compute, write and print come from granpois.analysis.registry, as for a sweep point's analyses.
Only click is imported at the top; numpy, h5py and the analyses load when a command runs, so that
`granpois --help` stays instant. Errors print one line: exit code 2 for bad options or run directories,
1 for other granpois errors. Registered by granpois.cli.
"""

from __future__ import annotations

import click

from ..analysis import registry
from .common import RUN_DIR, command_line, guarded

_REPORT = registry.Reporter(say=lambda text: click.echo(text, err=True), warn=lambda text: click.echo(text, err=True),
                            out=click.echo)


def analysis_command(analysis: registry.Analysis):
    """A click command running `analysis` on RUN_DIR with its registry options; the decorated function
    gives the name and the help text."""

    def decorate(fn):
        def callback(run_dir, **values):
            command = command_line(click.get_current_context())
            guarded(lambda: analysis.run(run_dir, values, command=command, report=_REPORT))

        return click.Command(analysis.name, callback=callback, help=fn.__doc__,
                             params=[click.Argument(["run_dir"], type=RUN_DIR), *analysis.params])

    return decorate


@analysis_command(registry.BIN)
def bin_():
    """Mean fields per bin, flow rate, Knudsen number, slip and wall temperature, with error bars.

    Writes fields.csv, energy.csv and summary.toml into RUN_DIR, or --out DIR (replacing those of an
    earlier bin).
    """


@analysis_command(registry.VDF)
def vdf():
    """Velocity distributions P(u_i/sigma_i) per bin, kurtosis and skewness, stretched-exponential tails
    and bimodality of P(u_y), with error bars (thesis §3.3, §5.2).

    Writes vdf_<bin>.csv per chosen bin, vdf_moments.csv, vdf_tails.csv and vdf_summary.toml into RUN_DIR,
    or --out DIR (replacing those of an earlier vdf).
    """


@analysis_command(registry.SPECTRUM)
def spectrum():
    """Density-wave power spectra of a run: dominant modes per slice and a pattern label per frame.

    Writes spectrum_modes.csv, spectrum_keymodes.csv, spectrum_labels.csv and spectrum_summary.toml
    (and spectrum.h5 with --at) into RUN_DIR, or --out DIR. The label is a heuristic reading of the modes.
    """
