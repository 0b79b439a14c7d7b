"""What a run will need, estimated before anything is allocated: memory, and disk for its files.

Memory: BYTES_PER_PARTICLE x N for the engine state (state.System: measured 271-293 B per particle
with the cell heads, 2D channel to 3D duct, N = 2.5e3-2e4) plus the frame buffer (io.h5md: up to
FLUSH_BYTES of frames, and one more) and a frame's projection (PROJECTION_BYTES per particle).
Disk: run.h5 at its end (frames x bytes per frame) plus three checkpoints' worth of state
(checkpoint.h5, checkpoint.prev.h5 and the temporary one while it is written).

`refuse_or_warn(config, run_dir, observables)` raises ConfigError when the memory estimate exceeds
the machine's memory (its cgroup limit, under SLURM) or `max_memory_gb`, and returns warnings (disk).
Reads /proc and /sys only; imports nothing heavy.
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
from pathlib import Path

from .errors import ConfigError
from .io import FLUSH_BYTES

BYTES_PER_PARTICLE = 300  # engine state, rounded up from the 271-293 B measured (module docstring)
PROJECTION_BYTES = 4 * 64  # per particle: the reordered copies of the particle table a frame makes
GB = 1e9


@dataclasses.dataclass(frozen=True)
class Estimate:
    n: int
    memory: int  # bytes
    frames: int  # frames run.h5 will hold at t_end (0: unknown, the run ends on a collision count)
    frame_bytes: int
    disk: int  # bytes of run.h5 (if frames are known) and the checkpoints

    def summary(self) -> str:
        size = f"run.h5 ~{_size(self.frames * self.frame_bytes)}" if self.frames else "run.h5 size unknown (no t_end)"
        return f"memory ~{_size(self.memory)}, {size}, checkpoints ~{_size(3 * self.n * BYTES_PER_PARTICLE)}"


def _size(nbytes: float) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if nbytes >= scale:
            return f"{nbytes / scale:.3g} {unit}"
    return f"{int(nbytes)} B"


def estimate(config, observables: dict) -> Estimate:
    """The estimate for a run of `config`; observables: name -> (shape, dtype) written per frame."""
    import numpy as np

    n, dim = config.n_particles, config.dim
    obs = sum(int(np.prod(shape, dtype=np.int64)) * np.dtype(dtype).itemsize for shape, dtype in observables.values())
    series = 3 + len(observables)
    frame_bytes = n * dim * (8 + 8 + 4) + obs + 16 * series
    frames = int(math.floor(config.t_end / config.frame_dt)) + 2 if config.t_end > 0 else 0
    buffer = min(FLUSH_BYTES, max(frames, 1) * frame_bytes) + frame_bytes
    memory = n * (BYTES_PER_PARTICLE + PROJECTION_BYTES) + buffer
    disk = frames * frame_bytes + 3 * n * BYTES_PER_PARTICLE
    return Estimate(n, memory, frames, frame_bytes, disk)


def machine_memory() -> tuple[int, str]:
    """(bytes, what) of the memory this process may use: physical memory, or a smaller cgroup limit."""
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    what = "the machine's memory"
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = Path(path).read_text().strip()
        except OSError:
            continue
        if text.isdigit() and int(text) < total:
            total, what = int(text), f"the memory limit of this job's cgroup ({path})"
        break
    return total, what


def refuse_or_warn(config, run_dir: Path, observables: dict) -> tuple[Estimate, list[str]]:
    """ConfigError if the run would not fit in memory; else (estimate, warnings about disk space)."""
    est = estimate(config, observables)
    if config.max_memory_gb > 0:
        limit, what = int(config.max_memory_gb * GB), f"max_memory_gb = {config.max_memory_gb:g}"
    else:
        limit, what = machine_memory()
    if est.memory > limit:
        raise ConfigError(f"N = {est.n} needs about {_size(est.memory)} of memory ({BYTES_PER_PARTICLE} B per particle "
                          f"+ frames), more than {what} ({_size(limit)}): lower nu, W_d, L_W or D_W"
                          + ("" if config.max_memory_gb > 0 else ", or run on a machine with more memory"))
    warnings = []
    free = _free_bytes(Path(run_dir))
    if free is not None and est.disk > free:
        warnings.append(f"{run_dir}: the run will write about {_size(est.disk)} ({est.summary()}), more than the "
                        f"{_size(free)} free there; raise frame_dt or free space")
    return est, warnings


def _free_bytes(path: Path) -> int | None:
    """Free bytes on the file system that holds `path` (or its nearest existing parent)."""
    path = path.absolute()
    while not path.exists() and path != path.parent:
        path = path.parent
    try:
        return shutil.disk_usage(path).free
    except OSError:
        return None
