"""Sweeps: expansion of a [sweep] table, point names, idempotence, changed sweeps, the generated Makefile
run with make -j2 (interrupted and continued, finished and left alone), failures, status and collect.

Points are tiny (a 2D channel of 10-30 disks, t_end = 5) and take a fraction of a second each once
numba's cache is warm; the interrupted sweep runs two points of a few seconds.
"""

import csv
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from granpois import sweep as sw
from granpois.cli import main
from granpois.errors import ConfigError, RunDirError
from granpois.io.lock import DirLock

pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="needs make")

TINY = """geometry = "channel"
nu = 0.1
W_d = 10.0
L_W = 1.0
t_end = 5.0
frame_dt = 1.0
"""


def write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def make(sweep_dir, *args, timeout=120):
    return subprocess.run(["make", "-j2", "-C", str(sweep_dir), *args], capture_output=True, text=True,
                          timeout=timeout)


def granpois(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "granpois", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


def final_state(run_dir):
    with h5py.File(Path(run_dir) / "checkpoint.h5", "r") as f:
        return {name: f["state"][name][()] for name in f["state"]}, dict(f["driver"].attrs)


def assert_same_state(a, b):
    (sa, da), (sb, db) = final_state(a), final_state(b)
    np.testing.assert_array_equal(sa["P"], sb["P"])  # bitwise: positions, velocities, local times
    np.testing.assert_array_equal(sa["acc"], sb["acc"])
    np.testing.assert_array_equal(sa["counts"], sb["counts"])
    assert da["finished"] == db["finished"] == 1


# --- expansion -----------------------------------------------------------------------------------------
def test_points_are_the_product_in_table_order_named_by_their_values(tmp_path):
    path = write(tmp_path, TINY + '[sweep]\ne_n = [0.9, 0.99]\nbeta_w = [-0.5, 0.5]\n')
    spec = sw.read(path)
    assert [p.name for p in spec.points] == ["e_n=0.9_beta_w=-0.5", "e_n=0.9_beta_w=0.5",
                                            "e_n=0.99_beta_w=-0.5", "e_n=0.99_beta_w=0.5"]
    assert [p.config.e_n for p in spec.points] == [0.9, 0.9, 0.99, 0.99]  # last axis fastest
    assert all(p.config.W_d == 10.0 and p.config.t_end == 5.0 for p in spec.points)  # base keys everywhere
    assert spec.analyses == {"bin": ""}


def test_zip_groups_vary_keys_together(tmp_path):
    path = write(tmp_path, TINY + '[sweep]\nbeta_w = [0.0]\n[sweep.zip]\nW_d = [10.0, 20.0]\nL_W = [2.0, 1.0]\n')
    spec = sw.read(path)
    assert [p.name for p in spec.points] == ["beta_w=0_W_d=10_L_W=2", "beta_w=0_W_d=20_L_W=1"]
    assert [p.config.box[0] for p in spec.points] == [20.0, 20.0]  # L = L_W W held fixed


@pytest.mark.parametrize("spec, values", [
    ("{ start = 0.9, stop = 0.99, num = 4 }", [0.9, 0.93, 0.96, 0.99]),
    ("{ start = 0.1, stop = 0.3, step = 0.1 }", [0.1, 0.2, 0.3]),  # stop included, no 0.30000000000000004
    ("{ start = 0.01, stop = 1.0, num = 3, log = true }", [0.01, 0.1, 1.0]),
    ("[0.5]", [0.5]),
])
def test_ranges(tmp_path, spec, values):
    points = sw.read(write(tmp_path, TINY + f"[sweep]\ne_n = {spec}\n")).points
    assert [p.config.e_n for p in points] == values


def test_integer_ranges_and_names(tmp_path):
    points = sw.read(write(tmp_path, TINY + "[sweep]\nseed = { start = 1, stop = 3, step = 1 }\n")).points
    assert [p.name for p in points] == ["seed=1", "seed=2", "seed=3"]


@pytest.mark.parametrize("value, text", [
    (0.9, "0.9"), (0.99, "0.99"), (-0.5, "-0.5"), (0.0, "0"), (-0.0, "0"), (10.0, "10"), (1e-9, "1e-09"),
    (0.1 + 0.2, "0.30000000000000004"), (12, "12"), ("duct", "duct"),
])
def test_names_are_the_shortest_text_of_each_value(value, text):
    assert sw.format_value(value) == text


def test_adding_values_never_renames_existing_points(tmp_path):
    out = tmp_path / "sw"
    sw.expand(sw.read(write(tmp_path, TINY + "[sweep]\ne_n = [0.9, 0.99]\n")), out)
    more = sw.expand(sw.read(write(tmp_path, TINY + "[sweep]\ne_n = [0.9, 0.99, 0.995]\n", "m.toml")), out)
    assert more.unchanged == ["e_n=0.9", "e_n=0.99"] and more.created == ["e_n=0.995"]


@pytest.mark.parametrize("table, message", [
    ("[sweep]\nfoo = [1, 2]\n", "unknown key 'foo' in [sweep]"),
    ("[sweep]\ne_n = 0.9\n", "give a list of values or a range"),
    ("[sweep]\ne_n = []\n", "at least one value"),
    ("[sweep]\ne_n = [0.9, 0.9]\n", "same point"),
    ("[sweep]\ne_n = [0.9, 1.5]\n", "e_n = 1.5: allowed range [0, 1]"),
    ("[sweep]\ne_n = { start = 0.9, stop = 0.99 }\n", "exactly one of step or num"),
    ("[sweep.zip]\nW_d = [10.0, 20.0]\nL_W = [1.0]\n", "different lengths"),
    ("[sweep]\ne_n = [0.9]\n[sweep.zip]\ne_n = [0.8]\n", "sets 'e_n' twice"),
    ("[sweep]\ne_n = [0.9]\n[sweep.analyses]\nplot = true\n", "allowed: bin, spectrum, vdf"),
    ("[sweep]\ne_n = [0.9]\n[sweep.analyses]\nbin = false\n", "bin always runs"),
    ("", "no [sweep] table"),
])
def test_bad_sweep_tables_are_config_errors(tmp_path, table, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("(", r"\(")):
        sw.read(write(tmp_path, TINY + table))


def test_set_overrides_base_keys_but_not_swept_ones(tmp_path):
    path = write(tmp_path, TINY + "[sweep]\ne_n = [0.9]\n")
    assert sw.read(path, ["nu=0.05"]).points[0].config.nu == 0.05
    with pytest.raises(ConfigError, match="e_n is swept"):
        sw.read(path, ["e_n=0.5"])


def test_granpois_run_refuses_a_sweep_config(tmp_path):
    path = write(tmp_path, TINY + "e_n = 0.7\n[sweep]\ne_n = [0.9]\n")
    result = CliRunner().invoke(main, ["run", str(path), "--out", str(tmp_path / "r"), "-q"])
    assert result.exit_code == 2, result.output
    assert f"this is a sweep config: granpois sweep {path}" in result.output
    assert not (tmp_path / "r").exists()
    (tmp_path / "t.toml").write_text(TINY + "[walls]\ne_w = 1.0\n")  # other tables are still errors
    result = CliRunner().invoke(main, ["run", str(tmp_path / "t.toml"), "--out", str(tmp_path / "r2")])
    assert result.exit_code == 2 and "table [walls] not allowed" in result.output


def test_expansion_writes_points_index_and_makefile_and_is_idempotent(tmp_path):
    path = write(tmp_path, TINY + "[sweep]\ne_n = [0.9, 0.99]\n")
    out = tmp_path / "sw"
    result = sw.expand(sw.read(path), out)
    assert result.created == ["e_n=0.9", "e_n=0.99"] and not result.unchanged
    with open(out / "index.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["index"], r["name"], r["e_n"]) for r in rows] == [("0", "e_n=0.9", "0.9"), ("1", "e_n=0.99", "0.99")]
    assert (out / "e_n=0.9" / "config.toml").read_text() == sw.read(path).points[0].config.to_toml()
    assert "p0:\n\t@$(GRANPOIS) sweep-point e_n=0.9" in (out / "Makefile").read_text()
    stamps = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}

    again = sw.expand(sw.read(path), out)  # idempotent: nothing created, nothing rewritten
    assert not again.created and again.unchanged == ["e_n=0.9", "e_n=0.99"] and not again.files_written
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()} == stamps


def test_a_changed_sweep_that_reuses_a_directory_is_an_error_and_writes_nothing(tmp_path):
    out = tmp_path / "sw"
    sw.expand(sw.read(write(tmp_path, TINY + "[sweep]\ne_n = [0.9, 0.99]\n")), out)
    before = sorted(p.name for p in out.iterdir())
    changed = write(tmp_path, TINY.replace("nu = 0.1", "nu = 0.05") + "[sweep]\ne_n = [0.9, 0.95, 0.99]\n", "c.toml")
    with pytest.raises(ConfigError, match=r"e_n=0.9: already holds a point with other parameters: nu = 0.1 there, "
                                          r"0.05 in the sweep"):
        sw.expand(sw.read(changed), out)
    assert sorted(p.name for p in out.iterdir()) == before  # the new point e_n=0.95 was not created
    # adding points is fine; so is a longer run with --extend, but not a shorter one
    added = sw.expand(sw.read(write(tmp_path, TINY + "[sweep]\ne_n = [0.9, 0.95, 0.99]\n", "a.toml")), out)
    assert added.created == ["e_n=0.95"]
    longer = write(tmp_path, TINY.replace("t_end = 5.0", "t_end = 8.0") + "[sweep]\ne_n = [0.9]\n", "l.toml")
    with pytest.raises(ConfigError, match="t_end = 5.0 there, 8.0 in the sweep.*--extend"):
        sw.expand(sw.read(longer), out)
    assert sw.expand(sw.read(longer), out, extend=True).extended == ["e_n=0.9"]
    shorter = write(tmp_path, TINY.replace("t_end = 5.0", "t_end = 2.0") + "[sweep]\ne_n = [0.9]\n", "sh.toml")
    with pytest.raises(ConfigError, match="t_end = 8.0 there, 2.0"):
        sw.expand(sw.read(shorter), out, extend=True)


def test_expansion_refuses_a_directory_that_is_not_a_sweep(tmp_path):
    path = write(tmp_path, TINY + "[sweep]\ne_n = [0.9]\n")
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "notes.txt").write_text("mine")
    with pytest.raises(RunDirError, match="not a sweep directory"):
        sw.expand(sw.read(path), tmp_path / "busy")


def test_cli_sweep_dry_run_and_slurm_script(tmp_path):
    path = write(tmp_path, TINY + '[sweep]\ne_n = [0.9, 0.99]\nbeta_w = [-0.5, 0.5]\n'
                              '[sweep.slurm]\ntime = "00:30:00"\n')
    out = tmp_path / "sw"
    r = CliRunner().invoke(main, ["sweep", str(path), "--out", str(out), "--dry-run"])
    assert r.exit_code == 0, r.output
    assert "p3\te_n=0.99_beta_w=0.5\tnew" in r.output and not out.exists()
    r = CliRunner().invoke(main, ["sweep", str(path), "--out", str(out), "--slurm", "--limit", "2",
                                  "--signal-lead", "120", "--partition", "short", "--account", "thesis"])
    assert r.exit_code == 0, r.output
    text = (out / "sweep.sbatch").read_text()
    for line in ("#SBATCH --array=0-3%2", "#SBATCH --time=00:30:00", "#SBATCH --signal=B:USR1@120",
                 "#SBATCH --requeue", "#SBATCH --open-mode=append", "#SBATCH --partition=short",
                 "#SBATCH --account=thesis", f"#SBATCH --output={out.resolve()}/slurm/%x_%A_%a.out"):
        assert line in text, line
    assert "POINTS=(\n  e_n=0.9_beta_w=-0.5\n  e_n=0.9_beta_w=0.5\n  e_n=0.99_beta_w=-0.5\n" in text
    bad = CliRunner().invoke(main, ["sweep", str(path), "--out", str(out), "--slurm", "--signal-lead", "4000"])
    assert bad.exit_code == 2 and "shorter than the time limit" in bad.output


def test_the_job_script_runs_its_task_outside_slurm(tmp_path):
    """Task index -> point: SLURM_ARRAY_TASK_ID=1 runs point 1 (and only it)."""
    out = tmp_path / "sw"
    assert CliRunner().invoke(main, ["sweep", str(write(tmp_path, TINY + "[sweep]\ne_n = [0.9, 0.99]\n")),
                                     "--out", str(out), "--slurm"]).exit_code == 0
    env = {**os.environ, "SLURM_ARRAY_TASK_ID": "1", "SLURM_JOB_ID": "7"}
    r = subprocess.run(["bash", str(out / "sweep.sbatch")], env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "task 1 (job 7, restart 0)" in r.stdout and "exit code 0" in r.stdout
    assert sw.read_state(out / "e_n=0.99")["state"] == "done" and not (out / "e_n=0.9" / "run.h5").exists()
    env["SLURM_ARRAY_TASK_ID"] = "2"
    assert subprocess.run(["bash", str(out / "sweep.sbatch")], env=env, capture_output=True).returncode == 2


# --- running: make, status, collect -------------------------------------------------------------------
def test_make_runs_every_point_then_does_nothing(tmp_path):
    path = write(tmp_path, TINY + "[sweep]\ne_n = [0.9, 0.99]\nbeta_w = [-0.5, 0.5]\n"
                              "[sweep.analyses]\nbin = \"--bins 5\"\nspectrum = true\n")
    out = tmp_path / "sw"
    sw.expand(sw.read(path), out)
    assert {s.state for s in sw.status(out)} == {"pending"}
    r = make(out)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "[e_n=0.9_beta_w=-0.5] done (t = 5)" in r.stderr  # lines are prefixed by the point
    points = [p for p in out.iterdir() if (p / "config.toml").exists()]
    for p in points:
        assert {"run.h5", "checkpoint.h5", "summary.toml", "fields.csv", "spectrum_summary.toml"} <= {
            f.name for f in p.iterdir()}
        assert sw.read_state(p)["state"] == "done"
    assert [(s.name, s.state, s.detail) for s in sw.status(out)][0] == ("e_n=0.9_beta_w=-0.5", "done", "t = 5")

    with open(out / "collect.csv") as f:
        assert f.readline().startswith("# granpois collect")
        rows = list(csv.DictReader(f))
    assert [r["name"] for r in rows] == ["e_n=0.9_beta_w=-0.5", "e_n=0.9_beta_w=0.5", "e_n=0.99_beta_w=-0.5",
                                         "e_n=0.99_beta_w=0.5"]
    assert all(r["state"] == "done" and float(r["Q"]) > 0 and float(r["Kn_enskog_mean"]) > 0 for r in rows)
    assert {"Q_err", "y_walls.U_w", "y_low.T_w", "window.t_from"} <= set(rows[0])

    stamps = {f: f.stat().st_mtime_ns for p in points for f in p.iterdir() if f.name != ".lock"}
    r = make(out)  # finished: nothing is run or rewritten
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stderr.count("nothing to do") == 4
    assert {f: f.stat().st_mtime_ns for f in stamps} == stamps

    r = granpois("collect", out, "--columns", "Q,Q_err,Kn_enskog_mean", "--out", tmp_path / "q.csv")
    assert r.returncode == 0, r.stderr
    lines = (tmp_path / "q.csv").read_text().splitlines()
    assert lines[1] == "index,name,e_n,beta_w,state,Q,Q_err,Kn_enskog_mean" and len(lines) == 6
    r = granpois("status", out)
    assert r.returncode == 0 and r.stdout.count(" done ") == 4 and "4 done" in r.stderr


def test_top_level_make_sweep_target_delegates(tmp_path):
    out = tmp_path / "sw"
    sw.expand(sw.read(write(tmp_path, TINY + "[sweep]\ne_n = [0.9]\n")), out)
    repo = Path(__file__).resolve().parents[1]
    keep = ["-o", ".venv/.installed"]  # the repository's environment as it is: no reinstall
    r = subprocess.run(["make", "-s", "-C", str(repo), *keep, "sweep", f"SWEEP={out}"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert sw.read_state(out / "e_n=0.9")["state"] == "done"
    r = subprocess.run(["make", "-s", "-C", str(repo), *keep, "sweep"], capture_output=True, text=True)
    assert r.returncode != 0 and "usage: make -j2 sweep SWEEP=runs/NAME" in r.stderr


def test_an_interrupted_sweep_continues_where_it_stopped(tmp_path):
    """Ctrl-C on `make -j2` (SIGINT to the process group) checkpoints both running points; the next make
    resumes them, and they end bitwise where runs never interrupted end."""
    t_end = 6000  # long enough that both points are still running when they are caught (~3 s each)
    base = TINY.replace("W_d = 10.0", "W_d = 30.0").replace("t_end = 5.0", f"t_end = {t_end}").replace(
        "frame_dt = 1.0", "frame_dt = 5.0\ncheckpoint_dt = 100.0")
    path = write(tmp_path, base + "[sweep]\ne_n = [0.9, 0.95]\n")
    out = tmp_path / "sw"
    sw.expand(sw.read(path), out)
    names = ["e_n=0.9", "e_n=0.95"]
    proc = subprocess.Popen(["make", "-j2", "-C", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # both engines are advancing (past frame 0)
        logs = [(out / n / "log.txt").read_text() if (out / n / "log.txt").exists() else "" for n in names]
        if all(f"t = 0 -> {t_end}" in text for text in logs):
            break
        time.sleep(0.1)
    time.sleep(0.5)
    running = [s for s in sw.status(out) if s.state == "running"]
    assert len(running) == 2, [(s.name, s.state, s.detail) for s in sw.status(out)]
    os.killpg(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode != 0
    deadline = time.monotonic() + 30  # make may exit before its children have written their checkpoints
    while any(sw.is_locked(out / n) for n in names) and time.monotonic() < deadline:
        time.sleep(0.1)
    rows = sw.status(out)
    assert [s.state for s in rows] == ["checkpointed", "checkpointed"], stderr
    assert all(0 < s.t < t_end and "SIGINT during run" in s.detail for s in rows)
    assert "interrupted (SIGINT)" in stderr
    # a runner killed outright leaves 'running' in point.toml, but nobody holds the lock any more
    sw.write_state(out / names[0], {**sw.read_state(out / names[0]), "state": "running"})
    assert "process is gone" in sw.status(out)[0].detail

    r = make(out)
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stderr.count("resuming from checkpoint.h5") == 2
    assert [s.state for s in sw.status(out)] == ["done", "done"]
    for name in names:  # the same final state as a direct, uninterrupted run
        direct = tmp_path / ("direct_" + name)
        r = granpois("run", out / name / "config.toml", "--out", direct, "-q")
        assert r.returncode == 0, r.stderr
        assert_same_state(out / name, direct)


def test_an_extended_sweep_runs_its_points_on(tmp_path):
    out = tmp_path / "sw"
    sw.expand(sw.read(write(tmp_path, TINY + "[sweep]\ne_n = [0.9]\n")), out)
    assert make(out).returncode == 0
    longer = write(tmp_path, TINY.replace("t_end = 5.0", "t_end = 9.0") + "[sweep]\ne_n = [0.9]\n", "l.toml")
    r = granpois("sweep", longer, "--out", out, "--extend")
    assert r.returncode == 0 and "1 extended" in r.stderr, r.stderr
    r = make(out)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "resuming from checkpoint.h5 at t = 5" in r.stderr
    assert [(s.state, s.t) for s in sw.status(out)] == [("done", 9.0)]
    r = granpois("run", out / "e_n=0.9" / "config.toml", "--out", tmp_path / "direct", "-q")
    assert r.returncode == 0, r.stderr
    assert_same_state(out / "e_n=0.9", tmp_path / "direct")


def test_failures_are_recorded_with_their_reason(tmp_path):
    """A collapsing point fails (exit 1) and is not rerun; a bad analysis option fails that step only and
    is retried once the sweep is fixed; the other points finish (make -k)."""
    dense = ('geometry = "channel"\nnu = 0.5\nW_d = 10.0\nL_W = 2.0\ne_w = 0.9\nbeta_w = 0.5\nt_c = 0.0\n'
             't_end = 5.0\nframe_dt = 1.0\n')
    out = tmp_path / "sw"
    sw.expand(sw.read(write(tmp_path, dense + "[sweep]\ne_n = [0.1, 0.9]\n")), out)
    r = subprocess.run(["make", "-k", "-j2", "-C", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode != 0
    state = {s.name: s for s in sw.status(out)}
    assert state["e_n=0.1"].state == "failed" and "inelastic collapse" in state["e_n=0.1"].detail
    assert state["e_n=0.1"].detail.startswith("exit 1 in run:")
    assert state["e_n=0.9"].state == "done"
    r = granpois("sweep-point", out / "e_n=0.1")
    assert r.returncode == 1 and "not run again" in r.stderr
    r = granpois("collect", out)
    assert r.returncode == 0 and "1 without a summary" in r.stdout
    rows = list(csv.DictReader(line for line in open(out / "collect.csv") if not line.startswith("#")))
    assert [(row["name"], row["state"], bool(row["Q"])) for row in rows] == [("e_n=0.1", "failed", False),
                                                                             ("e_n=0.9", "done", True)]

    bad = write(tmp_path, TINY + "[sweep]\ne_n = [0.9]\n[sweep.analyses]\nbin = \"--from 100\"\n", "b.toml")
    out2 = tmp_path / "sw2"
    sw.expand(sw.read(bad), out2)
    r = make(out2)
    assert r.returncode != 0
    (s,) = sw.status(out2)
    assert s.state == "failed" and s.detail.startswith("exit 2 in bin: granpois bin: --from"), s.detail
    sw.expand(sw.read(write(tmp_path, TINY + "[sweep]\ne_n = [0.9]\n", "g.toml")), out2)  # analyses fixed
    r = make(out2)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "granpois 0.1.0" not in r.stderr  # the run was done: only bin ran again
    assert [s.state for s in sw.status(out2)] == ["done"]


def test_a_collapsing_point_fails_alone_and_make_ends_with_one_summary_line(tmp_path):
    """Plain `make -j2` (no -k): the point with e_n = 0, t_c = 0 collapses and is recorded as failed, the
    other two run to their end, and make exits non-zero after one line counting done, failed (with the
    reason) and pending points."""
    out = tmp_path / "sw"
    base = TINY + "t_c = 0.0\n[sweep]\ne_n = [0.0, 0.9, 0.95]\n"
    sw.expand(sw.read(write(tmp_path, base)), out)
    r = make(out)
    assert r.returncode != 0
    states = {s.name: s for s in sw.status(out)}
    assert [states[n].state for n in ("e_n=0", "e_n=0.9", "e_n=0.95")] == ["failed", "done", "done"]
    assert "inelastic collapse" in states["e_n=0"].detail
    summary = [line for line in r.stderr.splitlines() if " points: " in line]
    assert len(summary) == 1, r.stderr
    assert summary[0].startswith(f"{out}: 3 points: 2 done, 1 failed (e_n=0: exit 1 in run: inelastic collapse at t = ")
    assert summary[0].endswith("), 0 pending")
    rows = list(csv.DictReader(line for line in open(out / "collect.csv") if not line.startswith("#")))
    assert [(row["name"], row["state"], bool(row["Q"])) for row in rows] == [
        ("e_n=0", "failed", False), ("e_n=0.9", "done", True), ("e_n=0.95", "done", True)]
    r = granpois("status", out, "--summary")
    assert r.returncode == 1 and r.stdout == "" and r.stderr.strip() == summary[0]


def test_one_process_per_point(tmp_path):
    out = tmp_path / "sw"
    sw.expand(sw.read(write(tmp_path, TINY + "[sweep]\ne_n = [0.9]\n")), out)
    lock = DirLock(out / "e_n=0.9").acquire()
    try:
        assert sw.status(out)[0].state == "running"
        r = granpois("sweep-point", out / "e_n=0.9")
        assert r.returncode == 75 and "another process is working on this point" in r.stderr
    finally:
        lock.release()
    assert granpois("sweep-point", out / "e_n=0.9").returncode == 0
