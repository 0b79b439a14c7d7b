"""The state of one sweep point: point.toml (what ran, when, how it ended), its lock, its file signatures.

point.toml is rewritten atomically at every step of `run_point`; the point's run-directory lock (io.lock)
is held by the one process working on the point, so `status` can tell a running point from one whose
process is gone.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from ..config import tomllib
from ..io.files import atomic_write_text
from ..io.lock import holder
from .spec import ANALYSES, STATE_FILE


def read_state(point_dir: Path) -> dict:
    """point.toml as a dict ({} if there is none; state "unknown" if it is unreadable)."""
    path = Path(point_dir) / STATE_FILE
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        return {}
    except (tomllib.TOMLDecodeError, UnicodeDecodeError):
        return {"state": "unknown", "reason": f"{STATE_FILE} unreadable"}


def write_state(point_dir: Path, state: dict) -> None:
    """Replace point.toml by `state` (None values left out) and the time of writing."""
    import tomli_w

    state = {k: v for k, v in state.items() if v is not None}
    state["updated"] = now()
    atomic_write_text(Path(point_dir) / STATE_FILE, tomli_w.dumps(state))


def now() -> str:
    """The local time as written into point.toml."""
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


def signature(path: Path) -> list:
    """Size and modification time of a file: changes whenever the run writes it."""
    try:
        st = path.stat()
    except FileNotFoundError:
        return []
    return [st.st_size, st.st_mtime_ns]


def text_hash(path: Path) -> str:
    """The first 16 hex digits of the file's SHA-256: tells whether a point's config.toml changed."""
    import hashlib

    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def is_locked(point_dir: Path) -> bool:
    """True if some process holds the point's lock (a runner is working on it): the run directory's
    own lock (io.lock), which the point runner and the run it starts share."""
    return holder(point_dir) is not None


def slurm_id() -> str | None:
    """JOB_TASK of the SLURM array task this process runs in (or the job id; None outside SLURM)."""
    env = os.environ
    if env.get("SLURM_ARRAY_JOB_ID") and env.get("SLURM_ARRAY_TASK_ID"):
        return f"{env['SLURM_ARRAY_JOB_ID']}_{env['SLURM_ARRAY_TASK_ID']}"
    return env.get("SLURM_JOB_ID")


def analysis_done(point_dir: Path, state: dict, name: str, args: str, run_sig: list) -> bool:
    """Whether point.toml records `name` done with these options on this run, and its summary is there."""
    done = state.get("analyses", {}).get(name)
    return (bool(done) and done.get("args") == args and done.get("run") == run_sig
            and (point_dir / ANALYSES[name]).exists())
