"""`granpois run CONFIG` and `granpois resume RUN_DIR`: start a run, or continue one from its checkpoint.

Only click is imported at the top; the simulation loads when a command runs. Registered by granpois.cli.
"""

from __future__ import annotations

from pathlib import Path

import click

from .common import guarded, run_dir_argument


@click.command()
@click.argument("config_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), help="Run directory (default runs/<config name>).")
@click.option("--force", is_flag=True, help="Overwrite an existing run directory.")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE", help="Override a config key (repeatable).")
@click.option("--quiet", "-q", is_flag=True, help="No progress output (log.txt is still written).")
def run(config_file, out, force, overrides, quiet):
    """Start a run from a TOML config and run it to its end."""

    def action():
        from ..config import load
        from ..simulation import Run

        config = load(config_file, list(overrides))
        run_dir = out or Path("runs") / config_file.stem
        sim = Run.create(config, run_dir, force=force)
        sim.advance(quiet=quiet)
        click.echo(f"run directory: {run_dir}")

    guarded(action)


@click.command()
@run_dir_argument()
@click.option("--until", "until", type=float, help="Extend the run to this simulation time.")
@click.option("--quiet", "-q", is_flag=True, help="No progress output (log.txt is still written).")
def resume(run_dir, until, quiet):
    """Continue a run from its last checkpoint (appending to run.h5)."""

    def action():
        from ..errors import ConfigError
        from ..simulation import Run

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

    guarded(action)
