"""The numba event-driven engine.

Modules by role: `bundles` (the state as five named bundles of arrays, the kernels' arguments),
`codes` (integer codes and array columns), `roots` (stable event-time roots),
`calendar` (the priority queue), `cells` (cell lists), `predict` ("when is the next event?"),
`collide` ("run it": the pair, wall and TC rules), `frame` (the co-moving frame), `reorder` (memory
locality), `loop` (the event loop `advance`). Importing this package compiles nothing; the first
call does (or loads the cache).

numba's on-disk cache notices edits to a kernel's own file but not to the files of the kernels it
calls, so an edited `roots.py` could run inside a stale cached `advance`. The cache therefore lives
in a directory named by a hash of all engine sources: any edit starts a fresh, consistent cache.
"""

import hashlib
import os
from pathlib import Path

import numba

_HERE = Path(__file__).resolve().parent


def _cache_dir() -> str:
    """numba's cache directory for this version of the engine's sources."""
    digest = hashlib.sha1()
    for path in sorted(_HERE.glob("*.py")):
        digest.update(path.read_bytes())
    base = os.environ.get("NUMBA_CACHE_DIR") or str(_HERE / "__pycache__")
    if not os.access(base if os.path.isdir(base) else os.path.dirname(base), os.W_OK):
        base = os.path.join(os.path.expanduser("~"), ".cache", "granpois-numba")
    return os.path.join(base, "engine-" + digest.hexdigest()[:16])


CACHE_DIR = _cache_dir()  # also for kernels outside the package that read engine.codes (integrity_scan)
_previous = numba.config.CACHE_DIR
numba.config.CACHE_DIR = CACHE_DIR
try:  # decorate every kernel while the cache directory points at this source version
    from . import bundles, calendar, cells, codes, collide, frame, loop, predict, reorder, roots  # noqa: F401
finally:
    numba.config.CACHE_DIR = _previous
