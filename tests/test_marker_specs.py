"""Marker sets in the config, and landmarks of a static trial carried by clusters (issue 14).

The data are made here: the shipped synthetic trial's truth gives every segment's rotation, so a
rigid three-marker cluster fixed to the upper arm and one fixed to the forearm can be written into
a copy of its recording (with 0.1 mm noise). The "static trial" is the recording's first 0.15 s
(the arm at rest), with the epicondyles and styloids present; in the "motion trial" those four
labels are removed, so cleaning must carry them from the static trial by the clusters.

Tolerances.  The clusters sit on the bones, the landmark markers slide on the skin: a carried
landmark departs from the measured (skin) marker in the motion window by the soft-tissue sliding
of the synthetic trial (up to 12 mm at the epicondyles: 20 mm bound).  The reconstruction residual
in the static trial (the arm at rest) is the landmark markers' noise (0.3 mm per coordinate, 0.5 mm
as a distance) plus the cluster pose's error (0.1 mm noise on markers 5-10 cm apart, turned over a
lever of about 0.1 m: about 0.3 mm): below 1 mm, as the issue requires of real data.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from armocap.config import (
    SCHEMA_PATH,
    CleaningSettings,
    TrialConfig,
    load_yaml,
    merged_cleaning,
    validate_config,
)
from armocap.errors import ConfigError, DataError
from armocap.io.readers import read_recording
from armocap.io.tables import measured_marker_array
from armocap.io.writers import write_optitrack_csv
from armocap.mechanics.dnsm import build_mechanics
from armocap.mechanics.ik import solve_ik
from armocap.model.personalise import personalise
from armocap.preprocess.cleaning import clean_trial

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "data" / "raw" / "steering_quarter_turn"
LANDMARKS = {"el_in": "RElbowIn", "el_out": "RElbowOut", "wr_th": "RWristThumb", "wr_pi": "RWristPinky"}
CLUSTER_LOCAL = {  # marker positions in the segment's frame relative to the joint centre (m)
    "upper_arm": ("shoulder", [[0.05, -0.12, 0.02], [0.06, -0.18, -0.03], [0.03, -0.15, 0.05]]),
    "forearm": ("elbow", [[0.04, -0.08, 0.03], [0.05, -0.15, -0.02], [0.02, -0.12, 0.05]]),
}


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    work = tmp_path_factory.mktemp("clusters")
    rec = read_recording(SHIPPED.with_suffix(".csv"), "optitrack_csv", trial="t")
    truth = pd.read_csv(SHIPPED.with_suffix(".truth.tsv"), sep="\t")
    n = len(truth)
    assert rec.positions([rec.labels[0]]).shape[0] == n
    rng = np.random.default_rng(5)
    positions = {label: rec.positions([label])[:, 0, :] for label in rec.labels if ":" not in label}
    for name in ("Shoulder", "Hand"):  # the rigid bodies' markers, as markers
        for i in (1, 2, 3):
            label = f"{name}:Marker{i}"
            positions[f"{name}{i}"] = rec.positions([label])[:, 0, :]
    positions.pop("Shoulder", None)
    positions.pop("Hand", None)
    for body, (joint, local) in CLUSTER_LOCAL.items():
        r = truth[[f"{body}_R{i}{j}" for i in range(3) for j in range(3)]].to_numpy().reshape(n, 3, 3)
        origin = truth[[f"{joint}_{a}" for a in "xyz"]].to_numpy()
        for k, x in enumerate(np.asarray(local)):
            positions[f"{body}_c{k + 1}"] = origin + r @ x + rng.normal(0, 0.0001, (n, 3))
    t = rec.times()
    static = {k: v[:16] for k, v in positions.items()}  # 0-0.15 s: the arm at rest
    write_optitrack_csv(work / "static.csv", t[:16], static, rate=rec.rate)
    motion = {k: v for k, v in positions.items() if k not in LANDMARKS.values()}
    write_optitrack_csv(work / "motion.csv", t, motion, rate=rec.rate)
    write_optitrack_csv(work / "full.csv", t, positions, rate=rec.rate)
    return {"static": work / "static.csv", "motion": work / "motion.csv", "full": work / "full.csv"}


def trial_entry(files: dict[str, Path], **changes) -> dict:
    entry = copy.deepcopy(load_yaml(ROOT / "config" / "config.yaml")["trials"]["steering"])
    entry.pop("truth")
    entry["file"] = str(files["motion"])
    entry["shoulder"] = ["Shoulder1", "Shoulder2", "Shoulder3"]
    entry["markers"] = {
        **{m: {"label": label, "source": "static"} for m, label in LANDMARKS.items()},
        "hand": "Hand1",
    }
    entry["static"] = {"file": str(files["static"]), "window": [0.0, 0.15]}
    entry["clusters"] = {body: [f"{body}_c{k}" for k in (1, 2, 3)] for body in CLUSTER_LOCAL}
    entry.update(changes)
    return entry


def configure(entry: dict) -> tuple[TrialConfig, CleaningSettings]:
    cfg = validate_config({"trials": {"c": entry}}, SCHEMA_PATH)
    trial = TrialConfig.from_dict("c", cfg["trials"]["c"])
    return trial, CleaningSettings.from_dict(merged_cleaning(cfg["cleaning"], cfg["trials"]["c"]))


def test_landmarks_are_carried_from_the_static_trial(files) -> None:
    trial, settings = configure(trial_entry(files))
    clean, report = clean_trial(trial, settings)
    assert [c[:-2] for c in clean.columns if c.endswith("_x")][:5] == [
        "el_in",
        "el_out",
        "wr_th",
        "wr_pi",
        "hand",
    ]
    assert "el_tip_x" not in clean.columns  # a five-marker set
    record = report.to_dict()["clusters"]
    for body in CLUSTER_LOCAL:
        for lm in record[body]["static"]["landmarks"].values():
            assert lm["residual_rms_m"] < 0.001
        assert record[body]["motion"]["n_frames_gap"] == 0
    measured = read_recording(files["full"], None, trial="t")
    first = report.window_frames[0]
    for m, label in LANDMARKS.items():
        carried = clean[[f"{m}_{a}" for a in "xyz"]].to_numpy()
        skin = measured.positions([label])[first : first + len(clean), 0, :]
        assert np.nanmax(np.linalg.norm(carried - skin, axis=1)) < 0.020  # soft-tissue sliding
    static_pose = record["static"]["pose"]
    assert static_pose["el_in"] is not None and static_pose["shoulder"] is not None
    model = personalise(clean, trial, shoulder_record=None)
    assert set(model.markers) == {"el_in", "el_out", "wr_th", "wr_pi", "hand"}
    mech = build_mechanics(model, 0.01)
    ik = solve_ik(mech, measured_marker_array(clean, fit_filled=False), q_start=model.q0)
    assert ik.converged.all() and np.sqrt(np.nanmean(ik.residuals**2)) < 0.012


def test_a_cluster_frame_beyond_the_bound_is_a_gap(files, tmp_path) -> None:
    """A loose marker in one frame (10 mm off): the cluster's fit there exceeds a 1 mm bound, so
    the landmarks it carries are a one-frame gap, filled like any gap.  (A three-marker cluster
    absorbs most of one marker's displacement in its fit: 10 mm give an RMS residual of 1.6 mm,
    against 0.15 mm (95th percentile) from the 0.1 mm noise.)"""
    rec = read_recording(files["motion"], None, trial="t")
    positions = {label: rec.positions([label])[:, 0, :].copy() for label in rec.labels}
    frame = 40  # inside the window (frames 20-69)
    positions["upper_arm_c2"][frame] += np.array([0.010, 0.0, 0.0])
    write_optitrack_csv(tmp_path / "glitch.csv", rec.times(), positions, rate=rec.rate)
    entry = trial_entry(files, file=str(tmp_path / "glitch.csv"))
    entry["cleaning"] = {"cluster_max_residual": 0.001}
    trial, settings = configure(entry)
    clean, report = clean_trial(trial, settings)
    motion = report.to_dict()["clusters"]["upper_arm"]["motion"]
    assert motion["n_frames_beyond_residual"] == 1 and motion["n_frames_gap"] == 1
    gaps = [g for g in report.gaps if g.marker in ("el_in", "el_out")]
    assert [(g.first_frame, g.last_frame, g.action) for g in gaps] == [(frame, frame, "filled (cubic)")] * 2
    assert (
        clean["el_in_filled"].sum() == 1
        and report.to_dict()["clusters"]["forearm"]["motion"]["n_frames_gap"] == 0
    )


def test_config_errors_name_what_a_marker_set_lacks(files) -> None:
    entry = trial_entry(files)
    del entry["static"]
    with pytest.raises(ConfigError) as err:
        configure(entry)
    assert err.value.field == "trials.c.static" and "source static" in str(err.value)
    entry = trial_entry(files)
    entry["markers"]["extra"] = "RElbowTip"  # not one of the paper's names: needs a body
    with pytest.raises(ConfigError) as err:
        configure(entry)
    assert err.value.field == "trials.c.markers.extra" and "body" in str(err.value)
    entry = trial_entry(files)
    del entry["markers"]["wr_pi"]
    with pytest.raises(ConfigError) as err:
        configure(entry)
    assert "the wrist" in str(err.value) and "wr_pi" in str(err.value)


def test_a_cluster_label_absent_from_the_motion_trial_is_named(files) -> None:
    entry = trial_entry(files)
    entry["clusters"]["forearm"] = ["forearm_c1", "forearm_c2", "forearm_c9"]
    trial, settings = configure(entry)
    with pytest.raises(DataError) as err:
        clean_trial(trial, settings)
    assert "forearm_c9" in str(err.value) and err.value.field == "clusters.forearm"


def test_a_static_trial_in_another_unit_is_refused(files, tmp_path) -> None:
    rec = read_recording(files["static"], None, trial="t")
    positions = {label: 1000.0 * rec.positions([label])[:, 0, :] for label in rec.labels}
    write_optitrack_csv(tmp_path / "static_mm_as_m.csv", rec.times(), positions, units="mm", rate=rec.rate)
    entry = trial_entry(files, static={"file": str(tmp_path / "static_mm_as_m.csv"), "window": [0.0, 0.15]})
    trial, settings = configure(entry)
    with pytest.raises(DataError) as err:
        clean_trial(trial, settings)
    assert "millimetres" in str(err.value) and err.value.field == "clusters.upper_arm"


def test_weights_and_extra_markers_reach_the_model(files) -> None:
    entry = trial_entry(files)
    entry["markers"]["hand_2"] = {"label": "Hand2", "body": "hand", "weight": 0.5}
    trial, settings = configure(entry)
    clean, _ = clean_trial(trial, settings)
    model = personalise(clean, trial)
    assert list(model.markers)[-1] == "hand_2" and model.markers["hand_2"].weight == 0.5
    assert model.markers["el_in"].weight == 1.0
    assert model.to_dict()["markers"]["hand_2"]["weight"] == 0.5
    assert "weight" not in model.to_dict()["markers"]["el_in"]  # the paper's files unchanged


def test_personalisation_from_the_static_trial(files) -> None:
    """personalise.from static: the geometry of the static trial's mean pose, placed into the
    motion window's first frame by inverse kinematics: the same lengths, an admissible pose whose
    markers sit on frame 0's (the arm at rest at 0.2 s is the static pose, moved by nothing)."""
    from armocap.io.tables import marker_array, shoulder_path
    from armocap.mechanics.ik import place_in_frame

    trial, settings = configure(trial_entry(files, personalise={"from": "static"}))
    clean, report = clean_trial(trial, settings)
    pose = report.to_dict()["clusters"]["static"]["pose"]
    static_model = personalise(clean, trial, static_pose=pose)
    assert static_model.info["personalised_from"].startswith("static")
    np.testing.assert_allclose(static_model.shoulder_point, pose["shoulder"], atol=0)
    model = place_in_frame(static_model, marker_array(clean)[0], shoulder_path(clean)[0])
    assert model.info["segment_lengths_m"] == static_model.info["segment_lengths_m"]
    np.testing.assert_allclose(model.shoulder_point, shoulder_path(clean)[0], atol=0)
    mech = build_mechanics(model, 0.01)
    xs = mech.shoulder_point
    assert np.abs(np.asarray(mech.constraints(model.q0, xs))).max() < 1e-12
    sim = (model.q0 @ mech.marker_matrix.T).reshape(-1, 3)
    assert np.linalg.norm(sim - marker_array(clean)[0], axis=1).max() < 0.01
    # a static trial without the shoulder labels cannot give the static pose's shoulder
    with pytest.raises(DataError) as err:
        personalise(clean, trial, static_pose={**pose, "shoulder": None})
    assert "shoulder" in str(err.value) and err.value.field == "trials.c.personalise.from"


def test_a_static_trial_for_the_geometry_alone_and_the_hand_offset(files) -> None:
    """personalise.from static with every marker tracked in the motion trial (no landmarks, no
    clusters): the static pose is the static trial's mean of each label, the hand less its offset
    as in the clean table."""
    entry = trial_entry(
        files, file=str(files["full"]), personalise={"from": "static"}, hand_offset=[0.0, 0.03, 0.0]
    )
    entry["markers"] = {m: label for m, label in LANDMARKS.items()} | {"hand": "Hand1"}
    del entry["clusters"]
    trial, settings = configure(entry)
    clean, report = clean_trial(trial, settings)
    pose = report.to_dict()["clusters"]["static"]["pose"]
    static = read_recording(files["static"], None, trial="t")
    hand = np.nanmean(static.positions(["Hand1"])[:, 0, :], axis=0)
    np.testing.assert_allclose(pose["hand"], hand - [0.0, 0.03, 0.0], atol=1e-12)
    assert all(pose[m] is not None for m in (*LANDMARKS, "hand", "shoulder"))
    assert personalise(clean, trial, static_pose=pose).info["personalised_from"].startswith("static")


def test_a_marker_may_not_take_a_reserved_name(files) -> None:
    entry = trial_entry(files)
    entry["markers"]["shoulder"] = {"label": "Shoulder1", "body": "upper_arm"}
    with pytest.raises(ConfigError) as err:
        configure(entry)
    assert err.value.field == "trials.c.markers.shoulder" and "taken" in str(err.value)


def test_a_static_window_outside_the_static_trial_names_static_window(files) -> None:
    entry = trial_entry(files, static={"file": str(files["static"]), "window": [0.0, 0.5]})  # it lasts 0.15 s
    trial, settings = configure(entry)
    with pytest.raises(DataError) as err:
        clean_trial(trial, settings)
    assert err.value.field == "static.window", str(err.value)
    assert "outside the recording" in str(err.value) and str(files["static"]) in str(err.value)
