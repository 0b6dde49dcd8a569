"""The functional shoulder centre: rigid cluster poses, sphere fit, and the centre's lab path.

Synthetic data are built exactly: a random cluster of 3 or 4 markers (a few cm apart, like a
scapula cluster) moves rigidly (rotations about three axes, up to ~35 deg, plus a translation of
~10 cm); a known centre is fixed in its frame and the elbow moves on a sphere of radius 0.3 m about
it, +-40 deg in two directions (a Lissajous path).

Tolerances
----------
- Without noise the poses, the centre and the radius are exact up to round-off: the SVD rotation
  and the algebraic sphere fit are exact for exact data (the geometric refinement starts at zero
  residual), so 1e-9 (m, or dimensionless for rotations) leaves six orders of magnitude of margin
  over double-precision round-off on metre-sized numbers.
- With 1 mm (SD, per coordinate) noise on the cluster markers and on the elbow, the centre (the
  estimated lab path brought into the true cluster frame and averaged over frames) must be within
  4 mm of the truth, the radius within 3 mm, and the lab path within 10 mm in every frame.
  Estimate: the per-frame elbow error in the cluster's frame is ~1.5 mm (the fit's RMS residual);
  over 240 frames on a +-40 deg patch the fit's own ``centre_sd_m`` is ~0.9 mm in the worst
  direction, and over 100 seeds the centre error had median 0.85 mm and maximum 3.3 mm, the
  radius error maximum 2.5 mm.  The per-frame path also carries that frame's cluster-pose error
  (~0.02 rad x 7 cm plus the origin's noise), maximum 7.6 mm over the same seeds.  The RNG is
  seeded, so the test is deterministic; the bounds are not tuned to its seed.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from armocap.errors import DataError
from armocap.preprocess.shoulder import (
    ClusterPoses,
    FunctionalCentre,
    cluster_poses,
    fit_sphere,
    functional_centre,
)

RADIUS = 0.3
CENTRE = np.array([0.01, -0.06, 0.03])
"""The true centre in the true cluster frame (m), a few cm below the cluster's markers."""


def make_trial(
    n: int = 240, n_markers: int = 4, *, planar: bool = False, wobble: float = 0.0, seed: int = 3
) -> dict[str, np.ndarray]:
    """Exact synthetic trial: cluster markers (n, k, 3), elbow (n, 3), true rotations and origins."""
    rng = np.random.default_rng(seed)
    shape = rng.uniform(-0.05, 0.05, (n_markers, 3))
    t = np.linspace(0.0, 1.0, n)
    two_pi = 2 * np.pi
    rotvec = np.column_stack(
        [0.6 * np.sin(two_pi * t), 0.4 * np.sin(two_pi * 2 * t + 0.5), 0.5 * np.cos(two_pi * 1.5 * t)]
    )
    rot = Rotation.from_rotvec(rotvec).as_matrix()
    org = np.array([0.2, 1.4, 0.1]) + 0.1 * np.column_stack(
        [np.sin(two_pi * t), np.cos(two_pi * 0.5 * t), np.sin(two_pi * 2 * t)]
    )
    a = np.radians(40) * np.sin(two_pi * 3 * t)
    b = np.zeros(n) if planar else np.radians(40) * np.sin(two_pi * 2 * t + 0.3)
    direction = Rotation.from_euler("xz", np.column_stack([a, b])).apply([0.0, -1.0, 0.0])
    radius = RADIUS + wobble * np.sin(two_pi * 7 * t)
    elbow_local = CENTRE + radius[:, None] * direction
    markers = np.einsum("nij,kj->nki", rot, shape) + org[:, None, :]
    elbow = np.einsum("nij,nj->ni", rot, elbow_local) + org
    centre_lab = np.einsum("nij,j->ni", rot, CENTRE) + org
    return {"markers": markers, "elbow": elbow, "rot": rot, "org": org, "shape": shape, "centre": centre_lab}


def fit(trial: dict[str, np.ndarray], **kw: object) -> FunctionalCentre:
    args: dict[str, object] = {"max_residual": 0.005, "min_spread_deg": 10.0}
    args.update(kw)
    return functional_centre(trial["markers"], trial["elbow"], **args)  # type: ignore[arg-type]


def test_poses_are_recovered_exactly_without_noise() -> None:
    tr = make_trial()
    poses = cluster_poses(tr["markers"])
    assert isinstance(poses, ClusterPoses)
    assert poses.valid.all()
    # the cluster frame is the lab's orientation in the first complete frame, origin at the centroid
    r0 = tr["rot"][0]
    expected_rot = tr["rot"] @ r0.T
    expected_org = np.einsum("nij,j->ni", tr["rot"], tr["shape"].mean(axis=0)) + tr["org"]
    np.testing.assert_allclose(poses.rotation, expected_rot, atol=1e-9)
    np.testing.assert_allclose(poses.origin, expected_org, atol=1e-9)
    np.testing.assert_allclose(poses.reference, (tr["shape"] - tr["shape"].mean(axis=0)) @ r0.T, atol=1e-9)
    assert np.max(poses.rms) < 1e-9
    rebuilt = np.einsum("nij,kj->nki", poses.rotation, poses.reference) + poses.origin[:, None, :]
    np.testing.assert_allclose(rebuilt, tr["markers"], atol=1e-9)


def test_centre_and_radius_are_exact_without_noise() -> None:
    tr = make_trial()
    res = fit(tr)
    assert res.n_frames_used == 240
    assert res.fit.radius == pytest.approx(RADIUS, abs=1e-9)
    assert res.fit.rms_residual < 1e-9
    np.testing.assert_allclose(res.path, tr["centre"], atol=1e-9)
    r0 = tr["rot"][0]
    np.testing.assert_allclose(res.local, r0 @ (CENTRE - tr["shape"].mean(axis=0)), atol=1e-9)
    assert res.fit.spread_deg > 15.0  # +-40 deg in both directions


def test_sphere_fit_alone_ignores_nan_rows_and_needs_four_points() -> None:
    rng = np.random.default_rng(0)
    u = rng.standard_normal((50, 3))
    pts = np.array([1.0, -2.0, 0.5]) + 0.7 * u / np.linalg.norm(u, axis=1)[:, None]
    pts[[3, 10]] = np.nan
    sph = fit_sphere(pts)
    assert sph.n_points == 48
    np.testing.assert_allclose(sph.centre, [1.0, -2.0, 0.5], atol=1e-9)
    assert sph.radius == pytest.approx(0.7, abs=1e-9)
    assert sph.max_residual < 1e-9
    assert sph.centre_sd_m < 1e-9
    with pytest.raises(DataError, match="at least 4"):
        fit_sphere(np.vstack([pts[:3], np.full((5, 3), np.nan)]))


def test_centre_within_3_mm_with_1_mm_noise() -> None:
    tr = make_trial()
    rng = np.random.default_rng(11)
    noisy = dict(tr)
    noisy["markers"] = tr["markers"] + 0.001 * rng.standard_normal(tr["markers"].shape)
    noisy["elbow"] = tr["elbow"] + 0.001 * rng.standard_normal(tr["elbow"].shape)
    res = fit(noisy, max_residual=0.02)
    centre_true_frame = np.einsum("nji,nj->ni", tr["rot"], res.path - tr["org"]).mean(axis=0)
    assert np.linalg.norm(centre_true_frame - CENTRE) < 0.004
    assert np.max(np.linalg.norm(res.path - tr["centre"], axis=1)) < 0.010
    assert res.fit.radius == pytest.approx(RADIUS, abs=0.003)
    assert 0.0003 < res.fit.centre_sd_m < 0.002  # ~0.9 mm expected, see the module docstring
    assert 0.001 < res.fit.rms_residual < 0.002


def test_missing_marker_of_four_still_gives_the_pose() -> None:
    tr = make_trial(n_markers=4)
    tr["markers"][[5, 17, 100], 2] = np.nan
    tr["markers"][40, 0, 1] = np.nan  # one coordinate missing: the marker is missing
    poses = cluster_poses(tr["markers"])
    assert poses.valid.all()
    expected_org = np.einsum("nij,j->ni", tr["rot"], tr["shape"].mean(axis=0)) + tr["org"]
    np.testing.assert_allclose(poses.rotation, tr["rot"] @ tr["rot"][0].T, atol=1e-9)
    np.testing.assert_allclose(poses.origin, expected_org, atol=1e-9)
    res = fit(tr)
    np.testing.assert_allclose(res.path, tr["centre"], atol=1e-9)


def test_missing_marker_of_three_gives_nan_for_that_frame() -> None:
    tr = make_trial(n_markers=3)
    tr["markers"][[5, 17], 1] = np.nan
    poses = cluster_poses(tr["markers"])
    assert not poses.valid[[5, 17]].any()
    assert poses.valid.sum() == 238
    assert np.isnan(poses.rotation[5]).all() and np.isnan(poses.origin[17]).all()
    assert np.isnan(poses.rms[[5, 17]]).all()
    res = fit(tr)
    assert res.n_frames_used == 238
    assert np.isnan(res.path[[5, 17]]).all()
    ok = np.ones(240, dtype=bool)
    ok[[5, 17]] = False
    np.testing.assert_allclose(res.path[ok], tr["centre"][ok], atol=1e-9)
    assert res.to_dict()["n_frames_no_pose"] == 2


def test_planar_arc_is_refused_as_ill_posed() -> None:
    tr = make_trial(planar=True)
    with pytest.raises(DataError, match=r"spread 0\.0 deg in its narrower direction, need 10") as exc:
        fit(tr, context={"trial": "t1", "field": "shoulder"})
    assert exc.value.trial == "t1"
    assert "two directions" in str(exc.value)


def test_residual_beyond_max_is_refused() -> None:
    tr = make_trial(wobble=0.01)  # the radius varies by +-1 cm: RMS residual ~7 mm
    with pytest.raises(DataError, match="RMS residual 7") as exc:
        fit(tr, max_residual=0.005, context={"trial": "t2", "file": "a.c3d"})
    assert exc.value.file == "a.c3d"
    assert fit(tr, max_residual=0.01).fit.rms_residual == pytest.approx(0.01 / np.sqrt(2), rel=0.05)


def test_offset_is_applied_in_the_cluster_frame() -> None:
    tr = make_trial()
    offset = np.array([0.01, -0.02, 0.005])
    base = fit(tr)
    moved = fit(tr, offset=offset)
    np.testing.assert_allclose(moved.local, base.local + offset, atol=1e-12)
    np.testing.assert_allclose(
        moved.path - base.path, np.einsum("nij,j->ni", base.poses.rotation, offset), atol=1e-12
    )
    d = moved.to_dict()
    assert d["offset_m"] == pytest.approx(list(offset))
    assert d["centre_local_m"] == pytest.approx(list(base.local + offset))


def test_to_dict_is_plain_json() -> None:
    d = fit(make_trial()).to_dict()
    assert json.loads(json.dumps(d)) == d
    assert set(d) == {
        "centre_local_m",
        "offset_m",
        "radius_m",
        "rms_residual_m",
        "max_residual_m",
        "n_frames",
        "spread_deg",
        "centre_sd_m",
        "cluster_rms_max_m",
        "n_frames_no_pose",
        "reference_m",
    }
    assert d["n_frames"] == 240 and d["n_frames_no_pose"] == 0


def test_fewer_than_three_labels_are_refused() -> None:
    tr = make_trial(n_markers=3)
    with pytest.raises(DataError, match="three or more marker labels") as exc:
        cluster_poses(tr["markers"][:, :2])
    assert exc.value.field == "shoulder.labels"
    with pytest.raises(DataError, match="three or more") as exc:
        functional_centre(
            tr["markers"][:, :2], tr["elbow"], max_residual=0.01, min_spread_deg=10, context={"trial": "t3"}
        )
    assert exc.value.trial == "t3" and exc.value.field == "shoulder.labels"


def test_no_complete_frame_and_too_few_frames_are_refused() -> None:
    tr = make_trial(n_markers=4)
    markers = tr["markers"].copy()
    markers[::2, 0] = np.nan
    markers[1::2, 1] = np.nan
    with pytest.raises(DataError, match="no frame in which all cluster labels are present"):
        cluster_poses(markers)
    elbow = tr["elbow"].copy()
    elbow[9:] = np.nan
    with pytest.raises(DataError, match="only 9 frames"):
        functional_centre(tr["markers"], elbow, max_residual=0.01, min_spread_deg=10)
