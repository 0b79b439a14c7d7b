"""docs/lammps.md from the suite's results (a pure function of the JSON, plus writing it)."""

from __future__ import annotations

import math
from pathlib import Path

from ..report import duration, num
from .contact import BETA_ZERO_RESIDUAL, E_W_MAX, STEPS_PER_CONTACT
from .scenes import HCS, KEY, WALL_SCENES

DOC = Path("docs/lammps.md")


def pm(k: dict, spec: str = ".4g") -> str:
    return f"{num(k['value'], spec)} ± {num(k['se'], '.2g')}"


def vs(v: dict) -> str:
    return f"{v['rel'] * 100:+.2f} % ({v['z']:+.1f} σ)"


def ratio(a: float, b: float) -> str:
    return num(a / b, ".3g") + "x" if b and math.isfinite(a) and math.isfinite(b) else "n/a"


def hcs_table(h: dict) -> list[str]:
    g = h["granpois"]
    lines = ["| code | t_c / t_free | k_n | dt | CPU s per replica | ζ* | ζ* vs granpois | kurtosis | kurtosis vs granpois "
             "| CPU s to 1 % on ζ* |",
             "|---|---|---|---|---|---|---|---|---|---|",
             f"| granpois (EDMD) | 0 | ∞ | events | {num(g['cpu_per_replica'])} | {pm(g['zeta'])} | | {pm(g['kurtosis'])} | "
             f"| {num(g['zeta']['cpu_1pct'])} |"]
    for e in h["lammps"]:
        lines.append(f"| LAMMPS serial | {e['stiffness']:g} | {num(e['kn'], '.3g')} | {num(e['dt'], '.2g')} | "
                     f"{num(e['cpu_per_replica'])} | {pm(e['zeta'])} | {vs(e['vs_granpois']['zeta'])} | {pm(e['kurtosis'])} | "
                     f"{vs(e['vs_granpois']['kurtosis'])} | {num(e['zeta']['cpu_1pct'])} |")
    return lines


def wall_table(s: dict) -> list[str]:
    g = s["granpois"]
    head = "| code | t_c / t_free | k_n | dt | CPU ms per unit time | " + " | ".join(
        f"{k} | vs granpois | CPU s to 1 %" for k in KEY) + " | χ²/bin U, T, ν |"
    lines = [head, "|" + "---|" * (5 + 3 * len(KEY) + 1)]
    row = f"| granpois (EDMD) | 0 | ∞ | events | {num(g['cpu_per_time'] * 1e3)} | " + " | ".join(
        f"{pm(g['key'][k])} | | {num(g['key'][k]['cpu_1pct'])}" for k in KEY) + " | |"
    lines.append(row)
    for e in s["lammps"]:
        chi = e["profiles_vs_granpois"]
        lines.append(f"| LAMMPS serial | {e['stiffness']:g} | {num(e['kn'], '.3g')} | {num(e['dt'], '.2g')} | "
                     f"{num(e['cpu_per_time'] * 1e3)} | " + " | ".join(
                         f"{pm(e['key'][k])} | {vs(e['vs_granpois'][k])} | {num(e['key'][k]['cpu_1pct'])}" for k in KEY)
                     + f" | {num(chi['Ux']['chi2_per_bin'], '.2g')}, {num(chi['T']['chi2_per_bin'], '.2g')}, "
                       f"{num(chi['nu']['chi2_per_bin'], '.2g')} |")
    return lines


def headline(data: dict) -> str:
    """The CPU multiple at the stiffest contacts, over every scene and key quantity."""
    h = data["hcs"]
    r = [h["lammps"][-1]["zeta"]["cpu_1pct"] / h["granpois"]["zeta"]["cpu_1pct"]]
    for s in data["wall_scenes"].values():
        r += [s["lammps"][-1]["key"][k]["cpu_1pct"] / s["granpois"]["key"][k]["cpu_1pct"] for k in KEY]
    return (f"In one line: at the stiffest contacts, t_c/t_free = {data['stiffness'][-1]:g}, where DEM's biases here "
            f"are about 1 % or less, LAMMPS needs {min(r):.0f} to {max(r):.0f} times granpois' CPU to bring the same "
            "quantity to a 1 % standard error (one core each).")


def cost_ratios(data: dict) -> list[str]:
    """The CPU to 1 % of LAMMPS over granpois', per quantity and stiffness."""
    out = []
    h = data["hcs"]
    out.append("- HCS, ζ*: " + ", ".join(
        f"{ratio(e['zeta']['cpu_1pct'], h['granpois']['zeta']['cpu_1pct'])} at t_c/t_free = {e['stiffness']:g}"
        for e in h["lammps"]))
    for name, s in data["wall_scenes"].items():
        for k, label in KEY.items():
            out.append(f"- {name}, {label}: " + ", ".join(
                f"{ratio(e['key'][k]['cpu_1pct'], s['granpois']['key'][k]['cpu_1pct'])} at {e['stiffness']:g}"
                for e in s["lammps"]))
    return out


def bias_lines(data: dict) -> list[str]:
    """Per scene and quantity: DEM's relative difference from granpois at each stiffness, and the
    softest stiffness from which on it stays within 2 combined standard errors."""
    out = []

    def line(label, entries, get):
        parts = [f"{get(e)['rel'] * 100:+.2f} %" for e in entries]
        ok = [abs(get(e)["z"]) <= 2.0 for e in entries]
        first = next((e["stiffness"] for i, e in enumerate(entries) if all(ok[i:])), None)
        within = (f"within 2 σ from t_c/t_free = {first:g} on" if first is not None else "not within 2 σ at any stiffness")
        last, before = get(entries[-1]), get(entries[-2])
        if abs(last["z"]) > 2.0 and abs(last["rel"]) >= abs(before["rel"]) - math.hypot(last["rel_err"], before["rel_err"]):
            within += "; **does not shrink** from the middle stiffness to the stiffest"
        out.append(f"- {label}: " + " → ".join(parts) + f" ({within})")

    h = data["hcs"]
    for q in ("zeta", "kurtosis"):
        line(f"HCS, {q}", h["lammps"], lambda e, q=q: e["vs_granpois"][q])
    for name, s in data["wall_scenes"].items():
        for k, label in KEY.items():
            if "seed_check" in s:  # against the seeds' mean, errors scaled by the measured factor
                dem = s["seed_check"]["key"][k]["dem"]
                line(f"{name}, {label} (against granpois' {len(s['seed_check']['seeds'])} seeds)", dem, lambda d: d)
            else:
                line(f"{name}, {label}", s["lammps"], lambda e, k=k: e["vs_granpois"][k])
    return out


def seed_lines(sc: dict) -> list[str]:
    lines = [f"The error bars checked directly: granpois run with seeds {', '.join(map(str, sc['seeds']))} (the same length "
             "each). sd / SE is the spread of one run's value over its rms jackknife SE (> 1: the jackknife "
             "underestimates); the last columns are DEM's difference from the seeds' mean in combined errors: DEM's "
             "jackknife SE times max(1, sd / SE), and the seeds' SE of the mean for granpois.", "",
             "| quantity | granpois seeds: mean ± sd | rms jackknife SE | sd / SE | " + " | ".join(
                 f"DEM {d['stiffness']:g}" for d in next(iter(sc["key"].values()))["dem"]) + " |",
             "|---|---|---|---|" + "---|" * len(next(iter(sc["key"].values()))["dem"])]
    for k, v in sc["key"].items():
        lines.append(f"| {k} | {v['mean']:.4g} ± {v['sd']:.2g} | {v['jackknife_se']:.2g} | {v['ratio']:.2f} | " + " | ".join(
            f"{d['rel'] * 100:+.2f} % ({d['z']:+.1f} σ)" for d in v["dem"]) + " |")
    return lines


def restitution_lines(data: dict) -> list[str]:
    lines = ["| e_n | relative speed | dim | e measured, formula's γ_n | e measured, calibrated γ_n | γ_n scale |",
             "|---|---|---|---|---|---|"]
    for r in data["pair_check"]:
        lines.append(f"| {r['e_n']} | {r['speed']:g} | {r['dim']} | {r['formula_mean']:.5f} ± {r['formula_spread']:.1g} | "
                     f"{r['calibrated_mean']:.5f} ± {r['calibrated_spread']:.1g} | {r['gamma_scale']:.4f} |")
    return lines


def wall_lines(data: dict) -> list[str]:
    lines = []
    for name, s in data["wall_scenes"].items():
        w = s["walls"]
        lines.append(f"- {name}: granpois e_w = {w['target']['e_w']:g}, beta_w = {w['target']['beta_w']:g}; LAMMPS, "
                     f"{len(w['rows'])} single impacts (angles {', '.join(f'{a:g}' for a in sorted({r['angle_deg'] for r in w['rows']}))}° "
                     f"from the normal, every stiffness): e_w {w['e_w_range'][0]:.5f} .. {w['e_w_range'][1]:.5f}, "
                     f"beta_w {w['beta_w_range'][0]:.4f} .. {w['beta_w_range'][1]:.4f}.")
    return lines


def omp_lines(data: dict) -> list[str]:
    if "omp" not in data:
        return ["The wheel has no OPENMP package: not measured."]
    o = data["omp"]
    r1, r2 = o["rows"]
    return [f"{o['scene']}, N = {o['N']}, t_c = {o['t_c']:.3g}, {r1['steps']} steps each, serial and `-sf omp -pk omp 2` "
            "alternated twice (the faster of each kept):", "",
            "| threads | µs CPU per step | µs wall per step |", "|---|---|---|",
            f"| 1 | {r1['us_cpu_per_step']:.1f} | {r1['us_wall_per_step']:.1f} |",
            f"| 2 (OPENMP) | {r2['us_cpu_per_step']:.1f} | {r2['us_wall_per_step']:.1f} |", "",
            f"Load average at the start and end of the suite: {data['machine']['loadavg_at_start']} and "
            f"{data.get('loadavg_at_end')} (2 cores)."]


def render(data: dict) -> str:
    m, lv = data["machine"], data["lammps"]
    h = data["hcs"]
    lines = ["# Speed against error beside LAMMPS granular", "",
             "A researcher who wants granular Poiseuille flow without granpois would most likely use LAMMPS and its "
             "GRANULAR package: soft spheres that overlap for a contact time t_c, integrated with a fixed time step "
             "(time-driven discrete elements, DEM). This section measures, on the same scenes in both codes (same N, "
             "box, ν, e_n, e_w, β_w, g and initial state), how much CPU each needs to bring the quantities the thesis "
             "reports to a 1 % standard error, and how far DEM's soft contacts move those quantities (its systematic "
             "error) as its stiffness is raised.", "",
             f"Measured {m['date']} on commit {m['commit']}, {m['cpu']} ({m['cores']} cores, shared; load average "
             f"{m['loadavg_at_start']} at the start), Python {m['python']}, numba {m['numba']}, numpy {m['numpy']}; "
             f"LAMMPS {lv['lammps']} (PyPI wheel `lammps` {lv['wheel']}, GRANULAR {'yes' if lv['granular'] else 'no'}, "
             f"OPENMP {'yes' if lv['openmp'] else 'no'}), serial unless said. The suite took {duration(data['wall_s'])} "
             f"({duration(data.get('cpu_s'))} of it CPU time of its process, the rest waiting for the shared cores). "
             "Reproduce with `make bench-lammps` (it sets up its own `.venv-lammps` with the `lammps` and `mpich` "
             "wheels; neither is a dependency of granpois). Numbers: `bench/results/lammps.json` and `.csv`.", "",
             "## The DEM model and its check", "",
             "Linear spring-dashpot normal force F_n = k_n δ − m_eff γ_n v_n (`pair_style gran/hooke`, m_eff = m/2 for "
             "a pair), no tangential force between particles (smooth spheres, as in granpois), no rotation (`fix nve`, "
             "not `nve/sphere`). The overlap is a damped oscillator, so the contact lasts t_c = π/ω_d with "
             "ω_d² = k_n/m_eff − γ_n²/4, and the restitution is e_n = exp(−π γ_n / √(4 k_n/m_eff − γ_n²)) = "
             "exp(−γ_n t_c/2) whatever the impact speed. For a chosen t_c: γ_n = 2 ln(1/e_n)/t_c, "
             f"k_n = m_eff (π²/t_c² + γ_n²/4). Time step dt = t_c/{STEPS_PER_CONTACT}. The stiffness is set by t_c "
             "over the scene's mean free time t_free; the three values "
             + ", ".join(f"{s:g}" for s in data["stiffness"]) + " span a factor "
             f"{(data['stiffness'][0] / data['stiffness'][-1]) ** 2:.0f} in k_n.", "",
             "Head-on collisions in LAMMPS (t_c = 0.01, the contact starting at 8 points within a time step; ± is "
             "their spread) give the restitution the formula promises to a few 1e-4; γ_n is then rescaled once so that "
             "the measured mean is e_n (the scenes use the rescaled value, a change below 0.4 %):", ""]
    lines += restitution_lines(data)
    lines += ["", "Walls follow granpois' rule u_n' = −e_w u_n, u_t' = −β_w u_t. `fix wall/gran hooke` (no history, "
              "no rotation) has the same normal law with m_eff = m and a tangential damping F_t = −m γ_t v_t capped at "
              "x_μ F_n (x_μ = 1e4, the largest allowed: never reached), so u_t'/u_t = exp(−γ_t t_c), i.e. "
              "β_w = −exp(−γ_t t_c): damping reaches β_w in [−1, 0). β_w = 0 (the bimodality channel) is approached as "
              f"β_w = −{BETA_ZERO_RESIDUAL:g}; β_w > 0 (reversal, e.g. the perfectly rough plates of §5.1) would "
              "need a tangential spring and is not matched. LAMMPS stores γ_t as a multiple of γ_n, so γ_n = 0 gives "
              f"NaN forces: the elastic wall e_w = 1 runs as e_w = {E_W_MAX}. Measured:", ""]
    lines += wall_lines(data)
    lines += ["", "## Homogeneous cooling (3D periodic box)", "",
              f"N = {h['N']}, ν = {HCS['nu']}, e_n = {HCS['e_n']}, T0 = {HCS['T0']}, g = 0, from granpois' lattice "
              f"start (LAMMPS from the same positions and velocities), t = 0 .. {HCS['t_end']:g}, frames every "
              f"{HCS['frame_dt']:g}; {h['granpois']['replicas']} replicas (seeds), each run in both codes. ζ* = "
              f"−(dT/dt)/T^(3/2) is 2x the slope of T^(−1/2) against t over t = {HCS['fit_from']:g} .. {HCS['t_end']:g} "
              "(constant under Haff's law); the kurtosis is ⟨u_a⁴⟩/⟨u_a²⟩² (3 for a Gaussian), averaged over the "
              "same frames. Errors: the spread of the replicas over √replicas. Enskog with Haff's law and Gaussian "
              f"velocities gives ζ* = (1 − e_n²) ω_E(T=1)/3 = {h['theory']['zeta']:.4f} (t_free = 1/ω_E = "
              f"{h['t_free']:.3f}). CPU to 1 %: the CPU per replica times the replicas needed.", ""]
    lines += hcs_table(h)
    for name, s in data["wall_scenes"].items():
        spec = s["spec"]
        g = s["granpois"]
        lines += ["", f"## {name}", "",
                  f"`{spec['config']}` with " + ", ".join(f"{k} = {v:g}" for k, v in spec["set"].items()) +
                  f": N = {s['N']}. granpois runs its transient to t = {spec['t_from']:g} and is measured over "
                  f"{spec['measure_granpois']:g} time units; LAMMPS starts from granpois' frame at t = {spec['t_from']:g}, "
                  f"relaxes for {spec['relax']:g} and is measured over {spec['measure_lammps']:g} "
                  f"(t_free = {g['free_time']:.3f}, granpois' measured mean free time). Both codes' frames go through "
                  "the same estimator, `granpois bin` (LAMMPS' frames are written as a granpois run directory): "
                  "profiles and whole-channel quantities, with delete-one-block jackknife errors over blocks chosen "
                  "by the blocking method (Lee et al. criterion, blocks also ≥ 20 correlation times of the mean flow). "
                  "CPU to 1 %: (SE/1 %)² times the CPU of the measured run. χ²/bin: the mean over bins of the squared "
                  "difference of the profile from granpois' in combined errors (≈ 1 when they agree).", ""]
        lines += wall_table(s)
        if "seed_check" in s:
            lines += [""] + seed_lines(s["seed_check"])
        warned = [("granpois" if e is g else f"LAMMPS {e['stiffness']:g}") for e in [g] + s["lammps"]
                  if any("too short for the blocking criterion" in w for w in e["warnings"])]
        if warned:
            lines += ["", f"`granpois bin` warned for {', '.join(warned)} that the window is too short for its blocking "
                      "criterion (the mean flow, which Q and the slip follow, wants blocks of ~20 correlation times): "
                      "those error bars, and the σ built from them, may be underestimates. Blocks used: "
                      + ", ".join(f"{'granpois' if e is g else e['stiffness']}: {e['block']['frames']} frames x "
                                  f"{e['block']['n_blocks']}" for e in [g] + s["lammps"]) + "."]
    lines += ["", "## LAMMPS with OPENMP on both cores", ""] + omp_lines(data)
    lines += ["", "## The figure", "", "![relative standard error against CPU seconds](lammps_speed_error.png)", "",
              "Relative standard error against CPU seconds (one core): granpois in black, LAMMPS one colour per "
              "stiffness. Channel points are the rms jackknife errors of 1, 2, 4 and 8 disjoint windows of the "
              "measured run; lines are a/√CPU through the whole run; the dashed line is 1 %.", "",
              "## What the numbers say", "", headline(data), "",
              "DEM minus granpois, relative, at t_c/t_free = " + " → ".join(f"{s:g}" for s in data["stiffness"]) + ":", ""]
    lines += bias_lines(data)
    lines += ["", "CPU to a 1 % standard error, LAMMPS over granpois (the bias above not included):", ""]
    lines += cost_ratios(data)
    lines += ["", INTERPRETATION]
    return "\n".join(lines) + "\n"


INTERPRETATION = """\
What this means for a user. Two things add up against DEM in these scenes. Its cost per unit of simulated time
grows as √k_n (the time step follows t_c; the "CPU ms per unit time" columns grow 2.5-3x for each factor √10
in t_c, where √10 ≈ 3.2 is the ideal), while an event-driven code pays per collision whatever the stiffness. And its soft contacts move the
answer: the "vs granpois" columns are DEM's systematic error. In the HCS the cooling coefficient falls short
roughly in proportion to t_c/t_free (a particle in contact is not free to collide with another, so fewer
collisions dissipate per unit time) while the kurtosis does not move; in the flows the centre temperature
comes out high by several percent at t_c/t_free = 0.1. A DEM user must therefore pick the stiffness at which
the bias is below the error they want, and pay its time step: for a 1 % answer here that is t_c/t_free ≈ 0.01,
where LAMMPS needs the CPU multiples listed above for its statistical error alone, on one core each.

The error bars matter as much as the biases. Against one granpois run alone (the scene tables), the channel's
slip velocity seemed not to converge between the two stiffest contacts; five granpois seeds show why: the spread
of one run's slip exceeds its jackknife error (sd / SE in the seed table; the window is short for the mean
flow's correlation, as `granpois bin` warns), and against the seeds' mean, with errors scaled accordingly, DEM's
slip is within about 1 σ at the two stiffest, with errors of a few percent: a longer LAMMPS run would be needed
to resolve a bias of that size. A difference still flagged above as not shrinking is not explained by this
suite; the single impacts match (e_n, e_w and β_w measured in LAMMPS above), the two codes start from the same
particles and go through the same estimator, and the wall model differs only as stated (β_w = 0 run as −0.001,
e_w = 1 as 0.9999).

LAMMPS' OPENMP build on both cores did not help on this shared machine: with the cores oversubscribed by
other processes, two threads that meet at a barrier every step wait for each other, and a step of a few
hundred particles took far longer than serial (table above). On a quiet machine and at larger N it may
differ; that was not measured.

Where DEM is competitive: not in these dilute and moderately dense flows (ν = 0.1 to 0.15, contacts far shorter
than the time between collisions), which are the regime of the thesis. DEM's cost is per particle and time
step, not per collision, so it gains on an event-driven code where collisions are so frequent that the event
rate, not the particle count, sets the cost: dense, long-lasting contacts (packings near jamming, slow plugs,
clusters at small e_n), where EDMD needs its TC model to avoid inelastic collapse and its events per unit time
diverge. That regime was not measured here.
"""


def write(data: dict, path: Path = DOC) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(render(data))
    return path
