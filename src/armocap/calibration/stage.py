"""The calibration stage: every joint centre and axis with its method, uncertainty and evidence.

From the frames of a calibration recording (a functional range-of-motion trial of the session,
the static trial, or the motion window itself), numerically (docs/method.md#calibration):

Segment poses
    The trunk's from the shoulder labels (three or more: their rigid fit per frame, Soderkvist and
    Wedin 1993; fewer: their centroid, translation only); each arm segment's from its model markers
    and the technical markers ``calibration.segments`` names (three or more non-collinear points;
    else the segment has no pose and its functional estimates are unavailable, with the reason).
Shoulder (glenohumeral centre)
    ``labels``: the centre the trial's shoulder entry gives (the labels' centroid or the sphere fit
    of cleaning); ``acromion``: Campbell et al. (2009)'s generic offset, 49 mm below the acromion
    (here the shoulder labels' centroid) along the lab's vertical, their stated accuracy 12 mm
    against MRI; the offset's 12 mm anterior and 6 mm lateral components need the thorax's axes,
    which the shoulder labels do not give, so they enter its uncertainty instead; ``functional``:
    SCoRE (Ehrig et al. 2006) between the trunk and the upper arm; ``fused``: the two by their
    covariances (:func:`armocap.calibration.estimates.fuse`).  With method ``functional`` a centre
    whose weakest direction's SD exceeds ``shoulder.max_sd`` is fused with the acromion estimate
    (:func:`armocap.calibration.estimates.fallback`), with a message that gives the numbers.
Elbow and wrist
    ``landmarks``: the midpoints of the epicondyles and of the styloids and their lines (the paper);
    ``functional``: SCoRE between the two segments, fused with the landmark midpoint by their
    covariances (the landmark's SD ``calibration.landmark_sd``, the functional centre's at least
    ``calibration.functional_bias`` times its fit's RMS residual), and for the elbow SARA's flexion
    axis (Ehrig et al. 2007) where its direction is determined within ``calibration.axis_sd_deg``.
Geometry
    The landmark geometry of the reference frame (:func:`armocap.model.personalise.personalise` of
    that frame), the functional one (its centres and axes replaced by the chosen estimates), and,
    for ``personalise.method: optimised``, the MAP estimate (:mod:`armocap.calibration.optimise`)
    with the functional geometry as its prior.
Lengths
    The personalised method's segment lengths against anthropometry and ``subject.lengths``
    (:mod:`armocap.calibration.lengths`).
The motion's shoulder
    The chosen centre, fixed in the trunk's frame, carried into every frame of the motion window
    by the trunk's pose there (the shoulder labels fitted to the calibration's reference shape).

Numeric only: the rule's script reads the recordings and writes ``calibration.json``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from armocap.calibration.estimates import PointEstimate, fallback, fuse
from armocap.calibration.functional import sara, score
from armocap.calibration.geometry import Geometry, build_model, geometry_from_model, unit
from armocap.calibration.lengths import check_lengths
from armocap.config import VERTICAL_AXES, TrialConfig
from armocap.errors import ArmocapError, DataError
from armocap.model.arm import ArmModel, directors
from armocap.names import BODY_NAMES
from armocap.preprocess.shoulder import ClusterPoses, cluster_poses, rigid_fit

__all__ = [
    "ACROMION_OFFSET",
    "CalibrationData",
    "CalibrationResult",
    "CalibrationSettings",
    "calibrate",
    "motion_shoulder_path",
    "select_frames",
    "trunk_shoulder_path",
]

CAMPBELL_2009 = (
    "A. C. Campbell, D. G. Lloyd, J. A. Alderson, B. C. Elliott (2009). MRI development and "
    "validation of two new predictive methods of glenohumeral joint centre location identification and "
    "comparison with established techniques. Journal of Biomechanics 42(10):1527-1532"
)
ACROMION_OFFSET = {"inferior": 0.049, "anterior": 0.012, "lateral": 0.006}
"""m: Campbell et al. (2009)'s generic offset of the glenohumeral centre from the acromion marker
(mean of 15 males, MRI); its stated accuracy is 12 mm."""
EHRIG_2006 = (
    "R. M. Ehrig, W. R. Taylor, G. N. Duda, M. O. Heller (2006). A survey of formal methods for "
    "determining the centre of rotation of ball joints. Journal of Biomechanics 39(15):2798-2809"
)
EHRIG_2007 = (
    "R. M. Ehrig, W. R. Taylor, G. N. Duda, M. O. Heller (2007). A survey of formal methods for "
    "determining functional joint axes. Journal of Biomechanics 40(10):2150-2157"
)
LABELS_SD = 0.03
"""m: the assumed SD of the shoulder labels' own centre as a glenohumeral centre (their centroid
lies centimetres from it; a sphere fit without a stated SD), per direction."""


@dataclass(frozen=True)
class CalibrationSettings:
    """The global ``calibration`` section (docs/method.md#calibration); the schema holds the defaults."""

    length_warn: float
    length_refuse: float
    landmark_sd: float
    acromion_sd: float
    axis_sd_deg: float
    marker_sd: float
    functional_bias: float

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> CalibrationSettings:
        """From the validated section (every key present)."""
        return cls(
            length_warn=float(d["length_warn"]),
            length_refuse=float(d["length_refuse"]),
            landmark_sd=float(d["landmark_sd"]),
            acromion_sd=float(d["acromion_sd"]),
            axis_sd_deg=float(d["axis_sd_deg"]),
            marker_sd=float(d["marker_sd"]),
            functional_bias=float(d["functional_bias"]),
        )


@dataclass(frozen=True, eq=False)
class CalibrationData:
    """The calibration frames (m, NaN where missing), already cut to the frames used.

    Attributes
    ----------
    times
        (K,) s.
    markers
        (K, m, 3): the model markers, in the trial's order ``marker_names``.
    marker_names
        The model markers.
    shoulder_labels
        (K, n_s, 3): the shoulder labels.
    shoulder_path
        (K, 3): the trial's own shoulder centre in these frames (centroid or sphere fit).
    technical
        Body -> (K, n, 3): further technical points rigid on it (``calibration.segments``).
    technical_labels
        Body -> their labels.
    source, file, window
        Where the frames come from (``calibration``, ``static`` or ``motion``), the file and the
        window (s).
    n_frames_window
        Frames of the window before the selection.
    shoulder_record
        The cleaning summary's shoulder record (a sphere fit's SD), if any.
    """

    times: np.ndarray
    markers: np.ndarray
    marker_names: tuple[str, ...]
    shoulder_labels: np.ndarray
    shoulder_path: np.ndarray
    technical: Mapping[str, np.ndarray]
    technical_labels: Mapping[str, tuple[str, ...]]
    source: str
    file: str
    window: tuple[float, float]
    n_frames_window: int
    shoulder_record: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    """The stage's outcome: the record (calibration.json), the geometries and the motion's shoulder."""

    record: dict[str, Any]
    geometries: dict[str, Geometry]
    motion_shoulder: np.ndarray | None
    warnings: list[str]


def select_frames(valid: np.ndarray, most: int) -> np.ndarray:
    """At most ``most`` indices of the True entries of ``valid``, evenly spread, first and last kept."""
    idx = np.flatnonzero(np.asarray(valid, dtype=bool))
    if idx.size <= most:
        return idx
    pick = np.unique(np.round(np.linspace(0, idx.size - 1, most)).astype(int))
    return idx[pick]


# --------------------------------------------------------------------------------------------------
# poses


def _trunk_poses(labels: np.ndarray) -> tuple[ClusterPoses | None, np.ndarray, np.ndarray, np.ndarray, str]:
    """(cluster poses or None, rotation (K,3,3), origin (K,3), valid (K,), kind) of the trunk."""
    k = labels.shape[0]
    if labels.shape[1] >= 3:
        poses = cluster_poses(labels)
        rot = np.where(poses.valid[:, None, None], poses.rotation, np.nan)
        return poses, rot, np.array(poses.origin), np.array(poses.valid), "cluster"
    present = np.isfinite(labels).all(axis=2)
    with np.errstate(invalid="ignore"):
        centre = np.nansum(np.where(present[:, :, None], labels, 0.0), axis=1) / present.sum(axis=1)[:, None]
    valid = present.any(axis=1)
    rot = np.tile(np.eye(3), (k, 1, 1))
    rot[~valid] = np.nan
    return None, rot, np.where(valid[:, None], centre, np.nan), valid, "centroid"


def _segment_poses(
    data: CalibrationData, bodies: Sequence[int]
) -> dict[str, tuple[ClusterPoses | None, list[str], str]]:
    """Per body: (poses or None, the points' names, why not)."""
    out: dict[str, tuple[ClusterPoses | None, list[str], str]] = {}
    for b, name in enumerate(BODY_NAMES):
        cols = [j for j, body in enumerate(bodies) if body == b]
        points = [data.markers[:, j, :] for j in cols]
        names = [data.marker_names[j] for j in cols]
        extra = data.technical.get(name)
        if extra is not None:
            points += [extra[:, i, :] for i in range(extra.shape[1])]
            names += list(data.technical_labels.get(name, ()))
        if len(points) < 3:
            why = (
                f"the {name.replace('_', ' ')} has {len(points)} point(s) ({', '.join(names) or 'none'}); its "
                f"pose needs 3 or more: name technical markers in calibration.segments.{name}"
            )
            out[name] = (None, names, why)
            continue
        try:
            poses = cluster_poses(np.stack(points, axis=1))
        except ArmocapError as err:
            out[name] = (None, names, f"the {name.replace('_', ' ')}'s points give no pose: {err.message}")
            continue
        out[name] = (poses, names, "")
    return out


# --------------------------------------------------------------------------------------------------
# estimates


def _iso(mean: np.ndarray, sd: float) -> PointEstimate:
    return PointEstimate(mean=np.asarray(mean, dtype=float), sd_m=np.full(3, float(sd)), directions=np.eye(3))


def _estimate_dict(est: PointEstimate, source: str, **extra: Any) -> dict[str, Any]:
    return {"source": source, "centre_m": [float(v) for v in est.mean], **est.to_dict(), **extra}


def _covariance(est: PointEstimate, cap: float = 1.0) -> np.ndarray:
    """The covariance (3, 3) with infinite SDs capped at ``cap`` m (a prior that says nothing there)."""
    sd = np.minimum(np.where(np.isfinite(est.sd_m), est.sd_m, cap), cap)
    sd = np.maximum(sd, 1e-6)
    return (est.directions.T * sd**2) @ est.directions


def _acromion(acromion: np.ndarray, up: np.ndarray, sd: float) -> PointEstimate:
    """Campbell et al. (2009)'s offset below the acromion, its horizontal part as uncertainty."""
    horizontal = float(np.hypot(ACROMION_OFFSET["anterior"], ACROMION_OFFSET["lateral"]))
    sd_h = float(np.hypot(sd, horizontal))
    basis = np.linalg.svd(up[None, :])[2]  # row 0 along up, rows 1-2 normal to it
    return PointEstimate(
        mean=acromion - ACROMION_OFFSET["inferior"] * up,
        sd_m=np.array([sd, sd_h, sd_h]),
        directions=basis,
    )


def _up(trial: TrialConfig) -> np.ndarray:
    up = np.zeros(3)
    up[VERTICAL_AXES[trial.vertical]] = 1.0 if trial.vertical.startswith("+") else -1.0
    return up


def _functional_centre(
    parent: ClusterPoses | None, child: ClusterPoses | None, ref: int, what: str, bias: float
) -> tuple[PointEstimate | None, dict[str, Any]]:
    """SCoRE between two segments (``parent`` None: the lab), the centre in the lab at ``ref``,
    its SDs at least ``bias`` times the fit's RMS residual in every direction (soft-tissue
    artefact that follows the motion biases the centre by about its misfit; the fit's own SDs are
    on record)."""
    if child is None:
        return None, {"available": False}
    try:
        fit = score(parent, child)
        est = fit.lab(ref)
    except ArmocapError as err:
        return None, {"available": False, "reason": f"{what}: {err.message}"}
    stated = est
    floor = bias * float(fit.rms_residual_m)
    if floor > 0:
        est = PointEstimate(mean=est.mean, sd_m=np.maximum(est.sd_m, floor), directions=est.directions)
    record = {"available": True, **_estimate_dict(est, "score"), "sd_fit_m": [float(v) for v in stated.sd_m]}
    return est, record | {"fit": fit.to_dict()}


# --------------------------------------------------------------------------------------------------
# the stage


def calibrate(
    data: CalibrationData,
    trial: TrialConfig,
    settings: CalibrationSettings,
    landmark_model: ArmModel,
    *,
    ref: int,
    motion_labels: np.ndarray | None = None,
) -> CalibrationResult:
    """The calibration of one trial (see the module docstring).

    Parameters
    ----------
    data
        The calibration frames.
    trial
        The trial (its calibration methods, personalisation method, subject).
    settings
        The global calibration section.
    landmark_model
        The landmark (paper's) model personalised in frame ``ref`` of ``data``.
    ref
        The reference frame (index into ``data``), in which every model marker is present.
    motion_labels
        The motion window's shoulder labels (N+1, n_s, 3), for the calibrated centre's path over
        the motion window (None: not computed).

    Raises
    ------
    DataError
        A configured method that the data cannot give (naming the field and the reason), a segment
        length outside the refusal band (naming the segment, both numbers and subject.height), or
        too few frames.
    """
    ctx = {"trial": trial.name, "file": data.file}
    cal = trial.calibration
    assert cal is not None
    warnings: list[str] = []
    k = len(data.times)
    if k < 10:
        raise DataError(
            f"the calibration has {k} usable frames, at least 10 are needed: widen calibration.window, "
            "raise calibration.frames, or fill the gaps",
            field=f"trials.{trial.name}.calibration.window",
            **ctx,
        )
    bodies = [landmark_model.markers[n].body for n in data.marker_names]
    poses_trunk, t_rot, t_org, t_valid, trunk_kind = _trunk_poses(data.shoulder_labels)
    segs = _segment_poses(data, bodies)
    up = _up(trial)
    g_land = geometry_from_model(landmark_model)

    # ---------------------------------------------------------------- shoulder
    labels_sd = (
        data.shoulder_record.get("sphere_fit", {}).get("centre_sd_m") if data.shoulder_record else None
    )
    labels_est = _iso(data.shoulder_path[ref], float(labels_sd) if labels_sd else LABELS_SD)
    acromion_point = np.nanmean(data.shoulder_labels[ref], axis=0)
    acromion_est = _acromion(acromion_point, up, settings.acromion_sd)
    trunk_parent = poses_trunk if poses_trunk is not None else (t_rot, t_org, t_valid)
    bias = settings.functional_bias
    func_s, func_s_rec = _functional_centre(trunk_parent, segs["upper_arm"][0], ref, "shoulder", bias)
    if segs["upper_arm"][0] is None:
        func_s_rec["reason"] = segs["upper_arm"][2]
    shoulder: dict[str, Any] = {
        "method": cal.shoulder,
        "candidates": {
            "labels": _estimate_dict(
                labels_est, "labels", note=f"the trial's shoulder centre ({trial.shoulder_centre})"
            ),
            "acromion": _estimate_dict(acromion_est, "acromion", reference=CAMPBELL_2009),
            "functional": func_s_rec,
        },
    }
    fused_s = fuse([func_s, acromion_est]) if func_s is not None else None
    if fused_s is not None:
        shoulder["candidates"]["fused"] = {
            **_estimate_dict(fused_s.estimate, "fused"),
            "fusion": fused_s.to_dict(),
        }
        if not fused_s.consistent:
            warnings.append(
                f"shoulder: the functional centre and the acromion estimate disagree beyond their covariances "
                f"(chi2 {fused_s.chi2:.1f} on {fused_s.dof} degrees of freedom)"
            )
    if cal.shoulder == "labels":
        chosen_s, why = labels_est, "the trial's shoulder centre"
    elif cal.shoulder == "acromion":
        chosen_s, why = acromion_est, "Campbell et al. (2009)'s acromion offset"
    else:
        if func_s is None:
            raise DataError(
                f"shoulder method {cal.shoulder} needs a functional centre, which the data cannot give: "
                f"{func_s_rec.get('reason', 'the upper arm has no pose')}; or choose calibration.shoulder.method "
                "acromion or labels",
                field=f"trials.{trial.name}.calibration.shoulder.method",
                **ctx,
            )
        if cal.shoulder == "fused":
            assert fused_s is not None
            chosen_s, why = fused_s.estimate, "the functional centre fused with the acromion estimate"
        else:
            choice = fallback(func_s, acromion_est, cal.shoulder_max_sd)
            chosen_s, why = choice.estimate, choice.message
            shoulder["fallback"] = choice.to_dict()
            if choice.source != "functional":
                warnings.append(f"shoulder: {choice.message}")
    shoulder["chosen"] = _estimate_dict(chosen_s, cal.shoulder, why=why)

    # ---------------------------------------------------------------- elbow and wrist
    joints: dict[str, Any] = {"shoulder": shoulder}
    centres: dict[str, PointEstimate] = {"shoulder": chosen_s}
    axes: dict[str, dict[str, Any]] = {}
    for joint, parent, child, method, land_centre in (
        ("elbow", "upper_arm", "forearm", cal.elbow, g_land.elbow),
        ("wrist", "forearm", "hand", cal.wrist, g_land.wrist),
    ):
        land = _iso(land_centre, settings.landmark_sd)
        func, func_rec = _functional_centre(segs[parent][0], segs[child][0], ref, joint, bias)
        if func is None and not func_rec.get("reason"):
            func_rec["reason"] = segs[parent][2] or segs[child][2]
        rec: dict[str, Any] = {
            "method": method,
            "candidates": {"landmarks": _estimate_dict(land, "landmarks"), "functional": func_rec},
        }
        if method == "functional":
            if func is None:
                raise DataError(
                    f"{joint} method functional needs the poses of the {parent.replace('_', ' ')} and the "
                    f"{child.replace('_', ' ')}: {func_rec.get('reason')}",
                    field=f"trials.{trial.name}.calibration.{joint}.method",
                    **ctx,
                )
            fused = fuse([func, land])
            chosen = fused.estimate
            rec["candidates"]["fused"] = {**_estimate_dict(chosen, "fused"), "fusion": fused.to_dict()}
            if not fused.consistent:
                warnings.append(
                    f"{joint}: the functional centre and the landmark midpoint disagree beyond their "
                    f"covariances (chi2 {fused.chi2:.1f} on {fused.dof} degrees of freedom)"
                )
        else:
            chosen = land
        rec["chosen"] = _estimate_dict(chosen, "fused" if method == "functional" else "landmarks")
        centres[joint] = chosen
        joints[joint] = rec
    # the elbow's flexion axis: SARA where determined
    axis_rec: dict[str, Any] = {"source": "landmarks", "direction": [float(v) for v in g_land.elbow_axis]}
    elbow_axis = g_land.elbow_axis
    if cal.elbow == "functional" and segs["upper_arm"][0] is not None and segs["forearm"][0] is not None:
        try:
            fit = sara(segs["upper_arm"][0], segs["forearm"][0])
            d = np.asarray(fit.direction_lab[ref], dtype=float)
            d = d if d @ g_land.elbow_axis >= 0 else -d
            sd_deg = float(np.max(fit.parent.direction_sd_deg))
            axis_rec["sara"] = fit.to_dict()
            if np.isfinite(sd_deg) and sd_deg <= settings.axis_sd_deg:
                elbow_axis = d
                axis_rec |= {"source": "sara", "direction": [float(v) for v in d], "sd_deg": sd_deg}
            else:
                axis_rec["note"] = (
                    f"SARA's axis is determined to {sd_deg:.1f} deg, beyond calibration.axis_sd_deg "
                    f"{settings.axis_sd_deg:g}: the landmark axis is kept"
                )
        except ArmocapError as err:
            axis_rec["note"] = f"SARA: {err.message}"
    joints["elbow"]["axis"] = axis_rec
    axes["elbow_axis"] = axis_rec

    # ---------------------------------------------------------------- geometries
    s_c, e_c, w_c = centres["shoulder"].mean, centres["elbow"].mean, centres["wrist"].mean
    b = unit(w_c - e_c, "forearm axis")
    a = unit(elbow_axis - (elbow_axis @ b) * b, "elbow axis")
    c = g_land.wrist_axis
    d = unit(g_land.deviation_axis - (g_land.deviation_axis @ c) * c, "deviation axis")
    g_func = Geometry(
        shoulder=s_c,
        elbow=e_c,
        wrist=w_c,
        elbow_axis=a,
        wrist_axis=c,
        deviation_axis=d,
        markers=g_land.markers,
    )
    geometries = {"landmarks": g_land, "functional": g_func}
    record_opt = None
    if trial.method == "optimised":
        g_opt, record_opt = _optimised(
            data, trial, settings, landmark_model, g_func, centres, axes, ref, (t_rot, t_org, t_valid), ctx
        )
        geometries["optimised"] = g_opt
        if not record_opt["success"]:
            warnings.append(f"optimised personalisation: IPOPT ended with {record_opt['status']}")

    # ---------------------------------------------------------------- lengths
    final = geometries[trial.method if trial.method in geometries else "landmarks"]
    points = {
        "shoulder": final.shoulder,
        "elbow": final.elbow,
        "wrist": final.wrist,
        "acromion": acromion_point,
    }
    points |= {n: data.markers[ref, j] for j, n in enumerate(data.marker_names)}
    lengths = check_lengths(
        final.lengths,
        trial.height,
        warn=settings.length_warn,
        refuse=settings.length_refuse,
        measured=trial.lengths,
        points=points,
    )
    for check in lengths:
        if check.status == "refused":
            raise DataError(
                f"{check.message} (personalisation method {trial.method}); check subject.height, "
                "subject.lengths and the shoulder's calibration",
                field=f"trials.{trial.name}.subject.height"
                + (f", trials.{trial.name}.subject.lengths.{check.segment}" if check.measured else ""),
                **ctx,
            )
        if check.status == "warning":
            warnings.append(check.message)

    # ---------------------------------------------------------------- the motion's shoulder
    local = None
    if np.isfinite(t_rot[ref]).all():
        local = t_rot[ref].T @ (centres["shoulder"].mean - t_org[ref])
        if "optimised" in geometries:
            local = t_rot[ref].T @ (geometries["optimised"].shoulder - t_org[ref])
    motion = None
    if motion_labels is not None and local is not None:
        motion = motion_shoulder_path(motion_labels, poses_trunk, local)
    record = {
        "trial": trial.name,
        "source": {
            "kind": data.source,
            "file": data.file,
            "window_s": [float(v) for v in data.window],
            "frames_window": int(data.n_frames_window),
            "frames_used": int(k),
            "reference_frame": int(ref),
            "reference_t_s": float(data.times[ref]),
        },
        "trunk": {
            "labels": list(trial.shoulder),
            "kind": trunk_kind,
            "reference_m": None
            if poses_trunk is None
            else [[float(v) for v in r] for r in poses_trunk.reference],
            "rms_max_m": None
            if poses_trunk is None or not poses_trunk.valid.any()
            else float(np.nanmax(poses_trunk.rms)),
            "shoulder_local_m": None if local is None else [float(v) for v in local],
        },
        "segments": {
            name: {"points": names, "pose": poses is not None, "reason": why or None}
            for name, (poses, names, why) in segs.items()
        },
        "joints": joints,
        "geometry": {name: g.to_dict() for name, g in geometries.items()},
        "personalise": {"method": trial.method},
        "optimised": record_opt,
        "lengths": [c.to_dict() for c in lengths],
        "motion": None
        if motion is None
        else {
            "shoulder_first_m": [float(v) for v in motion[0]] if np.isfinite(motion[0]).all() else None,
            "frames_without_pose": int(np.count_nonzero(~np.isfinite(motion).all(axis=1))),
        },
        "warnings": warnings,
        "sources": [CAMPBELL_2009, EHRIG_2006, EHRIG_2007],
    }
    return CalibrationResult(record=record, geometries=geometries, motion_shoulder=motion, warnings=warnings)


def motion_shoulder_path(labels: np.ndarray, trunk: ClusterPoses | None, local: np.ndarray) -> np.ndarray:
    """The calibrated shoulder centre over the motion frames (N+1, 3), m; NaN where no trunk pose.

    With a trunk cluster the motion's labels are fitted to the calibration's reference shape (so
    that ``local``, in that shape's frame, stays valid); otherwise their centroid carries it.
    """
    return trunk_shoulder_path(labels, None if trunk is None else trunk.reference, local)


def trunk_shoulder_path(labels: np.ndarray, reference: np.ndarray | None, local: np.ndarray) -> np.ndarray:
    """The calibrated shoulder centre over frames of shoulder ``labels`` (n, n_s, 3), m; NaN where
    no trunk pose: ``local`` (in the frame of the trunk's ``reference`` shape, None: the labels'
    centroid) carried by the labels' rigid fit to that shape.

    The calibration record holds both (``trunk.reference_m``, ``trunk.shoulder_local_m``), which
    belong to the subject and its marker placement, not to a trial: a trial sharing its subject's
    calibration places the centre in its own frames with this."""
    labels = np.asarray(labels, dtype=float)
    local = np.asarray(local, dtype=float)
    out = np.full((labels.shape[0], 3), np.nan)
    if reference is None:
        present = np.isfinite(labels).all(axis=2)
        for t in range(labels.shape[0]):
            if present[t].any():
                out[t] = labels[t, present[t]].mean(axis=0) + local
        return out
    reference = np.asarray(reference, dtype=float)
    for t in range(labels.shape[0]):
        ok = np.isfinite(labels[t]).all(axis=1)
        if ok.sum() >= 3:
            rot, origin, _ = rigid_fit(reference[ok], labels[t, ok], np.ones(int(ok.sum())))
            out[t] = rot @ local + origin
    return out


def _optimised(
    data: CalibrationData,
    trial: TrialConfig,
    settings: CalibrationSettings,
    landmark_model: ArmModel,
    prior_geometry: Geometry,
    centres: Mapping[str, PointEstimate],
    axes: Mapping[str, Mapping[str, Any]],
    ref: int,
    trunk: tuple[np.ndarray, np.ndarray, np.ndarray],
    ctx: Mapping[str, Any],
) -> tuple[Geometry, dict[str, Any]]:
    """The MAP geometry with ``prior_geometry`` as its prior, initialised by IK of the prior's model."""
    from armocap.calibration.optimise import MapPrior, joint_angles_from_rotations, optimise_geometry
    from armocap.mechanics.dnsm import build_mechanics
    from armocap.mechanics.ik import solve_ik

    t_rot, t_org, t_valid = trunk
    use = np.flatnonzero(t_valid)
    if ref not in use:
        raise DataError(
            "the calibration's reference frame has no trunk pose (too few shoulder labels present)",
            field=f"trials.{trial.name}.shoulder",
            **ctx,
        )
    ref_u = int(np.flatnonzero(use == ref)[0])
    model = build_model(prior_geometry, landmark_model, trial)
    moving = dataclasses.replace(model, shoulder_mode="moving")
    mech = build_mechanics(moving, 0.01)
    path = (
        np.einsum("kij,lj,l->ki", t_rot[use], t_rot[ref], prior_geometry.shoulder - t_org[ref]) + t_org[use]
    )
    order = list(prior_geometry.markers)  # the model's marker order, which the prior's sites follow
    markers = data.markers[use][:, [data.marker_names.index(n) for n in order]]
    # IK from the reference frame forwards and backwards (each pose warm-started from its neighbour)
    q = np.empty((len(use), 36))
    fwd = solve_ik(mech, markers[ref_u:], q_start=_at(model, path[ref_u]), shoulder=path[ref_u:])
    q[ref_u:] = fwd.q
    if ref_u > 0:
        bwd = solve_ik(mech, markers[ref_u::-1], q_start=_at(model, path[ref_u]), shoulder=path[ref_u::-1])
        q[: ref_u + 1] = bwd.q[::-1]
    d_ref = [directors(q[ref_u], body) for body in range(3)]
    rotations = np.array([[directors(qk, body) @ d_ref[body].T for body in range(3)] for qk in q])
    g_ik = geometry_from_model(model, q[ref_u])
    init = joint_angles_from_rotations(rotations, g_ik)
    sd_rad = np.radians(settings.axis_sd_deg)
    axis_sd = {"elbow_axis": sd_rad, "wrist_axis": sd_rad, "deviation_axis": 2 * sd_rad}
    if axes.get("elbow_axis", {}).get("source") == "sara":
        axis_sd["elbow_axis"] = max(np.radians(float(axes["elbow_axis"]["sd_deg"])), 1e-3)
    prior = MapPrior(
        mean=prior_geometry,
        shoulder_cov=_covariance(centres["shoulder"]),
        elbow_cov=_covariance(centres["elbow"]),
        wrist_cov=_covariance(centres["wrist"]),
        axis_sd=axis_sd,
        marker_sd=settings.marker_sd,
    )
    weights = [landmark_model.markers[n].weight for n in order]
    # the technical markers join the MAP (they pin each segment's rotation) but not the model
    tech_names, tech_points = _technical_markers(data, ref)
    if tech_names:
        sites = dict(prior_geometry.markers) | {n: (b, x) for n, (b, x) in tech_points.items()}
        prior = dataclasses.replace(prior, mean=dataclasses.replace(prior_geometry, markers=sites))
        markers = np.concatenate(
            [
                markers,
                np.stack(
                    [data.technical[n.split(":")[0]][use, int(n.split(":")[1])] for n in tech_names], axis=1
                ),
            ],
            axis=1,
        )
        weights += [1.0] * len(tech_names)
    result = optimise_geometry(
        markers,
        np.array(weights, dtype=float),
        t_rot[use],
        t_org[use],
        prior,
        init,
        ref=ref_u,
        per_marker=True,
    )
    record = result.to_dict()
    record["frames"] = [int(i) for i in use]
    geometry = _on_constraints(result.geometry, record)
    if tech_names:  # the model's markers only, in its order
        geometry = dataclasses.replace(geometry, markers={n: geometry.markers[n] for n in order})
        record["technical_markers"] = {
            n: data.technical_labels[n.split(":")[0]][int(n.split(":")[1])] for n in tech_names
        }
    return geometry, record


def _on_constraints(geometry: Geometry, record: dict[str, Any]) -> Geometry:
    """The MAP's axes projected onto the cardan conditions exactly (IPOPT meets them to its
    tolerance): a unit, a . b = 0, c unit, d unit and d . c = 0; the correction is on record."""
    b = geometry.forearm_axis
    a = unit(geometry.elbow_axis - (geometry.elbow_axis @ b) * b, "elbow axis")
    c = unit(geometry.wrist_axis, "wrist axis")
    d = unit(geometry.deviation_axis - (geometry.deviation_axis @ c) * c, "deviation axis")
    record["axes_projection_deg"] = float(
        np.degrees(
            max(
                np.arccos(np.clip(a @ geometry.elbow_axis / np.linalg.norm(geometry.elbow_axis), -1, 1)),
                np.arccos(
                    np.clip(d @ geometry.deviation_axis / np.linalg.norm(geometry.deviation_axis), -1, 1)
                ),
            )
        )
    )
    return dataclasses.replace(geometry, elbow_axis=a, wrist_axis=c, deviation_axis=d)


def _technical_markers(
    data: CalibrationData, ref: int
) -> tuple[list[str], dict[str, tuple[int, np.ndarray]]]:
    """The technical markers measured in the reference frame, as ``<body>:<i>`` -> (body, position)."""
    names, points = [], {}
    for body, x in data.technical.items():
        for i in range(x.shape[1]):
            if np.isfinite(x[ref, i]).all():
                name = f"{body}:{i}"
                names.append(name)
                points[name] = (BODY_NAMES.index(body), np.asarray(x[ref, i], dtype=float))
    return names, points


def _at(model: ArmModel, shoulder: np.ndarray) -> np.ndarray:
    """The model's q0 translated so that its shoulder is at ``shoulder``."""
    q = np.array(model.q0, dtype=float)
    shift = np.asarray(shoulder, dtype=float) - model.joint_centres(q)["shoulder"]
    for body in range(3):
        q[12 * body : 12 * body + 3] += shift
    return q
