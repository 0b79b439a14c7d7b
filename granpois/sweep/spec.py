"""A sweep config read: its base point, its axes (lists, ranges, zip groups), analyses and SLURM defaults.

`read` parses a config with a [sweep] table (granpois.sweep describes the format) and resolves every
point to a granpois.config.Config, named by its swept values; nothing is written. The file names of
an expanded sweep directory are defined here too, since every other module of the package uses them.
"""

from __future__ import annotations

import dataclasses
import math
import shlex
from pathlib import Path

from .. import config as _config
from ..analysis import registry
from ..config import read_toml
from ..errors import ConfigError

INDEX = "index.csv"
SWEEP_FILE = "sweep.toml"
MAKEFILE = "Makefile"
STATE_FILE = "point.toml"
COLLECT_FILE = "collect.csv"
ANALYSES = {name: a.summary for name, a in registry.ANALYSES.items()}  # name -> the file that marks it done
EXTENDABLE = ("t_end", "collisions_per_particle")  # `--extend` lets these grow in an existing point
MAX_NAME = 200  # characters of a point directory name (file systems allow 255 bytes)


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


def csv_value(v) -> str:
    return repr(v) if isinstance(v, float) else str(v)
