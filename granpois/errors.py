"""The exit codes of granpois and the few exception classes it raises; messages say what to do next.

Importing this module imports nothing else, so the command line, the runs and the sweeps share it.
"""

EXIT_DONE = 0  # the command did what it was asked
EXIT_FAILED = 1  # a run or an analysis failed (engine error, missing optional package, ...)
EXIT_USAGE = 2  # bad input: a config key, an option, a run directory
EXIT_INTERRUPTED = 75  # EX_TEMPFAIL: SIGTERM or Ctrl-C after a checkpoint; `granpois resume RUN_DIR` goes on


class GranpoisError(Exception):
    """Base class: a failure the user can act on (exit code 1)."""


class ConfigError(GranpoisError, ValueError):
    """A config key has an unknown name, a wrong type or an out-of-range value (exit code 2)."""


class RunDirError(GranpoisError, FileExistsError):
    """A run directory is missing, incomplete or would be overwritten."""


class EngineError(GranpoisError, RuntimeError):
    """The event loop stopped on a status code: overlap, non-finite value, inelastic collapse."""


class Interrupted(Exception):
    """SIGTERM or Ctrl-C: a checkpoint was written; the run can be resumed (exit code 75)."""
