"""A five-marker set through the real rules: the shipped trial without el_tip (issue 14).

The marker set of a lab without an olecranon marker: el_in, el_out, wr_th, wr_pi, hand. The whole
default DAG runs on a reduced grid (min torque change with the linear guess at n = 1 and 4); the
tables carry exactly the five markers, Table 1 leaves out its two elbow-tip pairs (noted in the
log), and the solves converge.
"""

from __future__ import annotations

import json

import pandas as pd
import pytest

from workflow_util import edit_config, scratch_project, snakemake

pytestmark = pytest.mark.slow
FIVE = ["el_in", "el_out", "wr_th", "wr_pi", "hand"]


@pytest.fixture(scope="module")
def five(tmp_path_factory):
    project = scratch_project(tmp_path_factory.mktemp("five"))

    def edit(config: dict) -> None:
        config["trials"]["steering"]["markers"].pop("el_tip")
        config["grid"] = {"objectives": ["min_torque_change"], "inits": ["linear"], "rates": [1, 4]}

    edit_config(project, edit)
    run = snakemake(project, "-j2")
    assert run.returncode == 0, (run.stdout + run.stderr)[-3000:]
    return project / "results" / "steering"


def test_the_five_marker_set_runs_end_to_end(five) -> None:
    clean = pd.read_csv(five / "markers_clean.tsv", sep="\t")
    assert [c[:-7] for c in clean.columns if c.endswith("_filled")] == FIVE
    model = json.loads((five / "model.json").read_text())
    assert list(model["markers"]) == FIVE
    traj = pd.read_csv(five / "solves" / "min_torque_change" / "linear" / "n4" / "trajectory.tsv", sep="\t")
    assert [c[:-4] for c in traj.columns if c.endswith("_res")] == FIVE
    for n in (1, 4):
        stats = json.loads(
            (five / "solves" / "min_torque_change" / "linear" / f"n{n}" / "stats.json").read_text()
        )
        assert stats["status"] == "success", stats["return_status"]
    table1 = pd.read_csv(five / "sta_distances.tsv", sep="\t")
    assert list(table1["pair"]) == ["el_in-el_out", "wr_pi-wr_th"]
    assert "left out: the trial's marker set has no el_tip" in (five / "logs" / "sta_stats.log").read_text()
    errors = pd.read_csv(five / "metrics" / "errors.tsv", sep="\t")
    assert set(errors["status"]) == {"success"}
    assert (five.parent / "report.html").stat().st_size > 100_000
