"""One sweep point run to its end: `run_point` runs or resumes it, then its analyses, recording each step.

This is what a Makefile target and a SLURM array task do (`granpois sweep-point POINT_DIR`). Analyses
go through granpois.analysis.registry; every granpois error is caught and recorded in point.toml
with its reason, and the exit code says how the point ended: 0 done, 1 failed, 2 bad input, 75
interrupted and resumable.
"""

from __future__ import annotations

import io
import os
import shlex
import signal
import socket
import sys
from pathlib import Path

from .. import config as _config
from ..analysis import registry
from ..errors import EXIT_DONE, EXIT_FAILED, EXIT_INTERRUPTED, EXIT_USAGE, ConfigError, RunDirError
from ..io.lock import DirLock
from .expand import read_sweep_dir
from .state import analysis_done, now, read_state, signature, slurm_id, text_hash, write_state


class _Stop(Exception):
    """SIGTERM or SIGINT outside the engine loop (while opening a run or analysing it)."""


class _TextSink(io.TextIOBase):
    """A text-only, never-a-TTY stream around another one (so runs print plain status lines)."""

    def __init__(self, stream):
        self.stream = stream

    @property
    def encoding(self):
        return getattr(self.stream, "encoding", "utf-8")

    def isatty(self) -> bool:
        return False

    def writable(self) -> bool:
        return True

    def write(self, text: str) -> int:
        if not isinstance(text, str):  # click probes streams with write(b""): say "text only"
            raise TypeError("write() argument must be str")
        return self._write(text)

    def flush(self) -> None:
        self.stream.flush()


class _Prefixed(_TextSink):
    """stderr with every line prefixed by the point's name (make -j interleaves points)."""

    def __init__(self, stream, prefix: str):
        super().__init__(stream)
        self.prefix, self.pending = prefix, ""

    def _write(self, text: str) -> int:
        self.pending += text
        *lines, self.pending = self.pending.split("\n")
        for line in lines:
            self.stream.write(f"{self.prefix}{line}\n")
        self.stream.flush()
        return len(text)

    def flush(self) -> None:
        if self.pending:
            self.stream.write(f"{self.prefix}{self.pending}")
            self.pending = ""
        self.stream.flush()


def run_point(point_dir: str | Path, retry: bool = False, analyses: dict | None = None) -> int:
    """Run or resume one sweep point to its end, then its analyses; returns the exit code.

    A finished point with its analyses done returns 0 at once. A point that failed with an engine error
    (inelastic collapse, overlap) is not run again: the engine is deterministic and would fail at the
    same time; `retry` runs it anyway. Every step is recorded in point.toml."""
    point_dir = Path(point_dir)
    name = point_dir.name
    if not (point_dir / "config.toml").exists():
        raise RunDirError(f"{point_dir}: not a sweep point (no config.toml)")
    if analyses is None:
        doc, _ = read_sweep_dir(point_dir.parent)
        analyses = doc.get("analyses", {"bin": ""})
    real_stderr = sys.stderr
    say = lambda text: print(f"[{name}] {text}", file=real_stderr, flush=True)  # noqa: E731
    lock = DirLock(point_dir)
    try:
        lock.acquire(wait_s=2.0)  # `status` probes the lock for an instant: wait that out
    except RunDirError as exc:
        say(f"another process is working on this point ({exc}); skipped (exit 75: try again later)")
        return EXIT_INTERRUPTED
    old_handlers = {}
    received = []

    def stop(signum, frame):  # outside the engine loop: stop at the next step, or now on a second signal
        received.append(signal.Signals(signum).name)
        if len(received) > 1:
            raise _Stop(received[-1])

    try:
        for sig in (signal.SIGTERM, signal.SIGINT):
            old_handlers[sig] = signal.signal(sig, stop)
        state = read_state(point_dir)
        cfg_hash = text_hash(point_dir / "config.toml")
        if (state.get("state") == "done" and state.get("config") == cfg_hash
                and state.get("run") == signature(point_dir / "checkpoint.h5")
                and all(analysis_done(point_dir, state, a, args, state.get("run")) for a, args in analyses.items())):
            say(f"done (t = {state.get('t', 0):.6g}); nothing to do")
            return EXIT_DONE
        if state.get("state") == "failed" and state.get("kind") == "engine" and not retry:
            say(f"failed earlier: {state.get('reason')}; not run again (the engine is deterministic). "
                f"`granpois sweep-point --retry {point_dir}` runs it anyway")
            return EXIT_FAILED
        base = {"state": "running", "step": "run", "pid": os.getpid(), "host": socket.gethostname(),
                "slurm_job": slurm_id(), "started": now(), "attempts": int(state.get("attempts", 0)) + 1,
                "analyses": state.get("analyses", {}), "run_end": state.get("run_end")}
        stream = _Prefixed(real_stderr, f"[{name}] ")
        sys.stderr = stream
        try:
            return _run_steps(point_dir, base, cfg_hash, analyses, say, received)
        finally:
            stream.flush()
            sys.stderr = real_stderr
    finally:
        for sig, handler in old_handlers.items():
            signal.signal(sig, handler)
        lock.release()


def _run_steps(point_dir: Path, state: dict, cfg_hash: str, analyses: dict, say, received: list) -> int:
    from ..errors import EngineError, GranpoisError, Interrupted
    from ..io.checkpoint import checkpoint_info
    from ..simulation import Run

    def check_signal():
        if received:
            raise _Stop(received[0])

    cfg = _config.load(point_dir / "config.toml")
    run_end = {"t_end": cfg.t_end, "collisions_per_particle": cfg.collisions_per_particle}
    sim = None
    try:
        write_state(point_dir, state)
        if not any((point_dir / n).exists() for n in ("checkpoint.h5", "checkpoint.prev.h5")):
            sim = Run.create(cfg, point_dir, force=True)  # new, or stopped before its first checkpoint
        else:
            sim = Run.open(point_dir)
            if sim.driver["finished"] and state.get("run_end") not in (None, run_end) and _short_of_end(sim):
                sim.driver["finished"] = 0  # the sweep was extended (--extend): run on to the new end
            if not sim.driver["finished"]:
                note = f", dropped {sim.dropped_frames} newer frames" if sim.dropped_frames else ""
                say(f"resuming from {sim.loaded_from.name} at t = {sim.system.t:.6g}{note}")
        check_signal()
        if not sim.driver["finished"]:
            sim.advance()
        state.update(t=sim.system.t, run_end=run_end)
        run_sig = signature(point_dir / "checkpoint.h5")
        state["run"] = run_sig
        for analysis, args in analyses.items():
            if analysis_done(point_dir, state, analysis, args, run_sig):
                continue
            check_signal()
            state.update(step=analysis)
            write_state(point_dir, state)
            code, reason = _run_analysis(point_dir, analysis, args)
            if code != 0:
                state.update(state="failed", kind="analysis", exit_code=code, reason=f"granpois {analysis}: {reason}")
                write_state(point_dir, state)
                say(f"failed: {state['reason']}")
                return code
            state["analyses"] = {**state.get("analyses", {}), analysis: {"args": args, "run": run_sig}}
        state.update(state="done", step="done", config=cfg_hash, exit_code=0)
        for key in ("reason", "kind"):
            state.pop(key, None)
        write_state(point_dir, state)
        say(f"done (t = {sim.system.t:.6g})")
        return EXIT_DONE
    except (Interrupted, _Stop) as exc:
        t = sim.system.t if sim is not None else None
        info = checkpoint_info(point_dir)
        state.update(state="interrupted", exit_code=EXIT_INTERRUPTED, reason=f"{exc} during {state.get('step')}",
                     t=info["t"] if info else t)
        write_state(point_dir, state)
        where = f"checkpoint at t = {info['t']:.6g}" if info else "no checkpoint yet"
        say(f"interrupted ({exc}) during {state.get('step')}; {where}; running it again resumes")
        return EXIT_INTERRUPTED
    except EngineError as exc:
        state.update(state="failed", kind="engine", exit_code=EXIT_FAILED, reason=str(exc))
        write_state(point_dir, state)
        say(f"failed: {exc}")
        return EXIT_FAILED
    except (ConfigError, RunDirError) as exc:
        state.update(state="failed", kind="input", exit_code=EXIT_USAGE, reason=str(exc))
        write_state(point_dir, state)
        say(f"failed: {exc}")
        return EXIT_USAGE
    except (GranpoisError, OSError) as exc:
        state.update(state="failed", kind="error", exit_code=EXIT_FAILED, reason=f"{type(exc).__name__}: {exc}")
        write_state(point_dir, state)
        say(f"failed: {state['reason']}")
        return EXIT_FAILED


def _short_of_end(sim) -> bool:
    """Whether a run has not yet reached its config's end (t_end, collision target)."""
    from ..engine import codes

    cfg, s = sim.config, sim.system
    before_t = cfg.t_end == 0 or s.t < cfg.t_end
    before_pairs = cfg.collisions_per_particle == 0 or s.counts[codes.C_PAIR] < cfg.collisions_per_particle * s.n
    return before_t and before_pairs


def _run_analysis(point_dir: Path, analysis: str, args: str) -> tuple[int, str | None]:
    """`granpois <analysis> POINT_DIR <args>` through the analysis registry; (exit code, the error or None)."""
    from ..errors import GranpoisError

    def err(text):
        print(text, file=sys.stderr, flush=True)

    report = registry.Reporter(say=err, warn=err, out=lambda text: print(text, flush=True))
    command = shlex.join(["granpois", analysis, str(point_dir), *shlex.split(args)])
    try:
        entry = registry.get(analysis)
        entry.run(point_dir, entry.parse(args), command=command, report=report)
    except (ConfigError, RunDirError) as exc:
        return EXIT_USAGE, str(exc)
    except GranpoisError as exc:
        return EXIT_FAILED, str(exc)
    return EXIT_DONE, None
