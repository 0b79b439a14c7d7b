"""The 'Speed against error' section of docs/performance.md, from bench/results/speed_error.json.

Every sentence with a number is computed from the measured results; the prose says how to read them.
"""

from __future__ import annotations

import math

from .report import duration, machine_line, num, table


def pct(x: float | None, err: float | None = None, digits: int = 2) -> str:
    if x is None or not math.isfinite(x):
        return "n/a"
    return f"{100 * x:+.{digits}f} %" + (f" ± {100 * err:.{digits}f}" if err is not None and math.isfinite(err) else "")


def _reach(s: dict, label: str, cpu_per_time: float) -> str:
    cpu = s[f"cpu_{label}"]
    if cpu is None or not math.isfinite(cpu):
        return "n/a"
    mark = "" if s[f"reached_{label}"] else " (extrapolated)"
    return f"{duration(cpu)} = {cpu / cpu_per_time:.3g} time units{mark}"


def jackknife_honesty(s: dict) -> float | None:
    """Median over window lengths with >= 4 windows of jackknife SE / spread SE (1 = honest bars)."""
    ratios = sorted(lv["se_jackknife"] / lv["se_spread"] for lv in s["levels"]
                    if lv.get("se_spread") and lv.get("se_jackknife") and lv["se_spread"] > 0)
    return ratios[len(ratios) // 2] if ratios else None


def law_rows(law: dict) -> list[list]:
    rows = []
    for name, c in law.items():
        for obs, s in c["observables"].items():
            honest = jackknife_honesty(s)
            rel_a = s["fit"]["a_fixed"] / abs(s["value"]) if s["fit"]["a_fixed"] is not None else None
            rows.append([name, c["N"], obs, num(s["value"], ".5g"), num(s["fit"]["exponent"], ".2f"),
                         num(None if rel_a is None else 100 * rel_a) + " %", _reach(s, "1pct", c["cpu_per_time"]),
                         _reach(s, "0.1pct", c["cpu_per_time"]), f"{c['cpu_per_time'] * 1e3:.3g}",
                         "n/a" if honest is None else f"{honest:.2f}"])
    return rows


def law_section(law: dict) -> list[str]:
    lines = ["### Statistical error against CPU time", "",
             "One long run per case; after the transient, the steady part is cut into 1, 2, 4, ..., 32 disjoint "
             "windows and `granpois bin` run on each. Each window length gives the block-jackknife standard error "
             "(root mean square over its windows) and, with >= 4 windows, the standard deviation of the windows' "
             "estimates: the standard error measured directly, without the blocking assumptions. In the periodic boxes "
             "the collision frequency per particle is timed from the engine's counters (direct spread only). "
             "CPU time is that of the simulation (this process; frames every time unit included) over the window. "
             "The exponent of se against CPU is fitted over the window lengths (the law says -0.5; flatter means "
             "the short windows' error bars are too small, their blocks shorter than the correlation time). The "
             "prefactor a of se = a / sqrt(cpu) is the whole run's (for the boxes: pooled over all lengths), and the "
             "CPU to 1 % and 0.1 % follows from it, extrapolated along the law when the run was shorter.", ""]
    lines += table(["case", "N", "observable", "value", "fitted exponent", "relative SE at 1 CPU s",
                    "CPU to 1 %", "CPU to 0.1 %", "ms CPU per time unit", "jackknife / spread"], law_rows(law))
    lines += ["", "How long a run must be: the relative error ε needs CPU(ε) = CPU(1 %) x (1 % / ε)^2 on this machine, "
              "i.e. (relative SE at 1 CPU s / ε)^2 seconds; in simulated time divide by the CPU per time unit. "
              "These hold for the N of each case. A larger system averages over more particles per time unit but "
              "costs proportionally more CPU per time unit, so for box averages (Q, the collision frequency) the CPU "
              "to a given error is expected to depend little on N, and the simulated time to it to fall as 1/N "
              "(not measured here beyond the cases above). The last column is "
              "the jackknife's error bar "
              "over the directly measured one (median over window lengths): near 1 the error bars of `bin` are honest, "
              "below 1 they are too small for windows that short."]
    return lines


TC_NAMES = {"E": "E", "U": "U = <v_x>", "omega": "ω", "dissipation": "dissipation"}


def tc_section(tc: dict) -> list[str]:
    rows, ok = [], []
    for r in tc["rows"]:
        if "failed" in r:
            rows.append([f"{r['t_c']:g}", "failed: " + r["failed"][:80]] + [""] * (4 + len(TC_NAMES)))
            continue
        rows.append([f"{r['t_c']:g}", f"{r['omega'] * r['t_c']:.3g}", f"{r['tc_elastic_fraction']:.3g}",
                     f"{r['cpu_per_time'] * 1e3:.3g}", f"{r['events_per_collision']:.2f}", f"{r.get('speedup', 1.0):.2f}"]
                    + [pct(r.get(k + "_bias", 0.0), r.get(k + "_bias_err"), 1) for k in TC_NAMES])
        if "speedup" in r and all(abs(r[k + "_bias"]) <= 2 * r[k + "_bias_err"] for k in TC_NAMES):
            ok.append(r)
    case = tc["case"]
    lines = ["#### TC duration t_c", "",
             f"`{case['config']}` with {', '.join(f'{k} = {v}' for k, v in case['set'].items())} (N = {tc['rows'][0]['N']}; "
             f"dense and strongly inelastic), brought to its steady flow at the default t_c (t = {tc['t_from']:g}), then "
             f"continued from that same state with each t_c: {tc['relax']:g} time units to relax, {tc['measure']:g} "
             "measured. E = <v^2>/dim (mean flow included), U = <v_x> (the mass flux up to a constant), ω = "
             "collisions per particle and unit time, dissipation = energy lost per particle and unit time (in the "
             "steady state it equals the power of gravity, g U). The TC rule makes a collision elastic when a partner "
             "collided less than t_c ago (about 1 - exp(-2 ω t_c) of them if collisions were Poissonian; clusters "
             "make it more). Biases against t_c = 1e-9 (the default), with the batch-means errors of both. CPU: "
             + (f"the least of {tc['repeats']} runs of the measured window (the same trajectory each time)."
                if tc.get("repeats", 1) > 1 else "one run of the measured window."), ""]
    lines += table(["t_c", "ω t_c", "TC-elastic fraction", "ms CPU per time unit", "events/collision", "speed-up"]
                   + [f"bias {v}" for v in TC_NAMES.values()], rows)
    if ok:
        best = max(ok, key=lambda r: r["t_c"])
        lines += ["", f"Largest t_c whose biases are all within 2 standard errors of zero: {best['t_c']:g} "
                  f"(speed-up {best['speedup']:.2f})."]
    return lines


def frames_section(fr: dict) -> list[str]:
    rows = [[f"{r['frame_dt']:g}", f"{r['cpu_per_time'] * 1e3:.3g}", f"{100 * r['frame_cost_fraction']:.0f} %",
             f"{100 * r['T_profile_rel_err_at_budget']:.3g} %", f"{100 * r['T_0_rel_err_at_budget']:.3g} %",
             f"{100 * r['Q_rel_err_at_budget']:.3g} %"] for r in fr["rows"]]
    best = min(fr["rows"], key=lambda r: r["T_profile_rel_err_at_budget"])
    th, cost, case = fr["thesis_frame"], fr["cost"], fr["case"]
    per = (th["cpu_s"] - cost["cpu_per_frame"]) / (th["N"] - fr["N"])  # a frame = fixed + per x N
    fixed = cost["cpu_per_frame"] - per * fr["N"]
    return ["#### Frame interval", "",
            f"The 2D channel of the table above from t = {case['t_from']:g} to {case['t_end']:g} with each frame "
            "interval: the trajectory is bitwise the same (frames project the state, they never move it), so only the "
            "cost of the frames and the sampling differ. CPU per time unit = engine + (CPU per frame) / (frame "
            f"interval), fitted: engine {cost['engine_cpu_per_time'] * 1e3:.3g} ms per time unit, "
            f"**{cost['cpu_per_frame'] * 1e3:.3g} ms per frame** (N = {fr['N']}). The errors are scaled to a fixed "
            f"{fr['budget_s']:g} s of CPU by the 1/sqrt law.", ""] + table(
        ["frame interval", "ms CPU per time unit", "share on frames", "T(y) rms rel. error", "T_0 rel. error",
         "Q rel. error"], rows) + [
        "", f"Smallest profile error for the CPU: frame interval {best['frame_dt']:g}. Frames closer than the "
        "correlation time of the profile add cost but no independent samples; sparser ones waste the engine's work.",
        f"A frame of the chapter-5 system (N = {th['N']}) costs {th['cpu_s'] * 1e3:.3g} ms CPU and "
        f"{th['bytes'] / 2**20:.1f} MiB on disk (written for real into run.h5): "
        f"{th['cpu_s'] / cost['cpu_per_frame']:.2g} x the small channel's frame for {th['N'] / fr['N']:.0f} x the "
        + (f"particles. Through the two: {fixed * 1e3:.3g} ms per frame plus {per * 1e6:.2g} µs per particle, so below "
           f"N ~ {fixed / per:.1g} most of a frame's cost is fixed." if fixed > 0 else
           f"particles: no fixed cost per frame resolved, {th['cpu_s'] / th['N'] * 1e6:.2g} µs per particle.")]


def n_section(kn: dict) -> list[str]:
    rows = []
    for dim, rs in kn["dims"].items():
        for r in rs:
            rows.append([f"{dim}D", r["N"], pct(r["vs_enskog"], r["vs_enskog_err"]), pct(r["vs_largest"], r["vs_largest_err"]),
                         f"{r['cpu_per_time'] * 1e3:.3g}", f"{r['cpu_per_million_collisions']:.3g}"])
    return ["#### Number of particles (finite size)", "",
            f"Elastic periodic box at nu = {kn['nu']}, {kn['pairs'] / 1e6:g} M pair collisions per N after 20 per particle "
            "of warm-up, errors from 20 batch means. Enskog: the Henderson (2D) and Carnahan-Starling (3D) contact "
            "value at the measured T (N - 1 degrees of freedom per axis); the theory itself is good to ~0.3 %, so the "
            "column against the largest N isolates the finite-size effect. A box average of error ε needs about the same "
            "number of collisions at any N, so a smaller box saves CPU per unit time, not per error bar: the last "
            "column is the cost of a fixed error.", ""] + table(
        ["dim", "N", "ω / Enskog - 1", "ω / ω(largest N) - 1", "ms CPU per time unit", "CPU s per 1e6 collisions"], rows)


def bins_section(kb: dict) -> list[str]:
    obs = list(kb["fits"])
    rows = []
    for r in kb["rows"]:
        cells = [r["bins"], f"{r['width']:.2f}"]
        for o in obs:
            limit = abs(kb["fits"][o]["limit"])
            cells += [f"{100 * r[o + '_bias'] / limit:+.2f} %", f"{100 * r[o + '_err'] / limit:.2f} %",
                      duration(r[o + "_cpu_noise_equals_bias"])]
        rows.append(cells)
    fits = ", ".join(f"{o} -> {f['limit']:.5g} ± {f['limit_err']:.2g} (w^{f['power']} at w = {f['at']:g})"
                     for o, f in kb["fits"].items())
    header = ["bins", "width [d]"]
    for o in obs:
        header += [f"{o} bias", f"{o} noise", f"{o}: CPU where noise = bias"]
    return ["#### Bin width", "",
            f"The 2D channel run of the first table binned with each bin count (odd, so that a bin sits on the "
            f"centreline), {duration(kb['cpu_s'])} of CPU. Bias = value - its limit, from a weighted fit of "
            "c0 + c w^p to the widths from d to W/10: p = 2 at the centre (a bin averages over a maximum or minimum), "
            "limit at w = 0; p = 1 for the wall bin, which holds centres from d/2 to w, limit at contact (w = d/2). "
            f"Limits: {fits}. Bias and noise relative to the limit; the CPU where the noise (1/sqrt law) "
            "falls to the bias is where longer runs at that width stop paying.", ""] + table(header, rows)


def render(d: dict) -> list[str]:
    lines = [machine_line(d["machine"]), "", f"Total wall time of `make speed-error`: {duration(d['wall_s'])}.", "",
             f"![speed against error](speed_error.png)", ""]
    lines += law_section(d["law"])
    lines += ["", "### Systematic error against speed", ""]
    k = d["knobs"]
    for part in (tc_section(k["t_c"]), frames_section(k["frame_dt"]), n_section(k["N"]), bins_section(k["bin_width"])):
        lines += part + [""]
    return lines[:-1]
