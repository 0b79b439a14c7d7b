"""`python -m granpois.thesis`: docs/THESIS.md, the thesis' findings beside ours, from whatever sweep points are done.

Reads the findings (configs/thesis/findings.toml) and the sweeps runs/thesis/<sweep>/ that
configs/thesis/<sweep>.toml expand into (`make thesis`); writes one Markdown table row per finding,
then the investigations of the disagreements. Nothing else is changed.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

from ..analysis import output
from ..errors import ConfigError
from . import figures, registry
from .findings import FINDINGS, NOT_RUN, RUNS, evaluate, load_findings

REPORT = Path("docs/THESIS.md")


def _cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              check=True, cwd=Path(__file__).parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


_WALL = re.compile(r"^(\S+ \S+)\s+(?:finished|stopped).* ([0-9.]+) s wall")


def run_times(runs: Path) -> dict:
    """Per chapter (the sweep names' prefix, e.g. ch3): the points with a log, their summed wall time (per
    point the last finished or stopped line of log.txt, whose wall time counts every earlier segment of
    the run too) and the first and last such line's time."""
    out: dict = {}
    for log in sorted(Path(runs).glob("*/*/log.txt")):
        chapter = log.parent.parent.name.split("_")[0]
        c = out.setdefault(chapter, {"points": 0, "wall_s": 0.0, "first": None, "last": None})
        c["points"] += 1
        ends = [m for m in map(_WALL.match, log.read_text().splitlines()) if m]
        if ends:
            c["wall_s"] += float(ends[-1].group(2))
            c["first"] = min(filter(None, (c["first"], ends[0].group(1))))
            c["last"] = max(filter(None, (c["last"], ends[-1].group(1))))
    return out


def runs_text(runs: Path) -> str:
    """One sentence per chapter: how many points, their summed run time and when they ran."""
    parts = [f"chapter {ch.removeprefix('ch')}: {c['points']} points, {c['wall_s'] / 60:.0f} min of run time summed over them (finished "
             f"between {c['first']} and {c['last']} UTC)" for ch, c in sorted(run_times(runs).items()) if c["first"]]
    return ("Runs behind this report — " + "; ".join(parts) + ". Run time is each point's wall time, with up to "
            "two points at once (`make -j2 thesis`).") if parts else ""


def investigated(items) -> dict:
    """Finding id -> the links to the investigations (of `items`) that name it in their `about`."""
    about: dict = {}
    for inv in items:
        for fid in inv.about:
            about.setdefault(fid, []).append(f"[investigated](#inv-{inv.id})")
    return about


def uninvestigated(results: list[dict], about: dict) -> list[str]:
    """The ids of the findings that differ and that no investigation names."""
    return [r["id"] for r in results if r["verdict"] == "differs" and r["id"] not in about]


def investigations_text(items, outcomes) -> str:
    """The investigations section: per investigation (`items`, their results `outcomes`) its title,
    status and text."""
    if not items:
        return ""
    lines = ["", "## Investigations of the disagreements", ""]
    for inv, res in zip(items, outcomes):
        lines += [f'<a id="inv-{inv.id}"></a>', "", f"### {inv.title}", "", f"*About:* {', '.join(inv.about)}. *Status:* **{res.status}**.", "",
                  res.text.strip(), ""]
    return "\n".join(lines)


def _tally(values) -> str:
    counts: dict = {}
    for v in values:
        counts[v] = counts.get(v, 0) + 1
    return ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))


def report(results: list[dict], runs: Path, findings_path: Path, note: str = "", figures_md: str = "") -> str:
    """The Markdown text of the report: a header (when, which commit, where the runs are, `note`, the
    counts of each verdict), one table row per finding, the `figures_md` section (figures.section), then
    the investigations; a differing finding that no investigation names is listed under the counts."""
    items = registry.registry()
    outcomes = [inv.run(Path(runs)) for inv in items]
    about = investigated(items)
    loose = uninvestigated(results, about)
    lines = [
        "# The thesis' findings against granpois",
        "",
        f"Written by `python -m granpois.thesis` (`make thesis-report`) on {output.now()} at commit {_commit()}, from "
        f"the sweeps in `{runs}/` (`make thesis` runs `configs/thesis/ch*.toml`: chapters 3-4 at reduced sizes, "
        f"chapter 5 at the thesis' size; the configs' comments give the thesis' sizes) and the findings in `{findings_path}`.",
        "",
        "Verdicts: **agrees** / **differs** at two standard errors (plus the tolerance of a value read off a thesis "
        "figure); **not comparable** when our points do not reach the Knudsen numbers the claim is about or the "
        "difference is within the errors at this size; **not yet run** when the points have no results. "
        "Our numbers carry block-jackknife standard errors; the thesis gives none. Kn is Kn_enskog_mean = "
        "λ_Enskog/W at the mean volume fraction.",
        "",
        *([note, ""] if note else []),
        *([ran, ""] if (ran := runs_text(runs)) else []),
        f"Counts: {_tally(r['verdict'] for r in results)} (of {len(results)}). Investigations: "
        f"{_tally(o.status for o in outcomes)} (of {len(items)}). "
        + (f"Differing with no investigation: {', '.join(loose)}." if loose
           else "Every differing finding links to its investigation."),
        "",
        "| § | figure | parameters | thesis | ours | points done | verdict | why |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        why = "; ".join(filter(None, [r["why"], *about.get(r["id"], [])]))
        lines.append("| " + " | ".join(_cell(x) for x in (r["section"], r["figure"], r["parameters"], r["claim"],
                                                            r["ours"] or "—", r["points"], r["verdict"],
                                                            why or "—")) + " |")
    return "\n".join(lines) + "\n" + (figures_md + "\n" if figures_md else "") + investigations_text(items, outcomes)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m granpois.thesis", description=__doc__.splitlines()[0])
    p.add_argument("--findings", type=Path, default=FINDINGS, help=f"findings file (default {FINDINGS})")
    p.add_argument("--runs", type=Path, default=RUNS, help=f"directory of the sweeps (default {RUNS})")
    p.add_argument("--out", type=Path, default=REPORT, help=f"report to write (default {REPORT})")
    p.add_argument("--figures", type=Path, default=None,
                   help="directory of the figures' PNGs (default: thesis/ next to the report)")
    p.add_argument("--note", default="", help="a paragraph for the header (e.g. how the runs differ from the configs)")
    a = p.parse_args(argv)
    try:
        findings = load_findings(a.findings)
    except ConfigError as exc:
        print(f"granpois: error: {exc}", file=sys.stderr)
        return 2
    results = [evaluate(f, a.runs) for f in findings]
    fig_dir = a.figures if a.figures is not None else a.out.parent / "thesis"
    drawn = figures.draw_all(a.runs, fig_dir)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(report(results, a.runs, a.findings, a.note, figures.section(drawn, a.out.parent)))
    done = sum(r["verdict"] != NOT_RUN for r in results)
    pngs = sum(len(d.paths) for d in drawn)
    print(f"wrote {a.out}: {len(results)} findings, {done} with results; {pngs} figures in {fig_dir} "
          f"({sum(d.status == figures.DRAWN for d in drawn)} of {len(drawn)} families drawn)", file=sys.stderr)
    return 0
