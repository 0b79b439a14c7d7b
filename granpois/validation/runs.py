"""Whole runs through a run directory: the thesis validation case settles; co-moving and lab frames agree."""

from __future__ import annotations

import math
import time

import numpy as np

from .core import Check, check


THESIS_CASE = "configs/validation_2d.toml"
# E(t) of this dense flow still creeps up by ~1 % after its relaxation (t ~ 50) and fluctuates on
# scales of 10-20 time units: to the config's t = 200, 10 blocks of ~15 time units under-state the
# error, and the halves' test failed for seeds 2 and 3 (drift 2.9 +- 0.7, 6.4 +- 0.9); to t = 600
# seeds 1-3 all settle before mid-run and pass (drift -2.3 +- 1.7, 0.6 +- 0.9, -0.4 +- 0.8).
THESIS_T_END = 600.0


@check(quick=True)
def check_thesis_validation_case() -> Check:
    """Thesis §2.6: E(t) of the nu = 0.565, N = 900 channel reaches a steady state; its value and when."""
    import tempfile
    from pathlib import Path

    from ..analysis import profiles
    from ..analysis.frames import open_run
    from ..config import load
    from ..simulation import Run

    config = load(Path(__file__).resolve().parents[2] / THESIS_CASE, [f"t_end={THESIS_T_END}"])
    with tempfile.TemporaryDirectory(prefix="granpois-validate-") as tmp:
        Run.create(config, Path(tmp) / "run").advance(quiet=True)
        run = open_run(Path(tmp) / "run")
        t, E = profiles.read_energy(run)
    i0, rule = profiles.detect_transient(t, E)
    steady = E[i0:]
    means = np.array([b.mean() for b in np.array_split(steady, 10)])  # 10 blocks: errors from their spread
    err = float(means.std(ddof=1) / math.sqrt(len(means)))
    drift = float(means[5:].mean() - means[:5].mean())
    drift_err = float(math.hypot(means[:5].std(ddof=1) / math.sqrt(5), means[5:].std(ddof=1) / math.sqrt(5)))
    steady_ok = i0 < len(E) // 2
    return Check("thesis_validation_case", f"thesis §2.6 ({THESIS_CASE}): 2D channel nu = 0.565, e_n = 0.99, "
                 f"beta_w = -0.9, W = 31 d, L/W = 1.3, N = {run.n}", f"t = 0 .. {t[-1]:g}, E(0) = {E[0]:.4g}; "
                 f"steady from t = {t[i0]:.4g}: E = {steady.mean():.5g} +- {err:.2g} ({rule}); measured: the "
                 "change of E between the halves of the steady window", drift if steady_ok else math.inf,
                 drift_err, 0.0, 3 * drift_err,
                 "no published number to compare with (the thesis matched a curve of Alam & Chikkadi 2010 to "
                 "0.1 %, which we do not have): E(t) must settle before half the run, and the means of the two "
                 "halves of the steady window must agree within 3 standard errors; run to "
                 f"t = {THESIS_T_END:g}, not the config's t = 200, since E(t) fluctuates on scales of "
                 "10-20 time units").judge()


FRAME_CASE = "configs/demo.toml"
FRAME_RUN = dict(t_end=3000.0, frame_dt=2.0)
FRAME_FROM = 300.0


@check(quick=True)
def check_comoving_frame_statistics() -> Check:
    """The co-moving frame against the lab frame over a long driven run: Q, U_0, T_0 the same."""
    import tempfile
    from pathlib import Path

    from ..analysis import profiles
    from ..config import load
    from ..simulation import Run

    config = load(Path(__file__).resolve().parents[2] / FRAME_CASE).replace(**FRAME_RUN)
    out, cpu = {}, {}
    with tempfile.TemporaryDirectory(prefix="granpois-validate-") as tmp:
        for frame in ("lab", "comoving"):
            tick = time.process_time()
            Run.create(config.replace(reference_frame=frame), Path(tmp) / frame).advance(quiet=True)
            cpu[frame] = time.process_time() - tick
            r = profiles.compute(Path(tmp) / frame, profiles.BinOptions(t_from=FRAME_FROM))
            out[frame] = {k: (r.whole[k], r.whole_err[k]) for k in ("Q", "U_0", "T_0")}
    z = {k: (out["comoving"][k][0] - out["lab"][k][0]) / math.hypot(out["comoving"][k][1], out["lab"][k][1])
         for k in out["lab"]}
    worst = max(z, key=lambda k: abs(z[k]))
    table = "; ".join(f"{k}: {out['lab'][k][0]:.4g} +- {out['lab'][k][1]:.2g} (lab) vs {out['comoving'][k][0]:.4g} "
                      f"+- {out['comoving'][k][1]:.2g} (comoving)" for k in out["lab"])
    return Check("comoving_frame_statistics", f"{FRAME_CASE} (2D channel, nu = 0.1, e_n = 0.9, beta_w = -0.5, "
                 f"N = {config.n_particles}), run twice: reference_frame = lab and comoving",
                 f"t = 0 .. {FRAME_RUN['t_end']:g}, binned from t = {FRAME_FROM:g}; {table}; CPU {cpu['lab']:.1f} s "
                 f"(lab) vs {cpu['comoving']:.1f} s (comoving); measured: the largest difference in combined "
                 f"standard errors ({worst})", z[worst], 1.0, 0.0, 3.0,
                 "the two frames are the same dynamics (Galilean invariance; tests/test_frame.py checks it event "
                 "by event over short runs), so over a long run, where round-off has made the trajectories "
                 "independent, the steady-state profiles must agree within 3 combined standard errors").judge()
