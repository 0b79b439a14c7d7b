"""Optional dependencies (the package's extras): imported on demand, or a message saying how to get them.

The core (run, resume, bin, vdf, spectrum, export to XYZ) needs none of them. `granpois plot` and the
`--plot` flags need matplotlib (extra `plot`); `granpois export --format gsd` needs gsd (extra `export`); iso-surfaces
(granpois.analysis.isosurface) need scikit-image (extra `thesis`).
A missing one raises MissingDependency, which the command line prints as one line with exit code 1.
"""

from __future__ import annotations

import importlib

from .errors import GranpoisError

PLOT_HINT = "plots need matplotlib: pip install 'granpois[plot]'"
GSD_HINT = "GSD export needs gsd: pip install 'granpois[export]'"
SKIMAGE_HINT = "iso-surfaces need scikit-image: pip install 'granpois[thesis]'"


class MissingDependency(GranpoisError, ImportError):
    """An optional package is not installed (exit code 1); the message names the extra to install."""


def require(module: str, hint: str):
    """Import `module` (e.g. "matplotlib") or raise MissingDependency(hint)."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingDependency(hint) from None
