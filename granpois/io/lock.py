"""One writer per directory: an exclusive advisory lock (flock) on DIRECTORY/.lock.

The lock file holds "host PID" of its holder, for the error a second writer gets. The kernel drops
the lock when the holder's process ends, however it ends (SIGKILL included), so a lock is never
stale; the file itself stays behind and means nothing without the lock. Readers take no lock.

Within one process the lock is shared: a second `DirLock` on the same directory counts up and the
lock is released when the last one is. flock works on local file systems and on NFS (Linux maps it
to an NFS byte-range lock there). Imports nothing heavy.

Use: `with DirLock(run_dir): ...`, or `lock = DirLock(run_dir).acquire()` ... `lock.release()`;
`holder(run_dir)` says who holds a directory (None if nobody; it takes the lock shared for an
instant, which a writer starting then waits out).
"""

from __future__ import annotations

import fcntl
import os
import socket
import time
from pathlib import Path

from ..errors import RunDirError

NAME = ".lock"
PROBE_WAIT_S = 0.2  # a writer retries this long before it calls the directory busy (holder's probes)

_held: dict[str, list] = {}  # realpath of the lock file -> [fd, count] for the locks this process holds


class DirLock:
    """An exclusive lock on `directory` (which must exist) for one writer process."""

    def __init__(self, directory: str | Path):
        self.directory = Path(directory)
        self.path = self.directory / NAME
        self._key: str | None = None

    def acquire(self, wait_s: float = PROBE_WAIT_S) -> "DirLock":
        """Take the lock (waiting at most wait_s for it: `holder` probes hold it shared for an instant)
        or raise RunDirError naming the directory and the holder's host and PID."""
        if self._key is not None:
            return self
        key = os.path.realpath(self.path)
        if key in _held:
            _held[key][1] += 1
            self._key = key
            return self
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        except OSError as exc:
            raise RunDirError(f"{self.directory}: cannot be written ({exc.strerror})") from None
        deadline = time.monotonic() + wait_s
        try:
            while True:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except BlockingIOError:
                    if time.monotonic() >= deadline:
                        raise
                    time.sleep(0.02)
        except BlockingIOError:
            os.close(fd)
            raise RunDirError(f"{self.directory}: in use by another granpois process ({_describe(self.path)}); "
                              f"wait for it to end or stop it first") from None
        except OSError as exc:
            os.close(fd)
            raise RunDirError(f"{self.directory}: cannot be locked ({exc.strerror})") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{socket.gethostname()} {os.getpid()}\n".encode())
        _held[key] = [fd, 1]
        self._key = key
        return self

    def release(self) -> None:
        """Give the lock up (a no-op if this object does not hold it)."""
        if self._key is None:
            return
        entry = _held[self._key]
        entry[1] -= 1
        if entry[1] == 0:
            del _held[self._key]
            os.close(entry[0])  # closing the descriptor releases the flock
        self._key = None

    @property
    def held(self) -> bool:
        return self._key is not None

    def __enter__(self) -> "DirLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def _describe(path: Path) -> str:
    """'host H, PID P' from a held lock file (a holder that has not yet written it: 'starting')."""
    try:
        words = path.read_text().split()
    except OSError:
        words = []
    if len(words) != 2:
        return "host and PID not yet written"
    return f"host {words[0]}, PID {words[1]}"


def holder(directory: str | Path) -> str | None:
    """'host H, PID P' of the process holding `directory`'s lock, None if no process holds it."""
    path = Path(directory) / NAME
    if os.path.realpath(path) in _held:
        return f"host {socket.gethostname()}, PID {os.getpid()}"
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return _describe(path)
    finally:
        os.close(fd)
    return None
