"""End-to-end: a reduced grid through the real rules, the report, caching, the cluster path."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from armocap.pipeline import codehash
from workflow_util import ROOT, edit_config, scratch_project, snakemake, snakemake_env
from workflow_util import reproducible_outputs as byte_outputs

pytestmark = pytest.mark.slow

SCRIPTS = ROOT / "workflow" / "scripts"

RATES = [1, 3, 12]


def reduce(config: dict) -> None:
    config["grid"] = {
        "objectives": ["feasible", "min_torque_change"],
        "inits": ["constant", "linear"],
        "rates": RATES,
    }
    config["mechanics_checks"] = {"seed": 0, "duration": 1.0, "h": 0.01}


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    project = scratch_project(tmp_path_factory.mktemp("grid"))
    edit_config(project, reduce)
    run = snakemake(project, "-j2")
    assert run.returncode == 0, (run.stdout + run.stderr)[-4000:]
    (project / "console.txt").write_text(run.stdout + run.stderr)
    return project


def test_the_console_of_a_real_run_is_one_line_per_job_and_a_summary(project) -> None:
    lines = (project / "console.txt").read_text().splitlines()
    jobs = [line for line in lines if re.match(r"^\d\d:\d\d:\d\d \[ *\d+/\d+ +\d+%\] \w+", line)]
    total = int(re.search(r"/(\d+) ", jobs[0]).group(1))
    assert len(jobs) == total  # every job once, none of the library's own INFO lines
    assert not any(" INFO " in line or line.lstrip().startswith("reason:") for line in lines)
    assert re.match(
        rf"Summary: {total} of {total} jobs done, 0 failed, .*solves of this run: 12 success, 0 failed",
        lines[-1],
    )
    assert len(lines) <= total + 30  # Snakemake's job table, the job lines, the log path, the summary


def test_grid_metrics_and_report(project) -> None:
    res = project / "results" / "steering"
    errors = pd.read_csv(res / "metrics" / "errors.tsv", sep="\t")
    assert len(errors) == 2 * 2 * len(RATES) + len(RATES)  # solves + the ik_spline baseline
    grid = errors[errors["objective"] != "ik_spline"]
    assert (grid["status"] == "success").all(), grid[["objective", "init", "rate_n", "return_status"]]
    ref = grid[grid["rate_n"] == 1]
    assert (ref["error_mean"] == 0).all()  # the reference compared with itself
    assert (grid[grid["rate_n"] > 1]["error_mean"] > 0).all()
    assert errors["k_max"].unique().tolist() == [48]  # min over n of n (49 div n) for n = 1, 3, 12
    assert errors["elbow_err_mean_mm"].notna().all() and (errors["elbow_err_mean_mm"] < 30).all()
    for objective in ("feasible", "min_torque_change"):
        stats = json.loads((res / "solves" / objective / "linear" / "n12" / "stats.json").read_text())
        assert stats["status"] == "success" and stats["max_constraint_violation"] < 1e-8
        assert stats["included_nodes"] == [0, 12, 24, 36, 48]
        traj = pd.read_csv(res / "solves" / objective / "linear" / "n12" / "trajectory.tsv", sep="\t")
        assert len(traj) == 50 and traj["tau0"].isna().tolist() == [False] * 49 + [True]
    timings = pd.read_csv(res / "metrics" / "timings.tsv", sep="\t")
    assert len(timings) == len(errors) and not {"solve_s", "build_s"} & set(errors.columns)
    assert (timings.loc[timings["objective"] != "ik_spline", ["build_s", "solve_s"]] > 0).all().all()
    findings = pd.read_csv(res / "findings.tsv", sep="\t")
    assert set(findings["verdict"]) <= {"agree", "disagree", "partly", "no verdict"} and len(findings) >= 8
    for name in ("fig3_residuals", "fig5_errors_linear", "fig7_shoulder_torques", "joint_centre_errors"):
        assert (res / "figures" / f"{name}.png").stat().st_size > 10_000
    report = project / "results" / "report.html"
    assert report.exists() and report.stat().st_size > 100_000
    assert (project / "results" / "summary.tsv").exists()


def test_second_run_does_nothing(project) -> None:
    again = snakemake(project, "-j2")
    assert again.returncode == 0
    assert "Nothing to be done" in again.stdout + again.stderr


def reproducible_outputs(project) -> dict[str, bytes]:
    """The grid run's byte-for-byte outputs (2 objectives x 2 guesses x the rates)."""
    return byte_outputs(project, 2 * 2 * len(RATES))


def test_a_second_run_from_clean_gives_the_same_bytes(project, tmp_path) -> None:
    # one job at a time instead of two: neither the order nor the concurrency may change a number
    other = scratch_project(tmp_path / "again")
    edit_config(other, reduce)
    run = snakemake(other, "-j1")
    assert run.returncode == 0, (run.stdout + run.stderr)[-3000:]
    ours, theirs = reproducible_outputs(project), reproducible_outputs(other)
    assert [k for k in ours if ours[k] != theirs[k]] == []


def test_killed_mid_grid_the_rerun_completes_with_an_uninterrupted_runs_results(project, tmp_path) -> None:
    other = scratch_project(tmp_path / "killed")
    edit_config(other, reduce)
    solves = other / "results" / "steering" / "solves"
    proc = subprocess.Popen(
        [sys.executable, "-m", "snakemake", "-j2"],
        cwd=other,
        env=snakemake_env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 600
    while len(list(solves.rglob("stats.json"))) < 3:
        assert proc.poll() is None, "the pipeline ended before it could be interrupted"
        assert time.monotonic() < deadline, "no solve finished within 10 minutes"
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)  # Snakemake and its running jobs, without any clean-up
    proc.wait()
    done = sorted(solves.rglob("stats.json"))
    assert 3 <= len(done) < 2 * 2 * len(RATES), "the kill did not land in the middle of the grid"
    for stats in done:  # whatever has its final name is complete (written to a temporary, then renamed)
        assert json.loads(stats.read_text())["status"] in ("success", "failed")
        traj = pd.read_csv(stats.parent / "trajectory.tsv", sep="\t")
        assert len(traj) == 50
    # a killed Snakemake leaves its lock (it cannot tell a dead owner from a live one): the rerun
    # says so, `--unlock` removes it, and the jobs that were running are rerun as incomplete
    locked = snakemake(other, "-j2")
    assert locked.returncode != 0 and "--unlock" in locked.stderr
    assert snakemake(other, "--unlock").returncode == 0
    rerun = snakemake(other, "-j2")
    assert rerun.returncode == 0, (rerun.stdout + rerun.stderr)[-3000:]
    ours, theirs = reproducible_outputs(project), reproducible_outputs(other)
    assert [k for k in ours if ours[k] != theirs[k]] == []
    assert (other / "results" / "report.html").stat().st_size > 100_000


def test_failed_solves_leave_every_other_target_intact_and_show_in_the_results(project, tmp_path) -> None:
    keys = [(o, "linear", n) for o in ("feasible", "min_torque_change") for n in (1, 12)]
    solves = project / "results" / "steering" / "solves"
    iterations = {
        k: json.loads((solves / k[0] / k[1] / f"n{k[2]}" / "stats.json").read_text())["iterations"]
        for k in keys
    }
    fit = json.loads((project / "results" / "steering" / "marker_fit" / "stats.json").read_text())[
        "iterations"
    ]
    # the marker fit (which gives epsilon) and the quickest solves converge, the others hit the budget
    budget = max(min(iterations.values()), fit)
    assert max(iterations.values()) > budget, iterations

    def tight(config: dict) -> None:
        reduce(config)
        config["grid"] = {
            "objectives": ["feasible", "min_torque_change"],
            "inits": ["linear"],
            "rates": [1, 12],
        }
        config.setdefault("solver", {})["max_iter"] = budget

    other = scratch_project(tmp_path / "budget")
    edit_config(other, tight)
    run = snakemake(other, "-j2")
    assert run.returncode == 0, (run.stdout + run.stderr)[-3000:]  # failed solves are data
    errors = pd.read_csv(other / "results" / "steering" / "metrics" / "errors.tsv", sep="\t")
    grid = errors[errors["objective"] != "ik_spline"].set_index(["objective", "init", "rate_n"])
    for key, its in iterations.items():
        row = grid.loc[key]
        if its <= budget:
            assert row["status"] == "success", row["return_status"]
            rel = f"results/steering/solves/{key[0]}/{key[1]}/n{key[2]}/trajectory.tsv"
            assert (other / rel).read_bytes() == (project / rel).read_bytes()  # untouched by the failures
        else:
            assert row["status"] == "failed" and "Maximum_Iterations_Exceeded" in row["return_status"]
            assert row["iterations"] == budget and np.isnan(row["error_mean"])
    for name in ("fig5_errors_linear", "fig7_shoulder_torques", "solver_effort"):
        assert (other / "results" / "steering" / "figures" / f"{name}.png").stat().st_size > 10_000
    assert (other / "results" / "report.html").stat().st_size > 100_000


def test_changing_one_axis_reruns_only_what_depends_on_it(project) -> None:
    edit_config(project, lambda c: c["grid"].update(rates=[1, 3, 12, 13]))
    plan = snakemake(project, "-n", "--quiet", "rules")
    assert plan.returncode == 0, plan.stderr[-2000:]
    text = plan.stdout
    assert "solve" in text and "metrics" in text
    for untouched in ("clean", "personalise", "marker_fit", "verify_mechanics"):
        assert f"\n{untouched} " not in text and not text.startswith(f"{untouched} "), text
    edit_config(project, lambda c: c["grid"].update(rates=RATES))


def test_cluster_profile_plans_and_generic_cluster_executor_runs(project) -> None:
    dry = snakemake(project, "--profile", "profiles/slurm", "-n", "--forcerun", "solve")
    assert dry.returncode == 0, (dry.stdout + dry.stderr)[-3000:]
    run = snakemake(
        project,
        "--executor",
        "cluster-generic",
        "--cluster-generic-submit-cmd",
        "bash",
        "-j2",
        "--forcerun",
        "figures",
        "--latency-wait",
        "5",
    )
    assert run.returncode == 0, (run.stdout + run.stderr)[-3000:]
    assert (project / "results" / "steering" / "figures" / "fig6_error_evolution.png").exists()


def rule_scripts() -> dict[str, str]:
    """Each rule of workflow/rules/ with a script: rule name -> script name."""
    out = {}
    for f in (ROOT / "workflow" / "rules").glob("*.smk"):
        for block in re.split(r"(?m)^(?=rule )", f.read_text()):
            name = re.match(r"rule (\w+):", block)
            script = re.search(r'script:\s*\n\s*"\.\./scripts/(\w+)\.py"', block)
            if name and script:
                out[name.group(1)] = script.group(1)
    return out


def rules_with_changed_params(project, package_root) -> set[str]:
    """The rules of the DAG that `snakemake --summary` reports as 'params changed', with the
    library imported from ``package_root`` (the code hashes are computed from that copy)."""
    env = {**snakemake_env(), "PYTHONPATH": str(package_root)}
    run = subprocess.run(
        [sys.executable, "-m", "snakemake", "--summary"], cwd=project, capture_output=True, text=True, env=env
    )
    assert run.returncode == 0, run.stderr[-3000:]
    rows = [line.split("\t") for line in run.stdout.splitlines() if line.count("\t") >= 4]
    header = rows[0]
    return {r[header.index("rule")] for r in rows[1:] if r[header.index("status")] == "params changed"}


def test_an_edit_of_a_library_module_reruns_exactly_the_rules_whose_scripts_import_it(
    project, tmp_path
) -> None:
    package = tmp_path / "pkg"
    shutil.copytree(
        ROOT / "src" / "armocap", package / "armocap", ignore=shutil.ignore_patterns("__pycache__")
    )
    assert rules_with_changed_params(project, package) == set()  # the same code: the same hashes
    edited = "analysis/metrics.py"
    path = package / "armocap" / edited
    path.write_text(path.read_text() + "\n# an edit that changes no number\n")
    scripts = rule_scripts()
    importing = {
        rule
        for rule, script in scripts.items()
        if edited
        in {
            p.relative_to(codehash.PACKAGE_DIR).as_posix()
            for p in codehash.script_closure(SCRIPTS / f"{script}.py")
        }
    }
    assert {"metrics", "ik_spline"} <= importing and "solve" not in importing
    in_dag = importing - {"synthetic_trial"}
    assert rules_with_changed_params(project, package) == in_dag


def test_a_trials_start_reruns_its_marker_fit_and_solves_only(project) -> None:
    """The paper's start (rest) by default, recorded in every fit's and solve's stats; a trial's
    start reaches its marker fit and solves alone, as their own param: its cleaning, model and IK
    do not rerun, nor does anything when ocp.start changes under a trial that sets its own."""
    res = project / "results" / "steering"
    records = [res / "marker_fit" / "stats.json", *sorted((res / "solves").rglob("stats.json"))]
    assert len(records) == 1 + 2 * 2 * len(RATES)
    for path in records:
        stats = json.loads(path.read_text())
        assert stats["start"] == "rest" and stats["max_eq3_residual"] < 1e-8, path
    config_file = project / "config" / "config.yaml"
    shipped = config_file.read_text()
    try:
        edit_config(project, lambda c: c["trials"]["steering"].update(start="free"))
        assert rules_with_changed_params(project, ROOT / "src") - {"report"} == {"marker_fit", "solve"}
        config_file.write_text(shipped)

        def global_free_trial_rest(c: dict) -> None:
            c.setdefault("ocp", {})["start"] = "free"
            c["trials"]["steering"]["start"] = "rest"

        edit_config(project, global_free_trial_rest)
        assert rules_with_changed_params(project, ROOT / "src") <= {"report"}
    finally:
        config_file.write_text(shipped)


def test_an_edit_of_the_inactive_solvers_options_reruns_no_computation(project) -> None:
    config_file = project / "config" / "config.yaml"
    shipped = config_file.read_text()
    edit_config(project, lambda c: c.setdefault("solver", {}).setdefault("sqpmethod", {}).update(tol_pr=1e-9))
    try:
        # the report's parameter is the whole config it shows; no solve, fit or table reruns
        assert rules_with_changed_params(project, ROOT / "src") <= {"report"}
    finally:
        config_file.write_text(shipped)


def test_the_joint_angles_of_every_result_and_the_study(project) -> None:
    res = project / "results" / "steering"
    angles = pd.read_csv(res / "angles.tsv", sep="\t")
    solves = [
        f"{o}/{i}/n{n}"
        for o in ("feasible", "min_torque_change")
        for i in ("constant", "linear")
        for n in RATES
    ]
    assert list(dict.fromkeys(angles["source"])) == [
        "ik",
        "marker_fit",
        *(f"baseline/n{n}" for n in RATES),
        *solves,
    ]
    ik = angles[angles["source"] == "ik"]
    assert (
        len(ik) == 50
        and ik.filter(like="_deg").notna().all().all()
        and ik.filter(like="_Nm").isna().all().all()
    )
    # the steering posture: the upper arm raised forward, the elbow bent, the forearm pronated
    assert ik["shoulder_elevation_deg"].min() > 10 and ik["shoulder_elevation_deg"].max() < 60
    assert ik["elbow_flexion_deg"].min() > 70 and ik["elbow_flexion_deg"].max() < 95
    assert ik["forearm_pronation_deg"].min() > 60 and ik["forearm_pronation_deg"].max() < 150
    for key in solves:
        own = pd.read_csv(res / "solves" / key / "angles.tsv", sep="\t")
        rows = angles[angles["source"] == key].reset_index(drop=True)
        pd.testing.assert_frame_equal(own, rows, check_exact=True)
        assert own["elbow_flexion_Nm"].iloc[:-1].notna().all() and np.isnan(own["elbow_flexion_Nm"].iloc[-1])
    # elevation works against gravity: the mean elevation torque of min torque change is positive
    mtc = angles[angles["source"] == "min_torque_change/linear/n1"]
    assert mtc["shoulder_elevation_Nm"].mean() > 1.0
    record = json.loads((res / "angles.json").read_text())
    assert record["forward"] == "-z" and record["forward_source"]["estimated"]
    assert record["thorax"] == "lab axes (vertical +y, forward -z)"
    assert (res / "figures" / "angles.png").stat().st_size > 10_000
    study = pd.read_csv(project / "results" / "study.tsv", sep="\t")
    assert study["trial"].tolist() == ["steering"] and study["solves_success"].tolist() == [12]
    assert 0 < study["marker_fit_rms_mm"].iloc[0] < 10 and study["elbow_err_mean_mm"].notna().all()
    assert (project / "results" / "figures" / "study.png").is_file()


def test_exports_of_chosen_results(project) -> None:
    def chosen(config):
        reduce(config)
        config["trials"]["steering"]["export"] = {
            "formats": ["mot", "sto", "trc", "csv"],
            "sources": ["ik", "min_torque_change/linear/n12"],
        }

    edit_config(project, chosen)
    run = snakemake(project, "-j2", "results/steering/export")
    assert run.returncode == 0, run.stderr[-3000:]
    out = project / "results" / "steering" / "export"
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == sorted(
        [
            "ik.mot",
            "ik.trc",
            "ik.csv",
            *(f"min_torque_change-linear-n12.{e}" for e in ("mot", "sto", "trc", "csv")),
        ]
    )
    head = (out / "min_torque_change-linear-n12.sto").read_text().splitlines()[:7]
    assert head[:2] == ["Inverse Dynamics Generalized Forces", "version=1"] and head[5] == "endheader"
    assert head[6].split("\t")[:3] == ["time", "elv_angle_moment", "shoulder_elv_moment"]

    def unknown(config):
        config["trials"]["steering"]["export"]["sources"] = ["ik", "min_torque_change/linear/n2"]

    edit_config(project, unknown)
    bad = snakemake(project, "-n")
    assert bad.returncode != 0
    assert "trials.steering.export.sources" in bad.stdout + bad.stderr and "n2" in bad.stdout + bad.stderr
    edit_config(project, lambda config: config["trials"]["steering"].pop("export"))
