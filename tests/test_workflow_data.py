"""End-to-end: the data rules through Snakemake on a scratch copy of the project."""

from __future__ import annotations

import pandas as pd
import pytest

from workflow_util import edit_config, result_files, scratch_project, snakemake

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    return scratch_project(tmp_path_factory.mktemp("armocap"))


def test_sta_target_runs_and_is_cached(project) -> None:
    run = snakemake(project, "-j2", "results/steering/sta_distances.tsv")
    assert run.returncode == 0, run.stderr[-3000:]
    table = pd.read_csv(project / "results/steering/sta_distances.tsv", sep="\t")
    assert list(table["pair"]) == ["el_in-el_out", "el_tip-wr_pi", "el_tip-wr_th", "wr_pi-wr_th"]
    # the shipped trial's epicondyles are 9 cm apart, as in the paper's Table 1
    assert table.loc[0, "mean_m"] == pytest.approx(0.09, abs=0.002)
    clean = pd.read_csv(project / "results/steering/markers_clean.tsv", sep="\t")
    assert len(clean) == 50 and clean["el_tip_filled"].sum() == 4 and clean["wr_pi_filled"].sum() == 3
    again = snakemake(project, "-j2", "results/steering/sta_distances.tsv")
    assert again.returncode == 0 and "Nothing to be done" in again.stdout + again.stderr


def test_dry_run_plans_the_whole_chain(project) -> None:
    run = snakemake(project, "-n", "--forceall")
    assert run.returncode == 0, run.stderr[-3000:]
    for rule in ("clean", "sta_stats", "personalise"):
        assert rule in run.stdout


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (lambda c: c["trials"]["steering"].update(file="data/raw/nope.csv"),
         ["trial 'steering'", "data/raw/nope.csv", "trials.steering.file", "does not exist"]),
        (lambda c: c["trials"]["steering"]["markers"].update(el_tip="RElbowTp"),
         ["trial 'steering'", "steering_quarter_turn.csv", "markers.el_tip", "closest match: 'RElbowTip'"]),
        (lambda c: c["trials"]["steering"].update(window=[0.2, 5.0]),
         ["trial 'steering'", "steering_quarter_turn.csv", "field 'window'", "outside the recording"]),
        (lambda c: c["cleaning"].update(max_gap=0.02),
         ["trial 'steering'", "steering_quarter_turn.csv", "markers.el_tip", "frames 44-47"]),
        (lambda c: c["trials"]["steering"].update(windw=[0, 1]),
         ["trial 'steering'", "trials.steering.windw", "did you mean 'window'"]),
    ],
)
def test_bad_input_stops_with_a_named_error_and_no_output(tmp_path, edit, words) -> None:
    project = scratch_project(tmp_path / "p")
    edit_config(project, edit)
    run = snakemake(project, "-j2", "results/steering/sta_distances.tsv")
    assert run.returncode != 0
    out = run.stdout + run.stderr
    for w in words:
        assert w in out, (w, out[-3000:])
    produced = [p for p in result_files(project) if "/logs/" not in str(p) and "/benchmarks/" not in str(p)]
    assert produced == [], produced
