"""`python -m granpois.thesis`: docs/THESIS.md, the thesis' findings beside ours, from whatever sweep points are done.

Reads the findings (configs/thesis/findings.toml) and the sweeps runs/thesis/<sweep>/ that
configs/thesis/<sweep>.toml expand into (`make thesis`); writes one Markdown table row per finding,
then the investigations of the disagreements. Nothing else is changed.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from ..analysis import output
from ..errors import ConfigError
from . import figures, investigations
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


def investigations_text(runs: Path) -> str:
    """The investigations section: per investigation its title, status and text."""
    items = investigations.registry()
    if not items:
        return ""
    lines = ["", "## Investigations of the disagreements", ""]
    for inv in items:
        res = inv.run(Path(runs))
        lines += [f"### {inv.title}", "", f"*About:* {', '.join(inv.about)}. *Status:* **{res.status}**.", "",
                  res.text.strip(), ""]
    return "\n".join(lines)


def report(results: list[dict], runs: Path, findings_path: Path, note: str = "", figures_md: str = "") -> str:
    """The Markdown text of the report: a header (when, which commit, where the runs are, `note`, the
    counts of each verdict), one table row per finding, the `figures_md` section (figures.section), then
    the investigations."""
    counts = {}
    for r in results:
        counts[r["verdict"]] = counts.get(r["verdict"], 0) + 1
    lines = [
        "# The thesis' findings against granpois",
        "",
        f"Written by `python -m granpois.thesis` (`make thesis-report`) on {output.now()} at commit {_commit()}, from "
        f"the sweeps in `{runs}/` (`make thesis` runs `configs/thesis/*.toml` at reduced sizes; their comments give "
        f"the thesis' sizes) and the findings in `{findings_path}`.",
        "",
        "Verdicts: **agrees** / **differs** at two standard errors (plus the tolerance of a value read off a thesis "
        "figure); **not comparable** when our points do not reach the Knudsen numbers the claim is about or the "
        "difference is within the errors at this size; **not yet run** when the points have no results. "
        "Our numbers carry block-jackknife standard errors; the thesis gives none. Kn is Kn_enskog_mean = "
        "λ_Enskog/W at the mean volume fraction.",
        "",
        *([note, ""] if note else []),
        "Counts: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) + f" (of {len(results)}).",
        "",
        "| § | figure | parameters | thesis | ours | points done | verdict | why |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        lines.append("| " + " | ".join(_cell(x) for x in (r["section"], r["figure"], r["parameters"], r["claim"],
                                                            r["ours"] or "—", r["points"], r["verdict"],
                                                            r["why"] or "—")) + " |")
    return "\n".join(lines) + "\n" + (figures_md + "\n" if figures_md else "") + investigations_text(runs)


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
