"""Config validation: the shipped config passes; bad configs fail naming trial and field."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from armocap.config import (
    CleaningSettings,
    TrialConfig,
    gravity_vector,
    load_yaml,
    merged_cleaning,
    validate_config,
)
from armocap.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "config" / "schema.yaml"


@pytest.fixture
def config() -> dict:
    return load_yaml(ROOT / "config" / "config.yaml")


def test_shipped_config_is_valid_and_defaults_are_filled(config: dict) -> None:
    del config["cleaning"]
    validate_config(config, SCHEMA)
    assert config["cleaning"] == {
        "gap_fill": "cubic",
        "max_gap": 0.1,
        "swap_jump": 0.02,
        "swap_turn": 135,
        "lowpass": {"enabled": False, "cutoff_hz": 6.0, "order": 4},
    }
    trial = TrialConfig.from_dict("steering", config["trials"]["steering"], root=ROOT)
    assert trial.file.is_absolute() and trial.window == (0.20, 0.69)
    assert trial.truth is not None and trial.truth.name.endswith(".truth.tsv")


@pytest.mark.parametrize(
    ("mutate", "field", "words"),
    [
        (lambda c: c["trials"]["steering"].update(windw=[0, 1]), "trials.steering.windw", "did you mean 'window'"),
        (lambda c: c["trials"]["steering"].update(format="vicon"), "trials.steering.format", "is not one of"),
        (lambda c: c["trials"]["steering"].update(window=[0.5]), "trials.steering.window", "too short"),
        (lambda c: c["trials"]["steering"].update(window=[0.5, 0.2]), "trials.steering.window", "run forward"),
        (lambda c: c["trials"]["steering"].update(vertical="up"), "trials.steering.vertical", "is not one of"),
        (lambda c: c["trials"]["steering"]["subject"].update(height="tall"), "trials.steering.subject.height", "not of type"),
        (lambda c: c["trials"]["steering"]["subject"].update(height=176), "trials.steering.subject.height", "maximum"),
        (lambda c: c["trials"]["steering"]["markers"].pop("el_tip"), "trials.steering.markers", "el_tip"),
        (lambda c: c["trials"]["steering"].update(hand_offset=[0, 0]), "trials.steering.hand_offset", "too short"),
        (lambda c: c["trials"]["steering"].update(shoulder=[]), "trials.steering.shoulder", "non-empty"),
        (lambda c: c["cleaning"].update(gap_fill="spline"), "cleaning.gap_fill", "is not one of"),
        (lambda c: c["cleaning"].update(max_gap=0), "cleaning.max_gap", "less than or equal"),
        (lambda c: c.update(cleanin={}), "cleanin", "did you mean 'cleaning'"),
        (lambda c: c["sta"]["pairs"].append({"a": "el_in", "b": "elbow"}), "sta.pairs.4.b", "is not one of"),
    ],
)
def test_bad_config_names_trial_and_field(config: dict, mutate, field: str, words: str) -> None:
    bad = copy.deepcopy(config)
    mutate(bad)
    with pytest.raises(ConfigError) as err:
        validate_config(bad, SCHEMA, file="config/config.yaml")
    msg = str(err.value)
    assert err.value.field == field, msg
    assert words in msg
    assert "config/config.yaml" in msg
    if field.startswith("trials.steering"):
        assert "trial 'steering'" in msg


def test_trial_name_pattern(config: dict) -> None:
    config["trials"]["bad name!"] = config["trials"]["steering"]
    with pytest.raises(ConfigError, match="letters, digits"):
        validate_config(config, SCHEMA)


def test_trial_cleaning_overrides_only_what_it_names(config: dict) -> None:
    config["trials"]["steering"]["cleaning"] = {"max_gap": 0.2, "lowpass": {"enabled": True}}
    validate_config(config, SCHEMA)
    settings = CleaningSettings.from_dict(merged_cleaning(config["cleaning"], config["trials"]["steering"]))
    assert settings.max_gap == 0.2 and settings.gap_fill == "cubic"
    assert settings.lowpass.enabled and settings.lowpass.cutoff_hz == 6.0


@pytest.mark.parametrize(("axis", "expected"), [("+y", (0, -9.81, 0)), ("-z", (0, 0, 9.81)), ("+x", (-9.81, 0, 0))])
def test_gravity_points_down_the_vertical(axis: str, expected) -> None:
    np.testing.assert_allclose(gravity_vector(axis), expected, atol=0)
