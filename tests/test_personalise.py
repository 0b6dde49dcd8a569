"""Personalisation: joint centres, admissible initial pose, markers reproduced, implausible input refused."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from armocap.config import TrialConfig
from armocap.errors import DataError
from armocap.model.arm import ArmModel, body_point, directors
from armocap.model.personalise import DE_LEVA_MALE, personalise
from armocap.names import MODEL_MARKERS
from conftest import make_arm_model


def clean_row_from(model: ArmModel, scale: float = 1.0) -> pd.DataFrame:
    """A one-frame clean table with the markers of ``model`` in its initial pose."""
    q = model.q0
    row = {"t": 0.2}
    for m in MODEL_MARKERS:
        x = scale * body_point(q, model.markers[m].body, model.markers[m].local)
        row.update({f"{m}_x": x[0], f"{m}_y": x[1], f"{m}_z": x[2], f"{m}_filled": 0})
    s = scale * model.shoulder_point
    row.update({"shoulder_x": s[0], "shoulder_y": s[1], "shoulder_z": s[2]})
    return pd.DataFrame([row])


def trial(**kw) -> TrialConfig:
    return TrialConfig(
        name="p1",
        file=Path("rec.csv"),
        window=(0, 1),
        markers={m: m for m in MODEL_MARKERS},
        shoulder=("S",),
        vertical=kw.get("vertical", "+y"),
        height=1.76,
        mass=75.0,
        hand_offset=(0.0, 0.0, 0.0),
        shoulder_max_motion=0.05,
    )


def test_personalised_model_is_admissible_and_reproduces_frame0() -> None:
    ref = make_arm_model()
    clean = clean_row_from(ref)
    model = personalise(clean, trial())
    q = model.q0
    for b in range(3):
        r = directors(q, b)
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-14)
        assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-14)
    centres = model.joint_centres(q)
    np.testing.assert_allclose(centres["shoulder"], ref.shoulder_point, atol=1e-14)
    np.testing.assert_allclose(centres["elbow"], ref.joint_centres(ref.q0)["elbow"], atol=1e-14)
    np.testing.assert_allclose(centres["wrist"], ref.joint_centres(ref.q0)["wrist"], atol=1e-14)
    np.testing.assert_allclose(body_point(q, 0, model.elbow.parent_point), centres["elbow"], atol=1e-14)
    np.testing.assert_allclose(body_point(q, 1, model.wrist.parent_point), centres["wrist"], atol=1e-14)
    n_a = directors(q, 0) @ model.elbow.parent_axis
    n_b = directors(q, 1) @ model.elbow.child_axis
    assert abs(n_a @ n_b) < 1e-14
    n_a = directors(q, 1) @ model.wrist.parent_axis
    n_b = directors(q, 2) @ model.wrist.child_axis
    assert abs(n_a @ n_b) < 1e-14
    # the model reproduces frame 0's markers (exactly: they were placed there)
    measured = np.concatenate([clean[[f"{m}_{a}" for a in "xyz"]].to_numpy()[0] for m in MODEL_MARKERS])
    np.testing.assert_allclose(model.marker_matrix(MODEL_MARKERS) @ q, measured, atol=1e-13)
    np.testing.assert_allclose(model.gravity, [0, -9.81, 0])


def test_inertia_follows_de_leva_and_is_physical() -> None:
    model = personalise(clean_row_from(make_arm_model()), trial())
    total = sum(b.mass for b in model.bodies)
    assert total == pytest.approx(75.0 * (0.0271 + 0.0162 + 0.0061), rel=1e-12)
    for body in model.bodies:
        j = np.asarray(body.inertia)
        assert (j > 0).all() and (body.euler_moments() > 0).all()  # triangle inequality of inertia
    upper = model.bodies[0]
    length = model.info["segment_lengths_m"]["upper_arm"]
    assert upper.inertia[2] == pytest.approx(
        upper.mass * (DE_LEVA_MALE["upper_arm"].r_longitudinal * length) ** 2
    )
    # the centre of mass sits at de Leva's fraction of the segment from the shoulder
    com = upper.q0[:3]
    assert np.linalg.norm(com - model.shoulder_point) == pytest.approx(0.5772 * length, rel=1e-12)


def test_round_trip_through_model_json(tmp_path) -> None:
    model = personalise(clean_row_from(make_arm_model()), trial())
    model.to_json(tmp_path / "model.json")
    back = ArmModel.from_json(tmp_path / "model.json")
    np.testing.assert_array_equal(back.q0, model.q0)
    assert back.to_dict() == model.to_dict()
    d = back.to_dict()
    assert [b["name"] for b in d["bodies"]] == ["upper_arm", "forearm", "hand"]
    assert set(d["joints"]) == {"shoulder", "elbow", "wrist"} and len(d["sources"]) >= 2


def test_millimetres_declared_as_metres_are_refused() -> None:
    with pytest.raises(DataError, match="millimetres declared as metres") as err:
        personalise(clean_row_from(make_arm_model(), scale=1000.0), trial())
    assert "trial 'p1'" in str(err.value) and "rec.csv" in str(err.value)


def test_marker_missing_in_frame0_is_refused() -> None:
    clean = clean_row_from(make_arm_model())
    clean.loc[0, "wr_pi_y"] = np.nan
    with pytest.raises(DataError, match="missing in frame 0") as err:
        personalise(clean, trial())
    assert err.value.field == "markers.wr_pi"


def test_degenerate_geometry_names_trial_file_and_the_markers() -> None:
    """Two labels on one marker in frame 0 leave the elbow axis undefined."""
    clean = clean_row_from(make_arm_model())
    for a in "xyz":
        clean.loc[0, f"el_out_{a}"] = clean.loc[0, f"el_in_{a}"]
    with pytest.raises(DataError, match="elbow axis has zero length in frame 0") as err:
        personalise(clean, trial())
    assert err.value.field == "markers.el_in, markers.el_out"
    assert "trial 'p1'" in str(err.value) and "rec.csv" in str(err.value)


def _moving_shoulder(ref: ArmModel, drift_m: float) -> pd.DataFrame:
    """Twenty frames whose shoulder centroid drifts linearly by ``drift_m`` (m) along x."""
    one = clean_row_from(ref)
    rows = pd.concat([one] * 20, ignore_index=True)
    rows["t"] = 0.2 + 0.01 * np.arange(20)
    rows["shoulder_x"] = rows["shoulder_x"] + np.linspace(0.0, drift_m, 20)
    return rows


def test_a_moving_shoulder_is_refused_with_where_and_how_much() -> None:
    ref = make_arm_model()
    with pytest.raises(DataError) as err:
        personalise(_moving_shoulder(ref, 0.12), trial())
    msg = str(err.value)
    assert err.value.trial == "p1" and err.value.file == "rec.csv"
    assert err.value.field == "trials.p1.shoulder_max_motion"
    assert "moves 120 mm" in msg and "frame 19" in msg and "limit is 50 mm" in msg


def test_shoulder_motion_within_the_limit_or_unchecked_is_recorded() -> None:
    ref = make_arm_model()
    model = personalise(_moving_shoulder(ref, 0.03), trial())
    assert model.info["shoulder_motion_max_m"] == pytest.approx(0.03, abs=1e-12)
    unchecked = TrialConfig(**{**trial().__dict__, "shoulder_max_motion": None})
    model = personalise(_moving_shoulder(ref, 0.30), unchecked)  # the user's choice, on record
    assert model.info["shoulder_motion_max_m"] == pytest.approx(0.30, abs=1e-12)
    assert model.info["shoulder_max_motion_m"] is None


def test_a_wrong_unit_is_named_before_the_shoulder_motion_it_inflates() -> None:
    """Millimetres declared as metres: a shoulder sway of 1 mm reads as 1 m; the message must
    name the unit, not the motion."""
    ref = make_arm_model()
    clean = pd.concat([clean_row_from(ref, scale=1000.0)] * 2, ignore_index=True)
    clean.loc[1, "shoulder_x"] += 1.0  # 1 mm in the file, read as 1 m
    with pytest.raises(DataError, match="millimetres declared as metres") as err:
        personalise(clean, trial())
    assert err.value.field == "shoulder, markers.el_in, markers.el_out"


def test_a_height_that_does_not_fit_the_arm_is_named(caplog) -> None:
    """The arm of make_arm_model (upper arm 0.32 m) for subjects of 1.0 m (refused) and 2.2 m (warned)."""
    import dataclasses
    import logging

    clean = clean_row_from(make_arm_model())
    with pytest.raises(DataError) as err:
        personalise(clean, dataclasses.replace(trial(), height=1.0))
    assert "subject.height" in err.value.field and "the markers or subject.height are wrong" in str(err.value)
    with caplog.at_level(logging.WARNING, logger="armocap"):
        personalise(clean, dataclasses.replace(trial(), height=2.2))
    text = " ".join(r.getMessage() for r in caplog.records)
    assert "check subject.height" in text and "Drillis and Contini" in text and "hand's length" in text
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="armocap"):
        personalise(clean, trial())  # 1.76 m: no warning
    assert not [r for r in caplog.records if "subject.height" in r.getMessage()]
