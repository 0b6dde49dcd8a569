"""One label written twice in any list of a trial is refused naming both places (issue 29)."""

from __future__ import annotations

import copy

import pytest

from armocap.config import load_yaml, validate_config
from armocap.errors import ConfigError
from workflow_util import ROOT

SCHEMA = ROOT / "config" / "schema.yaml"


@pytest.fixture(scope="module")
def config() -> dict:
    return load_yaml(ROOT / "config" / "config.yaml")


@pytest.mark.parametrize(
    ("edit", "field", "words"),
    [
        (
            lambda t: t.update(shoulder=["RShoulderA", "RShoulderB", "RShoulderA"]),
            "trials.steering.shoulder[2]",
            "label 'RShoulderA' is written twice in shoulder, as items 0 and 2",
        ),
        (
            lambda t: t.update(shoulder={"labels": ["S1", "S2", "S2"], "mode": "moving"}),
            "trials.steering.shoulder.labels[2]",
            "written twice in shoulder.labels",
        ),
        (
            lambda t: t.update(clusters={"upper_arm": ["A1", "A2", "A1"]}),
            "trials.steering.clusters.upper_arm[2]",
            "written twice in clusters.upper_arm",
        ),
        (
            lambda t: t.update(thorax={"right": ["R1", "R1"], "left": "L1"}),
            "trials.steering.thorax.right[1]",
            "written twice in thorax.right",
        ),
        (
            lambda t: t["markers"].update(el_tip=t["markers"]["el_in"]),
            "trials.steering.markers.el_tip",
            "has the same label as el_in",
        ),
    ],
)
def test_a_label_twice_is_refused_naming_both_places(config, edit, field, words) -> None:
    bad = copy.deepcopy(config)
    edit(bad["trials"]["steering"])
    with pytest.raises(ConfigError) as err:
        validate_config(bad, SCHEMA, file="config/config.yaml")
    assert err.value.field == field, str(err.value)
    assert words in str(err.value) and err.value.trial == "steering"


def test_a_marker_set_naming_a_marker_twice_is_refused(config) -> None:
    bad = copy.deepcopy(config)
    bad["grid"]["marker_sets"] = {"no_tip": ["el_in", "el_out", "el_in"]}
    with pytest.raises(ConfigError) as err:
        validate_config(bad, SCHEMA, file="config/config.yaml")
    assert err.value.field == "grid.marker_sets.no_tip"
    assert "'el_in' is written twice, as items 0 and 2 of ['el_in', 'el_out', 'el_in']" in str(err.value)


def test_the_shipped_config_and_examples_have_no_repeated_label(config) -> None:
    validate_config(copy.deepcopy(config), SCHEMA, file="config/config.yaml")
