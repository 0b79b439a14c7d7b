"""The investigations that read runs' steady state and chapter 5's label times, on synthetic files with
known answers: the energy drift, the collision count and energy balance of a window, two density peaks
across a duct, and the first time of each pattern against the thesis' times."""

import csv
import math

import numpy as np
import pytest

from granpois.analysis import output
from granpois.thesis import findings, inv_chapter5, inv_steady
from granpois.thesis.investigations import EXPLAINED, NOT_RUN, OPEN
from sweeps import fake_sweep


def test_energy_drift_recovers_a_linear_rise_and_finds_none_in_noise():
    """e = 100 + 5 t/T + N(0, 1) over 8000 samples: a line through the 8 block means of a linear rise has
    its slope, so the drift is 5 / 102.5 (the rise over the mean) within 3 errors; pure noise drifts less
    than 3 errors and is not 'drifting'."""
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 1.0, 8000)
    up = inv_steady.energy_drift(t, 100 + 5 * t + rng.normal(size=t.size))
    assert abs(up["drift"] - 5.0 / 102.5) < 3 * up["drift_err"]
    assert up["drift_err"] < 0.01 * up["drift"]
    assert inv_steady.drifting(up)
    flat = inv_steady.energy_drift(t, 100 + rng.normal(size=t.size))
    assert abs(flat["drift"]) < 3 * flat["drift_err"] and not inv_steady.drifting(flat)


def write_observables(point, t, ke, pairs, work, n):
    import h5py

    point.mkdir(parents=True, exist_ok=True)
    with h5py.File(point / "run.h5", "w") as f:
        for name, v in (("kinetic_energy", ke), ("pair_collisions", pairs), ("gravity_work", work)):
            f[f"observables/{name}/time"] = t
            f[f"observables/{name}/value"] = v
        f["particles/all/position/value"] = np.zeros((len(t), n, 2))


def test_window_stats_counts_the_window_only(tmp_path):
    """A run of N = 50 with 10 pair collisions per unit time and gravity's work 4 per unit time, whose
    kinetic energy rises by 2 per unit time until t = 10 and is then flat: over the window [10, 30] there
    are 2 x 200 / 50 = 8 collisions per particle, no drift and no imbalance; over [0, 30] the imbalance is
    20 / 120."""
    t = np.arange(0.0, 31.0)
    ke = np.minimum(2 * t, 20.0) + 100
    point = tmp_path / "p"
    write_observables(point, t, ke, 10 * t, 4 * t, 50)
    (point / "summary.toml").write_text(output.toml_text({"window": {"t_from": 10.0, "t_to": 30.0}}))
    s = inv_steady.window_stats(point)
    assert s["collisions"] == 8.0 and s["imbalance"] == 0.0 and s["duration"] == 20.0
    assert abs(s["drift"]) < 1e-12  # a flat energy: zero up to roundoff
    (point / "summary.toml").write_text(output.toml_text({"window": {"t_from": 0.0, "t_to": 30.0}}))
    assert math.isclose(inv_steady.window_stats(point)["imbalance"], 20.0 / 120.0)
    assert inv_steady.window_stats(tmp_path / "none") is None


def test_steady_state_table_flags_a_drifting_sweep(tmp_path):
    """Two sweeps of one point each: a flat one and one whose energy doubles in the window; the report
    names the second as drifting (OPEN) and lists both; with no sweep it is NOT_RUN."""
    assert inv_steady.steady_state(tmp_path).status == NOT_RUN
    t = np.arange(0.0, 101.0)
    for name, ke in (("flat", np.full_like(t, 100.0)), ("rising", 100 + t)):
        sweep = fake_sweep(tmp_path / name, [({"e_n": 0.9}, {"Q": 1.0})], ("e_n",))
        point = sweep / "e_n=0.9"
        write_observables(point, t, ke, t, 10 * t, 10)
        doc = {"window": {"t_from": 0.0, "t_to": 100.0}, "flow": {"Q": 1.0}}
        (point / "summary.toml").write_text(output.toml_text(doc))
    res = inv_steady.steady_state(tmp_path)
    assert res.status == OPEN and "remain in rising" in res.text and "| flat | 1 |" in res.text


def duct_fields(path, nu_of_y):
    """A fields.csv of a 9 x 3 (y, z) grid of a duct 9 d wide, nu(y) the same at every z, errors 0.001."""
    with open(path, "w", newline="") as f:
        f.write("# granpois bin (synthetic)\n")
        w = csv.writer(f)
        w.writerow(["y", "z", "nu", "nu_err"])
        for i, nu in enumerate(nu_of_y):
            for z in (0.5, 1.5, 2.5):
                w.writerow([0.5 + i, z, nu, 0.001])


def test_twin_peaks_of_a_profile_across_a_duct(tmp_path):
    """Peaks 1.5 d from each wall above a centre 0.05 lower: symmetric with a dip (agrees); the same
    with the right peak moved 3 bins inwards: not symmetric; a single central maximum: no dip."""
    cases = {"twin": [0.15, 0.2, 0.17, 0.16, 0.15, 0.16, 0.17, 0.2, 0.15],
             "shifted": [0.15, 0.2, 0.17, 0.16, 0.15, 0.2, 0.17, 0.16, 0.15],
             "single": [0.1, 0.12, 0.14, 0.16, 0.2, 0.16, 0.14, 0.12, 0.1]}
    res = {}
    for name, prof in cases.items():
        duct_fields(tmp_path / f"{name}.csv", prof)
        res[name] = findings.twin_peaks(*findings.profile_across(tmp_path / f"{name}.csv", "nu", "y"))
    assert res["twin"]["symmetric"] and res["twin"]["dip"]
    assert res["twin"]["d_low"] == 1.5 and res["twin"]["d_high"] == 1.5
    assert math.isclose(res["twin"]["centre_err"], 0.001 / math.sqrt(3))
    assert not res["shifted"]["symmetric"]
    assert not res["single"]["dip"]
    sweep = fake_sweep(tmp_path / "rect", [({"e_n": 0.85}, {"Q": 1.0})], ("e_n",))
    duct_fields(sweep / "e_n=0.85" / "fields.csv", cases["twin"])
    c = {"kind": "twin_peaks", "y": "nu", "across": "y", "where": {"e_n": 0.85}}
    ours, verdict, _ = findings.check_twin_peaks(c, findings.point_rows(sweep), sweep)
    assert verdict == "agrees" and "1.5 and 1.5 d from the walls" in ours


def square_fields(path, nu):
    """A fields.csv of a 4 x 4 (y, z) grid, nu(y, z) = nu(i, j) given as a function of the bin indices,
    errors 0.002."""
    with open(path, "w", newline="") as f:
        f.write("# granpois bin (synthetic)\n")
        w = csv.writer(f)
        w.writerow(["y", "z", "nu", "nu_err"])
        for i in range(4):
            for j in range(4):
                w.writerow([0.5 + i, 0.5 + j, nu(i, j), 0.002])


def test_corner_check_reads_the_four_corner_bins_and_the_centre(tmp_path):
    """Corners 0.3 at e_n = 0.8 and 0.1 at 0.99, centre 0.3 and 0.15: the corners at 0.8 exceed those at
    0.99 (agrees), the 0.99 corners are below 0.8's (expect "<" agrees, ">" differs), and at 0.8 the
    corners equal the centre within the errors (errors of four bins of 0.002 averaged: 0.001)."""
    def corner(i, j):
        return i in (0, 3) and j in (0, 3)

    def centre(i, j):
        return i in (1, 2) and j in (1, 2)

    values = {0.8: (0.3, 0.3), 0.99: (0.1, 0.15)}
    sweep = fake_sweep(tmp_path / "mf", [({"e_n": e}, {"Q": 1.0}) for e in values], ("e_n",))
    for e, (c_nu, m_nu) in values.items():
        square_fields(sweep / f"e_n={e:g}" / "fields.csv",
                      lambda i, j, c_nu=c_nu, m_nu=m_nu: c_nu if corner(i, j) else m_nu if centre(i, j) else 0.2)
    got = findings.corner_and_centre(sweep / "e_n=0.8" / "fields.csv", "nu")
    assert got["corner"] == (0.3, 0.001) and got["centre"] == (0.3, 0.001)
    rows = findings.point_rows(sweep)
    check = {"kind": "corner", "y": "nu", "a": {"e_n": 0.8}, "b": {"e_n": 0.99}}
    assert findings.check_corner({**check, "expect": ">"}, rows, sweep)[1] == "agrees"
    assert findings.check_corner({**check, "a": {"e_n": 0.99}, "b": {"e_n": 0.8}, "expect": "<"}, rows, sweep)[1] == "agrees"
    assert findings.check_corner({**check, "a": {"e_n": 0.99}, "b": {"e_n": 0.8}, "expect": ">"}, rows, sweep)[1] == "differs"
    same = {"kind": "corner", "y": "nu", "a": {"e_n": 0.8}, "against": "centre", "expect": "="}
    assert findings.check_corner(same, rows, sweep)[1] == "agrees"
    assert findings.check_corner({**same, "a": {"e_n": 0.99}}, rows, sweep)[1] == "differs"
    assert findings.check_corner({**same, "a": {"e_n": 0.5}}, rows, sweep)[1] == "not yet run"


@pytest.mark.parametrize("corner_nu, status", [(0.1, EXPLAINED), (0.05, OPEN)])
def test_duct_corners_counts_the_reachable_part_of_a_corner_bin(tmp_path, corner_nu, status):
    """Bins 1 d wide: a centre reaches (1 - 0.5)^2 = 1/4 of a corner bin, so a whole-bin corner nu of 0.1
    is 0.4 where centres can be, as dense as a centre of 0.4 (EXPLAINED); 0.05 is 0.2 (OPEN). The plates
    point of the same sweep is left out."""
    assert inv_chapter5.corner_reach(1.0) == 0.25 and inv_chapter5.corner_reach(1.2) == pytest.approx((0.7 / 1.2) ** 2)
    pts = [({"geometry": g, "e_n": 0.8}, {"Q": 1.0}) for g in ("duct", "plates")]
    sweep = fake_sweep(tmp_path / inv_chapter5.MEAN_FIELDS, pts, ("geometry", "e_n"))
    square_fields(sweep / "geometry=duct_e_n=0.8" / "fields.csv",
                  lambda i, j: corner_nu if i in (0, 3) and j in (0, 3) else 0.4)
    res = inv_chapter5.duct_corners(tmp_path)
    assert res.status == status
    assert f"| 0.8 | 1 d | {corner_nu:.4g} ± 0.001 | 0.250 | {4 * corner_nu:.4g} ± 0.004 | 0.4 ± 0.001 |" in res.text
    assert inv_chapter5.duct_corners(tmp_path / "none").status == NOT_RUN


def label_sweep(root, configs, labels_of):
    """A sweep whose points have config.toml (the given values) and spectrum_labels.csv (time, label)."""
    keys = tuple(configs[0])
    sweep = fake_sweep(root, [(c, {"Q": 1.0}) for c in configs], keys)
    for c in configs:
        point = sweep / "_".join(f"{k}={c[k]:g}" for k in keys)
        (point / "config.toml").write_text(output.toml_text({"T0": 1.0, "W_d": 40.0, "e_n": 0.85, "beta_w": 0.6, **c}))
        with open(point / "spectrum_labels.csv", "w", newline="") as f:
            f.write("# granpois spectrum (synthetic)\n")
            w = csv.writer(f)
            w.writerow(["time", "label"])
            for t, lab in labels_of(c):
                w.writerow([t, lab])
    return sweep


def test_plates_timing_reads_first_times_against_t0(tmp_path):
    """T0 = 1 shows each label first at 3x the thesis' time, T0 = 100 at 1.2x: the table has both rows,
    T0 = 100 matches all five within a factor 2 (EXPLAINED); with only T0 = 1 it is OPEN."""
    assert inv_chapter5.plates_timing(tmp_path).status == NOT_RUN
    thesis = inv_chapter5.PLATES_TIMES
    factor = {1.0: 3.0, 100.0: 1.2}
    label_sweep(tmp_path / "ch5_plates_t0", [{"T0": 1.0}, {"T0": 100.0}],
                lambda c: [(factor[c["T0"]] * t + dt, lab) for lab, t in thesis.items() for dt in (0, 1, 2)])
    res = inv_chapter5.plates_timing(tmp_path)
    assert res.status == EXPLAINED and "T0 = 100, W/d = 40" in res.text
    first = inv_chapter5.first_times(inv_chapter5.label_times(tmp_path / "ch5_plates_t0" / "T0=1"), thesis)
    assert all(math.isclose(first[k], 3 * t) for k, t in thesis.items())
    assert "| T0 = 1, W/d = 40, e_n = 0.85 | 12 | 19 | 62 | 136 | 676 | 0 of 5 | all, in order; 3 |" in res.text
    (tmp_path / "ch5_plates_t0" / "T0=100" / "spectrum_labels.csv").unlink()
    assert inv_chapter5.plates_timing(tmp_path).status == OPEN


def test_duct_sign_names_the_sign_whose_sequence_matches(tmp_path):
    """beta_w = -0.6 shows square wave, plug and slug near the thesis' times, +0.6 only a late plug:
    EXPLAINED, naming -0.6; with both showing only the plug it is OPEN."""
    thesis = inv_chapter5.DUCT_TIMES
    seq = {-0.6: [(thesis[k], k) for k in ("square wave", "plug", "slug")], 0.6: [(90.0, "plug")]}
    label_sweep(tmp_path / "ch5_duct_square", [{"beta_w": 0.6}, {"beta_w": -0.6}], lambda c: seq[c["beta_w"]])
    res = inv_chapter5.duct_sign(tmp_path)
    assert res.status == EXPLAINED and "β_w = -0.6 reproduces more" in res.text
    seq[-0.6] = [(80.0, "plug")]
    label_sweep(tmp_path / "again" / "ch5_duct_square", [{"beta_w": 0.6}, {"beta_w": -0.6}], lambda c: seq[c["beta_w"]])
    assert inv_chapter5.duct_sign(tmp_path / "again").status == OPEN


def test_duct_sign_names_the_sign_with_the_whole_sequence_in_order(tmp_path):
    """beta_w = +0.6 shows all five labels in the thesis' order at 3x its times (plus an earlier stray
    plug frame), -0.6 the same but no slug: EXPLAINED, naming +0.6 with a delay of 3; the order and
    median delay helpers on their own."""
    thesis = inv_chapter5.DUCT_TIMES
    seq = {0.6: [(3 * t, k) for k, t in thesis.items()] + [(40.0, "plug")],
           -0.6: [(3 * t, k) for k, t in thesis.items() if k != "slug"]}
    label_sweep(tmp_path / "ch5_duct_square", [{"beta_w": 0.6}, {"beta_w": -0.6}], lambda c: seq[c["beta_w"]])
    res = inv_chapter5.duct_sign(tmp_path)
    assert res.status == EXPLAINED and "Only β_w = +0.6 shows the thesis' whole sequence" in res.text
    assert "every stage 3-3 × the thesis' snapshot time (median 3)" in res.text
    assert "| no; 3 |" in res.text  # -0.6: no slug
    first = {k: 3 * t for k, t in thesis.items()}
    assert inv_chapter5.in_order(first, thesis) and inv_chapter5.delay(first, thesis) == 3.0
    first["slug"] = 1.0  # the slug first seen before the plug
    assert not inv_chapter5.in_order(first, thesis)
    assert math.isnan(inv_chapter5.delay({k: math.nan for k in thesis}, thesis))


def test_run_times_sum_every_segment_of_a_point(tmp_path):
    """A point run, then extended (two finished lines; the run's wall time is cumulative, 3.5 s then 10 s),
    and a point of another chapter stopped once (2 s): 10 s over one point for ch4, 2 s for ch5, with the
    first and last line's times."""
    from granpois.thesis import report

    a = tmp_path / "ch4_slip" / "p0"
    b = tmp_path / "ch5_plates" / "p0"
    for d in (a, b):
        d.mkdir(parents=True)
    (a / "log.txt").write_text(
        "2026-12-19 01:00:00  granpois 0.1.0: channel N = 64, t = 0 -> 10\n"
        "2026-12-19 01:00:04  finished (t_end) at t = 10: 5 events, 1 pair and 1 wall collisions, 3.5 s wall\n"
        "2026-12-19 02:00:00  resuming from checkpoint.h5 at t = 10\n"
        "2026-12-19 02:00:07  finished (t_end) at t = 30: 9 events, 2 pair and 1 wall collisions, 10.0 s wall\n")
    (b / "log.txt").write_text("2026-12-19 03:00:00  stopped (SIGTERM) at t = 4: 1 events, 2.0 s wall\n")
    got = report.run_times(tmp_path)
    assert got["ch4"] == {"points": 1, "wall_s": 10.0, "first": "2026-12-19 01:00:04", "last": "2026-12-19 02:00:07"}
    assert got["ch5"]["wall_s"] == 2.0
    assert "chapter 4: 1 points, 0 min" in report.runs_text(tmp_path)


def test_report_lists_the_differing_findings_no_investigation_names(tmp_path, monkeypatch):
    """Two differing findings, one named by an investigation: the report links that one's row to the
    investigation's anchor, writes the investigation under it, and names the other under the counts;
    with both named it says every one links."""
    from granpois.thesis import registry, report
    from granpois.thesis.investigations import EXPLAINED, Investigation, Result

    def row(fid):
        return {"id": fid, "section": "3.2", "figure": "3.1", "parameters": "p", "claim": "c", "ours": "1",
                "points": "1/1", "verdict": "differs", "why": ""}

    results = [row("a"), row("b")]
    because = lambda runs: Result(EXPLAINED, "because")  # noqa: E731
    one = [Investigation("why-a", "Why a", ("a",), because)]
    monkeypatch.setattr(registry, "registry", lambda: one)
    text = report.report(results, tmp_path, tmp_path / "findings.toml")
    assert "Differing with no investigation: b." in text
    assert "Investigations: explained 1 (of 1)" in text
    assert "| differs | [investigated](#inv-why-a) |" in text
    assert '<a id="inv-why-a"></a>' in text and "because" in text
    both = one + [Investigation("why-b", "Why b", ("b",), because)]
    monkeypatch.setattr(registry, "registry", lambda: both)
    assert "Every differing finding links to its investigation." in report.report(results, tmp_path, tmp_path / "f")
