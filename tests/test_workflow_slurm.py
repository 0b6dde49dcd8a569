"""End-to-end on a real SLURM: a reduced grid through profiles/slurm on the one-node cluster of
.ci/slurm-up (docs/pipeline.md#running-on-a-cluster), against the same grid run locally."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from slurm_util import Slurm, job_comment, slurm_down, slurm_up, squeue, submissions
from workflow_util import ROOT, edit_config, min_torque_change_grid, scratch_project, snakemake, snakemake_env
from workflow_util import reproducible_outputs as byte_outputs

RATES = [1, 4]
CHECK_TARGET = "results/steering/solves/min_torque_change/linear/n4/stats.json"
"""The one-solve run that docs/pipeline.md gives as the check of a cluster before a long run."""
RETRIED = {"trial": "steering", "objective": "min_torque_change", "init": "linear", "rate": "1"}
"""The solve whose SLURM job the retry test cancels once mid-run: it is tried again."""
FAILED = {**RETRIED, "rate": "4"}
"""The solve whose SLURM job the retry test cancels mid-run twice: it is recorded as failed."""
JOB_BLOCK = re.compile(r"^(local)?rule (\w+):\n((?:    .*\n)*)", re.M)


def reduce(config: dict) -> None:
    min_torque_change_grid(config, RATES)


def local_rules() -> set[str]:
    """The rules that workflow/rules/common.smk declares local: never a cluster job."""
    text = (ROOT / "workflow" / "rules" / "common.smk").read_text()
    block = re.search(r"^localrules:\n((?:[ \t]+\w+,?\n)+)", text, re.M)
    assert block, "workflow/rules/common.smk has no localrules block"
    return set(re.findall(r"\w+", block.group(1)))


def cluster_section() -> str:
    text = (ROOT / "docs" / "pipeline.md").read_text()
    section = re.search(r"^## Running on a cluster\n(.*?)(?=^## )", text, re.M | re.S)
    assert section, "docs/pipeline.md has no 'Running on a cluster' section"
    return section.group(1)


def test_the_cluster_docs_name_every_local_rule_and_the_commands_the_slurm_test_runs() -> None:
    section = cluster_section()
    assert {"all", "summary", "report"} <= local_rules()
    assert [r for r in sorted(local_rules()) if f"`{r}`" not in section] == []
    for command in (".ci/slurm-up", ".ci/slurm-down", CHECK_TARGET, *slurm_args("debug")):
        assert command in section, command


def slurm_args(partition: str) -> tuple[str, ...]:
    """The options of a run through profiles/slurm on a cluster without accounting, as the docs
    give them, and the two the test adds: every SLURM log kept (the plugin deletes a successful
    job's), and a first status check 2 s after a job ends instead of 40."""
    return (
        "--profile",
        "profiles/slurm",
        "--default-resources",
        f"slurm_partition={partition}",
        "--slurm-status-command",
        "squeue",
        "--slurm-no-account",
        "--slurm-keep-successful-logs",
        "--slurm-init-seconds-before-status-checks",
        "2",
    )


def jobs_run(project: Path) -> list[tuple[bool, str, tuple[tuple[str, str], ...]]]:
    """Every job that the Snakemake runs of ``project`` started, from their logs: (local or not,
    rule, wildcards); a cluster job's block says `rule`, a local rule's `localrule`."""
    out = []
    for log in sorted((project / ".snakemake" / "log").glob("*.snakemake.log")):
        for local, rule, body in JOB_BLOCK.findall(log.read_text()):
            found = re.search(r"^    wildcards: (.*)$", body, re.M)
            pairs = [w.split("=", 1) for w in found.group(1).split(", ")] if found else []
            out.append((bool(local), rule, tuple((k, v) for k, v in pairs)))
    return out


def reproducible_outputs(project: Path) -> dict[str, bytes]:
    """The reduced grid's byte-for-byte outputs (one objective and guess at the rates)."""
    return byte_outputs(project, len(RATES))


def timed(project: Path, *args: str) -> tuple[float, str]:
    """Run Snakemake in ``project``; its wall time (s) and its console, once it has succeeded."""
    start = time.monotonic()
    run = snakemake(project, *args, timeout=1800)
    assert run.returncode == 0, (run.stdout + run.stderr)[-4000:]
    return time.monotonic() - start, run.stdout + run.stderr


@pytest.fixture(scope="module")
def slurm():
    # under /tmp, not pytest's own directory (root-only): munged wants its socket reachable by all
    state = Path(tempfile.mkdtemp(prefix="armocap-slurm-"))
    cluster = slurm_up(state)
    yield cluster
    slurm_down(cluster)
    shutil.rmtree(state, ignore_errors=True)


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    project = scratch_project(tmp_path_factory.mktemp("local"))
    edit_config(project, reduce)
    return project, timed(project, "-j2")[0]


@pytest.fixture(scope="module")
def on_slurm(slurm: Slurm, tmp_path_factory):
    """The reduced grid through profiles/slurm: first the docs' one-solve check of a cluster,
    then the rest; returns the project and the two runs' wall times."""
    project = scratch_project(tmp_path_factory.mktemp("slurm"))
    edit_config(project, reduce)
    check, said = timed(project, *slurm_args(slurm.partition), CHECK_TARGET)
    assert "Summary: 6 of 6 jobs done, 0 failed" in said, said[-3000:]  # as the docs say it ends
    rest, _ = timed(project, *slurm_args(slurm.partition))
    return project, check, rest


@pytest.mark.slow
def test_every_job_ran_as_a_slurm_job_but_the_local_rules_and_every_target_exists(local, on_slurm) -> None:
    project, _, _ = on_slurm
    ours, theirs = jobs_run(project), jobs_run(local[0])
    assert sorted((r, w) for _, r, w in ours) == sorted((r, w) for _, r, w in theirs)  # each job once
    assert {r for is_local, r, _ in ours if is_local} == local_rules() & {r for _, r, _ in ours}
    cluster = sorted(job_comment(r, dict(w)) for is_local, r, w in ours if not is_local)
    assert "rule_stages_wildcards_steering" in cluster and job_comment("solve", FAILED) in cluster
    subs = submissions(project)
    assert len({s.run_id for s in subs}) == 2  # the check's run and the full run
    listed = squeue()
    assert sorted(listed[s.slurm_id].comment for s in subs) == cluster
    for sub in subs:
        job = listed[sub.slurm_id]
        assert (job.state, job.name) == ("COMPLETED", sub.run_id), job
        rule = re.match(r"rule_(\w+?)_wildcards_", job.comment).group(1)
        assert sub.log.name == f"{sub.slurm_id}.log" and sub.log.is_relative_to(project / ".snakemake")
        text = sub.log.read_text()  # the job step's own Snakemake, run by SLURM inside the job
        assert "--executor slurm-jobstep" in text and f"Finished jobid: 0 (Rule: {rule})" in text
    # every target is there and up to date: a local plan has nothing left to do
    again = snakemake(project, "-n")
    assert again.returncode == 0 and "Nothing to be done" in again.stdout + again.stderr
    assert (project / "results" / "report.html").stat().st_size > 100_000
    assert (project / "results" / "summary.tsv").is_file()


@pytest.mark.slow
def test_the_slurm_runs_tables_and_trajectories_equal_a_local_runs_byte_for_byte(
    slurm, local, on_slurm, capsys
) -> None:
    project, check, rest = on_slurm
    ours, theirs = reproducible_outputs(project), reproducible_outputs(local[0])
    assert [k for k in ours if ours[k] != theirs[k]] == []
    with capsys.disabled():
        print(
            f"\nSLURM: the reduced grid ran on SLURM (partition {slurm.partition}, node {slurm.node}, "
            f"{slurm.cpus} CPUs; {len(submissions(project))} SLURM jobs, the local rules on this "
            f"machine): {check + rest:.0f} s (check {check:.0f} s + rest {rest:.0f} s) against "
            f"{local[1]:.0f} s for a local run with -j2; {len(ours)} tables and trajectories equal byte for byte"
        )


def cancel_mid_run(project: Path, proc: subprocess.Popen, plan: dict[str, int]) -> dict[str, list[int]]:
    """Cancel the SLURM jobs of the run ``proc`` of ``project`` as ``plan`` says (a job's comment
    -> how many of its tries), each once SLURM runs it and its job step has started the rule (the
    job's SLURM log shows the rule's header), polling squeue; the cancelled ids per comment."""
    cancelled: dict[str, list[int]] = {comment: [] for comment in plan}
    deadline = time.monotonic() + 900
    while any(len(cancelled[c]) < n for c, n in plan.items()):
        assert proc.poll() is None, f"the run ended before its jobs could be cancelled: {cancelled}"
        assert time.monotonic() < deadline, f"not every job to cancel ran within 15 minutes: {cancelled}"
        logs = {s.slurm_id: s.log for s in submissions(project)}
        for job in squeue(finished=False).values():
            ours = cancelled.get(job.comment)
            if ours is None or len(ours) >= plan[job.comment] or job.id in ours or job.state != "RUNNING":
                continue
            if job.id in logs and logs[job.id].is_file() and "rule solve:" in logs[job.id].read_text():
                subprocess.run(["scancel", str(job.id)], check=True, timeout=60)
                ours.append(job.id)
        time.sleep(0.2)
    return cancelled


def run_in_background(project: Path, console: Path, *args: str) -> subprocess.Popen:
    with console.open("w") as out:
        return subprocess.Popen(
            [sys.executable, "-m", "snakemake", *args],
            cwd=project,
            env=snakemake_env(),
            stdout=out,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )


@pytest.mark.slow
def test_a_cancelled_job_is_retried_a_twice_cancelled_one_recorded_and_the_rerun_ends_with_the_local_bytes(
    slurm, local, on_slurm, tmp_path, capsys
) -> None:
    # the finished SLURM project without its solves: the run submits them and all they feed
    project = tmp_path / "cancelled"
    shutil.copytree(on_slurm[0], project, symlinks=True)
    for made in (".snakemake/log", ".snakemake/slurm_logs", "results/steering/solves"):
        shutil.rmtree(project / made)
    solves = project / "results" / "steering" / "solves" / "min_torque_change" / "linear"
    retried, failed = job_comment("solve", RETRIED), job_comment("solve", FAILED)
    start = time.monotonic()
    proc = run_in_background(project, tmp_path / "console.txt", *slurm_args(slurm.partition))
    try:
        # the first solve's first try, the second's both (retries: 1 in the profile)
        cancelled = cancel_mid_run(project, proc, {retried: 1, failed: 2})
        proc.wait(timeout=1800)
    finally:
        if proc.poll() is None:  # a failed assertion: stop the run, which cancels its jobs
            os.killpg(proc.pid, signal.SIGINT)
            proc.wait(timeout=300)
    first = time.monotonic() - start
    said = (tmp_path / "console.txt").read_text()
    assert proc.returncode != 0, said[-3000:]
    assert re.search(r"^Summary: \d+ of \d+ jobs done, 1 failed \(solve 1\)", said, re.M), said[-3000:]
    listed = squeue()
    tries = {c: [s for s in submissions(project) if listed[s.slurm_id].comment == c] for c in cancelled}
    assert [s.slurm_id for s in tries[retried]][:1] == cancelled[retried]
    assert [listed[s.slurm_id].state for s in tries[retried]] == ["CANCELLED", "COMPLETED"]
    assert [s.slurm_id for s in tries[failed]] == cancelled[failed]  # two tries, then given up
    assert [listed[s.slurm_id].state for s in tries[failed]] == ["CANCELLED", "CANCELLED"]
    for sub in tries[retried][:1] + tries[failed]:  # each cancelled mid-run, its SLURM log kept
        assert "rule solve:" in sub.log.read_text() and "Finished jobid" not in sub.log.read_text()
    log = "".join(p.read_text() for p in (project / ".snakemake" / "log").glob("*.snakemake.log"))
    for job_id in cancelled[retried] + cancelled[failed]:
        assert f"SLURM-job '{job_id}' failed, SLURM status is: 'CANCELLED'" in log
    # recorded as a local run records a failed job: the retried solve's result is there, byte
    # for byte, the failed one's is not, nor anything it feeds
    ref = local[0] / "results" / "steering" / "solves" / "min_torque_change" / "linear"
    done = f"n{RETRIED['rate']}/trajectory.tsv"
    assert (solves / done).read_bytes() == (ref / done).read_bytes()
    assert [f.name for f in (solves / f"n{FAILED['rate']}").glob("*") if f.suffix in (".tsv", ".json")] == []
    ran = {rule for _, rule, _ in jobs_run(project)}  # the runs so far: this one
    assert "solve" in ran and not {"metrics", "report"} & ran
    # the rerun submits the failed solve and what it feeds, and ends with a local run's bytes
    rerun, _ = timed(project, *slurm_args(slurm.partition))
    after = squeue()
    rerun_jobs = [after[s.slurm_id] for s in submissions(project) if s.run_id != tries[failed][0].run_id]
    assert [j.comment for j in rerun_jobs if j.comment.startswith("rule_solve_")] == [failed]
    assert {j.state for j in rerun_jobs} == {"COMPLETED"}
    ours, theirs = reproducible_outputs(project), reproducible_outputs(local[0])
    assert [k for k in ours if ours[k] != theirs[k]] == []
    assert (project / "results" / "report.html").stat().st_size > 100_000
    with capsys.disabled():
        print(
            f"\nSLURM: solve n{RETRIED['rate']}'s job {cancelled[retried][0]} cancelled mid-run and "
            f"retried as job {tries[retried][1].slurm_id}; solve n{FAILED['rate']}'s jobs "
            f"{' and '.join(map(str, cancelled[failed]))} cancelled, recorded as failed ({first:.0f} s); "
            f"the rerun ({rerun:.0f} s) ended with the local run's bytes"
        )
