"""Progress reporting: a rich progress bar on a terminal, plain status lines in a batch log.

Status lines (simulation time, events, events/s, E) also go to the run's log.txt every
`LOG_EVERY_S` seconds, whatever the terminal. E is energy.csv's E: twice the kinetic energy per
particle and dimension, 2 KE / (dim N), lab frame (mean flow included), in units of g d.
The events/s clock starts at the first update, so a compile before the loop does not count.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

PLAIN_EVERY_S = 5.0
LOG_EVERY_S = 30.0


def status_line(t: float, events: int, rate: float, energy: float) -> str:
    """energy: 2 KE / (dim N) (the module docstring)."""
    return f"t = {t:.6g}  events = {events}  events/s = {rate:.3g}  E = {energy:.6g} g d"


def append_log(path: Path, message: str) -> None:
    """Append a time-stamped line to a run's log.txt."""
    stamp = time.strftime("%Y-%m-%d %H:%M:%S")
    with open(path, "a") as f:
        f.write(f"{stamp}  {message}\n")


class Progress:
    """Reports the driver's progress; use as a context manager."""

    def __init__(self, log_path: Path, t_start: float, t_end: float, quiet: bool = False):
        self.log_path = log_path
        self.t_start, self.t_end = t_start, t_end
        self.quiet = quiet
        self.tty = sys.stderr.isatty() and not quiet
        self._bar = None
        self._task = None
        self._last_plain = self._last_log = time.monotonic()
        self._last_events = None  # events and time at the last rate sample (None: no update yet)
        self._last_time = time.monotonic()
        self.rate = 0.0

    def __enter__(self):
        if self.tty:
            from rich.progress import BarColumn, Progress as RichProgress, TextColumn, TimeRemainingColumn

            self._bar = RichProgress(TextColumn("[bold]granpois"), BarColumn(), TextColumn("{task.description}"),
                                     TimeRemainingColumn(), transient=False)
            self._bar.__enter__()
            total = (self.t_end - self.t_start) if self.t_end else 1.0
            self._task = self._bar.add_task("", total=max(total, 1e-300))
        return self

    def __exit__(self, *exc):
        if self._bar is not None:
            self._bar.__exit__(*exc)

    def log(self, message: str, echo: bool = True) -> None:
        """A line for log.txt (and the terminal unless quiet)."""
        append_log(self.log_path, message)
        if echo and not self.quiet:
            if self._bar is not None:
                self._bar.console.print(message)
            else:
                print(message, file=sys.stderr, flush=True)

    def update(self, t: float, events: int, energy_fn) -> None:
        now = time.monotonic()
        if self._last_events is None:
            self._last_events, self._last_time = events, now
        elif now - self._last_time >= 1.0:
            self.rate = (events - self._last_events) / (now - self._last_time)
            self._last_events, self._last_time = events, now
        if self._bar is not None:
            done = (t - self.t_start) if self.t_end else 0.0
            self._bar.update(self._task, completed=done,
                             description=f"t={t:.4g} events={events} ({self.rate:.3g}/s)")
        elif not self.quiet and now - self._last_plain >= PLAIN_EVERY_S:
            self._last_plain = now
            print(status_line(t, events, self.rate, energy_fn()), file=sys.stderr, flush=True)
        if now - self._last_log >= LOG_EVERY_S:
            self._last_log = now
            self.log(status_line(t, events, self.rate, energy_fn()), echo=False)
