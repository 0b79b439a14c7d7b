"""The scenes, run in both codes: granpois through `Run` (as bench.speed_error does), LAMMPS through
bench.lammps.driver, starting from granpois' own particles so that N, box and initial state agree.

1. HCS: homogeneous cooling in a periodic 3D box. Per replica (a granpois seed): T(t) and the
   kurtosis of the velocity components; the Haff cooling coefficient zeta* = -dT/dt / T^(3/2)
   (2 x the slope of T^(-1/2) against t, a constant under Haff's law) and the mean kurtosis, both
   over [fit_from, t_end]. Errors from the spread of independent replicas.
2. Wall scenes (the 2D channel, the 3D plates): granpois runs its transient to t_from, then the
   measured part; LAMMPS starts from granpois' frame at t_from, relaxes to its own steady state over
   `relax`, then measures. Both write frames every frame_dt, and the LAMMPS frames are written as a
   granpois run directory (bench.lammps.h5out), so both go through the same `granpois bin`
   estimator (profiles.compute: blocking with the Lee et al. criterion, delete-one-block jackknife).

CPU seconds are time.process_time() of this process around the measured part only (frames included);
LAMMPS runs serial unless a scene's threads > 1.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from . import impacts
from .driver import Lammps, Scene

RUNS = Path("runs/lammps")
# t_c over the scene's mean free time; k_n ~ t_c^-2 spans a factor 100 over the three
STIFFNESS = (0.1, 0.0316, 0.01)

HCS = dict(dim=3, nu=0.1, e_n=0.9, T0=1.0, n=2000, t_end=8.0, frame_dt=0.1, fit_from=1.0, replicas=8)

WALL_SCENES = {
    "2D channel": dict(config="configs/bimodality_nu0.1.toml",
                       set=dict(W_d=31.5, e_n=0.9, collisions_per_particle=0.0, frame_dt=0.5, checkpoint_dt=1e9),
                       t_from=150.0, measure_granpois=1600.0, relax=40.0, measure_lammps=500.0),
    "3D plates": dict(config="configs/plates_ch5.toml",
                      set=dict(W_d=10.0, frame_dt=0.5, checkpoint_dt=1e9, checkpoint_wall_s=1e9),
                      t_from=50.0, measure_granpois=800.0, relax=20.0, measure_lammps=160.0),
}
KEY = {"T_0": "centre temperature T_0", "y_walls.U_w": "slip velocity U_w", "Q": "mass flux Q"}
PROFILES = ("Ux", "T", "nu")


def cube_edge(n: int, nu: float, dim: int) -> float:
    return (n * (math.pi / 4 if dim == 2 else math.pi / 6) / nu) ** (1 / dim)


def cpu_timed(fn, *args):
    c = time.process_time()
    out = fn(*args)
    return out, time.process_time() - c


# --- HCS --------------------------------------------------------------------------------------
def hcs_config(seed: int):
    from granpois.config import from_dict

    h = HCS
    return from_dict(dict(geometry="periodic", dim=h["dim"], nu=h["nu"], e_n=h["e_n"], g=0.0, T0=h["T0"],
                          W_d=cube_edge(h["n"], h["nu"], h["dim"]), L_W=1.0, D_W=1.0, t_end=h["t_end"],
                          frame_dt=h["frame_dt"], checkpoint_dt=1e9, seed=seed))


def read_frames(run_dir, i0: int = 0, i1: int | None = None):
    """(info, times, positions, velocities) of frames i0 <= i < i1 of a granpois run directory."""
    from granpois.analysis.frames import iter_frames, open_run

    info = open_run(run_dir)
    i1 = info.n_frames if i1 is None else i1
    chunks = list(iter_frames(info, i0, i1))
    return (info, np.concatenate([c.times for c in chunks]), np.concatenate([c.position for c in chunks]),
            np.concatenate([c.velocity for c in chunks]))


def hcs_observables(times: np.ndarray, velocities: np.ndarray) -> dict:
    """zeta* and the mean kurtosis over [fit_from, t_end] from frames of velocities (k, N, dim)."""
    u = velocities - velocities.mean(axis=1, keepdims=True)
    m2 = (u**2).mean(axis=1)  # (k, dim)
    m4 = (u**4).mean(axis=1)
    T = m2.mean(axis=1)
    kurt = (m4 / m2**2).mean(axis=1)
    sel = times >= HCS["fit_from"] - 1e-9
    slope = np.polyfit(times[sel], T[sel] ** -0.5, 1)[0]
    return {"zeta": float(2.0 * slope), "kurtosis": float(kurt[sel].mean()), "T_end": float(T[-1])}


def hcs_granpois(seed: int) -> dict:
    from granpois.simulation import Run

    run = Run.create(hcs_config(seed), RUNS / f"hcs_granpois_{seed}", force=True)
    _, cpu = cpu_timed(lambda: run.advance(t_end=HCS["t_end"], quiet=True))
    info, times, x, v = read_frames(run.dir)
    return {"seed": seed, "cpu_s": cpu, "N": info.n, "edges": [float(e) for e in info.edges], **hcs_observables(times, v),
            "_x0": x[0], "_v0": v[0]}


def hcs_lammps(start: dict, contact, threads: int = 1) -> dict:
    h = HCS
    scene = Scene(h["dim"], tuple(start["edges"]), contact, start["_x0"], start["_v0"], threads=threads)
    frames = int(round(h["t_end"] / h["frame_dt"]))
    with Lammps(scene) as lmp:
        vs = [lmp.state()[1]]
        c = time.process_time()
        for k in range(1, frames + 1):
            lmp.advance(k * h["frame_dt"])
            vs.append(lmp.state()[1])
        cpu = time.process_time() - c
    times = np.arange(frames + 1) * h["frame_dt"]
    return {"seed": start["seed"], "cpu_s": cpu, "steps": lmp.step_count, **hcs_observables(times, np.array(vs))}


def replica_summary(rows: list[dict], keys=("zeta", "kurtosis")) -> dict:
    """Mean, standard error over replicas, CPU per replica and the CPU to a 1 % standard error."""
    cpu = float(np.mean([r["cpu_s"] for r in rows]))
    out = {"replicas": len(rows), "cpu_per_replica": cpu, "cpu_s": cpu * len(rows)}
    for k in keys:
        x = np.array([r[k] for r in rows])
        sd = float(np.std(x, ddof=1))
        mean = float(x.mean())
        out[k] = {"value": mean, "se": sd / math.sqrt(len(x)), "sd": sd,
                  "cpu_1pct": cpu * (sd / (0.01 * abs(mean))) ** 2}
    return out


def compare(a: dict, b: dict) -> dict:
    """DEM (a) minus granpois (b): the relative difference and the difference in combined errors."""
    diff = a["value"] - b["value"]
    comb = math.hypot(a["se"], b["se"])
    return {"rel": diff / b["value"], "rel_err": comb / abs(b["value"]), "z": diff / comb if comb else math.nan}


def hcs_theory() -> dict:
    """Haff's law with the Enskog collision frequency (Gaussian velocities): zeta* = (1 - e^2) omega_E(1) / dim."""
    from granpois.validation import enskog_frequency

    h = HCS
    omega = enskog_frequency(h["nu"], h["dim"], 1.0)
    return {"omega_E_T1": omega, "zeta": (1.0 - h["e_n"] ** 2) * omega / h["dim"], "kurtosis_gaussian": 3.0}


def hcs(log) -> dict:
    theory = hcs_theory()
    t_free = 1.0 / (theory["omega_E_T1"] * math.sqrt(HCS["T0"]))
    gp = [hcs_granpois(seed) for seed in range(1, HCS["replicas"] + 1)]
    out = {"scene": HCS, "theory": theory, "t_free": t_free, "N": gp[0]["N"],
           "granpois": replica_summary(gp), "lammps": []}
    log(f"  HCS granpois: N = {gp[0]['N']}, zeta* = {out['granpois']['zeta']['value']:.4f} "
        f"(Enskog-Haff {theory['zeta']:.4f}), {out['granpois']['cpu_per_replica']:.2f} s CPU per replica")
    for s in STIFFNESS:
        c, cal = impacts.calibrated(s * t_free, HCS["e_n"], 1.0, -1.0)
        rows = [hcs_lammps(g, c) for g in gp]
        summ = replica_summary(rows)
        entry = {"stiffness": s, "t_c": c.t_c, "dt": c.dt, "kn": c.kn_pair, "gamma_n": c.gamma_n_pair,
                 "restitution": cal, "steps_per_replica": rows[0]["steps"], **summ,
                 "vs_granpois": {k: compare(summ[k], out["granpois"][k]) for k in ("zeta", "kurtosis")}}
        out["lammps"].append(entry)
        log(f"  HCS LAMMPS t_c/t_free = {s:g}: zeta* = {summ['zeta']['value']:.4f} "
            f"({entry['vs_granpois']['zeta']['rel']:+.2%}), {summ['cpu_per_replica']:.1f} s CPU per replica")
    return out


# --- wall scenes ------------------------------------------------------------------------------
def wall_config(spec: dict, t_end: float):
    from granpois.config import load

    overrides = {**spec["set"], "t_end": t_end}
    return load(spec["config"], [f"{k}={v!r}" for k, v in overrides.items()])


def bin_run(run_dir, t_from: float, t_to: float | None = None):
    from granpois.analysis import profiles

    return profiles.compute(run_dir, profiles.BinOptions(t_from=t_from, t_to=t_to))


def levels(run_dir, t0: float, t1: float, cpu_per_time: float, n_levels: int = 4) -> list[dict]:
    """Windows of 1, 2, 4, 8 equal parts of [t0, t1]: per length, the window CPU and the rms relative
    jackknife error of each key quantity."""
    from ..error_law import windows

    out = []
    for level in windows(t0, t1, n_levels):
        res = [bin_run(run_dir, a, b) for a, b in level]
        length = level[0][1] - level[0][0]
        row = {"windows": len(level), "cpu_s": length * cpu_per_time}
        for k in KEY:
            rel = [r.whole_err[k] / abs(r.whole[k]) for r in res]
            row[k] = float(np.sqrt(np.mean(np.square(rel))))
        out.append(row)
    return out


def summarise(res, cpu: float) -> dict:
    """Key quantities (value, jackknife SE, CPU to 1 %) and the profiles of one binned run."""
    key = {}
    for k in KEY:
        v, se = res.whole[k], res.whole_err[k]
        key[k] = {"value": v, "se": se, "cpu_1pct": cpu * (se / (0.01 * abs(v))) ** 2}
    prof = {"y": [float(y) for y in res.coords["y"]]}
    for p in PROFILES:
        prof[p] = [float(x) for x in res.fields[p]]
        prof[p + "_err"] = [float(x) for x in res.errors[p]]
    return {"key": key, "profiles": prof, "block": {k: res.block[k] for k in ("frames", "time", "n_blocks")},
            "warnings": list(res.warnings)}


def profile_chi2(a: dict, b: dict) -> dict:
    """Per profile: mean over bins of ((a - b) / combined error)^2 (1 when they agree within errors)."""
    out = {}
    for p in PROFILES:
        x, y = np.array(a[p]), np.array(b[p])
        e = np.hypot(np.array(a[p + "_err"]), np.array(b[p + "_err"]))
        ok = np.isfinite(x) & np.isfinite(y) & (e > 0)
        z = (x[ok] - y[ok]) / e[ok]
        out[p] = {"chi2_per_bin": float(np.mean(z**2)), "max_abs_z": float(np.max(np.abs(z))),
                  "rms_rel": float(np.sqrt(np.mean(((x[ok] - y[ok]) / y[ok]) ** 2)))}
    return out


def wall_granpois(name: str, spec: dict) -> dict:
    from granpois.simulation import Run

    t0, t1 = spec["t_from"], spec["t_from"] + spec["measure_granpois"]
    run = Run.create(wall_config(spec, t1), RUNS / f"{name}_granpois", force=True)
    run.advance(t_end=t0, quiet=True)
    _, cpu = cpu_timed(lambda: run.advance(t_end=t1, quiet=True))
    res = bin_run(run.dir, t0)
    return {"dir": str(run.dir), "N": run.system.n, "cpu_s": cpu, "cpu_per_time": cpu / (t1 - t0),
            "free_time": res.whole["free_time"], **summarise(res, cpu),
            "levels": levels(run.dir, t0, t1, cpu / (t1 - t0))}


def wall_contact(cfg, t_c: float):
    return impacts.calibrated(t_c, cfg.e_n, cfg.e_w, cfg.beta_w)


def wall_lammps(name: str, spec: dict, gp: dict, t_c: float, threads: int = 1) -> dict:
    from .h5out import write_run
    from .driver import version

    cfg = wall_config(spec, spec["t_from"])
    if cfg.dim == 3 and cfg.beta_w_span != cfg.beta_w:
        raise ValueError(f"{name}: beta_w_span {cfg.beta_w_span} differs from beta_w {cfg.beta_w}; one wall damping serves both")
    c, cal = wall_contact(cfg, t_c)
    t0 = spec["t_from"]
    i = int(np.searchsorted(_read_times(gp["dir"]), t0 - 1e-9))
    info, _, x0, v0 = read_frames(gp["dir"], i, i + 1)
    scene = Scene(info.dim, tuple(float(e) for e in info.edges), c, x0[0], v0[0], walls_y=True, g=cfg.g, threads=threads)
    dt_f = cfg.frame_dt
    relax_frames = int(round(spec["relax"] / dt_f))
    frames = int(round(spec["measure_lammps"] / dt_f))
    times, xs, vs = [], [], []
    with Lammps(scene) as lmp:
        lmp.advance(relax_frames * dt_f)
        c0 = time.process_time()
        w0 = time.perf_counter()
        for k in range(frames + 1):
            lmp.advance((relax_frames + k) * dt_f)
            x, v = lmp.state()
            times.append(t0 + (relax_frames + k) * dt_f)
            xs.append(x)
            vs.append(v)
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        steps = lmp.step_count
    out_dir = RUNS / f"{name}_lammps_{t_c:.3g}"
    write_run(gp["dir"], out_dir, times, np.array(xs), np.array(vs), creator=f"LAMMPS {version()['lammps']} (bench.lammps)")
    t_a = times[0]
    res = bin_run(out_dir, t_a)
    span = times[-1] - times[0]
    return {"dir": str(out_dir), "t_c": t_c, "dt": c.dt, "kn": c.kn_pair, "gamma_n": c.gamma_n_pair,
            "kn_wall": c.kn_wall, "gamma_n_wall": c.gamma_n_wall, "gamma_t_wall": c.gamma_t_wall,
            "restitution": cal, "steps": steps, "cpu_s": cpu, "wall_s": wall, "cpu_per_time": cpu / span,
            **summarise(res, cpu), "levels": levels(out_dir, t_a, times[-1], cpu / span)}


def _read_times(run_dir) -> np.ndarray:
    from granpois.analysis.frames import open_run

    return open_run(run_dir).times


def wall_scene(name: str, spec: dict, log) -> dict:
    slug = name.replace(" ", "_")
    gp = wall_granpois(slug, spec)
    log(f"  {name} granpois: N = {gp['N']}, free time {gp['free_time']:.3f}, {gp['cpu_per_time'] * 1e3:.2f} ms CPU "
        f"per unit time; " + ", ".join(f"{k} = {v['value']:.4g} +- {v['se']:.2g}" for k, v in gp["key"].items()))
    cfg = wall_config(spec, spec["t_from"])
    out = {"spec": spec, "N": gp["N"], "granpois": gp, "lammps": [], "walls": wall_check(cfg, gp["free_time"])}
    for s in STIFFNESS:
        lm = wall_lammps(slug, spec, gp, s * gp["free_time"])
        lm["stiffness"] = s
        lm["vs_granpois"] = {k: compare(lm["key"][k], gp["key"][k]) for k in KEY}
        lm["profiles_vs_granpois"] = profile_chi2(lm["profiles"], gp["profiles"])
        out["lammps"].append(lm)
        log(f"  {name} LAMMPS t_c/t_free = {s:g}: {lm['cpu_per_time'] * 1e3:.1f} ms CPU per unit time; "
            + ", ".join(f"{k} {v['rel']:+.2%} ({v['z']:+.1f} sigma)" for k, v in lm["vs_granpois"].items()))
    return out


SEEDS = (1, 2, 3, 4, 5)


def seed_check(name: str, spec: dict, scene: dict) -> dict:
    """granpois over SEEDS (independent runs of the same length): the spread of one run's key quantities
    against its jackknife SE, a direct test of the error bars; and DEM's difference from the seeds' mean
    with both codes' jackknife errors scaled by that measured factor."""
    from granpois.simulation import Run

    slug = name.replace(" ", "_")
    t0, t1 = spec["t_from"], spec["t_from"] + spec["measure_granpois"]
    runs = []
    for seed in SEEDS:
        run = Run.create(wall_config({**spec, "set": {**spec["set"], "seed": seed}}, t1), RUNS / f"{slug}_seed{seed}", force=True)
        run.advance(t_end=t1, quiet=True)
        res = bin_run(run.dir, t0)
        runs.append({"seed": seed, **{k: (res.whole[k], res.whole_err[k]) for k in KEY}})
    out = {"seeds": list(SEEDS), "key": {}}
    for k in KEY:
        x = np.array([r[k][0] for r in runs])
        se = float(np.sqrt(np.mean([r[k][1] ** 2 for r in runs])))
        sd = float(np.std(x, ddof=1))
        ratio = sd / se
        factor = max(1.0, ratio)  # never shrink the jackknife errors on five seeds' word
        mean = float(x.mean())
        dem = []
        for e in scene["lammps"]:
            v = e["key"][k]
            comb = math.hypot(factor * v["se"], sd / math.sqrt(len(x)))
            dem.append({"stiffness": e["stiffness"], "rel": v["value"] / mean - 1.0, "rel_err": comb / abs(mean),
                        "z": (v["value"] - mean) / comb})
        out["key"][k] = {"values": x.tolist(), "mean": mean, "sd": sd, "jackknife_se": se, "ratio": ratio,
                         "factor": factor, "dem": dem}
    return out


WALL_ANGLES = (5.0, 20.0, 35.0, 50.0, 65.0, 80.0)


def wall_check(cfg, free_time: float) -> dict:
    """Single impacts on a LAMMPS wall at every stiffness and WALL_ANGLES: measured e_w and beta_w."""
    rows = []
    for s in STIFFNESS:
        for a in WALL_ANGLES:
            rows.append({"stiffness": s, **impacts.wall_impact(s * free_time, cfg.e_w, cfg.beta_w, a, dim=cfg.dim)})
    e = [r["e_w"] for r in rows]
    b = [r["beta_w"] for r in rows]
    return {"target": {"e_w": cfg.e_w, "beta_w": cfg.beta_w}, "rows": rows,
            "e_w_range": [min(e), max(e)], "beta_w_range": [min(b), max(b)]}


# --- OPENMP -----------------------------------------------------------------------------------
OMP_STEPS = 2000


def omp_rates(name: str, spec: dict, gp: dict, t_c: float) -> dict:
    """Steps per CPU second and per wall second of the wall scene, serial and OPENMP on 2 threads,
    OMP_STEPS each from granpois' state at t_from (alternated twice; the better of the two kept)."""
    cfg = wall_config(spec, spec["t_from"])
    c, _ = wall_contact(cfg, t_c)
    i = int(np.searchsorted(_read_times(gp["dir"]), spec["t_from"] - 1e-9))
    info, _, x0, v0 = read_frames(gp["dir"], i, i + 1)
    out = {}
    for _ in range(2):
        for threads in (1, 2):
            scene = Scene(info.dim, tuple(float(e) for e in info.edges), c, x0[0], v0[0], walls_y=True, g=cfg.g,
                          threads=threads)
            with Lammps(scene) as lmp:
                lmp.advance(100 * c.dt)
                c0, w0 = time.process_time(), time.perf_counter()
                lmp.advance((100 + OMP_STEPS) * c.dt)
                cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            best = out.get(threads)
            if best is None or wall < best["wall_s"]:
                out[threads] = {"threads": threads, "steps": OMP_STEPS, "cpu_s": cpu, "wall_s": wall,
                                "us_cpu_per_step": cpu / OMP_STEPS * 1e6, "us_wall_per_step": wall / OMP_STEPS * 1e6}
    return {"t_c": t_c, "N": info.n, "rows": [out[1], out[2]]}
