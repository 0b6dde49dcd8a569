"""End-to-end: windowed horizons through the real rules (docs/method.md#windowed-horizons).

A 5 s synthetic recording (N = 499) split into three windows runs to the report, each window a
job; and the shipped trial with an ``ocp.horizon`` it fits within gives the same bytes as
without one."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from armocap.names import JOINT_NAMES
from workflow_util import edit_config, min_torque_change_grid, scratch_project, snakemake

pytestmark = pytest.mark.slow

HORIZON = {"max_nodes": 200, "overlap": 40}
RATES = [1, 5]


def small_grid(config: dict) -> None:
    min_torque_change_grid(config, RATES)


@pytest.fixture(scope="module")
def long_run(tmp_path_factory):
    """A 5 s synthetic recording (2 movement cycles per second, 100 Hz) run windowed: every target."""
    project = scratch_project(tmp_path_factory.mktemp("windowed"))
    raw = project / "data" / "raw"
    made = subprocess.run(
        [sys.executable, "-m", "armocap.synth", "--csv", str(raw / "long.csv"), "--truth",
         str(raw / "long.truth.tsv"), "--move-duration", "5", "--cycles", "10"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert made.returncode == 0, made.stderr[-2000:]

    def edit(config: dict) -> None:
        entry = dict(config["trials"]["steering"])
        entry.pop("task", None)  # a back-and-forth movement: no wheel to fit
        entry.update(file="data/raw/long.csv", truth="data/raw/long.truth.tsv", window=[0.20, 5.19])
        config["trials"] = {"long": entry}
        config.setdefault("ocp", {})["horizon"] = HORIZON
        small_grid(config)

    edit_config(project, edit)
    run = snakemake(project, "-j2", timeout=1800)
    assert run.returncode == 0, (run.stdout + run.stderr)[-4000:]
    (project / "console.txt").write_text(run.stdout + run.stderr)
    return project


def test_the_long_recording_is_split_into_window_jobs(long_run) -> None:
    res = long_run / "results" / "long"
    record = json.loads((res / "horizons.json").read_text())
    assert record["n_steps"] == 499 and len(record["windows"]) == 3
    assert all(w["end"] - w["start"] + 1 <= HORIZON["max_nodes"] for w in record["windows"])
    console = (long_run / "console.txt").read_text()
    for i in range(3):  # each window its own job, the fit's and every solve's
        assert f"marker_fit_window  trial=long window={i}" in console
        for n in RATES:
            assert (
                f"solve_window  trial=long objective=min_torque_change init=linear rate={n} window={i}"
                in console
            )
            assert (
                res / "solves" / "min_torque_change" / "linear" / f"n{n}" / "windows" / f"w{i}" / "stats.json"
            ).exists()


def test_the_stitched_answers_are_whole_trials_with_their_cuts_reported(long_run) -> None:
    res = long_run / "results" / "long"
    fit = json.loads((res / "marker_fit" / "stats.json").read_text())
    assert fit["status"] == "success" and len(fit["residual_per_node"]) == 500
    for n in RATES:
        d = res / "solves" / "min_torque_change" / "linear" / f"n{n}"
        stats = json.loads((d / "stats.json").read_text())
        assert stats["status"] == "success", stats["return_status"]
        assert stats["max_eq2_residual"] <= 1e-8 and stats["max_g_violation"] <= 1e-12
        assert [w["status"] for w in stats["windows"]] == ["success"] * 3
        assert [w["start_mode"] for w in stats["windows"]] == ["rest", "free", "free"]
        assert len(stats["cuts"]) == 2
        for cut in stats["cuts"]:  # two answers of the same motion meet: millimetres, not centimetres
            assert 0 < cut["joint_centre_jump_mm"] < 10.0
            assert cut["overlap_nodes"] >= HORIZON["overlap"]
        assert stats["included_nodes"] == list(range(0, 500, n))
        traj = pd.read_csv(d / "trajectory.tsv", sep="\t")
        assert len(traj) == 500 and np.isfinite(traj[[f"q{i}" for i in range(36)]].to_numpy()).all()
        assert {f"{j}_x" for j in JOINT_NAMES} <= set(traj.columns)


def test_the_windowed_run_reaches_the_metrics_and_the_report(long_run) -> None:
    errors = pd.read_csv(long_run / "results" / "long" / "metrics" / "errors.tsv", sep="\t")
    solves = errors[errors["objective"] == "min_torque_change"]
    assert list(solves["status"]) == ["success"] * len(RATES)
    # against the generator's truth: the windowed solves hold the elbow within a centimetre
    assert (solves["elbow_err_mean_mm"] < 10.0).all()
    html = (long_run / "results" / "report.html").read_text()
    assert "long" in html


def test_a_trial_within_max_nodes_gives_the_bytes_of_one_horizon(tmp_path) -> None:
    """ocp.horizon set, the shipped trial's 50 nodes within its max_nodes: the same files as
    without a horizon, bit for bit, and no window job."""
    targets = [
        "results/steering/marker_fit/trajectory.tsv",
        *(f"results/steering/solves/min_torque_change/linear/n{n}/trajectory.tsv" for n in RATES),
    ]
    out = {}
    for name, horizon in (("none", None), ("within", {"max_nodes": 60, "overlap": 10})):
        project = scratch_project(tmp_path / name)

        def edit(config: dict, horizon=horizon) -> None:
            small_grid(config)
            if horizon is not None:
                config.setdefault("ocp", {})["horizon"] = horizon

        edit_config(project, edit)
        run = snakemake(project, "-j2", *targets)
        assert run.returncode == 0, (run.stdout + run.stderr)[-4000:]
        assert "_window" not in run.stdout + run.stderr
        out[name] = {t: (project / t).read_bytes() for t in targets}
        if horizon is not None:
            record = json.loads((project / "results" / "steering" / "horizons.json").read_text())
            assert len(record["windows"]) == 1
    assert out["within"] == out["none"]
