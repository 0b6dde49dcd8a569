"""End-to-end: the data rules through Snakemake on a scratch copy of the project."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from armocap.io.writers import write_optitrack_csv
from workflow_util import ROOT, edit_config, result_files, scratch_project, snakemake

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


def test_the_shipped_trial_is_input_that_only_an_explicit_target_regenerates(project) -> None:
    shipped = {p.name: p.read_bytes() for p in (ROOT / "data" / "raw").iterdir()}
    plan = snakemake(project, "-n", "--forceall")
    assert plan.returncode == 0 and "synthetic_trial" not in plan.stdout + plan.stderr
    run = snakemake(project, "-j1", "synthetic_trial")
    assert run.returncode == 0, run.stderr[-3000:]
    assert {p.name: p.read_bytes() for p in (project / "data" / "raw").iterdir()} == shipped
    made = project / "results" / "synthetic"
    truth = "steering_quarter_turn.truth.tsv"
    first = {p.name: p.read_bytes() for p in made.iterdir()}
    again = snakemake(project, "-j1", "--forcerun", "synthetic_trial", "synthetic_trial")
    assert again.returncode == 0, again.stderr[-3000:]
    assert {p.name: p.read_bytes() for p in made.iterdir()} == first  # deterministic on one machine
    # against the shipped file: equal where the machine's BLAS kernels are those that wrote it;
    # elsewhere the generator's inverse kinematics differs in its last bits (1e-9 m and rad at
    # most, the files' last printed digit), never more
    ours = pd.read_csv(made / truth, sep="\t")
    theirs = pd.read_csv(ROOT / "data" / "raw" / truth, sep="\t")
    assert list(ours.columns) == list(theirs.columns) and ours.shape == theirs.shape
    np.testing.assert_allclose(ours.to_numpy(), theirs.to_numpy(), rtol=0, atol=2e-8)
    log = (project / "results" / "logs" / "synthetic_trial.log").read_text()
    assert f"{made.relative_to(project) / truth} equals data/raw/{truth}" in log or (
        f"{made.relative_to(project) / truth} differs from data/raw/{truth} by at most" in log
    )
    assert "steering_quarter_turn.csv equals" in log or "steering_quarter_turn.csv differs from" in log


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (
            lambda c: c["trials"]["steering"].update(file="data/raw/nope.csv"),
            ["trial 'steering'", "data/raw/nope.csv", "trials.steering.file", "does not exist"],
        ),
        (
            lambda c: c["trials"]["steering"]["markers"].update(el_tip="RElbowTp"),
            ["trial 'steering'", "steering_quarter_turn.csv", "markers.el_tip", "closest match: 'RElbowTip'"],
        ),
        (
            lambda c: c["trials"]["steering"].update(window=[0.2, 5.0]),
            ["trial 'steering'", "steering_quarter_turn.csv", "field 'window'", "outside the recording"],
        ),
        (
            lambda c: c.setdefault("cleaning", {}).update(max_gap=0.02),
            ["trial 'steering'", "steering_quarter_turn.csv", "markers.el_tip", "frames 44-47"],
        ),
        (
            lambda c: c["trials"]["steering"].update(windw=[0, 1]),
            ["trial 'steering'", "trials.steering.windw", "did you mean 'window'"],
        ),
        (  # issue 29: the kinds an adversarial probe found accepted
            lambda c: c["trials"]["steering"].update(vertical="-y"),
            ["trial 'steering'", "trials.steering.vertical", "so up is probably +y"],
        ),
        (
            lambda c: c["trials"]["steering"]["shoulder"].append(c["trials"]["steering"]["shoulder"][0]),
            [
                "trial 'steering'",
                "trials.steering.shoulder",
                "is written twice in shoulder, as items 0 and 3",
            ],
        ),
        (
            lambda c: c["trials"]["steering"].update(file="data/raw/jumped.csv"),
            ["trial 'steering'", "markers.hand", "no spike of at most cleaning.outliers.max_run = 3"],
        ),
    ],
)
def test_bad_input_stops_with_a_named_error_and_no_output(tmp_path, edit, words) -> None:
    project = scratch_project(tmp_path / "p")
    edit_config(project, edit)
    t, positions = _shipped()  # the hand's label on another blob 0.3 m away from frame 50 on
    positions["Hand"] = positions["Hand"].copy()
    positions["Hand"][50:] += [0.3, 0.0, 0.0]
    write_optitrack_csv(project / "data" / "raw" / "jumped.csv", t, positions, units="mm", rate=100.0)
    run = snakemake(project, "-j2", "results/steering/sta_distances.tsv")
    assert run.returncode != 0
    out = run.stdout + run.stderr
    for w in words:
        assert w in out, (w, out[-3000:])
    # the one-line message once (in the failed job's log tail, or as the config error), with no
    # Python traceback and no Snakemake wrapper around it
    assert out.count(words[-1]) == 1, out[-3000:]
    assert "Traceback" not in out and "InputFunctionException" not in out, out[-3000:]
    produced = [p for p in result_files(project) if "/logs/" not in str(p) and "/benchmarks/" not in str(p)]
    assert produced == [], produced


def test_verbose_adds_the_traceback_of_an_input_error(tmp_path) -> None:
    project = scratch_project(tmp_path / "p")
    edit_config(project, lambda c: c["trials"]["steering"]["markers"].update(el_tip="RElbowTp"))
    run = snakemake(project, "-j1", "--verbose", "results/steering/markers_clean.tsv")
    assert run.returncode != 0
    out = run.stdout + run.stderr
    assert "closest match: 'RElbowTip'" in out and "Traceback (most recent call last)" in out


def _shipped():
    from armocap.io.readers import read_recording

    recording = read_recording(ROOT / "data/raw/steering_quarter_turn.csv")
    return recording.times(), {lab: recording.positions([lab])[:, 0] for lab in recording.labels}


def _text_in_a_cell(path):
    lines = (ROOT / "data/raw/steering_quarter_turn.csv").read_text().splitlines()
    cells = lines[40].split(",")
    cells[-7] = "12.3.4"  # RElbowTip Z of file line 41
    lines[40] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")


def _swapped(path):
    t, positions = _shipped()
    a, b = positions["RElbowIn"].copy(), positions["RElbowOut"].copy()
    positions["RElbowIn"][40:], positions["RElbowOut"][40:] = b[40:], a[40:]
    write_optitrack_csv(path, t, positions, rate=100.0)


def _two_subjects(path):
    t, positions = _shipped()
    x = positions.pop("RWristPinky")
    write_optitrack_csv(
        path, t, {**positions, "SubjA:RWristPinky": x, "SubjB:RWristPinky": x + 0.3}, rate=100.0
    )


def _mm_as_m(path):
    t, positions = _shipped()
    write_optitrack_csv(path, t, {k: 1000 * v for k, v in positions.items()}, units="m", rate=100.0)


@pytest.mark.parametrize(
    ("make", "target", "words"),
    [
        (
            _text_in_a_cell,
            "sta_distances.tsv",
            ["field 'RElbowTip'", "'12.3.4' in column 'RElbowTip Z'", "line 41", "is not a number"],
        ),
        (
            _swapped,
            "sta_distances.tsv",
            [
                "field 'markers.el_in, markers.el_out'",
                "marker swap suspected at frames 39-40",
                "('RElbowIn')",
                "('RElbowOut')",
                "cleaning.swap_turn",
            ],
        ),
        (
            _two_subjects,
            "sta_distances.tsv",
            ["field 'markers.wr_pi'", "'SubjA:RWristPinky' and 'SubjB:RWristPinky'", "ambiguous"],
        ),
        (
            _mm_as_m,
            "model.json",
            [
                "field 'shoulder, markers.el_in, markers.el_out'",
                "implausible upper arm length",
                "millimetres declared as metres",
            ],
        ),
    ],
    ids=["text_in_a_cell", "marker_swap", "two_subjects", "mm_declared_as_m"],
)
def test_bad_recording_stops_with_a_named_error_and_no_output(tmp_path, make, target, words) -> None:
    project = scratch_project(tmp_path / "p")
    make(project / "data/raw/bad.csv")
    edit_config(project, lambda c: c["trials"]["steering"].update(file="data/raw/bad.csv"))
    run = snakemake(project, "-j2", f"results/steering/{target}")
    assert run.returncode != 0
    out = run.stdout + run.stderr
    for w in ["trial 'steering'", "data/raw/bad.csv", *words]:
        assert w in out, (w, out[-3000:])
    produced = [
        p.relative_to(project).as_posix()
        for p in result_files(project)
        if "/logs/" not in str(p) and "/benchmarks/" not in str(p)
    ]
    if target == "model.json":  # cleaning succeeded: only its own outputs are there
        assert produced == ["results/steering/cleaning.json", "results/steering/markers_clean.tsv"]
    else:
        assert produced == [], produced
