"""What the run directory's safeguards cost: checksums (fletcher32) and the state check.

`python -m bench.reliability` prints, for a developed run of each case, with and without checksums
(alternating rounds, the least of ROUNDS): the time to append frames to run.h5 and to read them back
through analysis.frames, run.h5's size, and a checkpoint's write and read time and size; then the
state check's time against a checkpoint write, and the run speed back to back with and without the
checks at a checkpoint every CHECK_DT. Numbers for docs/reliability.md.
"""

from __future__ import annotations

import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from granpois import integrity
from granpois.analysis import profiles
from granpois.analysis.frames import iter_frames, open_run
from granpois.config import from_dict
from granpois.io import FLUSH_BYTES, checkpoint, h5md
from granpois.io.checksums import FILTERS
from granpois.simulation import Run

CASES = {
    "2D channel, N = 10186": dict(geometry="channel", nu=0.1, W_d=200.0, L_W=2.0, e_n=0.9, frame_dt=1.0),
    "3D plates, N = 15470": dict(geometry="plates", nu=0.15, W_d=30.0, L_W=2.0, D_W=1.0, e_n=0.9, frame_dt=1.0),
}
FRAMES = 100
ROUNDS = 5
CHECK_DT = 50.0  # checkpoint spacing of the speed comparison and the check's share (checkpoint_dt's default)
SPEED_CASE = "2D channel, N = 10186"  # the back-to-back speed comparison (the 3D run is too long for it)


def _with_checksums(on: bool) -> None:
    FILTERS.clear()
    if on:
        FILTERS["fletcher32"] = True


def _frames_cost(keys: dict, on: bool, work: Path) -> tuple[float, float, int, float]:
    """(append s, read s, run.h5 bytes, bin s) for FRAMES frames of a developed run of `keys`, appended
    in batches of what the frame buffer holds (io.FLUSH_BYTES), read back through analysis.frames, and
    analysed by `granpois bin` (profiles.compute, window: every frame)."""
    _with_checksums(on)
    run_dir = work / f"frames-{on}"
    shutil.rmtree(run_dir, ignore_errors=True)
    run = Run.create(from_dict({**keys, "t_end": 10.0}), run_dir)
    run.advance(t_end=5.0, quiet=True)
    s = run.system
    r, image = s.positions_at(s.t)
    particles = {"position": r, "velocity": s.velocities_at(s.t), "image": image.astype(np.int32)}
    observables = run.observables(s.t)
    frames = [(k, s.t + k, particles, observables) for k in range(1, FRAMES + 1)]
    batch = max(1, FLUSH_BYTES // sum(a.nbytes for a in particles.values()))
    tick = time.perf_counter()
    for start in range(0, FRAMES, batch):
        h5md.append_frames(run_dir / "run.h5", frames[start:start + batch])
    append = time.perf_counter() - tick
    info = open_run(run_dir)
    tick = time.perf_counter()
    for _ in iter_frames(info, 0, info.n_frames):
        pass
    read = time.perf_counter() - tick
    size = (run_dir / "run.h5").stat().st_size
    tick = time.perf_counter()
    profiles.compute(run_dir, profiles.BinOptions(t_from=0.0, block=10))
    analysis = time.perf_counter() - tick
    run.close()
    return append, read, size, analysis


def _checkpoint_cost(keys: dict, on: bool, work: Path) -> tuple[float, float, int]:
    _with_checksums(on)
    run_dir = work / f"ckpt-{on}"
    shutil.rmtree(run_dir, ignore_errors=True)
    run = Run.create(from_dict({**keys, "t_end": 10.0}), run_dir)
    run.advance(t_end=5.0, quiet=True)
    tick = time.perf_counter()
    checkpoint.write(run_dir, run.system, run.driver, run.config.to_toml())
    write = time.perf_counter() - tick
    tick = time.perf_counter()
    checkpoint.load(run_dir)
    read = time.perf_counter() - tick
    run.close()
    return write, read, (run_dir / "checkpoint.h5").stat().st_size


def _speed(keys: dict, checks: bool, work: Path, t_run: float) -> float:
    """Events per CPU second (the machine is shared: CPU time drifts less than wall time) of a run from t = 5 to 5 + t_run with a checkpoint every CHECK_DT."""
    _with_checksums(True)
    real = integrity.check
    if not checks:
        integrity.check = lambda system: None
    try:
        run_dir = work / f"speed-{checks}"
        shutil.rmtree(run_dir, ignore_errors=True)
        run = Run.create(from_dict({**keys, "t_end": 5.0 + t_run, "checkpoint_dt": CHECK_DT, "frame_dt": 10.0}),
                         run_dir)
        run.advance(t_end=5.0, quiet=True)
        events = int(run.system.counts[0])
        tick = time.process_time()
        run.advance(quiet=True)
        rate = (int(run.system.counts[0]) - events) / (time.process_time() - tick)
        run.close()
        return rate
    finally:
        integrity.check = real


def main() -> None:
    work = Path(tempfile.mkdtemp(prefix="granpois-reliability-"))
    try:
        for name, keys in CASES.items():
            print(f"## {name}")
            for label, cost in (("frames", _frames_cost), ("checkpoint", _checkpoint_cost)):
                best = {on: [min(v) for v in zip(*(cost(keys, on, work) for _ in range(ROUNDS)))] for on in (False, True)}
                (w0, r0, s0, *a0), (w1, r1, s1, *a1) = best[False], best[True]
                print(f"{label}: write {w0 * 1e3:.1f} -> {w1 * 1e3:.1f} ms ({w1 / w0:.3f}x), read {r0 * 1e3:.1f} -> "
                      f"{r1 * 1e3:.1f} ms ({r1 / r0:.3f}x), size {s0} -> {s1} B ({s1 / s0:.5f}x)"
                      + (f", bin {a0[0] * 1e3:.0f} -> {a1[0] * 1e3:.0f} ms ({a1[0] / a0[0]:.3f}x)" if a0 else ""))
            run = Run.create(from_dict({**keys, "t_end": 10.0}), work / "check", force=True)
            run.advance(t_end=5.0, quiet=True)
            tick = time.perf_counter()
            for _ in range(10):
                integrity.check(run.system)
            check_s = (time.perf_counter() - tick) / 10
            tick = time.perf_counter()
            run._checkpoint()
            whole = time.perf_counter() - tick
            events = int(run.system.counts[0])
            tick = time.process_time()
            run.extend_to(5.0 + CHECK_DT)
            run.advance(quiet=True)  # (its end writes one more checkpoint)
            interval = time.process_time() - tick - whole
            print(f"state check {check_s * 1e3:.2f} ms ({check_s / run.system.n * 1e9:.0f} ns per particle); "
                  f"a whole checkpoint (check included) {whole * 1e3:.1f} ms; {CHECK_DT:g} time units of the run "
                  f"{interval:.2f} CPU s ({int(run.system.counts[0]) - events} events): the check adds "
                  f"{check_s / interval * 100:.2f} % at a checkpoint every {CHECK_DT:g}")
            run.close()
            if name != SPEED_CASE:
                continue
            t_run = 2 * CHECK_DT
            rates = {True: [], False: []}
            for k in range(ROUNDS):  # back to back, the order alternating (ABBA...)
                for checks in ((False, True) if k % 2 == 0 else (True, False)):
                    rates[checks].append(_speed(keys, checks, work, t_run))
            off, on = max(rates[False]), max(rates[True])
            ratios = sorted(a / b for a, b in zip(rates[True], rates[False]))
            print(f"run speed, checkpoint every {CHECK_DT:g}: best {off:.4g} events per CPU s without the checks, "
                  f"{on:.4g} with ({on / off:.3f}x); median of the back-to-back ratios {statistics.median(ratios):.3f} "
                  f"({', '.join(f'{r:.3f}' for r in ratios)})")
    finally:
        _with_checksums(True)
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
