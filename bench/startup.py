"""Start-up: `granpois --help`, time to the first event of `granpois run`, and the JIT compile cost.

Every timing is a fresh process, spawned by this one; medians of REPEATS. The numba cache of the cold
measurements is an empty temporary directory (NUMBA_CACHE_DIR), which the cached ones then reuse.
`make bench` runs this after the engine cases (python -m bench.startup runs it alone).
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from . import machine, results

REPEATS = 5
RUN_ARGS = ["run", "configs/demo.toml", "--set", "t_end=1", "--force", "-q"]  # 2D channel, N = 229
COMPILE = ("import time; t0 = time.monotonic();"
           "from granpois.config import from_dict; from granpois.state import initial_system;"
           "from granpois.engine.loop import advance; t1 = time.monotonic();"
           "s = initial_system(from_dict(dict(geometry='channel', nu=0.1, W_d=10.0, L_W=1.0)));"
           "advance(s.state, 1.0, 10, 2**62); print(t1 - t0, time.monotonic() - t1)")


def wall(cmd: list[str], env: dict | None = None) -> float:
    tick = time.monotonic()
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.monotonic() - tick


def help_times() -> dict:
    granpois = str(Path(sys.executable).with_name("granpois"))
    return {"help_s": statistics.median(wall([granpois, "--help"]) for _ in range(REPEATS)),
            "python_pass_s": statistics.median(wall([sys.executable, "-c", "pass"]) for _ in range(REPEATS))}


def compile_once(env: dict) -> tuple[float, float]:
    """(import seconds, first initial_system + advance seconds) of a fresh process."""
    out = subprocess.run([sys.executable, "-c", COMPILE], env=env, capture_output=True, text=True, check=True)
    imports, first = out.stdout.split()
    return float(imports), float(first)


def first_event_once(env: dict, run_dir: str) -> dict:
    """Phases of one `granpois run`, in seconds from the spawn."""
    with tempfile.NamedTemporaryFile(suffix=".json") as stamps:
        tick = time.monotonic()
        subprocess.run([sys.executable, "-m", "bench.first_event", stamps.name, *RUN_ARGS, "--out", run_dir],
                       env=env, check=True, stdout=subprocess.DEVNULL)
        marks = json.loads(Path(stamps.name).read_text())
    return {k: v - tick for k, v in marks.items()}


def _median_phases(runs: list[dict]) -> dict:
    return {k: statistics.median(r[k] for r in runs) for k in runs[0]}


def measure() -> dict:
    out = help_times()
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as runs:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        run_dir = os.path.join(runs, "demo")
        out["first_event_cold"] = first_event_once(env, run_dir)  # compiles into the empty cache
        out["first_event_cached"] = _median_phases([first_event_once(env, run_dir) for _ in range(REPEATS)])
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        imports, cold = compile_once(env)
        cached = [compile_once(env) for _ in range(REPEATS)]
    out["compile"] = {"import_s": statistics.median(c[0] for c in cached), "cold_s": cold,
                      "cached_s": statistics.median(c[1] for c in cached)}
    return out


def main() -> None:
    info = machine.describe()
    data = {"machine": info, "repeats": REPEATS, "run_command": "granpois " + " ".join(RUN_ARGS), **measure()}
    c, fe = data["compile"], data["first_event_cached"]
    print(f"granpois --help {data['help_s']:.3f} s (python -c pass {data['python_pass_s']:.3f} s); first event of a "
          f"cached run {fe['first_events']:.2f} s, cold {data['first_event_cold']['first_events']:.1f} s; "
          f"JIT cold {c['cold_s']:.1f} s, cached {c['cached_s']:.2f} s", flush=True)
    results.publish("startup", data)


if __name__ == "__main__":
    main()
