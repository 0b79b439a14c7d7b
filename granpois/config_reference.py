"""The config reference, docs/config.md, generated from the key table `granpois.config.KEYS`.

`markdown()` returns the whole document; `python -m granpois.config_reference` (or `make docs`)
writes it to docs/config.md. tests/test_docs.py fails when the file and the table disagree.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from .config import KEYS

DOC = Path("docs/config.md")
COMMAND = "make docs  (or: python -m granpois.config_reference)"

INTRO = """\
# Config reference

<!-- Generated from granpois/config.py (KEYS) by `make docs`; edit the table there, not here. -->

A config is a TOML file of flat top-level keys. `granpois run CONFIG --set key=value` overrides any
of them (the value is read as TOML; a bare word is a string). Unknown keys, wrong types and
out-of-range values are rejected before anything is written, with one line naming the key, the
value and what is allowed (exit code 2). The one table allowed is `[sweep]`, which makes the file a
sweep config ([sweeps.md](sweeps.md)); `granpois run` takes its flat keys, the base point.

Units: d = m = g = 1 ([usage.md](usage.md#units)). The resolved config, every default written
out, is saved as `config.toml` in the run directory.
"""

NOTES = """\
## Notes

- **Sizes.** The box is L × W (2D) or L × W × D (3D) with W = `W_d`·d, L = `L_W`·W, D = `D_W`·W.
  The number of particles follows from the volume fraction: N = round(ν·V/v_p), v_p = π/4 (2D) or
  π/6 (3D); the realised ν is recorded in `run.h5`.
- **Geometry limits.** Every periodic edge holds at least 3 cells of side ≥ d (the neighbour search
  scans the 3^dim block of cells around a particle), so L, and W or D when periodic, are ≥ 3 d.
- **Initial condition** (`init = "lattice"`): the coarsest square (2D) or simple cubic (3D) lattice
  that holds N particles with centres at least d/2 from the walls, N of its sites chosen at random
  when it has more; Gaussian velocities with zero total momentum, scaled to temperature `T0`
  exactly. A ν above what the lattice places (π/4 in 2D, π/6 in 3D at most, less in a narrow
  channel) is a config error.
- **What the config hash covers.** Every key except `t_end`, `collisions_per_particle` and the
  output cadences (`frame_dt`, `checkpoint_dt`, `checkpoint_wall_s`), which do not change the
  trajectory; `resume --until` keeps the hash.
- **Speed keys.** `cell_size`, `cell_aspect` and `reference_frame` change how fast a run goes, not
  its physics (the co-moving frame is exact by Galilean invariance; every output is in the lab
  frame). [engine.md](engine.md) says how the defaults were chosen. `stress_bins` > 0 costs about
  5 % of the collision rate.

`configs/` holds `demo.toml` and one annotated file per thesis case: `validation_2d.toml` (§2.6),
`bimodality_nu0.01.toml`, `bimodality_nu0.1.toml`, `bimodality_nu0.3.toml` (§3.2.2),
`plates_ch5.toml`, `duct_square_ch5.toml` (ch. 5), `duct_rect_4to1.toml` (§5.5) and the example
sweep `sweep_mass_flow.toml`.
"""


def _default(value) -> str:
    """A default as a reader types it in TOML; an unset one (NaN) as 'unset'."""
    if isinstance(value, float) and math.isnan(value):
        return "unset"
    if isinstance(value, str):
        return f'`"{value}"`'
    return f"`{value!r}`"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def table() -> str:
    rows = ["| key | type | default | meaning and range |", "|---|---|---|---|"]
    rows += [f"| `{key}` | {kind.__name__} | {_default(default)} | {_cell(meaning)} |"
             for key, (kind, default, meaning) in KEYS.items()]
    return "\n".join(rows) + "\n"


def markdown() -> str:
    """docs/config.md: the intro, one table row per key of `KEYS` in its order, the notes."""
    return "\n".join([INTRO, "## Keys", "", table(), NOTES])


def main(argv: list[str] | None = None) -> None:
    path = Path((argv or sys.argv[1:] or [str(DOC)])[0])
    path.write_text(markdown())
    print(f"written: {path}")


if __name__ == "__main__":
    main()
