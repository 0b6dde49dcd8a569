"""Marker cleaning and soft-tissue statistics on recordings written by the tests."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from armocap import MODEL_MARKERS
from armocap.cleaning import CLEAN_COLUMNS, clean_trial, nan_runs
from armocap.config import CleaningSettings, LowpassSettings, TrialConfig
from armocap.errors import ArmocapError, DataError
from armocap.sta import MarkerPair, distance_series, distance_statistics
from armocap.writers import write_optitrack_csv

RATE = 100.0
LABELS = {"el_in": "EIn", "el_out": "EOut", "el_tip": "ETip", "wr_th": "WTh", "wr_pi": "WPi", "hand": "Hand"}
SHOULDER = ("S1", "S2", "S3")


def smooth_positions(n: int = 91) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Smooth, known trajectories (m): each label a different polynomial-trigonometric curve."""
    t = np.arange(n) / RATE
    pos = {}
    for i, label in enumerate([*LABELS.values(), *SHOULDER]):
        c = 0.1 * (i + 1)
        pos[label] = np.column_stack([c + 0.05 * np.sin(3 * t + i), 1.0 + 0.02 * t**2 * i, -0.3 + 0.04 * np.cos(2 * t)])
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
    )


def test_clean_table_contract_window_and_units(tmp_path) -> None:
    t, pos = smooth_positions()
    trial = make_trial(tmp_path, pos, t, hand_offset=(0.01, -0.02, 0.03))
    table, report = clean_trial(trial, CleaningSettings())
    assert tuple(table.columns) == CLEAN_COLUMNS
    assert len(table) == 50  # 0.20 .. 0.69 s, both ends included
    np.testing.assert_allclose(table["t"].to_numpy(), t[20:70], atol=1e-9)
    np.testing.assert_allclose(table[["el_tip_x", "el_tip_y", "el_tip_z"]].to_numpy(), pos["ETip"][20:70], atol=1e-6)
    np.testing.assert_allclose(
        table[["hand_x", "hand_y", "hand_z"]].to_numpy(), pos["Hand"][20:70] - [0.01, -0.02, 0.03], atol=1e-6
    )
    np.testing.assert_allclose(table[["shoulder_x", "shoulder_y", "shoulder_z"]].to_numpy(),
                               np.tile([0.2, 1.2, 0.05 / 3], (50, 1)), atol=1e-6)
    assert report.source_units == "mm" and report.gaps == []
    assert (table[[f"{m}_filled" for m in MODEL_MARKERS]].to_numpy() == 0).all()


@pytest.mark.parametrize(("method", "tol"), [("cubic", 2e-5), ("linear", 2e-4)])
def test_gaps_are_filled_flagged_and_close_to_the_truth(tmp_path, method: str, tol: float) -> None:
    t, pos = smooth_positions()
    truth = pos["ETip"].copy()
    pos["ETip"][40:45] = np.nan  # 5 samples inside the window
    pos["WPi"][19:22] = np.nan  # straddles the window's start: filled from samples outside it
    trial = make_trial(tmp_path, pos, t)
    table, report = clean_trial(trial, CleaningSettings(gap_fill=method, max_gap=0.05))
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
    table, report = clean_trial(make_trial(tmp_path, pos, t), CleaningSettings(gap_fill="none"))
    assert np.isnan(table["wr_th_x"].to_numpy()[10:13]).all()
    assert table["wr_th_filled"].sum() == 0
    assert report.gaps[0].action == "left open"


def test_gap_outside_window_is_ignored_even_if_long(tmp_path) -> None:
    t, pos = smooth_positions()
    pos["EIn"][75:90] = np.nan
    table, report = clean_trial(make_trial(tmp_path, pos, t), CleaningSettings(max_gap=0.05))
    assert np.isfinite(table["el_in_x"]).all()
    assert report.gaps[0].action == "outside window"


def test_gap_too_long_names_trial_file_marker_and_frames(tmp_path) -> None:
    t, pos = smooth_positions()
    pos["ETip"][30:45] = np.nan
    trial = make_trial(tmp_path, pos, t)
    with pytest.raises(DataError) as err:
        clean_trial(trial, CleaningSettings(max_gap=0.1))
    msg = str(err.value)
    assert "trial 't1'" in msg and "rec.csv" in msg and "markers.el_tip" in msg and "frames 30-44" in msg


def test_marker_missing_for_the_whole_window(tmp_path) -> None:
    t, pos = smooth_positions()
    pos["Hand"][15:75] = np.nan
    with pytest.raises(DataError, match="missing for the whole window") as err:
        clean_trial(make_trial(tmp_path, pos, t), CleaningSettings())
    assert err.value.field == "markers.hand"


def test_missing_label_lists_labels_and_closest_match(tmp_path) -> None:
    t, pos = smooth_positions()
    trial = make_trial(tmp_path, pos, t, markers={**LABELS, "el_tip": "ETipp"})
    with pytest.raises(DataError) as err:
        clean_trial(trial, CleaningSettings())
    msg = str(err.value)
    assert err.value.field == "markers.el_tip" and "'ETip'" in msg and "labels present" in msg and "WPi" in msg


@pytest.mark.parametrize("window", [(0.5, 1.5), (-0.2, 0.5)])
def test_window_outside_recording(tmp_path, window) -> None:
    t, pos = smooth_positions()
    with pytest.raises(ArmocapError) as err:
        clean_trial(make_trial(tmp_path, pos, t, window=window), CleaningSettings())
    assert err.value.field == "window" and "trial 't1'" in str(err.value) and "rec.csv" in str(err.value)


def test_lowpass_removes_high_frequency_and_keeps_phase(tmp_path) -> None:
    t, pos = smooth_positions()
    clean_sig = pos["WTh"].copy()
    pos["WTh"] = clean_sig + 0.002 * np.sin(2 * np.pi * 40 * t)[:, None]  # 40 Hz ripple, 2 mm
    settings = CleaningSettings(lowpass=LowpassSettings(enabled=True, cutoff_hz=8.0, order=4))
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
