"""Atomic file writes: a reader sees the old file or the new one, never a half-written one.

The temporary file is named by host and process, beside the target, so two writers never share one,
and it is removed when the write fails. Importing this module imports nothing heavy.
"""

from __future__ import annotations

import contextlib
import os
import socket
from pathlib import Path


def temporary_name(path: str | Path) -> Path:
    """A temporary path beside `path`, unique to this host and process."""
    path = Path(path)
    return path.with_name(f".{path.name}.{socket.gethostname()}.{os.getpid()}.tmp")


@contextlib.contextmanager
def replacing(path: str | Path):
    """Yield a temporary path beside `path` for a writer that needs a file name (a streamed export, a
    figure); on a clean exit it replaces `path` in one rename (mode from the umask), on an error it is
    removed and `path` is left as it was."""
    path = Path(path)
    tmp = temporary_name(path)
    try:
        yield tmp
        chmod_from_umask(tmp)  # some writers (gsd) create their files 0640 whatever the umask
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def atomic_write_bytes(path: str | Path, data: bytes, fsync: bool = False) -> None:
    """Replace `path` by `data` in one rename (after an fsync of the data when `fsync`)."""
    with replacing(path) as tmp, open(tmp, "wb") as fh:
        fh.write(data)
        if fsync:
            fh.flush()
            os.fsync(fh.fileno())


def atomic_write_text(path: str | Path, text: str, fsync: bool = False) -> None:
    """Replace `path` by `text` (UTF-8) in one rename."""
    atomic_write_bytes(path, text.encode("utf-8"), fsync=fsync)


def write_if_changed(path: str | Path, text: str) -> bool:
    """Atomically write `text` unless `path` already holds exactly it; True if it wrote."""
    try:
        if Path(path).read_text(encoding="utf-8") == text:
            return False
    except (FileNotFoundError, UnicodeDecodeError):
        pass
    atomic_write_text(path, text)
    return True


def chmod_from_umask(path: str | Path) -> None:
    """Give `path` the mode a new file gets from the umask (0666 & ~umask), whatever wrote it."""
    os.chmod(path, 0o666 & ~_umask())


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
