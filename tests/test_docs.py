"""The project's texts: the generated config reference is current, no tracked text file carries a
development log's numbering, and every link and path stays inside the repository."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from granpois import config_reference

ROOT = Path(__file__).resolve().parent.parent
TEXT_SUFFIXES = (".md", ".py", ".toml", ".txt")

# Numbering of work periods and tickets, and the jargon that goes with it; a user's clone has no such log.
_PERIOD, _TICKET = "ess" "ion", "ss" "ue"  # written in pieces, so that this file does not use the words itself
LOG_NUMBERING = re.compile(rf"\b[Ss]{_PERIOD}s?\s+\d+|\b[Ss]{_PERIOD}'s|\b(?:[Tt]his|[Tt]hat|[Ll]ast|[Nn]ext)\s+s{_PERIOD}\b"
                           rf"|\b[Ii]{_TICKET}s?\s+#?\d+|\b[Tt]he\s+i{_TICKET}'s|\b[Ss]tops?\s+\d+|\b[Tt]he\s+bar\b")
# Paths into the development machine's shared notes, which are not part of the repository.
OUTSIDE_PATH = re.compile(r"(?:\.\./)+shared/|/work/(?:shared)\b")
# [text](target) in Markdown; images too. Targets in angle brackets are not used in this project.
MD_LINK = re.compile(r"!?\[[^\]\n]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def tracked_text_files() -> list[Path]:
    """The tracked files whose text users read: .md, .py, .toml, .txt and Makefiles."""
    try:
        out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout: the tracked files are unknown")
    names = [n for n in out.splitlines() if n.endswith(TEXT_SUFFIXES) or Path(n).name == "Makefile"]
    return [ROOT / n for n in names if (ROOT / n).is_file()]


def hits(pattern: re.Pattern, files: list[Path]) -> list[str]:
    """'path:line: text' for every line of the files that matches."""
    found = []
    for path in files:
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if pattern.search(line):
                found.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()[:120]}")
    return found


def test_config_reference_is_generated_from_the_key_table():
    doc = ROOT / config_reference.DOC
    assert doc.exists(), f"{config_reference.DOC} is missing; write it with: {config_reference.COMMAND}"
    assert doc.read_text() == config_reference.markdown(), (
        f"{config_reference.DOC} differs from granpois/config.py's KEYS; regenerate it with: {config_reference.COMMAND}")


def test_config_reference_has_one_row_per_key():
    rows = [line for line in config_reference.table().splitlines()[2:]]
    assert [row.split("`")[1] for row in rows] == list(config_reference.KEYS)
    assert "| `beta_w_span` | float | unset |" in config_reference.table()  # NaN default shown as unset
    assert '| `geometry` | str | `"channel"` |' in config_reference.table()


def test_no_development_log_numbering():
    found = hits(LOG_NUMBERING, tracked_text_files())
    assert not found, "development-log numbering (date a measurement and name its commit instead):\n" + "\n".join(found)


def test_no_path_outside_the_repository():
    found = hits(OUTSIDE_PATH, tracked_text_files())
    assert not found, "paths outside the repository (cite papers and the thesis by title):\n" + "\n".join(found)


DOC_PATH = re.compile(r"\bdocs/[\w.-]+\.(?:md|png)\b")


def test_named_docs_exist():
    """Every page or figure under docs/ that a text names (a message, a docstring, a page) exists."""
    missing = [f"{path.relative_to(ROOT)}:{number}: {name}"
               for path in tracked_text_files()
               for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1)
               for name in DOC_PATH.findall(line) if not (ROOT / name).exists()]
    assert not missing, "names of documents that do not exist (renamed or never written):\n" + "\n".join(missing)


def test_markdown_links_resolve_inside_the_repository():
    bad = []
    for path in tracked_text_files():
        if path.suffix != ".md":
            continue
        for number, line in enumerate(path.read_text().splitlines(), 1):
            for target in MD_LINK.findall(line):
                reason = link_problem(path, target)
                if reason:
                    bad.append(f"{path.relative_to(ROOT)}:{number}: ({target}) {reason}")
    assert not bad, "Markdown links must be relative and name files of the repository:\n" + "\n".join(bad)


def link_problem(source: Path, target: str) -> str | None:
    """Why a link from source to target leaves the repository or points nowhere; None if it is fine."""
    if re.match(r"^[a-z][a-z0-9+.-]*:", target):
        return "leaves the repository (a URL)"
    file_part = target.split("#", 1)[0]
    if not file_part:
        return None  # an anchor in the same file
    resolved = (source.parent / file_part).resolve()
    if not resolved.is_relative_to(ROOT):
        return "resolves outside the repository"
    if not resolved.exists():
        return "no such file"
    return None


@pytest.mark.parametrize("target, problem", [
    ("usage.md", None), ("usage.md#units", None), ("#units", None),
    ("../README.md", None), ("../../x.md", "resolves outside the repository"),
    ("nothing-here.md", "no such file"), ("https://example.org", "leaves the repository (a URL)"),
])
def test_link_rules(target, problem):
    assert link_problem(ROOT / "docs" / "index.md", target) == problem


# The examples are split in two ("a" "b") so that this file does not match its own patterns.
@pytest.mark.parametrize("text, matches", [
    ("in sess" "ion 12 we", True), ("Iss" "ue #7", True), ("iss" "ue 7", True), ("st" "op 3", True), ("met the" " bar", True),
    ("sess" "ions 9 and 10", True), ("sess" "ion's start", True), ("this" " sess" "ion", True), ("the" " issue's goal", True),
    ("a SLURM sess" "ion", False), ("an issue with", False), ("stops at t = 5", False), ("the bars of a histogram", False),
])
def test_log_numbering_pattern(text, matches):
    assert bool(LOG_NUMBERING.search(text)) == matches


@pytest.mark.parametrize("text, matches", [
    ("see ../" "shared/DESIGN.md", True), ("/work/" "shared/reference", True), ("docs/references.md", False),
])
def test_outside_path_pattern(text, matches):
    assert bool(OUTSIDE_PATH.search(text)) == matches
