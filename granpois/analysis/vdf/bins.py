"""Which bins `granpois vdf` analyses, by name or by 1-based label.

Named bins: wall, intermediate, centre; in a y-z grid also corner and wall-centre (thesis §5.2,
Figs. 5.3-5.6); 1-based labels ("7", "IY:IZ") as `--pick` takes them. Bins are flat indices in BinGrid order (y slowest, z fastest)."""

from __future__ import annotations

import re

import numpy as np

from ...errors import ConfigError
from ..binning import BinGrid

NAMES_LINE = ("wall", "intermediate", "centre")
NAMES_GRID = ("wall", "intermediate", "centre", "corner", "wall-centre")


def _middle(n: int) -> int:
    """0-based centre bin: 1-based (n + 1) // 2 (bin 25 of 50, thesis §5.2)."""
    return (n - 1) // 2


def _between(n: int) -> int:
    """0-based intermediate bin: 1-based centre // 2 (bin 12 of 50, thesis Figs. 5.3, 5.5)."""
    return max(1, (_middle(n) + 1) // 2) - 1


def named_bins(grid: BinGrid) -> dict:
    """Name -> flat bin index. Along y: wall (bin 1, y = 0), intermediate, centre. In a y-z grid (duct):
    wall (the y = 0 wall at mid-depth), intermediate (on the diagonal), centre, corner (1, 1) and
    wall-centre (the z = 0 wall at mid-width: thesis Fig. 5.6's wall bin (25, 1))."""
    shape = grid.shape
    if len(shape) == 1:
        n = shape[0]
        return {"wall": 0, "intermediate": _between(n), "centre": _middle(n)}
    ny, nz = shape
    flat = lambda iy, iz: iy * nz + iz  # noqa: E731
    return {"wall": flat(0, _middle(nz)), "intermediate": flat(_between(ny), _between(nz)),
            "centre": flat(_middle(ny), _middle(nz)), "corner": flat(0, 0), "wall-centre": flat(_middle(ny), 0)}


def index_label(grid: BinGrid, flat: int) -> str:
    """1-based label of a bin: "7" along y, "IY:IZ" in a y-z grid."""
    if len(grid.shape) == 1:
        return str(flat + 1)
    iy, iz = divmod(int(flat), grid.shape[1])
    return f"{iy + 1}:{iz + 1}"


def _parse_index(grid: BinGrid, token: str) -> int:
    shape = grid.shape
    parts = token.split(":")
    where = " x ".join(f"{n} along {a}" for n, a in zip(shape, grid.names))
    if len(parts) != len(shape):
        form = "I (1-based)" if len(shape) == 1 else "IY:IZ (1-based)"
        raise ConfigError(f"--pick {token}: this grid ({where}) takes a bin as {form}")
    idx = [int(p) for p in parts]
    for i, n, a in zip(idx, shape, grid.names):
        if not 1 <= i <= n:
            raise ConfigError(f"--pick {token}: the grid has {n} bins along {a} (1..{n})")
    return int(np.ravel_multi_index(tuple(i - 1 for i in idx), shape))


def select_bins(grid: BinGrid, spec: tuple | None, walls: bool) -> list:
    """The chosen bins, in order, without repeats: dicts with label (file name part), flat, index
    (1-based label) and names (every bin name that is this bin). ConfigError for an unknown one."""
    named = named_bins(grid)
    allowed = NAMES_LINE if len(grid.shape) == 1 else NAMES_GRID
    if spec is None:
        tokens = list(allowed) if walls else ["centre"]
    elif [t.strip().lower() for t in spec] == ["all"]:
        tokens = [index_label(grid, b) for b in range(grid.n_bins)]
    else:
        tokens = [t.strip().lower().replace("_", "-") for t in spec]
    chosen, seen = [], {}
    for token in tokens:
        if token in NAMES_GRID and token not in named:
            raise ConfigError(f"--pick {token}: only in a y-z grid (duct); this grid bins {', '.join(grid.names)} "
                              f"(allowed names: {', '.join(allowed)})")
        if token in named:
            flat, label = named[token], token
        elif re.fullmatch(r"\d+(:\d+)*", token):
            flat = _parse_index(grid, token)
            label = "bin" + index_label(grid, flat).replace(":", "-")
        elif token == "all":
            raise ConfigError("--pick all: give it alone (every bin), not in a list")
        else:
            form = "I" if len(grid.shape) == 1 else "IY:IZ"
            raise ConfigError(f"--pick {token!r}: unknown bin; allowed: {', '.join(allowed)}, a 1-based index "
                              f"{form}, or all")
        if flat in seen:
            entry = chosen[seen[flat]]
            if token in named and token not in entry["names"]:
                entry["names"].append(token)
            continue
        seen[flat] = len(chosen)
        names = [token] if token in named else []
        chosen.append({"label": label, "flat": int(flat), "index": index_label(grid, flat), "names": names})
    return chosen
