"""What a benchmark ran on: CPU model, cores, load, software versions and the date.

Every suite stores this with its numbers, because rates on a shared 2-core machine only mean
something next to the machine and the load they were measured under.
"""

from __future__ import annotations

import datetime
import os
import platform
import subprocess


def cpu_model(cpuinfo: str) -> str:
    """The first 'model name' of /proc/cpuinfo text (or 'unknown')."""
    for line in cpuinfo.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "model name":
            return value.strip()
    return "unknown"


def _read(path: str) -> str:
    try:
        with open(path) as f:
            return f.read()
    except OSError:
        return ""


def _git_commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True)
        return out.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def describe() -> dict:
    """The machine, the load at the start and the software, for a suite's JSON."""
    import numba
    import numpy

    from granpois import __version__

    load = _read("/proc/loadavg").split()[:3]
    return {
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "cpu": cpu_model(_read("/proc/cpuinfo")),
        "cores": os.cpu_count(),
        "loadavg_at_start": [float(x) for x in load] if load else None,
        "python": platform.python_version(),
        "numba": numba.__version__,
        "numpy": numpy.__version__,
        "granpois": __version__,
        "commit": _git_commit(),
    }
