"""The few exception classes granpois raises; messages say what to do next."""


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
