"""What an investigation of a disagreement between the thesis and our runs is and returns (the list of
them is granpois.thesis.registry)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

EXPLAINED = "explained"
OPEN = "open question"
NOT_RUN = "not yet run"


@dataclass(frozen=True)
class Result:
    """What an investigation found: `status` (EXPLAINED, OPEN or NOT_RUN) and `text`, Markdown paragraphs
    or tables stating what was tested, the numbers with their errors and the conclusion (for OPEN: the
    question, stated precisely)."""
    status: str
    text: str


@dataclass(frozen=True)
class Investigation:
    """`id` (a short slug, the Markdown anchor), `title`, the ids of the findings (configs/thesis/findings.toml)
    or the figures it is about, and `run(runs) -> Result`, which reads the sweeps under `runs` and must not
    run simulations (those are sweeps of configs/thesis/, run by `make thesis`)."""
    id: str
    title: str
    about: tuple[str, ...]
    run: Callable[[Path], Result]
