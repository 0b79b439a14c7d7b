"""The whole `make bench-lammps` measurement: restitution checks, the scenes, results, figure, docs/lammps.md.

Writes bench/results/lammps.json and .csv (bench.results.save; docs/performance.md is not touched),
docs/lammps_speed_error.png and docs/lammps.md. Run directories go to runs/lammps/ (replaced).
"""

from __future__ import annotations

import time

from .. import machine, results
from . import driver, impacts, scenes

PAIR_CHECK = ((0.9, 1.0), (0.9, 10.0), (0.85, 1.0), (0.7, 1.0))  # (e_n, relative speed) at t_c = 0.01
OMP_SCENE = "2D channel"


def log(msg: str) -> None:
    print(msg, flush=True)


def pair_check() -> list[dict]:
    """The formula's damping and the calibrated one, measured by head-on collisions in LAMMPS."""
    from .contact import contact

    rows = []
    for e_n, speed in PAIR_CHECK:
        for dim in (2, 3):
            c = contact(0.01, e_n, 1.0, -1.0)
            mean, spread = impacts.pair_restitution(c, speed=speed, dim=dim)
            c2, cal = impacts.calibrated(0.01, e_n, 1.0, -1.0)
            mean2, spread2 = impacts.pair_restitution(c2, speed=speed, dim=dim)
            rows.append({"e_n": e_n, "speed": speed, "dim": dim, "formula_mean": mean, "formula_spread": spread,
                         "calibrated_mean": mean2, "calibrated_spread": spread2, "gamma_scale": cal["gamma_scale"]})
    return rows


def strip_private(x):
    if isinstance(x, dict):
        return {k: strip_private(v) for k, v in x.items() if not k.startswith("_")}
    if isinstance(x, list):
        return [strip_private(v) for v in x]
    return x


def csv_rows(data: dict) -> list[dict]:
    """One row per scene, code, stiffness and key quantity."""
    rows = []

    def add(scene, code, stiffness, q, k, cpu_per, vs=None):
        rows.append({"scene": scene, "code": code, "t_c_over_t_free": stiffness, "quantity": q, "value": k["value"],
                     "se": k["se"], "cpu_s": cpu_per, "cpu_to_1pct_s": k["cpu_1pct"],
                     "rel_diff_vs_granpois": vs["rel"] if vs else 0.0, "diff_in_combined_se": vs["z"] if vs else 0.0})

    h = data["hcs"]
    for q in ("zeta", "kurtosis"):
        add("HCS", "granpois", 0.0, q, h["granpois"][q], h["granpois"]["cpu_s"])
        for e in h["lammps"]:
            add("HCS", "lammps", e["stiffness"], q, e[q], e["cpu_s"], e["vs_granpois"][q])
    for name, s in data["wall_scenes"].items():
        for q in scenes.KEY:
            add(name, "granpois", 0.0, q, s["granpois"]["key"][q], s["granpois"]["cpu_s"])
            for e in s["lammps"]:
                add(name, "lammps", e["stiffness"], q, e["key"][q], e["cpu_s"], e["vs_granpois"][q])
    return rows


def add_seed_checks(data: dict) -> None:
    """granpois over several seeds per wall scene (bench.lammps.scenes.seed_check), into data."""
    for name, spec in scenes.WALL_SCENES.items():
        scene = data["wall_scenes"][name]
        scene["seed_check"] = scenes.seed_check(name, spec, scene)
        log(f"  {name}, granpois over {len(scenes.SEEDS)} seeds: " + ", ".join(
            f"{k} sd/jackknife = {v['ratio']:.2f}" for k, v in scene["seed_check"]["key"].items()))


def rerender() -> None:
    """docs/lammps.md and the figure again from bench/results/lammps.json (measures nothing)."""
    import json

    from .figure import draw
    from .report import write

    data = json.loads((results.RESULTS_DIR / "lammps.json").read_text())
    draw(data)
    log(f"written: {write(data)}")


def main() -> None:
    import sys

    if sys.argv[1:] == ["--report"]:
        rerender()
        return
    if sys.argv[1:] == ["--seeds"]:  # the seed check alone, into the existing results
        import json

        path = results.RESULTS_DIR / "lammps.json"
        data = json.loads(path.read_text())
        add_seed_checks(data)
        results.save("lammps", data, csv_rows(data))
        rerender()
        return
    info = machine.describe()
    tick = time.monotonic()
    data = {"machine": info, "lammps": driver.version(), "stiffness": list(scenes.STIFFNESS)}
    log(f"LAMMPS {data['lammps']['lammps']} (wheel {data['lammps']['wheel']}), OPENMP: {data['lammps']['openmp']}")
    log("binary collisions:")
    data["pair_check"] = pair_check()
    for r in data["pair_check"]:
        log(f"  e_n = {r['e_n']}, speed {r['speed']:g}, {r['dim']}D: formula {r['formula_mean']:.5f}, "
            f"calibrated {r['calibrated_mean']:.5f}")
    log("homogeneous cooling:")
    data["hcs"] = scenes.hcs(log)
    data["wall_scenes"] = {}
    for name, spec in scenes.WALL_SCENES.items():
        log(f"{name}:")
        data["wall_scenes"][name] = scenes.wall_scene(name, spec, log)
    add_seed_checks(data)
    if data["lammps"]["openmp"]:
        s = data["wall_scenes"][OMP_SCENE]
        data["omp"] = {"scene": OMP_SCENE, **scenes.omp_rates(OMP_SCENE.replace(" ", "_"), scenes.WALL_SCENES[OMP_SCENE],
                                                               s["granpois"], scenes.STIFFNESS[-1] * s["granpois"]["free_time"])}
        log("OPENMP: " + ", ".join(f"{r['threads']} thread(s) {r['us_cpu_per_step']:.1f} us CPU, "
                                   f"{r['us_wall_per_step']:.1f} us wall per step" for r in data["omp"]["rows"]))
    data["loadavg_at_end"] = [float(x) for x in open("/proc/loadavg").read().split()[:3]]
    data["wall_s"] = time.monotonic() - tick
    data["cpu_s"] = time.process_time()
    data = strip_private(data)
    from .figure import draw
    from .report import write

    data["figure"] = str(draw(data))
    path = results.save("lammps", data, csv_rows(data))
    doc = write(data)
    log(f"written: {path}, {path.with_suffix('.csv')}, {data['figure']}, {doc}; {data['wall_s'] / 60:.1f} min")


if __name__ == "__main__":
    main()
