"""The console of a run (issue 11, item 7): the ``armocap`` logger plugin set in the default profile.

One line per job, the progress count, errors in full, a summary line; Snakemake's own full console
with ``--logger-armocap-full``. Checked on real Snakemake runs: dry runs of this repository, and a
tiny workflow (three solves writing stats.json, one job that fails) run for real.
"""

import re
from collections import Counter
from pathlib import Path

import pytest
import yaml
from snakemake_interface_logger_plugins.registry import LoggerPluginRegistry

from snakemake_logger_plugin_armocap import duration, log_tail, percent
from workflow_util import ROOT, edit_config, scratch_project, snakemake

# `15:02:11 [37/93  39%] solve  trial=steering rate=7  (14.2 s, success)`: a finished job
DONE_LINE = re.compile(
    r"^\d\d:\d\d:\d\d \[ *(?P<done>\d+)/(?P<total>\d+) +(?P<pct>\d+)%\] (?P<rule>\w+)"
    r"(?:  (?P<wildcards>\S+=\S*(?: \S+=\S*)*))?  \((?P<time>[0-9.]+ s|\d+ min \d\d s)(?:, (?P<status>.+))?\)$"
)
# `solve  trial=steering objective=min_torque init=linear rate=7`: a job of a dry run
PLAN_LINE = re.compile(r"^(?P<rule>\w+)(?:  (?P<wildcards>\S+=\S*(?: \S+=\S*)*))?$")
# what Snakemake's own console prints for every job, and the one-line console never
JOB_BLOCK_WORDS = ("reason:", "input:", "output:", "jobid:", "resources:", "wildcards:")

TINY_SNAKEFILE = """\
import json


rule all:
    input:
        expand("results/t/solves/n{rate}/stats.json", rate=[1, 2, 3]),
        "results/t/broken.txt",


rule solve:
    output:
        "results/{trial}/solves/n{rate}/stats.json",
    log:
        "logs/solve_{trial}_{rate}.log",
    run:
        ok = wildcards.rate != "3"
        with open(output[0], "w") as f:
            json.dump({"status": "success" if ok else "failed",
                       "return_status": "Solve_Succeeded" if ok else "Maximum_Iterations_Exceeded"}, f)


rule broken:
    output:
        "results/{trial}/broken.txt",
    log:
        "logs/broken_{trial}.log",
    shell:
        "for i in $(seq 1 40); do echo log line $i; done > {log}; exit 3"
"""


def job_stats(text: str) -> dict[str, int]:
    """Snakemake's `Job stats:` table (the first one in ``text``) as {rule: count}, total left out."""
    lines = text.splitlines()
    start = lines.index("Job stats:") + 3  # title, header, dashes
    counts = {}
    for line in lines[start:]:
        rule, count = line.split()
        if rule == "total":
            return counts
        counts[rule] = int(count)
    raise AssertionError(f"no total row in {text[:2000]}")


@pytest.fixture(scope="module")
def project(tmp_path_factory) -> Path:
    return scratch_project(tmp_path_factory.mktemp("console"))


@pytest.fixture
def tiny(tmp_path) -> Path:
    (tmp_path / "Snakefile").write_text(TINY_SNAKEFILE)
    return tmp_path


def test_the_plugin_is_installed_and_the_default_profile_selects_it() -> None:
    assert LoggerPluginRegistry().is_installed("armocap")
    profile = yaml.safe_load((ROOT / "profiles/default/profile.yaml").read_text())
    assert profile["logger"] in ("armocap", ["armocap"])
    assert not profile.get("logger-armocap-full", False)


def test_a_dry_run_of_the_repository_prints_one_line_per_job(project) -> None:
    run = snakemake(project, "-n", "--forceall")
    assert run.returncode == 0, (run.stdout + run.stderr)[-3000:]
    planned = job_stats(run.stdout)
    assert planned["solve"] >= 2 and sum(planned.values()) > planned["solve"]
    jobs = [m for line in run.stdout.splitlines() if (m := PLAN_LINE.match(line)) and m["rule"] in planned]
    assert Counter(m["rule"] for m in jobs) == Counter(planned), run.stdout[-3000:]
    solves = [dict(w.split("=") for w in m["wildcards"].split()) for m in jobs if m["rule"] == "solve"]
    assert all(set(s) == {"trial", "objective", "init", "rate"} for s in solves), solves[:3]
    assert len({tuple(sorted(s.items())) for s in solves}) == len(solves)  # each solve once
    for word in JOB_BLOCK_WORDS:
        assert word not in run.stdout + run.stderr, word
    # the summary of reasons stays, and names the switch to every job's reason
    assert "Reasons:" in run.stdout and "--logger-armocap-full" in run.stdout


def test_the_full_console_of_the_repository_has_every_jobs_reason(project) -> None:
    run = snakemake(project, "-n", "--forceall", "--logger-armocap-full")
    assert run.returncode == 0, (run.stdout + run.stderr)[-3000:]
    planned = job_stats(run.stdout)
    lines = run.stdout.splitlines()
    assert sum(line.startswith("    reason: ") for line in lines) == sum(planned.values())
    assert sum(line in ("rule solve:", "localrule solve:") for line in lines) == planned["solve"]


def test_verbose_gives_the_full_console_too(tiny) -> None:
    run = snakemake(tiny, "-n", "--logger", "armocap", "--verbose")
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stdout.count("    reason: ") == 5 and "rule broken:" in run.stdout


def test_a_dry_run_of_a_tiny_workflow_lists_its_jobs(tiny) -> None:
    run = snakemake(tiny, "-n", "--logger", "armocap")
    assert run.returncode == 0, run.stdout + run.stderr
    jobs = [m.group(0) for line in run.stdout.splitlines() if (m := PLAN_LINE.match(line))]
    assert sorted(jobs) == ["all", "broken  trial=t", *(f"solve  trial=t rate={n}" for n in (1, 2, 3))]


def test_snakemakes_own_error_messages_reach_the_console_whole(tmp_path) -> None:
    project = scratch_project(tmp_path / "p")
    edit_config(project, lambda c: c["trials"]["steering"].update(windw=[0, 1]))
    ours = snakemake(project, "-n")
    theirs = snakemake(project, "-n", "--logger-armocap-full")
    assert ours.returncode == theirs.returncode == 1
    assert "invalid configuration" in ours.stdout and "did you mean 'window'" in ours.stdout
    assert (ours.stdout, ours.stderr) == (theirs.stdout, theirs.stderr)


def test_a_config_error_is_printed_once_without_a_traceback(tmp_path) -> None:
    project = scratch_project(tmp_path / "p")
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"grid": {"ratez": [1, 2]}}))
    run = snakemake(project, "-n", "--configfile", str(bad))
    out = run.stdout + run.stderr
    assert run.returncode == 1, out
    assert out.count("invalid configuration") == 1, out
    assert out.count("unknown key 'ratez' (did you mean 'rates'?)") == 1, out
    assert "Traceback" not in out and 'File "' not in out and "WorkflowError" not in out, out


@pytest.mark.slow
def test_a_run_prints_one_line_per_job_the_failure_in_full_and_a_summary(tiny) -> None:
    run = snakemake(tiny, "-j2", "--keep-going", "--logger", "armocap")
    assert run.returncode == 1
    lines = run.stderr.splitlines()
    done = [m for line in lines if (m := DONE_LINE.match(line))]
    assert sorted((m["rule"], m["wildcards"]) for m in done) == [
        ("solve", f"trial=t rate={n}") for n in (1, 2, 3)
    ]
    assert [int(m["done"]) for m in done] == [1, 2, 3] and {m["total"] for m in done} == {"5"}
    assert [m["pct"] for m in done] == ["20", "40", "60"]
    status = {m["wildcards"]: m["status"] for m in done}
    assert status["trial=t rate=1"] == status["trial=t rate=2"] == "success"
    assert status["trial=t rate=3"] == "failed: Maximum_Iterations_Exceeded"
    # the failed job: rule, wildcards, log and the log's last 30 lines, after Snakemake's own error
    failed = next(i for i, line in enumerate(lines) if " FAILED " in line)
    assert re.match(r"^\d\d:\d\d:\d\d FAILED broken  trial=t  \(jobid \d+, after [0-9.]+ s\)$", lines[failed])
    assert "    log: logs/broken_t.log" in lines[failed:]
    assert "    --- logs/broken_t.log, last 30 of 40 lines ---" in lines[failed:]
    assert "    | log line 11" in lines and "    | log line 40" in lines and "    | log line 10" not in lines
    assert "returned non-zero exit status 3" in run.stderr  # Snakemake's own message, whole
    for word in JOB_BLOCK_WORDS:
        assert not any(line.lstrip().startswith(word) for line in lines), word
    assert re.fullmatch(
        r"Summary: 3 of 5 jobs done, 1 failed \(broken 1\), 1 not run, wall time 0:\d\d:\d\d; "
        r"solves of this run: 2 success, 1 failed",
        lines[-1],
    ), lines[-5:]
    # a screenful: the job-count table, three job lines, the error (30 log lines) and the ending
    assert len(lines) < 60, run.stderr


@pytest.mark.slow
def test_the_full_console_of_a_run_is_snakemakes_own(tiny) -> None:
    run = snakemake(tiny, "-j2", "--keep-going", "--logger", "armocap", "--logger-armocap-full")
    assert run.returncode == 1
    assert run.stderr.count("    reason: ") == 4 and "Error in rule broken:" in run.stderr
    assert "4 of 5 steps (80%) done" not in run.stderr and "3 of 5 steps (60%) done" in run.stderr
    assert not any(DONE_LINE.match(line) for line in run.stderr.splitlines())
    assert "Summary:" not in run.stderr


def test_log_tail_frames_the_last_lines(tmp_path) -> None:
    log = tmp_path / "job.log"
    log.write_text("".join(f"line {i}\n" for i in range(1, 8)))
    assert log_tail(str(log), lines=3) == [
        f"    --- {log}, last 3 of 7 lines ---",
        "    | line 5",
        "    | line 6",
        "    | line 7",
        "    ---",
    ]
    assert log_tail(str(log), lines=10)[0] == f"    --- {log}, all 7 lines ---"
    log.write_text("")
    assert log_tail(str(log)) == [f"    (log {log} is empty)"]
    assert "not readable" in log_tail(str(tmp_path / "missing.log"))[0]


def test_percent_and_duration() -> None:
    assert [percent(d, 93) for d in (0, 1, 37, 92, 93)] == ["0%", "1%", "39%", "98%", "100%"]
    assert [duration(s) for s in (0.04, 59.94, 187, 3725)] == ["0.0 s", "59.9 s", "3 min 07 s", "1 h 02 min"]
