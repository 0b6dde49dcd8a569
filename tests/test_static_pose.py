"""reference.zero static: the model posed in the static trial recovers a known pose and its angles."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from armocap.analysis.angles import ANGLE_NAMES, angle_table, thorax_from_lab
from armocap.analysis.static_pose import static_pose, translated_pose
from armocap.config import ShoulderSpec, StaticSpec, TrialConfig, load_yaml, validate_config
from armocap.errors import ConfigError
from armocap.io.opensim import write_trc
from armocap.mechanics.dnsm import build_mechanics
from armocap.model.arm import body_point
from conftest import make_arm_model

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "config" / "schema.yaml"


def _trial(static: Path, mode: str = "moving", centre: str = "centroid") -> TrialConfig:
    model = make_arm_model()
    return TrialConfig(
        name="t",
        file=static,
        window=(0.0, 0.05),
        markers={m: f"S:{m.upper()}" for m in model.marker_names},
        shoulder=("SH1", "SH2"),
        vertical="+y",
        height=1.76,
        mass=75.0,
        hand_offset=(0.0, 0.0, 0.0),
        shoulder_max_motion=None,
        shoulder_spec=ShoulderSpec(
            mode=mode,
            centre=centre,
            frame="cluster",
            offset=(0.0, 0.0, 0.0),
            max_residual=0.01,
            min_spread_deg=5.0,
        ),
        static=StaticSpec(file=static, format=None, window=(0.0, 0.05)),
    )


def test_static_pose_recovers_a_known_pose_and_its_angles(tmp_path: Path) -> None:
    model = dataclasses.replace(make_arm_model(), shoulder_mode="moving")
    mech = build_mechanics(model, 0.01)
    s0 = body_point(model.q0, 0, model.shoulder_child)
    u = np.array([0.15, -0.1, 0.2, 0.3, -0.25, 0.2, -0.15])
    q = np.asarray(mech.reparametrise(u, model.q0, s0, s0), dtype=float).ravel()
    centre = s0 + np.array([0.03, -0.05, 0.08])  # the static trial's shoulder elsewhere in the lab
    q = translated_pose(model, q, centre)
    x = np.asarray(model.marker_matrix() @ q, dtype=float).reshape(-1, 3)
    t = np.arange(6) / 100.0
    labels = {f"S:{m.upper()}": np.tile(p, (6, 1)) for m, p in zip(model.marker_names, x, strict=True)}
    # two shoulder labels whose centroid is the centre; a NaN frame that the mean skips
    labels["S:SH1"] = np.tile(centre + [0.02, 0.0, 0.0], (6, 1))
    labels["S:SH2"] = np.tile(centre - [0.02, 0.0, 0.0], (6, 1))
    labels["S:HAND"][2] = np.nan
    path = tmp_path / "static.trc"
    write_trc(path, t, labels, rate=100.0)
    trial = _trial(path)
    entry = {"vertical": "+y", "side": "right"}
    pose = static_pose(model, trial, entry, forward="-z")
    assert np.allclose(pose.shoulder, centre, atol=1e-9)
    assert pose.ik_rms_mm < 1e-3
    assert np.allclose(pose.q, q, atol=1e-6)
    want = angle_table(model, [0.0], q[None], thorax=thorax_from_lab("+y", "-z")).iloc[0]
    got = pose.angles_deg()
    assert set(got) == set(ANGLE_NAMES)
    for k in ANGLE_NAMES:
        assert got[k] == pytest.approx(float(want[f"{k}_deg"]), abs=1e-6), k
    assert abs(got["elbow_flexion"]) > 5.0  # a pose away from the anatomical position


def test_static_pose_refuses_a_fixed_shoulder(tmp_path: Path) -> None:
    model = make_arm_model()
    x = np.asarray(model.marker_matrix() @ model.q0, dtype=float).reshape(-1, 3)
    labels = {f"S:{m.upper()}": np.tile(p, (6, 1)) for m, p in zip(model.marker_names, x, strict=True)}
    labels["S:SH1"] = labels["S:SH2"] = np.tile(body_point(model.q0, 0, model.shoulder_child), (6, 1))
    path = tmp_path / "static.trc"
    write_trc(path, np.arange(6) / 100.0, labels, rate=100.0)
    with pytest.raises(ConfigError, match="moving shoulder") as err:
        static_pose(model, _trial(path, mode="fixed"), {"vertical": "+y"}, forward="-z")
    assert err.value.field == "trials.t.reference.zero"


@pytest.fixture
def config() -> dict:
    return validate_config(load_yaml(ROOT / "config" / "config.yaml"), SCHEMA)


REFERENCE = {"file": "lab.csv", "columns": {"elbow_flexion": "elbow"}, "time": {"onset": "RFTP"}}


def test_reference_zero_is_validated(config: dict) -> None:
    name = next(iter(config["trials"]))
    base = validate_config(load_yaml(ROOT / "config" / "config.yaml"), SCHEMA)
    # absent: nothing filled in (anatomical), so existing configs stay as they were
    config["trials"][name]["reference"] = dict(REFERENCE)
    validate_config(config, SCHEMA)
    assert "zero" not in config["trials"][name]["reference"]
    for bad, why in (("anatomic", "anatomical"), ("static", "static trial")):
        c = load_yaml(ROOT / "config" / "config.yaml")
        c["trials"][name]["reference"] = dict(REFERENCE, zero=bad)
        c["trials"][name].pop("static", None)
        with pytest.raises(ConfigError, match=why) as err:
            validate_config(c, SCHEMA)
        assert "reference.zero" in str(err.value.field)
    # a static trial but a fixed shoulder: refused, naming the key
    c = load_yaml(ROOT / "config" / "config.yaml")
    c["trials"][name]["reference"] = dict(REFERENCE, zero="static")
    c["trials"][name]["static"] = {"file": "data/raw/steering_quarter_turn.csv", "window": [0.0, 0.1]}
    c["trials"][name]["shoulder"] = (
        list(base["trials"][name]["shoulder"])
        if isinstance(base["trials"][name]["shoulder"], list)
        else base["trials"][name]["shoulder"]["labels"]
    )
    with pytest.raises(ConfigError, match="moving shoulder") as err:
        validate_config(c, SCHEMA)
    assert err.value.field == f"trials.{name}.reference.zero"
    # a moving shoulder at the labels' centroid: valid
    c["trials"][name]["shoulder"] = {
        "labels": c["trials"][name]["shoulder"],
        "mode": "moving",
        "centre": "centroid",
    }
    validate_config(c, SCHEMA)
    assert c["trials"][name]["reference"]["zero"] == "static"
