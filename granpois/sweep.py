"""Parameter sweeps: a `[sweep]` table expanded into one run directory per point, run by make or SLURM.

A sweep config is a run config (flat keys: the base point) plus a `[sweep]` table:

    [sweep]
    beta_w = [-0.5, 0.0, 0.5]                      # a list of values
    e_n = { start = 0.90, stop = 0.99, num = 4 }   # a range: num values, stop included (log = true: geometric)
    seed = { start = 1, stop = 3, step = 1 }       # a range by step, stop included
    [sweep.zip]                                    # keys that vary together: one axis of paired values
    W_d = [10.0, 20.0, 50.0]
    L_W = [50.0, 25.0, 10.0]
    [sweep.analyses]                               # derived tables per point after its run
    bin = "--smooth 3"                             # options of `granpois bin` ("" or true: defaults; always run)
    spectrum = true                                # also `granpois spectrum` (false/absent: not run); vdf likewise
    [sweep.slurm]                                  # defaults of `granpois sweep --slurm` (the options override them)
    time = "02:00:00"

Points are the Cartesian product of the axes, in the table's order (the last axis varies fastest).
`expand` writes, under the sweep directory:

    index.csv        one row per point: index, name, the swept values
    sweep.toml       the expanded sweep (source, axes, analyses): read by `run_point`
    Makefile         one target per point (p0, p1, ...): run or resume it, then its analyses
    <name>/          one run directory per point, named by its values (e_n=0.9_beta_w=-0.5)
      config.toml    the point's resolved config
      point.toml     the point's state, written by `run_point` (running, interrupted, done, failed + reason)

Expanding again is idempotent (nothing is rewritten when nothing changed); a point directory that
already holds a config with other values is an error, named key by key, before anything is written.

`run_point` is the one thing a Makefile target or a SLURM task does: run the point (or resume it from
its checkpoint), then its analyses, skipping whatever is done; a finished point does nothing. Its exit
code is granpois's: 0 done, 1 failed (engine error), 2 bad input, 75 interrupted and resumable.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import os
import shlex
import signal
import socket
import sys
import time
from pathlib import Path

from . import config as _config
from .analysis import registry
from .config import read_toml, tomllib
from .errors import EXIT_DONE, EXIT_FAILED, EXIT_INTERRUPTED, EXIT_USAGE, ConfigError, RunDirError

INDEX = "index.csv"
SWEEP_FILE = "sweep.toml"
MAKEFILE = "Makefile"
STATE_FILE = "point.toml"
LOCK_FILE = "point.lock"
COLLECT_FILE = "collect.csv"
SLURM_DIR = "slurm"
ANALYSES = {name: a.summary for name, a in registry.ANALYSES.items()}  # name -> the file that marks it done
EXTENDABLE = ("t_end", "collisions_per_particle")  # `--extend` lets these grow in an existing point
MAX_NAME = 200  # characters of a point directory name (file systems allow 255 bytes)


# --- reading a sweep config ------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Axis:
    """One sweep axis: the keys it sets (more than one for a zip group) and its values, one tuple per step."""

    keys: tuple[str, ...]
    values: tuple[tuple, ...]


@dataclasses.dataclass(frozen=True)
class Point:
    index: int
    name: str
    values: dict  # swept key -> resolved value
    config: _config.Config


@dataclasses.dataclass
class Sweep:
    """A parsed sweep config: the base keys, the axes, the analyses and the SLURM defaults."""

    source: str
    base: dict
    overrides: tuple[str, ...]
    axes: list[Axis]
    analyses: dict  # name -> option string; bin always present
    slurm: dict
    points: list[Point]

    @property
    def keys(self) -> list[str]:
        return [k for axis in self.axes for k in axis.keys]


def _range_values(key: str, spec: dict, where: str) -> list:
    """Values of a range table {start, stop, step | num [, log]}; stop is included."""
    allowed = {"start", "stop", "step", "num", "log"}
    extra = sorted(set(spec) - allowed)
    if extra:
        raise ConfigError(f"{where}: {key}: unknown range field {extra[0]!r}; a range is {{start, stop, num}} or "
                          "{start, stop, step} (stop included; log = true with num: geometric)")
    if "start" not in spec or "stop" not in spec or ("step" in spec) == ("num" in spec):
        raise ConfigError(f"{where}: {key}: a range needs start, stop and exactly one of step or num")
    if not isinstance(spec.get("log", False), bool) or (spec.get("log") and "num" not in spec):
        raise ConfigError(f"{where}: {key}: log = true goes with num (a geometric range of num values)")
    start, stop = spec["start"], spec["stop"]
    for field in ("start", "stop") + (("step",) if "step" in spec else ()):
        if isinstance(spec[field], bool) or not isinstance(spec[field], (int, float)):
            raise ConfigError(f"{where}: {key}: range {field} = {spec[field]!r} must be a number")
    is_int = all(isinstance(spec[f], int) for f in ("start", "stop", "step") if f in spec) and not spec.get("log")
    if "num" in spec:
        num = spec["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise ConfigError(f"{where}: {key}: range num = {num!r} must be an integer >= 1")
        if spec.get("log"):
            if start <= 0 or stop <= 0:
                raise ConfigError(f"{where}: {key}: a log range needs start, stop > 0")
            ratio = (stop / start) ** (1 / (num - 1)) if num > 1 else 1.0
            values = [start * ratio ** i for i in range(num)]
        else:
            values = [start + (stop - start) * i / (num - 1) for i in range(num)] if num > 1 else [start]
        if num > 1:
            values[-1] = stop
    else:
        step = spec["step"]
        if step == 0 or (stop - start) * step < 0:
            raise ConfigError(f"{where}: {key}: range step = {step!r} does not lead from {start} to {stop}")
        count = int(math.floor((stop - start) / step + 1e-9)) + 1
        values = [start + i * step for i in range(count)]
    if is_int and all(float(v).is_integer() for v in values):
        return [int(round(v)) for v in values]
    return [float(f"{v:.12g}") for v in values]  # 0.1 + 0.2 is 0.3 here, not 0.30000000000000004


def _axis_values(key: str, value, where: str) -> list:
    if key not in _config.KEYS:
        raise ConfigError(f"{where}: unknown key {key!r} in [sweep]; sweepable keys: {', '.join(_config.KEYS)} "
                          "(and the tables zip, analyses, slurm)")
    if isinstance(value, list):
        if not value:
            raise ConfigError(f"{where}: [sweep] {key} = []: give at least one value")
        return value
    if isinstance(value, dict):
        return _range_values(key, value, where)
    raise ConfigError(f"{where}: [sweep] {key} = {value!r}: give a list of values or a range "
                      "{start, stop, num|step}; a single value belongs among the base keys")


def _parse_analyses(spec, where: str) -> dict:
    if not isinstance(spec, dict):
        raise ConfigError(f"{where}: [sweep.analyses] must be a table, e.g. bin = \"--smooth 3\", spectrum = true")
    out = {}
    for name, value in spec.items():
        if name not in ANALYSES:
            raise ConfigError(f"{where}: [sweep.analyses] {name!r}: allowed: {', '.join(ANALYSES)}")
        if value is False:
            if name == "bin":
                raise ConfigError(f"{where}: [sweep.analyses] bin = false: bin always runs (collect reads its "
                                  "summary.toml); give its options as a string instead")
            continue
        if value is True:
            value = ""
        if not isinstance(value, str):
            raise ConfigError(f"{where}: [sweep.analyses] {name} = {value!r}: true, false or a string of options")
        try:
            words = shlex.split(value)
        except ValueError as exc:
            raise ConfigError(f"{where}: [sweep.analyses] {name} = {value!r}: {exc}") from None
        if words and not words[0].startswith("-"):
            raise ConfigError(f"{where}: [sweep.analyses] {name} = {value!r}: options only; the run directory is "
                              "filled in per point")
        try:
            registry.get(name).parse(words)  # a bad option shows now, not in every point
        except ConfigError as exc:
            raise ConfigError(f"{where}: [sweep.analyses] {name} = {value!r}: {exc}") from None
        out[name] = value
    out.setdefault("bin", "")
    return {name: out[name] for name in ANALYSES if name in out}  # fixed order: bin first


def read(path: str | Path, overrides: list[str] = ()) -> Sweep:
    """Read a sweep config (base keys + [sweep]) and resolve every point; nothing is written."""
    path = Path(path)
    where = str(path)
    raw = read_toml(path)
    spec = raw.pop("sweep", None)
    nested = [k for k, v in raw.items() if isinstance(v, dict)]
    if nested:
        raise ConfigError(f"{path}: table [{nested[0]}] not allowed; keys are flat (e.g. e_n = 0.9) and the sweep "
                          "is the [sweep] table")
    if not isinstance(spec, dict) or not spec:
        raise ConfigError(f"{path}: no [sweep] table (or an empty one): list values for at least one key, e.g. "
                          "[sweep] e_n = [0.9, 0.99]; a single run is `granpois run`")
    spec = dict(spec)
    analyses = _parse_analyses(spec.pop("analyses", {}), where)
    slurm = spec.pop("slurm", {})
    if not isinstance(slurm, dict):
        raise ConfigError(f"{where}: [sweep.slurm] must be a table (time, partition, account, limit, ...)")
    axes: list[Axis] = []
    for key, value in spec.items():
        if key == "zip":
            groups = value if isinstance(value, list) else [value]
            for group in groups:
                if not isinstance(group, dict) or not group:
                    raise ConfigError(f"{where}: [sweep.zip] must be a table of keys with lists of equal length "
                                      "(or [[sweep.zip]] tables)")
                columns = {k: _axis_values(k, v, where) for k, v in group.items()}
                lengths = {k: len(v) for k, v in columns.items()}
                if len(set(lengths.values())) != 1:
                    raise ConfigError(f"{where}: [sweep.zip] lists of different lengths: "
                                      + ", ".join(f"{k} has {n}" for k, n in lengths.items()))
                axes.append(Axis(tuple(columns), tuple(zip(*columns.values()))))
        else:
            axes.append(Axis((key,), tuple((v,) for v in _axis_values(key, value, where))))
    keys = [k for axis in axes for k in axis.keys]
    duplicated = sorted({k for k in keys if keys.count(k) > 1})
    if duplicated:
        raise ConfigError(f"{where}: [sweep] sets {duplicated[0]!r} twice (as an axis and in a zip group?)")
    for text in overrides:
        key, value = _config.parse_override(text)
        if key in keys:
            raise ConfigError(f"--set {text!r}: {key} is swept; change the [sweep] table instead")
        raw[key] = value
    unknown = sorted(set(raw) - set(_config.KEYS))
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; allowed keys: {', '.join(_config.KEYS)}")
    sweep = Sweep(source=where, base=dict(raw), overrides=tuple(overrides), axes=axes, analyses=analyses,
                  slurm=dict(slurm), points=[])
    sweep.points = _resolve_points(sweep, where)
    return sweep


def _resolve_points(sweep: Sweep, where: str) -> list[Point]:
    combos = [{}]
    for axis in sweep.axes:  # Cartesian product, last axis fastest
        combos = [{**c, **dict(zip(axis.keys, v))} for c in combos for v in axis.values]
    configs = []
    for combo in combos:
        label = ", ".join(f"{k} = {v!r}" for k, v in combo.items())
        configs.append(_config.from_dict({**sweep.base, **combo}, source=f"{where} (point {label})"))
    keys = sweep.keys
    values = [{k: getattr(cfg, k) for k in keys} for cfg in configs]
    points, seen = [], {}
    for i, (cfg, vals) in enumerate(zip(configs, values)):
        name = "_".join(f"{k}={format_value(vals[k])}" for k in keys)
        if len(name) > MAX_NAME:
            raise ConfigError(f"{where}: point name {name[:60]}... is longer than {MAX_NAME} characters; sweep "
                              "fewer keys at once")
        if name in seen:
            raise ConfigError(f"{where}: points {seen[name]} and {i} are the same point ({name}); a value is "
                              "listed twice")
        seen[name] = i
        points.append(Point(index=i, name=name, values=vals, config=cfg))
    return points


def format_value(value) -> str:
    """A value as it appears in a point's name: the shortest text that reads back as the same number
    (0.9, -0.5, 10, 1e-09). It depends on this value only, so adding values to a sweep never renames
    the points already there."""
    if isinstance(value, str):
        if not value or any(not (c.isalnum() or c in "._+-") for c in value):
            raise ConfigError(f"[sweep]: value {value!r} cannot be part of a directory name")
        return value
    if isinstance(value, int) and not isinstance(value, bool):
        return str(value)
    x = float(value)
    text = repr(0.0 if x == 0 else x)  # no "-0.0"
    return text[:-2] if text.endswith(".0") else text


# --- expansion ------------------------------------------------------------------------------------
@dataclasses.dataclass
class Expansion:
    sweep_dir: Path
    points: list[Point]
    created: list[str]
    unchanged: list[str]
    extended: list[str]
    strays: list[str]  # point-like directories not in this sweep (left alone)
    files_written: list[str]


def _differences(old: dict, new: dict) -> list[tuple[str, object, object]]:
    out = []
    for key in _config.KEYS:
        a, b = old.get(key), new.get(key)
        if a != b and not (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)):
            out.append((key, a, b))
    return out


def _atomic_write(path: Path, text: str) -> bool:
    """Write text to path via a temporary file and rename, unless it already holds exactly that text."""
    try:
        if path.read_text() == text:
            return False
    except (FileNotFoundError, UnicodeDecodeError):
        pass
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
    return True


def expand(sweep: Sweep, sweep_dir: str | Path, extend: bool = False, dry_run: bool = False,
           granpois_cmd: str | None = None) -> Expansion:
    """Create (or check) the sweep directory: one run directory per point, index, sweep.toml, Makefile.

    Every point is checked before anything is written. A point directory whose config differs from the
    sweep's is an error naming the keys, unless `extend` and only t_end / collisions_per_particle grew
    (then its config.toml is updated and `run_point` extends the run)."""
    sweep_dir = Path(sweep_dir)
    if sweep_dir.exists() and not sweep_dir.is_dir():
        raise RunDirError(f"{sweep_dir}: exists and is not a directory")
    if (sweep_dir / "run.h5").exists() or (sweep_dir / "config.toml").exists():
        raise RunDirError(f"{sweep_dir}: is a run directory, not a sweep directory; choose another --out")
    if sweep_dir.is_dir() and not (sweep_dir / SWEEP_FILE).exists() and any(sweep_dir.iterdir()):
        raise RunDirError(f"{sweep_dir}: exists, is not empty and holds no {SWEEP_FILE}: not a sweep directory; "
                          "choose another --out")
    created, unchanged, extended, problems, updates = [], [], [], [], {}
    only_longer = True  # every problem is a run-length increase (then --extend is the way)
    for p in sweep.points:
        pdir = sweep_dir / p.name
        if not pdir.exists():
            created.append(p.name)
            continue
        cfg_path = pdir / "config.toml"
        if not cfg_path.exists():
            if any(pdir.iterdir()):
                problems.append(f"{pdir}: exists without a config.toml; move it away")
                only_longer = False
            else:
                created.append(p.name)
            continue
        try:
            old = _config.load(cfg_path).to_dict()
        except ConfigError as exc:
            problems.append(f"{pdir}: unreadable config.toml ({exc})")
            only_longer = False
            continue
        new = p.config.to_dict()
        diffs = _differences(old, new)
        if not diffs:
            unchanged.append(p.name)
            continue
        growable = all(k in EXTENDABLE and _grows(a, b) for k, a, b in diffs)
        if extend and growable:
            extended.append(p.name)
            updates[p.name] = p.config
            continue
        what = "; ".join(f"{k} = {a!r} there, {b!r} in the sweep" for k, a, b in diffs)
        problems.append(f"{pdir}: already holds a point with other parameters: {what}")
        only_longer = only_longer and growable
    if problems:
        more = f" (and {len(problems) - 2} more points)" if len(problems) > 2 else ""
        hint = ("only the run length grew: --extend updates these points and runs them on" if only_longer else
                "use another --out for a different sweep, or put the sweep back as it was")
        raise ConfigError("changed sweep: " + " | ".join(problems[:2]) + more + "; " + hint)
    strays = []
    names = {p.name for p in sweep.points}
    if sweep_dir.is_dir():
        strays = sorted(d.name for d in sweep_dir.iterdir()
                        if d.is_dir() and d.name not in names and (d / "config.toml").exists())
    result = Expansion(sweep_dir, sweep.points, created, unchanged, extended, strays, [])
    if dry_run:
        return result
    sweep_dir.mkdir(parents=True, exist_ok=True)
    for p in sweep.points:
        if p.name in created:
            (sweep_dir / p.name).mkdir(exist_ok=True)
            _atomic_write(sweep_dir / p.name / "config.toml", p.config.to_toml())
        elif p.name in updates:
            _atomic_write(sweep_dir / p.name / "config.toml", updates[p.name].to_toml())
    cmd = granpois_cmd or default_granpois_cmd()
    for name, text in ((INDEX, index_csv(sweep)), (SWEEP_FILE, sweep_toml(sweep)),
                       (MAKEFILE, makefile(sweep, cmd))):
        if _atomic_write(sweep_dir / name, text):
            result.files_written.append(name)
    return result


def _grows(old, new) -> bool:
    """A run-length key may grow (0 = unlimited counts as the largest)."""
    old, new = float(old), float(new)
    return (new == 0 and old != 0) or (old != 0 and new > old)


def default_granpois_cmd() -> str:
    """How the generated Makefile and job script call granpois: this interpreter, so its environment."""
    return f"{shlex.quote(sys.executable)} -m granpois"


def index_csv(sweep: Sweep) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["index", "name", *sweep.keys, "config_hash"])
    for p in sweep.points:
        w.writerow([p.index, p.name, *(_csv_value(p.values[k]) for k in sweep.keys), p.config.hash()])
    return buf.getvalue()


def _csv_value(v) -> str:
    return repr(v) if isinstance(v, float) else str(v)


def sweep_toml(sweep: Sweep) -> str:
    import tomli_w

    doc = {
        "source": sweep.source,
        "overrides": list(sweep.overrides),
        "points": len(sweep.points),
        "keys": sweep.keys,
        "analyses": sweep.analyses,
        "slurm": sweep.slurm,
        "base": {k: v for k, v in sweep.base.items()},
        "axes": [{"keys": list(a.keys), "values": [list(v) for v in a.values]} for a in sweep.axes],
    }
    head = ("# granpois sweep: the expanded sweep (written by `granpois sweep`; re-expanding the same config "
            "leaves it unchanged)\n")
    return head + tomli_w.dumps(doc)


def read_sweep_dir(sweep_dir: str | Path) -> tuple[dict, list[dict]]:
    """sweep.toml and the index rows (dicts of strings) of an expanded sweep directory."""
    sweep_dir = Path(sweep_dir)
    if not (sweep_dir / SWEEP_FILE).exists() or not (sweep_dir / INDEX).exists():
        raise RunDirError(f"{sweep_dir}: not a sweep directory (no {SWEEP_FILE} / {INDEX}); expand one with "
                          "`granpois sweep CONFIG --out DIR`")
    try:
        doc = tomllib.loads((sweep_dir / SWEEP_FILE).read_text())
    except tomllib.TOMLDecodeError as exc:
        raise RunDirError(f"{sweep_dir / SWEEP_FILE}: unreadable ({exc})") from None
    with open(sweep_dir / INDEX, newline="") as f:
        rows = list(csv.DictReader(f))
    return doc, rows


def makefile(sweep: Sweep, granpois_cmd: str) -> str:
    """The sweep's Makefile: target pN runs or resumes point N, then its analyses (a no-op when done)."""
    targets = [f"p{p.index}" for p in sweep.points]
    lines = [
        f"# Generated by `granpois sweep` from {sweep.source}: do not edit, re-expand the sweep instead.",
        "#   make -j2        run every point (run or resume, then its analyses), then collect.csv",
        "#   make -k -j2     the same, going on past failed points",
        "#   make p3         one point (index 3 in index.csv)",
        "#   make status     each point's state; make collect: collect.csv from the finished points",
        "# Target names are indices because point names contain '=', which make reads as an assignment.",
        f"GRANPOIS ?= {granpois_cmd}",
        "",
        "POINTS := " + " ".join(targets),
        "",
        ".PHONY: all points collect status $(POINTS)",
        "",
        "all: points",
        "\t@$(GRANPOIS) collect .",
        "",
        "points: $(POINTS)",
        "",
        "collect:",
        "\t@$(GRANPOIS) collect .",
        "",
        "status:",
        "\t@$(GRANPOIS) status .",
        "",
    ]
    for p, target in zip(sweep.points, targets):
        lines += [f"{target}:", f"\t@$(GRANPOIS) sweep-point {shlex.quote(p.name)}", ""]
    return "\n".join(lines)


# --- the state of a point ------------------------------------------------------------------------------
def read_state(point_dir: Path) -> dict:
    path = Path(point_dir) / STATE_FILE
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        return {}
    except (tomllib.TOMLDecodeError, UnicodeDecodeError):
        return {"state": "unknown", "reason": f"{STATE_FILE} unreadable"}


def write_state(point_dir: Path, state: dict) -> None:
    import tomli_w

    state = {k: v for k, v in state.items() if v is not None}
    state["updated"] = _now()
    _atomic_write(Path(point_dir) / STATE_FILE, tomli_w.dumps(state))


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


def _signature(path: Path) -> list:
    """Size and modification time of a file: changes whenever the run writes it."""
    try:
        st = path.stat()
    except FileNotFoundError:
        return []
    return [st.st_size, st.st_mtime_ns]


def _text_hash(path: Path) -> str:
    import hashlib

    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def _checkpoint_info(point_dir: Path) -> dict | None:
    """t, finished, pair collisions of the newest readable checkpoint (None if there is none)."""
    import h5py

    from .engine import codes

    for name in ("checkpoint.h5", "checkpoint.prev.h5"):
        path = point_dir / name
        if not path.exists():
            continue
        try:
            with h5py.File(path, "r") as f:
                acc = f["state/acc"][()]
                counts = f["state/counts"][()]
                return {"t": float(acc[codes.A_TNOW]), "finished": bool(f["driver"].attrs.get("finished", 0)),
                        "pairs": int(counts[codes.C_PAIR]), "n": int(f["state/P"].shape[0]), "file": name}
        except (OSError, KeyError):
            continue
    return None


class _Lock:
    """An exclusive flock on point.lock: one process works on a point at a time (Linux maps flock to NFS
    locks, so this holds across the nodes of a cluster too); released when the process ends, however."""

    def __init__(self, point_dir: Path):
        self.path = Path(point_dir) / LOCK_FILE
        self.fd = None

    def acquire(self, wait_s: float = 2.0) -> bool:
        import fcntl

        self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        deadline = time.monotonic() + wait_s  # `status` takes a shared lock for an instant: wait it out
        while True:
            try:
                fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                return True
            except OSError:
                if time.monotonic() > deadline:
                    os.close(self.fd)
                    self.fd = None
                    return False
                time.sleep(0.05)

    def release(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


def is_locked(point_dir: Path) -> bool:
    """True if some process holds the point's lock (a runner is working on it)."""
    import fcntl

    path = Path(point_dir) / LOCK_FILE
    try:
        fd = os.open(path, os.O_RDONLY)
    except FileNotFoundError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        return False
    except OSError:
        return True
    finally:
        os.close(fd)


def _slurm_id() -> str | None:
    env = os.environ
    if env.get("SLURM_ARRAY_JOB_ID") and env.get("SLURM_ARRAY_TASK_ID"):
        return f"{env['SLURM_ARRAY_JOB_ID']}_{env['SLURM_ARRAY_TASK_ID']}"
    return env.get("SLURM_JOB_ID")


# --- running a point --------------------------------------------------------------------------------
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


def _analysis_done(point_dir: Path, state: dict, name: str, args: str, run_sig: list) -> bool:
    done = state.get("analyses", {}).get(name)
    return (bool(done) and done.get("args") == args and done.get("run") == run_sig
            and (point_dir / ANALYSES[name]).exists())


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
    lock = _Lock(point_dir)
    if not lock.acquire():
        say("another process is working on this point; skipped (exit 75: try again later)")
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
        cfg_hash = _text_hash(point_dir / "config.toml")
        if (state.get("state") == "done" and state.get("config") == cfg_hash
                and state.get("run") == _signature(point_dir / "checkpoint.h5")
                and all(_analysis_done(point_dir, state, a, args, state.get("run")) for a, args in analyses.items())):
            say(f"done (t = {state.get('t', 0):.6g}); nothing to do")
            return EXIT_DONE
        if state.get("state") == "failed" and state.get("kind") == "engine" and not retry:
            say(f"failed earlier: {state.get('reason')}; not run again (the engine is deterministic). "
                f"`granpois sweep-point --retry {point_dir}` runs it anyway")
            return EXIT_FAILED
        base = {"state": "running", "step": "run", "pid": os.getpid(), "host": socket.gethostname(),
                "slurm_job": _slurm_id(), "started": _now(), "attempts": int(state.get("attempts", 0)) + 1,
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
    from .errors import EngineError, GranpoisError
    from .simulation import Interrupted, Run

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
        run_sig = _signature(point_dir / "checkpoint.h5")
        state["run"] = run_sig
        for analysis, args in analyses.items():
            if _analysis_done(point_dir, state, analysis, args, run_sig):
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
        info = _checkpoint_info(point_dir)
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
    from .engine import codes

    cfg, s = sim.config, sim.system
    before_t = cfg.t_end == 0 or s.t < cfg.t_end
    before_pairs = cfg.collisions_per_particle == 0 or s.counts[codes.C_PAIR] < cfg.collisions_per_particle * s.n
    return before_t and before_pairs


def _run_analysis(point_dir: Path, analysis: str, args: str) -> tuple[int, str | None]:
    """`granpois <analysis> POINT_DIR <args>` through the analysis registry; (exit code, the error or None)."""
    from .analysis import registry
    from .errors import GranpoisError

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


# --- status and collect --------------------------------------------------------------------------------
@dataclasses.dataclass
class PointStatus:
    index: int
    name: str
    values: dict
    state: str  # pending, running, checkpointed, done, failed
    detail: str
    t: float | None = None


def point_status(point_dir: Path, analyses: dict | None = None) -> tuple[str, str, float | None]:
    """(state, detail, t) of one point from point.toml, its lock and its checkpoint."""
    point_dir = Path(point_dir)
    if not point_dir.is_dir():
        return "pending", "not expanded (directory missing)", None
    st = read_state(point_dir)
    state = st.get("state")
    if (state == "done" and not is_locked(point_dir) and st.get("run") == _signature(point_dir / "checkpoint.h5")
            and (analyses is None or all(_analysis_done(point_dir, st, a, args, st.get("run"))
                                         for a, args in analyses.items()))):
        return "done", f"t = {st.get('t', 0):.6g}", st.get("t")  # the common case, without opening HDF5
    info = _checkpoint_info(point_dir)
    t = info["t"] if info else None
    at = f"t = {t:.6g}" if t is not None else "no checkpoint yet"
    if is_locked(point_dir):
        where = f"{st.get('host', '?')} pid {st.get('pid', '?')}"
        if st.get("slurm_job"):
            where += f", slurm job {st['slurm_job']}"
        return "running", f"{st.get('step', 'run')} on {where}; last checkpoint {at}", t
    if state == "failed":
        return "failed", f"exit {st.get('exit_code', '?')} in {st.get('step', '?')}: {st.get('reason', '?')}", t
    if info is None:
        if state == "running":
            return "pending", "started but no checkpoint yet (process gone)", None
        return "pending", "", None
    if info["finished"]:
        return "checkpointed", f"run done at {at}; analyses pending", t
    if state == "running":
        return "checkpointed", f"{at} (its process is gone: killed?); running it again resumes", t
    if state == "interrupted":
        return "checkpointed", f"{at} ({st.get('reason', 'interrupted')}); running it again resumes", t
    return "checkpointed", at, t


def status(sweep_dir: str | Path) -> list[PointStatus]:
    sweep_dir = Path(sweep_dir)
    doc, rows = read_sweep_dir(sweep_dir)
    analyses = doc.get("analyses", {"bin": ""})
    keys = doc.get("keys", [])
    out = []
    for row in rows:
        state, detail, t = point_status(sweep_dir / row["name"], analyses)
        out.append(PointStatus(int(row["index"]), row["name"], {k: row.get(k) for k in keys}, state, detail, t))
    return out


SUMMARY_SECTIONS = ("flow", "centre", "mean_free_path")


def flatten_summary(doc: dict) -> dict:
    """The numbers of a summary.toml as CSV columns: flow, centre and mean-free-path values by name,
    wall values as <wall>.<name>, and the window."""
    out = {}
    for section in SUMMARY_SECTIONS:
        for key, value in doc.get(section, {}).items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                out[key] = value
    for wall, values in doc.get("walls", {}).items():
        for key, value in values.items():
            if isinstance(value, (int, float, str)) and not isinstance(value, bool):
                out[f"{wall}.{key}"] = value
    window = doc.get("window", {})
    for key in ("t_from", "t_to", "frames"):
        if key in window:
            out[f"window.{key}"] = window[key]
    out["bin_warnings"] = len(doc.get("warnings", []))
    return out


def collect(sweep_dir: str | Path, out: str | Path | None = None,
            columns: list[str] | None = None) -> tuple[Path, int, int]:
    """Gather every point's summary.toml into one CSV (one row per point, pending and failed ones with
    empty values); returns (path, points, points with a summary)."""
    sweep_dir = Path(sweep_dir)
    doc, rows = read_sweep_dir(sweep_dir)
    keys = doc.get("keys", [])
    statuses = {s.name: s for s in status(sweep_dir)}
    table, names = [], []
    for row in rows:
        pdir = sweep_dir / row["name"]
        values = {}
        path = pdir / "summary.toml"
        if path.exists():
            try:
                values = flatten_summary(tomllib.loads(path.read_text()))
            except tomllib.TOMLDecodeError:
                values = {}
        for k in values:
            if k not in names:
                names.append(k)
        s = statuses[row["name"]]
        table.append((row, s, values))
    if columns:
        unknown = [c for c in columns if c not in names and c not in keys]
        if unknown and names:
            raise ConfigError(f"--columns: no column {unknown[0]!r} in the summaries; there are: {', '.join(names)}")
        names = [c for c in columns if c not in keys]
    out = Path(out) if out else sweep_dir / COLLECT_FILE
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    have = sum(1 for _, _, v in table if v)
    buf.write(f"# granpois collect of {sweep_dir}: {len(table)} points, {have} with summary.toml (granpois bin); "
              "units as in summary.toml (d = m = g = 1); <name>_err = standard error\n")
    w.writerow(["index", "name", *keys, "state", *names])
    for row, s, values in table:
        w.writerow([row["index"], row["name"], *(row.get(k, "") for k in keys), s.state,
                    *(_csv_value(values[c]) if c in values else "" for c in names)])
    out.parent.mkdir(parents=True, exist_ok=True)
    _atomic_write(out, buf.getvalue())
    return out, len(table), have
