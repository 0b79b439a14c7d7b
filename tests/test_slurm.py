"""A sweep as a SLURM job array on a real SLURM: a one-node cluster (munged, slurmctld, slurmd) started on
localhost from a slurm.conf written into a temporary directory, stopped afterwards.

Four points of a few seconds each run as the array. One task is stopped mid-run with
`scancel --batch --signal=TERM` (the batch shell passes it to granpois, which checkpoints and exits 75)
and requeued with `scontrol requeue`; another gets USR1, which is what `--signal=B:USR1@LEAD` delivers
before the time limit, and requeues itself. Every point must end with the state of a direct,
uninterrupted run, bit for bit, and resubmitting the finished array must run nothing.

Needs root (the daemons run as root; Debian's slurm-wlm and munge are installed with apt-get when
absent). `make test-slurm` runs it: about a minute and a half on a 2-core machine, plus the install.
"""

import os
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from granpois import sweep as sw

pytestmark = pytest.mark.slurm

TOOLS = ("munged", "slurmctld", "slurmd", "sbatch", "squeue", "scontrol", "scancel", "sinfo")

T_END = 12000  # each point runs ~6 s, so the signals below find the tasks running
SWEEP = f"""geometry = "channel"
nu = 0.1
W_d = 30.0
L_W = 1.0
t_end = {T_END}
frame_dt = 5.0
checkpoint_dt = 100.0

[sweep]
e_n = [0.9, 0.95]
beta_w = [-0.5, 0.5]
"""


def _install() -> None:
    if all(shutil.which(t) for t in TOOLS):
        return
    if os.geteuid() != 0 or not shutil.which("apt-get"):
        pytest.skip("SLURM is not installed, and installing it needs root and apt-get (Debian: slurm-wlm, munge)")
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    subprocess.run(["apt-get", "update", "-qq"], check=True, env=env, timeout=900)
    subprocess.run(["apt-get", "install", "-y", "-qq", "slurm-wlm", "munge"], check=True, env=env, timeout=1800)
    missing = [t for t in TOOLS if not shutil.which(t)]
    if missing:
        pytest.fail(f"installed slurm-wlm and munge, but {', '.join(missing)} are still missing")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Cluster:
    """Client commands against the test cluster (SLURM_CONF points at its slurm.conf)."""

    def __init__(self, root: Path, env: dict):
        self.root, self.env = root, env

    def run(self, *args, check=True, timeout=60) -> str:
        r = subprocess.run(list(args), env=self.env, capture_output=True, text=True, timeout=timeout)
        if check and r.returncode != 0:
            raise AssertionError(f"{' '.join(args)}: exit {r.returncode}: {r.stdout}{r.stderr}")
        return r.stdout

    def job(self, job_id: str) -> dict:
        """scontrol show job as a dict (JobState, Restarts, ExitCode, ...)."""
        text = self.run("scontrol", "show", "job", "-o", job_id)
        return dict(re.findall(r"(\w+)=(\S*)", text.splitlines()[0]))

    def wait(self, predicate, timeout: float, what: str, step: float = 0.2):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = predicate()
            if value:
                return value
            time.sleep(step)
        raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}\n{self.logs()}")

    def queue_empty(self, job_id: str) -> bool:
        return not self.run("squeue", "-h", "-j", job_id, check=False).strip()

    def logs(self) -> str:
        out = []
        for name in ("slurmctld.log", "slurmd.log"):
            path = self.root / "log" / name
            if path.exists():
                out.append(f"--- {name} (last lines)\n" + "\n".join(path.read_text().splitlines()[-15:]))
        return "\n".join(out)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=15)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    _install()
    if os.geteuid() != 0:
        pytest.skip("the test cluster's daemons run as root")
    root = tmp_path_factory.mktemp("slurm")
    for sub in ("munge", "state", "spool", "log"):
        (root / sub).mkdir()
    (root / "munge").chmod(0o711)  # munged wants its socket directory traversable
    key = root / "munge" / "munge.key"
    key.write_bytes(os.urandom(1024))
    key.chmod(0o600)
    sock = root / "munge" / "munge.socket"
    host = socket.gethostname().split(".")[0]
    conf = root / "slurm.conf"
    conf.write_text(f"""# granpois test cluster: one node on localhost, no cgroups, no accounting
ClusterName=granpoistest
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={_free_port()}
SlurmdPort={_free_port()}
AuthType=auth/munge
AuthInfo=socket={sock}
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation={root / 'state'}
SlurmdSpoolDir={root / 'spool'}
SlurmctldPidFile={root / 'slurmctld.pid'}
SlurmdPidFile={root / 'slurmd.pid'}
SlurmctldLogFile={root / 'log' / 'slurmctld.log'}
SlurmdLogFile={root / 'log' / 'slurmd.log'}
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
SwitchType=switch/none
ReturnToService=2
JobRequeue=1
MinJobAge=3600
KillWait=30
NodeName={host} NodeAddr=127.0.0.1 CPUs={os.cpu_count() or 1} RealMemory=1000 State=UNKNOWN
PartitionName=debug Nodes={host} Default=YES MaxTime=INFINITE State=UP
""")
    env = {**os.environ, "SLURM_CONF": str(conf)}
    out = open(root / "log" / "daemons.out", "w")
    procs = []
    try:
        procs.append(subprocess.Popen(
            ["munged", "-F", "--force", f"--socket={sock}", f"--key-file={key}", f"--pid-file={root / 'munge' / 'pid'}",
             f"--log-file={root / 'log' / 'munged.log'}", f"--seed-file={root / 'munge' / 'seed'}"],
            env=env, stdout=out, stderr=subprocess.STDOUT))
        deadline = time.monotonic() + 20
        while not sock.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        procs.append(subprocess.Popen(["slurmctld", "-D", "-c", "-f", str(conf)], env=env, stdout=out,
                                      stderr=subprocess.STDOUT))
        time.sleep(1.0)
        procs.append(subprocess.Popen(["slurmd", "-D", "-f", str(conf)], env=env, stdout=out, stderr=subprocess.STDOUT))
        c = Cluster(root, env)
        c.wait(lambda: "idle" in c.run("sinfo", "-h", "-o", "%T", check=False), 60, "the node to be idle")
        yield c
    finally:
        if procs and procs[0].poll() is None and len(procs) > 1:  # cancel what is left, let it end, then stop
            subprocess.run(["scancel", "--user", "root"], env=env, capture_output=True, timeout=30)
            deadline = time.monotonic() + 40
            while time.monotonic() < deadline:
                r = subprocess.run(["squeue", "-h"], env=env, capture_output=True, text=True, timeout=30)
                if r.returncode != 0 or not r.stdout.strip():
                    break
                time.sleep(0.5)
        for proc in reversed(procs):
            _stop(proc)
        out.close()


def _final(run_dir: Path):
    with h5py.File(run_dir / "checkpoint.h5", "r") as f:
        return {k: f["state"][k][()] for k in ("P", "acc", "counts")}, int(f["driver"].attrs["finished"])


def _running_with_progress(sweep_dir: Path, name: str) -> bool:
    """The point's engine has started (its log has the start line) and its runner holds the lock."""
    log = sweep_dir / name / "log.txt"
    return log.exists() and f"t = 0 -> {T_END}" in log.read_text() and sw.is_locked(sweep_dir / name)


def test_job_array_survives_cancel_and_time_limit_signal_and_ends_as_direct_runs(cluster, tmp_path):
    start = time.monotonic()
    config = tmp_path / "sweep.toml"
    config.write_text(SWEEP)
    sweep_dir = tmp_path / "sw"
    r = subprocess.run([sys.executable, "-m", "granpois", "sweep", str(config), "--out", str(sweep_dir), "--slurm",
                        "--time", "10", "--limit", "2", "--signal-lead", "60"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    names = [row.name for row in sw.status(sweep_dir)]
    assert len(names) == 4
    job = cluster.run("sbatch", "--parsable", str(sweep_dir / "sweep.sbatch")).strip().split(";")[0]

    # task 1: stopped mid-run with TERM through the batch shell, then requeued by hand
    cluster.wait(lambda: _running_with_progress(sweep_dir, names[1]), 120, "task 1 to run")
    time.sleep(0.5)
    cluster.run("scancel", "--batch", "--signal=TERM", f"{job}_1", check=False)  # it may report "already
    # completing" when the task stops within scancel's retry: what counts is how the task ended
    cluster.wait(lambda: cluster.job(f"{job}_1")["JobState"] not in ("RUNNING", "COMPLETING"), 60, "task 1 to stop")
    info = cluster.job(f"{job}_1")
    assert info["JobState"] == "FAILED" and info["ExitCode"] == "75:0", info
    state = sw.read_state(sweep_dir / names[1])
    assert state["state"] == "interrupted" and 0 < state["t"] < T_END, state
    cluster.run("scontrol", "requeue", f"{job}_1")
    cluster.run("scontrol", "update", f"JobId={job}_1", "StartTime=now")  # a requeued job waits ~2 min otherwise

    # task 2: USR1, as --signal=B:USR1@60 sends before the time limit: it checkpoints and requeues itself
    cluster.wait(lambda: _running_with_progress(sweep_dir, names[2]), 120, "task 2 to run")
    time.sleep(0.5)
    cluster.run("scancel", "--batch", "--signal=USR1", f"{job}_2", check=False)

    def requeued():
        info = cluster.job(f"{job}_2")
        return info["JobState"] == "PENDING" and info["Restarts"] == "1"

    cluster.wait(requeued, 60, "task 2 to requeue itself")
    assert sw.read_state(sweep_dir / names[2])["state"] == "interrupted"
    # the self-requeue killed the running task and revoked its credential; a start within the same
    # second is refused ("Job credential revoked": slurmd compares whole seconds) and the task fails
    time.sleep(2.0)
    cluster.run("scontrol", "update", f"JobId={job}_2", "StartTime=now")

    cluster.wait(lambda: cluster.queue_empty(job), 300, "the job array to finish", step=1.0)
    for task in range(4):
        info = cluster.job(f"{job}_{task}")
        assert info["JobState"] == "COMPLETED" and info["ExitCode"] == "0:0", (task, info)
        assert info["Restarts"] == ("1" if task in (1, 2) else "0"), (task, info)
    assert [s.state for s in sw.status(sweep_dir)] == ["done"] * 4
    outputs = {task: next((sweep_dir / "slurm").glob(f"*_{job}_{task}.out")).read_text() for task in range(4)}
    for task in (1, 2):
        assert "exit code 75" in outputs[task] and "restart 1" in outputs[task]
        t_resumed = float(re.search(r"resuming from checkpoint.h5 at t = ([0-9.e+-]+)", outputs[task]).group(1))
        assert 0 < t_resumed < T_END
    assert "time limit near; checkpointed, requeueing" in outputs[2]
    slurm_s = time.monotonic() - start

    # the same final state as direct, uninterrupted runs (two at a time)
    direct = tmp_path / "direct"
    for pair in (names[:2], names[2:]):
        procs = [subprocess.Popen([sys.executable, "-m", "granpois", "run", str(sweep_dir / n / "config.toml"),
                                   "--out", str(direct / n), "-q"], stdout=subprocess.DEVNULL) for n in pair]
        assert [p.wait(timeout=300) for p in procs] == [0, 0]
    for n in names:
        (a, fa), (b, fb) = _final(sweep_dir / n), _final(direct / n)
        assert fa == fb == 1
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=f"{n}: /state/{key}")

    # resubmitted, the finished array runs nothing
    stamps = {n: (sweep_dir / n / "checkpoint.h5").stat().st_mtime_ns for n in names}
    again = cluster.run("sbatch", "--parsable", str(sweep_dir / "sweep.sbatch")).strip().split(";")[0]
    cluster.wait(lambda: cluster.queue_empty(again), 120, "the resubmitted array to finish", step=0.5)
    for task in range(4):
        text = next((sweep_dir / "slurm").glob(f"*_{again}_{task}.out")).read_text()
        assert "nothing to do" in text and "exit code 0" in text, text
    assert {n: (sweep_dir / n / "checkpoint.h5").stat().st_mtime_ns for n in names} == stamps
    print(f"\nslurm part {slurm_s:.0f} s, all {time.monotonic() - start:.0f} s")
