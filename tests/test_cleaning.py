"""Marker cleaning and soft-tissue statistics on recordings written by the tests."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from armocap.config import CleaningSettings, LowpassSettings, TrialConfig, load_config
from armocap.errors import ArmocapError, DataError
from armocap.io.readers import read_recording
from armocap.io.tables import CLEAN_COLUMNS
from armocap.io.writers import write_optitrack_csv
from armocap.names import MODEL_MARKERS
from armocap.preprocess.cleaning import _lowpass, clean_trial, nan_runs
from armocap.preprocess.sta import MarkerPair, distance_series, distance_statistics

RATE = 100.0
LABELS = {"el_in": "EIn", "el_out": "EOut", "el_tip": "ETip", "wr_th": "WTh", "wr_pi": "WPi", "hand": "Hand"}
SHOULDER = ("S1", "S2", "S3")


def smooth_positions(n: int = 91) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Smooth, known trajectories (m): each label a different polynomial-trigonometric curve."""
    t = np.arange(n) / RATE
    pos = {}
    for i, label in enumerate([*LABELS.values(), *SHOULDER]):
        c = 0.1 * (i + 1)
        pos[label] = np.column_stack(
            [c + 0.05 * np.sin(3 * t + i), 1.0 + 0.02 * t**2 * i, -0.3 + 0.04 * np.cos(2 * t)]
        )
    for k, label in enumerate(SHOULDER):  # a fixed shoulder with a known centroid
        pos[label] = np.tile([0.2 + 0.03 * (k - 1), 1.2, 0.05 * (k == 2)], (n, 1))
    return t, pos


def make_trial(tmp_path, positions: dict[str, np.ndarray], t: np.ndarray, **kw) -> TrialConfig:
    path = tmp_path / "rec.csv"
    write_optitrack_csv(path, t, positions, units="mm", rate=RATE)
    return TrialConfig(
        name="t1",
        file=path,
        window=kw.get("window", (0.2, 0.69)),
        markers=kw.get("markers", LABELS),
        shoulder=SHOULDER,
        vertical="+y",
        height=1.76,
        mass=75.0,
        hand_offset=kw.get("hand_offset", (0.0, 0.0, 0.0)),
        shoulder_max_motion=0.05,
    )


def test_clean_table_contract_window_and_units(tmp_path) -> None:
    t, pos = smooth_positions()
    trial = make_trial(tmp_path, pos, t, hand_offset=(0.01, -0.02, 0.03))
    table, report = clean_trial(trial, CleaningSettings.default())
    assert tuple(table.columns) == CLEAN_COLUMNS
    assert len(table) == 50  # 0.20 .. 0.69 s, both ends included
    np.testing.assert_allclose(table["t"].to_numpy(), t[20:70], atol=1e-9)
    np.testing.assert_allclose(
        table[["el_tip_x", "el_tip_y", "el_tip_z"]].to_numpy(), pos["ETip"][20:70], atol=1e-6
    )
    np.testing.assert_allclose(
        table[["hand_x", "hand_y", "hand_z"]].to_numpy(), pos["Hand"][20:70] - [0.01, -0.02, 0.03], atol=1e-6
    )
    np.testing.assert_allclose(
        table[["shoulder_x", "shoulder_y", "shoulder_z"]].to_numpy(),
        np.tile([0.2, 1.2, 0.05 / 3], (50, 1)),
        atol=1e-6,
    )
    assert report.source_units == "mm" and report.gaps == []
    assert (table[[f"{m}_filled" for m in MODEL_MARKERS]].to_numpy() == 0).all()


@pytest.mark.parametrize(("method", "tol"), [("cubic", 2e-5), ("linear", 2e-4)])
def test_gaps_are_filled_flagged_and_close_to_the_truth(tmp_path, method: str, tol: float) -> None:
    t, pos = smooth_positions()
    truth = pos["ETip"].copy()
    pos["ETip"][40:45] = np.nan  # 5 samples inside the window
    pos["WPi"][19:22] = np.nan  # straddles the window's start: filled from samples outside it
    trial = make_trial(tmp_path, pos, t)
    table, report = clean_trial(trial, CleaningSettings.default(gap_fill=method, max_gap=0.05))
    filled = table["el_tip_filled"].to_numpy()
    assert filled.sum() == 5 and filled[20:25].all()
    assert table["wr_pi_filled"].to_numpy()[:2].sum() == 2
    err = np.abs(table[["el_tip_x", "el_tip_y", "el_tip_z"]].to_numpy() - truth[20:70]).max()
    assert err < tol, err
    actions = {(g.marker, g.first_frame, g.last_frame): g.action for g in report.gaps}
    assert actions[("el_tip", 40, 44)] == f"filled ({method})"
    assert actions[("wr_pi", 19, 21)] == f"filled ({method})"


def test_gap_left_open_when_asked(tmp_path) -> None:
    t, pos = smooth_positions()
    pos["WTh"][30:33] = np.nan
    table, report = clean_trial(make_trial(tmp_path, pos, t), CleaningSettings.default(gap_fill="none"))
    assert np.isnan(table["wr_th_x"].to_numpy()[10:13]).all()
    assert table["wr_th_filled"].sum() == 0
    assert report.gaps[0].action == "left open"


def test_gap_outside_window_is_ignored_even_if_long(tmp_path) -> None:
    t, pos = smooth_positions()
    pos["EIn"][75:90] = np.nan
    table, report = clean_trial(make_trial(tmp_path, pos, t), CleaningSettings.default(max_gap=0.05))
    assert np.isfinite(table["el_in_x"]).all()
    assert report.gaps[0].action == "outside window"


def test_gap_too_long_names_trial_file_marker_and_frames(tmp_path) -> None:
    t, pos = smooth_positions()
    pos["ETip"][30:45] = np.nan
    trial = make_trial(tmp_path, pos, t)
    with pytest.raises(DataError) as err:
        clean_trial(trial, CleaningSettings.default(max_gap=0.1))
    msg = str(err.value)
    assert "trial 't1'" in msg and "rec.csv" in msg and "markers.el_tip" in msg and "frames 30-44" in msg


def test_marker_missing_for_the_whole_window(tmp_path) -> None:
    t, pos = smooth_positions()
    pos["Hand"][15:75] = np.nan
    with pytest.raises(DataError, match="missing for the whole window") as err:
        clean_trial(make_trial(tmp_path, pos, t), CleaningSettings.default())
    assert err.value.field == "markers.hand"


def test_missing_label_lists_labels_and_closest_match(tmp_path) -> None:
    t, pos = smooth_positions()
    trial = make_trial(tmp_path, pos, t, markers={**LABELS, "el_tip": "ETipp"})
    with pytest.raises(DataError) as err:
        clean_trial(trial, CleaningSettings.default())
    msg = str(err.value)
    assert (
        err.value.field == "markers.el_tip" and "'ETip'" in msg and "labels present" in msg and "WPi" in msg
    )


@pytest.mark.parametrize("window", [(0.5, 1.5), (-0.2, 0.5)])
def test_window_outside_recording(tmp_path, window) -> None:
    t, pos = smooth_positions()
    with pytest.raises(ArmocapError) as err:
        clean_trial(make_trial(tmp_path, pos, t, window=window), CleaningSettings.default())
    assert err.value.field == "window" and "trial 't1'" in str(err.value) and "rec.csv" in str(err.value)


def test_lowpass_removes_high_frequency_and_keeps_phase(tmp_path) -> None:
    t, pos = smooth_positions()
    clean_sig = pos["WTh"].copy()
    pos["WTh"] = clean_sig + 0.002 * np.sin(2 * np.pi * 40 * t)[:, None]  # 40 Hz ripple, 2 mm
    settings = CleaningSettings.default(lowpass=LowpassSettings(enabled=True, cutoff_hz=8.0, order=4))
    table, report = clean_trial(make_trial(tmp_path, pos, t), settings)
    err = np.abs(table[["wr_th_x", "wr_th_y", "wr_th_z"]].to_numpy() - clean_sig[20:70]).max()
    assert err < 2e-4, err  # ripple attenuated more than tenfold, no lag on the smooth part
    assert "Butterworth" in report.lowpass


def test_nan_runs() -> None:
    assert nan_runs(np.array([0, 1, 1, 0, 1], bool)) == [(1, 2), (4, 4)]
    assert nan_runs(np.zeros(3, bool)) == []


def test_sta_statistics_of_a_rigid_and_a_sliding_pair() -> None:
    n = 200
    t = np.arange(n) / RATE
    a = np.column_stack([np.sin(t), np.cos(t), t])
    df = pd.DataFrame({"t": t})
    offsets = {"el_in": np.zeros(3), "el_out": np.array([0.09, 0, 0])}
    for m, off in offsets.items():
        for i, ax in enumerate("xyz"):
            df[f"{m}_{ax}"] = a[:, i] + off[i]
    slide = 0.01 * t / t[-1]  # grows linearly to 10 mm
    for i, ax in enumerate("xyz"):
        df[f"el_tip_{ax}"] = a[:, i] + (0.26 + slide if i == 0 else 0.0)
    for m in ("el_in", "el_out", "el_tip"):
        df[f"{m}_filled"] = 0
    df.loc[5:9, "el_tip_filled"] = 1
    pairs = [MarkerPair("el_in", "el_out", "epicondyles"), MarkerPair("el_in", "el_tip", "tip")]
    series = distance_series(df, pairs)
    stats = distance_statistics(series, pairs).set_index("pair")
    assert stats.loc["el_in-el_out", "mean_m"] == pytest.approx(0.09, abs=1e-12)
    assert stats.loc["el_in-el_out", "std_m"] < 1e-12
    assert stats.loc["el_in-el_tip", "n_frames"] == n - 5
    assert stats.loc["el_in-el_tip", "range_m"] == pytest.approx(0.01, abs=1e-12)  # the slide, end to end
    assert stats.loc["el_in-el_out", "paper_mean_m"] == 0.09


# ---------------------------------------------------------------------------------------------
# The shipped trial: labels, marker swaps, time stamps
# ---------------------------------------------------------------------------------------------

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "data" / "raw" / "steering_quarter_turn.csv"


def shipped_trial(path: Path = SHIPPED, **changes) -> TrialConfig:
    config = load_config(ROOT / "config" / "config.yaml")
    entry = {**config["trials"]["steering"], "file": str(path), "format": None}
    entry["markers"] = {**entry["markers"], **changes.pop("markers", {})}
    entry.update(changes)
    return TrialConfig.from_dict("steering", entry, root=ROOT)


def shipped_settings() -> CleaningSettings:
    config = load_config(ROOT / "config" / "config.yaml")
    return CleaningSettings.from_dict(config["cleaning"])


def shipped_positions() -> tuple[np.ndarray, dict[str, np.ndarray]]:
    recording = read_recording(SHIPPED)
    return recording.times(), {lab: recording.positions([lab])[:, 0] for lab in recording.labels}


def test_shipped_trial_does_not_trip_the_swap_check() -> None:
    """Soft-tissue artefact up to 12 mm, noise 0.3 mm, 100 Hz: far below the defaults."""
    settings = shipped_settings()
    assert settings.swap_jump == 0.2 and settings.swap_turn == 135.0
    _, report = clean_trial(shipped_trial(), settings)
    check = report.swap_check
    assert set(check) >= {"el_in-el_out", "el_tip-wr_th", "el_tip-wr_pi", "wr_th-wr_pi"}
    assert len(check) == 4 + 3  # and the three pairs of shoulder labels
    jumps = [v["max_distance_jump_m"] for v in check.values()]
    relative = [v["max_relative_jump"] for v in check.values()]
    turns = [v["max_turn_deg"] for v in check.values()]
    # measured 2.11 mm = 2.1 % of the styloid distance and 3.6 degrees per sample: a margin of
    # 9 and 37 to the thresholds
    assert max(jumps) < 0.0025 and max(relative) < 0.025 and max(turns) < 4.0, check


def swapped_file(tmp_path: Path, a: str, b: str, frames: slice) -> Path:
    """The shipped recording with labels a and b exchanging places over ``frames``."""
    t, positions = shipped_positions()
    positions[a], positions[b] = positions[a].copy(), positions[b].copy()
    positions[a][frames], positions[b][frames] = positions[b][frames].copy(), positions[a][frames].copy()
    path = tmp_path / "swapped.csv"
    write_optitrack_csv(path, t, positions, units="mm", rate=100.0)
    return path


def test_swap_within_a_pair_reverses_it_and_is_reported(tmp_path) -> None:
    """The epicondyles exchange labels from frame 40 to 54: their distance stays, their
    direction reverses."""
    path = swapped_file(tmp_path, "RElbowIn", "RElbowOut", slice(40, 55))
    with pytest.raises(DataError) as err:
        clean_trial(shipped_trial(path), shipped_settings())
    msg = str(err.value)
    assert err.value.field == "markers.el_in, markers.el_out" and err.value.trial == "steering"
    assert "swapped.csv" in msg and "marker swap suspected at frames 39-40" in msg
    assert "'RElbowIn'" in msg and "'RElbowOut'" in msg and "turns by" in msg
    assert "further swap signs at frames 54-55" in msg  # and back
    # the two largest displacements of that step are the swapped markers (9 cm each)
    assert (
        "largest displacements in that step are el_out ('RElbowOut')" in msg
        or "largest displacements in that step are el_in ('RElbowIn')" in msg
    )


def test_swap_across_segments_makes_distances_jump(tmp_path) -> None:
    path = swapped_file(tmp_path, "RElbowOut", "RWristThumb", slice(45, 91))
    with pytest.raises(DataError) as err:
        clean_trial(shipped_trial(path), shipped_settings())
    msg = str(err.value)
    assert "marker swap suspected at frames 44-45" in msg and "jumps from" in msg
    assert err.value.field == "markers.el_in, markers.el_out"
    assert "further swap signs at frames 43-48" in msg  # el_tip-wr_th, across the gap of el_tip
    for label in ("RElbowOut", "RWristThumb"):  # the two markers that moved most
        assert f"('{label}')" in msg.split("largest displacements")[1]


def test_swap_check_can_be_turned_off_and_its_threshold_is_the_config_key(tmp_path) -> None:
    path = swapped_file(tmp_path, "RElbowOut", "RWristThumb", slice(45, 91))
    # without the swap check, the outlier check still sees each label jump and stay: refused
    with pytest.raises(
        DataError, match=r"el_out \('RElbowOut'\) jumps 265 mm between frames 44 and 45"
    ) as err:
        clean_trial(shipped_trial(path), CleaningSettings.default(swap_jump=None))
    assert err.value.field == "markers.el_out"
    unchecked = CleaningSettings.default(swap_jump=None)
    unchecked = dataclasses.replace(
        unchecked, outliers=dataclasses.replace(unchecked.outliers, enabled=False)
    )
    table, report = clean_trial(shipped_trial(path), unchecked)
    assert len(table) == 50
    assert report.swap_check["el_in-el_out"]["max_distance_jump_m"] > 0.1
    assert report.swap_check["el_in-el_out"]["max_relative_jump"] > 1.0
    # a threshold just below the shipped trial's largest jump (1.64 % per sample) trips it
    with pytest.raises(DataError, match=r"cleaning\.swap_jump = 1\.5 %"):
        clean_trial(shipped_trial(), CleaningSettings.default(swap_jump=0.015))


def test_swap_check_does_not_depend_on_the_length_unit(tmp_path) -> None:
    """Millimetres declared as metres must reach personalisation, which names the unit."""
    t, positions = shipped_positions()
    path = tmp_path / "mm_as_m.csv"
    write_optitrack_csv(path, t, {k: 1000 * v for k, v in positions.items()}, units="m", rate=100.0)
    table, report = clean_trial(shipped_trial(path), shipped_settings())
    reference, expected = clean_trial(shipped_trial(), shipped_settings())
    for pair, values in report.swap_check.items():
        assert values["max_relative_jump"] == pytest.approx(
            expected.swap_check[pair]["max_relative_jump"], rel=1e-3
        )
    assert table["el_in_x"].iloc[0] == pytest.approx(1000 * reference["el_in_x"].iloc[0])


def test_label_behind_a_subject_prefix_is_matched_and_reported(tmp_path) -> None:
    t, positions = shipped_positions()
    prefixed = {
        f"Subj01:{label}" if not label.startswith(("Shoulder", "Hand")) else label: x
        for label, x in positions.items()
    }
    path = tmp_path / "prefixed.csv"
    write_optitrack_csv(path, t, prefixed, rate=100.0)
    table, report = clean_trial(shipped_trial(path), shipped_settings())
    assert report.labels["el_in"] == "Subj01:RElbowIn" and report.labels["hand"] == "Hand"
    assert (
        "labels matched behind the prefix 'Subj01:': RElbowIn, RElbowOut, RElbowTip, "
        "RWristThumb, RWristPinky" in report.notes
    )
    reference, _ = clean_trial(shipped_trial(), shipped_settings())
    pd.testing.assert_frame_equal(table, reference)


def test_two_subjects_make_a_label_ambiguous(tmp_path) -> None:
    t, positions = shipped_positions()
    two = dict(positions)
    for label in ("RElbowIn", "RElbowOut"):
        x = two.pop(label)
        two[f"SubjA:{label}"], two[f"SubjB:{label}"] = x, x + 0.5
    path = tmp_path / "two.csv"
    write_optitrack_csv(path, t, two, rate=100.0)
    with pytest.raises(DataError) as err:
        clean_trial(shipped_trial(path), shipped_settings())
    msg = str(err.value)
    assert err.value.field == "markers.el_in" and "two.csv" in msg and "trial 'steering'" in msg
    assert "label 'RElbowIn' is ambiguous" in msg
    assert "'SubjA:RElbowIn' and 'SubjB:RElbowIn'" in msg and "write the full label" in msg
    # the full label resolves it
    table, report = clean_trial(
        shipped_trial(path, markers={"el_in": "SubjA:RElbowIn", "el_out": "SubjA:RElbowOut"}),
        shipped_settings(),
    )
    assert report.labels["el_out"] == "SubjA:RElbowOut" and len(table) == 50


def test_rigid_body_marker_names_are_ambiguous_without_their_body() -> None:
    """The shipped file has Shoulder:Marker1 and Hand:Marker1."""
    with pytest.raises(DataError, match="'Shoulder:Marker1' and 'Hand:Marker1'") as err:
        clean_trial(shipped_trial(shoulder=["Marker1", "Shoulder:Marker2"]), shipped_settings())
    assert err.value.field == "shoulder"


def test_two_model_markers_on_one_label_are_refused() -> None:
    with pytest.raises(DataError, match="already el_in") as err:
        clean_trial(shipped_trial(markers={"el_out": "RElbowIn"}), shipped_settings())
    assert err.value.field == "markers.el_out"


def test_dropped_frame_inside_the_window_is_refused_outside_it_is_kept(tmp_path) -> None:
    t, positions = shipped_positions()
    keep = np.ones(len(t), bool)
    keep[[10, 50]] = False  # frame 50 is inside the window 0.20-0.69 s, frame 10 before it
    path = tmp_path / "dropped.csv"
    write_optitrack_csv(path, t[keep], {k: v[keep] for k, v in positions.items()}, rate=100.0)
    with pytest.raises(DataError) as err:
        clean_trial(shipped_trial(path), shipped_settings())
    msg = str(err.value)
    assert err.value.field == "Time (Seconds)" and "dropped.csv" in msg
    assert "step by 20 ms" in msg and "dropped or doubled frame" in msg
    keep[50] = True
    write_optitrack_csv(path, t[keep], {k: v[keep] for k, v in positions.items()}, rate=100.0)
    table, _ = clean_trial(shipped_trial(path, window=[0.19, 0.68]), shipped_settings())
    np.testing.assert_allclose(np.diff(table["t"]), 0.01, atol=1e-12)


def test_time_stamps_rounded_at_120_hz_are_regularised(tmp_path) -> None:
    """Motive writes 6 decimals: at 120 Hz the steps alternate 8.333 and 8.334 ms, which the
    solvers' equal-spacing check (1e-6 s) would refuse."""
    t, pos = smooth_positions(n=120)
    t = np.round(np.arange(120) / 120.0, 6)
    path = tmp_path / "r120.csv"
    write_optitrack_csv(path, t, pos, units="mm", rate=120.0)
    trial = TrialConfig(
        name="t1",
        file=path,
        window=(0.2, 0.69),
        markers=LABELS,
        shoulder=SHOULDER,
        vertical="+y",
        height=1.76,
        mass=75.0,
        hand_offset=(0.0, 0.0, 0.0),
        shoulder_max_motion=0.05,
    )
    table, report = clean_trial(trial, CleaningSettings.default())
    steps = np.diff(table["t"].to_numpy())
    assert np.abs(steps - 1 / 120).max() < 1e-12
    assert table["t"].iloc[0] == pytest.approx(0.2, abs=1e-6)
    assert any("regularised" in note for note in report.notes)


# ---------------------------------------------------------------------------------------------
# The low-pass filter itself
# ---------------------------------------------------------------------------------------------


def sine_gain(y: np.ndarray, t: np.ndarray, frequency: float) -> float:
    """Amplitude of the ``frequency`` (Hz) sine in y (n,), by least squares with an offset."""
    basis = np.column_stack(
        [np.sin(2 * np.pi * frequency * t), np.cos(2 * np.pi * frequency * t), np.ones_like(t)]
    )
    s, c, _ = np.linalg.lstsq(basis, y, rcond=None)[0]
    return float(np.hypot(s, c))


@pytest.mark.parametrize("order", [2, 4])
def test_lowpass_gain_is_the_squared_butterworth_response(order: int) -> None:
    """4 s of sines at 100 Hz through the 6 Hz filter, away from the ends (1 s each side): the
    gain is |H|^2 of one Butterworth pass, 1 / (1 + (tan(pi f / fs) / tan(pi fc / fs))^(2 order)),
    to 0.1 % (so 1/2 at the cut-off: -3 dB per pass, applied twice); 1 Hz passes within 1e-4 of
    its amplitude with no lag; 35 Hz is attenuated at least 10^4-fold."""
    rate, cutoff = 100.0, 6.0
    t = np.arange(400) / rate
    inner = slice(100, 300)
    for frequency in (1.0, 3.0, 6.0, 10.0, 20.0):
        ratio = np.tan(np.pi * frequency / rate) / np.tan(np.pi * cutoff / rate)
        x = np.column_stack([np.sin(2 * np.pi * frequency * t + p) + 0.3 * p for p in (0.0, 1.0, 2.0)])
        y, skipped = _lowpass(x, rate, cutoff, order)
        assert skipped == 0
        for axis in range(3):
            gain = sine_gain(y[inner, axis], t[inner], frequency)
            assert gain == pytest.approx(1 / (1 + ratio ** (2 * order)), rel=1e-3), (frequency, axis)
        if frequency == 1.0:
            assert np.abs(y[inner] - x[inner]).max() < 1e-4 * (1 if order == 4 else 10)
    fast = 0.01 * np.sin(2 * np.pi * 35.0 * t)[:, None] * np.ones(3)
    y, _ = _lowpass(fast, rate, cutoff, order)
    assert np.abs(y[inner]).max() < 0.01 * 1e-4


def test_lowpass_filters_each_valid_run_as_sosfiltfilt_does() -> None:
    """Runs separated by missing rows are filtered apart, each exactly as a direct
    ``sosfiltfilt`` of ``butter(order, cutoff, fs=rate, output='sos')`` with its default odd
    padding; missing rows stay NaN; a run of 3 (order + 1) samples or fewer is left unfiltered
    and counted."""
    from scipy.signal import butter, sosfiltfilt

    rate, cutoff, order = 100.0, 6.0, 4
    rng = np.random.default_rng(7)
    x = np.cumsum(rng.normal(scale=1e-3, size=(120, 3)), axis=0) + [0.2, 1.1, -0.3]
    x[40:45] = np.nan  # runs 0-39 and 45-89
    x[90] = np.nan  # then 91-104 (14 samples: too short for the 15-sample padding)
    x[105] = np.nan  # then 106-119 (14 samples)
    y, skipped = _lowpass(x, rate, cutoff, order)
    sos = butter(order, cutoff, fs=rate, output="sos")
    np.testing.assert_array_equal(np.isnan(y), np.isnan(x))
    for first, last in [(0, 39), (45, 89)]:
        np.testing.assert_array_equal(y[first : last + 1], sosfiltfilt(sos, x[first : last + 1], axis=0))
        assert np.abs(y[first : last + 1] - x[first : last + 1]).max() > 1e-5  # it did filter
    np.testing.assert_array_equal(y[91:], x[91:])
    assert skipped == 2
    x[105] = x[104]  # one run 91-119 of 29 samples: filtered now
    y, skipped = _lowpass(x, rate, cutoff, order)
    assert skipped == 0
    np.testing.assert_array_equal(y[91:], sosfiltfilt(sos, x[91:], axis=0))


def test_lowpass_of_the_shipped_trial_agrees_with_the_transfer_function_form() -> None:
    """Every label of the shipped trial (two with gaps: two runs each) through the 6 Hz, order 4
    filter: the second-order sections give, run by run, what ``filtfilt`` of the same filter's
    (b, a) gives, to 1e-12 m (round-off; measured 7e-14 m). Cleaned with the low-pass on, the
    markers move by more than 1e-5 m and less than 2 mm (measured 1.0 mm)."""
    from scipy.signal import butter, filtfilt

    recording = read_recording(SHIPPED)
    rate = recording.rate
    b, a = butter(4, 6.0 / (rate / 2))
    runs_seen = 0
    for label in recording.labels:
        x = recording.positions([label])[:, 0]
        y, skipped = _lowpass(x, rate, 6.0, 4)
        assert skipped == 0
        np.testing.assert_array_equal(np.isnan(y), np.isnan(x))
        for first, last in nan_runs(~np.isnan(x).any(axis=1)):
            want = filtfilt(b, a, x[first : last + 1], axis=0)
            np.testing.assert_allclose(y[first : last + 1], want, rtol=0, atol=1e-12)
            runs_seen += 1
    assert runs_seen == len(recording.labels) + 2

    on = dataclasses.replace(
        shipped_settings(), lowpass=LowpassSettings(enabled=True, cutoff_hz=6.0, order=4)
    )
    filtered, report = clean_trial(shipped_trial(), on)
    raw, _ = clean_trial(shipped_trial(), shipped_settings())
    assert "order 4" in report.lowpass and "6 Hz" in report.lowpass
    columns = [f"{m}_{ax}" for m in MODEL_MARKERS for ax in "xyz"]
    moved = np.abs(filtered[columns].to_numpy() - raw[columns].to_numpy()).max()
    assert 1e-5 < moved < 2e-3, moved
