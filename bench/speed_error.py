"""`make speed-error`: how long a run must be for a given error, and what each speed knob costs in bias.

Two parts, each a set of real runs on this machine (CPU time = time.process_time of this process,
frames and checkpoints included):

1. Statistical error against CPU time. One long steady run per case; its steady part is cut into
   2^k disjoint windows (k = 0 .. LEVELS-1) and `granpois bin` (profiles.compute) is run on each, so
   every window length gives the block-jackknife standard error of the centreline temperature T_0,
   the wall slip U_w and the mass flux Q (root mean square over the windows of that length) and,
   with >= 4 windows, the standard deviation of the windows' estimates, the standard error measured
   directly. In a periodic box the collision frequency is timed the same way from the engine's
   counters. se = a / sqrt(cpu) is fitted to each, and the CPU time to 1 % and 0.1 % read off (or
   extrapolated along it when the run did not get there).
2. Systematic error against speed, one knob at a time: the TC duration t_c, the frame interval,
   N (finite size in a periodic box, against Enskog) and the bin width.

Results: bench/results/speed_error.json, docs/speed_error.png, and the section of docs/performance.md
(bench.speed_error_report). Run directories: runs/speed_error/ (replaced on every run).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from . import error_law, machine, results

RUNS = Path("runs/speed_error")
LEVELS = 6  # windows of the steady part: 1, 2, 4, ..., 32
OBSERVABLES = {"T_0": "centreline T", "y_walls.U_w": "wall slip U_w", "Q": "mass flux Q"}

# Part 1: the cases (config file, overrides, end of the transient, end of the run).
LAW_CASES = {
    "2D channel": dict(config="configs/bimodality_nu0.1.toml", set=dict(e_n=0.9, collisions_per_particle=0.0, frame_dt=1.0,
                                                                          checkpoint_dt=1e9),
                       t_from=200.0, t_end=3400.0),
    "3D plates": dict(keys=dict(geometry="plates", nu=0.15, e_n=0.9, beta_w=1.0, W_d=20.0, L_W=2.0, D_W=1.0,
                                frame_dt=1.0, checkpoint_dt=1e9), t_from=50.0, t_end=690.0),
}
BOX_CASES = {"3D periodic box": dict(dim=3, n=4000), "2D periodic box": dict(dim=2, n=4000)}
BOX_NU, BOX_SAMPLE_DT, BOX_SAMPLES = 0.15, 0.25, 4096


def load_config(case: dict):
    """The case's config, ending at its t_end (the thesis configs may end on a collision count)."""
    from granpois.config import from_dict, load

    overrides = {**case.get("set", {}), "t_end": case["t_end"]}
    if "config" in case:
        return load(case["config"], [f"{k}={v!r}" for k, v in overrides.items()])
    return from_dict({**case["keys"], **overrides})


def simulate(name: str, config, t_from: float, t_end: float) -> dict:
    """A run into runs/speed_error/<name>: the transient to t_from, then the measured part to t_end."""
    from granpois.engine import codes
    from granpois.simulation import Run

    run = Run.create(config, RUNS / name, force=True)
    run.advance(t_end=t_from, quiet=True)
    c0 = run.system.counts.copy()
    cpu = time.process_time()
    run.advance(t_end=t_end, quiet=True)
    cpu = time.process_time() - cpu
    d = run.system.counts - c0
    return {"dir": str(RUNS / name), "N": run.system.n, "t_from": t_from, "t_end": t_end, "cpu_s": cpu,
            "cpu_per_time": cpu / (t_end - t_from), "events": int(d[codes.C_EVENTS]), "pairs": int(d[codes.C_PAIR]),
            "tc_elastic_fraction": int(d[codes.C_TC_ELASTIC]) / max(1, int(d[codes.C_PAIR]))}


def bin_values(run, t_from: float, t_to: float | None = None, bins=None) -> tuple[dict, dict]:
    """(values, errors) of `granpois bin` over [t_from, t_to] for the whole-run quantities."""
    from granpois.analysis import profiles

    r = profiles.compute(run, profiles.BinOptions(t_from=t_from, t_to=t_to, bins=bins))
    return r.whole, r.whole_err


# --- part 1: statistical error against CPU time -----------------------------------------------
def law_levels(run, t_from: float, t_end: float, cpu_per_time: float) -> dict:
    """observable -> per window length: CPU time, rms jackknife SE, spread SE, windows."""
    out = {name: [] for name in OBSERVABLES}
    for level in error_law.windows(t_from, t_end, LEVELS):
        est = [bin_values(run, a, b) for a, b in level]
        length = level[0][1] - level[0][0]
        for name in OBSERVABLES:
            values = [v[name] for v, _ in est]
            errs = np.array([e[name] for _, e in est])
            out[name].append({"window_time": length, "cpu_s": length * cpu_per_time, "windows": len(level),
                              "se_jackknife": float(np.sqrt(np.nanmean(errs**2))),
                              "se_spread": error_law.spread_se(values) if len(level) >= 4 else None,
                              "mean": float(np.nanmean(values))})
    return out


def law_summary(levels: list[dict], value: float, total_cpu: float, key: str = "se_jackknife") -> dict:
    """Fit se = a/sqrt(cpu) to the levels; CPU time to 1 % and 0.1 % relative error.

    With jackknife errors the prefactor a is the whole run's (the first level): its blocks are the
    longest, while a short window's blocks can be shorter than the correlation time, which makes its
    error bar too small. Directly measured spreads have no such bias: a then pools all levels.
    """
    fit = error_law.fit_inverse_sqrt([lv["cpu_s"] for lv in levels], [lv[key] for lv in levels])
    if key == "se_jackknife":
        fit["a_fixed"] = levels[0][key] * math.sqrt(levels[0]["cpu_s"])
    out = {"value": value, "fit": fit, "levels": levels, "prefactor_from": "whole run" if key == "se_jackknife"
           else "all window lengths"}
    for label, rel in (("1pct", 0.01), ("0.1pct", 0.001)):
        cpu = error_law.cpu_to_reach(fit["a_fixed"], value, rel)
        out[f"cpu_{label}"] = cpu
        out[f"reached_{label}"] = bool(cpu <= total_cpu)
    return out


def law_case(name: str, case: dict) -> dict:
    from granpois.analysis.frames import open_run

    sim = simulate(name.replace(" ", "_"), load_config(case), case["t_from"], case["t_end"])
    run = open_run(sim["dir"])
    levels = law_levels(run, case["t_from"], case["t_end"], sim["cpu_per_time"])
    full = {name_: lv[0]["mean"] for name_, lv in levels.items()}
    print(f"  {name}: N = {sim['N']}, {sim['cpu_per_time'] * 1e3:.2f} ms CPU per unit time, "
          f"{sim['cpu_s']:.0f} s measured", flush=True)
    return {**sim, "observables": {o: law_summary(lv, full[o], sim["cpu_s"]) for o, lv in levels.items()}}


def equilibrated_box(dim: int, n: int):
    """Elastic periodic box at BOX_NU after 20 collisions per particle (well past the lattice's memory)."""
    from .engine_speed import periodic
    from .measure import build, warm_up

    _, s = build(periodic(dim, n, BOX_NU))
    warm_up(s, 20.0)
    return s


def box_series(dim: int, n: int, samples: int, sample_dt: float) -> tuple[object, np.ndarray]:
    """Elastic periodic box: (system, rows of cumulative (t, pairs, cpu) every sample_dt)."""
    from granpois.engine import codes
    from granpois.engine.loop import advance

    from .measure import check_status

    s = equilibrated_box(dim, n)
    rows = [(s.t, int(s.counts[codes.C_PAIR]), time.process_time())]
    for _ in range(samples):
        status, _ = advance(s.state, s.t + sample_dt, 10**12, 2**62)
        check_status(status)
        rows.append((s.t, int(s.counts[codes.C_PAIR]), time.process_time()))
    return s, np.array(rows)


def box_case(name: str, dim: int, n: int) -> dict:
    """Collision frequency of an elastic periodic box: SE of blocks of 2^k samples against CPU time."""
    s, rows = box_series(dim, n, BOX_SAMPLES, BOX_SAMPLE_DT)
    t, pairs, cpu = rows[:, 0], rows[:, 1], rows[:, 2] - rows[0, 2]
    cpu_per_sample = cpu[-1] / BOX_SAMPLES
    levels, per = [], 1
    while BOX_SAMPLES // per >= 8:
        omegas = error_law.block_series(pairs, t, n, per)
        levels.append({"window_time": per * BOX_SAMPLE_DT, "cpu_s": per * cpu_per_sample, "windows": len(omegas),
                       "se_spread": error_law.spread_se(omegas), "mean": float(np.mean(omegas))})
        per *= 2
    omega = 2.0 * (pairs[-1] - pairs[0]) / (n * (t[-1] - t[0]))
    print(f"  {name}: N = {n}, omega = {omega:.4f}, {cpu[-1]:.0f} s measured", flush=True)
    return {"N": n, "dim": dim, "nu": BOX_NU, "cpu_s": float(cpu[-1]), "cpu_per_time": float(cpu[-1] / (t[-1] - t[0])),
            "observables": {"omega": law_summary(levels, omega, float(cpu[-1]), key="se_spread")}}


# --- part 2: knobs --------------------------------------------------------------------------
TC_CASE = dict(config="configs/bimodality_nu0.3.toml", set=dict(e_n=0.7, L_W=1.0), t_end=300.0)  # N = 509
TC_VALUES = (1e-9, 1e-6, 1e-5, 1e-4, 1e-3, 3e-3, 1e-2, 3e-2)
TC_RELAX, TC_MEASURE, TC_SAMPLE_DT, TC_BLOCKS = 50.0, 300.0, 1.0, 10
TC_REPEATS = 3  # each window's CPU (~1.5 s) is the least of this many runs of it: one alone varied +-30 %
TC_OBSERVABLES = ("E", "U", "omega", "dissipation")


def relative_bias(x: float, dx: float, ref: float, dref: float) -> tuple[float, float]:
    """x / ref - 1 and its error, the two independent."""
    r = x / ref
    return r - 1.0, abs(r) * math.hypot(dx / x, dref / ref)


def copy_system(s):
    import dataclasses

    return dataclasses.replace(s, **{k: v.copy() for k, v in s.arrays().items()})


def box_samples(s, duration: float, dt: float) -> tuple[dict, float]:
    """Every dt: E (2 KE / (dim N), mean flow included), U = <v_x> (the mean flow, so Q up to a
    constant), omega = 2 pairs / (N dt) and the dissipation per particle and unit time; and the CPU."""
    from granpois.engine import codes
    from granpois.engine.loop import advance

    from .measure import check_status

    n, series = s.n, {k: [] for k in TC_OBSERVABLES}
    cpu = time.process_time()
    for _ in range(int(round(duration / dt))):
        pairs0 = int(s.counts[codes.C_PAIR])
        loss0 = s.acc[codes.A_ELOSS_PAIR] + s.acc[codes.A_ELOSS_WALL]
        status, _ = advance(s.state, s.t + dt, 10**12, 2**62)
        check_status(status)
        v = s.velocities_at(s.t)
        series["E"].append(float((v * v).sum()) / (s.dim * n))
        series["U"].append(float(v[:, 0].mean()))
        series["omega"].append(2.0 * (int(s.counts[codes.C_PAIR]) - pairs0) / (n * dt))
        series["dissipation"].append((s.acc[codes.A_ELOSS_PAIR] + s.acc[codes.A_ELOSS_WALL] - loss0) / (n * dt))
    return {k: np.array(v) for k, v in series.items()}, time.process_time() - cpu


def batch_mean(x: np.ndarray, blocks: int) -> tuple[float, float]:
    means = np.array([b.mean() for b in np.array_split(x, blocks)])
    return float(means.mean()), float(means.std(ddof=1) / math.sqrt(blocks))


def knob_tc() -> dict:
    """The dense inelastic channel, brought to its steady flow at the default t_c, then continued with
    each t_c from that same state: relaxed for TC_RELAX, measured for TC_MEASURE (CPU per unit time,
    the TC-elastic fraction and the bias of E, U, omega and the dissipation)."""
    from granpois.engine import codes
    from granpois.engine.loop import advance
    from granpois.state import initial_system

    start = initial_system(load_config(TC_CASE))
    advance(start.state, TC_CASE["t_end"], 10**12, 2**62)
    rows, relaxed = [], {}
    for t_c in TC_VALUES:
        s = copy_system(start)
        s.params[codes.P_TC] = t_c
        row = {"t_c": t_c, "N": s.n}
        try:
            advance(s.state, s.t + TC_RELAX, 10**12, 2**62)
            relaxed[t_c] = copy_system(s)
            c0 = s.counts.copy()
            series, cpu = box_samples(s, TC_MEASURE, TC_SAMPLE_DT)
        except RuntimeError as exc:
            rows.append({**row, "failed": str(exc)})
            continue
        d = s.counts - c0
        row.update(cpu_per_time=cpu / TC_MEASURE, events_per_collision=int(d[codes.C_EVENTS]) / max(1, int(d[codes.C_PAIR])),
                   tc_elastic_fraction=int(d[codes.C_TC_ELASTIC]) / max(1, int(d[codes.C_PAIR])))
        for k, x in series.items():
            row[k], row[k + "_err"] = batch_mean(x, TC_BLOCKS)
        rows.append(row)
    for _ in range(TC_REPEATS - 1):  # every window again, in rounds over all t_c so that drift hits each alike
        for row in rows:
            if "failed" not in row:
                cpu = box_samples(copy_system(relaxed[row["t_c"]]), TC_MEASURE, TC_SAMPLE_DT)[1]
                row["cpu_per_time"] = min(row["cpu_per_time"], cpu / TC_MEASURE)
    for row in rows:
        if "failed" not in row:
            print(f"  t_c = {row['t_c']:g}: {row['cpu_per_time'] * 1e3:.1f} ms CPU per unit time, omega t_c = "
                  f"{row['omega'] * row['t_c']:.3g}, TC-elastic {row['tc_elastic_fraction']:.3g}", flush=True)
    ref = rows[0]
    for r in rows[1:]:
        if "failed" in r or "failed" in ref:
            continue
        r["speedup"] = ref["cpu_per_time"] / r["cpu_per_time"]
        for k in TC_OBSERVABLES:
            r[k + "_bias"], r[k + "_bias_err"] = relative_bias(r[k], r[k + "_err"], ref[k], ref[k + "_err"])
    return {"case": TC_CASE, "t_from": TC_CASE["t_end"], "relax": TC_RELAX, "measure": TC_MEASURE, "rows": rows,
            "repeats": TC_REPEATS}


FRAME_CASE = {**LAW_CASES["2D channel"], "t_end": 700.0}
FRAME_DTS = (0.1, 0.3, 1.0, 3.0, 10.0)
FRAME_BUDGET_S = 60.0  # the fixed CPU time at which the errors are compared


def profile_rms_error(run, t_from: float) -> float:
    """Root mean square over bins of the relative standard error of T(y)."""
    from granpois.analysis import profiles

    r = profiles.compute(run, profiles.BinOptions(t_from=t_from))
    return float(np.sqrt(np.nanmean((r.errors["T"] / r.fields["T"]) ** 2)))


def knob_frames() -> dict:
    """Each frame interval: the same trajectory (frames never move the state), sampled more or less
    often. CPU per unit time, split into engine and frames by a fit, and the errors, scaled to
    FRAME_BUDGET_S by the 1/sqrt law."""
    from granpois.analysis.frames import open_run

    rows = []
    for dt in FRAME_DTS:
        case = {**FRAME_CASE, "set": {**FRAME_CASE["set"], "frame_dt": dt}}
        sim = simulate(f"frames_{dt:g}", load_config(case), case["t_from"], case["t_end"])
        run = open_run(sim["dir"])
        values, errs = bin_values(run, case["t_from"])
        scale = math.sqrt(sim["cpu_s"] / FRAME_BUDGET_S)
        rows.append({"frame_dt": dt, **sim, "T_profile_rel_err": profile_rms_error(run, case["t_from"]),
                     "T_profile_rel_err_at_budget": profile_rms_error(run, case["t_from"]) * scale,
                     **{f"{k}_rel_err_at_budget": errs[k] / abs(values[k]) * scale for k in ("T_0", "Q")}})
        print(f"  frame_dt = {dt:g}: {sim['cpu_per_time'] * 1e3:.3f} ms CPU per unit time", flush=True)
    cost = error_law.frame_cost_fit([r["frame_dt"] for r in rows], [r["cpu_per_time"] for r in rows])
    for r in rows:
        r["frame_cost_fraction"] = cost["cpu_per_frame"] / r["frame_dt"] / r["cpu_per_time"]
    return {"case": FRAME_CASE, "budget_s": FRAME_BUDGET_S, "rows": rows, "cost": cost, "N": rows[0]["N"],
            "thesis_frame": thesis_frame_cost()}


def thesis_frame_cost(frames: int = 3) -> dict:
    """CPU seconds and bytes of one frame of the chapter-5 system (N = 123759), written for real."""
    from granpois.config import load
    from granpois.simulation import Run

    run = Run.create(load("configs/plates_ch5.toml", []), RUNS / "thesis_frame", force=True)
    size0 = (run.dir / "run.h5").stat().st_size
    cpu = time.process_time()
    for k in range(1, frames + 1):
        run._write_frame(float(k))  # frames project the state; nothing moves, so any t >= 0 will do
    run.flush_frames()  # into run.h5, as a run does before its next checkpoint
    cpu = (time.process_time() - cpu) / frames
    return {"N": run.system.n, "cpu_s": cpu, "bytes": ((run.dir / "run.h5").stat().st_size - size0) / frames}


N_VALUES = (50, 100, 200, 500, 1000, 4000, 16000)
N_PAIRS = 2 * 10**6  # pair collisions measured per N (after 20 per particle of warm-up)
N_BLOCKS = 20


def omega_at(dim: int, n: int) -> dict:
    """Collision frequency of an elastic periodic box over N_PAIRS collisions, batch-means error."""
    from granpois.engine import codes
    from granpois.engine.loop import advance
    from granpois.analysis.kinetic import collision_frequency
    from granpois.validation import temperature

    from .measure import check_status

    s = equilibrated_box(dim, n)
    omegas, cpu = [], time.process_time()
    for _ in range(N_BLOCKS):
        t0, c0 = s.t, int(s.counts[codes.C_PAIR])
        status, _ = advance(s.state, math.inf, 10**12, c0 + N_PAIRS // N_BLOCKS)
        check_status(status)
        omegas.append(2.0 * (int(s.counts[codes.C_PAIR]) - c0) / (n * (s.t - t0)))
    cpu = time.process_time() - cpu
    omega, err = float(np.mean(omegas)), float(np.std(omegas, ddof=1) / math.sqrt(N_BLOCKS))
    enskog = float(collision_frequency(BOX_NU, temperature(s), dim))
    return {"N": n, "omega": omega, "omega_err": err, "enskog": enskog, "vs_enskog": omega / enskog - 1.0,
            "vs_enskog_err": err / enskog, "cpu_per_million_collisions": cpu / (N_PAIRS / 1e6),
            "cpu_per_time": cpu / (N_PAIRS * 2.0 / (n * omega))}


def knob_n() -> dict:
    out = {}
    for dim in (2, 3):
        rows = [omega_at(dim, n) for n in N_VALUES]
        ref = rows[-1]
        for r in rows:
            r["vs_largest"], r["vs_largest_err"] = relative_bias(r["omega"], r["omega_err"], ref["omega"], ref["omega_err"])
        out[str(dim)] = rows
        print(f"  {dim}D: omega/Enskog - 1 = " + ", ".join(f"{r['vs_enskog']:+.4f}" for r in rows), flush=True)
    return {"nu": BOX_NU, "pairs": N_PAIRS, "dims": out}


BIN_COUNTS = (125, 63, 41, 31, 21, 13, 7)  # odd: a bin sits on the centreline
BIN_OBSERVABLES = {"U_0": (2, 0.0), "T_0": (2, 0.0), "y_walls.U_w": (1, 0.5)}  # -> (power of w, limit at w)


def knob_bins(law_2d: dict) -> dict:
    """The 2D law run binned with each bin count: bias against the zero-width limit of a fit, noise."""
    from granpois.analysis.frames import open_run

    run = open_run(law_2d["dir"])
    width = float(run.edges[1])
    rows = []
    for k in BIN_COUNTS:
        values, errs = bin_values(run, law_2d["t_from"], bins=(k,))
        rows.append({"bins": k, "width": width / k, **{o: values[o] for o in BIN_OBSERVABLES},
                     **{o + "_err": errs[o] for o in BIN_OBSERVABLES}})
    fits = {}
    # fitted where the leading term describes the bias, and where a wall bin holds more than contact
    fit_rows = [r for r in rows if 1.0 <= r["width"] <= width / 10]
    for o, (power, at) in BIN_OBSERVABLES.items():
        fits[o] = error_law.bias_fit([r["width"] for r in fit_rows], [r[o] for r in fit_rows],
                                     [r[o + "_err"] for r in fit_rows], power, at)
        for r in rows:
            r[o + "_bias"] = r[o] - fits[o]["limit"]
            # CPU at which the noise has fallen to the bias: longer runs than this buy nothing
            r[o + "_cpu_noise_equals_bias"] = law_2d["cpu_s"] * (r[o + "_err"] / r[o + "_bias"]) ** 2
    return {"cpu_s": law_2d["cpu_s"], "rows": rows, "fits": fits}


def main() -> None:
    info = machine.describe()
    tick = time.monotonic()
    data = {"machine": info, "law": {}, "knobs": {}}
    print("1/sqrt(t) law:", flush=True)
    for name, case in LAW_CASES.items():
        data["law"][name] = {"case": case, **law_case(name, case)}
    for name, case in BOX_CASES.items():
        data["law"][name] = {"case": case, **box_case(name, case["dim"], case["n"])}
    print("knobs:", flush=True)
    data["knobs"]["bin_width"] = knob_bins(data["law"]["2D channel"])
    data["knobs"]["N"] = knob_n()
    data["knobs"]["frame_dt"] = knob_frames()
    data["knobs"]["t_c"] = knob_tc()
    data["wall_s"] = time.monotonic() - tick
    from .speed_error_figure import draw

    data["figure"] = str(draw(data))
    results.publish("speed_error", data)
    print(f"speed-error: {data['wall_s'] / 60:.1f} min", flush=True)


if __name__ == "__main__":
    main()
