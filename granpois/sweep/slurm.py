"""SLURM job arrays for a sweep: one array task per point, preemptible and resumable.

`write_script` writes `sweep.sbatch` into the sweep directory. Task i runs `granpois sweep-point` on
point i of index.csv (the mapping is a bash array in the script), which runs or resumes the point and
then its analyses, or does nothing if it is done. The script:

- asks for `--signal=B:USR1@LEAD`: LEAD seconds before the time limit SLURM signals the batch shell,
  which passes SIGTERM on to granpois; granpois checkpoints and exits 75, and the script requeues the
  task (`scontrol requeue`), which resumes from the checkpoint when it starts again. USR1 rather than
  TERM tells this apart from a TERM sent by `scancel`, by preemption or by the end of the job, after
  which the task is left alone (preemption with PreemptMode=REQUEUE requeues it by itself);
- forwards SIGTERM to granpois too (`scancel --batch --signal=TERM JOB_TASK` stops a task resumably;
  plain `scancel --signal=TERM` only signals job steps, and a sweep task runs none, so that it is the
  batch shell's direct child and SLURM's TERM at the end of a job reaches it without srun in between);
- runs with `--requeue` (requeue after a node failure or preemption) and `--open-mode=append`, so a
  requeued task adds to its output file `slurm/<job name>_<array job>_<task>.out`.

The time limit, partition, account, memory, array throttle (%limit) and extra #SBATCH lines are options.
"""

from __future__ import annotations

import dataclasses
import re
import shlex
from pathlib import Path

from ..errors import ConfigError
from ..io.files import atomic_write_text

SCRIPT = "sweep.sbatch"
SLURM_DIR = "slurm"  # the task output files, in the sweep directory
DEFAULTS = dict(time="01:00:00", partition=None, account=None, limit=20, signal_lead=300, mem=None,
                cpus=1, max_requeues=20, extra=(), setup=())


@dataclasses.dataclass(frozen=True)
class SlurmOptions:
    """Options of the job array (see DEFAULTS); `time` in any format sbatch accepts."""

    time: str = DEFAULTS["time"]
    partition: str | None = None
    account: str | None = None
    limit: int = DEFAULTS["limit"]
    signal_lead: int = DEFAULTS["signal_lead"]
    mem: str | None = None
    cpus: int = 1
    max_requeues: int = DEFAULTS["max_requeues"]
    extra: tuple[str, ...] = ()  # further #SBATCH options, e.g. "--qos=long"
    setup: tuple[str, ...] = ()  # shell lines before granpois runs, e.g. "module load hdf5"

    @classmethod
    def from_table(cls, table: dict, **overrides) -> "SlurmOptions":
        """From a config's [sweep.slurm] table, with command-line options (not None) on top."""
        unknown = sorted(set(table) - set(DEFAULTS))
        if unknown:
            raise ConfigError(f"[sweep.slurm]: unknown option {unknown[0]!r}; allowed: {', '.join(DEFAULTS)}")
        values = {**DEFAULTS, **table, **{k: v for k, v in overrides.items() if v is not None and v != ()}}
        for key in ("extra", "setup"):
            v = values[key]
            if isinstance(v, str):
                v = [v]
            if not isinstance(v, (list, tuple)) or not all(isinstance(x, str) for x in v):
                raise ConfigError(f"[sweep.slurm] {key} = {v!r}: a list of strings")
            values[key] = tuple(v)
        for key in ("limit", "signal_lead", "cpus", "max_requeues"):
            v = values[key]
            if isinstance(v, bool) or not isinstance(v, int) or v < (0 if key == "max_requeues" else 1):
                raise ConfigError(f"slurm {key} = {v!r}: a positive integer")
        values["time"] = str(values["time"])
        opts = cls(**values)
        limit_s = time_seconds(opts.time)
        if opts.signal_lead >= limit_s:
            raise ConfigError(f"slurm signal_lead = {opts.signal_lead} s: must be shorter than the time limit "
                              f"{opts.time} ({limit_s} s)")
        return opts


def time_seconds(text: str) -> int:
    """sbatch's --time formats: M, M:S, H:M:S, D-H, D-H:M, D-H:M:S -> seconds."""
    m = re.fullmatch(r"(?:(\d+)-)?(\d+)(?::(\d+))?(?::(\d+))?", text.strip())
    if not m:
        raise ConfigError(f"slurm time = {text!r}: expected minutes, MM:SS, HH:MM:SS or D-HH[:MM[:SS]]")
    days, a, b, c = m.groups()
    if days is not None:  # D-H, D-H:M, D-H:M:S
        h, mi, s = int(a), int(b or 0), int(c or 0)
        return ((int(days) * 24 + h) * 60 + mi) * 60 + s
    if b is None:  # M
        return int(a) * 60
    if c is None:  # M:S
        return int(a) * 60 + int(b)
    return (int(a) * 60 + int(b)) * 60 + int(c)  # H:M:S


def script(sweep_dir: Path, names: list[str], opts: SlurmOptions, granpois_cmd: str, job_name: str) -> str:
    """The text of the job-array script for the points `names` (task index = position = index.csv row)."""
    sweep_dir = Path(sweep_dir).resolve()
    n = len(names)
    if n == 0:
        raise ConfigError("a sweep without points has no job array")
    out = sweep_dir / SLURM_DIR / "%x_%A_%a.out"
    sb = [f"--job-name={job_name}", f"--array=0-{n - 1}%{min(opts.limit, n)}", f"--time={opts.time}",
          f"--signal=B:USR1@{opts.signal_lead}", "--requeue", "--open-mode=append",
          f"--output={out}", f"--chdir={sweep_dir}", "--ntasks=1", f"--cpus-per-task={opts.cpus}"]
    if opts.partition:
        sb.append(f"--partition={opts.partition}")
    if opts.account:
        sb.append(f"--account={opts.account}")
    if opts.mem:
        sb.append(f"--mem={opts.mem}")
    sb += list(opts.extra)
    points = "\n".join(f"  {shlex.quote(name)}" for name in names)
    setup = "\n".join(opts.setup)
    return f"""#!/bin/bash
# granpois sweep {shlex.quote(str(sweep_dir))}: one array task per point (task i = row i of index.csv).
# Submit: sbatch {shlex.quote(str(sweep_dir / SCRIPT))}   (again after a failure or a time-out: finished
# points do nothing, interrupted ones resume from their checkpoints). Written by `granpois sweep --slurm`.
{chr(10).join('#SBATCH ' + s for s in sb)}

set -u
POINTS=(
{points}
)
GRANPOIS=${{GRANPOIS:-{granpois_cmd}}}
MAX_REQUEUES={opts.max_requeues}
{setup}
cd {shlex.quote(str(sweep_dir))} || exit 2
task=${{SLURM_ARRAY_TASK_ID:?not an array task: SLURM_ARRAY_TASK_ID unset}}
if [ "$task" -ge "${{#POINTS[@]}}" ]; then
  echo "granpois: task $task: the sweep has ${{#POINTS[@]}} points" >&2; exit 2
fi
point=${{POINTS[$task]}}
echo "$(date '+%F %T') task $task (job ${{SLURM_JOB_ID:-?}}, restart ${{SLURM_RESTART_COUNT:-0}})" \
  "on $(hostname): $point"

# USR1 comes --signal seconds before the time limit: checkpoint and requeue. TERM (scancel --batch
# --signal=TERM, preemption, the end of the job): checkpoint and stop. granpois exits 75 after either.
timeout=0
child=
trap 'timeout=1; [ -n "$child" ] && kill -TERM "$child" 2>/dev/null' USR1
trap '[ -n "$child" ] && kill -TERM "$child" 2>/dev/null' TERM
$GRANPOIS sweep-point "$point" &
child=$!
while :; do
  wait "$child"; rc=$?
  kill -0 "$child" 2>/dev/null || break   # wait returned early because a trap ran: the run goes on
done
echo "$(date '+%F %T') task $task: exit code $rc"
if [ "$rc" -eq 75 ] && [ "$timeout" -eq 1 ]; then
  if [ "${{SLURM_RESTART_COUNT:-0}}" -lt "$MAX_REQUEUES" ]; then
    echo "$(date '+%F %T') task $task: time limit near; checkpointed, requeueing ${{SLURM_JOB_ID:-}}"
    scontrol requeue "${{SLURM_JOB_ID}}" && exit 0
  else
    echo "$(date '+%F %T') task $task: requeued $MAX_REQUEUES times already; resubmit to continue" >&2
  fi
fi
exit "$rc"
"""


def write_script(sweep_dir: Path, names: list[str], opts: SlurmOptions, granpois_cmd: str) -> Path:
    """Write sweep.sbatch (and the slurm/ directory for the task output files); returns its path."""
    sweep_dir = Path(sweep_dir)
    (sweep_dir / SLURM_DIR).mkdir(parents=True, exist_ok=True)
    job_name = "granpois-" + re.sub(r"[^A-Za-z0-9_.-]", "_", sweep_dir.resolve().name)
    path = sweep_dir / SCRIPT
    atomic_write_text(path, script(sweep_dir, names, opts, granpois_cmd, job_name))
    path.chmod(0o755)
    return path
