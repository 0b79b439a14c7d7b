"""The granpois command line: thin click commands; heavy imports happen inside them.

Exit codes: 0 done, 1 run failed (engine error), 2 bad input (config, options, run directory),
75 interrupted by SIGTERM/Ctrl-C after writing a checkpoint (resume with `granpois resume RUN_DIR`).
"""

from __future__ import annotations

import sys
from pathlib import Path

import click

from . import __version__

EXIT_ERROR, EXIT_USAGE, EXIT_INTERRUPTED = 1, 2, 75


def _fail(message: str, code: int) -> None:
    click.echo(f"granpois: error: {message}", err=True)
    sys.exit(code)


def _guarded(action):
    """Run an action, turning granpois errors into one line and an exit code."""
    from .errors import ConfigError, GranpoisError, RunDirError
    from .simulation import Interrupted

    try:
        return action()
    except (ConfigError, RunDirError) as exc:
        _fail(str(exc), EXIT_USAGE)
    except Interrupted as exc:
        click.echo(f"granpois: interrupted ({exc}); checkpoint written, exit code {EXIT_INTERRUPTED}", err=True)
        sys.exit(EXIT_INTERRUPTED)
    except GranpoisError as exc:
        _fail(str(exc), EXIT_ERROR)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="granpois")
def main():
    """Event-driven simulation of granular Poiseuille flow (inelastic hard disks and spheres)."""


@main.command()
@click.argument("config_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), help="Run directory (default runs/<config name>).")
@click.option("--force", is_flag=True, help="Overwrite an existing run directory.")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE", help="Override a config key (repeatable).")
@click.option("--quiet", "-q", is_flag=True, help="No progress output (log.txt is still written).")
def run(config_file, out, force, overrides, quiet):
    """Start a run from a TOML config and run it to its end."""

    def action():
        from .config import load
        from .simulation import Run

        config = load(config_file, list(overrides))
        run_dir = out or Path("runs") / config_file.stem
        sim = Run.create(config, run_dir, force=force)
        sim.advance(quiet=quiet)
        click.echo(f"run directory: {run_dir}")

    _guarded(action)


@main.command()
@click.argument("run_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--until", "until", type=float, help="Extend the run to this simulation time.")
@click.option("--quiet", "-q", is_flag=True, help="No progress output (log.txt is still written).")
def resume(run_dir, until, quiet):
    """Continue a run from its last checkpoint (appending to run.h5)."""

    def action():
        from .errors import ConfigError
        from .simulation import Run

        if not run_dir.is_dir():
            raise ConfigError(f"RUN_DIR {run_dir}: no such directory")
        sim = Run.open(run_dir)
        if until is not None:
            if until <= sim.system.t:
                raise ConfigError(f"--until {until}: must be later than the checkpoint time t = {sim.system.t:.6g}")
            sim.extend_to(until)
        elif sim.driver["finished"]:
            click.echo(f"{run_dir}: already finished at t = {sim.system.t:.6g}; use --until T to extend it", err=True)
            return
        note = f" (dropped {sim.dropped_frames} frames newer than it)" if sim.dropped_frames else ""
        click.echo(f"resuming {run_dir} from {sim.loaded_from.name} at t = {sim.system.t:.6g}{note}", err=True)
        sim.advance(quiet=quiet)
        click.echo(f"run directory: {run_dir}")

    _guarded(action)
