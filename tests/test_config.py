"""Config validation: the shipped config passes; bad configs fail naming trial and field."""

from __future__ import annotations

import copy
import dataclasses
import inspect
import re
from pathlib import Path

import numpy as np
import pytest

from armocap.config import (
    CleaningSettings,
    LowpassSettings,
    ShoulderSpec,
    TrialConfig,
    gravity_vector,
    load_yaml,
    merged_cleaning,
    schema_defaults,
    trial_start,
    validate_config,
)
from armocap.errors import ConfigError
from armocap.names import (
    BODY_NAMES,
    EPSILON_RULES,
    GRID_OBJECTIVES,
    INITS,
    MARKER_SOURCES,
    MODEL_MARKERS,
    PAPER_MARKER_BODIES,
    SOLVERS,
    STARTS,
)
from armocap.ocp.horizon import HorizonSettings
from armocap.ocp.solver import OCPSettings, SolverSettings

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "config" / "schema.yaml"


@pytest.fixture
def config() -> dict:
    """The shipped config with every key written out (the schema's defaults filled in), to mutate."""
    return validate_config(load_yaml(ROOT / "config" / "config.yaml"), SCHEMA)


def test_shipped_config_is_valid_and_defaults_are_filled(config: dict) -> None:
    del config["cleaning"]
    validate_config(config, SCHEMA)
    assert config["cleaning"] == {
        "gap_fill": "cubic",
        "max_gap": 0.1,
        "swap_jump": 0.2,
        "swap_turn": 135,
        "cluster_max_residual": 0.005,
        "fit_filled": False,
        "outliers": {"enabled": True, "factor": 20, "min_acceleration": 500, "max_run": 3, "max_speed": 50},
        "lowpass": {"enabled": False, "cutoff_hz": 6.0, "order": 4},
    }
    trial = TrialConfig.from_dict("steering", config["trials"]["steering"], root=ROOT)
    assert trial.file.is_absolute() and trial.window == (0.20, 0.69)
    assert trial.truth is not None and trial.truth.name.endswith(".truth.tsv")


@pytest.mark.parametrize(
    ("mutate", "field", "words"),
    [
        (
            lambda c: c["trials"]["steering"].update(windw=[0, 1]),
            "trials.steering.windw",
            "did you mean 'window'",
        ),
        (lambda c: c["trials"]["steering"].update(format="vicon"), "trials.steering.format", "is not one of"),
        (
            lambda c: c["trials"]["steering"].update(window=[0.5]),
            "trials.steering.window",
            "1 item (0.5); at least 2 needed",
        ),
        (
            lambda c: c["trials"]["steering"].update(window=[0.5, 0.2]),
            "trials.steering.window",
            "run forward",
        ),
        (
            lambda c: c["trials"]["steering"].update(vertical="up"),
            "trials.steering.vertical",
            "is not one of",
        ),
        (
            lambda c: c["trials"]["steering"]["subject"].update(height="tall"),
            "trials.steering.subject.height",
            "not of type",
        ),
        (
            lambda c: c["trials"]["steering"]["subject"].update(height=176),
            "trials.steering.subject.height",
            "maximum",
        ),
        (lambda c: c["trials"]["steering"]["markers"].pop("el_out"), "trials.steering.markers", "the elbow"),
        (
            lambda c: c["trials"]["steering"].update(hand_offset=[0, 0]),
            "trials.steering.hand_offset",
            "2 items (0, 0); at least 3 needed",
        ),
        (
            lambda c: c["trials"]["steering"].update(shoulder=[]),
            "trials.steering.shoulder",
            "0 items (none); at least 1 needed",
        ),
        (lambda c: c["cleaning"].update(gap_fill="spline"), "cleaning.gap_fill", "is not one of"),
        (lambda c: c["cleaning"].update(max_gap=0), "cleaning.max_gap", "less than or equal"),
        (lambda c: c.update(cleanin={}), "cleanin", "did you mean 'cleaning'"),
        (lambda c: c["sta"]["pairs"].append({"a": "el_in", "b": ""}), "sta.pairs.4.b", "should be non-empty"),
        (
            lambda c: c.setdefault("ocp", {}).update(start="moving"),
            "ocp.start",
            "is not one of ['rest', 'free']",
        ),
        (
            lambda c: c["trials"]["steering"].update(start="fre"),
            "trials.steering.start",
            "did you mean 'free'",
        ),
        (lambda c: c["trials"]["steering"].update(start=None), "trials.steering.start", "is not of type"),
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


def test_fit_filled_is_off_by_default_and_a_trial_may_turn_it_on(config: dict) -> None:
    assert merged_cleaning(config["cleaning"], config["trials"]["steering"])["fit_filled"] is False
    config["trials"]["steering"]["cleaning"] = {"fit_filled": True}
    validate_config(config, SCHEMA)
    assert merged_cleaning(config["cleaning"], config["trials"]["steering"])["fit_filled"] is True
    assert config["cleaning"]["fit_filled"] is False


def test_the_start_is_the_papers_unless_ocp_start_or_the_trial_says_otherwise(config: dict) -> None:
    """ocp.start (rest by default) holds for every trial without a start of its own."""
    assert config["ocp"]["start"] == "rest" and "start" not in config["trials"]["steering"]
    assert trial_start(config, "steering") == "rest"
    both = copy.deepcopy(config)
    both["trials"]["other"] = copy.deepcopy(both["trials"]["steering"])
    both["trials"]["other"]["start"] = "free"
    validate_config(both, SCHEMA)
    assert (trial_start(both, "steering"), trial_start(both, "other")) == ("rest", "free")
    both["ocp"]["start"] = "free"
    both["trials"]["other"]["start"] = "rest"
    validate_config(both, SCHEMA)
    assert (trial_start(both, "steering"), trial_start(both, "other")) == ("free", "rest")


@pytest.mark.parametrize(
    ("axis", "expected"), [("+y", (0, -9.81, 0)), ("-z", (0, 0, 9.81)), ("+x", (-9.81, 0, 0))]
)
def test_gravity_points_down_the_vertical(axis: str, expected) -> None:
    np.testing.assert_allclose(gravity_vector(axis), expected, atol=0)


# ---------------------------------------------------------------------------------------------
# Every field of the schema: a wrong type, and an unknown key beside it
# ---------------------------------------------------------------------------------------------

WRONG_VALUE = {
    "string": 12345,
    "number": "abc",
    "integer": 1.5,
    "boolean": "yes",
    "array": "not a list",
    "object": ["not", "a", "mapping"],
    "null": "abc",
}


def _deref(node: dict, schema: dict) -> dict:
    while "$ref" in node:
        node = schema["definitions"][node["$ref"].rsplit("/", 1)[-1]]
    return node


def schema_fields(schema: dict) -> list[tuple[tuple, dict]]:
    """(path, schema node) of every property of the schema, a trial being 'steering' and an
    array's items being its first element."""
    out: list[tuple[tuple, dict]] = []

    def walk(path: tuple, node: dict) -> None:
        node = _deref(node, schema)
        if path:
            out.append((path, node))
        for name, sub in node.get("properties", {}).items():
            walk(path + (name,), sub)
        if isinstance(node.get("additionalProperties"), dict):
            # a free key: the trial 'steering', a marker 'el_in'
            walk(path + ("el_in" if path[-1:] == ("markers",) else "steering",), node["additionalProperties"])
        if isinstance(node.get("items"), dict):
            walk(path + (0,), node["items"])

    walk((), schema)
    return out


SCHEMA_FIELDS = schema_fields(load_yaml(SCHEMA))
# objects whose unknown keys are refused (solver.sqpmethod passes CasADi's options through)
OBJECT_FIELDS = [
    (p, n)
    for p, n in [((), load_yaml(SCHEMA)), *SCHEMA_FIELDS]
    if n.get("properties") and n.get("additionalProperties") is not True
]


JSON_TYPES = {str: "string", float: "number", int: "integer", bool: "boolean", list: "array", dict: "object"}


def wrong_value(node: dict):
    """A value of a type the field does not take: its first type's wrong value, or, for a field
    that takes several types (a window is a list, auto or an object), the first of WRONG_VALUE's
    values of none of them."""
    types = node.get("type", "object")
    types = [types] if isinstance(types, str) else types

    def taken(value) -> bool:
        kind = JSON_TYPES[type(value)]
        return kind in types or (kind == "integer" and "number" in types)

    value = WRONG_VALUE[types[0]]
    return value if not taken(value) else next(v for v in WRONG_VALUE.values() if not taken(v))


# containers the shipped config does not have, written out valid so that one wrong value in them
# is the first error
ABSENT = {
    "static": {"file": "data/raw/steering_quarter_turn.csv", "window": [0.0, 0.1]},
    "horizon": {"max_nodes": 200, "overlap": 40},  # ocp.horizon: null
    "upper_arm": ["A1", "A2", "A3"],
    "forearm": ["F1", "F2", "F3"],
    "hand": ["H1", "H2", "H3"],
    "wheel": {"centre": [0.0, 0.84, -0.46], "axis": [0.0, 0.42, 0.91], "radius": 0.19},
    "contact": ["none"],  # grid.contact
    "weights": ["uniform"],  # grid.weights
    "steering": ["el_in"],  # a marker set of grid.marker_sets or grid.ablation.marker_sets
    "window": [0.0, 0.1],  # calibration.window
    "reference": {"file": "lab.csv", "columns": {"elbow_flexion": "elbow"}, "time": {"onset": "RFTP"}},
    "thorax": {"right": ["RSHO"], "left": ["LSHO"]},
    "formats": ["mot"],  # export.formats
    "sources": ["ik"],  # export.sources
}
# the object form of a key the shipped config writes as a string
OBJECT_FORM = {
    "wheel": ABSENT["wheel"],  # task.wheel: fit
    "weights": {"el_in": 1.0},  # ocp.weights: uniform
    "window": {"auto": {}},  # a trial's window: [start, end]
}


# absent containers named like others elsewhere: (parent key, key) -> their valid form
ABSENT_AT = {("lengths", segment): {"length": 0.3} for segment in ("upper_arm", "forearm", "hand")} | {
    ("subjects", "steering"): {},  # a subject (named like the trial)
    ("benchmark", "controls"): ["control_exact"],
    ("benchmark", "cases"): ["case01"],
    ("benchmark", "methods"): ["landmarks"],
    ("benchmark", "ablation"): ["optimised"],
}


def set_path(config: dict, path: tuple, value) -> None:
    node = config
    for i, part in enumerate(path[:-1]):
        if isinstance(node, dict):
            absent = ABSENT_AT.get((path[i - 1] if i else None, part), ABSENT.get(part, {}))
            child = node.setdefault(part, copy.deepcopy(absent))
            if child is None:  # a null default (ocp.horizon): its valid object form
                child = node[part] = copy.deepcopy(absent)
            if isinstance(child, str) and isinstance(path[i + 1], str):  # a marker's short form
                child = node[part] = (
                    copy.deepcopy(OBJECT_FORM[part]) if part in OBJECT_FORM else {"label": child}
                )
            if isinstance(child, list) and isinstance(path[i + 1], str) and part in OBJECT_FORM:
                child = node[part] = copy.deepcopy(OBJECT_FORM[part])  # a window's {auto: {...}}
            elif isinstance(child, list) and isinstance(path[i + 1], str):
                # the object form of a list-or-object key (shoulder), its defaults written out
                props = load_yaml(SCHEMA)["properties"]["trials"]["additionalProperties"]["properties"]
                defaults = {
                    k: copy.deepcopy(v["default"])
                    for k, v in props[part]["properties"].items()
                    if "default" in v
                }
                child = node[part] = {"labels": child, **defaults}
            node = child
        else:
            node = node[part]
    node[path[-1]] = value


def dotted(path: tuple) -> str:
    return ".".join(str(p) for p in path)


def test_the_walk_covers_the_schema() -> None:
    names = {dotted(p) for p, _ in SCHEMA_FIELDS}
    for name in (
        "trials.steering.window.0",
        "trials.steering.window.auto.threshold",
        "trials.steering.reference.columns.elbow_flexion",
        "trials.steering.subject.mass",
        "trials.steering.cleaning.lowpass.order",
        "cleaning.swap_jump",
        "sta.pairs.0.a",
        "ocp.u_bound",
        "solver.ipopt",
        "grid.rates.0",
        "mechanics_checks.h",
    ):
        assert name in names
    assert len(SCHEMA_FIELDS) > 60


@pytest.mark.parametrize(("path", "node"), SCHEMA_FIELDS, ids=[dotted(p) for p, _ in SCHEMA_FIELDS])
def test_every_field_with_a_wrong_type_names_trial_and_field(config: dict, path, node) -> None:
    bad = copy.deepcopy(config)
    set_path(bad, path, wrong_value(node))
    with pytest.raises(ConfigError) as err:
        validate_config(bad, SCHEMA, file="config/config.yaml")
    msg = str(err.value)
    assert err.value.field == dotted(path), msg
    assert "is not of type" in msg and "config/config.yaml" in msg
    if path[0] == "trials" and len(path) > 1:
        assert err.value.trial == "steering" and "trial 'steering'" in msg


@pytest.mark.parametrize(
    ("path", "node"), OBJECT_FIELDS, ids=[dotted(p) or "<top>" for p, _ in OBJECT_FIELDS]
)
def test_unknown_key_at_every_level_gives_the_closest_valid_key(config: dict, path, node) -> None:
    bad = copy.deepcopy(config)
    key = next(iter(node["properties"]))
    set_path(bad, (*path, key + "x"), 1)
    with pytest.raises(ConfigError) as err:
        validate_config(bad, SCHEMA, file="config/config.yaml")
    msg = str(err.value)
    assert err.value.field == dotted((*path, key + "x")), msg
    assert f"unknown key '{key}x' (did you mean '{key}'?)" in msg


@pytest.mark.parametrize(
    ("mutate", "field", "words"),
    [
        (
            lambda c: c["grid"].update(objectives=["feasible", "min_jerk"]),
            "grid.objectives.1",
            "is not one of",
        ),
        (
            lambda c: c["grid"].update(objectives=["min_torque_chnge"]),
            "grid.objectives.0",
            "did you mean 'min_torque_change'",
        ),
        (lambda c: c["grid"].update(inits=["lineer"]), "grid.inits.0", "did you mean 'linear'"),
        (lambda c: c["solver"].update(name="snopt"), "solver.name", "is not one of"),
        (lambda c: c["solver"].update(name="ipot"), "solver.name", "did you mean 'ipopt'"),
        (lambda c: c["grid"].update(rates=[0, 1, 2]), "grid.rates.0", "less than the minimum of 1"),
        (lambda c: c["grid"].update(rates=[1, 1]), "grid.rates", "1 is written twice, as items 0 and 1"),
        (lambda c: c["grid"].update(rates=[]), "grid.rates", "0 items (none); at least 1 needed (every n-th"),
        (
            lambda c: c["trials"]["steering"].update(window=[-0.1, 0.5]),
            "trials.steering.window.0",
            "less than the minimum of 0 (analysed time window [start, end] in s",
        ),
        (lambda c: c["cleaning"].update(swap_turn=270), "cleaning.swap_turn", "maximum of 180"),
        (lambda c: c["cleaning"].update(swap_jump=0), "cleaning.swap_jump", "less than or equal"),
        (
            lambda c: c["trials"]["steering"].update(cleaning={"swap_jmp": 0.05}),
            "trials.steering.cleaning.swap_jmp",
            "did you mean 'swap_jump'",
        ),
        (
            lambda c: c["trials"]["steering"]["markers"].update(el_out="RElbowIn"),
            "trials.steering.markers.el_out",
            "same label as el_in",
        ),
    ],
)
def test_bad_names_and_values(config: dict, mutate, field: str, words: str) -> None:
    bad = copy.deepcopy(config)
    mutate(bad)
    with pytest.raises(ConfigError) as err:
        validate_config(bad, SCHEMA, file="config/config.yaml")
    assert err.value.field == field, str(err.value)
    assert words in str(err.value) and "config/config.yaml" in str(err.value)


def test_swap_check_can_be_turned_off(config: dict) -> None:
    config["cleaning"]["swap_jump"] = None
    validate_config(config, SCHEMA)
    assert CleaningSettings.from_dict(config["cleaning"]).swap_jump is None


def test_a_rate_above_the_window_is_refused_by_the_solve() -> None:
    """Known only once the window's samples are counted: checked where the solve starts."""
    from armocap.ocp.steps import _check_rate

    _check_rate(49, 49, "steering")
    for rate in (0, 50):
        with pytest.raises(ConfigError, match=f"rate n = {rate} is outside 1..49") as err:
            _check_rate(rate, 49, "steering", "results/steering/markers_clean.tsv")
        assert err.value.trial == "steering" and err.value.field == "grid.rates"
        assert err.value.file == "results/steering/markers_clean.tsv" and "markers_clean.tsv" in str(
            err.value
        )


# One source of truth: the schema holds every default, names.py every name.


def _schema() -> dict:
    return load_yaml(SCHEMA)


SETTINGS = [CleaningSettings, LowpassSettings, OCPSettings, SolverSettings, ShoulderSpec, TrialConfig]
OPTIONAL = {
    ("TrialConfig", "format"),
    ("TrialConfig", "truth"),
    ("TrialConfig", "shoulder_spec"),
    ("TrialConfig", "marker_specs"),
    ("TrialConfig", "static"),
    ("TrialConfig", "clusters"),
    ("TrialConfig", "personalise_from"),
    ("TrialConfig", "task"),
    ("TrialConfig", "personalise_method"),
    ("TrialConfig", "calibration"),
    ("TrialConfig", "lengths"),
}  # absent: not given


@pytest.mark.parametrize("cls", SETTINGS, ids=lambda c: c.__name__)
def test_settings_objects_carry_no_defaults_of_their_own(cls) -> None:
    for f in dataclasses.fields(cls):
        if (cls.__name__, f.name) in OPTIONAL:
            assert f.default is None
            continue
        assert f.default is dataclasses.MISSING, f"{cls.__name__}.{f.name} has a default in Python"
        assert f.default_factory is dataclasses.MISSING, f"{cls.__name__}.{f.name} has a default factory"


def _property_defaults(section: str) -> dict:
    node = _schema()["properties"][section]
    while "$ref" in node:
        node = _schema()["definitions"][node["$ref"].rsplit("/", 1)[-1]]
    return {k: v["default"] for k, v in node["properties"].items() if "default" in v}


def test_settings_built_from_the_schema_hold_its_defaults() -> None:
    ocp = OCPSettings.from_dict(schema_defaults("ocp"))
    # ocp.weights is a lever (armocap.ocp.levers), not a problem setting: every stats.json's
    # "settings" stay the paper's
    expected_ocp = _property_defaults("ocp")
    assert expected_ocp.pop("weights") == "uniform"
    # ocp.start is a trial's (trials.<trial>.start overrides it): the rules of the fits receive
    # each trial's effective start alone, as a param, and every stats.json records it as "start"
    assert expected_ocp.pop("start") == "rest"
    # ocp.horizon is how a trial is split (armocap.ocp.horizon.HorizonSettings), not a setting of
    # any one problem: a window's stats.json records it under "horizon"
    assert expected_ocp.pop("horizon") is None
    assert HorizonSettings.from_config(None) == HorizonSettings() and not HorizonSettings().windowed
    assert dataclasses.asdict(ocp) == expected_ocp
    cleaning = CleaningSettings.default()
    expected = _property_defaults("cleaning")
    lowpass = _schema()["definitions"]["cleaning"]["properties"]["lowpass"]["properties"]
    outliers = _schema()["definitions"]["cleaning"]["properties"]["outliers"]["properties"]
    # fit_filled is no setting of the cleaning itself: the rules of the fits (ik, marker_fit,
    # solve, ik_spline) receive it alone, as a param, from the trial's merged cleaning settings
    assert expected.pop("fit_filled") is False
    assert dataclasses.asdict(cleaning) == {
        **{k: v for k, v in expected.items() if k not in ("lowpass", "outliers")},
        "outliers": {k: v["default"] for k, v in outliers.items()},
        "lowpass": {k: v["default"] for k, v in lowpass.items()},
    }
    solver_props = _schema()["properties"]["solver"]["properties"]
    for name in SOLVERS:
        s = SolverSettings.from_dict({**schema_defaults("solver"), "name": name})
        assert (s.max_iter, s.max_wall_time) == (
            solver_props["max_iter"]["default"],
            solver_props["max_wall_time"]["default"],
        )
        assert s.max_wall_time is None  # no wall-time budget by default: machine-independent statuses
        assert dict(s.options) == {k: v["default"] for k, v in solver_props[name]["properties"].items()}
    trial = validate_config(load_yaml(ROOT / "config" / "config.yaml"), SCHEMA)["trials"]["steering"]
    t = TrialConfig.from_dict("steering", trial, root=ROOT)
    trial_props = _schema()["properties"]["trials"]["additionalProperties"]["properties"]
    assert t.shoulder_max_motion == trial_props["shoulder_max_motion"]["default"]
    assert list(t.hand_offset) == trial_props["hand_offset"]["default"]


@pytest.mark.parametrize("cls", SETTINGS, ids=lambda c: c.__name__)
def test_settings_read_the_validated_config_without_fallbacks(cls) -> None:
    """``d.get("key", value)`` in a ``from_dict`` would be a second default beside the schema's."""
    source = inspect.getsource(cls.from_dict) if hasattr(cls, "from_dict") else ""
    assert not re.search(r"\.get\([^,()]+,", source), f"{cls.__name__}.from_dict has a fallback value"


def test_the_schema_enums_are_the_names() -> None:
    schema = _schema()
    grid = schema["properties"]["grid"]["properties"]
    assert tuple(grid["objectives"]["items"]["enum"]) == GRID_OBJECTIVES
    assert tuple(grid["objectives"]["default"]) == GRID_OBJECTIVES
    assert tuple(grid["inits"]["items"]["enum"]) == INITS
    assert tuple(schema["properties"]["solver"]["properties"]["name"]["enum"]) == SOLVERS
    assert tuple(schema["properties"]["ocp"]["properties"]["epsilon_rule"]["enum"]) == EPSILON_RULES
    trial = schema["properties"]["trials"]["additionalProperties"]["properties"]
    assert tuple(schema["properties"]["ocp"]["properties"]["start"]["enum"]) == STARTS
    assert tuple(trial["start"]["enum"]) == STARTS
    marker = trial["markers"]["additionalProperties"]["properties"]
    assert tuple(marker["body"]["enum"]) == BODY_NAMES
    assert tuple(marker["source"]["enum"]) == MARKER_SOURCES
    assert set(PAPER_MARKER_BODIES) == set(MODEL_MARKERS)
    assert tuple(trial["clusters"]["properties"]) == BODY_NAMES
    pairs = schema["properties"]["sta"]["properties"]["pairs"]["default"]
    assert {m for p in pairs for m in (p["a"], p["b"])} <= set(MODEL_MARKERS)


def test_load_yaml_reads_as_pyyamls_safe_loader_and_reports_its_errors(tmp_path) -> None:
    """libyaml parses where PyYAML has it; the values and the error messages stay the safe loader's."""
    import yaml

    for path in [*ROOT.glob("config/*.yaml"), *ROOT.glob("profiles/*/*.yaml")]:
        assert load_yaml(path) == yaml.safe_load(path.read_text()), path
    bad = tmp_path / "broken.yaml"
    bad.write_text("trials:\n  a: [1, 2\n  b: 3\n")
    with pytest.raises(yaml.YAMLError) as expected:
        yaml.safe_load(bad.read_text())
    with pytest.raises(ConfigError, match="not valid YAML") as got:
        load_yaml(bad)
    assert str(expected.value) in str(got.value) and str(bad) in str(got.value)
