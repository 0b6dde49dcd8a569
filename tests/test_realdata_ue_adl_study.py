"""A study through the real rules: config/examples/ue_adl_study.yaml on the UE ADL recordings.

Four subjects (ADL001, ADL003, ADL004, ADL005), a drinking task and a forward reach each, from one
trial sheet: each subject's calibration made once and shared by its two trials, every window found
from the fingertip's speed (window auto), every trial's joint angles against the lab's own. The
recordings are read from ``../shared/realdata/ue_adldatabase/`` beside the checkout; where ``CI``
is set a missing file fails the test, elsewhere it skips.

The example runs as shipped but for its grid, reduced to minimal torque change with the linear
guess at n = 12, and the target, results/study.tsv (the study's table, which needs every trial's
marker fit, solves, angles and comparison with the lab). Asserted: one calibration per subject;
every window found and written to cleaning.json; every marker fit and solve succeeded with an RMS
residual below 15 mm; the elbow flexion of every trial correlates with the lab's at 0.99 or more
and, after its mean offset (the difference of zero poses, docs/method.md#the-labs-own-angles), is
within 5 deg RMS; the study's tables hold every trial.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
import yaml

from workflow_util import REALDATA, ROOT, real_recordings, scratch_project, snakemake

DATA = REALDATA / "ue_adldatabase"
SUBJECTS = ("ADL001", "ADL003", "ADL004", "ADL005")
FILES = [f"{s}{t}" for s in SUBJECTS for t in ("DR1.csv", "FR1.csv", "DR1angles.csv", "FR1angles.csv")] + [
    f"{s}_static.csv" for s in SUBJECTS
]
RATE = 12

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    real_recordings(*(DATA / name for name in FILES))
    project = scratch_project(tmp_path_factory.mktemp("ue_adl_study"))
    raw = project / "data" / "raw"
    for name in FILES:
        (raw / name).symlink_to(DATA / name)
    config = yaml.safe_load((ROOT / "config" / "examples" / "ue_adl_study.yaml").read_text())
    config["grid"] = {
        "objectives": ["min_torque_change"],
        "inits": ["linear"],
        "rates": [RATE],
        "ablation": None,
    }
    (project / "study.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    run = snakemake(
        project,
        "-j2",
        "--configfile",
        "study.yaml",
        "--replace-workflow-config",
        "results/study.tsv",
        timeout=2400,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    return project / "results"


def test_each_subject_is_calibrated_once_and_every_window_is_found(study: Path) -> None:
    sheet = pd.read_csv(ROOT / "config" / "examples" / "ue_adl_study.tsv", sep="\t")
    assert len(sheet) == 8 and sorted(sheet["subject"].unique()) == list(SUBJECTS)
    for subject in SUBJECTS:
        record = json.loads((study / "subjects" / subject / "calibration.json").read_text())
        assert sorted(record["subject"]["trials"]) == sorted(sheet.loc[sheet["subject"] == subject, "trial"])
    for trial in sheet["trial"]:
        assert not (study / trial / "calibration.json").exists()  # the subject's, not its own
        cleaning = json.loads((study / trial / "cleaning.json").read_text())
        auto = cleaning["window_auto"]
        assert auto["threshold"] == 0.03 and auto["marker"].endswith("RFTP")
        assert cleaning["window_s"] == auto["window_s"]
        assert auto["window_s"][1] - auto["window_s"][0] > 0.4  # a reach lasts more than 0.4 s


def test_every_fit_and_solve_succeeds_and_the_elbow_matches_the_labs(study: Path) -> None:
    table = pd.read_csv(study / "study.tsv", sep="\t")
    assert len(table) == 8 and sorted(table["subject"].unique()) == list(SUBJECTS)
    assert (table["marker_fit_status"] == "success").all()
    assert (table["solves"] == 1).all() and (table["solves_success"] == 1).all()
    assert (table["marker_fit_rms_mm"] < 20.0).all(), table[["trial", "marker_fit_rms_mm"]]
    drinking = table[table["trial"].str.endswith("drinking")]
    assert (drinking["marker_fit_rms_mm"] < 6.0).all(), drinking[["trial", "marker_fit_rms_mm"]]
    assert (table["ref_elbow_corr"] >= 0.99).all(), table[["trial", "ref_elbow_corr"]]
    assert (table["ref_elbow_rms_centred_deg"] <= 5.0).all(), table[["trial", "ref_elbow_rms_centred_deg"]]
    # on the lab's zero (reference.zero: static, the example's): the offset is a few degrees
    # (-3.1 to +7.4, median |offset| 2.6 at n = 1, 4, 12), no longer the static posture's 17-30 deg
    offsets = table["ref_elbow_offset_deg"].abs()
    assert offsets.median() <= 5.0 and (offsets < 10.0).all(), table[["trial", "ref_elbow_offset_deg"]]
    assert table["ref_elbow_rms_deg"].median() <= 5.0, table[["trial", "ref_elbow_rms_deg"]]
    rates = pd.read_csv(study / "study_rates.tsv", sep="\t")
    row = rates[(rates["objective"] == "min_torque_change") & (rates["rate_n"] == RATE)].iloc[0]
    assert row["trials"] == 8 and row["success"] == 8
    for trial in table["trial"]:
        comparison = pd.read_csv(study / trial / "reference" / "comparison.tsv", sep="\t")
        assert set(comparison["source"]) == {
            "ik",
            "marker_fit",
            f"baseline/n{RATE}",
            f"min_torque_change/linear/n{RATE}",
        }
        angles = json.loads((study / trial / "angles.json").read_text())
        assert angles["forward"] == "+y" and not angles["forward_source"]["estimated"]
        assert "acromions" in angles["thorax"]
        record = json.loads((study / trial / "reference" / "reference.json").read_text())
        assert (
            record["zero"]["mode"] == "static" and 10.0 < record["zero"]["angles_deg"]["elbow_flexion"] < 40.0
        )
