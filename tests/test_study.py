"""Studies: the trial sheet and subjects expand into plain trials, checked as any trial; every
sheet error names the sheet, the row and the column; the old form validates as before."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

from armocap.config import load_config, load_yaml, validate_config
from armocap.errors import ConfigError
from armocap.study import expand_study, subject_calibrations

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "config" / "schema.yaml"
DATA = str(ROOT / "data" / "raw" / "steering_quarter_turn.csv")
HEADER = ["trial", "file", "format", "window_start", "window_end", "subject"]


def shipped() -> dict:
    return load_yaml(ROOT / "config" / "config.yaml")


def study_config(sheet: Path, rows: list[list[str]], header=HEADER) -> dict:
    """The shipped trial's settings as trial_defaults, the sheet's rows as trials, subject S01."""
    config = shipped()
    steering = config.pop("trials")["steering"]
    config["trial_defaults"] = {
        k: v for k, v in steering.items() if k not in ("file", "window", "subject", "truth")
    }
    config["subjects"] = {"S01": {"height": 1.76, "mass": 75.0}, "S02": {"height": 1.6, "mass": 60.0}}
    config["trial_sheet"] = str(sheet)
    sheet.write_text("\n".join("\t".join(r) for r in [header, *rows]) + "\n")
    return config


def expanded(config: dict):
    study = expand_study(config, SCHEMA, file="study.yaml")
    try:
        validate_config(config, SCHEMA, file="study.yaml")
    except ConfigError as exc:
        raise study.locate(exc) from None
    return study


def row(trial="t1", file=DATA, fmt="optitrack_csv", start="0.2", end="0.69", subject="S01"):
    return [trial, file, fmt, start, end, subject]


def test_the_old_form_validates_exactly_as_before() -> None:
    before = validate_config(shipped(), SCHEMA)
    config = shipped()
    study = expand_study(config, SCHEMA)
    assert config == shipped() and not study.rows and not study.shared
    assert validate_config(config, SCHEMA) == before
    assert load_config(ROOT / "config" / "config.yaml") == before


def test_sheet_rows_become_trials_on_the_defaults_with_their_subject(tmp_path) -> None:
    config = study_config(
        tmp_path / "t.tsv",
        [row("t1"), row("t2", subject="S02")],
        header=[*HEADER, "cleaning.max_gap", "personalise.method"],
    )
    sheet = tmp_path / "t.tsv"
    sheet.write_text(
        sheet.read_text().replace("S01\n", "S01\t0.08\tfunctional\n").replace("S02\n", "S02\t\t\n")
    )
    study = expanded(config)
    t1, t2 = config["trials"]["t1"], config["trials"]["t2"]
    assert t1["window"] == [0.2, 0.69] and t1["markers"]["hand"] == "Hand"
    assert t1["subject"] == {"height": 1.76, "mass": 75.0} and t2["subject"]["height"] == 1.6
    assert t1["cleaning"] == {"max_gap": 0.08} and "cleaning" not in t2  # an empty cell: not given
    assert t1["personalise"]["method"] == "functional" and t2["personalise"]["method"] == "landmarks"
    assert study.shared == {"t1": "S01", "t2": "S02"}


@pytest.mark.parametrize(
    ("header", "rows", "column", "words"),
    [
        (["trial", "format"], [["t1", "c3d"]], "file", "has no column 'file'"),
        (HEADER, [row("t1"), row("t1")], "trial", "two rows, lines 2 and 3"),
        (HEADER, [row("t1", start="soon")], "window_start", "row 't1' (line 2): 'soon' is not a number"),
        ([*HEADER, "wndow_end"], [[*row("t1"), "1"]], "wndow_end", "did you mean 'window_end'"),
        ([*HEADER, "colour"], [[*row("t1"), "red"]], "colour", "unknown column 'colour'"),
        (HEADER, [row("t1", file="")], "file", "row 't1' (line 2): column 'file' is empty"),
        (HEADER, [row("t1", end="")], "window_end", "given together"),
        (HEADER, [row("t 1")], "trial", "does not match"),
    ],
)
def test_sheet_errors_name_the_sheet_the_row_and_the_column(tmp_path, header, rows, column, words) -> None:
    sheet = tmp_path / "trials.tsv"
    config = study_config(sheet, rows, header=header)
    with pytest.raises(ConfigError) as err:
        expanded(config)
    msg = str(err.value)
    assert err.value.file == str(sheet) and err.value.field == column, msg
    assert words in msg and str(sheet) in msg


def test_a_value_the_config_schema_refuses_names_its_column(tmp_path) -> None:
    config = study_config(tmp_path / "t.tsv", [[*row("t1"), "-1"]], header=[*HEADER, "cleaning.max_gap"])
    with pytest.raises(ConfigError) as err:
        expanded(config)
    msg = str(err.value)
    assert err.value.field == "cleaning.max_gap" and err.value.trial == "t1"
    assert "line 2" in msg and "trials.t1.cleaning.max_gap" in msg and str(tmp_path / "t.tsv") in msg


def test_a_trial_both_in_the_config_and_in_the_sheet_is_refused_naming_both(tmp_path) -> None:
    config = study_config(tmp_path / "t.tsv", [row("steering")])
    config["trials"] = {"steering": shipped()["trials"]["steering"]}
    with pytest.raises(ConfigError) as err:
        expanded(config)
    msg = str(err.value)
    assert "trials.steering" in msg and "study.yaml" in msg and str(tmp_path / "t.tsv") in msg
    assert "line 2" in msg


def test_an_unknown_subject_and_a_bad_subject_are_named(tmp_path) -> None:
    config = study_config(tmp_path / "t.tsv", [row("t1", subject="S03")])
    with pytest.raises(ConfigError, match="subject 'S03' is not in subjects") as err:
        expanded(config)
    assert err.value.field == "subject"
    config = study_config(tmp_path / "t.tsv", [row("t1")])
    config["subjects"]["S01"]["calibration"] = {"elbow": {"method": "magic"}}
    with pytest.raises(ConfigError) as err:
        expanded(config)
    assert err.value.field == "subjects.S01.calibration.elbow.method"
    config = shipped()
    config["trials"]["steering"]["subject"] = "S01"
    with pytest.raises(ConfigError, match="no subjects section") as err:
        expanded(config)
    assert err.value.field == "trials.steering.subject"


def test_two_trials_of_a_subject_share_its_calibration_and_must_agree_on_the_markers() -> None:
    config = shipped()
    steering = config["trials"]["steering"]
    steering["subject"] = "S01"
    other = copy.deepcopy(steering)
    other["window"] = [0.25, 0.69]
    config["trials"]["again"] = other
    config["trials"]["own"] = {**copy.deepcopy(other), "calibration": {"frames": 100}}
    config["subjects"] = {
        "S01": {"height": 1.7, "mass": 70.0, "calibration": {"frames": 200}, "lengths": {"forearm": 0.26}}
    }
    study = expanded(config)
    assert study.shared == {"again": "S01", "steering": "S01"}  # own has a calibration of its own
    assert config["trials"]["steering"]["subject"]["lengths"] == {"forearm": 0.26}
    assert config["trials"]["again"]["calibration"]["frames"] == 200
    assert config["trials"]["own"]["calibration"]["frames"] == 100
    shared = subject_calibrations(config, study)
    assert list(shared) == ["S01"] and shared["S01"]["trial"] == "again"
    assert shared["S01"]["trials"] == ["again", "steering"]
    del config["trials"]["steering"]["markers"]["el_tip"]
    with pytest.raises(ConfigError) as err:
        subject_calibrations(config, study)
    assert "'again' and 'steering'" in str(err.value) and err.value.field == "trials.steering.markers"
