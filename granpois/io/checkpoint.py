"""checkpoint.h5: the complete engine state plus the driver's counters, written atomically.

Write goes to checkpoint.h5.tmp (fsync'd), the current checkpoint becomes checkpoint.prev.h5, then
the temporary file is renamed into place: a crash at any moment leaves a complete checkpoint.
Every dataset is checksummed (schema >= 5); `load` skips a checkpoint that fails its checksums or
the state check (integrity.py) for the previous one and says why.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import h5py
import numpy as np

from .. import __version__
from ..engine import codes
from ..errors import RunDirError
from ..integrity import InvalidState, check
from ..state import ARRAYS, System, pack
from .checksums import FILTERS, DamagedData, read as read_dataset

SCHEMA = "granpois-checkpoint"
# 4: the bucket calendar (granpois 0.1.0); 5: every dataset checksummed (fletcher32, io/checksums.py),
# the run's config.toml as an attribute. Versions 1-3 came before any release and are not read.
SCHEMA_VERSION = 5
OLDEST_READ = 4
NAME = "checkpoint.h5"
CHUNK_BYTES = 64 * 2**20
PREV = "checkpoint.prev.h5"


def write(run_dir: Path, system: System, driver: dict, config_toml: str = "") -> Path:
    """Atomically replace run_dir/checkpoint.h5 with the current state (and the run's config TOML,
    which resume compares with config.toml); returns its path."""
    final = run_dir / NAME
    tmp = run_dir / (NAME + ".tmp")
    with h5py.File(tmp, "w") as f:
        f.attrs["schema"] = SCHEMA
        f.attrs["schema_version"] = SCHEMA_VERSION
        f.attrs["granpois_version"] = __version__
        f.attrs["dim"] = system.dim
        f.attrs["config_toml"] = config_toml
        state = f.create_group("state")
        for name, array in system.arrays().items():
            state.create_dataset(name, data=array, chunks=_chunks(array), **FILTERS)
        drv = f.create_group("driver")
        for key, value in driver.items():
            drv.attrs[key] = value
        f.flush()
        os.fsync(f.id.get_vfd_handle())
    if final.exists():
        os.replace(final, run_dir / PREV)
    os.replace(tmp, final)
    dir_fd = os.open(run_dir, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)
    return final


def _chunks(array: np.ndarray):
    """Chunks of up to CHUNK_BYTES along the first axis (the filter needs chunks): one chunk per array
    in all but the largest systems. h5py's own choice (<= 1 MiB) read 1.3-2x slower (N = 10186)."""
    if array.size == 0:
        return True
    row = max(1, array.nbytes // array.shape[0])
    return (max(1, min(array.shape[0], CHUNK_BYTES // row)),) + array.shape[1:]


def _read_one(path: Path) -> tuple[System, dict, str]:
    with h5py.File(path, "r") as f:
        if f.attrs.get("schema") != SCHEMA:
            raise RunDirError(f"{path}: not a granpois checkpoint")
        version = int(f.attrs.get("schema_version", 1))
        if version < OLDEST_READ:
            raise RunDirError(f"{path}: checkpoint schema version {version}, from before granpois 0.1.0; this "
                              f"granpois reads versions {OLDEST_READ} to {SCHEMA_VERSION} (start the run afresh)")
        arrays = {name: read_dataset(f["state"][name]) for name in ARRAYS}
        driver = {key: (value.item() if isinstance(value, np.generic) else value)
                  for key, value in f["driver"].attrs.items()}
        dim = int(f.attrs["dim"])
        config_toml = str(f.attrs.get("config_toml", ""))
    pack(arrays)  # here, not in System: the dict holds the only references, so the peak is one copy
    return System(dim=dim, **arrays), driver, config_toml


@dataclasses.dataclass
class Loaded:
    """A checkpoint read back: the state, the driver's counters, the file, the run's config TOML it
    was written with ("" before schema 5), and why newer checkpoints were passed over."""

    system: System
    driver: dict
    path: Path
    config_toml: str
    skipped: list  # "checkpoint.h5: checksum mismatch in state/P", ...


def _why(exc: Exception) -> str:
    if isinstance(exc, DamagedData):
        return f"{exc.what} in {exc.dataset}"
    return str(exc)


def load(run_dir: Path) -> Loaded:
    """The newest checkpoint that reads (checksums included) and passes integrity.check: checkpoint.h5,
    else checkpoint.prev.h5. RunDirError naming every reason if neither does."""
    skipped = []
    for name in (NAME, PREV):
        path = run_dir / name
        if not path.exists():
            continue
        try:
            system, driver, config_toml = _read_one(path)
            check(system)
            return Loaded(system, driver, path, config_toml, skipped)
        except (OSError, KeyError, InvalidState) as exc:
            skipped.append(f"{path.name}: {_why(exc)}")
    detail = "; ".join(skipped) if skipped else "no checkpoint.h5"
    raise RunDirError(f"{run_dir}: no readable checkpoint ({detail})")


def checkpoint_info(run_dir: Path) -> dict | None:
    """What the newest readable checkpoint of run_dir says, without loading the state: {"t": its time,
    "finished": the driver's flag, "file": its name}; None if there is no readable checkpoint."""
    for name in (NAME, PREV):
        path = Path(run_dir) / name
        if not path.exists():
            continue
        try:
            with h5py.File(path, "r") as f:
                return {"t": float(f["state/acc"][codes.A_TNOW]), "file": name,
                        "finished": bool(f["driver"].attrs.get("finished", 0))}
        except (OSError, KeyError):
            continue
    return None


def read(run_dir: Path) -> tuple[System, dict, Path]:
    """(system, driver, path) of `load(run_dir)`."""
    loaded = load(run_dir)
    return loaded.system, loaded.driver, loaded.path
