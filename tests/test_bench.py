"""The benchmark suites' pure parts: the 1/sqrt(t) statistics, the thesis-run extrapolation, the memory
fit and the docs/performance.md generator (on synthetic results; nothing here is timed)."""

import math

import numpy as np
import pytest

from bench import error_law, machine, report, results, scaling, speed_error_report, thesis_run


# --- error_law ----------------------------------------------------------------------------------
def test_fit_inverse_sqrt_recovers_exponent_and_prefactor():
    cpu = np.geomspace(0.1, 100, 8)
    fit = error_law.fit_inverse_sqrt(cpu, 0.3 / np.sqrt(cpu))
    assert fit["exponent"] == pytest.approx(-0.5, abs=1e-12)
    assert fit["a_fixed"] == pytest.approx(0.3, rel=1e-12)
    noisy = 0.3 / np.sqrt(cpu) * np.exp(np.random.default_rng(1).normal(0, 0.05, cpu.size))
    fit = error_law.fit_inverse_sqrt(cpu, noisy)
    assert fit["exponent"] == pytest.approx(-0.5, abs=0.05)
    assert fit["a_fixed"] == pytest.approx(0.3, rel=0.05)


def test_fit_inverse_sqrt_other_law_and_bad_points():
    cpu = np.geomspace(1, 1000, 6)
    se = 2.0 / cpu  # a 1/t law must not come out as -1/2
    se[2] = np.nan
    fit = error_law.fit_inverse_sqrt(cpu, se)
    assert fit["exponent"] == pytest.approx(-1.0, abs=1e-12) and fit["points"] == 5
    assert math.isnan(error_law.fit_inverse_sqrt([1.0], [1.0])["exponent"])


def test_frame_cost_fit():
    dt = np.array([0.1, 1.0, 10.0])
    fit = error_law.frame_cost_fit(dt, 0.02 + 0.01 / dt)  # 20 ms per time unit of engine, 10 ms a frame
    assert fit["engine_cpu_per_time"] == pytest.approx(0.02) and fit["cpu_per_frame"] == pytest.approx(0.01)


def test_cpu_to_reach():
    # se = 0.1 / sqrt(cpu) on a value of 2: 1 % is se = 0.02, at cpu = 25
    assert error_law.cpu_to_reach(0.1, 2.0, 0.01) == pytest.approx(25.0)
    assert error_law.cpu_to_reach(0.1, -2.0, 0.001) == pytest.approx(2500.0)
    assert math.isnan(error_law.cpu_to_reach(0.1, 0.0, 0.01))


def test_windows_cover_the_interval_disjointly():
    levels = error_law.windows(10.0, 50.0, 4)
    assert [len(lv) for lv in levels] == [1, 2, 4, 8]
    for lv in levels:
        assert lv[0][0] == 10.0 and lv[-1][1] == 50.0
        assert all(a[1] == b[0] for a, b in zip(lv, lv[1:]))
        assert all(b - a == pytest.approx(40.0 / len(lv)) for a, b in lv)


def test_spread_se_and_block_series():
    assert error_law.spread_se([1.0, 3.0]) == pytest.approx(math.sqrt(2.0))
    assert math.isnan(error_law.spread_se([1.0]))
    t = np.arange(11) * 0.5
    pairs = np.arange(11) * 100  # 100 pairs per 0.5 time units among 40 particles: omega = 10
    omega = error_law.block_series(pairs, t, 40, 3)
    assert omega.shape == (3,) and np.allclose(omega, 10.0)


def test_bias_fit_zero_width_limit():
    w = np.array([0.5, 1.0, 2.0, 3.0])
    values = 4.0 - 0.02 * w**2
    fit = error_law.bias_fit(w, values, np.full(4, 1e-3), 2)
    assert fit["limit"] == pytest.approx(4.0) and fit["slope"] == pytest.approx(-0.02)
    fit = error_law.bias_fit(w, 1.0 + 0.1 * w, np.full(4, 1e-3), 1, at=0.5)  # the wall bin's value at contact
    assert fit["limit"] == pytest.approx(1.05) and fit["limit_err"] > 0


# --- thesis run, machine, scaling ---------------------------------------------------------------
def test_progress_from_log():
    text = ("2026-12-12 10:00:00  granpois 0.1.0: plates N = 5, t = 0 -> 225, config hash x\n"
            "2026-12-12 10:00:30  t = 10.5  events = 1000  events/s = 33  E = 1\n"
            "2026-12-12 10:01:00  t = 20  events = 3000  events/s = 66  E = 2\n")
    assert thesis_run.progress_from_log(text) == [(30.0, 10.5, 1000, 1.0), (60.0, 20.0, 3000, 2.0)]


def test_extrapolate_linear_rate_growth():
    # events(t) = t^2 (rate 2t per unit time), 1 ms of wall per event: the quadratic continues exactly
    ts = np.linspace(10, 50, 9)
    progress = [(float(t * t) * 1e-3, float(t), int(t * t), 1.0) for t in ts]
    x = thesis_run.extrapolate(progress, 100.0)
    assert x["events_growing"] == pytest.approx(1e4, rel=1e-6)
    assert x["wall_s_growing"] == pytest.approx(10.0, rel=1e-6)
    assert x["events_constant"] < x["events_growing"]  # the constant rate is the lower bound
    assert x["growth_over_previous_quarter"] > 0


def test_cpu_model():
    assert machine.cpu_model("processor\t: 0\nmodel name\t: Some CPU @ 2GHz\n") == "Some CPU @ 2GHz"
    assert machine.cpu_model("") == "unknown"


def test_memory_fit_and_growth():
    ns = [10**3, 10**4, 10**5]
    per, fixed = scaling.memory_fit(ns, [4096 + 250 * n for n in ns])
    assert per == pytest.approx(250.0) and fixed == pytest.approx(4096.0, rel=1e-6)
    rows = [{"N": 10**6, "ns_per_event": 300.0}, {"N": 10**3, "ns_per_event": 200.0}]
    assert scaling.growth(rows) == pytest.approx(1.5)


# --- the document -------------------------------------------------------------------------------
MACHINE = {"date": "2026-12-12T10:00:00+00:00", "cpu": "Test CPU", "cores": 2, "loadavg_at_start": [1.0, 1.0, 1.0],
           "python": "3.11", "numba": "0.60", "numpy": "2.0", "granpois": "0.1.0", "commit": "abc"}


def case_result(n, ns_per_event):
    return {"N": n, "nu": 0.15, "collisions_per_s": 4e5, "events_per_s": 1e9 / ns_per_event, "events_per_collision": 2.5,
            "ns_per_event": ns_per_event, "ratio_events_per_s": 0.9, "ratio_collisions_per_s": 0.8,
            "engine_bytes_per_particle": 251.0, "engine_bytes": 251 * n, "peak_rss_bytes": 2**28,
            "rss_before_case_bytes": 2**27, "spread": 0.05, "repeats": []}


def engine_speed_suite():
    return {"machine": MACHINE, "repeats": 3, "seconds": 3, "baseline_drift": 0.97,
            "cases": {"baseline": case_result(4000, 1000.0), "big": case_result(125000, 1234.0)}}


def scaling_suite(growth):
    cases = [case_result(n, 200.0 * growth ** (i / 3)) for i, n in enumerate((10**3, 10**4, 10**5, 10**6))]
    dim = {"cases": cases, "growth": growth, "engine_bytes_per_particle_fit": 251.0, "engine_bytes_fixed_fit": 4096.0,
           "peak_rss_bytes_per_particle_fit": 400.0}
    return {"machine": MACHINE, "nu": 0.15, "repeats": 3, "seconds": 3, "dims": {"2": dim, "3": dim}}


def test_render_without_results_names_the_targets():
    text = report.render({})
    for title, target in (("Engine speed", "make bench"), ("Scaling with N", "make bench-scaling"),
                          ("Thesis scale", "make bench-thesis"), ("Speed against error", "make speed-error")):
        assert f"## {title}" in text
    assert "Not measured yet: run `make bench-scaling`" in text and "No suite has run yet" in text


def test_render_sections_and_goals():
    text = report.render({"engine_speed": engine_speed_suite(), "scaling": scaling_suite(2.0)})
    assert "| big | 125000 |" in text and "| 1234 |" in text  # ns per event of the big case
    assert "Test CPU (2 cores" in text
    assert "| 2D ns/event growth N = 1e3 -> 1e6 | <= 3.8x (the fastest peer's) | 2.00x | met |" in text
    worse = report.render({"scaling": scaling_suite(4.0)})
    assert "| 2D ns/event growth N = 1e3 -> 1e6 | <= 3.8x (the fastest peer's) | 4.00x | **not met** |" in worse
    assert "| 3D engine bytes per particle | < 300 | 251 | met |" in text
    assert "Not measured yet: run `make bench-thesis`" in text


def test_regenerate_keeps_each_suites_latest(tmp_path):
    res, doc = tmp_path / "results", tmp_path / "PERFORMANCE.md"
    results.save("engine_speed", engine_speed_suite(), [{"case": "x", "value": 1}], results_dir=res)
    results.save("scaling", scaling_suite(1.2), results_dir=res)
    results.regenerate(res, doc)
    assert "1.20x" in doc.read_text() and (res / "engine_speed.csv").read_text().startswith("case,value")
    results.save("scaling", scaling_suite(1.4), results_dir=res)  # a later scaling run replaces only its section
    results.regenerate(res, doc)
    text = doc.read_text()
    assert "1.40x" in text and "1.20x" not in text and "| big | 125000 |" in text


def test_save_stores_nan_as_null(tmp_path):
    results.save("x", {"a": math.nan, "b": [1.0, math.inf]}, results_dir=tmp_path)
    assert results.load_all(tmp_path)["x"] == {"a": None, "b": [1.0, None]}


def test_jackknife_honesty_and_reach():
    s = {"levels": [{"se_jackknife": 1.0, "se_spread": 2.0}, {"se_jackknife": 1.0, "se_spread": None},
                    {"se_jackknife": 3.0, "se_spread": 3.0}, {"se_jackknife": 0.9, "se_spread": 1.0}],
         "cpu_1pct": 50.0, "reached_1pct": False}
    assert speed_error_report.jackknife_honesty(s) == pytest.approx(0.9)
    assert speed_error_report._reach(s, "1pct", 0.5) == "50 s = 100 time units (extrapolated)"


def thesis_suite(capped):
    frames = [{"t": 0.0, "events": 0, "pair_collisions": 0, "wall_collisions": 0, "cell_crossings": 0, "E": 1.0},
              {"t": 25.0, "events": 10**7, "pair_collisions": 4 * 10**6, "wall_collisions": 10**5,
               "cell_crossings": 5 * 10**6, "E": 30.0}]
    d = {"machine": MACHINE, "config": "configs/plates_ch5.toml", "t_end": 225.0, "frame_dt": 25.0, "n_particles": 123759,
         "dim": 3,
         "command": "granpois run ...", "max_wall_s": 1500.0, "exit_code": 75 if capped else 0, "capped": capped,
         "wall_s": 1500.0 if capped else 480.0, "cpu_s": 1400.0 if capped else 470.0, "peak_rss_bytes": 2**29,
         "frames": frames, "progress": [(30.0, 10.0, 10**6, 2e6), (60.0, 20.0, 3 * 10**6, 4e6)]}
    if capped:
        d["extrapolation"] = {"t_reached": 100.0, "events_reached": 6e8, "wall_reached": 1490.0,
                              "events_per_time_last_quarter": 1e7, "growth_over_previous_quarter": 0.2,
                              "energy_change_last_quarter": 0.005,
                              "wall_per_event_last_quarter": 2.5e-6, "events_constant": 1.85e9, "wall_s_constant": 4600.0,
                              "events_growing": 2.5e9, "wall_s_growing": 6200.0}
    else:
        d.update(events=2 * 10**8, pair_collisions=8 * 10**7)
    return d


@pytest.mark.parametrize("capped", [False, True])
def test_render_thesis_run(capped):
    text = report.render({"thesis_run": thesis_suite(capped)})
    if capped:
        assert "**Not run to the end**" in text and "~103 min" in text  # 6200 s, the growing-rate estimate
        assert "the flow has levelled off, so the constant rate is the likelier estimate" in text
        # on a core of its own (1400/1500 of one): 4600 s -> 71.6 min, 6200 s -> 96.4 min
        assert "| chapter-5 plates run to t = 225, one core | < 10 min | ~71.6 min to 96.4 min (extrapolated) | **not met** |" in text
    else:
        assert "Wall time **8 min**" in text and "**200 M events**" in text and "| 7.83 min | met |" in text
    assert "| 25 | 10 M | 4 M |" in text
    assert "| 60 s | 20 | 3 M | 200 k | 66.7 k | 21.55 |" in text  # 2 M events over 10 time units and 30 s


def speed_error_suite():
    levels = [{"window_time": 100.0 / 2**k, "cpu_s": 10.0 / 2**k, "windows": 2**k, "se_jackknife": 0.01 * 2 ** (k / 2),
               "se_spread": 0.01 * 2 ** (k / 2) if k >= 2 else None, "mean": 2.0} for k in range(4)]
    obs = {"value": 2.0, "fit": error_law.fit_inverse_sqrt([lv["cpu_s"] for lv in levels],
                                                           [lv["se_jackknife"] for lv in levels]),
           "levels": levels, "cpu_1pct": 2.5, "reached_1pct": True, "cpu_0.1pct": 250.0, "reached_0.1pct": False}
    tc_ref = {"t_c": 1e-9, "N": 509, "omega": 20.0, "tc_elastic_fraction": 0.0, "cpu_per_time": 0.02,
              "events_per_collision": 2.0, **{k: 1.0 for k in ("E", "U", "dissipation")}}
    tc_row = {**tc_ref, "t_c": 1e-2, "tc_elastic_fraction": 0.3, "cpu_per_time": 0.0125, "speedup": 1.6,
              **{k + "_bias": -0.1 for k in ("E", "U", "omega", "dissipation")},
              **{k + "_bias_err": 0.01 for k in ("E", "U", "omega", "dissipation")}}
    frame = {"frame_dt": 1.0, "cpu_per_time": 0.02, "frame_cost_fraction": 0.5,
             "T_profile_rel_err_at_budget": 0.02, "T_0_rel_err_at_budget": 0.03, "Q_rel_err_at_budget": 0.004}
    n_row = {"N": 100, "vs_enskog": -0.02, "vs_enskog_err": 0.001, "vs_largest": -0.021, "vs_largest_err": 0.0014,
             "cpu_per_time": 1e-4, "cpu_per_million_collisions": 2.5}
    bin_row = {"bins": 21, "width": 3.0, **{o: 1.0 for o in ("U_0", "T_0", "y_walls.U_w")},
               **{o + s: v for o in ("U_0", "T_0", "y_walls.U_w") for s, v in
                  (("_err", 0.01), ("_bias", 0.02), ("_cpu_noise_equals_bias", 25.0))}}
    fit = {"limit": 1.0, "limit_err": 0.001, "slope": 0.1, "power": 2, "at": 0.0}
    return {"machine": MACHINE, "wall_s": 900.0, "figure": "docs/speed_error.png",
            "law": {"2D channel": {"N": 1486, "cpu_per_time": 0.025, "observables": {"T_0": obs}}},
            "knobs": {"t_c": {"case": {"config": "c.toml", "set": {"e_n": 0.7}}, "t_from": 300.0, "relax": 50.0,
                              "measure": 300.0, "rows": [tc_ref, tc_row]},
                      "frame_dt": {"case": {"t_from": 200.0, "t_end": 700.0}, "budget_s": 60.0, "rows": [frame],
                                   "cost": {"engine_cpu_per_time": 0.01, "cpu_per_frame": 0.01}, "N": 1486,
                                   "thesis_frame": {"N": 123759, "cpu_s": 0.06, "bytes": 7.4e6}},
                      "N": {"nu": 0.15, "pairs": 2e6, "dims": {"2": [n_row]}},
                      "bin_width": {"cpu_s": 80.0, "rows": [bin_row],
                                    "fits": {o: fit for o in ("U_0", "T_0", "y_walls.U_w")}}}}


def test_render_speed_error():
    text = report.render({"speed_error": speed_error_suite()})
    # se = 0.01 sqrt(2)^k at cpu = 10 / 2^k: a = 0.01 sqrt(10), 1.58 % of the value 2 at 1 CPU s
    assert "| 2D channel | 1486 | T_0 | 2 | -0.50 | 1.58 % | 2.5 s = 100 time units |" in text
    assert "4.17 min = 1e+04 time units (extrapolated)" in text
    assert "| 0.01 | 0.2 | 0.3 | 12.5 | 2.00 | 1.60 | -10.0 % ± 1.0 |" in text
    assert "| 2D | 100 | -2.00 % ± 0.10 |" in text
    assert "| 21 | 3.00 | +2.00 % | 1.00 % | 25 s |" in text
    assert "![speed against error](speed_error.png)" in text
    assert "**10 ms per frame** (N = 1486)" in text and "6 x the small channel's frame for 83 x the particles" in text
    # (60 - 10) ms over 122273 particles: 0.41 us each, 9.4 ms fixed; equal at N ~ 2e4
    assert "9.39 ms per frame plus 0.41 µs per particle, so below N ~ 2e+04" in text
    assert "CPU: one run of the measured window." in text  # an older result, without repeats


def test_render_speed_error_frame_cost_without_a_fixed_part():
    suite = speed_error_suite()
    frames = suite["knobs"]["frame_dt"]
    frames["cost"]["cpu_per_frame"] = 0.0001  # 0.1 ms at N = 1486, 60 ms at 123759: the line meets N = 0 below 0
    suite["knobs"]["t_c"]["repeats"] = 3
    text = report.render({"speed_error": suite})
    assert "CPU: the least of 3 runs of the measured window" in text
    assert "no fixed cost per frame resolved, 0.48 µs per particle." in text and "most of a frame's cost" not in text


def test_law_summary_prefactor():
    from bench.speed_error import law_summary

    # the whole run (cpu 100 s) has se 0.01; shorter windows' jackknife bars are too small (exponent -0.25)
    levels = [{"cpu_s": 100.0 / 2**k, "se_jackknife": 0.01 * 2 ** (k / 4)} for k in range(4)]
    s = law_summary(levels, 2.0, 100.0)
    assert s["fit"]["a_fixed"] == pytest.approx(0.1)  # 0.01 sqrt(100): the whole run's
    assert s["cpu_1pct"] == pytest.approx(25.0) and s["reached_1pct"]
    assert s["cpu_0.1pct"] == pytest.approx(2500.0) and not s["reached_0.1pct"]
    spread = [{"cpu_s": c, "se_spread": 0.1 / math.sqrt(c)} for c in (1.0, 4.0)]
    assert law_summary(spread, 1.0, 4.0, key="se_spread")["fit"]["a_fixed"] == pytest.approx(0.1)


def test_render_appends_the_hand_kept_peer_comparison(tmp_path, monkeypatch):
    peers = tmp_path / "peers.md"
    peers.write_text("## Optimisations\n\n| change | gain |\n")
    monkeypatch.setattr(report, "PEERS", peers)
    text = report.render({})
    assert text.rstrip().endswith("| change | gain |")
    assert text.index("## Optimisations") > text.index("## Engine speed")
    monkeypatch.setattr(report, "PEERS", tmp_path / "absent.md")
    assert "## Optimisations" not in report.render({})
