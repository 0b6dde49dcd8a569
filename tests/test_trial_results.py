"""The trial-level pieces of joint angles, exports, the lab's angles, window auto and the study:
the thorax chosen per trial, the forward axis, exports read back, the file-speed match, the
study's table. Quick: no Snakemake."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from armocap.analysis.angles import ANGLE_NAMES, angle_table, thorax_from_lab
from armocap.analysis.exports import export_name, export_result, model_markers
from armocap.analysis.reference import match_offset
from armocap.analysis.study_table import marker_rms_mm, study_rates, study_row
from armocap.analysis.trial_angles import estimated_forward, frames_at, result_angles, trial_thorax
from armocap.errors import ConfigError, DataError
from armocap.io.opensim import write_trc
from armocap.io.readers import read_recording
from armocap.model.arm import N_Q
from armocap.pipeline.windows import auto_settings, resolved_entry
from armocap.preprocess.onset import marker_speed, movement_window
from conftest import make_arm_model

RATE = 100.0


def _trajectory(model, n: int = 30) -> pd.DataFrame:
    """n poses of the model: the frame-0 pose (constant; enough for the thorax and exports)."""
    q = np.tile(model.q0, (n, 1))
    table = pd.DataFrame(q, columns=[f"q{i}" for i in range(N_Q)])
    table.insert(0, "t", 0.2 + np.arange(n) / RATE)
    return table


def test_the_forward_axis_is_the_horizontal_lab_axis_the_arm_reaches_along() -> None:
    model = make_arm_model()  # Y up, the wrist at -z (ahead) of the shoulder
    axis, record = estimated_forward(model, model.q0[None, :], "+y")
    assert axis == "-z"
    assert record["estimated"] and 0.0 <= record["angle_to_axis_deg"] < 45.0
    # the reach's horizontal direction is (0.04, -0.38) m in (x, z): about 6 deg off -z
    assert record["angle_to_axis_deg"] == pytest.approx(np.degrees(np.arctan2(0.04, 0.38)), abs=1e-6)


def test_frames_at_takes_the_nearest_frame() -> None:
    class Rec:
        def times(self):
            return np.arange(10) / RATE

    assert frames_at(Rec(), np.array([0.0, 0.014, 0.016, 0.09, 0.2])).tolist() == [0, 1, 2, 9, 9]


def _trunk_trc(tmp_path, n: int = 60):
    """A TRC with acromion and sternum markers of a trunk turned by a known angle about +y."""
    t = np.arange(n) / RATE
    yaw = np.radians(20.0)
    r = np.array([[np.cos(yaw), 0, np.sin(yaw)], [0, 1, 0], [-np.sin(yaw), 0, np.cos(yaw)]])
    # thorax coordinates: X forward, Y up, Z right; the lab's forward is -z, right +x: lab = M th
    m = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], dtype=float)
    pts = {"RSHO": [0.0, 1.4, 0.19], "LSHO": [0.0, 1.4, -0.19], "STRN": [0.08, 1.3, 0.0]}
    markers = {k: np.tile(r @ m @ np.array(v), (n, 1)) for k, v in pts.items()}
    path = tmp_path / "trunk.trc"
    write_trc(path, t, markers, units="mm", rate=RATE)
    return path, r @ m


def test_the_thorax_from_acromion_markers_follows_the_trunk(tmp_path) -> None:
    path, lab_from_thorax = _trunk_trc(tmp_path)
    rec = read_recording(path, "trc")
    trial = {"vertical": "+y", "thorax": {"right": "RSHO", "left": ["LSHO"], "sternum": "STRN"}}
    thorax = trial_thorax(trial, np.array([0.0, 0.1, 0.2]), rec, "-z")
    assert thorax.rotation.shape == (3, 3, 3)
    np.testing.assert_allclose(thorax.rotation[1], lab_from_thorax, atol=1e-9)
    assert "acromions" in thorax.source
    lab = trial_thorax({"vertical": "+y"}, np.array([0.0]), None, "-z")
    assert lab.source == thorax_from_lab("+y", "-z").source


def test_a_missing_thorax_label_names_the_field(tmp_path) -> None:
    path, _ = _trunk_trc(tmp_path)
    rec = read_recording(path, "trc")
    trial = {"vertical": "+y", "thorax": {"right": "RSHO", "left": "LSHOX"}}
    with pytest.raises(DataError) as err:
        trial_thorax(trial, np.array([0.0]), rec, "-z")
    assert err.value.field == "thorax.left"


def test_a_result_table_gives_the_angles_of_its_poses() -> None:
    model = make_arm_model()
    table = _trajectory(model)
    out = result_angles(model, table, "ik", {"vertical": "+y"}, None, "-z")
    direct = angle_table(
        model, table["t"].to_numpy(), table.iloc[:, 1:].to_numpy(), thorax=thorax_from_lab("+y", "-z")
    )
    for name in ANGLE_NAMES:
        np.testing.assert_allclose(out[f"{name}_deg"], direct[f"{name}_deg"], atol=0)
    assert (out["source"] == "ik").all() and out[f"{ANGLE_NAMES[0]}_Nm"].isna().all()


def test_exports_read_back_as_the_results(tmp_path) -> None:
    model = make_arm_model()
    table = _trajectory(model, 20)
    for i in range(7):
        table[f"tau{i}"] = np.r_[np.linspace(-1.0, 1.0, 19) * (i + 1), np.nan]
    angles = result_angles(model, table, "min_torque_change/linear/n1", {"vertical": "+y"}, None, "-z")
    written = export_result(
        tmp_path, "min_torque_change/linear/n1", angles, table, model, ["mot", "sto", "trc", "csv"]
    )
    stem = export_name("min_torque_change/linear/n1")
    assert stem == "min_torque_change-linear-n1"
    assert sorted(p.name for p in written) == sorted(f"{stem}.{e}" for e in ("csv", "mot", "sto", "trc"))
    lines = (tmp_path / f"{stem}.mot").read_text().splitlines()
    mot = pd.read_csv(tmp_path / f"{stem}.mot", sep="\t", skiprows=lines.index("endheader") + 1)
    assert mot.columns[0] == "time" and len(mot) == 20
    np.testing.assert_allclose(mot["elbow_flexion"], angles["elbow_flexion_deg"], atol=1e-8)
    np.testing.assert_allclose(mot["elv_angle"], angles["shoulder_plane_of_elevation_deg"], atol=1e-8)
    lines = (tmp_path / f"{stem}.sto").read_text().splitlines()
    sto = pd.read_csv(tmp_path / f"{stem}.sto", sep="\t", skiprows=lines.index("endheader") + 1)
    assert len(sto) == 19  # the last row carries no torques
    assert all(c.endswith("_moment") for c in sto.columns[1:])
    np.testing.assert_allclose(sto["elbow_flexion_moment"], angles["elbow_flexion_Nm"][:19], atol=1e-8)
    rec = read_recording(tmp_path / f"{stem}.trc", "trc")
    assert rec.rate == RATE and list(rec.labels) == list(model.markers)
    np.testing.assert_allclose(
        rec.positions(["hand"])[:, 0], model_markers(model, model.q0[None])["hand"].repeat(20, 0), atol=1e-12
    )
    csv = pd.read_csv(tmp_path / f"{stem}.csv")
    np.testing.assert_allclose(csv["wrist_flexion_deg"], angles["wrist_flexion_deg"], rtol=0, atol=0)


def test_the_files_speed_column_is_matched_at_its_lag() -> None:
    t = np.arange(400) / RATE
    speed = np.exp(-0.5 * ((t - 1.7) / 0.25) ** 2) + 0.2 * np.exp(-0.5 * ((t - 2.6) / 0.1) ** 2)
    lag = 123
    column = 19.6 * speed[lag : lag + 150] + 0.001 * np.cos(np.arange(150))  # another unit, a little noise
    record = match_offset(column, speed, t)
    assert record["lag_frames"] == lag and record["offset_s"] == pytest.approx(t[lag], abs=0)
    assert record["corr"] > 0.999 and record["corr_runner_up"] < record["corr"]
    with pytest.raises(ValueError):
        match_offset(np.ones(500), speed, t)


def test_window_auto_is_the_detectors_window(tmp_path) -> None:
    t = np.arange(300) / RATE
    x = 0.3 / (1 + np.exp(-(t - 1.5) / 0.08))  # a reach of 30 cm centred at 1.5 s
    hand = np.column_stack([x, np.full_like(t, 1.0), np.zeros_like(t)])
    path = tmp_path / "reach.trc"
    write_trc(path, t, {"HAND": hand, "OTHER": hand + 0.1}, units="mm", rate=RATE)
    entry = {"file": str(path), "format": "trc", "window": "auto", "markers": {"hand": "HAND"}}
    resolved, record = resolved_entry("reach", entry)
    _, _, direct = movement_window(t, hand, marker="HAND")
    assert resolved["window"] == direct["window_s"] and record["window_s"] == direct["window_s"]
    assert entry["window"] == "auto"  # the entry given is left as it was
    assert 0.8 < resolved["window"][0] < 1.5 < resolved["window"][1] < 2.2
    fixed, none = resolved_entry("reach", {**entry, "window": [0.1, 0.5]})
    assert fixed["window"] == [0.1, 0.5] and none is None
    other, _ = resolved_entry("reach", {**entry, "window": {"auto": {"marker": "OTHER", "threshold": 0.1}}})
    assert other["window"][0] > resolved["window"][0]  # a higher threshold: a later onset
    assert auto_settings({"auto": None}) == {}
    with pytest.raises(ConfigError):
        resolved_entry("reach", {**entry, "markers": {"el_in": "HAND"}})  # no hand, no marker named
    speed = marker_speed(t, hand)
    assert np.nanargmax(speed) == 150


def test_the_studys_rows_and_rates() -> None:
    table = pd.DataFrame({"el_in_res": [0.003, 0.004, np.nan], "hand_res": [0.0, 0.0, 0.0], "t": [0, 1, 2]})
    assert marker_rms_mm(table) == pytest.approx(np.sqrt((9 + 16) / 5), abs=1e-12)
    errors = pd.DataFrame(
        {
            "trial": ["a", "a", "b", "b", "c"],
            "objective": ["min_torque_change"] * 4 + ["ik_spline"],
            "init": ["linear"] * 4 + ["none"],
            "rate_n": [1, 12, 1, 12, 12],
            "rate_hz": [100.0, 100 / 12, 100.0, 100 / 12, 100 / 12],
            "status": ["success", "success", "success", "failed", "success"],
            "heldout_residual_rms": [np.nan, 0.004, np.nan, 0.008, 0.005],
            "elbow_err_mean_mm": [2.0, 3.0, 4.0, np.nan, 1.0],
            "wrist_err_mean_mm": [1.0, 1.0, 1.0, 1.0, 1.0],
            "variant": ["base"] * 5,
        }
    )
    rates = study_rates(errors)
    row = rates[(rates["objective"] == "min_torque_change") & (rates["rate_n"] == 12)].iloc[0]
    assert row["trials"] == 2 and row["success"] == 1
    assert row["heldout_residual_rms_mm_median"] == pytest.approx(6.0)
    assert row["elbow_err_mean_mm_n"] == 1 and row["elbow_err_mean_mm_median"] == 3.0
    reference = pd.DataFrame(
        {
            "source": ["ik", "ik"],
            "joint": ["elbow_flexion", "wrist_flexion"],
            "corr": [0.998, 0.5],
            "rms_deg": [12.0, 1.0],
            "offset_deg": [-11.9, 0.0],
            "rms_centred_deg": [0.7, 1.0],
        }
    )
    out = study_row(
        "a",
        "S1",
        {},
        table,
        table,
        {"status": "success"},
        errors[errors["trial"] == "a"],
        reference,
        ("min_torque_change", "linear", 1),
    )
    assert out["subject"] == "S1" and out["solves"] == 2 and out["solves_success"] == 2
    assert out["elbow_err_mean_mm"] == 2.0 and out["truth_solve"] == "min_torque_change/linear/n1"
    assert out["ref_elbow_corr"] == 0.998 and out["ref_joints"] == "elbow_flexion,wrist_flexion"


@pytest.mark.parametrize(
    ("entry", "field", "words"),
    [
        ({"thorax": {"IJ": "IJ", "right": "RSHO"}}, "trials.steering.thorax", "ISB's four landmarks"),
        ({"thorax": {"right": "RSHO"}}, "trials.steering.thorax", "or the acromions"),
        (
            {"reference": {"file": "a.csv", "columns": {"elbow_flexion": "e"}, "time": {"match": "v"}}},
            "trials.steering.reference.time",
            "{match: column, marker: label}",
        ),
        (
            {"reference": {"file": "a.csv", "columns": {"elbow_flexion": "e"}, "time": {"offset": 0.5}}},
            "trials.steering.reference.rate",
            "needs the file's rate",
        ),
        ({"window": "automatic"}, "trials.steering.window", "does not match"),
        ({"window": {"auto": {"span": "all"}}}, "trials.steering.window.auto.span", "is not one of"),
        (
            {"reference": {"file": "a.csv", "columns": {"elbow_flexon": "e"}, "time": "t"}},
            "trials.steering.reference.columns.elbow_flexon",
            "did you mean 'elbow_flexion'",
        ),
    ],
)
def test_the_angle_keys_are_checked_naming_the_field(entry, field, words) -> None:
    import copy

    from armocap.config import load_yaml, validate_config
    from workflow_util import ROOT

    config = load_yaml(ROOT / "config" / "config.yaml")
    config = copy.deepcopy(config)
    config["trials"]["steering"].update(entry)
    with pytest.raises(ConfigError) as err:
        validate_config(config, ROOT / "config" / "schema.yaml", file="config/config.yaml")
    assert err.value.field == field, str(err.value)
    assert words in str(err.value)


def test_window_auto_and_a_reference_validate() -> None:
    from armocap.config import load_yaml, validate_config
    from workflow_util import ROOT

    config = load_yaml(ROOT / "config" / "config.yaml")
    config["trials"]["steering"].update(
        window={"auto": {"marker": "RHand", "threshold": 0.05}},
        thorax={"right": ["RSHO1", "RSHO2"], "left": "LSHO", "sternum": "STRN"},
        reference={
            "file": "a.csv",
            "columns": {"elbow_flexion": "e"},
            "time": {"onset": "RHand", "threshold": 0.03},
        },
        export={"formats": ["mot", "trc"]},
        side="left",
        forward="+x",
    )
    validate_config(config, ROOT / "config" / "schema.yaml", file="config/config.yaml")
    assert config["trials"]["steering"]["window"] == {"auto": {"marker": "RHand", "threshold": 0.05}}


def test_a_study_without_truths_has_no_truth_errors() -> None:
    errors = pd.DataFrame(
        {
            "trial": ["a", "b"],
            "objective": ["min_torque_change"] * 2,
            "init": ["linear"] * 2,
            "rate_n": [12, 12],
            "rate_hz": [100 / 12] * 2,
            "status": ["success"] * 2,
            "heldout_residual_rms": [0.004, 0.006],
            "variant": ["base"] * 2,
        }
    )
    rates = study_rates(errors)
    assert rates["elbow_err_mean_mm_n"].tolist() == [0] and np.isnan(
        rates["elbow_err_mean_mm_median"].iloc[0]
    )
    table = pd.DataFrame({"hand_res": [0.001], "t": [0.0]})
    row = study_row(
        "a",
        "",
        {},
        table,
        table,
        {},
        errors[errors["trial"] == "a"],
        None,
        ("min_torque_change", "linear", 12),
    )
    assert np.isnan(row["elbow_err_mean_mm"]) and row["truth_solve"] == ""
