"""checkpoint.h5: the complete engine state plus the driver's counters, written atomically.

Write goes to checkpoint.h5.tmp (fsync'd), the current checkpoint becomes checkpoint.prev.h5, then
the temporary file is renamed into place: a crash at any moment leaves a complete checkpoint.
"""

from __future__ import annotations

import os
from pathlib import Path

import h5py
import numpy as np

from .. import __version__
from ..engine import codes
from ..engine.bundles import Calendar
from ..errors import RunDirError
from ..state import ARRAYS, CALENDAR, System, pack

SCHEMA = "granpois-checkpoint"
# 2: the co-moving frame (acc, counts, params grew); 3: pair runner-ups; 4: the bucket calendar.
# Older ones are upgraded on read.
SCHEMA_VERSION = 4
V3_CALENDAR = ("heap_key", "heap_id", "heap_pos")
NAME = "checkpoint.h5"
PREV = "checkpoint.prev.h5"


def write(run_dir: Path, system: System, driver: dict) -> Path:
    """Atomically replace run_dir/checkpoint.h5 with the current state; returns its path."""
    final = run_dir / NAME
    tmp = run_dir / (NAME + ".tmp")
    with h5py.File(tmp, "w") as f:
        f.attrs["schema"] = SCHEMA
        f.attrs["schema_version"] = SCHEMA_VERSION
        f.attrs["granpois_version"] = __version__
        f.attrs["dim"] = system.dim
        state = f.create_group("state")
        for name, array in system.arrays().items():
            state.create_dataset(name, data=array)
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


def _upgrade_v1(arrays: dict) -> None:
    """A version-1 state in the lab frame: room for the frame in acc, counts and params (all zero:
    the lab frame, never checked), so the run goes on exactly as it would have."""
    v1_nacc = codes.A_UFRAME
    arrays["acc"] = np.insert(arrays["acc"], v1_nacc, np.zeros(codes.NACC - v1_nacc))
    arrays["counts"] = np.append(arrays["counts"], np.zeros(codes.NCOUNTS - len(arrays["counts"]), dtype=np.int64))
    arrays["params"] = np.append(arrays["params"], np.zeros(codes.NPARAMS - len(arrays["params"])))


def _upgrade_v2(arrays: dict) -> None:
    """A version-2 state kept one pair candidate per particle: its runner-up is not known (-inf),
    so its next stale event scans, as version 2 did."""
    n = len(arrays["cand_t"])
    arrays["cand_t"] = np.stack([arrays["cand_t"], np.full(n, -np.inf)], axis=1)
    arrays["ev"] = np.hstack([arrays["ev"], np.tile(np.array([-1, 0], dtype=np.int64), (n, 1))])


def _upgrade_v3(arrays: dict) -> None:
    """A version-3 state kept one binary heap over all particles: each particle's time is its key
    there, and the bucket calendar is built from those times (the same events in the same order)."""
    from ..engine.calendar import cal_build, new_calendar

    heap_key, heap_id = arrays.pop("heap_key"), arrays.pop("heap_id")
    del arrays["heap_pos"]
    calendar = new_calendar(len(heap_key))
    calendar["event_t"][heap_id] = heap_key
    cal_build(Calendar(**calendar))
    arrays.update(calendar)


def _read_one(path: Path) -> tuple[System, dict]:
    with h5py.File(path, "r") as f:
        if f.attrs.get("schema") != SCHEMA:
            raise RunDirError(f"{path}: not a granpois checkpoint")
        version = int(f.attrs.get("schema_version", 1))
        names = ARRAYS if version >= 4 else [n for n in ARRAYS if n not in CALENDAR] + list(V3_CALENDAR)
        arrays = {name: f["state"][name][()] for name in names}
        if version < 2:
            _upgrade_v1(arrays)
        if version < 3:
            _upgrade_v2(arrays)
        if version < 4:
            _upgrade_v3(arrays)
        driver = {key: (value.item() if isinstance(value, np.generic) else value)
                  for key, value in f["driver"].attrs.items()}
        dim = int(f.attrs["dim"])
    pack(arrays)  # here, not in System: the dict holds the only references, so the peak is one copy
    return System(dim=dim, **arrays), driver


def read(run_dir: Path) -> tuple[System, dict, Path]:
    """Load the newest readable checkpoint (falling back to checkpoint.prev.h5)."""
    errors = []
    for name in (NAME, PREV):
        path = run_dir / name
        if not path.exists():
            continue
        try:
            system, driver = _read_one(path)
            return system, driver, path
        except (OSError, KeyError) as exc:
            errors.append(f"{path.name}: {exc}")
    detail = "; ".join(errors) if errors else "no checkpoint.h5"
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
