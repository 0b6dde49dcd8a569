"""The configured up axis against the posture (issue 29, case 4): a wrong ``vertical`` changes
only gravity, so nothing else catches it.

The shipped trial is Y up (a seated driver, the lab's origin on the floor: the shoulder 1.09 m
up). Its opposite, -y, puts the shoulder below the elbow in every frame: refused, naming
``trials.steering.vertical`` and +y. A horizontal axis (+z, +x, -x) keeps the shoulder above the
elbow in some frames, but the floor-level origin and the upper arm's direction both point to +y:
a warning naming the field and +y, the figures in cleaning.json. The UE ADL recordings (Z up,
the origin above the floor) pass as they are, and their static trial refuses -z naming the
field.
"""

from __future__ import annotations

import logging

import pytest

from armocap.config import CleaningSettings
from armocap.errors import DataError
from armocap.preprocess.cleaning import clean_trial
from test_cleaning import shipped_settings, shipped_trial
from workflow_util import ue_adl_drinking


def test_the_shipped_trial_is_upright() -> None:
    _, report = clean_trial(shipped_trial(), shipped_settings())
    v = report.to_dict()["vertical"]
    assert v["axis"] == "+y" and v["shoulder_above_elbow_fraction"] == 1.0
    assert v["shoulder_coordinate_m"]["+y"] == pytest.approx(1.09, abs=0.01)
    assert "suggested" not in v


@pytest.mark.parametrize("vertical", ["-y", "-z"])
def test_an_upside_down_vertical_is_refused_naming_the_field(vertical: str) -> None:
    with pytest.raises(DataError) as err:
        clean_trial(shipped_trial(vertical=vertical), shipped_settings())
    assert err.value.field == "trials.steering.vertical" and err.value.trial == "steering"
    message = str(err.value)
    assert (
        f"along the up axis {vertical} (vertical) the shoulder centre lies below the elbow in 100 %"
        in message
    )
    assert "so up is probably +y" in message and "gravity would pull the arm upwards" in message


@pytest.mark.parametrize("vertical", ["+z", "+x", "-x"])
def test_a_horizontal_vertical_is_warned_of_naming_the_field(vertical: str, caplog) -> None:
    with caplog.at_level(logging.WARNING, logger="armocap"):
        _, report = clean_trial(shipped_trial(vertical=vertical), shipped_settings())
    (warning,) = [r.getMessage() for r in caplog.records if "may be wrong" in r.getMessage()]
    assert f"vertical {vertical} may be wrong, +y fits the posture better" in warning
    assert "the shoulder sits 1.09 m along +y" in warning and "check trials.steering.vertical" in warning
    assert report.to_dict()["vertical"]["suggested"] == "+y"
    assert "+y fits the posture better (a warning)" in "\n".join(report.lines())


def test_a_real_z_up_recording_passes_and_its_static_trial_refuses_minus_z(caplog) -> None:
    trial, done = ue_adl_drinking(vertical="+z")
    with caplog.at_level(logging.WARNING, logger="armocap"):
        _, report = clean_trial(trial, CleaningSettings.from_dict(done["cleaning"]))
    assert not [r for r in caplog.records if "may be wrong" in r.getMessage()]
    assert report.to_dict()["vertical"]["shoulder_above_elbow_fraction"] == 1.0
    trial, done = ue_adl_drinking(vertical="-z")
    with pytest.raises(DataError) as err:
        clean_trial(trial, CleaningSettings.from_dict(done["cleaning"]))
    assert err.value.field == "trials.ue_adl_drinking.vertical, static.file"
    assert "either vertical is not the lab's up axis" in str(err.value)
