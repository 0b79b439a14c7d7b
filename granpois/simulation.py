"""The run driver: create or resume a run directory and advance it, writing frames and checkpoints.

The engine is called in chunks of about CHUNK_WALL_S wall seconds, so progress, SIGTERM and Ctrl-C
are handled between chunks. Stops: t_end, the pair-collision target, an engine error, or a signal
(which checkpoints first and raises `Interrupted`). Frame k is the state projected to k*frame_dt;
checkpoint j happens at j*checkpoint_dt and every checkpoint_wall_s seconds of wall time.
Every checkpoint's state is checked first (integrity.py); a state that fails, or a simulation time
that stops advancing (`Stall`), stops the run with EngineError and is never saved. A Run holds its
directory's lock (io.lock) for its life: one writer per run directory. Before allocating, the
memory a run needs is estimated and refused above what the machine has (resources.py).
"""

from __future__ import annotations

import math
import signal
import sys
import time
import weakref
from pathlib import Path

import numpy as np

from . import __version__
from .config import Config
from .config import load as load_config
from .engine import codes
from .io import STRESS_OBSERVABLE
from .errors import Interrupted  # noqa: F401 - part of this API
from .errors import EXIT_INTERRUPTED, ConfigError, EngineError, GranpoisError, RunDirError
from .io.files import atomic_write_text
from .progress import Progress, append_log
from .resources import estimate, refuse_or_warn

CHUNK_WALL_S = 0.25
COMPILE_NOTE = "compiling the engine (first run after install or an engine change, ~1-2 min)"
# config keys a resume may find changed in config.toml: the run's end (`resume --until`, a sweep's
# --extend) and limits; any other change would continue the run as another one (or off its frame grid)
RESUME_MAY_CHANGE = ("t_end", "collisions_per_particle", "checkpoint_wall_s", "max_memory_gb")
STALL_EVENTS_MIN = 10**7  # events at one simulation time that stop a run (Stall) ...
STALL_EVENTS_PER_N = 20  # ... or this many per particle, if more
STALL_RATE_JUMP = 1000.0  # events per unit time up by this factor from one such window to the next: stuck

OBSERVABLES = {  # name: (shape given dim, dtype), as stored under /observables
    "kinetic_energy": (lambda dim: (), np.float64),
    "momentum": (lambda dim: (dim,), np.float64),
    "pair_collisions": (lambda dim: (), np.int64),
    "wall_collisions": (lambda dim: (), np.int64),
    "cell_crossings": (lambda dim: (), np.int64),
    "events": (lambda dim: (), np.int64),
    "tc_elastic_collisions": (lambda dim: (), np.int64),
    "energy_lost_pair": (lambda dim: (), np.float64),
    "energy_lost_wall": (lambda dim: (), np.float64),
    "gravity_work": (lambda dim: (), np.float64),
    "wall_impulse": (lambda dim: (dim,), np.float64),
    "virial": (lambda dim: (dim, dim), np.float64),
    "path_length": (lambda dim: (), np.float64),
}


def observable_shapes(config) -> dict:
    """name -> (shape, dtype) of every observable a run of this config writes per frame."""
    shapes = {k: (shape(config.dim), dt) for k, (shape, dt) in OBSERVABLES.items()}
    if config.stress_bins > 0:
        shapes[STRESS_OBSERVABLE] = ((config.stress_bins, codes.NSTRESS), np.float64)
    return shapes


# What granpois writes into a run directory (the run and its derived tables); --force removes these
# and nothing else, so a mistaken --out never deletes a user's own files.
RUN_OUTPUTS = ("run.h5", "checkpoint.h5", "checkpoint.prev.h5", "checkpoint.h5.tmp", "log.txt", "config.toml",
               "fields.csv", "energy.csv", "summary.toml", "vdf_*.csv", "vdf_summary.toml", "spectrum_*.csv",
               "spectrum.h5", "spectrum_summary.toml", "*.png", "*.xyz", "*.gsd")


class Run:
    """A run directory and its live engine state."""

    def __init__(self, run_dir: Path, config: Config, system, driver: dict, lock):
        from .io import h5md

        self.dir = Path(run_dir)
        self.lock = lock  # io.lock.DirLock, held: this Run is the directory's only writer
        weakref.finalize(self, lock.release)
        self.config = config
        self.system = system
        self.driver = driver  # next_frame, next_checkpoint, sum_x0, wall_s, finished
        self._signal = None
        self._frames = h5md.FrameBuffer(self.dir / "run.h5")  # frames not yet in run.h5
        self._t_saved = system.t  # time of the last checkpoint written or loaded (a good state)

    # --- construction ------------------------------------------------------------------
    @classmethod
    def create(cls, config: Config, run_dir: Path, force: bool = False) -> "Run":
        """Make a new run directory with the initial state, frame 0 and checkpoint 0.

        The directory's lock (io.lock) is taken before anything in it is deleted or written and held
        for the Run's life: RunDirError if another process holds it, or if the directory cannot be
        written."""
        from .io import h5md
        from .io.lock import DirLock, holder
        from .state import initial_system

        run_dir = Path(run_dir)
        _, warnings = refuse_or_warn(config, run_dir, observable_shapes(config))  # before allocating
        announce_compile()
        if not force and _has_outputs(run_dir):
            busy = holder(run_dir)
            if busy:
                raise RunDirError(f"{run_dir}: in use by another granpois process ({busy})")
            raise RunDirError(f"{run_dir}: already exists; use --force to overwrite or `granpois resume {run_dir}`")
        system = initial_system(config)  # validates the lattice before anything is written
        try:
            run_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RunDirError(f"{run_dir}: cannot be created ({exc.strerror or exc})") from None
        lock = DirLock(run_dir).acquire()
        try:
            if not force and _has_outputs(run_dir):  # another run got here first and finished
                raise RunDirError(f"{run_dir}: already exists; use --force to overwrite or `granpois resume {run_dir}`")
            for pattern in RUN_OUTPUTS:  # --force: nothing of the old run may be mistaken for the new one
                for path in run_dir.glob(pattern):
                    path.unlink()
            atomic_write_text(run_dir / "config.toml", config.to_toml())
            dim = config.dim
            h5md.create(run_dir / "run.h5", n=system.n, dim=dim, edges=config.box, walls=config.walls,
                        observables=observable_shapes(config),
                        parameters={"granpois_version": __version__, "seed": config.seed,
                                    "config_hash": config.hash(), "config_toml": config.to_toml(),
                                    "n_particles": system.n, "nu_realised": config.nu_realised,
                                    "geometry": config.geometry, "dim": dim})
        except OSError as exc:
            lock.release()
            raise RunDirError(f"{run_dir}: cannot be written ({exc.strerror or exc})") from None
        except BaseException:
            lock.release()
            raise
        driver = {"next_frame": 0, "next_checkpoint": 1, "wall_s": 0.0, "finished": 0,
                  "sum_x0": float(system.unwrapped_positions_at(system.t)[:, 0].sum())}
        run = cls(run_dir, config, system, driver, lock)
        run.warn(warnings)
        run._write_frame(0.0)
        run.driver["next_frame"] = 1
        run._checkpoint()
        return run

    @classmethod
    def open(cls, run_dir: Path) -> "Run":
        """Load a run directory from its last checkpoint, dropping frames written after it."""
        from .io import checkpoint, h5md
        from .io.lock import DirLock

        run_dir = Path(run_dir)
        if not (run_dir / "config.toml").exists():
            raise RunDirError(f"{run_dir}: not a run directory (no config.toml)")
        lock = DirLock(run_dir).acquire()
        try:
            config = load_config(run_dir / "config.toml")
            _, warnings = refuse_or_warn(config, run_dir, observable_shapes(config))
            announce_compile()
            loaded = checkpoint.load(run_dir)
            _refuse_edited_config(run_dir, config, loaded.config_toml)
            _warn(run_dir, [f"{reason}; resuming from {loaded.path.name} at t = {loaded.system.t:.6g}"
                            for reason in loaded.skipped])
            dropped = h5md.truncate_after(run_dir / "run.h5", loaded.system.t)
        except BaseException:
            lock.release()
            raise
        run = cls(run_dir, config, loaded.system, loaded.driver, lock)
        run.warn(warnings)
        run.loaded_from = loaded.path
        run.dropped_frames = dropped
        return run

    def warn(self, warnings: list[str]) -> None:
        _warn(self.dir, warnings)

    # --- output ---------------------------------------------------------------------------
    def observables(self, t: float, projected: tuple | None = None) -> dict:
        """The observables at t; `projected` = (positions, images, velocities) at t if the caller has them
        (a frame does: projecting the state costs more than the rest of a small system's frame)."""
        s, dim = self.system, self.system.dim
        r, image, v = projected if projected is not None else (*s.positions_at(t), s.velocities_at(t))
        x_unwrapped = r[:, 0] + image[:, 0] * s.box[0]
        acc, counts = s.acc, s.counts
        out = {
            "kinetic_energy": 0.5 * float(np.sum(v * v)),
            "momentum": v.sum(axis=0),
            "pair_collisions": counts[codes.C_PAIR],
            "wall_collisions": counts[codes.C_WALL],
            "cell_crossings": counts[codes.C_CROSS],
            "events": counts[codes.C_EVENTS],
            "tc_elastic_collisions": counts[codes.C_TC_ELASTIC],
            "energy_lost_pair": acc[codes.A_ELOSS_PAIR],
            "energy_lost_wall": acc[codes.A_ELOSS_WALL],
            "gravity_work": self.config.g * (float(x_unwrapped.sum()) - self.driver["sum_x0"]),
            "wall_impulse": acc[codes.A_WALL_IMPULSE:codes.A_WALL_IMPULSE + dim].copy(),
            "virial": acc[codes.A_VIRIAL:codes.A_VIRIAL + 9].reshape(3, 3)[:dim, :dim].copy(),
            "path_length": acc[codes.A_PATH] + s.pending_path(t),
        }
        if acc.shape[0] > codes.NACC:
            out[STRESS_OBSERVABLE] = acc[codes.NACC:].reshape(-1, codes.NSTRESS).copy()
        return out

    def _write_frame(self, t: float) -> None:
        """Project the state to t into a frame; it reaches run.h5 with the next flush (h5md.FrameBuffer)."""
        s = self.system
        r, image = s.positions_at(t)
        v = s.velocities_at(t)
        particles = {"position": r, "velocity": v, "image": image.astype(np.int32)}
        self._frames.add(int(s.counts[codes.C_EVENTS]), t, particles, self.observables(t, (r, image, v)))

    def flush_frames(self) -> None:
        self._frames.flush()

    def _checkpoint(self) -> Path:
        """Check the state (integrity.check), flush the frames, then write the checkpoint. A state
        that fails stops the run (EngineError) with the last good checkpoint and run.h5 up to it kept."""
        from .integrity import InvalidState, check
        from .io import checkpoint

        try:
            check(self.system)
        except InvalidState as exc:
            self._fail(str(exc))
        self.flush_frames()  # first: run.h5 must hold every frame up to the checkpoint a resume starts from
        path = checkpoint.write(self.dir, self.system, self.driver, self.config.to_toml())
        self._t_saved = self.system.t
        return path

    def _fail(self, message: str) -> None:
        """Stop on a state that cannot be trusted: drop the frames since the last good checkpoint
        (held and in run.h5, as a resume would) and raise EngineError saying what is kept."""
        from .io import h5md

        self._frames.frames, self._frames.nbytes = [], 0
        h5md.truncate_after(self.dir / "run.h5", self._t_saved)
        message += (f"; not saved: the last good checkpoint ({self.dir / 'checkpoint.h5'}, t = {self._t_saved:.6g}) "
                    f"and run.h5 up to it are kept")
        append_log(self.dir / "log.txt", f"error: {message}")
        raise EngineError(message)

    # --- the loop ---------------------------------------------------------------------------
    def _on_signal(self, signum, frame):
        self._signal = signum

    def _raise_engine_error(self, status: int) -> None:
        s = self.system
        particle = lambda slot: int(s.pid[slot]) if slot >= 0 else -1  # noqa: E731 - original ids
        i = particle(int(s.info[0]))
        j = int(s.info[1]) if status == codes.ST_WALL_PENETRATION else particle(int(s.info[1]))
        t = s.t
        what = codes.STATUS_NAMES.get(status, f"status {status}")
        if status == codes.ST_COLLAPSE:
            msg = (f"inelastic collapse at t = {t:.12g}: particles {i} and {j} collided more than "
                   f"{int(s.params[codes.P_COLLAPSE_COUNT])} times in a row, each within "
                   f"{s.params[codes.P_COLLAPSE_DT]:g} of the last (t_c = {self.config.t_c:g}). Remedy: switch on "
                   f"or raise the TC model (t_c, e.g. 1e-6), raise e_n, or lower nu.")
        elif status == codes.ST_OVERLAP:
            msg = f"overlap at t = {t:.12g}: particles {i} and {j} overlap beyond {s.params[codes.P_OVERLAP_TOL]:g} d"
        elif status == codes.ST_WALL_PENETRATION:
            msg = f"particle {i} is inside a wall (code {j}) at t = {t:.12g}"
        else:
            msg = f"{what} at t = {t:.12g} (particle {i}, partner {j})"
        raise EngineError(msg + f"; last good checkpoint: {self.dir / 'checkpoint.h5'}")

    def advance(self, t_end: float | None = None, quiet: bool = False) -> str:
        """Run to t_end (default: the config's) or the collision target; returns why it stopped."""
        from .engine.loop import advance as kernel

        cfg, s, drv = self.config, self.system, self.driver
        t_end = cfg.t_end if t_end is None else t_end
        t_end = t_end if t_end > 0 else math.inf
        max_pairs = int(cfg.collisions_per_particle * s.n) if cfg.collisions_per_particle > 0 else 2**62
        chunk = 1000
        kernel(s.state, s.t, 0, max_pairs)  # no events: compiles (or loads) the loop before the clocks start
        old = {sig: signal.signal(sig, self._on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
        last_wall_ckpt = time.monotonic()
        start_wall = time.monotonic() - drv["wall_s"]
        reason = "t_end"
        stall = Stall(s.n, s.t, int(s.counts[codes.C_EVENTS]))
        try:
            with Progress(self.dir / "log.txt", s.t, t_end if math.isfinite(t_end) else 0.0, quiet) as progress:
                frame = "co-moving frame" if s.params[codes.P_FRAME_EVERY] > 0 else "lab frame"
                progress.log(f"granpois {__version__}: {cfg.geometry} N = {s.n}, t = {s.t:.6g} -> "
                             f"{t_end:.6g}, {frame}, config hash {cfg.hash()}; "
                             f"{estimate(cfg, observable_shapes(cfg)).summary()}", echo=not quiet)
                while s.t < t_end and s.counts[codes.C_PAIR] < max_pairs:
                    t_frame = drv["next_frame"] * cfg.frame_dt
                    t_ckpt = drv["next_checkpoint"] * cfg.checkpoint_dt
                    t_stop = min(t_frame, t_ckpt, t_end)
                    tick = time.monotonic()
                    status, n = kernel(s.state, t_stop, chunk, max_pairs)
                    elapsed = time.monotonic() - tick
                    chunk = int(min(max(chunk * min(4.0, CHUNK_WALL_S / max(elapsed, 1e-6)), 1000), 10**8))
                    if status >= 10:
                        progress.log(f"engine error: {codes.STATUS_NAMES.get(status)}")
                        self._raise_engine_error(status)
                    if stall.stuck(s.t, int(s.counts[codes.C_EVENTS])):
                        self._fail(stall.message())
                    if status == codes.ST_REACHED:
                        if t_stop == t_frame:
                            self._write_frame(t_stop)
                            drv["next_frame"] += 1
                        if t_stop == t_ckpt:
                            drv["next_checkpoint"] += 1
                            self._save(start_wall)
                            last_wall_ckpt = time.monotonic()
                    elif status == codes.ST_COLLISION_LIMIT:
                        self._write_frame(s.t)
                        reason = "collisions_per_particle"
                    elif status == codes.ST_NO_EVENTS:
                        reason = "no events"
                        break
                    self._frames.flush_if_older()
                    if time.monotonic() - last_wall_ckpt >= cfg.checkpoint_wall_s:
                        self._save(start_wall)
                        last_wall_ckpt = time.monotonic()
                    if self._signal is not None:
                        self._save(start_wall)
                        name = signal.Signals(self._signal).name
                        progress.log(f"{name} at t = {s.t:.6g}: checkpoint written; continue with "
                                     f"`granpois resume {self.dir}`")
                        raise Interrupted(name)
                    progress.update(s.t, int(s.counts[codes.C_EVENTS]),
                                    lambda: 2.0 * s.kinetic_energy_at(s.t) / (s.dim * s.n))  # energy.csv's E
                if s.t >= t_end and (drv["next_frame"] - 1) * cfg.frame_dt != s.t:
                    self._write_frame(s.t)  # t_end is not on the frame grid: end with a frame anyway
                drv["finished"] = 1
                self._save(start_wall)
                wall = drv["wall_s"]
                progress.log(f"finished ({reason}) at t = {s.t:.6g}: {int(s.counts[codes.C_EVENTS])} events, "
                             f"{int(s.counts[codes.C_PAIR])} pair and {int(s.counts[codes.C_WALL])} wall collisions, "
                             f"{wall:.1f} s wall", echo=not quiet)
        except OSError as exc:
            if isinstance(exc, GranpoisError):
                raise
            raise GranpoisError(f"{self.dir}: writing failed ({exc.strerror or exc}); the last checkpoint "
                                f"(t = {self._t_saved:.6g}) is kept: free space or fix the file system, then "
                                f"`granpois resume {self.dir}`") from None
        finally:
            for sig, handler in old.items():
                signal.signal(sig, handler)
            try:
                self.flush_frames()  # after an engine error too: the frames before it are good
            except OSError:
                pass  # the failure above: a resume writes these frames again
        return reason

    def _save(self, start_wall: float) -> None:
        self.driver["wall_s"] = time.monotonic() - start_wall
        self._checkpoint()

    def extend_to(self, t_end: float) -> None:
        """Make t_end the run's new end (config.toml records it; the physics hash is unchanged)."""
        self.config = self.config.replace(t_end=float(t_end))
        atomic_write_text(self.dir / "config.toml", self.config.to_toml())
        self.driver["finished"] = 0

    def close(self) -> None:
        """Give up the run directory's lock (a Run also does when it is garbage-collected)."""
        self.lock.release()


class Stall:
    """The driver's guard against simulated time that stops advancing, whatever stopped it (the
    kernels' collapse guard catches one particle's collisions bunching up; this catches the whole
    run's time). Events are counted in windows of stall_events(n): a window in which t did not
    advance at all, or advanced STALL_RATE_JUMP times slower per event than in the window before,
    is `stuck` (no physical change of a run's event rate is that sudden)."""

    def __init__(self, n: int, t: float, events: int):
        self.limit = stall_events(n)
        # the window's start; events per unit time before it (the run's mean so far, at first)
        self.t, self.events, self.rate = t, events, events / t if t > 0 else math.nan
        self.why = ""

    def stuck(self, t: float, events: int) -> bool:
        done = events - self.events
        if done < self.limit:
            return False
        dt = t - self.t
        rate = done / dt if dt > 0 else math.inf
        if not dt > 0:
            self.why = f"simulation time stuck at t = {t:.12g} for {done} events"
        elif rate > STALL_RATE_JUMP * self.rate:
            self.why = (f"simulation time nearly stuck at t = {t:.12g}: {done} events advanced it by {dt:.3g} "
                        f"({rate:.3g} events per unit time, {self.rate:.3g} before)")
        self.t, self.events, self.rate = t, events, rate
        return bool(self.why)

    def message(self) -> str:
        return self.why + (": the state cannot advance (non-finite or inconsistent values, or a collapse the "
                           "TC model does not catch)")


def stall_events(n: int) -> int:
    """Events without t advancing that stop a run: STALL_EVENTS_MIN, or STALL_EVENTS_PER_N per particle."""
    return max(STALL_EVENTS_MIN, STALL_EVENTS_PER_N * n)


def announce_compile() -> None:
    """Say so on stderr when the engine's kernels are not in numba's cache for this machine (the
    first run after an install or an engine change compiles them, which takes a while)."""
    if engine_cold():
        print(COMPILE_NOTE, file=sys.stderr, flush=True)


def engine_cold() -> bool:
    """True if the event loop, the predictions or the state check have no cached machine code for
    this CPU. Reads numba's cache index (numba internals: if they change, False, and nothing is said)."""
    from .engine import loop
    from .integrity_scan import scan_state

    for dispatcher in (loop.run_events, loop.predict_all, scan_state):
        try:
            magic = dispatcher.targetctx.codegen().magic_tuple()
            index = dispatcher._cache._cache_file._load_index()
        except Exception:  # noqa: BLE001 - a numba without these internals: no announcement
            return False
        if not any(key[1] == magic for key in index):
            return True
    return False


def _refuse_edited_config(run_dir: Path, config: Config, saved_toml: str) -> None:
    """ConfigError naming the keys of config.toml that differ from the config the checkpoint was
    written with (before checkpoint schema 5: run.h5's), but for RESUME_MAY_CHANGE."""
    from .config import from_dict, tomllib

    if not saved_toml:
        import h5py

        try:
            with h5py.File(run_dir / "run.h5", "r", locking=False) as f:
                saved_toml = str(f["parameters"].attrs["config_toml"])
        except (OSError, KeyError):
            return
    saved = from_dict(tomllib.loads(saved_toml), source="checkpoint").to_dict()
    now = config.to_dict()
    changed = [f"{key} = {now[key]!r} (the run's: {saved[key]!r})" for key in now
               if key not in RESUME_MAY_CHANGE and now[key] != saved[key]]
    if changed:
        raise ConfigError(f"{run_dir / 'config.toml'}: edited since the run started: {'; '.join(changed)}; put the "
                          f"run's values back to resume it (only {', '.join(RESUME_MAY_CHANGE)} may change), or "
                          f"start a new run")


def _warn(run_dir: Path, warnings: list[str]) -> None:
    """Each warning on stderr and in log.txt."""
    for text in warnings:
        append_log(run_dir / "log.txt", f"warning: {text}")
        print(f"granpois: warning: {text}", file=sys.stderr, flush=True)


def _has_outputs(run_dir: Path) -> bool:
    """True if run_dir holds anything but its lock file."""
    from .io.lock import NAME

    return run_dir.is_dir() and any(path.name != NAME for path in run_dir.iterdir())
