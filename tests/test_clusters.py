"""Landmarks calibrated in a static trial and carried by a technical cluster (CAST).

Synthetic data are built exactly: a 4-marker cluster (markers 4-6.5 cm from their centroid, like a
plate on the upper arm) on a rigid body, two landmarks rigid to it 15-16 cm from the cluster's
centroid (like the epicondyles seen from a mid-humerus cluster).  The static trial has 40 frames of
near-still posture (sway of 2 mm and 0.6 deg); the motion trial 200 frames with rotations up to
~1 rad about three axes and translations of ~15 cm.

Tolerances
----------
- Without noise the carried landmarks are exact up to round-off (the SVD fit is exact for exact
  data): 1e-9 m leaves six orders of magnitude over double-precision round-off on metre-sized
  numbers.
- Noise is 0.2 mm (SD, per coordinate) on every marker and landmark.  Expected per-frame landmark
  error from the pose (module docstring of :mod:`armocap.preprocess.clusters`):
  ``s sqrt(1 + (L/a)^2) / sqrt(m)`` = 0.2 mm x sqrt(1 + (0.16/0.06)^2) / 2 ~ 0.28 mm per coordinate,
  ~0.5 mm in 3D.
  * Static reconstruction residual: that pose error plus the landmark's own 0.35 mm (3D), ~0.6 mm
    RMS; bound 1 mm (RMS) and 2.5 mm (max over 40 frames x 2 landmarks).  Over 200 seeds: RMS
    median 0.61, max 0.74 mm; max median 1.24, max 1.78 mm.
  * Static noise only, exact motion: the calibration averages 40 frames, ~0.5/sqrt(40) ~ 0.08 mm;
    bound 0.5 mm in every frame.  Over 200 seeds: median 0.10, max 0.22 mm.
  * Noise in both trials: per frame ~0.5 mm in 3D, the maximum over 200 frames ~3 SD; bound 2.5 mm
    in every frame and 0.8 mm RMS.  Over 200 seeds: max median 1.25, max 1.53 mm; RMS max 0.58 mm.
  The RNG is seeded, so the test is deterministic; the bounds are not tuned to its seed.
- A marker displaced by ``d`` along the line from the cluster's centroid (no rotation absorbs it)
  gives a fit RMS of exactly ``d sqrt(3)/4`` for four equally weighted markers: 2.17 mm for
  d = 5 mm, beyond a 2 mm bound and within a 10 mm one.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from armocap.errors import DataError
from armocap.preprocess.clusters import Calibration, calibrate, carry, check_consistency

LABELS = ("UAR1", "UAR2", "UAR3", "UAR4")
SHAPE = np.array([[0.06, 0.015, 0.0], [-0.05, 0.03, 0.015], [0.0, -0.065, 0.01], [0.01, 0.015, 0.055]])
"""The cluster's markers in the body's frame (m)."""
LANDMARKS = {"MEP": np.array([-0.035, -0.15, -0.02]), "LEP": np.array([0.045, -0.14, -0.03])}
"""The landmarks in the body's frame (m)."""
NOISE = 2e-4


def body_poses(n: int, *, moving: bool) -> tuple[np.ndarray, np.ndarray]:
    """Rotations (n, 3, 3) and origins (n, 3) of the body: near-still (static) or moving."""
    t = np.linspace(0.0, 1.0, n)
    tp = 2 * np.pi
    if moving:
        rv = np.column_stack(
            [0.8 * np.sin(tp * t), 0.5 * np.sin(tp * 2 * t + 0.5), 0.7 * np.cos(tp * 1.5 * t)]
        )
        org = np.array([0.2, 0.3, 1.1]) + 0.15 * np.column_stack(
            [np.sin(tp * t), np.cos(tp * 0.5 * t), np.sin(tp * 2 * t)]
        )
    else:
        rv = np.array([0.1, -0.2, 0.3]) + 0.01 * np.column_stack([np.sin(tp * t), np.cos(tp * t), 0 * t])
        org = np.array([0.2, 0.3, 1.1]) + 0.002 * np.column_stack([np.sin(tp * t), 0 * t, np.cos(tp * t)])
    return Rotation.from_rotvec(rv).as_matrix(), org


def make_trial(
    n: int, *, moving: bool, noise: float = 0.0, rng: np.random.Generator | None = None
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Cluster markers (n, 4, 3) and landmark paths name -> (n, 3), m, optionally with noise."""
    rot, org = body_poses(n, moving=moving)
    markers = np.einsum("nij,kj->nki", rot, SHAPE) + org[:, None]
    landmarks = {k: np.einsum("nij,j->ni", rot, v) + org for k, v in LANDMARKS.items()}
    if noise:
        assert rng is not None
        markers = markers + noise * rng.standard_normal(markers.shape)
        landmarks = {k: v + noise * rng.standard_normal(v.shape) for k, v in landmarks.items()}
    return markers, landmarks


def exact_calibration() -> Calibration:
    static, lms = make_trial(40, moving=False)
    return calibrate(static, lms, cluster_labels=LABELS)


def worst_error(carried: dict[str, np.ndarray], truth: dict[str, np.ndarray]) -> float:
    return max(float(np.nanmax(np.linalg.norm(carried[k] - truth[k], axis=1))) for k in truth)


def test_exact_data_are_carried_exactly() -> None:
    cal = exact_calibration()
    motion, truth = make_trial(200, moving=True)
    out = carry(cal, motion, max_residual=0.002)
    assert not out.gap.any()
    assert worst_error(out.positions, truth) < 1e-9
    assert np.nanmax(out.rms) < 1e-9
    for lm in cal.landmarks.values():
        assert lm.n_frames == 40
        assert lm.spread_m < 1e-9 and lm.residual_max_m < 1e-9
    assert cal.static_rms_max_m < 1e-9
    np.testing.assert_array_equal(out.n_markers_present, 4)


def test_noisy_calibration_and_carry_within_stated_bounds() -> None:
    rng = np.random.default_rng(11)
    static, lms = make_trial(40, moving=False, noise=NOISE, rng=rng)
    cal = calibrate(static, lms, cluster_labels=LABELS)
    for lm in cal.landmarks.values():
        assert lm.residual_rms_m < 1e-3
        assert lm.residual_max_m < 2.5e-3
        assert 0 < lm.spread_m < 1e-3
        assert lm.residual_rms_m == pytest.approx(lm.spread_m, rel=1e-12)  # identical by construction
    assert 0 < cal.static_rms_median_m <= cal.static_rms_max_m < 1e-3

    motion, truth = make_trial(200, moving=True)
    assert worst_error(carry(cal, motion, max_residual=0.002).positions, truth) < 5e-4

    noisy = motion + NOISE * rng.standard_normal(motion.shape)
    out = carry(cal, noisy, max_residual=0.002)
    assert not out.gap.any()
    assert worst_error(out.positions, truth) < 2.5e-3
    for k in truth:
        assert np.sqrt(np.mean(np.sum((out.positions[k] - truth[k]) ** 2, axis=1))) < 8e-4


def test_one_missing_marker_still_carries_two_missing_is_a_gap() -> None:
    cal = exact_calibration()
    motion, truth = make_trial(200, moving=True)
    motion[10, 2] = np.nan
    motion[20, [0, 3]] = np.nan
    out = carry(cal, motion, max_residual=0.002)
    assert out.n_markers_present[10] == 3 and out.n_markers_present[20] == 2
    assert not out.gap[10]
    for k in truth:
        np.testing.assert_allclose(out.positions[k][10], truth[k][10], atol=1e-9)
        assert np.isnan(out.positions[k][20]).all()
    assert np.flatnonzero(out.gap).tolist() == [20]
    assert out.gap_reasons == {"fewer_markers": 1, "collinear": 0, "beyond_residual": 0}
    assert np.isnan(out.rms[20])
    # with four markers required, the three-marker frame is a gap too
    assert np.flatnonzero(carry(cal, motion, max_residual=0.002, min_markers=4).gap).tolist() == [10, 20]


def test_a_displaced_marker_is_a_gap_beyond_the_residual_bound() -> None:
    cal = exact_calibration()
    motion, truth = make_trial(200, moving=True)
    t = 77
    radial = motion[t, 1] - motion[t].mean(axis=0)
    motion[t, 1] += 0.005 * radial / np.linalg.norm(radial)
    tight = carry(cal, motion, max_residual=0.002)
    assert tight.rms[t] == pytest.approx(0.005 * np.sqrt(3) / 4, rel=1e-9)
    assert np.flatnonzero(tight.gap).tolist() == [t]
    assert tight.gap_reasons["beyond_residual"] == 1 and tight.gap_reasons["fewer_markers"] == 0
    assert all(np.isnan(p[t]).all() for p in tight.positions.values())
    assert tight.marker_residual_max[t] == pytest.approx(0.005 * 3 / 4, rel=1e-9)

    loose = carry(cal, motion, max_residual=0.010)
    assert not loose.gap.any()
    assert (
        worst_error(
            {k: np.delete(v, t, axis=0) for k, v in loose.positions.items()},
            {k: np.delete(v, t, axis=0) for k, v in truth.items()},
        )
        < 1e-9
    )


def test_cluster_missing_in_the_static_trial_is_refused() -> None:
    static, lms = make_trial(40, moving=False)
    static[:, 1:] = np.nan  # one marker only in every frame
    with pytest.raises(DataError, match=r"UAR1, UAR2, UAR3, UAR4\) is missing in the static trial") as err:
        calibrate(static, lms, cluster_labels=LABELS, context={"trial": "s1", "file": "static.csv"})
    assert err.value.trial == "s1" and err.value.file == "static.csv"


def test_landmark_absent_in_static_is_refused() -> None:
    static, lms = make_trial(40, moving=False)
    lms["LEP"][:] = np.nan
    with pytest.raises(DataError, match=r"landmark 'LEP' is absent in every static frame") as err:
        calibrate(static, lms, cluster_labels=LABELS)
    assert "UAR1" in str(err.value) and err.value.field == "LEP"
    # present only where the cluster has no pose: refused too
    static, lms = make_trial(40, moving=False)
    static[:20, :2] = np.nan
    lms["MEP"][20:] = np.nan
    with pytest.raises(DataError, match="'MEP' is absent"):
        calibrate(static, lms, cluster_labels=LABELS)


def test_fewer_than_three_labels_and_bad_shapes_are_refused() -> None:
    static, lms = make_trial(40, moving=False)
    with pytest.raises(DataError, match="three or more"):
        calibrate(static[:, :2], lms, cluster_labels=LABELS[:2])
    with pytest.raises(DataError, match="shape"):
        calibrate(static, lms, cluster_labels=LABELS[:3])
    with pytest.raises(DataError, match="shape"):
        calibrate(static, {"MEP": lms["MEP"][:10]}, cluster_labels=LABELS)


def test_motion_in_millimetres_against_static_in_metres_is_refused() -> None:
    cal = exact_calibration()
    motion, _ = make_trial(200, moving=True)
    ok = check_consistency(cal, motion)
    assert ok.max_difference_m < 1e-9 and len(ok.pairs) == 6
    with pytest.raises(DataError, match="millimetres") as err:
        check_consistency(cal, 1000 * motion, context={"trial": "drink"})
    assert "metres" in str(err.value) and "1000" in str(err.value) and err.value.trial == "drink"
    with pytest.raises(DataError, match="inches"):
        check_consistency(cal, 25.4 * motion)


def test_a_relabelled_cluster_is_refused_as_a_labelling_mismatch() -> None:
    cal = exact_calibration()
    motion, _ = make_trial(200, moving=True)
    with pytest.raises(DataError, match="labelling mismatch"):
        check_consistency(cal, motion[:, [0, 3, 2, 1]])


def test_summaries_are_json_and_the_calibration_round_trips() -> None:
    rng = np.random.default_rng(5)
    static, lms = make_trial(40, moving=False, noise=NOISE, rng=rng)
    cal = calibrate(static, lms, cluster_labels=LABELS)
    motion, _ = make_trial(200, moving=True)
    motion[3] = np.nan
    out = carry(cal, motion, max_residual=0.002)
    summary = json.loads(json.dumps(out.to_dict()))
    assert summary["n_frames_no_pose"] == 1 and summary["n_frames_gap"] == 1
    assert summary["rms_median_m"] <= summary["rms_p95_m"] <= summary["rms_max_m"]
    json.dumps(check_consistency(cal, motion).to_dict())
    data = json.loads(json.dumps(cal.to_dict()))
    back = Calibration.from_dict(data)
    assert back.cluster_labels == LABELS
    np.testing.assert_array_equal(back.reference, cal.reference)
    np.testing.assert_array_equal(back.landmarks["MEP"].local, cal.landmarks["MEP"].local)
    empty = carry(cal, np.full((5, 4, 3), np.nan), max_residual=0.002).to_dict()
    assert empty["rms_max_m"] is None and json.dumps(empty)
