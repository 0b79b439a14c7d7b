"""The granpois command line: the click group, which gathers the commands of this package's modules.

Exit codes (granpois.errors): 0 done, 1 run failed (engine error), 2 bad input (config, options, run
directory), 75 interrupted by SIGTERM/Ctrl-C after writing a checkpoint (resume with `granpois resume
RUN_DIR`). The command modules import click and granpois.cli.common only, never this module; numba,
h5py, scipy and matplotlib load inside the commands, so `granpois --help` stays instant.
"""

from __future__ import annotations

import click

from .. import __version__
from .analyses import bin_, spectrum, vdf
from .plot import export, plot
from .run import resume, run
from .sweep import collect, fit, status, sweep, sweep_point
from .validate import validate


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="granpois")
def main():
    """Event-driven simulation of granular Poiseuille flow (inelastic hard disks and spheres)."""


for _command in (run, resume, bin_, spectrum, sweep, sweep_point, status, collect, fit, vdf, plot, export, validate):
    main.add_command(_command)
