"""Outliers in time (armocap.preprocess.outliers): spikes become gaps, steps are left for the
swap check and refused beyond the speed cap, and no real recording loses a sample.

The real recordings are read in place from ``../shared/realdata``: where ``CI`` is set a missing
file fails the test, elsewhere it skips.
"""

from __future__ import annotations

import json
import logging
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from armocap.config import CleaningSettings
from armocap.errors import DataError
from armocap.io.readers import read_recording
from armocap.io.writers import write_optitrack_csv
from armocap.preprocess.cleaning import clean_trial
from armocap.preprocess.outliers import accelerations, check_series
from test_cleaning import shipped_positions, shipped_settings, shipped_trial
from workflow_util import REALDATA, real_recordings

SETTINGS = CleaningSettings.default().outliers


def glitched(tmp_path: Path, label: str, frames, offset) -> Path:
    """The shipped recording with ``offset`` (m, a 3-vector) added to ``label`` at ``frames``."""
    t, positions = shipped_positions()
    positions[label] = positions[label].copy()
    positions[label][frames] += np.asarray(offset, dtype=float)
    path = tmp_path / "glitched.csv"
    write_optitrack_csv(path, t, positions, units="mm", rate=100.0)
    return path


def test_a_3_m_glitch_of_the_hand_is_a_filled_gap_named_in_the_log_and_cleaning_json(
    tmp_path, caplog
) -> None:
    """The probe's case: hand x + 3000 mm at frame 45 of the shipped trial (the hand is in no
    swap-check pair). It is removed, filled from its neighbours, and named."""
    path = glitched(tmp_path, "Hand", 45, [3.0, 0.0, 0.0])
    with caplog.at_level(logging.WARNING, logger="armocap"):
        table, report = clean_trial(shipped_trial(path), shipped_settings())
    reference, _ = clean_trial(shipped_trial(), shipped_settings())
    assert [(o["marker"], o["frame"], o["in_window"]) for o in report.outliers] == [("hand", 45, True)]
    assert report.outliers[0]["acceleration_m_s2"] > 50_000  # 2 x 3 m x (100 Hz)^2
    assert report.outliers[0]["bound_m_s2"] == pytest.approx(500.0)  # the floor: the series is smooth
    row = 45 - 20  # the window starts at frame 20 (0.20 s)
    assert table["hand_filled"].iloc[row] == 1 and table["hand_filled"].sum() == 1
    error = np.linalg.norm(table.loc[row, ["hand_x", "hand_y", "hand_z"]].to_numpy(float)
                           - reference.loc[row, ["hand_x", "hand_y", "hand_z"]].to_numpy(float))  # fmt: skip
    assert error < 1e-3  # the cubic fill of one sample of a smooth path: within 1 mm
    others = table.drop(index=row)
    assert np.array_equal(others.to_numpy(), reference.drop(index=row).to_numpy())
    record = json.loads(json.dumps(report.to_dict()))
    assert record["outliers"][0]["marker"] == "hand" and record["outlier_check"]["hand"]["n_removed"] == 1
    assert any("outlier" in line and "frame 45" in line for line in report.lines())
    warned = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert any("hand ('Hand') at frame 45" in m and "outlier in time" in m for m in warned)


@pytest.mark.parametrize(
    ("label", "frame", "offset", "marker"),
    [
        ("RElbowTip", 60, [3.0, 0, 0], "el_tip"),  # on the swap-check pairs: a spike, not a swap
        ("RWristThumb", 45, [0, 0.03, 0], "wr_th"),  # 30 mm, 600 m/s^2 against the floor of 500
        ("Hand", 0, [0, 0, 0.5], "hand"),  # the recording's first sample
        ("Hand", 90, [0, 0.5, 0], "hand"),  # its last
        ("Shoulder:Marker1", 60, [0.3, 0, 0], "shoulder[0]"),  # a shoulder label
    ],
)
def test_spikes_anywhere_become_gaps(tmp_path, label, frame, offset, marker) -> None:
    table, report = clean_trial(shipped_trial(glitched(tmp_path, label, frame, offset)), shipped_settings())
    assert [(o["marker"], o["frame"]) for o in report.outliers] == [(marker, frame)]
    assert len(table) == 50


def test_a_three_sample_spike_is_one_gap_and_a_longer_run_is_a_step(tmp_path) -> None:
    _, report = clean_trial(shipped_trial(glitched(tmp_path, "Hand", slice(50, 53), [0.4, 0, 0])),
                            shipped_settings())  # fmt: skip
    assert sorted(o["frame"] for o in report.outliers) == [50, 51, 52]
    # four samples off (max_run 3) are not a spike: at 40 m/s out and back, below the speed cap,
    # but beyond the bound where no spike explains it: refused, naming the marker and max_run
    with pytest.raises(DataError) as err:
        clean_trial(shipped_trial(glitched(tmp_path, "Hand", slice(50, 54), [0.4, 0, 0])), shipped_settings())
    assert err.value.field == "markers.hand"
    assert "hand ('Hand') jumps 408 mm between frames 53 and 54" in str(err.value)  # back, as it moves
    assert "no spike of at most cleaning.outliers.max_run = 3 samples explains it" in str(err.value)
    # ... until max_run allows it
    settings = replace(shipped_settings(), outliers=replace(SETTINGS, max_run=4))
    _, report = clean_trial(shipped_trial(glitched(tmp_path, "Hand", slice(50, 54), [0.4, 0, 0])), settings)
    assert sorted(o["frame"] for o in report.outliers) == [50, 51, 52, 53]


def test_a_jump_that_stays_is_refused_naming_the_marker_and_the_cap(tmp_path) -> None:
    """The hand's label given to another blob 1 m away from frame 50 on: a step, not a spike."""
    path = glitched(tmp_path, "Hand", slice(50, None), [1.0, 0, 0])
    with pytest.raises(DataError) as err:
        clean_trial(shipped_trial(path), shipped_settings())
    msg = str(err.value)
    assert err.value.field == "markers.hand" and err.value.trial == "steering" and "glitched.csv" in msg
    assert "between frames 49 and 50" in msg and "cleaning.outliers.max_speed = 50 m/s" in msg
    assert re.search(r"moves 99\d mm", msg)  # 1 m less the hand's own motion in that sample


def test_a_swap_is_still_a_swap(tmp_path) -> None:
    """Two labels exchanged over frames 40-54 are two steps of each marker, not spikes: the swap
    check, after the outliers, names them (as test_cleaning asserts in full)."""
    t, positions = shipped_positions()
    a, b = positions["RElbowIn"].copy(), positions["RElbowOut"].copy()
    positions["RElbowIn"][40:55], positions["RElbowOut"][40:55] = b[40:55], a[40:55]
    path = tmp_path / "swapped.csv"
    write_optitrack_csv(path, t, positions, units="mm", rate=100.0)
    with pytest.raises(DataError, match="marker swap suspected at frames 39-40"):
        clean_trial(shipped_trial(path), shipped_settings())


def test_the_check_can_be_turned_off(tmp_path) -> None:
    settings = replace(shipped_settings(), outliers=replace(SETTINGS, enabled=False))
    table, report = clean_trial(shipped_trial(glitched(tmp_path, "Hand", 45, [3.0, 0, 0])), settings)
    assert report.outliers == [] and report.outlier_check == {}
    assert table["hand_x"].iloc[25] > 2.0  # the glitch went through, as before the check existed


def test_a_wrong_length_unit_is_left_to_the_personalisation(tmp_path) -> None:
    """Millimetres read as metres make every speed 1000 times: no outlier, no speed refusal."""
    t, positions = shipped_positions()
    path = tmp_path / "mm_as_m.csv"
    write_optitrack_csv(path, t, {k: 1000 * v for k, v in positions.items()}, units="m", rate=100.0)
    _, report = clean_trial(shipped_trial(path), shipped_settings())
    assert report.outliers == []


def smooth_path(n: int, rate: float, seed: int, noise: float) -> np.ndarray:
    """A reaching-like path (m): a few sines of 0.3-1.5 Hz and 0.1-0.3 m, plus white noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    x = np.zeros((n, 3))
    for axis in range(3):
        for _ in range(3):
            f, amp, phase = rng.uniform(0.3, 1.5), rng.uniform(0.1, 0.3), rng.uniform(0, 2 * np.pi)
            x[:, axis] += amp * np.sin(2 * np.pi * f * t + phase)
    return x + rng.normal(0.0, noise, x.shape)


@pytest.mark.parametrize("seed", range(6))
def test_spikes_are_found_exactly_and_nothing_else(seed) -> None:
    """Random spikes of 60-300 mm (at least 1200 m/s^2 less the motion's, against a bound of about 700) at 100 Hz on a smooth path with 0.5 mm noise: each found at its
    frame, no other sample removed; the same path with a step keeps every sample."""
    rng = np.random.default_rng(100 + seed)
    x = smooth_path(2000, 100.0, seed, 5e-4)
    assert check_series(x, 100.0, SETTINGS).removed == ()
    frames = np.sort(rng.choice(np.arange(5, 1995, 10), size=8, replace=False))
    spiked = x.copy()
    for f in frames:
        direction = rng.normal(size=3)
        spiked[f] += rng.uniform(0.06, 0.3) * direction / np.linalg.norm(direction)
    check = check_series(spiked, 100.0, SETTINGS)
    assert check.removed == tuple(int(f) for f in frames)
    assert check.max_acceleration < check.bound
    stepped = x.copy()
    stepped[1000:] += [0.05, 0.0, 0.0]  # 50 mm in one sample, and it stays
    assert check_series(stepped, 100.0, SETTINGS).removed == ()


def test_acceleration_is_the_second_difference_across_gaps() -> None:
    """On a parabola x = t^2 / 2 (a = 1 m/s^2) the central difference over uneven neighbours is
    exact."""
    t = np.arange(20) / 50.0
    x = np.column_stack([0.5 * t**2, np.zeros(20), np.zeros(20)])
    idx = np.array([0, 1, 2, 5, 6, 9, 10, 19])
    np.testing.assert_allclose(accelerations(x, idx, 50.0), 1.0, rtol=1e-9)


REAL = [
    *(REALDATA / "ue_adldatabase" / f"{s}{task}.csv" for s in ("ADL001", "ADL003", "ADL004", "ADL005")
      for task in ("DR1", "FR1", "_static")),
    REALDATA / "kineticstoolkit" / "kinematics_racing_full.c3d",
    REALDATA / "c3d-vendors" / "Qualisys.c3d",
]  # fmt: skip


@pytest.mark.parametrize("path", REAL, ids=lambda p: p.name)
def test_no_real_recording_loses_a_sample(path) -> None:
    """Every label of every real recording here: no outlier at the defaults, the largest
    acceleration at most 50 % of its bound (measured: 49 %, Qualisys.c3d's wand at 200 Hz; the
    UE ADL hand clusters 45 %), no step beyond the speed cap."""
    real_recordings(path)
    rec = read_recording(path, "vicon_csv" if "ue_adl" in str(path) else None)
    for label in rec.labels:
        x = rec.positions([label])[:, 0]
        if np.isfinite(x).all(axis=1).sum() < 10:
            continue
        check = check_series(x, rec.rate, SETTINGS)
        assert check.removed == () and check.steps == (), (label, check)
        assert check.max_acceleration <= 0.5 * check.bound, (label, check)
