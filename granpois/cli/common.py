"""What the command modules share: errors turned into one line and an exit code, the echo.

Only click and granpois.errors are imported here (nothing heavy), and no other module of granpois.cli,
so every command module can use it without an import circle. Exit codes: granpois.errors.
"""

from __future__ import annotations

import shlex
import sys
from pathlib import Path

import click

from ..errors import (EXIT_FAILED, EXIT_INTERRUPTED, EXIT_USAGE, ConfigError, GranpoisError, Interrupted,
                      RunDirError)


def fail(message: str, code: int) -> None:
    """Print `granpois: error: MESSAGE` on stderr and exit with `code`."""
    click.echo(f"granpois: error: {message}", err=True)
    sys.exit(code)


def guarded(action):
    """Run `action()` and return its value, turning granpois errors into one line and an exit code:
    ConfigError and RunDirError exit 2, Interrupted 75, any other GranpoisError 1."""
    try:
        return action()
    except (ConfigError, RunDirError) as exc:
        fail(str(exc), EXIT_USAGE)
    except Interrupted as exc:
        click.echo(f"granpois: interrupted ({exc}); checkpoint written, exit code {EXIT_INTERRUPTED}", err=True)
        sys.exit(EXIT_INTERRUPTED)
    except GranpoisError as exc:
        fail(str(exc), EXIT_FAILED)


def format_word(value) -> str:
    """An option value as it is echoed: integral floats without ".0" (1, not 1.0), others exactly."""
    if isinstance(value, float):
        return str(int(value)) if value.is_integer() and abs(value) < 1e15 else repr(value)
    return str(value)


def command_line(ctx: click.Context) -> str:
    """`granpois COMMAND ARG...` with the options given on the command line (defaults left out), as
    written into an analysis' summary."""
    parts = ["granpois", ctx.info_name]
    parts += [str(ctx.params[p.name]) for p in ctx.command.params if isinstance(p, click.Argument)]
    for param in ctx.command.params:
        if (isinstance(param, click.Argument)
                or ctx.get_parameter_source(param.name) != click.core.ParameterSource.COMMANDLINE):
            continue
        value = ctx.params[param.name]
        flag = max(param.opts, key=len)
        if isinstance(value, bool):
            parts.append(flag)
            continue
        for v in value if param.multiple else (value,):
            parts += [flag, format_word(v)]
    return shlex.join(parts)


RUN_DIR = click.Path(file_okay=False, path_type=Path)  # the type of a RUN_DIR argument


def run_dir_argument(name: str = "run_dir"):
    """The RUN_DIR argument of the commands that read a run directory."""
    return click.argument(name, type=RUN_DIR)
