"""Expansion of a sweep: one run directory per point, index.csv, sweep.toml and the Makefile.

`expand` checks every point against what the sweep directory already holds before it writes anything;
expanding the same sweep again rewrites nothing. `read_sweep_dir` reads an expanded directory back.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import shlex
import sys
from pathlib import Path

from .. import config as _config
from ..config import tomllib
from ..errors import EXIT_FAILED, EXIT_USAGE, ConfigError, RunDirError
from ..io.files import write_if_changed
from .spec import EXTENDABLE, INDEX, MAKEFILE, SWEEP_FILE, Point, Sweep, csv_value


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
            write_if_changed(sweep_dir / p.name / "config.toml", p.config.to_toml())
        elif p.name in updates:
            write_if_changed(sweep_dir / p.name / "config.toml", updates[p.name].to_toml())
    cmd = granpois_cmd or default_granpois_cmd()
    for name, text in ((INDEX, index_csv(sweep)), (SWEEP_FILE, sweep_toml(sweep)),
                       (MAKEFILE, makefile(sweep, cmd))):
        if write_if_changed(sweep_dir / name, text):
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
        w.writerow([p.index, p.name, *(csv_value(p.values[k]) for k in sweep.keys), p.config.hash()])
    return buf.getvalue()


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
    """The sweep's Makefile: target pN runs or resumes point N, then its analyses (a no-op when done).

    A point that fails is recorded as failed in its point.toml and its target succeeds, so every other
    point still runs; `all` then writes collect.csv and prints one summary line (`granpois status
    --summary`), which exits non-zero when a point failed or is not done. An interrupted point (exit
    75, Ctrl-C) stops make."""
    targets = [f"p{p.index}" for p in sweep.points]
    lines = [
        f"# Generated by `granpois sweep` from {sweep.source}: do not edit, re-expand the sweep instead.",
        "#   make -j2        run every point (run or resume, then its analyses), collect.csv, one summary line",
        "#   make p3         one point (index 3 in index.csv)",
        "#   make status     each point's state; make collect: collect.csv from the finished points",
        "# Target names are indices because point names contain '=', which make reads as an assignment.",
        "# A failed point (exit 1 or 2) is recorded in its point.toml and does not stop the others; the",
        "# summary at the end exits non-zero if any point failed or is not done.",
        f"GRANPOIS ?= {granpois_cmd}",
        "",
        "POINTS := " + " ".join(targets),
        "",
        ".PHONY: all points collect status $(POINTS)",
        "",
        "all: points",
        "\t@$(GRANPOIS) collect .",
        "\t@$(GRANPOIS) status \"$(CURDIR)\" --summary",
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
        run = f"$(GRANPOIS) sweep-point {shlex.quote(p.name)}"
        lines += [f"{target}:", f"\t@{run}; rc=$$?; [ $$rc -eq {EXIT_FAILED} ] || [ $$rc -eq {EXIT_USAGE} ] || exit $$rc", ""]
    return "\n".join(lines)
