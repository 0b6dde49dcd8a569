"""The cleaning's static trial, clusters and shoulder centre: landmarks carried by a technical
cluster from the static trial, the static pose and shoulder, and the trial's shoulder centre
(the labels' centroid, a functional sphere fit or the calibration stage's centre).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from armocap.config import VERTICAL_AXES, CleaningSettings, TrialConfig
from armocap.errors import ArmocapError, DataError
from armocap.io.common import Recording, match_label
from armocap.io.readers import naming_read_warnings, read_recording
from armocap.preprocess.gaps import (
    _clean_series,
    _Pass,
    window_frames,
)
from armocap.preprocess.labels import (
    _landmark_bodies,
    _resolve_labels,
)
from armocap.preprocess.record import (
    CleaningReport,
)


def _carried_landmarks(
    raw: dict[str, np.ndarray],
    resolved: dict[str, str],
    trial: TrialConfig,
    settings: CleaningSettings,
    first_w: int,
    last_w: int,
) -> tuple[dict[str, np.ndarray], dict[str, Any], dict[str, str]]:
    """The landmarks of the static trial in every motion frame, carried by their clusters.

    Per body with landmarks (CAST; :mod:`armocap.preprocess.clusters`): the cluster's reference
    shape and the landmarks' positions in its frame from the static trial's window; in every
    motion frame the cluster's rigid fit carries them, missing (a gap, filled or refused as any
    gap) where fewer than three cluster markers are present or the fit's RMS residual exceeds
    ``cleaning.cluster_max_residual``.  Returns the raw landmark series (n_frames, 3) by name,
    the cleaning summary's ``clusters`` record and the labels for messages.
    """
    from armocap.preprocess.clusters import calibrate, carry, check_consistency

    static = trial.static
    assert static is not None and trial.clusters is not None
    srec = read_recording(static.file, static.format, trial=trial.name)
    ctx = {"trial": trial.name, "file": static.file}
    specs = trial.specs
    bodies = _landmark_bodies(trial)
    entries = [(m, specs[m].label) for m in specs if specs[m].source == "static"]
    for body in bodies:
        entries += [(f"cluster:{body}[{i}]", lab) for i, lab in enumerate(trial.clusters[body])]
    s_resolved, _ = _resolve_labels(srec, trial, entries, file=static.file)
    try:
        with naming_read_warnings(srec):
            s_first, s_last = window_frames(srec.times(), static.window, srec.rate, field="static.window")
    except ArmocapError as exc:
        raise exc.with_context(trial=trial.name, file=static.file, field="static.window") from exc
    names = list(s_resolved)
    spos = srec.positions([s_resolved[n] for n in names])[s_first : s_last + 1]
    sraw = {n: spos[:, j, :] for j, n in enumerate(names)}
    out: dict[str, np.ndarray] = {}
    labels: dict[str, str] = {}
    record: dict[str, Any] = {
        "static": {"file": str(static.file), "window_s": list(static.window), "frames": [s_first, s_last],
                   "source_units": srec.source_units},
    }  # fmt: skip
    _check_static_vertical(srec, sraw, s_first, s_last, trial)
    for body in bodies:
        cl = trial.clusters[body]
        keys = [f"cluster:{body}[{i}]" for i in range(len(cl))]
        marks = [m for m in specs if specs[m].source == "static" and specs[m].body == body]
        field = f"clusters.{body}"
        cal = calibrate(
            np.stack([sraw[k] for k in keys], axis=1),
            {m: sraw[m] for m in marks},
            cluster_labels=tuple(s_resolved[k] for k in keys),
            context={**ctx, "field": field},
        )
        motion_cluster = np.stack([raw[k] for k in keys], axis=1)
        check_consistency(
            cal, motion_cluster, context={"trial": trial.name, "file": trial.file, "field": field}
        )
        carried = carry(cal, motion_cluster, max_residual=settings.cluster_max_residual)
        for m in marks:
            out[m] = np.array(carried.positions[m], dtype=float)
            labels[m] = f"{specs[m].label} (static trial), carried by {', '.join(resolved[k] for k in keys)}"
        window = carried.rms[first_w : last_w + 1]
        record[body] = {
            "labels": [resolved[k] for k in keys],
            "landmarks": marks,
            "static": cal.to_dict(),
            "motion": carried.to_dict(),
            "window_rms_max_m": float(np.nanmax(window)) if np.isfinite(window).any() else None,
            "window_rms_m": [float(v) if np.isfinite(v) else None for v in window],
        }
    return out, record, labels


def _mean_point(x: np.ndarray) -> list[float] | None:
    """The mean (m) of the finite rows of x (n, 3), None if there are none."""
    ok = np.isfinite(x).all(axis=1)
    return [float(v) for v in x[ok].mean(axis=0)] if ok.any() else None


def static_pose(trial: TrialConfig, record: Mapping[str, Any]) -> dict[str, list[float] | None]:
    """Every model marker's and the shoulder centre's mean position (m) in the static trial's
    window, as the clean table has them (the hand less ``hand_offset``); None where the static
    trial lacks a label."""
    assert trial.static is not None
    srec = read_recording(trial.static.file, trial.static.format, trial=trial.name)
    try:
        first, last = window_frames(srec.times(), trial.static.window, srec.rate, field="static.window")
    except ArmocapError as exc:
        raise exc.with_context(trial=trial.name, file=trial.static.file, field="static.window") from exc
    offset = np.asarray(trial.hand_offset, dtype=float)
    pose: dict[str, list[float] | None] = {}
    for m, sp in trial.specs.items():
        found = match_label(sp.label, srec.labels)
        mean = _mean_point(srec.positions([found[0]])[first : last + 1, 0]) if len(found) == 1 else None
        pose[m] = (
            None if mean is None else [float(v) for v in np.asarray(mean) - (offset if m == "hand" else 0.0)]
        )
    pose["shoulder"] = static_shoulder(srec, trial, record)
    return pose


def static_shoulder(srec: Recording, trial: TrialConfig, record: Mapping[str, Any]) -> list[float] | None:
    """The shoulder centre's mean position in the static trial's window (m), as in the motion trial:
    the labels' centroid, or the sphere-fit centre carried by the cluster's static pose; None where
    the static trial lacks the labels or the centre is a lab point (a pivot of the motion trial)."""
    from armocap.preprocess.shoulder import rigid_fit

    assert trial.static is not None
    first, last = window_frames(srec.times(), trial.static.window, srec.rate, field="static.window")
    found = [match_label(label, srec.labels) for label in trial.shoulder]
    if any(len(f) != 1 for f in found):
        return None
    x = srec.positions([f[0] for f in found])[first : last + 1]
    fit = (record or {}).get("sphere_fit")
    if fit is None:
        return _mean_point(np.nanmean(x, axis=1))
    if "reference_m" not in fit:
        return None
    ref = np.asarray(fit["reference_m"], dtype=float)
    local = np.asarray(fit["centre_local_m"], dtype=float)
    points = []
    for frame in x:
        ok = np.isfinite(frame).all(axis=1)
        if ok.sum() >= 3:
            rot, origin, _ = rigid_fit(ref[ok], frame[ok], np.ones(int(ok.sum())))
            points.append(rot @ local + origin)
    return _mean_point(np.array(points)) if points else None


def _check_static_vertical(
    srec: Recording, sraw: dict[str, np.ndarray], first: int, last: int, trial: TrialConfig
) -> None:
    """In the static trial the shoulder labels must lie above the elbow along the trial's up axis.

    A static trial exported with another up axis than the motion trial (Y up against Z up) keeps
    every distance, so only the posture can tell: a seated or standing subject's shoulder is above
    the elbow.  Checked where the static trial holds the shoulder labels and an elbow landmark.
    """
    elbow = [sraw[m] for m in ("el_in", "el_out") if m in sraw]
    shoulder = []
    for label in trial.shoulder:
        found = match_label(label, srec.labels)
        if len(found) == 1:
            shoulder.append(srec.positions([found[0]])[first : last + 1, 0, :])
    if not elbow or not shoulder:
        return
    axis = VERTICAL_AXES[trial.vertical]
    sign = 1.0 if trial.vertical.startswith("+") else -1.0
    up_shoulder = sign * float(np.nanmean(np.concatenate(shoulder)[:, axis]))
    up_elbow = sign * float(np.nanmean(np.concatenate(elbow)[:, axis]))
    if not up_shoulder > up_elbow:
        raise DataError(
            f"in the static trial the shoulder labels lie {1000 * (up_elbow - up_shoulder):.0f} mm below "
            f"the elbow along the trial's up axis {trial.vertical}: either vertical is not the lab's up "
            "axis (then set it to the axis that is), or the static trial is exported with another lab "
            "axis than the motion trial (e.g. Y up against Z up; then export both alike)",
            trial=trial.name,
            file=trial.static.file if trial.static else None,
            field=f"trials.{trial.name}.vertical, static.file",
        )


def _centroid(
    series: dict[str, np.ndarray],
    n_labels: int,
    sl: slice,
    trial: TrialConfig,
    report: CleaningReport,
    allow_undefined: bool = False,
) -> np.ndarray:
    """The shoulder labels' centroid over the window (n, 3), over the labels present per frame;
    a frame without any is an error, or NaN with ``allow_undefined``."""
    shoulder = np.stack([series[f"shoulder[{i}]"][sl] for i in range(n_labels)])
    present = ~np.isnan(shoulder).any(axis=2, keepdims=True)  # (n_labels, n, 1)
    count = present.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        centre = np.where(present, shoulder, 0.0).sum(axis=0) / count
    if np.isnan(centre).any() and allow_undefined:
        report.notes.append(
            f"shoulder centroid undefined at {int(np.isnan(centre).any(axis=1).sum())} frames"
        )
    elif np.isnan(centre).any():
        raise DataError(
            "the shoulder centre is undefined at some frames (all shoulder labels missing)",
            trial=trial.name,
            file=trial.file,
            field="shoulder",
        )
    if np.isnan(shoulder).any():
        report.notes.append("shoulder centroid taken over the labels present where some were missing")
    return centre


def _functional_shoulder(
    raw: dict[str, np.ndarray], labels: list[str], ctx: _Pass
) -> tuple[np.ndarray, dict[str, Any]]:
    """The sphere-fit shoulder centre (:mod:`armocap.preprocess.shoulder`) over the recording.

    The fit uses every frame of the recording in which the cluster has a pose and both
    epicondyles are present (raw positions); the centre's path, undefined where the cluster has
    no pose, is then cleaned like a marker: a gap longer than ``max_gap`` within the window is an
    error naming the cluster's labels, a shorter one is filled, and the low-pass applies.
    """
    from armocap.preprocess.shoulder import functional_centre, lab_centre

    times, first_w, last_w, trial = ctx.times, ctx.first_w, ctx.last_w, ctx.trial

    spec = trial.shoulder_spec
    assert spec is not None
    elbow = 0.5 * (raw["el_in"] + raw["el_out"])
    context = {"trial": trial.name, "file": trial.file, "field": f"trials.{trial.name}.shoulder"}
    if spec.frame == "lab":  # a fixed pivot: the same point in every frame
        point, fit, n_used = lab_centre(
            elbow,
            offset=spec.offset,
            max_residual=spec.max_residual,
            min_spread_deg=spec.min_spread_deg,
            context=context,
        )
        record = {
            "frame": "lab",
            "centre_lab_m": [float(v) for v in point],
            "offset_m": [float(v) for v in spec.offset],
            "radius_m": float(fit.radius),
            "rms_residual_m": float(fit.rms_residual),
            "max_residual_m": float(fit.max_residual),
            "n_frames": n_used,
            "spread_deg": float(fit.spread_deg),
            "centre_sd_m": float(fit.centre_sd_m) if np.isfinite(fit.centre_sd_m) else None,
        }
        source = "sphere fit of the elbow centre in the lab (a fixed pivot)"
        return np.tile(point, (len(times), 1)), {"source": source, "sphere_fit": record}
    cluster = np.stack([raw[f"shoulder[{i}]"] for i in range(len(labels))], axis=1)
    centre = functional_centre(
        cluster,
        elbow,
        offset=spec.offset,
        max_residual=spec.max_residual,
        min_spread_deg=spec.min_spread_deg,
        context=context,
    )
    label = f"sphere fit in {', '.join(labels)}"
    path, _ = _clean_series(np.array(centre.path), "shoulder", label, "shoulder.labels", ctx)
    if np.isnan(path[first_w : last_w + 1]).any():
        raise DataError(
            f"the shoulder centre ({label}) is undefined at some frames of the window (the cluster "
            "has no pose there and its gaps were left open): set cleaning.gap_fill to cubic or "
            "linear, or choose a window in which the cluster is complete",
            trial=trial.name,
            file=trial.file,
            field="shoulder.labels",
        )
    source = f"sphere fit of the elbow centre in the frame of the cluster {', '.join(labels)}"
    return path, {"source": source, "sphere_fit": centre.to_dict()}


def _calibrated_shoulder(
    raw: dict[str, np.ndarray], labels: list[str], ctx: _Pass, calibration: Mapping[str, Any]
) -> tuple[np.ndarray, dict[str, Any]]:
    """The calibration stage's shoulder centre (``shoulder.centre: calibrated``) over the recording.

    The centre is fixed in the frame of the shoulder labels (``calibration.json``'s ``trunk``: their
    reference shape and the centre in its frame; their centroid, translation only, for fewer than
    three labels); per frame the labels present (three or more) are fitted to the shape and carry
    the centre.  The path is then cleaned like a marker, as the sphere fit's is.
    """
    from armocap.preprocess.shoulder import rigid_fit

    trial, first_w, last_w = ctx.trial, ctx.first_w, ctx.last_w
    trunk = calibration.get("trunk") or {}
    local = trunk.get("shoulder_local_m")
    if local is None:
        raise DataError(
            "calibration.json holds no calibrated shoulder centre (its reference frame had no trunk pose)",
            trial=trial.name,
            file=trial.file,
            field=f"trials.{trial.name}.shoulder.centre",
        )
    local = np.asarray(local, dtype=float)
    x = np.stack([raw[f"shoulder[{i}]"] for i in range(len(labels))], axis=1)
    path = np.full((x.shape[0], 3), np.nan)
    reference = trunk.get("reference_m")
    present = np.isfinite(x).all(axis=2)
    if reference is None:
        for t in np.flatnonzero(present.any(axis=1)):
            path[t] = x[t, present[t]].mean(axis=0) + local
    else:
        ref = np.asarray(reference, dtype=float)
        if ref.shape != (len(labels), 3):
            raise DataError(
                f"calibration.json's trunk shape has {ref.shape[0]} labels, the trial's shoulder {len(labels)}: "
                "rerun the calibration",
                trial=trial.name,
                file=trial.file,
                field=f"trials.{trial.name}.shoulder.labels",
            )
        for t in np.flatnonzero(present.sum(axis=1) >= 3):
            rot, origin, _ = rigid_fit(ref[present[t]], x[t, present[t]], np.ones(int(present[t].sum())))
            path[t] = rot @ local + origin
    label = f"calibrated centre in {', '.join(labels)}"
    path, _ = _clean_series(path, "shoulder", label, "shoulder.labels", ctx)
    if np.isnan(path[first_w : last_w + 1]).any():
        raise DataError(
            f"the shoulder centre ({label}) is undefined at some frames of the window (too few shoulder "
            "labels present and the gaps left open): set cleaning.gap_fill to cubic or linear, or choose "
            "a window in which the labels are present",
            trial=trial.name,
            file=trial.file,
            field="shoulder.labels",
        )
    method = (calibration.get("joints") or {}).get("shoulder", {}).get("method")
    if (calibration.get("personalise") or {}).get("method") == "optimised":
        method = "optimised personalisation"
    source = f"the calibration stage's shoulder centre ({method}), fixed in the frame of {', '.join(labels)}"
    return path, {
        "source": source,
        "calibrated": {"centre_local_m": [float(v) for v in local], "method": method},
    }
