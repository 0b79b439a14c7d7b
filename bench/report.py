"""docs/performance.md from the suites' JSON in bench/results/ (see bench.results).

`render(suites)` is a pure function of {suite name: its JSON}: one section per suite, in a fixed
order, each from that suite's latest results only; a suite that has not run yet gets a line saying
which target measures it. The comparison with the peer code, which no suite measures, is kept by
hand in bench/peers.md and appended. Nothing here measures anything.
"""

from __future__ import annotations

import math
from pathlib import Path

PEERS = Path(__file__).resolve().parent / "peers.md"
PEER_GROWTH = 3.8  # the fastest peer's growth of the cost per collision, N = 1e3 -> 1e6 (846a158, 2026-12-18)
TARGETS = {"engine_speed": "make bench", "startup": "make bench", "scaling": "make bench-scaling",
           "thesis_run": "make bench-thesis", "speed_error": "make speed-error"}
TITLES = {"engine_speed": "Engine speed", "startup": "Start-up and JIT compilation",
          "scaling": "Scaling with N", "thesis_run": "Thesis scale: the chapter-5 plates run",
          "speed_error": "Speed against error"}


def si(x: float | None, digits: int = 3) -> str:
    """0.523 M, 41.2 k, 980: rates readable at a glance."""
    if x is None or not math.isfinite(x):
        return "n/a"
    for scale, unit in ((1e9, " G"), (1e6, " M"), (1e3, " k")):
        if abs(x) >= scale:
            return f"{x / scale:.{digits}g}{unit}"
    return f"{x:.{digits}g}"


def num(x, spec: str = ".3g") -> str:
    """A number formatted with spec, or 'n/a' for a missing (None: NaN in the JSON) or infinite one."""
    if x is None or not math.isfinite(x):
        return "n/a"
    return format(x, spec)


def duration(seconds: float | None) -> str:
    """12.3 s, 4.5 min, 2.1 h."""
    if seconds is None or not math.isfinite(seconds):
        return "n/a"
    if seconds < 120:
        return f"{seconds:.3g} s"
    if seconds < 7200:
        return f"{seconds / 60:.3g} min"
    if seconds < 3 * 86400:
        return f"{seconds / 3600:.3g} h"
    return f"{seconds / 86400:.3g} days"


def machine_line(m: dict) -> str:
    load = ", ".join(f"{x:g}" for x in m.get("loadavg_at_start") or [])
    return (f"Measured {m['date']} on {m['cpu']} ({m['cores']} cores, load {load} at the start), Python {m['python']}, "
            f"numba {m['numba']}, numpy {m['numpy']}, granpois {m['granpois']} (commit {m['commit']}).")


def table(header: list[str], rows: list[list]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return out + ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]


def mib(nbytes: float) -> str:
    return f"{nbytes / 2**20:.0f} MiB"


# --- sections ----------------------------------------------------------------------------------
def engine_speed(d: dict) -> list[str]:
    rows = [[name, r["N"], f"{r['nu']:.3g}", si(r["collisions_per_s"]), si(r["events_per_s"]),
             f"{r['events_per_collision']:.2f}", f"{r['ns_per_event']:.0f}", f"{r['ratio_events_per_s']:.2f}",
             f"{r['ratio_collisions_per_s']:.2f}", f"{r['engine_bytes_per_particle']:.0f}", mib(r["peak_rss_bytes"]),
             f"{100 * r['spread']:.0f} %"] for name, r in d["cases"].items()]
    return [machine_line(d["machine"]), "",
            f"Each case in a fresh process, from the lattice: warm-up of 2 collisions per particle, then "
            f"{d['repeats']} x {d['seconds']:g} s timed; rates are medians of the repeats. Ratios are to the baseline's "
            f"median over its two measurements (first and last in the run; the second ran at "
            f"{d['baseline_drift']:.2f} x the first). Memory: engine state = sum of the nbytes of the arrays in "
            f"`System.arrays()` per particle; peak RSS is the whole process (Python, numpy, numba and "
            f"the compiled kernels are ~{mib(_median_rss0(d))} before the case is built). Spread = (max - min) / "
            f"median of the repeats' events/s. CSV: `bench/results/engine_speed.csv`.", ""] + table(
        ["case", "N", "nu", "collisions/s", "events/s", "events/collision", "ns/event", "ratio events/s",
         "ratio collisions/s", "engine B/particle", "peak RSS", "spread"], rows)


def _median_rss0(d: dict) -> float:
    vals = sorted(r["rss_before_case_bytes"] for r in d["cases"].values())
    return vals[len(vals) // 2]


def startup(d: dict) -> list[str]:
    c, fe, cold = d["compile"], d["first_event_cached"], d["first_event_cold"]
    phases = [["interpreter up", fe["interpreter_up"], cold["interpreter_up"]],
              ["granpois.cli, granpois.simulation and the engine imported (numpy, numba, h5py)", fe["imported"],
               cold["imported"]],
              ["run directory created (lattice, first predictions, frame 0, checkpoint 0)", fe["created"], cold["created"]],
              ["first events done (first `advance` call returned)", fe["first_events"], cold["first_events"]],
              ["process exit (run to t = 1 finished)", fe["exited"], cold["exited"]]]
    return [machine_line(d["machine"]), "",
            f"- `granpois --help`: **{d['help_s']:.3f} s** (median of {d['repeats']} fresh processes; goal < 0.3 s; "
            f"`python -c pass` takes {d['python_pass_s']:.3f} s on this machine).",
            f"- First event of `{d['run_command']}` with the numba cache filled: **{fe['first_events']:.2f} s** "
            f"from the spawn (median of {d['repeats']}); with an empty cache: {cold['first_events']:.1f} s.",
            f"- JIT compile of the engine (first `initial_system` + `advance` of a fresh process): "
            f"**{c['cold_s']:.1f} s** with an empty cache, **{c['cached_s']:.2f} s** loading numba's cache "
            f"(plus {c['import_s']:.2f} s importing numba and granpois). One compilation serves every case: all "
            f"take the same argument types (the dimension is an argument).", "",
            "Seconds from the spawn of the process to each phase (cached: median; cold: one run):", ""] + table(
        ["phase", "cached", "cold cache"], [[p, f"{a:.3f}", f"{b:.3f}"] for p, a, b in phases])


def scaling(d: dict) -> list[str]:
    lines = [machine_line(d["machine"]), "",
             f"Periodic elastic box, nu = {d['nu']}, g = 0, from the lattice after 2 collisions per particle, "
             f"{d['repeats']} x {d['seconds']:g} s each (medians); each N in a fresh process. Engine state fit: "
             f"bytes = fixed + per-particle x N over the four N.", ""]
    rows = []
    for dim, s in d["dims"].items():
        for r in s["cases"]:
            rows.append([f"{dim}D", r["N"], f"{r['ns_per_event']:.0f}", si(r["events_per_s"]),
                         f"{r['events_per_collision']:.2f}", f"{r['engine_bytes_per_particle']:.1f}",
                         mib(r["peak_rss_bytes"]), f"{100 * r['spread']:.0f} %"])
    lines += table(["dim", "N", "ns/event", "events/s", "events/collision", "engine B/particle", "peak RSS",
                    "spread"], rows)
    lines.append("")
    for dim, s in d["dims"].items():
        lines.append(f"- {dim}D: ns per event grows **{s['growth']:.2f}x** from N = 1e3 to 1e6 (the fastest peer: 3.8x); engine "
                     f"state **{s['engine_bytes_per_particle_fit']:.1f} B/particle** (+ {s['engine_bytes_fixed_fit'] / 1024:.0f} "
                     f"KiB fixed; goal < 300), process peak RSS {s['peak_rss_bytes_per_particle_fit']:.0f} B/particle.")
    return lines


def _share(d: dict) -> float:
    """The share of a core the thesis run got: CPU time over wall time."""
    return min(1.0, d["cpu_s"] / d["wall_s"])


def _levelled(x: dict) -> str:
    """Which extrapolation the flow's energy supports: levelled off (constant rate) or still growing."""
    if abs(x["energy_change_last_quarter"]) < 0.02:
        return "the flow has levelled off, so the constant rate is the likelier estimate."
    return "the flow is still accelerating, so the growing rate is the likelier estimate."


def thesis_one_core(d: dict) -> tuple[float, float]:
    """Seconds the thesis run takes on a core of its own (measured or extrapolated wall x its CPU share):
    (low, high); the same twice when it ran to the end."""
    if not d["capped"]:
        return d["wall_s"] * _share(d), d["wall_s"] * _share(d)
    x = d["extrapolation"]
    return x["wall_s_constant"] * _share(d), x["wall_s_growing"] * _share(d)


def thesis_run(d: dict) -> list[str]:
    n, ev = d["n_particles"], d.get("events")
    lines = [machine_line(d["machine"]), "", f"`{d['command']}` (N = {n}, to t = {d['t_end']:g}, frames every "
             f"{d['frame_dt']:g}), one process on one core:", ""]
    if d["capped"]:
        x = d["extrapolation"]
        lines += [f"- **Not run to the end** (a run that takes far longer than the goal is stopped and "
                  f"extrapolated): stopped at the {duration(d['max_wall_s'])} wall cap at t = {x['t_reached']:.4g} "
                  f"after {si(x['events_reached'])} events ({si(x['events_reached'] / x['wall_reached'])} events/s).",
                  f"- Events per unit time over the last quarter: {si(x['events_per_time_last_quarter'])}, "
                  f"{100 * x['growth_over_previous_quarter']:+.0f} % on the quarter before; most events are cell "
                  f"crossings, which grow with the speed of the flow. Its kinetic energy changed by "
                  f"{100 * x['energy_change_last_quarter']:+.1f} % over the last quarter (see the progress table): "
                  f"{_levelled(x)}",
                  f"- Extrapolated to t = {d['t_end']:g} at the last quarter's wall time per event: **~{duration(x['wall_s_growing'])}** "
                  f"wall and ~{si(x['events_growing'])} events if the rate keeps growing as it did (quadratic events(t) "
                  f"fitted to the second half); at least {duration(x['wall_s_constant'])} and {si(x['events_constant'])} "
                  f"events if it stopped growing now. Goal: < 10 min.",
                  f"- The run had {100 * _share(d):.0f} % of a core (CPU / wall; the machine is shared): on a core of its "
                  f"own: ~{duration(x['wall_s_constant'] * _share(d))} at the constant rate, "
                  f"~{duration(x['wall_s_growing'] * _share(d))} at the growing one."]
    else:
        lines += [f"- Wall time **{duration(d['wall_s'])}** (CPU {duration(d['cpu_s'])}: {100 * _share(d):.0f} % of a core "
                  f"on the shared machine; goal < 10 min), "
                  f"**{si(ev)} events**, {si(d['pair_collisions'])} pair collisions "
                  f"({d['pair_collisions'] / n:.0f} per particle), {si(ev / d['wall_s'])} events/s on average; "
                  f"peak RSS {mib(d['peak_rss_bytes'])}; exit code {d['exit_code']}."]
    lines += progress_table(d)
    lines += ["", "Per frame (from run.h5; E = kinetic energy per particle and degree of freedom, mean flow "
              "included, so it grows while the flow accelerates):", ""]
    rows = [[f"{f['t']:g}", si(f["events"]), si(f["pair_collisions"]), si(f["wall_collisions"]), si(f["cell_crossings"]),
             f"{f['E']:.4g}"] for f in d["frames"]]
    return lines + table(["t", "events", "pair collisions", "wall collisions", "cell crossings", "E"], rows)


def progress_table(d: dict, rows: int = 12) -> list[str]:
    """Every k-th status line of the run's log: how the event rate per unit time follows the flow."""
    p = d["progress"]
    if len(p) < 2:
        return []
    step = max(1, (len(p) - 1) // rows)
    picked = p[::step] if (len(p) - 1) % step == 0 else p[::step] + [p[-1]]
    out = [[duration(b[0]), f"{b[1]:.4g}", si(b[2]), si((b[2] - a[2]) / (b[1] - a[1])), si((b[2] - a[2]) / (b[0] - a[0])),
            f"{2 * b[3] / (d['dim'] * d['n_particles']):.4g}"] for a, b in zip(picked, picked[1:])]
    return ["", "Progress (the run's log.txt, a status line every 30 s; rates over the interval to the row before; "
            "E as in the frames below):", ""] + table(
        ["wall", "t", "events", "events per unit time", "events per wall second", "E"], out)


SECTIONS = {"engine_speed": engine_speed, "startup": startup, "scaling": scaling, "thesis_run": thesis_run}


def goals(suites: dict) -> list[str]:
    """The goals next to the latest measurement of each (or 'not measured')."""
    rows = []
    if "scaling" in suites:
        for dim, s in suites["scaling"]["dims"].items():
            rows.append([f"{dim}D ns/event growth N = 1e3 -> 1e6", f"<= {PEER_GROWTH}x (the fastest peer's)",
                         f"{s['growth']:.2f}x", _verdict(s["growth"] <= PEER_GROWTH)])
            rows.append([f"{dim}D engine bytes per particle", "< 300", f"{s['engine_bytes_per_particle_fit']:.0f}",
                         _verdict(s["engine_bytes_per_particle_fit"] < 300)])
    if "thesis_run" in suites:
        d = suites["thesis_run"]
        low, high = thesis_one_core(d)
        took = f"~{duration(low)} to {duration(high)} (extrapolated)" if d["capped"] else duration(low)
        verdict = _verdict(high < 600) if high < 600 or low >= 600 else "uncertain"
        rows.append(["chapter-5 plates run to t = 225, one core", "< 10 min", took, verdict])
    if "startup" in suites:
        h = suites["startup"]["help_s"]
        rows.append(["`granpois --help`", "< 0.3 s", f"{h:.3f} s", _verdict(h < 0.3)])
    if not rows:
        return ["No suite has run yet."]
    return table(["goal", "target", "measured", ""], rows)


TARGET_ROWS = (("make bench", ("engine_speed", "startup"), "engine speed on nine cases; start-up and JIT"),
               ("make bench-scaling", ("scaling",), "ns/event and memory from N = 1e3 to 1e6"),
               ("make bench-thesis", ("thesis_run",), "the chapter-5 plates run to t = 225 (stopped at 25 min and "
                                                      "extrapolated when longer)"),
               ("make speed-error", ("speed_error",), "statistical and systematic error against CPU time"))


def targets(suites: dict) -> list[str]:
    """The targets, what they measure and how long their last run took (from the suites' JSON)."""
    rows = []
    for target, names, what in TARGET_ROWS:
        walls = [suites[n].get("suite_wall_s") for n in names if n in suites]
        took = duration(sum(walls)) if walls and None not in walls and len(walls) == len(names) else "not run yet"
        rows.append([f"`{target}`", what, took])
    return table(["target", "measures", "wall time of its last run"], rows)


def _verdict(ok: bool) -> str:
    return "met" if ok else "**not met**"


def render(suites: dict) -> str:
    lines = ["# Performance", "",
             "Generated by `python -m bench.report` from the suites' results in `bench/results/` (one JSON and CSV per "
             "suite); every target below rewrites its own results and regenerates this file, so each section shows "
             "the latest run of its own suite, and the sections may come from different days (each says when and "
             "where it was measured). The machine is shared (2 cores; other jobs run beside these): "
             "rates are per CPU second of the measuring process (`time.process_time`), so time given to other "
             "processes does not count, but shared caches and memory bandwidth still do; rates drift from minute to "
             "minute, ratios within one section less. Numbers are medians of repeats where a suite repeats.", "",
             ] + targets(suites) + ["", "## Goals", ""] + goals(suites) + [
             "", "Each value is the latest of its suite; the suite's section below says when, on which machine and at "
             "which commit it was measured. The goal against the peer code is at the end.",
             "", "Growth of the cost per event from N = 1e3 to 1e6 is bounded by memory latency: the goal is to grow "
             f"no more than the fastest peer, whose cost per collision grows {PEER_GROWTH}x over the same decades on "
             "this machine (846a158, 2026-12-18). Why an exact event-driven code in one process cannot hold much "
             "less here, and every change that made the engine faster, each measured back to back and keyed by date "
             "and commit, are in the [benchmark log](benchmark-log.md). Speed against error beside the soft-sphere "
             "DEM of LAMMPS granular, on the same scenes: [lammps.md](lammps.md)."]
    for name in ("engine_speed", "startup", "scaling", "thesis_run", "speed_error"):
        lines += ["", f"## {TITLES[name]}", ""]
        if name not in suites:
            lines.append(f"Not measured yet: run `{TARGETS[name]}`.")
        else:
            lines += _renderer(name)(suites[name])
    if PEERS.exists():  # the hand-kept comparison with the peer code
        lines += [""] + PEERS.read_text().rstrip("\n").splitlines()
    return "\n".join(lines) + "\n"


def _renderer(name: str):
    if name == "speed_error":
        from .speed_error_report import render as speed_error
        return speed_error
    return SECTIONS[name]


def main() -> None:
    from . import results

    print(f"regenerated {results.regenerate()}")


if __name__ == "__main__":
    main()
