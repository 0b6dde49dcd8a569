"""Anatomical landmarks calibrated in a static trial and carried by technical marker clusters.

Landmarks such as the epicondyles or the styloids are often marked only in a static trial and
removed for the motion trials.  Each landmark is then tied to a technical cluster of three or more
markers on the same segment: the static trial gives the landmark's position in the cluster's frame,
and in every motion frame the cluster's pose carries it back to the lab.  This is the calibrated
anatomical systems technique (CAST) of Cappozzo A, Catani F, Della Croce U, Leardini A (1995)
Position and orientation in space of bones during movement: anatomical frame definition and
determination. Clin Biomech 10(4):171-178.

Methods
-------
Cluster frame (static trial)
    The cluster's reference shape and per-frame poses come from
    :func:`armocap.preprocess.shoulder.cluster_poses` over the static window: the shape relative to
    its centroid, refined by generalised Procrustes passes over the complete frames.  The cluster
    frame's origin is the shape's centroid.
Rigid fit
    Per frame, the least-squares rotation and translation carrying the reference shape onto the
    markers present, after Soderkvist I, Wedin P-A (1993) Determining the movements of the skeleton
    using well-configured markers. J Biomech 26(12):1473-1477, computed by
    :func:`armocap.preprocess.shoulder.rigid_fit` (SVD solution of the orthogonal Procrustes
    problem through :meth:`scipy.spatial.transform.Rotation.align_vectors`).  In a motion trial
    every frame is fitted to the *static* calibration's reference shape, so that the landmarks'
    local positions, which are defined in that shape's frame, stay valid.
Landmark calibration
    A landmark's local position is the mean, over the static frames with a cluster pose and the
    landmark present, of ``R_t^T (x_t - o_t)``.  Its ``spread_m`` is the RMS distance of those
    per-frame local positions from their mean (the static trial's own noise and skin motion), and
    its reconstruction residual is the RMS and the maximum over the same frames of
    ``|R_t l + o_t - x_t|``.  Since ``R_t l + o_t - x_t = R_t (l - l_t)`` and a rotation keeps
    lengths, the residual's RMS equals ``spread_m`` exactly; it is reported under both names, as
    the lab-side error of the static reconstruction and as the local scatter, and its maximum says
    whether a few frames dominate.
Rigidity and gaps
    A frame's fit RMS is ``sqrt(mean_i |R ref_i + o - x_i|^2)`` over the markers present.  A motion
    frame is a gap (its carried landmarks NaN) where fewer than ``min_markers`` markers are present
    (or the present ones are collinear) or where the fit RMS exceeds ``max_residual``: a loose or
    swapped marker.  For a cluster of ``m`` equally weighted markers, one marker displaced by ``d``
    raises the RMS by at most ``d sqrt((m - 1) / m) / sqrt(m)`` (``0.433 d`` for four markers, for
    a displacement along the line from the cluster's centroid, which no rotation absorbs); a
    tangential displacement is partly absorbed by the rotation and shows less.
Geometric consistency
    :func:`check_consistency` compares the cluster's inter-marker distances in a motion trial
    (median over frames) with the static reference shape's, to catch a motion trial recorded or
    exported in other units, or a cluster labelled differently, before anything is carried.

Expected accuracy
    With per-coordinate marker noise ``s`` the pose of a cluster of ``m`` markers at a radius
    ``a`` from its centroid has an origin error of about ``s / sqrt(m)`` and a rotation error of
    about ``s / (a sqrt(m))`` per axis, so a landmark at a distance ``L`` from the centroid is
    carried with an error of the order ``s sqrt(1 + (L / a)^2) / sqrt(m)`` per coordinate and frame;
    the calibration averages this over the static frames.  Exact data are carried exactly up to
    round-off.

Units are metres throughout.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from itertools import combinations
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from armocap.errors import ArmocapError, DataError
from armocap.preprocess.shoulder import ClusterPoses, _collinear, cluster_poses, rigid_fit

UNIT_RATIOS: dict[float, str] = {
    1000.0: "the motion trial looks to be in millimetres and the static trial in metres",
    0.001: "the motion trial looks to be in metres and the static trial in millimetres",
    100.0: "the motion trial looks to be in centimetres and the static trial in metres",
    0.01: "the motion trial looks to be in metres and the static trial in centimetres",
    10.0: "the motion trial looks to be in millimetres and the static trial in centimetres",
    0.1: "the motion trial looks to be in centimetres and the static trial in millimetres",
    25.4: "the motion trial looks to be in millimetres and the static trial in inches",
    1 / 25.4: "the motion trial looks to be in inches and the static trial in millimetres",
    1 / 0.0254: "the motion trial looks to be in inches and the static trial in metres",
    0.0254: "the motion trial looks to be in metres and the static trial in inches",
}
"""Ratios (motion distance / static distance) that point to a unit mismatch, and what they mean."""

UNIT_RATIO_TOLERANCE = 0.05
"""Relative tolerance for a distance ratio to count as one of :data:`UNIT_RATIOS`."""


def _frozen(a: ArrayLike, dtype: type = float) -> NDArray[Any]:
    """A read-only copy of ``a``."""
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out


def _json_float(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


def _error(message: str, context: Mapping[str, Any] | None, field: str | None = None) -> DataError:
    """A :class:`DataError` with ``trial``, ``file``, ``field`` from ``context`` (its field wins)."""
    ctx = dict(context or {})
    return DataError(message, trial=ctx.get("trial"), file=ctx.get("file"), field=ctx.get("field", field))


def _cluster_name(labels: tuple[str, ...]) -> str:
    return "(" + ", ".join(labels) + ")"


# --------------------------------------------------------------------------------------------------
# results


@dataclass(frozen=True, eq=False)
class LandmarkCalibration:
    """One landmark's position in its cluster's frame, from the static trial.

    Attributes
    ----------
    local
        Shape (3,), m, the landmark in the cluster's frame.
    n_frames
        Static frames with a cluster pose and the landmark present (the frames averaged).
    spread_m
        m, RMS distance of the per-frame local positions from ``local``: the static trial's noise
        and skin motion relative to the cluster.
    residual_rms_m
        m, RMS over those frames of ``|R_t local + o_t - x_t|``, the static reconstruction error;
        equal to ``spread_m`` by construction (see the module's docstring).
    residual_max_m
        m, the largest of those distances.
    """

    local: NDArray[np.float64]
    n_frames: int
    spread_m: float
    residual_rms_m: float
    residual_max_m: float

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types (metres)."""
        return {
            "local_m": [float(v) for v in self.local],
            "n_frames": int(self.n_frames),
            "spread_m": float(self.spread_m),
            "residual_rms_m": float(self.residual_rms_m),
            "residual_max_m": float(self.residual_max_m),
        }


@dataclass(frozen=True, eq=False)
class Calibration:
    """A technical cluster's reference shape and the landmarks it carries.

    Attributes
    ----------
    cluster_labels
        The cluster's marker labels, in the order of the reference's rows.
    reference
        Shape (m, 3), m, the cluster's markers in its own frame (origin at their centroid).
    landmarks
        Landmark name -> its calibration.
    static_rms_max_m
        m, the largest per-frame cluster fit RMS over the static frames with a pose.
    static_rms_median_m
        m, the median of the same.
    n_frames_static
        Frames of the static window.
    n_frames_pose
        Static frames in which the cluster had a pose.
    """

    cluster_labels: tuple[str, ...]
    reference: NDArray[np.float64]
    landmarks: dict[str, LandmarkCalibration]
    static_rms_max_m: float
    static_rms_median_m: float
    n_frames_static: int
    n_frames_pose: int

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types (metres); :meth:`from_dict` reads it back."""
        return {
            "cluster_labels": list(self.cluster_labels),
            "reference_m": [[float(v) for v in row] for row in self.reference],
            "landmarks": {name: lm.to_dict() for name, lm in self.landmarks.items()},
            "static_rms_max_m": float(self.static_rms_max_m),
            "static_rms_median_m": float(self.static_rms_median_m),
            "n_frames_static": int(self.n_frames_static),
            "n_frames_pose": int(self.n_frames_pose),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Calibration:
        """A calibration from the output of :meth:`to_dict`.

        Raises
        ------
        DataError
            A missing key or a reference that is not (m, 3) with m equal to the number of labels.
        """
        try:
            labels = tuple(str(s) for s in data["cluster_labels"])
            reference = np.asarray(data["reference_m"], dtype=float)
            landmarks = {
                str(name): LandmarkCalibration(
                    local=_frozen(np.asarray(lm["local_m"], dtype=float).reshape(3)),
                    n_frames=int(lm["n_frames"]),
                    spread_m=float(lm["spread_m"]),
                    residual_rms_m=float(lm["residual_rms_m"]),
                    residual_max_m=float(lm["residual_max_m"]),
                )
                for name, lm in data["landmarks"].items()
            }
            out = cls(
                cluster_labels=labels,
                reference=_frozen(reference),
                landmarks=landmarks,
                static_rms_max_m=float(data["static_rms_max_m"]),
                static_rms_median_m=float(data["static_rms_median_m"]),
                n_frames_static=int(data["n_frames_static"]),
                n_frames_pose=int(data["n_frames_pose"]),
            )
        except (KeyError, TypeError, ValueError) as err:
            raise DataError(f"not a cluster calibration: {err!r}") from None
        if reference.shape != (len(labels), 3):
            raise DataError(
                f"a cluster calibration's reference must have shape ({len(labels)}, 3), got {reference.shape}"
            )
        return out


@dataclass(frozen=True, eq=False)
class CarriedLandmarks:
    """Landmarks carried into a motion trial by their cluster.

    Attributes
    ----------
    positions
        Landmark name -> shape (n, 3), m, lab positions; NaN in the gap frames.
    rms
        Shape (n,), m, per-frame cluster fit RMS against the static reference; NaN without a pose.
    marker_residual_max
        Shape (n,), m, the largest single-marker residual of the fit; NaN without a pose.
    n_markers_present
        Shape (n,), the cluster's markers present per frame.
    gap
        Shape (n,), bool, frames whose landmarks are NaN.
    gap_reasons
        ``fewer_markers`` (fewer than ``min_markers`` present), ``collinear`` (the present markers
        on one line), ``beyond_residual`` (fit RMS above ``max_residual``) -> number of frames.
    poses
        The cluster's fitted poses (reference: the static one); ``valid`` marks frames with a fit,
        including those beyond the residual bound.
    max_residual
        m, the bound used.
    min_markers
        The fewest markers present used.
    """

    positions: dict[str, NDArray[np.float64]]
    rms: NDArray[np.float64]
    marker_residual_max: NDArray[np.float64]
    n_markers_present: NDArray[np.int_]
    gap: NDArray[np.bool_]
    gap_reasons: dict[str, int]
    poses: ClusterPoses
    max_residual: float
    min_markers: int

    def to_dict(self) -> dict[str, Any]:
        """Summary in plain JSON types (metres; ``None`` where no frame has a pose).

        The RMS statistics are over the frames with a pose, including those beyond the bound.
        """
        rms = self.rms[np.isfinite(self.rms)]

        def stat(f: Any) -> float | None:
            return _json_float(float(f(rms))) if rms.size else None

        return {
            "n_frames": len(self.gap),
            "rms_max_m": stat(np.max),
            "rms_median_m": stat(np.median),
            "rms_p95_m": stat(lambda r: np.percentile(r, 95)),
            "n_frames_no_pose": int(np.count_nonzero(~self.poses.valid)),
            "n_frames_beyond_residual": int(self.gap_reasons["beyond_residual"]),
            "n_frames_gap": int(np.count_nonzero(self.gap)),
            "gap_reasons": {k: int(v) for k, v in self.gap_reasons.items()},
            "max_residual_m": float(self.max_residual),
            "min_markers": int(self.min_markers),
            "landmarks": sorted(self.positions),
        }


@dataclass(frozen=True, eq=False)
class Consistency:
    """The cluster's inter-marker distances in the static reference and in a motion trial.

    Attributes
    ----------
    pairs
        Label pairs, in the order of the arrays.
    static_m
        Shape (n_pairs,), m, distances in the static reference shape.
    motion_m
        Shape (n_pairs,), m, median over the motion frames with both markers present; NaN if none.
    n_frames
        Shape (n_pairs,), motion frames with both markers present.
    max_difference_m
        m, the largest ``|motion - static|`` over the pairs seen in the motion trial.
    """

    pairs: tuple[tuple[str, str], ...]
    static_m: NDArray[np.float64]
    motion_m: NDArray[np.float64]
    n_frames: NDArray[np.int_]
    max_difference_m: float

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types (metres; ``None`` for a pair never seen in the motion trial)."""
        return {
            "pairs": {
                f"{a}-{b}": {
                    "static_m": float(s),
                    "motion_m": _json_float(float(mo)),
                    "n_frames": int(k),
                }
                for (a, b), s, mo, k in zip(
                    self.pairs, self.static_m, self.motion_m, self.n_frames, strict=True
                )
            },
            "max_difference_m": _json_float(self.max_difference_m),
        }


# --------------------------------------------------------------------------------------------------
# calibration


def _check_cluster_array(
    x: NDArray[np.float64], n_labels: int, what: str, context: Mapping[str, Any] | None, field: str
) -> None:
    if x.ndim != 3 or x.shape[2] != 3 or x.shape[1] != n_labels:
        raise _error(
            f"the {what} cluster markers must have shape (n_frames, {n_labels}, 3) for {n_labels} labels, "
            f"got {x.shape}",
            context,
            field,
        )


def calibrate(
    cluster_static: ArrayLike,
    landmarks_static: Mapping[str, ArrayLike],
    *,
    cluster_labels: tuple[str, ...],
    context: Mapping[str, Any] | None = None,
) -> Calibration:
    """Calibrate landmarks in a technical cluster's frame from a static trial (CAST).

    Parameters
    ----------
    cluster_static
        Shape (n_s, m, 3), m, the cluster's markers in the static trial's window, NaN where missing
        (a marker with any NaN coordinate counts as missing).
    landmarks_static
        Landmark name -> shape (n_s, 3), m, its positions in the same frames, NaN where missing.
    cluster_labels
        The m labels of the cluster's markers (m >= 3), for the results and the messages.
    context
        ``trial``, ``file``, ``field`` for the error messages.

    Returns
    -------
    Calibration
        The reference shape, each landmark's local position with its spread and static
        reconstruction residual, and the cluster's rigidity in the static trial.

    Raises
    ------
    DataError
        Fewer than three labels; shapes that do not match; the cluster missing in the static trial
        (no frame with three or more markers), or without a frame with all markers (no reference
        shape), or collinear; a landmark absent in every static frame in which the cluster has a
        pose.
    """
    labels = tuple(str(s) for s in cluster_labels)
    name = _cluster_name(labels)
    field = labels[0] if labels else None
    if len(labels) < 3:
        raise _error(
            f"cluster {name} has {len(labels)} labels: a technical cluster needs three or more markers "
            "to give a pose",
            context,
            field,
        )
    x = np.asarray(cluster_static, dtype=float)
    _check_cluster_array(x, len(labels), f"static trial's {name}", context, field)
    n_s = len(x)
    present = np.isfinite(x).all(axis=2)
    if not np.any(present.sum(axis=1) >= 3):
        raise _error(
            f"cluster {name} is missing in the static trial: no frame has three or more of its markers "
            f"({n_s} frames); check the labels and the static trial's window",
            context,
            field,
        )
    try:
        poses = cluster_poses(x, min_markers=3)
    except ArmocapError as err:
        raise _error(f"cluster {name} in the static trial: {err.message}", context, field) from None
    valid = poses.valid
    if not valid.any():
        raise _error(
            f"cluster {name} has no pose in any static frame (its present markers are collinear)",
            context,
            field,
        )

    landmarks: dict[str, LandmarkCalibration] = {}
    for lm_name, lm_data in landmarks_static.items():
        p = np.asarray(lm_data, dtype=float)
        if p.shape != (n_s, 3):
            raise _error(
                f"landmark '{lm_name}' must have shape ({n_s}, 3) like the static cluster {name}, got {p.shape}",
                context,
                lm_name,
            )
        use = valid & np.isfinite(p).all(axis=1)
        n_use = int(np.count_nonzero(use))
        if n_use == 0:
            n_present = int(np.count_nonzero(np.isfinite(p).all(axis=1)))
            raise _error(
                f"landmark '{lm_name}' is absent in every static frame in which cluster {name} has a pose "
                f"({int(np.count_nonzero(valid))} frames with a pose, landmark present in {n_present} of "
                f"{n_s}): it cannot be calibrated; check its label and the static trial's window",
                context,
                lm_name,
            )
        per_frame = poses.to_local(p)[use]
        local = per_frame.mean(axis=0)
        spread = float(np.sqrt(np.mean(np.sum((per_frame - local) ** 2, axis=1))))
        recon = poses.to_lab(local)[use] - p[use]
        dist = np.linalg.norm(recon, axis=1)
        landmarks[str(lm_name)] = LandmarkCalibration(
            local=_frozen(local),
            n_frames=n_use,
            spread_m=spread,
            residual_rms_m=float(np.sqrt(np.mean(dist**2))),
            residual_max_m=float(np.max(dist)),
        )

    rms = poses.rms[valid]
    return Calibration(
        cluster_labels=labels,
        reference=poses.reference,
        landmarks=landmarks,
        static_rms_max_m=float(np.max(rms)),
        static_rms_median_m=float(np.median(rms)),
        n_frames_static=n_s,
        n_frames_pose=int(np.count_nonzero(valid)),
    )


# --------------------------------------------------------------------------------------------------
# carrying into a motion trial


def carry(
    calibration: Calibration,
    cluster_motion: ArrayLike,
    *,
    max_residual: float,
    min_markers: int = 3,
    context: Mapping[str, Any] | None = None,
) -> CarriedLandmarks:
    """Carry calibrated landmarks into a motion trial with the cluster's per-frame pose.

    Parameters
    ----------
    calibration
        From :func:`calibrate` on the static trial.
    cluster_motion
        Shape (n, m, 3), m, the same cluster labels (same order) in the motion trial, NaN where
        missing.
    max_residual
        m, the largest cluster fit RMS for a frame to carry its landmarks (larger: a non-rigid
        frame, a loose or swapped marker, and a gap).
    min_markers
        Fewest cluster markers present (3 <= min_markers <= m) for a frame to have a pose.
    context
        ``trial``, ``file``, ``field`` for the error messages.

    Returns
    -------
    CarriedLandmarks
        Per landmark its lab path (NaN in gap frames), the per-frame fit RMS, the markers present,
        the gap mask and the gaps' reasons.

    Raises
    ------
    DataError
        Shapes that do not match the calibration; ``min_markers`` or ``max_residual`` out of range.
    """
    labels = calibration.cluster_labels
    m = len(labels)
    name = _cluster_name(labels)
    x = np.asarray(cluster_motion, dtype=float)
    _check_cluster_array(x, m, f"motion trial's {name}", context, labels[0])
    if not 3 <= min_markers <= m:
        raise _error(
            f"min_markers must be between 3 and the cluster's {m} labels, got {min_markers}",
            context,
            labels[0],
        )
    if not (np.isfinite(max_residual) and max_residual > 0):
        raise _error(f"max_residual must be a positive number of metres, got {max_residual}", context)
    n = len(x)
    ref = calibration.reference
    weights = np.ones(m)
    present = np.isfinite(x).all(axis=2)
    n_present = present.sum(axis=1)
    rotation = np.full((n, 3, 3), np.nan)
    origin = np.full((n, 3), np.nan)
    rms = np.full(n, np.nan)
    res_max = np.full(n, np.nan)
    usable: dict[tuple[bool, ...], bool] = {}
    n_collinear = 0
    for t in np.flatnonzero(n_present >= min_markers):
        mask = present[t]
        key = tuple(bool(v) for v in mask)
        if key not in usable:
            usable[key] = not _collinear(ref[mask], weights[mask])
        if not usable[key]:
            n_collinear += 1
            continue
        r, o, rms[t] = rigid_fit(ref[mask], x[t, mask], weights[mask])
        rotation[t], origin[t] = r, o
        res_max[t] = float(np.max(np.linalg.norm(ref[mask] @ r.T + o - x[t, mask], axis=1)))
    valid = np.isfinite(rms)
    beyond = valid & (rms > max_residual)
    gap = ~valid | beyond
    poses = ClusterPoses(
        rotation=_frozen(rotation),
        origin=_frozen(origin),
        rms=_frozen(rms),
        valid=_frozen(valid, bool),
        reference=ref,
    )
    positions = {}
    for lm_name, lm in calibration.landmarks.items():
        path = poses.to_lab(lm.local)
        path[gap] = np.nan
        positions[lm_name] = _frozen(path)
    return CarriedLandmarks(
        positions=positions,
        rms=_frozen(rms),
        marker_residual_max=_frozen(res_max),
        n_markers_present=_frozen(n_present, int),
        gap=_frozen(gap, bool),
        gap_reasons={
            "fewer_markers": int(np.count_nonzero(n_present < min_markers)),
            "collinear": n_collinear,
            "beyond_residual": int(np.count_nonzero(beyond)),
        },
        poses=poses,
        max_residual=float(max_residual),
        min_markers=int(min_markers),
    )


# --------------------------------------------------------------------------------------------------
# static and motion trials agree


def _unit_hint(ratio: float) -> str | None:
    """What a distance ratio (motion / static) says about units, if it is one of :data:`UNIT_RATIOS`."""
    if not (np.isfinite(ratio) and ratio > 0):
        return None
    for r, hint in UNIT_RATIOS.items():
        if abs(ratio / r - 1.0) <= UNIT_RATIO_TOLERANCE:
            return hint
    return None


def check_consistency(
    calibration: Calibration,
    cluster_motion: ArrayLike,
    *,
    tolerance: float = 0.01,
    context: Mapping[str, Any] | None = None,
) -> Consistency:
    """Check that the cluster's shape in a motion trial matches the static calibration's.

    Parameters
    ----------
    calibration
        From :func:`calibrate` on the static trial.
    cluster_motion
        Shape (n, m, 3), m, the same cluster labels (same order) in the motion trial, NaN where
        missing.
    tolerance
        m, the largest accepted difference between a pair's median distance in the motion trial and
        its distance in the static reference.
    context
        ``trial``, ``file``, ``field`` for the error messages.

    Returns
    -------
    Consistency
        Every pair's distance in both trials.  Pairs never present together in the motion trial are
        reported (NaN, 0 frames) but not checked.

    Raises
    ------
    DataError
        A pair's distances differ by more than ``tolerance``: the message names the worst pair and
        both distances, and says whether the ratio points to a unit mismatch (a factor 1000, 100,
        10 or 25.4, or their inverses) or rather to a labelling mismatch (different markers, a swap,
        a cluster re-applied between the trials).
    """
    labels = calibration.cluster_labels
    m = len(labels)
    name = _cluster_name(labels)
    x = np.asarray(cluster_motion, dtype=float)
    _check_cluster_array(x, m, f"motion trial's {name}", context, labels[0])
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise _error(f"tolerance must be a positive number of metres, got {tolerance}", context)
    ref = calibration.reference
    pairs = tuple(combinations(range(m), 2))
    static = np.array([np.linalg.norm(ref[i] - ref[j]) for i, j in pairs])
    motion = np.full(len(pairs), np.nan)
    count = np.zeros(len(pairs), dtype=int)
    for k, (i, j) in enumerate(pairs):
        d = np.linalg.norm(x[:, i] - x[:, j], axis=1)
        d = d[np.isfinite(d)]
        count[k] = d.size
        if d.size:
            motion[k] = float(np.median(d))
    diff = np.abs(motion - static)
    seen = np.isfinite(diff)
    result = Consistency(
        pairs=tuple((labels[i], labels[j]) for i, j in pairs),
        static_m=_frozen(static),
        motion_m=_frozen(motion),
        n_frames=_frozen(count, int),
        max_difference_m=float(np.max(diff[seen])) if seen.any() else float("nan"),
    )
    bad = np.flatnonzero(seen & (diff > tolerance))
    if bad.size == 0:
        return result
    worst = int(bad[np.argmax(diff[bad])])
    a, b = result.pairs[worst]
    ratios = motion[seen] / static[seen]
    ratio = float(np.median(ratios))
    hint = _unit_hint(ratio)
    others = f" ({bad.size - 1} other pairs also differ)" if bad.size > 1 else ""
    msg = (
        f"cluster {name}: the distance {a}-{b} is {motion[worst]:.4g} m in the motion trial "
        f"(median of {count[worst]} frames) but {static[worst]:.4g} m in the static trial, a difference "
        f"of more than the {tolerance * 1000:g} mm allowed{others}; "
    )
    if hint is not None:
        msg += (
            f"every pair's distance is about {ratio:.4g} times the static one: {hint}, a unit mismatch; "
            "convert both trials to metres"
        )
    else:
        msg += (
            f"the median ratio motion/static over the pairs is {ratio:.3g}, not a unit factor, so this "
            "looks like a labelling mismatch (other markers under these labels, a swap, or the cluster "
            "re-applied between the trials); check the labels in both trials"
        )
    raise _error(msg, context, labels[0])
