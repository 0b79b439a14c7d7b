"""Run configuration: TOML file -> validated, frozen `Config`.

Units: particle diameter d = 1, mass m = 1; the gravity g along +x sets the time unit sqrt(d/g)
(g = 1 by default). All sizes are multiples of d, all times multiples of sqrt(d/g).

Keys are flat (sweeps and `--set` address them by name). Every key, its default and its range is in
`KEYS` below and in the README's config reference. Validation happens once, here; a bad value raises
`ConfigError` naming the key, the value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import math
from pathlib import Path

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

from .errors import ConfigError

RUN_CONTROL = ("t_end", "collisions_per_particle", "frame_dt", "checkpoint_dt", "checkpoint_wall_s", "max_memory_gb")
GEOMETRIES = ("channel", "plates", "duct", "periodic")
FRAMES = ("auto", "comoving", "lab")
NATURAL_DIM = {"channel": 2, "plates": 3, "duct": 3}

# name: (type, default, one-line description with the allowed range)
KEYS: dict[str, tuple[type, object, str]] = {
    "geometry": (str, "channel", "channel (2D), plates (3D), duct (3D) or periodic (2D/3D, no walls)"),
    "dim": (int, 0, "2 or 3; only for geometry = periodic (0 = natural dimension of the geometry)"),
    "e_n": (float, 0.99, "particle-particle normal restitution, in [0, 1]"),
    "e_w": (float, 1.0, "wall normal restitution, in [0, 1]"),
    "beta_w": (float, -0.5, "wall tangential restitution of the stream-wise (x) component, in [-1, 1]"),
    "beta_w_span": (float, math.nan, "3D wall tangential restitution of the span-wise component, in [-1, 1]; default = beta_w"),
    "nu": (float, 0.1, "volume (area) fraction, > 0 and at most what the square/cubic lattice places"),
    "W_d": (float, 20.0, "channel width W/d (wall to wall in y), > 1 with walls, >= 3 when periodic"),
    "L_W": (float, 2.0, "stream-wise length L/W (periodic x), L >= 3 d"),
    "D_W": (float, 1.0, "3D depth D/W (z), > 1/W with walls (duct), D >= 3 d when periodic (plates)"),
    "g": (float, 1.0, "gravity along +x, >= 0 (0 = no driving)"),
    "t_c": (float, 1e-9, "TC-model contact duration, >= 0 (0 switches the TC model off)"),
    "seed": (int, 1, "random seed of the initial velocities and lattice-site choice, >= 0"),
    "T0": (float, 1.0, "initial granular temperature, > 0"),
    "t_end": (float, 100.0, "simulation time at which the run stops, >= 0 (0 = no time limit)"),
    "collisions_per_particle": (float, 0.0, "stop after this many pair collisions per particle, >= 0 (0 = no limit)"),
    "frame_dt": (float, 1.0, "simulation time between frames written to run.h5, > 0"),
    "checkpoint_dt": (float, 50.0, "simulation time between checkpoints, > 0"),
    "checkpoint_wall_s": (float, 300.0, "wall-clock seconds between checkpoints, > 0"),
    "cell_size": (float, 0.0, "cell side in d, >= 1 (0 = chosen from the density)"),
    "cell_aspect": (float, 0.0, "stream-wise cell side / cell_size, >= 1 (0 = 3 in 2D and 2 in 3D with walls, g > 0 and reference_frame = lab, else 1)"),
    "reference_frame": (str, "auto", "the frame the engine simulates in: comoving (follows the mean stream-wise flow, re-boosted as it accelerates), lab, or auto (comoving with walls and g > 0)"),
    "stress_bins": (int, 0, "bins across the channel (y) in which the engine sums the collisional stress, >= 0 (0 = off); needs walls in y"),
    "max_memory_gb": (float, 0.0, "refuse to start a run whose estimated memory exceeds this many GB, >= 0 (0 = the machine's memory)"),
}


@dataclasses.dataclass(frozen=True)
class Config:
    """A validated run configuration; derived geometry is computed from the keys."""

    geometry: str
    dim: int
    e_n: float
    e_w: float
    beta_w: float
    beta_w_span: float
    nu: float
    W_d: float
    L_W: float
    D_W: float
    g: float
    t_c: float
    seed: int
    T0: float
    t_end: float
    collisions_per_particle: float
    frame_dt: float
    checkpoint_dt: float
    checkpoint_wall_s: float
    cell_size: float
    cell_aspect: float
    reference_frame: str
    stress_bins: int
    max_memory_gb: float

    # --- derived geometry -------------------------------------------------
    @property
    def box(self) -> tuple[float, ...]:
        """Box edges (L, W) or (L, W, D) in units of d."""
        W = self.W_d
        edges = (self.L_W * W, W) if self.dim == 2 else (self.L_W * W, W, self.D_W * W)
        return edges

    @property
    def walls(self) -> tuple[bool, ...]:
        """Per axis: True if the axis is bounded by walls, False if periodic."""
        if self.geometry == "channel":
            return (False, True)
        if self.geometry == "plates":
            return (False, True, False)
        if self.geometry == "duct":
            return (False, True, True)
        return (False,) * self.dim

    @property
    def volume(self) -> float:
        return math.prod(self.box)

    @property
    def particle_volume(self) -> float:
        return math.pi / 4 if self.dim == 2 else math.pi / 6

    @property
    def n_particles(self) -> int:
        return max(1, int(round(self.nu * self.volume / self.particle_volume)))

    @property
    def nu_realised(self) -> float:
        return self.n_particles * self.particle_volume / self.volume

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def to_toml(self) -> str:
        import tomli_w

        return tomli_w.dumps(self.to_dict())

    def hash(self) -> str:
        """Short hash of the physics of a run: every key except run length and output cadences,
        which do not change the trajectory (so `resume --until` keeps the hash)."""
        canon = "\n".join(f"{k}={v!r}" for k, v in sorted(self.to_dict().items()) if k not in RUN_CONTROL)
        return hashlib.sha256(canon.encode()).hexdigest()[:16]

    def replace(self, **changes) -> "Config":
        return from_dict({**self.to_dict(), **changes}, source="override")


def _fail(key: str, value, allowed: str, source: str) -> None:
    raise ConfigError(f"{source}: {key} = {value!r}: {allowed}")


def _coerce(key: str, value, source: str):
    kind = KEYS[key][0]
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            _fail(key, value, "must be a number", source)
        value = float(value)
        if math.isnan(value) and key != "beta_w_span":
            _fail(key, value, "must be a finite number", source)
        if math.isinf(value):
            _fail(key, value, "must be finite", source)
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            _fail(key, value, "must be an integer", source)
        return value
    if not isinstance(value, str):
        _fail(key, value, "must be a string", source)
    return value


def _check_ranges(c: dict, source) -> None:
    """Range checks that name the key (and where its value came from: source(key)); geometry-dependent
    ones included."""

    def need(ok: bool, key: str, allowed: str) -> None:
        if not ok:
            _fail(key, c[key], allowed, source(key))

    need(c["geometry"] in GEOMETRIES, "geometry", f"allowed: {', '.join(GEOMETRIES)}")
    for key in ("e_n", "e_w"):
        need(0.0 <= c[key] <= 1.0, key, "allowed range [0, 1]")
    need(-1.0 <= c["beta_w"] <= 1.0, "beta_w", "allowed range [-1, 1]")
    span = c["beta_w_span"]
    need(math.isnan(span) or -1.0 <= span <= 1.0, "beta_w_span", "allowed range [-1, 1]")
    need(0.0 < c["nu"] < 1.0, "nu", "allowed range (0, 1)")
    need(c["g"] >= 0.0, "g", "must be >= 0 (gravity acts along +x)")
    need(c["t_c"] >= 0.0, "t_c", "must be >= 0 (0 switches the TC model off)")
    need(c["seed"] >= 0, "seed", "must be >= 0")
    need(c["T0"] > 0.0, "T0", "must be > 0")
    need(c["t_end"] >= 0.0, "t_end", "must be >= 0")
    need(c["collisions_per_particle"] >= 0.0, "collisions_per_particle", "must be >= 0")
    if c["t_end"] == 0.0 and c["collisions_per_particle"] == 0.0:
        _fail("t_end", 0.0, "set t_end > 0 or collisions_per_particle > 0 (the run needs an end)", source("t_end"))
    for key in ("frame_dt", "checkpoint_dt", "checkpoint_wall_s"):
        need(c[key] > 0.0, key, "must be > 0")
    need(c["cell_size"] == 0.0 or c["cell_size"] >= 1.0, "cell_size", "must be 0 (auto) or >= 1 (d)")
    need(c["cell_aspect"] == 0.0 or c["cell_aspect"] >= 1.0, "cell_aspect", "must be 0 (auto) or >= 1")
    need(c["reference_frame"] in FRAMES, "reference_frame", f"allowed: {', '.join(FRAMES)}")
    need(c["stress_bins"] >= 0, "stress_bins", "must be >= 0 (0 = off)")
    need(c["max_memory_gb"] >= 0, "max_memory_gb", "must be >= 0 (0 = the machine's memory)")
    need(c["stress_bins"] == 0 or c["geometry"] != "periodic", "stress_bins",
         "needs walls in y (geometry channel, plates or duct); use 0 for periodic")
    _check_dim_and_sizes(c, need)


def _check_dim_and_sizes(c: dict, need) -> None:
    geometry = c["geometry"]
    if geometry == "periodic":
        need(c["dim"] in (0, 2, 3), "dim", "allowed: 2 or 3")
        c["dim"] = c["dim"] or 2
    else:
        natural = NATURAL_DIM[geometry]
        need(c["dim"] in (0, natural), "dim", f"geometry {geometry} is {natural}D; dim applies to periodic only")
        c["dim"] = natural
    if c["dim"] == 2:  # 2D walls have no span-wise component; the resolved config repeats beta_w
        need(math.isnan(c["beta_w_span"]) or c["beta_w_span"] == c["beta_w"], "beta_w_span",
             "applies to 3D walls only (plates, duct)")
    if math.isnan(c["beta_w_span"]):
        c["beta_w_span"] = c["beta_w"]
    # Neighbourhood search needs >= 3 cells of side >= d along every periodic axis;
    # a walled axis needs room for a particle between its walls.
    need(c["W_d"] > (1.0 if geometry != "periodic" else 3.0) and math.isfinite(c["W_d"]), "W_d",
         "must exceed 1 with walls (particles must fit) and be >= 3 when periodic (3 cells of side d)")
    need(c["L_W"] > 0 and c["L_W"] * c["W_d"] >= 3.0, "L_W", f"L = L_W*W must be >= 3 d (3 cells), W = {c['W_d']}")
    if c["dim"] == 3:
        depth = c["D_W"] * c["W_d"]
        if geometry == "duct":
            need(c["D_W"] > 0 and depth > 1.0, "D_W", f"D = D_W*W must exceed 1 d, W = {c['W_d']}")
        else:
            need(c["D_W"] > 0 and depth >= 3.0, "D_W", f"D = D_W*W must be >= 3 d (3 cells), W = {c['W_d']}")


def from_dict(raw: dict, source: str = "config", key_sources: dict | None = None) -> Config:
    """Validate a flat dict of keys (missing keys take their defaults). Errors name `source`, or
    key_sources[key] for the keys given there (`--set`)."""
    where = lambda key: (key_sources or {}).get(key, source)  # noqa: E731
    unknown = sorted(set(raw) - set(KEYS))
    if unknown:
        raise ConfigError(f"{where(unknown[0])}: {unknown_key(unknown[0])}")
    c = {key: _coerce(key, raw[key], where(key)) if key in raw else default for key, (_, default, _) in KEYS.items()}
    _check_ranges(c, where)
    return Config(**c)


def unknown_key(key: str) -> str:
    """'unknown key 'e_nn' (did you mean 'e_n'?); allowed keys: ...'"""
    close = difflib.get_close_matches(key, KEYS, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"unknown key {key!r}{hint}; allowed keys: {', '.join(KEYS)}"


def parse_override(text: str) -> tuple[str, object]:
    """Parse one `--set key=value`; the value is read as a TOML value, else as a bare string."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r}: expected key=value")
    key, value = (part.strip() for part in text.split("=", 1))
    if key not in KEYS:
        raise ConfigError(f"--set: {unknown_key(key)}")
    try:
        return key, tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        return key, value


def read_toml(path: Path) -> dict:
    """The raw TOML of a config file; a missing or malformed file is a ConfigError naming it."""
    try:
        return tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such config file") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not a TOML config (not UTF-8 text: byte {exc.start})") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None


def load(path: str | Path, overrides: list[str] = ()) -> Config:
    """Read a TOML config file, apply `--set` overrides, validate."""
    path = Path(path)
    raw = read_toml(path)
    if "sweep" in raw:
        raise ConfigError(f"{path}: this is a sweep config: granpois sweep {path}")
    nested = [k for k, v in raw.items() if isinstance(v, dict)]
    if nested:
        raise ConfigError(f"{path}: table [{nested[0]}] not allowed; keys are flat (e.g. e_n = 0.9)")
    key_sources = {}
    for text in overrides:
        key, value = parse_override(text)
        raw[key] = value
        key_sources[key] = "--set"
    return from_dict(raw, source=str(path), key_sources=key_sources)
