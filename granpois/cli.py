"""The granpois command line: thin click commands; heavy imports happen inside them.

Exit codes: 0 done, 1 run failed (engine error), 2 bad input (config, options, run directory),
75 interrupted by SIGTERM/Ctrl-C after writing a checkpoint (resume with `granpois resume RUN_DIR`).
"""

from __future__ import annotations

import sys
from pathlib import Path

import click

from . import __version__
from .cli_options import window_options

EXIT_ERROR, EXIT_USAGE, EXIT_INTERRUPTED = 1, 2, 75


def _fail(message: str, code: int) -> None:
    click.echo(f"granpois: error: {message}", err=True)
    sys.exit(code)


def _guarded(action):
    """Run an action, turning granpois errors into one line and an exit code (imports nothing heavy,
    so the analysis commands in their own modules use it too)."""
    from .errors import ConfigError, GranpoisError, Interrupted, RunDirError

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


def report_window_and_bins(result, command: str, quiet: bool, options: str, errors: str):
    """Print the window, bins, notes and warnings of a binned analysis; returns the `say` it used."""
    say = (lambda text: None) if quiet else (lambda text: click.echo(text, err=True))
    w, b, g = result.window, result.block, result.grid
    say(f"window: t = {w['t_from']:.6g} .. {w['t_to']:.6g} ({w['frames']} frames; {w['chosen']}: {w['rule']})")
    where = " x ".join(f"{n} along {a}" for n, a in zip(g.shape, g.names)) if g.axes else "1 (the whole box)"
    say(f"bins: {where}; {options}; {errors} from {b['n_blocks']} blocks of {b['frames']} frames "
        f"(t = {b['time']:.4g})")
    for text in result.notes:
        say(f"note: {text}")
    for text in result.warnings:
        click.echo(f"granpois {command}: warning: {text}", err=True)
    return say


def _command_line(ctx: click.Context, run_dir: Path) -> str:
    """`granpois bin RUN_DIR` with the options given on the command line (defaults left out)."""
    import shlex

    parts = ["granpois", ctx.info_name, str(run_dir)]
    for param in ctx.command.params:
        if param.name == "run_dir" or ctx.get_parameter_source(param.name) != click.core.ParameterSource.COMMANDLINE:
            continue
        value = ctx.params[param.name]
        flag = max(param.opts, key=len)
        parts += [flag] if isinstance(value, bool) else [flag, str(value)]
    return shlex.join(parts)


@main.command("bin")
@click.argument("run_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--bins", metavar="N|NY,NZ", help="Bins across the walls (NY,NZ: a y-z grid in the duct); default: "
              "width between d and 2d (thesis eq. 2.22); periodic: one bin.")
@window_options
@click.option("--average", type=click.Choice(["weighted", "literal"]), default="weighted", show_default=True,
              help="Density-weighted averages over all samples, or time averages of per-frame bin means (eqs. 2.24-2.25).")
@click.option("--smooth", type=int, default=1, show_default=True, metavar="N",
              help="Running average over N bins (eqs. 3.4, 4.7); 1 = none.")
@click.option("--wall-fit", type=int, default=5, show_default=True, metavar="K",
              help="Bins from each wall in the quadratic fit of the wall gradients dU/dy, dT/dy.")
@click.option("--block", type=int, metavar="FRAMES", help="Frames per block for the error bars (default: automatic).")
@click.option("--quiet", "-q", is_flag=True, help="Print only warnings and errors.")
@click.option("--plot", "plot", is_flag=True, help="Also draw fields.png and energy.png (needs granpois[plot]).")
def bin_(run_dir, bins, t_from, t_to, fluct, average, smooth, wall_fit, block, quiet, plot):
    """Mean fields per bin, flow rate, Knudsen number, slip and wall temperature, with error bars.

    Writes fields.csv, energy.csv and summary.toml into RUN_DIR (replacing those of an earlier bin).
    """
    command = _command_line(click.get_current_context(), run_dir)

    def action():
        from .analysis import profiles
        from .analysis.binning import parse_counts

        if plot:  # a missing matplotlib is reported before any work is done
            from .plots import require_matplotlib

            require_matplotlib()
        opts = profiles.BinOptions(bins=parse_counts(bins, "--bins"), t_from=t_from, t_to=t_to, fluct=fluct,
                                   average=average, smooth=smooth, wall_fit=wall_fit, block=block)
        result = profiles.compute(run_dir, opts)
        say = report_window_and_bins(result, "bin", quiet, f"fluct {fluct}, average {average}, smooth {smooth}",
                                     "error bars")
        previous = profiles.previous_bin(run_dir)
        paths = profiles.write(result, command)
        if previous:
            click.echo(f"granpois bin: replaced {previous}", err=True)
        v, e = result.whole, result.whole_err
        pm = lambda k: f"{v[k]:.4g} +- {e[k]:.2g}"  # noqa: E731
        say(f"Q = {pm('Q')}; Kn = {v['Kn_enskog_mean']:.4g} (Enskog, mean nu), {pm('Kn_enskog_centre')} (Enskog, "
            f"centre nu), {pm('Kn_peculiar')} (measured: peculiar speed x free time)")
        for side in [k.split(".")[0] for k in v if k.endswith("_walls.U_w")]:
            say(f"walls {side[0]}: U_w = {pm(side + '.U_w')}, T_w = {pm(side + '.T_w')}, dU/dn = "
                f"{pm(side + '.dUx_dn')}, dT/dn = {pm(side + '.dT_dn')}")
        click.echo(f"wrote {', '.join(p.name for p in paths)} in {run_dir}")
        if plot:
            from .plots import plot_bin

            for png in plot_bin(run_dir):
                click.echo(f"wrote {png}")

    _guarded(action)


def _register_analysis_commands() -> None:
    """Commands defined in their own modules (each imports only click at top level)."""
    from .cli_plot import export, plot
    from .cli_spectrum import spectrum
    from .cli_sweep import collect, status, sweep, sweep_point
    from .cli_vdf import vdf

    main.add_command(spectrum)
    for command in (sweep, sweep_point, status, collect):
        main.add_command(command)
    main.add_command(vdf)
    main.add_command(plot)
    main.add_command(export)


_register_analysis_commands()


@main.command()
@click.argument("names", nargs=-1)
@click.option("--quick", is_flag=True, help="Only the checks fast enough for `make test`.")
@click.option("--report", type=click.Path(dir_okay=False, path_type=Path), help="Write the markdown report here.")
@click.option("--list", "list_only", is_flag=True, help="List the checks and exit.")
def validate(names, quick, report, list_only):
    """Run validation checks against kinetic theory (all, or the NAMES given) and report."""

    def action():
        from . import validation
        from .errors import ConfigError

        if list_only:
            for name, (_, fast) in validation.CHECKS.items():
                click.echo(f"{name}{'  (quick)' if fast else ''}")
            return
        unknown = [n for n in names if n not in validation.CHECKS]
        if unknown:
            raise ConfigError(f"validate: unknown check {unknown[0]!r}; see `granpois validate --list`")
        results = []
        for name in names or list(validation.CHECKS):
            if quick and not validation.CHECKS[name][1]:
                continue
            (r,) = validation.run([name])
            results.append(r)
            click.echo(f"{'pass' if r.passed else 'FAIL'}  {r.name}: {r.measured:.6g} +- {r.error:.2g} "
                       f"(expected {r.expected:.6g} +- {r.tolerance:.3g}) [{r.wall_s:.1f} s]", err=True)
        if report:
            report.parent.mkdir(parents=True, exist_ok=True)
            report.write_text(validation.report(results))
            click.echo(f"report: {report}")
        failed = [r.name for r in results if not r.passed]
        if failed:
            click.echo(f"granpois validate: {len(failed)} of {len(results)} checks failed: {', '.join(failed)}", err=True)
            sys.exit(EXIT_ERROR)

    _guarded(action)
