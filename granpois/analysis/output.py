"""Output files of the analyses (bin, vdf, spectrum): CSV tables and summary TOML with provenance.

Every file is replaced atomically (granpois.io.files): a reader sees an earlier analysis' file or this
one's, never a half-written one. A CSV table is comment lines ("# ...": what, of which run, options,
units), one line of column names, then rows; values are written by `fmt` (10 significant digits, nan,
empty for None, RFC 4180 quoting of text holding a comma or a quote). A summary TOML starts with a
provenance table (`provenance`): the command as given, granpois' version, the run directory, the
run's config hash, when it was written and which files it wrote; an earlier summary's provenance is
read back by `previous`. Only numpy is imported at module level.
"""

from __future__ import annotations

import datetime
import os
from pathlib import Path

import numpy as np

from ..io import files


# --- CSV ----------------------------------------------------------------------------------------
def fmt(x) -> str:
    """One CSV value: "" for None, text as is (quoted if it holds a comma or a quote), integers exactly,
    other numbers with 10 significant digits ("nan" if not finite)."""
    if x is None:
        return ""
    if isinstance(x, (str, np.str_)):
        text = str(x)
        return '"' + text.replace('"', '""') + '"' if ("," in text or '"' in text) else text
    if isinstance(x, (bool, np.bool_, int, np.integer)):
        return str(int(x))
    x = float(x)
    return f"{x:.10g}" if np.isfinite(x) else "nan"


def row(values) -> str:
    """One CSV line (no newline) of `values`, each by `fmt`."""
    return ",".join(fmt(v) for v in values)


def csv_text(comments, columns, rows) -> str:
    """A whole table: comment lines (without their "# "), the column names, then `rows` (lists of values
    for `row`, or lines already joined)."""
    head = "".join(f"# {c}\n" for c in comments) + ",".join(columns) + "\n"
    body = "".join((r if isinstance(r, str) else row(r)) + "\n" for r in rows)
    return head + body


class StreamedTable:
    """A CSV table written row by row to a temporary file beside `path` (granpois.io.files.temporary_name)
    and moved into place by `commit()`, or removed by `abort()`: memory does not grow with the table."""

    def __init__(self, path: Path, comments, columns):
        self.path = Path(path)
        self._tmp = files.temporary_name(self.path)
        self._fh = open(self._tmp, "w", encoding="utf-8", newline="")
        self._fh.write(csv_text(comments, columns, ()))

    def write(self, values) -> None:
        self._fh.write(row(values) + "\n")

    def commit(self) -> None:
        self._fh.close()
        os.replace(self._tmp, self.path)

    def abort(self) -> None:
        self._fh.close()
        self._tmp.unlink(missing_ok=True)


# --- TOML ---------------------------------------------------------------------------------------
def clean(x):
    """A TOML-ready copy: numpy scalars -> Python, tuples -> lists, None dropped (TOML has no null)."""
    if isinstance(x, dict):
        return {k: clean(v) for k, v in x.items() if v is not None}
    if isinstance(x, (list, tuple)):
        return [clean(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    return x


def toml_text(doc: dict) -> str:
    import tomli_w

    return tomli_w.dumps(clean(doc))


def now() -> str:
    """The time of writing, UTC, to the second (ISO 8601)."""
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def provenance(command: str, run, outputs, resolved_command: str | None = None) -> dict:
    """The provenance table of a summary: command (as given), resolved_command (the same analysis with
    every automatic choice made explicit; left out if None), granpois_version, run_dir, config_hash,
    written (now), outputs (file names)."""
    from .. import __version__

    return {"command": command, "resolved_command": resolved_command, "granpois_version": __version__,
            "run_dir": str(run.dir), "config_hash": str(run.parameters.get("config_hash", "")), "written": now(),
            "outputs": list(outputs)}


def previous(path, table: str) -> dict | None:
    """The provenance table `table` of an earlier summary at `path`; None if there is no such file, or
    it cannot be read or lacks the table."""
    from ..config import tomllib

    try:
        old = tomllib.loads(Path(path).read_text()).get(table)
    except (OSError, tomllib.TOMLDecodeError):
        return None
    return old if isinstance(old, dict) else None


def describe(names, old: dict | None) -> str:
    """"a, b (from `command`, written time)" for files of an earlier analysis with provenance `old`."""
    text = ", ".join(names)
    if old and "command" in old and "written" in old:
        text += f" (from `{old['command']}`, written {old['written']})"
    return text


# --- writing ------------------------------------------------------------------------------------
def write_all(run_dir, texts: dict, stale=()) -> list:
    """Write name -> text into run_dir, each file atomically, in order (the summary last, so that it
    only ever describes files already written); then remove the files named in `stale` that this call
    did not write (an earlier analysis' outputs). Returns the paths written."""
    run_dir = Path(run_dir)
    paths = []
    for name, text in texts.items():
        path = run_dir / name
        files.atomic_write_text(path, text)
        paths.append(path)
    for name in stale:
        if name not in texts and (run_dir / name).exists():
            (run_dir / name).unlink()
    return paths
