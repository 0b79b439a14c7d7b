"""Thesis scale: the chapter-5 run (3D plates, N = 123759, nu = 0.15, e_n = 0.85) to t = 225 on one core.

`make bench-thesis` runs it through the real command line (`granpois run configs/plates_ch5.toml
--set t_end=225 --set frame_dt=25`: sparse frames, so the disk holds 10 frames, not 225), timing the
child process (wall and CPU) and reading its events from run.h5 and its progress from log.txt.

If the run would exceed the wall cap (GRANPOIS_THESIS_MAX_S, default 1500 s) it is stopped with
SIGTERM (it checkpoints and exits 75) and the rest is extrapolated from the progress log, which the
results and the document then say. The flow between these smooth-ish plates (beta_w = -0.6) keeps
accelerating for a long time, and the cell crossings (most of the events) grow with its speed, so the
extrapolation gives two numbers: the last quarter's event rate per unit time held constant (a lower
bound while the rate grows) and events(t) continued as the quadratic fitted to the second half (the
rate growing linearly; an upper bound once the flow levels off, which the kinetic energy in the
progress log shows).
"""

from __future__ import annotations

import os
import re
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

from . import machine, results

CONFIG = "configs/plates_ch5.toml"
T_END = 225.0
FRAME_DT = 25.0
RUN_DIR = Path("runs/bench_thesis_plates")
MAX_WALL_S = float(os.environ.get("GRANPOIS_THESIS_MAX_S", "1500"))
EXIT_INTERRUPTED = 75
STATUS = re.compile(r"^(\S+ \S+)\s+t = (\S+)\s+events = (\d+).*E = (\S+)")


def command() -> list[str]:
    return [sys.executable, "-m", "granpois", "run", CONFIG, "--set", f"t_end={T_END:g}", "--set",
            f"frame_dt={FRAME_DT:g}", "--out", str(RUN_DIR), "--force", "-q"]


def run_child(max_wall_s: float) -> dict:
    """Run the command; stop it with SIGTERM at the cap. Wall, CPU and peak RSS of the child."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    tick = time.monotonic()
    child = subprocess.Popen(command())
    try:
        code = child.wait(timeout=max_wall_s)
    except subprocess.TimeoutExpired:
        child.send_signal(signal.SIGTERM)  # our own child: it checkpoints and exits 75
        code = child.wait()
    capped = code == EXIT_INTERRUPTED  # by the cap or by someone else's SIGTERM: not at t_end either way
    wall = time.monotonic() - tick
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"exit_code": code, "capped": capped, "wall_s": wall, "cpu_s": cpu, "peak_rss_bytes": after.ru_maxrss * 1024}


def progress_from_log(text: str) -> list[tuple[float, float, int, float]]:
    """(wall seconds since the log's first line, the run's start; t; events; total kinetic energy) of
    log.txt's status lines, which the run writes every 30 s."""
    stamp = lambda line: time.mktime(time.strptime(line[:19], "%Y-%m-%d %H:%M:%S"))  # noqa: E731
    lines = text.splitlines()
    rows = [(stamp(m.group(1)), float(m.group(2)), int(m.group(3)), float(m.group(4)))
            for m in map(STATUS.match, lines) if m]
    return [(s - stamp(lines[0]), t, ev, e) for s, t, ev, e in rows]


def extrapolate(progress: list[tuple], t_end: float) -> dict:
    """Events and wall time to t_end from the progress (wall, t, events, ...) of a run stopped early.

    Wall time per event is the last quarter's. Events: 'constant' holds the last quarter's events per
    unit time (a lower bound while the rate still grows); 'growing' continues the quadratic events(t)
    fitted to the second half of the progress, the rate growing linearly (an upper bound once the
    flow levels off). `growth` is how much the rate per unit time grew from the quarter before the last.
    """
    import numpy as np

    n = len(progress)
    q = max(1, n // 4)
    last, start, prev = progress[-1], progress[-1 - q], progress[max(0, n - 1 - 2 * q)]
    ev_per_t = (last[2] - start[2]) / (last[1] - start[1])
    wall_per_ev = (last[0] - start[0]) / (last[2] - start[2])
    prev_rate = (start[2] - prev[2]) / (start[1] - prev[1]) if start[1] > prev[1] else float("nan")
    half = np.array([p[:3] for p in progress[n // 2:]], dtype=float)
    quad = np.polyfit(half[:, 1], half[:, 2], 2) if len(half) >= 3 else None
    constant = last[2] + (t_end - last[1]) * ev_per_t
    growing = max(constant, float(np.polyval(quad, t_end))) if quad is not None else constant
    energy_change = last[3] / start[3] - 1.0 if len(last) > 3 else float("nan")
    return {"t_reached": last[1], "events_reached": last[2], "wall_reached": last[0],
            "energy_change_last_quarter": energy_change,
            "events_per_time_last_quarter": ev_per_t, "growth_over_previous_quarter": ev_per_t / prev_rate - 1.0,
            "wall_per_event_last_quarter": wall_per_ev,
            "events_constant": constant, "wall_s_constant": last[0] + (constant - last[2]) * wall_per_ev,
            "events_growing": growing, "wall_s_growing": last[0] + (growing - last[2]) * wall_per_ev}


def frames_table(run_dir: Path) -> list[dict]:
    """Per frame: t, events, pair/wall collisions, cell crossings, E per particle (from run.h5)."""
    import h5py

    with h5py.File(run_dir / "run.h5", "r") as f:
        obs = f["observables"]
        times = obs["events/time"][:]
        n, dim = f["parameters"].attrs["n_particles"], f["parameters"].attrs["dim"]
        cols = {k: obs[f"{k}/value"][:] for k in ("events", "pair_collisions", "wall_collisions", "cell_crossings")}
        energy = obs["kinetic_energy/value"][:] * 2.0 / (dim * n)
    return [{"t": float(t), **{k: int(v[i]) for k, v in cols.items()}, "E": float(energy[i])}
            for i, t in enumerate(times)]


def size() -> tuple[int, int]:
    """(N, dim) of the run."""
    import h5py

    with h5py.File(RUN_DIR / "run.h5", "r") as f:
        return int(f["parameters"].attrs["n_particles"]), int(f["parameters"].attrs["dim"])


CHILD_KEYS = ("exit_code", "capped", "wall_s", "cpu_s", "peak_rss_bytes")


def summarise(info: dict, child: dict) -> dict:
    """The suite's results from the run directory (frames, log) and the child's timings."""
    frames = frames_table(RUN_DIR)
    progress = progress_from_log((RUN_DIR / "log.txt").read_text())
    n, dim = size()
    data = {"machine": info, "config": CONFIG, "t_end": T_END, "frame_dt": FRAME_DT, "n_particles": n, "dim": dim,
            "command": "granpois " + " ".join(command()[3:]), "max_wall_s": MAX_WALL_S, **child,
            "frames": frames, "progress": progress}
    if child["capped"]:
        data["extrapolation"] = extrapolate(progress, T_END)
    else:
        data["events"] = frames[-1]["events"]
        data["pair_collisions"] = frames[-1]["pair_collisions"]
    return data


def reanalyse() -> None:
    """`python -m bench.thesis_run --reanalyse`: the stored run and timings, summarised again (after a
    change to this analysis; runs nothing)."""
    old = results.load_all()["thesis_run"]
    data = summarise(old["machine"], {k: old[k] for k in CHILD_KEYS})
    data["suite_wall_s"] = old.get("suite_wall_s", old["wall_s"])  # results older than the field: the child's wall
    results.publish("thesis_run", data, data["frames"])


def main() -> None:
    if "--reanalyse" in sys.argv[1:]:
        return reanalyse()
    info = machine.describe()
    print(f"thesis run: {' '.join(command()[1:])} (cap {MAX_WALL_S:g} s wall)", flush=True)
    child = run_child(MAX_WALL_S)
    if child["exit_code"] not in (0, EXIT_INTERRUPTED):
        raise SystemExit(f"the thesis run failed (exit code {child['exit_code']}); see {RUN_DIR / 'log.txt'}")
    data = summarise(info, child)
    last = data["frames"][-1]
    print(f"wall {child['wall_s']:.1f} s, CPU {child['cpu_s']:.1f} s, exit {child['exit_code']}, "
          f"last frame t = {last['t']:g} with {last['events']} events", flush=True)
    results.publish("thesis_run", data, data["frames"])


if __name__ == "__main__":
    main()
