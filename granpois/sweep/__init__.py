"""Parameter sweeps: a `[sweep]` table expanded into one run directory per point, run by make or SLURM.

Modules: `spec` (reading a sweep config), `expand` (the sweep directory, index.csv, sweep.toml, the
Makefile), `state` (point.toml and the point's lock), `point` (running one point), `collect` (status,
the summary line, collect.csv), `slurm` (the job array), `fit` (power laws across the points, `granpois fit`).

A sweep config is a run config (flat keys: the base point) plus a `[sweep]` table:

    [sweep]
    beta_w = [-0.5, 0.0, 0.5]                      # a list of values
    e_n = { start = 0.90, stop = 0.99, num = 4 }   # a range: num values, stop included (log = true: geometric)
    seed = { start = 1, stop = 3, step = 1 }       # a range by step, stop included
    [sweep.zip]                                    # keys that vary together: one axis of paired values
    W_d = [10.0, 20.0, 50.0]
    L_W = [50.0, 25.0, 10.0]
    [sweep.analyses]                               # derived tables per point after its run
    bin = "--smooth 3"                             # options of `granpois bin` ("" or true: defaults; always run)
    spectrum = true                                # also `granpois spectrum` (false/absent: not run); vdf likewise
    [sweep.slurm]                                  # defaults of `granpois sweep --slurm` (the options override them)
    time = "02:00:00"

Points are the Cartesian product of the axes, in the table's order (the last axis varies fastest).
`expand` writes, under the sweep directory:

    index.csv        one row per point: index, name, the swept values
    sweep.toml       the expanded sweep (source, axes, analyses): read by `run_point`
    Makefile         one target per point (p0, p1, ...): run or resume it, then its analyses
    <name>/          one run directory per point, named by its values (e_n=0.9_beta_w=-0.5)
      config.toml    the point's resolved config
      point.toml     the point's state, written by `run_point` (running, interrupted, done, failed + reason)

Expanding again is idempotent (nothing is rewritten when nothing changed); a point directory that
already holds a config with other values is an error, named key by key, before anything is written.

`run_point` is the one thing a Makefile target or a SLURM task does: run the point (or resume it from
its checkpoint), then its analyses, skipping whatever is done; a finished point does nothing. Its exit
code is granpois's: 0 done, 1 failed (engine error), 2 bad input, 75 interrupted and resumable. A
failed point is recorded with its reason and does not stop the others; `make` ends with one summary
line (done, failed with reasons, pending) and exits non-zero when a point failed or is not done.
"""


from .collect import PointStatus, collect, flatten_summary, point_status, status, summary_line
from .expand import Expansion, default_granpois_cmd, expand, makefile, read_sweep_dir
from .point import run_point
from .spec import Axis, Point, Sweep, format_value, read
from .state import is_locked, read_state, write_state

__all__ = ["Axis", "Expansion", "Point", "PointStatus", "Sweep", "collect", "default_granpois_cmd",
           "expand", "flatten_summary", "format_value", "is_locked", "makefile", "point_status", "read",
           "read_state", "read_sweep_dir", "run_point", "status", "summary_line", "write_state"]
