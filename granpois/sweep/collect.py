"""What a sweep has done: each point's state (`status`), one summary line, and `collect` into one CSV table.

The state comes from point.toml, the point's lock and its checkpoint (granpois.io.checkpoint); nothing
here runs or changes a point.
"""

from __future__ import annotations

import csv
import dataclasses
import io
from pathlib import Path

from ..config import tomllib
from ..errors import ConfigError
from ..io.files import atomic_write_text
from .expand import read_sweep_dir
from .spec import COLLECT_FILE, csv_value
from .state import analysis_done, is_locked, read_state, signature


@dataclasses.dataclass
class PointStatus:
    """A point's state as `granpois status` shows it."""

    index: int
    name: str
    values: dict
    state: str  # pending, running, checkpointed, done, failed
    detail: str
    t: float | None = None


def point_status(point_dir: Path, analyses: dict | None = None) -> tuple[str, str, float | None]:
    """(state, detail, t) of one point from point.toml, its lock and its checkpoint."""
    from ..io.checkpoint import checkpoint_info

    point_dir = Path(point_dir)
    if not point_dir.is_dir():
        return "pending", "not expanded (directory missing)", None
    st = read_state(point_dir)
    state = st.get("state")
    if (state == "done" and not is_locked(point_dir) and st.get("run") == signature(point_dir / "checkpoint.h5")
            and (analyses is None or all(analysis_done(point_dir, st, a, args, st.get("run"))
                                         for a, args in analyses.items()))):
        return "done", f"t = {st.get('t', 0):.6g}", st.get("t")  # the common case, without opening HDF5
    info = checkpoint_info(point_dir)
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
    """Every point's state, in index order."""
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
                    *(csv_value(values[c]) if c in values else "" for c in names)])
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out, buf.getvalue())
    return out, len(table), have


def summary_line(sweep_dir: str | Path, rows: list[PointStatus]) -> str:
    """One line: how many points are done, failed (each with its reason) and pending (the rest: not
    started, running or checkpointed)."""
    done = [r for r in rows if r.state == "done"]
    failed = [r for r in rows if r.state == "failed"]
    rest = [r for r in rows if r.state not in ("done", "failed")]
    reasons = f" ({'; '.join(f'{r.name}: {r.detail}' for r in failed)})" if failed else ""
    kinds = {s: sum(r.state == s for r in rest) for s in ("running", "checkpointed")}
    detail = ", ".join(f"{n} {s}" for s, n in kinds.items() if n)
    return (f"{sweep_dir}: {len(rows)} points: {len(done)} done, {len(failed)} failed{reasons}, {len(rest)} pending"
            + (f" ({detail})" if detail else ""))
