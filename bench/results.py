"""Where the suites keep their numbers: one JSON (and a CSV of its table) per suite in bench/results/.

A suite rewrites only its own files and then regenerates docs/performance.md from all of them, so
each section of the document keeps the latest measured results of its own suite.
"""

from __future__ import annotations

import csv
import datetime
import json
import math
from pathlib import Path

RESULTS_DIR = Path("bench/results")
DOC_PATH = Path("docs/performance.md")


def _finite(x):
    """JSON has no NaN/inf: store them as None."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    return x


def save(suite: str, data: dict, rows: list[dict] | None = None, results_dir: Path | None = None) -> Path:
    """Write <suite>.json (and <suite>.csv from rows of equal keys); returns the JSON path."""
    results_dir = results_dir or RESULTS_DIR
    results_dir.mkdir(parents=True, exist_ok=True)
    if "machine" in data and "suite_wall_s" not in data:  # from the suite's start (it described the machine) to now
        started = datetime.datetime.fromisoformat(data["machine"]["date"])
        data = {**data, "suite_wall_s": (datetime.datetime.now().astimezone() - started).total_seconds()}
    path = results_dir / f"{suite}.json"
    path.write_text(json.dumps(_finite(data), indent=1) + "\n")
    if rows:
        with open(results_dir / f"{suite}.csv", "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    return path


def load_all(results_dir: Path | None = None) -> dict:
    """suite name -> its JSON, for every suite that has run."""
    results_dir = results_dir or RESULTS_DIR
    return {p.stem: json.loads(p.read_text()) for p in sorted(results_dir.glob("*.json"))}


def regenerate(results_dir: Path | None = None, doc_path: Path | None = None) -> Path:
    """Rewrite docs/performance.md from every suite's latest JSON."""
    from .report import render

    doc_path = doc_path or DOC_PATH
    doc_path.parent.mkdir(parents=True, exist_ok=True)
    doc_path.write_text(render(load_all(results_dir)))
    return doc_path


def publish(suite: str, data: dict, rows: list[dict] | None = None) -> None:
    """save + regenerate, with a line saying where things went."""
    path = save(suite, data, rows)
    doc = regenerate()
    print(f"written: {path}{' and ' + str(path.with_suffix('.csv')) if rows else ''}; regenerated {doc}")
