"""A real SLURM for the end-to-end test of profiles/slurm: .ci/slurm-up's one-node cluster on
this machine (or a SLURM found running), and what squeue and a run's logs say about its jobs."""

from __future__ import annotations

import os
import re
import subprocess
from dataclasses import dataclass
from pathlib import Path

from workflow_util import ROOT

SLURM_UP = ROOT / ".ci" / "slurm-up"
SLURM_DOWN = ROOT / ".ci" / "slurm-down"
UP_LINE = re.compile(r"^SLURM up: partition=(\S+) node=(\S+) cpus=(\d+) started=(\S+)", re.M)
SUBMITTED = re.compile(r"^Job (\d+) has been submitted with SLURM jobid (\d+) \(log: (.+)\)\.$", re.M)
RUN_ID = re.compile(r"^SLURM run ID: (\S+)$", re.M)


@dataclass(frozen=True)
class Slurm:
    """A SLURM that answers: its default partition and node, and the daemons this session
    started (name, process id), none where it was found running."""

    partition: str
    node: str
    cpus: int
    started: tuple[tuple[str, int], ...]
    state: Path


def slurm_up(state: Path) -> Slurm:
    """Start the one-node SLURM of .ci/slurm-up in ``state`` (installing its packages where they
    are missing and apt-get can), or find one running. Where SLURM cannot run here (not root, the
    packages not installable) the test skips with the script's reason; where ``CI`` is set it
    fails instead, as it does on any other failure."""
    import pytest

    done = subprocess.run(
        ["bash", str(SLURM_UP), "--install", str(state)], capture_output=True, text=True, timeout=900
    )
    said = (done.stdout + done.stderr).strip()
    if done.returncode == 2:
        if os.environ.get("CI"):
            pytest.fail(f"CI must run the SLURM test, but: {said}")
        pytest.skip(said)
    assert done.returncode == 0, f".ci/slurm-up failed (exit {done.returncode}):\n{said}"
    up = UP_LINE.search(done.stdout)
    assert up, f".ci/slurm-up said no 'SLURM up:' line:\n{said}"
    started: list[tuple[str, int]] = []
    if up.group(4) != "none":
        for line in (state / "started").read_text().splitlines():
            name, pid = line.split()
            started.append((name, int(pid)))
        assert [name for name, _ in started] == up.group(4).split(",")
    return Slurm(up.group(1), up.group(2), int(up.group(3)), tuple(started), state)


def alive(name: str, pid: int) -> bool:
    """Whether process ``pid`` is still the daemon ``name`` (not ended, its id not reused)."""
    try:
        return Path(f"/proc/{pid}/comm").read_text().strip() == name
    except OSError:
        return False


def job_processes() -> list[int]:
    """The processes of the jobs of .ci/slurm-up's cluster (SLURM_CLUSTER_NAME=armocap)."""
    found = []
    for environ in Path("/proc").glob("[0-9]*/environ"):
        try:
            if b"SLURM_CLUSTER_NAME=armocap" in environ.read_bytes().split(b"\0"):
                found.append(int(environ.parent.name))
        except OSError:  # ended meanwhile, or not ours to read
            continue
    return found


def slurm_down(slurm: Slurm) -> None:
    """Stop the daemons that :func:`slurm_up` started, by their process ids (.ci/slurm-down),
    and check that each one has ended, and every process of the cluster's jobs with them; a
    SLURM found running is left as it was."""
    if not slurm.started:
        return
    done = subprocess.run(
        ["bash", str(SLURM_DOWN), str(slurm.state)], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert [f"{n} ({p})" for n, p in slurm.started if alive(n, p)] == []
    assert job_processes() == [], done.stdout


@dataclass(frozen=True)
class SlurmJob:
    """One job as squeue lists it."""

    id: int
    state: str
    name: str
    comment: str


def squeue(*, finished: bool = True) -> dict[int, SlurmJob]:
    """The cluster's jobs by id; with ``finished``, those that ended within MinJobAge too."""
    args = ["squeue", "-h", "-o", "%i|%T|%j|%k", *(["--states=all"] if finished else [])]
    done = subprocess.run(args, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    jobs = {}
    for line in done.stdout.splitlines():
        job_id, state, name, comment = line.split("|", 3)
        jobs[int(job_id)] = SlurmJob(int(job_id), state, name, comment)
    return jobs


@dataclass(frozen=True)
class Submission:
    """A cluster job that a Snakemake run submitted: its SLURM job id, the run's SLURM run id
    (every job's SLURM name) and the SLURM log the executor plugin named."""

    slurm_id: int
    run_id: str
    log: Path


def submissions(project: Path) -> list[Submission]:
    """Every SLURM submission of every Snakemake run of ``project``, from its logs in
    .snakemake/log/, in the order they were made."""
    out = []
    for log in sorted((project / ".snakemake" / "log").glob("*.snakemake.log")):
        text = log.read_text()
        run_ids = RUN_ID.findall(text)
        found = SUBMITTED.findall(text)
        if not found:
            continue
        assert len(run_ids) == 1, f"{log}: {len(run_ids)} SLURM run ids"
        out += [Submission(int(slurm_id), run_ids[0], Path(path)) for _, slurm_id, path in found]
    return out


def job_comment(rule: str, wildcards: dict[str, str]) -> str:
    """The comment the executor plugin gives a job of ``rule``: rule_<rule>_wildcards_<values>."""
    values = "_".join(wildcards.values())
    return f"rule_{rule}_wildcards_{values}" if values else f"rule_{rule}"
