"""`granpois sweep`, `sweep-point`, `status`, `collect`: parameter sweeps run by make or SLURM.

README "Running sweeps" describes them.

Only click is imported here; the sweep machinery loads when a command runs, so that `granpois --help`
stays instant. Errors print one line: exit code 2 for a bad config, option or directory (ConfigError,
RunDirError). `sweep-point` exits with its point's code: 0 done, 1 failed, 2 bad input, 75 interrupted.
Registered by granpois.cli.
"""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ..errors import EXIT_FAILED
from .common import guarded


@click.command("sweep")
@click.argument("config_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", type=click.Path(file_okay=False, path_type=Path),
              help="Sweep directory (default runs/<config name>).")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="Override a base key (not a swept one; repeatable).")
@click.option("--extend", is_flag=True, help="Let t_end / collisions_per_particle grow in points that exist "
              "(their runs are then extended); any other change to an existing point is an error.")
@click.option("--dry-run", is_flag=True, help="List the points and what would be written; write nothing.")
@click.option("--slurm", "slurm", is_flag=True, help="Also write sweep.sbatch, a SLURM job array of the points.")
@click.option("--time", "time_limit", metavar="TIME", help="SLURM time limit per task (sbatch --time; default "
              "[sweep.slurm] time or 01:00:00).")
@click.option("--partition", help="SLURM partition.")
@click.option("--account", help="SLURM account.")
@click.option("--limit", type=int, help="At most this many tasks at once (--array=...%LIMIT; default 20).")
@click.option("--signal-lead", type=int, metavar="SECONDS", help="Checkpoint and requeue this long before the "
              "time limit (--signal=B:USR1@SECONDS; default 300).")
@click.option("--mem", help="SLURM memory per task (sbatch --mem).")
@click.option("--sbatch", "extra", multiple=True, metavar="OPTION",
              help="A further #SBATCH option, e.g. --sbatch=--qos=long (repeatable).")
def sweep(config_file, out, overrides, extend, dry_run, slurm, time_limit, partition, account, limit, signal_lead,
          mem, extra):
    """Expand the [sweep] table of CONFIG_FILE into one run directory per point.

    Writes, in the sweep directory: one directory per point named by its values (with its config.toml),
    index.csv, sweep.toml and a Makefile (`make -j2 -C DIR` runs every point). Expanding again is a no-op;
    a point directory that holds other parameters is an error. With --slurm also sweep.sbatch.
    """

    def action():
        from .. import sweep as sweep_mod
        from ..sweep import slurm as slurm_mod

        spec = sweep_mod.read(config_file, list(overrides))
        sweep_dir = out or Path("runs") / config_file.stem
        opts = None
        if slurm or spec.slurm:  # check [sweep.slurm] either way, so a typo shows before the queue
            opts = slurm_mod.SlurmOptions.from_table(spec.slurm, time=time_limit, partition=partition,
                                                     account=account, limit=limit, signal_lead=signal_lead,
                                                     mem=mem, extra=tuple(extra))
        result = sweep_mod.expand(spec, sweep_dir, extend=extend, dry_run=dry_run)
        n = len(result.points)
        if dry_run:
            for p in result.points:
                mark = "new" if p.name in result.created else ("extend" if p.name in result.extended else "exists")
                click.echo(f"p{p.index}\t{p.name}\t{mark}")
            click.echo(f"{sweep_dir}: {n} points ({len(result.created)} new, {len(result.unchanged)} existing, "
                       f"{len(result.extended)} to extend); nothing written (--dry-run)", err=True)
            return
        for name in result.strays:
            click.echo(f"granpois sweep: note: {sweep_dir / name} is not a point of this sweep (left alone, not "
                       "in index.csv)", err=True)
        click.echo(f"{sweep_dir}: {n} points ({len(result.created)} new, {len(result.unchanged)} unchanged"
                   + (f", {len(result.extended)} extended" if result.extended else "") + "); analyses: "
                   + ", ".join(spec.analyses), err=True)
        if not slurm and (sweep_dir / slurm_mod.SCRIPT).exists() and "index.csv" in result.files_written:
            click.echo(f"granpois sweep: warning: {sweep_dir / slurm_mod.SCRIPT} lists the points of an earlier "
                       "expansion; add --slurm (and its options) to write it anew", err=True)
        if slurm:
            path = slurm_mod.write_script(sweep_dir, [p.name for p in result.points], opts,
                                          sweep_mod.default_granpois_cmd())
            click.echo(f"job array: sbatch {path}", err=True)
        click.echo(f"run it: make -j2 -C {sweep_dir}   (or make -j2 sweep SWEEP={sweep_dir})")

    guarded(action)


@click.command("sweep-point")
@click.argument("point_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--retry", is_flag=True, help="Run a point that failed with an engine error again.")
def sweep_point(point_dir, retry):
    """Run or resume one sweep point, then its analyses; does nothing if it is done.

    This is what each target of a sweep's Makefile and each SLURM array task runs. The point's state
    goes to POINT_DIR/point.toml. Exit code 0 done, 1 failed, 2 bad input, 75 interrupted (resumable).
    """

    def action():
        from .. import sweep as sweep_mod
        from ..errors import RunDirError

        if not point_dir.is_dir():
            raise RunDirError(f"POINT_DIR {point_dir}: no such directory")
        return sweep_mod.run_point(point_dir, retry=retry)

    code = guarded(action)
    sys.exit(code or 0)


@click.command("status")
@click.argument("sweep_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--state", "only", multiple=True,
              type=click.Choice(["pending", "running", "checkpointed", "done", "failed"]),
              help="List only the points in this state (repeatable).")
@click.option("--summary", is_flag=True, help="Only the summary line (done, failed with reasons, pending); exit "
              "code 1 unless every point is done.")
def status(sweep_dir, only, summary):
    """Each point's state: pending, running, checkpointed at t, done, or failed with its reason; then one
    summary line."""

    def action():
        from .. import sweep as sweep_mod

        rows = sweep_mod.status(sweep_dir)
        width = max((len(r.name) for r in rows), default=4)
        for r in rows if not summary else ():
            if only and r.state not in only:
                continue
            click.echo(f"p{r.index:<4} {r.name:<{width}}  {r.state:<12} {r.detail}".rstrip())
        click.echo(sweep_mod.summary_line(sweep_dir, rows), err=True)
        return summary and any(r.state != "done" for r in rows)

    if guarded(action):
        sys.exit(EXIT_FAILED)


@click.command("collect")
@click.argument("sweep_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path),
              help="CSV file to write (default SWEEP_DIR/collect.csv).")
@click.option("--columns", metavar="A,B,...", help="Only these summary columns (e.g. Q,Q_err,Kn_enskog_mean); "
              "default: every number in summary.toml.")
def collect(sweep_dir, out, columns):
    """Gather every point's summary.toml (from granpois bin) into one CSV table, one row per point."""

    def action():
        from .. import sweep as sweep_mod

        cols = [c.strip() for c in columns.split(",") if c.strip()] if columns else None
        path, n, have = sweep_mod.collect(sweep_dir, out, cols)
        missing = f"; {n - have} without a summary yet (see `granpois status {sweep_dir}`)" if have < n else ""
        click.echo(f"wrote {path}: {n} points, {have} with summary.toml{missing}")

    guarded(action)


@click.command("fit")
@click.argument("sweep_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--y", "y", required=True, metavar="KEY", help="The fitted number: a summary.toml name as in "
              "collect.csv (y_walls.U_w, y_walls.dUx_dn, y_walls.T_w, Q, ...); its <KEY>_err weights the fit.")
@click.option("--x", "x", required=True, metavar="KEY", help="The abscissa: a swept key (W_d, e_n) or a summary "
              "number (Kn_enskog_mean, ...).")
@click.option("--by", metavar="A,B", default="", help="One fit per distinct value of these keys (e.g. e_n).")
@click.option("--range", "x_range", metavar="LO,HI", help="Only points with LO <= x <= HI (e.g. 0.01,0.32).")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), help="Directory for the fit files "
              "(default SWEEP_DIR).")
def fit(sweep_dir, y, x, by, x_range, out):
    """Fit y = A x^alpha across the points of a sweep, in log-log by weighted least squares (sigma_log =
    sigma/y); writes fit_<y>_vs_<x>.csv and .toml (A, alpha with standard errors, chi^2/dof per group)."""
    ctx = click.get_current_context()

    def action():
        from ..errors import ConfigError
        from ..sweep import fit as fit_mod
        from .common import command_line

        keys = tuple(k.strip() for k in by.split(",") if k.strip())
        rng = None
        if x_range:
            try:
                lo, hi = (float(v) for v in x_range.split(","))
            except ValueError:
                raise ConfigError(f"--range {x_range!r}: allowed: LO,HI (two numbers)") from None
            rng = (lo, hi)
        results = fit_mod.fit_rows(fit_mod.point_rows(sweep_dir), y, x, keys, rng)
        paths = fit_mod.write_fit(sweep_dir, results, y, x, keys, command_line(ctx), out)
        for r in results:
            group = ", ".join(f"{k} = {r[k]}" for k in keys)
            click.echo((f"{group}: " if group else "") + f"alpha = {r['alpha']:.4g} +- {r['alpha_err']:.2g}, "
                       f"A = {r['A']:.4g} +- {r['A_err']:.2g}, chi2/dof = {r['chi2_dof']:.3g} ({r['n']} points)")
        click.echo(f"wrote {paths[0]} and {paths[1].name}", err=True)

    guarded(action)
