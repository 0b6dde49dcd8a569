"""The movement-onset detector, the lab-angles reader and the angle comparison, on synthetic data."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from armocap.analysis.reference import compare_angles
from armocap.errors import ConfigError, DataError
from armocap.io.reference import read_reference
from armocap.preprocess.onset import marker_speed, movement_window

RATE = 100.0


def bell_reach(n: int = 300, start: int = 80, stop: int = 200, distance: float = 0.4, t0: float = 2.0):
    """A minimum-jerk reach along x from frame ``start`` to ``stop`` (rest before and after)."""
    t = t0 + np.arange(n) / RATE
    s = np.clip((np.arange(n) - start) / (stop - start), 0.0, 1.0)
    x = distance * (10 * s**3 - 15 * s**4 + 6 * s**5)
    return t, np.column_stack([x, np.zeros(n), np.zeros(n)])


def expected_frames(t, pos, threshold=0.03):
    v = marker_speed(t, pos, smooth=None)
    above = np.flatnonzero(v >= threshold * np.nanmax(v))
    return int(above[0]), int(above[-1])


def test_onset_of_a_bell_shaped_reach_is_exact_to_one_frame() -> None:
    t, pos = bell_reach()
    onset, offset, record = movement_window(t, pos, smooth=None, marker="RFTP")
    # the analytic minimum-jerk speed crosses 3 % of its peak where s (1 - s) = sqrt(0.03) / 4: s = 0.0454, 0.9546 of the reach
    s = np.array([0.0454, 0.9546])
    analytic = 80 + s * 120
    assert abs(record["onset_frame"] - analytic[0]) <= 1 and abs(record["offset_frame"] - analytic[1]) <= 1
    assert (record["onset_frame"], record["offset_frame"]) == expected_frames(t, pos)
    assert onset == t[record["onset_frame"]] and offset == t[record["offset_frame"]]
    assert record["window_s"][0] == pytest.approx(onset - 2.0)
    assert record["n_frames"] == record["offset_frame"] - record["onset_frame"] + 1
    json.dumps(record)
    # the default 10 Hz low-pass moves it by at most one frame here
    _, _, smoothed = movement_window(t, pos)
    assert abs(smoothed["onset_frame"] - record["onset_frame"]) <= 1
    assert abs(smoothed["offset_frame"] - record["offset_frame"]) <= 1
    assert movement_window(t, pos)[2] == smoothed  # deterministic


def test_whole_span_keeps_a_pause_and_peak_span_takes_the_sub_movement() -> None:
    t, a = bell_reach(n=500, start=50, stop=150, distance=0.4)
    _, b = bell_reach(n=500, start=300, stop=400, distance=0.2)
    pos = a - b  # out, rest, half the way back
    whole = movement_window(t, pos, smooth=None)[2]
    peak = movement_window(t, pos, smooth=None, span="peak")[2]
    assert whole["onset_frame"] < 60 and whole["offset_frame"] > 390
    assert peak["onset_frame"] == whole["onset_frame"] and peak["offset_frame"] < 150


def test_gaps_are_tolerated() -> None:
    t, pos = bell_reach()
    clean = movement_window(t, pos, smooth=None)[2]
    holed = pos.copy()
    holed[120:130] = np.nan  # inside the movement
    holed[10:15] = np.nan  # in the rest
    record = movement_window(t, holed, smooth=10.0)[2]
    assert abs(record["onset_frame"] - clean["onset_frame"]) <= 1
    assert abs(record["offset_frame"] - clean["offset_frame"]) <= 1
    peak = movement_window(t, holed, smooth=None, span="peak")[2]
    assert (peak["onset_frame"], peak["offset_frame"]) == (clean["onset_frame"], clean["offset_frame"])
    # a gap right at the onset is noted
    at_onset = pos.copy()
    at_onset[clean["onset_frame"] - 4 : clean["onset_frame"]] = np.nan
    notes = movement_window(t, at_onset, smooth=None)[2]["notes"]
    assert notes and "gap" in notes[0]


def test_errors_name_trial_file_and_field() -> None:
    t, pos = bell_reach()
    with pytest.raises(DataError, match="missing in every frame") as info:
        movement_window(t, np.full_like(pos, np.nan), marker="RFTP", trial="drink", file="a.csv")
    assert (
        "trial 'drink'" in str(info.value) and "a.csv" in str(info.value) and "window.auto" in str(info.value)
    )
    with pytest.raises(DataError, match="never exceeds"):
        movement_window(t, np.zeros_like(pos) + 1e-5 * np.sin(np.arange(len(t)))[:, None])
    with pytest.raises(DataError, match="starts inside the movement"):
        movement_window(t[100:], pos[100:], smooth=None)
    with pytest.raises(DataError, match="threshold"):
        movement_window(t, pos, threshold=3.0)
    with pytest.raises(DataError, match="span"):
        movement_window(t, pos, span="all")


ANGLES = "Finger Velocity,elbow flexion-extension,wrist flexion-extension\n"


def write_angles(path, n: int, *, time: bool = False) -> np.ndarray:
    elbow = 90 + 10 * np.sin(np.arange(n) / 10)
    lines = [("t," if time else "") + ANGLES.strip()]
    for i in range(n):
        lines.append((f"{i / 50:.4f}," if time else "") + f"1.0,{elbow[i]:.6f},{i * 0.1:.6f}")
    path.write_text("\n".join(lines) + "\n")
    return elbow


COLUMNS = {"elbow_flexion": "elbow flexion-extension", "wrist_flexion": "wrist flexion-extension"}


def test_reference_time_modes(tmp_path) -> None:
    f = tmp_path / "trialangles.csv"
    elbow = write_angles(f, 40, time=True)
    by_column = read_reference(f, columns=COLUMNS, time="t")
    assert list(by_column.columns) == ["t", "elbow_flexion", "wrist_flexion"]
    assert by_column["t"].iloc[-1] == pytest.approx(39 / 50)
    np.testing.assert_allclose(by_column["elbow_flexion"], elbow, atol=1e-6)

    by_offset = read_reference(f, columns=COLUMNS, time={"offset": 1.5}, rate=100.0)
    assert by_offset["t"].iloc[0] == 1.5 and by_offset["t"].iloc[1] == pytest.approx(1.51)
    assert by_offset.attrs["reference"]["time_mode"] == "offset"

    t, pos = bell_reach()
    _, _, window = movement_window(t, pos, marker="RFTP")
    g = tmp_path / "onsetangles.csv"
    write_angles(g, window["n_frames"] + 2)
    by_onset = read_reference(
        g, columns=COLUMNS, time={"onset": "RFTP", "threshold": 0.03}, window=window, recording_rate=RATE
    )
    assert by_onset["t"].iloc[0] == window["onset_s"]
    assert by_onset["t"].iloc[-1] == pytest.approx(window["onset_s"] + (window["n_frames"] + 1) / RATE)
    assert by_onset.attrs["reference"]["rows_minus_frames"] == 2


def test_reference_errors(tmp_path) -> None:
    f = tmp_path / "a.csv"
    write_angles(f, 40)
    with pytest.raises(DataError, match="no column 'elbow'") as info:
        read_reference(f, columns={"elbow_flexion": "elbow"}, time={"offset": 0.0}, rate=100.0, trial="drink")
    assert "reference.columns.elbow_flexion" in str(info.value) and "a.csv" in str(info.value)
    with pytest.raises(ConfigError, match="not an armocap angle name"):
        read_reference(f, columns={"elbow": "elbow flexion-extension"}, time={"offset": 0.0}, rate=100.0)
    with pytest.raises(ConfigError, match="rate"):
        read_reference(f, columns=COLUMNS, time={"offset": 0.0})
    with pytest.raises(DataError, match="no column 't'"):
        read_reference(f, columns=COLUMNS, time="t")
    with pytest.raises(DataError, match="does not exist"):
        read_reference(tmp_path / "none.csv", columns=COLUMNS, time={"offset": 0.0}, rate=100.0)
    with pytest.raises(ConfigError, match="movement_window"):
        read_reference(f, columns=COLUMNS, time={"onset": "RFTP"}, rate=100.0)
    t, pos = bell_reach()
    window = movement_window(t, pos, marker="RFTP")[2]
    with pytest.raises(DataError, match=f"40 rows .* {window['n_frames']} frames") as info:
        read_reference(f, columns=COLUMNS, time={"onset": "RFTP"}, window=window, recording_rate=RATE)
    assert "reference.time.onset" in str(info.value)
    bad = tmp_path / "bad.csv"
    bad.write_text(ANGLES + "1.0,x,2.0\n")
    with pytest.raises(DataError, match="non-numeric"):
        read_reference(bad, columns=COLUMNS, time={"offset": 0.0}, rate=100.0)


def test_compare_known_offset_and_noise() -> None:
    rng = np.random.default_rng(1)
    t = np.arange(0, 5, 0.01)
    truth = 60 + 30 * np.sin(2 * np.pi * 0.4 * t)
    noise = rng.normal(0.0, 1.0, t.size)
    noise -= noise.mean()
    ours = pd.DataFrame({"t": t, "elbow_flexion_deg": truth, "wrist_flexion_deg": truth})
    t_ref = t[100:400:2] + 0.005  # inside ours, between its samples
    ref_elbow = 60 + 30 * np.sin(2 * np.pi * 0.4 * t_ref) + 5.0
    n = t_ref.size
    ref = pd.DataFrame(
        {"t": t_ref, "elbow_flexion": ref_elbow + noise[:n] - noise[:n].mean(), "shoulder_flexion": 0.0}
    )
    out = compare_angles(ours, ref).set_index("joint")
    assert list(out.index) == ["elbow_flexion"]  # shoulder_flexion: not in ours
    row = out.loc["elbow_flexion"]
    assert row["n"] == n
    assert row["offset_deg"] == pytest.approx(5.0, abs=0.02)  # linear interpolation error is small
    centred = noise[:n] - noise[:n].mean()
    assert row["rms_centred_deg"] == pytest.approx(np.sqrt(np.mean(centred**2)), rel=0.02)
    assert row["rms_deg"] == pytest.approx(np.sqrt(25 + np.mean(centred**2)), rel=0.01)
    assert row["corr"] == pytest.approx(np.corrcoef(ref_elbow, ref_elbow + centred)[0, 1], abs=1e-3)
    assert row["max_abs_deg"] == pytest.approx(np.max(np.abs(5 + centred)), abs=0.05)
    # only the overlap counts; ours' gaps are not bridged
    ours.loc[150:160, "elbow_flexion_deg"] = np.nan
    wide = pd.DataFrame({"t": np.arange(-1, 6, 0.05), "elbow_flexion": 1.0})
    assert compare_angles(ours, wide).set_index("joint").loc["elbow_flexion", "n"] < np.sum(
        (wide["t"] >= 0) & (wide["t"] <= t[-1])
    )
    pd.testing.assert_frame_equal(compare_angles(ours, ref), compare_angles(ours, ref))
