"""`granpois validate [NAMES]`: the physics checks against kinetic theory, and their markdown report.

Only click is imported at the top; the checks (and the engine) load when the command runs.
Registered by granpois.cli.
"""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ..errors import EXIT_FAILED
from .common import guarded


@click.command()
@click.argument("names", nargs=-1)
@click.option("--quick", is_flag=True, help="Only the checks fast enough for `make test`.")
@click.option("--report", type=click.Path(dir_okay=False, path_type=Path), help="Write the markdown report here.")
@click.option("--list", "list_only", is_flag=True, help="List the checks and exit.")
def validate(names, quick, report, list_only):
    """Run validation checks against kinetic theory (all, or the NAMES given) and report."""

    def action():
        from .. import validation
        from ..errors import ConfigError
        from ..io.files import atomic_write_text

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
            atomic_write_text(report, validation.report(results))
            click.echo(f"report: {report}")
        failed = [r.name for r in results if not r.passed]
        if failed:
            click.echo(f"granpois validate: {len(failed)} of {len(results)} checks failed: {', '.join(failed)}", err=True)
            sys.exit(EXIT_FAILED)

    guarded(action)
