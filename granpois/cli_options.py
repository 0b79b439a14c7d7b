"""Command-line options shared by several analysis commands (only click is imported here)."""

from __future__ import annotations

import click

_WINDOW = (
    click.option("--from", "t_from", type=float, metavar="T0",
                 help="Window start (default: the end of the transient detected from E(t))."),
    click.option("--to", "t_to", type=float, metavar="T1", help="Window end (default: the last frame)."),
    click.option("--fluct", type=click.Choice(["mean", "instant"]), default="mean", show_default=True,
                 help="Fluctuations about the time-averaged bin mean, or the instantaneous one (eq. 2.23)."),
)


def window_options(command):
    """--from, --to and --fluct, as `bin` and `vdf` share them: the time window and the fluctuation definition."""
    for option in reversed(_WINDOW):  # applied bottom-up, like stacked decorators, so --help keeps this order
        command = option(command)
    return command
