"""A functional shoulder (glenohumeral) centre from a shoulder marker cluster and the elbow centre.

The glenohumeral joint is close to a ball joint: seen from the scapula, the elbow centre moves on a
sphere about it.  A cluster of three or more markers on the scapula or acromion gives the scapula's
pose in each frame; the elbow centre expressed in the cluster's frame is fitted with a sphere over a
recording, and the sphere's centre, a point fixed in the cluster's frame, is carried back to the lab
with the cluster's pose in every frame.

Methods
-------
Rigid cluster fit
    Per frame, the rotation and translation that carry the cluster's reference shape onto the
    markers present in that frame in the (weighted) least-squares sense, after Soderkvist I,
    Wedin P-A (1993) Determining the movements of the skeleton using well-configured markers.
    J Biomech 26(12):1473-1477.  The rotation is the SVD solution of the orthogonal Procrustes
    problem, computed with :meth:`scipy.spatial.transform.Rotation.align_vectors` on the present
    markers relative to their (weighted) centroid; the translation then matches that centroid to
    the centroid of the same markers in the reference shape, so a missing marker does not shift
    the origin.
Reference shape
    The markers relative to their centroid in the first frame in which all of them are present,
    refined twice by a generalised Procrustes step: every complete frame is fitted to the current
    reference, brought back into the cluster's frame, and the shapes are averaged.  The cluster's
    frame therefore has its origin at the markers' (weighted) centroid and, up to the small
    rotation of the averaging, the lab's orientation in that first complete frame.
Sphere fit
    An algebraic linear least-squares fit, ``|x|^2 = 2 x.c + k`` with ``k = r^2 - |c|^2``, as the
    start, refined by the geometric least-squares fit that minimises ``sum (|x_i - c| - r)^2``
    (Levenberg-Marquardt, deterministic).  See Gamage SSHU, Lasenby J (2002) New least squares
    solutions for estimating the average centre of rotation and the axis of rotation. J Biomech
    35(1):87-93, and Ehrig RM, Taylor WR, Duda GN, Heller MO (2006) A survey of formal methods for
    determining the centre of rotation of ball joints. J Biomech 39(15):2798-2809.

How well the centre is determined
    A sphere's centre is only determined if the points cover a patch of the sphere in two
    directions.  Points on one arc (the elbow moving in one plane about the shoulder) lie on a
    circle, and every point on the circle's axis is an equally good centre.  The fit reports the
    angular spread of the points seen from the centre in the narrower direction (``spread_deg``)
    and the largest standard deviation of the centre from the fit's covariance (``centre_sd_m``);
    :func:`functional_centre` refuses a spread below a threshold.

Units are metres throughout; angles are reported in degrees.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from armocap.errors import ArmocapError, DataError

MIN_FRAMES = 10
"""Fewest frames with a valid cluster pose and a finite elbow centre for a functional centre."""

_REFINE_PASSES = 2
"""Generalised Procrustes passes refining the cluster's reference shape."""

_DEGENERATE = 1e-6
"""Marker sets whose second singular value is below this fraction of the first are collinear."""


def _frozen(a: ArrayLike, dtype: type = float) -> NDArray[Any]:
    """A read-only copy of ``a``, so the frozen results cannot be changed in place."""
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class ClusterPoses:
    """Per-frame poses of a rigid marker cluster.

    Attributes
    ----------
    rotation
        Shape (n_frames, 3, 3), the rotation matrix lab <- cluster; NaN where the pose is invalid.
    origin
        Shape (n_frames, 3), m, the lab position of the cluster frame's origin (the reference
        shape's centroid); NaN where the pose is invalid.
    rms
        Shape (n_frames,), m, the fit's RMS residual over the markers present; NaN where invalid.
    valid
        Shape (n_frames,), bool, whether the frame has a pose.
    reference
        Shape (n_labels, 3), m, the markers' positions in the cluster's frame.
    """

    rotation: NDArray[np.float64]
    origin: NDArray[np.float64]
    rms: NDArray[np.float64]
    valid: NDArray[np.bool_]
    reference: NDArray[np.float64]

    def to_lab(self, local: ArrayLike) -> NDArray[np.float64]:
        """Lab path of a point fixed in the cluster's frame.

        Parameters
        ----------
        local
            Shape (3,), m, the point in the cluster's frame.

        Returns
        -------
        path
            Shape (n_frames, 3), m, ``R_t local + o_t``; NaN where the pose is invalid.
        """
        p = np.asarray(local, dtype=float).reshape(3)
        return np.einsum("nij,j->ni", self.rotation, p) + self.origin

    def to_local(self, lab: ArrayLike) -> NDArray[np.float64]:
        """A lab point per frame expressed in the cluster's frame.

        Parameters
        ----------
        lab
            Shape (n_frames, 3), m, lab positions (NaN where missing).

        Returns
        -------
        local
            Shape (n_frames, 3), m, ``R_t^T (x_t - o_t)``; NaN where the pose is invalid or the
            point is missing.
        """
        x = np.asarray(lab, dtype=float)
        return np.einsum("nji,nj->ni", self.rotation, x - self.origin)


@dataclass(frozen=True, eq=False)
class SphereFit:
    """A least-squares sphere through a set of points.

    Attributes
    ----------
    centre
        Shape (3,), m, the sphere's centre, in the points' frame.
    radius
        m.
    rms_residual
        m, RMS of the geometric residuals ``|x_i - c| - r``.
    max_residual
        m, largest absolute geometric residual.
    n_points
        Number of finite points fitted.
    spread_deg
        Angular spread of the points seen from the centre in the narrower of the two directions
        perpendicular to their mean direction, degrees (see :func:`direction_spread_deg`).  Near
        zero for points on one arc: the centre is then not determined along the arc's axis.
    centre_sd_m
        m, the largest standard deviation of the centre (worst direction) from the geometric fit's
        Gauss-Newton covariance ``s^2 (J^T J)^-1``, ``s^2 = sum res^2 / (n - 4)``.  It treats the
        residuals as independent, so for a time series (neighbouring frames correlated) it is
        optimistic; ``inf`` when the centre is not determined.
    """

    centre: NDArray[np.float64]
    radius: float
    rms_residual: float
    max_residual: float
    n_points: int
    spread_deg: float
    centre_sd_m: float


@dataclass(frozen=True, eq=False)
class FunctionalCentre:
    """A functional shoulder centre: fixed in the shoulder cluster's frame, and its path in the lab.

    Attributes
    ----------
    path
        Shape (n_frames, 3), m, the centre in the lab per frame; NaN where the cluster has no pose.
    local
        Shape (3,), m, the centre in the cluster's frame (sphere centre plus offset).
    offset
        Shape (3,), m, the offset added to the sphere centre, in the cluster's frame.
    fit
        The sphere fit of the elbow centre in the cluster's frame.
    poses
        The cluster's poses.
    n_frames_used
        Frames with a valid pose and a finite elbow centre that entered the fit.
    """

    path: NDArray[np.float64]
    local: NDArray[np.float64]
    offset: NDArray[np.float64]
    fit: SphereFit
    poses: ClusterPoses
    n_frames_used: int

    def to_dict(self) -> dict[str, Any]:
        """The fit's summary in plain JSON types (metres, degrees; ``None`` for a non-finite value)."""
        rms = self.poses.rms[self.poses.valid]
        return {
            "centre_local_m": [float(v) for v in self.local],
            "offset_m": [float(v) for v in self.offset],
            "radius_m": float(self.fit.radius),
            "rms_residual_m": float(self.fit.rms_residual),
            "max_residual_m": float(self.fit.max_residual),
            "n_frames": int(self.n_frames_used),
            "spread_deg": float(self.fit.spread_deg),
            "centre_sd_m": _json_float(self.fit.centre_sd_m),
            "cluster_rms_max_m": _json_float(float(np.max(rms)) if rms.size else float("nan")),
            "n_frames_no_pose": int(np.count_nonzero(~self.poses.valid)),
            "reference_m": [[float(v) for v in row] for row in self.poses.reference],
        }


def _json_float(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


# --------------------------------------------------------------------------------------------------
# rigid cluster fit


def rigid_fit(
    reference: NDArray[np.float64], points: NDArray[np.float64], weights: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Least-squares rigid motion carrying reference points onto measured points.

    Parameters
    ----------
    reference
        Shape (k, 3), m, the points in the cluster's frame (k >= 3, not collinear).
    points
        Shape (k, 3), m, the same points measured in the lab (all finite).
    weights
        Shape (k,), positive weights.

    Returns
    -------
    rotation
        Shape (3, 3), lab <- cluster.
    origin
        Shape (3,), m, lab position of the cluster frame's origin: ``points ~ reference @ R.T + o``.
    rms
        m, ``sqrt(mean_i |R ref_i + o - x_i|^2)`` over the k points (unweighted).
    """
    w = weights / weights.sum()
    ref_c = w @ reference
    pts_c = w @ points
    rot, _ = Rotation.align_vectors(points - pts_c, reference - ref_c, weights=weights)
    r = rot.as_matrix()
    origin = pts_c - r @ ref_c
    res = reference @ r.T + origin - points
    return r, origin, float(np.sqrt(np.mean(np.sum(res**2, axis=1))))


def _collinear(points: NDArray[np.float64], weights: NDArray[np.float64]) -> bool:
    """Whether weighted points are (nearly) collinear, so that a rotation is not determined."""
    w = weights / weights.sum()
    centred = (points - w @ points) * np.sqrt(w)[:, None]
    s = np.linalg.svd(centred, compute_uv=False)
    return bool(s[0] == 0.0 or s[1] < _DEGENERATE * s[0])


def reference_shape(
    complete: NDArray[np.float64], weights: NDArray[np.float64], *, passes: int = _REFINE_PASSES
) -> NDArray[np.float64]:
    """The cluster's mean shape over frames in which all markers are present.

    Parameters
    ----------
    complete
        Shape (n_complete, n_labels, 3), m, frames with every marker present (n_complete >= 1).
    weights
        Shape (n_labels,), positive weights.
    passes
        Generalised Procrustes refinements after the first complete frame.

    Returns
    -------
    reference
        Shape (n_labels, 3), m, the shape relative to its weighted centroid, oriented as the
        first complete frame (up to the averaging's small rotation).
    """
    w = weights / weights.sum()
    ref = complete[0] - w @ complete[0]
    for _ in range(passes):
        local = np.empty_like(complete)
        for i, x in enumerate(complete):
            r, o, _ = rigid_fit(ref, x, weights)
            local[i] = (x - o) @ r  # R^T (x - o), row-wise
        ref = local.mean(axis=0)
        ref = ref - w @ ref
    return ref


def cluster_poses(
    markers: ArrayLike, *, min_markers: int = 3, weights: ArrayLike | None = None
) -> ClusterPoses:
    """Per-frame rigid poses of a marker cluster.

    Parameters
    ----------
    markers
        Shape (n_frames, n_labels, 3), m, lab positions of the cluster's markers, NaN where a
        marker is missing (a marker counts as missing if any of its coordinates is NaN).
    min_markers
        Fewest markers present (>= 3) for a frame to get a pose.
    weights
        Shape (n_labels,), positive weight of each marker in the fit; equal weights by default.

    Returns
    -------
    ClusterPoses
        Rotation (lab <- cluster), origin, RMS residual per frame; NaN and ``valid = False`` in
        frames with fewer than ``min_markers`` markers present (or with the present ones collinear).

    Raises
    ------
    DataError
        Fewer than three labels, collinear markers, or no frame in which all markers are present.
    """
    x = np.asarray(markers, dtype=float)
    if x.ndim != 3 or x.shape[2] != 3:
        raise DataError(
            f"cluster markers must have shape (n_frames, n_labels, 3), got {x.shape}", field="shoulder.labels"
        )
    n, n_labels, _ = x.shape
    if n_labels < 3:
        raise DataError(
            f"a shoulder cluster needs three or more marker labels to give a pose, got {n_labels}",
            field="shoulder.labels",
        )
    if not 3 <= min_markers <= n_labels:
        raise DataError(
            f"min_markers must be between 3 and the number of labels ({n_labels}), got {min_markers}",
            field="shoulder.min_markers",
        )
    w = np.ones(n_labels) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
    if w.shape != (n_labels,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise DataError(
            f"cluster weights must be {n_labels} positive numbers, got {np.asarray(weights).tolist()}",
            field="shoulder.weights",
        )
    present = np.isfinite(x).all(axis=2)
    complete = present.all(axis=1)
    if not complete.any():
        raise DataError(
            "no frame in which all cluster labels are present: the cluster's reference shape cannot be "
            "built; check the labels and fill short gaps first",
            field="shoulder.labels",
        )
    reference = reference_shape(x[complete], w)
    if _collinear(reference, w):
        raise DataError(
            "the cluster's markers are (nearly) collinear, so they do not give a rotation; "
            "use three or more markers not on one line",
            field="shoulder.labels",
        )

    rotation = np.full((n, 3, 3), np.nan)
    origin = np.full((n, 3), np.nan)
    rms = np.full(n, np.nan)
    n_present = present.sum(axis=1)
    usable: dict[tuple[bool, ...], bool] = {}
    for t in np.flatnonzero(n_present >= min_markers):
        mask = present[t]
        key = tuple(bool(v) for v in mask)
        if key not in usable:
            usable[key] = not _collinear(reference[mask], w[mask])
        if not usable[key]:
            continue
        rotation[t], origin[t], rms[t] = rigid_fit(reference[mask], x[t, mask], w[mask])
    valid = np.isfinite(rms)
    return ClusterPoses(
        rotation=_frozen(rotation),
        origin=_frozen(origin),
        rms=_frozen(rms),
        valid=_frozen(valid, bool),
        reference=_frozen(reference),
    )


# --------------------------------------------------------------------------------------------------
# sphere fit


def algebraic_sphere(points: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    """Linear least-squares sphere ``|x|^2 = 2 x.c + k``, ``k = r^2 - |c|^2``.

    Parameters
    ----------
    points
        Shape (n, 3), m, finite points (n >= 4).

    Returns
    -------
    centre
        Shape (3,), m.  For coplanar points the minimum-norm solution (the centre is then not
        determined along the plane's normal).
    radius
        m, the mean distance of the points from ``centre``.
    """
    mean = points.mean(axis=0)
    p = points - mean  # centred, for conditioning
    a = np.column_stack([2.0 * p, np.ones(len(p))])
    b = np.sum(p**2, axis=1)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    centre = sol[:3] + mean
    return centre, float(np.mean(np.linalg.norm(points - centre, axis=1)))


def _residuals(params: NDArray[np.float64], points: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.linalg.norm(points - params[:3], axis=1) - params[3]


def _jacobian(params: NDArray[np.float64], points: NDArray[np.float64]) -> NDArray[np.float64]:
    d = points - params[:3]
    dist = np.linalg.norm(d, axis=1)
    dist = np.where(dist > 0, dist, 1.0)
    return np.column_stack([-d / dist[:, None], -np.ones(len(points))])


def geometric_sphere(
    points: NDArray[np.float64], centre: NDArray[np.float64], radius: float
) -> tuple[NDArray[np.float64], float, NDArray[np.float64]]:
    """Geometric least-squares sphere, minimising ``sum (|x_i - c| - r)^2``.

    Parameters
    ----------
    points
        Shape (n, 3), m, finite points (n >= 4).
    centre, radius
        Start, m (e.g. from :func:`algebraic_sphere`).

    Returns
    -------
    centre
        Shape (3,), m.
    radius
        m.
    jacobian
        Shape (n, 4), the residuals' Jacobian with respect to (centre, radius) at the solution.
    """
    from scipy.optimize import least_squares  # imported here: only this fit needs the optimiser

    mean = points.mean(axis=0)
    p = points - mean
    x0 = np.append(centre - mean, radius)
    if np.any(np.abs(_residuals(x0, p)) > 0):
        sol = least_squares(
            _residuals, x0, jac=_jacobian, args=(p,), method="lm", xtol=1e-12, ftol=1e-12, gtol=1e-12
        )
        x0 = sol.x
    return x0[:3] + mean, float(x0[3]), _jacobian(x0, p)


def direction_spread_deg(points: NDArray[np.float64], centre: NDArray[np.float64]) -> float:
    """Angular spread of points seen from a centre, in their narrower perpendicular direction.

    The unit directions ``u_i = (x_i - c) / |x_i - c|`` are projected onto the plane perpendicular
    to their mean direction; the result is the square root of the smaller eigenvalue of the
    projected directions' covariance (a standard deviation of the sine of the angle from the mean
    direction in the narrower direction, close to the angle itself for small angles), in degrees.
    For a patch covered in two directions it equals the square root of the second-largest
    eigenvalue of the directions' covariance; unlike that, it is exactly zero for points on one arc,
    whatever the (undetermined) centre along the arc's axis.

    Parameters
    ----------
    points
        Shape (n, 3), m, finite points.
    centre
        Shape (3,), m.

    Returns
    -------
    spread
        Degrees; 0 if the directions have no mean direction.
    """
    d = points - centre
    dist = np.linalg.norm(d, axis=1)
    u = d[dist > 0] / dist[dist > 0, None]
    if len(u) < 2:
        return 0.0
    m = u.mean(axis=0)
    norm = np.linalg.norm(m)
    if norm == 0:
        return 0.0
    m = m / norm
    proj = u - np.outer(u @ m, m)
    cov = np.cov(proj, rowvar=False, bias=True)
    eig = np.linalg.eigvalsh(cov)  # ascending: ~0 (along m), narrower, wider
    return float(np.degrees(np.sqrt(max(eig[1], 0.0))))


def _centre_sd(jacobian: NDArray[np.float64], residuals: NDArray[np.float64]) -> float:
    """Largest standard deviation of the centre from ``s^2 (J^T J)^-1`` (independent residuals)."""
    n = len(residuals)
    s2 = float(np.sum(residuals**2)) / max(n - 4, 1)
    jtj = jacobian.T @ jacobian
    eig = np.linalg.eigvalsh(jtj)
    if eig[0] <= 1e-12 * eig[-1]:
        return float("inf")
    cov = s2 * np.linalg.inv(jtj)[:3, :3]
    return float(np.sqrt(max(np.linalg.eigvalsh(cov)[-1], 0.0)))


def fit_sphere(points: ArrayLike) -> SphereFit:
    """Least-squares sphere through points: algebraic start, geometric refinement.

    Parameters
    ----------
    points
        Shape (n, 3), m, in any frame; rows with a NaN are ignored.

    Returns
    -------
    SphereFit
        Centre, radius, residuals, the points' angular spread and the centre's standard deviation.

    Raises
    ------
    DataError
        Fewer than four finite points.
    """
    x = np.asarray(points, dtype=float)
    if x.ndim != 2 or x.shape[1] != 3:
        raise DataError(f"sphere-fit points must have shape (n, 3), got {x.shape}")
    x = x[np.isfinite(x).all(axis=1)]
    if len(x) < 4:
        raise DataError(f"a sphere fit needs at least 4 finite points, got {len(x)}")
    c0, r0 = algebraic_sphere(x)
    centre, radius, jac = geometric_sphere(x, c0, r0)
    res = np.linalg.norm(x - centre, axis=1) - radius
    return SphereFit(
        centre=_frozen(centre),
        radius=radius,
        rms_residual=float(np.sqrt(np.mean(res**2))),
        max_residual=float(np.max(np.abs(res))),
        n_points=len(x),
        spread_deg=direction_spread_deg(x, centre),
        centre_sd_m=_centre_sd(jac, res),
    )


# --------------------------------------------------------------------------------------------------
# functional centre


def _checked_fit(
    points: np.ndarray, frame: str, max_residual: float, min_spread_deg: float, ctx: Mapping[str, Any]
) -> SphereFit:
    """The sphere fit of the elbow centre ``points`` (n, 3) in ``frame``, refused when ill-posed."""
    fit = fit_sphere(points)
    if not fit.spread_deg >= min_spread_deg:
        raise DataError(
            f"the elbow moves too little about the shoulder in {frame} (spread "
            f"{fit.spread_deg:.1f} deg in its narrower direction, need {min_spread_deg:g}): the centre is "
            "not determined; record a trial with shoulder motion in two directions, use "
            "shoulder.centre: centroid, or lower shoulder.min_spread_deg",
            **ctx,
        )
    if not fit.rms_residual <= max_residual:
        raise DataError(
            f"the elbow centre does not stay at a fixed distance from a point of {frame}: sphere-fit "
            f"RMS residual {fit.rms_residual * 1000:.1f} mm (max {fit.max_residual * 1000:.1f} mm, radius "
            f"{fit.radius:.3f} m) exceeds {max_residual * 1000:g} mm; check the cluster and elbow labels "
            "for swaps and soft-tissue motion, or raise shoulder.max_residual, or use shoulder.centre: "
            "centroid",
            **ctx,
        )
    return fit


def lab_centre(
    elbow: ArrayLike,
    *,
    offset: ArrayLike = (0.0, 0.0, 0.0),
    max_residual: float,
    min_spread_deg: float,
    context: Mapping[str, Any] | None = None,
) -> tuple[NDArray[np.float64], SphereFit, int]:
    """The point fixed in the lab about which the elbow centre (n, 3; m, NaN where missing) moves.

    The effective pivot of an arm on a still trunk: the least-squares sphere fit of the elbow
    centre over the recording in the lab frame, refused as :func:`functional_centre` refuses an
    ill-posed fit.  Returns the centre plus ``offset`` (3,), the fit and the frames used.
    """
    ctx = dict(context or {})
    e = np.asarray(elbow, dtype=float)
    use = np.isfinite(e).all(axis=1)
    n_used = int(np.count_nonzero(use))
    if n_used < MIN_FRAMES:
        raise DataError(f"only {n_used} frames have an elbow centre, need at least {MIN_FRAMES}", **ctx)
    fit = _checked_fit(e[use], "the lab", max_residual, min_spread_deg, ctx)
    return _frozen(fit.centre + np.asarray(offset, dtype=float)), fit, n_used


def functional_centre(
    cluster: ArrayLike,
    elbow: ArrayLike,
    *,
    offset: ArrayLike = (0.0, 0.0, 0.0),
    min_markers: int = 3,
    max_residual: float,
    min_spread_deg: float,
    context: Mapping[str, Any] | None = None,
) -> FunctionalCentre:
    """The functional shoulder centre: the point of the cluster's frame the elbow moves about.

    Parameters
    ----------
    cluster
        Shape (n_frames, n_labels, 3), m, lab positions of the shoulder cluster's markers (three or
        more on the scapula or acromion), NaN where missing.
    elbow
        Shape (n_frames, 3), m, lab position of the elbow centre per frame, NaN where missing.
    offset
        Shape (3,), m, added to the sphere's centre in the cluster's frame.
    min_markers
        Fewest cluster markers present (>= 3) for a frame to have a pose.
    max_residual
        m, largest acceptable RMS residual of the sphere fit.
    min_spread_deg
        Degrees, smallest acceptable angular spread of the elbow about the centre in its narrower
        direction (:attr:`SphereFit.spread_deg`).
    context
        ``trial``, ``file``, ``field`` for the error messages.

    Returns
    -------
    FunctionalCentre
        The centre in the cluster's frame, its lab path (``R_t c + o_t``, NaN where the cluster has
        no pose), the fit and the poses.

    Raises
    ------
    DataError
        Bad shapes; fewer than three labels or no complete cluster frame; fewer than
        :data:`MIN_FRAMES` usable frames; a spread below ``min_spread_deg`` (the centre is not
        determined); an RMS residual above ``max_residual``.
    """
    ctx = dict(context or {})
    x = np.asarray(cluster, dtype=float)
    e = np.asarray(elbow, dtype=float)
    off = np.asarray(offset, dtype=float)
    if e.ndim != 2 or e.shape[1] != 3 or x.ndim != 3 or len(x) != len(e):
        raise DataError(
            f"cluster must have shape (n, n_labels, 3) and elbow (n, 3) with the same n, "
            f"got {x.shape} and {e.shape}",
            **ctx,
        )
    if off.shape != (3,) or not np.all(np.isfinite(off)):
        raise DataError(f"the shoulder offset must be three finite numbers (m), got {off.tolist()}", **ctx)
    try:
        poses = cluster_poses(x, min_markers=min_markers)
    except ArmocapError as err:
        raise err.with_context(**ctx) from None

    use = poses.valid & np.isfinite(e).all(axis=1)
    n_used = int(np.count_nonzero(use))
    if n_used < MIN_FRAMES:
        raise DataError(
            f"only {n_used} frames have both a shoulder-cluster pose ({min_markers} or more markers "
            f"present) and an elbow centre, need at least {MIN_FRAMES}: check the labels and fill gaps, "
            "or use shoulder.centre: centroid",
            **ctx,
        )
    fit = _checked_fit(poses.to_local(e)[use], "the cluster's frame", max_residual, min_spread_deg, ctx)
    local = fit.centre + off
    return FunctionalCentre(
        path=_frozen(poses.to_lab(local)),
        local=_frozen(local),
        offset=_frozen(off),
        fit=fit,
        poses=poses,
        n_frames_used=n_used,
    )
