"""A study through Snakemake's planner: a 100-row trial sheet, and two trials of one subject that
plan one shared calibration (dry runs on a scratch copy of the project)."""

from __future__ import annotations

import re

import pytest
import yaml

from workflow_util import scratch_project, snakemake


@pytest.fixture
def study(tmp_path):
    """The shipped trial's settings as trial_defaults, a small grid, subject S01; write_sheet(n)."""
    project = scratch_project(tmp_path / "armocap")
    path = project / "config" / "config.yaml"
    config = yaml.safe_load(path.read_text())
    steering = config.pop("trials")["steering"]
    config["trial_defaults"] = {
        k: v for k, v in steering.items() if k not in ("file", "window", "subject", "truth")
    }
    config["trial_defaults"]["personalise"] = {"method": "functional"}  # so that it calibrates
    config["trial_sheet"] = "config/trials.tsv"
    config["subjects"] = {"S01": {"height": 1.76, "mass": 75.0}}
    config["grid"] = {"objectives": ["min_torque"], "inits": ["linear"], "rates": [1, 2]}
    path.write_text(yaml.safe_dump(config, sort_keys=False))

    def write_sheet(n: int, subject: str = "S01") -> None:
        rows = ["trial\tfile\tformat\twindow_start\twindow_end\tsubject"]
        rows += [
            f"t{i:03d}\tdata/raw/steering_quarter_turn.csv\toptitrack_csv\t0.20\t0.69\t{subject}"
            for i in range(n)
        ]
        (project / "config" / "trials.tsv").write_text("\n".join(rows) + "\n")

    return project, write_sheet


def job_counts(text: str) -> dict[str, int]:
    return {m[1]: int(m[2]) for m in re.finditer(r"^(\w+)\s+(\d+)$", text, re.M)}


def test_a_100_row_sheet_plans_every_trial(study) -> None:
    project, write_sheet = study
    write_sheet(100)
    run = snakemake(project, "-n", "--quiet", "rules")
    assert run.returncode == 0, (run.stdout + run.stderr)[-3000:]
    counts = job_counts(run.stdout + run.stderr)
    for rule in ("clean", "personalise", "ik", "marker_fit", "metrics"):
        assert counts[rule] == 100, (rule, counts)
    assert counts["solve"] == 200 and counts["calibrate_subject"] == 1 and "calibrate" not in counts


def test_two_trials_of_one_subject_plan_one_calibration(study) -> None:
    project, write_sheet = study
    write_sheet(2)
    run = snakemake(project, "-n")
    out = run.stdout + run.stderr
    assert run.returncode == 0, out[-3000:]
    assert job_counts(out)["calibrate_subject"] == 1 and "calibrate " not in out
    assert "calibrate_subject  subject=S01" in out
    models = snakemake(project, "-n", "results/t000/model.json", "results/t001/model.json")
    assert models.returncode == 0, (models.stdout + models.stderr)[-3000:]
    counts = job_counts(models.stdout + models.stderr)
    assert counts == {"clean": 2, "calibrate_subject": 1, "personalise": 2, "total": 5}, counts
