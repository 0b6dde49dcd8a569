"""The model posed in the static trial and its joint angles there (docs/method.md#the-labs-own-angles).

A lab whose joint angles are zero in the static trial's posture (``trials.<trial>.reference.zero:
static``) is compared with armocap's angles less armocap's own angles in that posture: the model
(``model.json``) posed by IK of the static trial's mean marker positions, its shoulder at the
static trial's shoulder centre.  :func:`static_pose` returns the pose, its angle table row and the
IK's marker RMS.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from armocap.analysis.angles import ANGLE_NAMES, angle_table
from armocap.analysis.trial_angles import trial_thorax
from armocap.calibration.stage import trunk_shoulder_path
from armocap.config import TrialConfig
from armocap.errors import ArmocapError, ConfigError, DataError
from armocap.io.common import Recording
from armocap.io.readers import naming_read_warnings, read_recording
from armocap.mechanics.dnsm import build_mechanics
from armocap.mechanics.ik import solve_ik
from armocap.model.arm import ArmModel, body_point
from armocap.preprocess.gaps import window_frames

if TYPE_CHECKING:
    import pandas as pd

ZERO_FIELD = "trials.{trial}.reference.zero"


@dataclass(frozen=True)
class StaticPose:
    """The model in the static trial's posture.

    Attributes
    ----------
    q
        The pose, shape (36,).
    angles
        :func:`~armocap.analysis.angles.angle_table` of the pose: one row (``source`` ``static``,
        ``t`` the static window's middle), the angles the mean over the window's thorax frames.
    markers
        The static trial's mean marker positions (m), shape (n_markers, 3), model marker order.
    shoulder
        The shoulder centre in the static posture (m), shape (3,).
    ik_rms_mm
        The IK's marker RMS (mm) over the markers present.
    residuals_mm
        Each model marker's IK residual (mm), model marker order.
    iterations
        The IK's Jacobian evaluations.
    """

    q: np.ndarray
    angles: pd.DataFrame
    markers: np.ndarray
    shoulder: np.ndarray
    ik_rms_mm: float
    residuals_mm: dict[str, float]
    iterations: int

    def angles_deg(self) -> dict[str, float]:
        """Every angle of :data:`~armocap.analysis.angles.ANGLE_NAMES` in the pose (deg)."""
        row = self.angles.iloc[0]
        return {k: float(row[f"{k}_deg"]) for k in ANGLE_NAMES}


def translated_pose(model: ArmModel, q: np.ndarray, shoulder: np.ndarray) -> np.ndarray:
    """``q`` moved rigidly (the same vector added to every body's phi) so that its shoulder point
    (the upper arm's ``shoulder_child``) lies at ``shoulder``; still admissible."""
    q = np.array(q, dtype=float).ravel()
    shift = np.asarray(shoulder, dtype=float) - body_point(q, 0, model.shoulder_child)
    for b in range(3):
        q[12 * b : 12 * b + 3] += shift
    return q


def _mean(x: np.ndarray) -> np.ndarray:
    """NaN-aware mean over the first axis of (n, ..., 3) (NaN where every frame is missing)."""
    ok = np.isfinite(x).all(axis=-1)
    total = np.where(ok[..., None], x, 0.0).sum(axis=0)
    count = ok.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count[..., None] > 0, total / np.maximum(count, 1)[..., None], np.nan)


def static_shoulder(
    trial: TrialConfig,
    recording: Recording,
    frames: slice,
    calibration: Mapping[str, Any] | None,
) -> np.ndarray:
    """The shoulder centre (m, (3,)) in the static trial's window, as the motion trial places it:
    for a moving shoulder at the calibrated centre, the calibration record's ``trunk`` carried by
    the shoulder labels (:func:`~armocap.calibration.stage.trunk_shoulder_path`); for a moving
    shoulder at the labels' centroid, their centroid.  A fixed shoulder or a sphere-fit centre
    has no static counterpart armocap places the same way: a ConfigError."""
    field = ZERO_FIELD.format(trial=trial.name)
    if trial.shoulder_mode != "moving" or trial.shoulder_centre not in ("calibrated", "centroid"):
        raise ConfigError(
            f"zero: static needs a moving shoulder at the calibrated centre or the labels' centroid "
            f"(the trial's shoulder is {trial.shoulder_mode}, centre {trial.shoulder_centre}): "
            "its centre in the static posture is not placed as in the motion; use zero: anatomical",
            trial=trial.name,
            field=field,
        )
    labels = [recording.resolve_label(label, field="shoulder.labels") for label in trial.shoulder]
    x = recording.positions(labels)[frames]
    if trial.shoulder_centre == "centroid":
        path = trunk_shoulder_path(x, None, np.zeros(3))
    else:
        trunk = (calibration or {}).get("trunk") or {}
        if "shoulder_local_m" not in trunk:
            raise ConfigError(
                "zero: static with the calibrated shoulder centre needs the calibration record "
                "(calibration.json, its trunk.shoulder_local_m)",
                trial=trial.name,
                field=field,
            )
        reference = trunk.get("reference_m")
        path = trunk_shoulder_path(
            x,
            None if reference is None else np.asarray(reference, dtype=float),
            np.asarray(trunk["shoulder_local_m"], dtype=float),
        )
    centre = _mean(path)
    if not np.isfinite(centre).all():
        raise DataError(
            "the shoulder labels do not place the shoulder centre in any frame of the static window",
            trial=trial.name,
            file=str(trial.static.file) if trial.static else None,
            field="static.window",
        )
    return centre


def static_pose(
    model: ArmModel,
    trial: TrialConfig,
    entry: Mapping[str, Any],
    *,
    forward: str,
    calibration: Mapping[str, Any] | None = None,
    recording: Recording | None = None,
    max_iter: int = 500,
    max_rms_mm: float | None = None,
) -> StaticPose:
    """The model posed in the static trial (``trial.static``: file, format, window) and its angles.

    Parameters
    ----------
    model
        The personalised arm (``results/<trial>/model.json``).
    trial
        The trial's config (its window resolved: :func:`armocap.pipeline.windows.resolved_entry`);
        its markers (every model marker's label, ``source`` motion or static alike, read in the
        static trial), shoulder, ``hand_offset`` and static trial are used.
    entry
        The trial's config entry (``thorax``, ``vertical``, ``side``) for the angles' thorax, as
        the trial's own angles have it (:func:`armocap.analysis.trial_angles.trial_thorax`, over
        the static window's frames).
    forward
        The thorax's forward axis of the trial's angles (``angles.json``'s ``forward``).
    calibration
        The calibration record (``calibration.json``) for a calibrated shoulder centre.
    recording
        The static recording if already read.
    max_iter, max_rms_mm
        The IK's Jacobian evaluations allowed, and the marker RMS (mm) above which the pose is
        refused (None: any, the RMS is reported).

    Raises
    ------
    ConfigError
        Without a static trial, or for a shoulder the static posture cannot place
        (``trials.<trial>.reference.zero``).
    DataError
        If the static trial lacks a model marker, or the IK fails (the static file named).
    """
    field = ZERO_FIELD.format(trial=trial.name)
    if trial.static is None:
        raise ConfigError(
            "zero: static needs a static trial (trials.<trial>.static)", trial=trial.name, field=field
        )
    file = str(trial.static.file)
    rec = recording or read_recording(trial.static.file, trial.static.format, trial=trial.name)
    try:
        with naming_read_warnings(rec):
            first, last = window_frames(rec.times(), trial.static.window, rec.rate, field="static.window")
    except ArmocapError as exc:
        raise exc.with_context(trial=trial.name, file=file, field="static.window") from None
    frames = slice(first, last + 1)
    specs = trial.specs
    missing = [m for m in model.marker_names if m not in specs]
    if missing:
        raise ConfigError(
            f"model markers {', '.join(missing)} have no label in the trial's markers",
            trial=trial.name,
            field="markers",
        )
    labels = [rec.resolve_label(specs[m].label, field=f"markers.{m}") for m in model.marker_names]
    markers = _mean(rec.positions(labels)[frames])
    if "hand" in model.marker_names:
        markers[model.marker_names.index("hand")] -= np.asarray(trial.hand_offset, dtype=float)
    absent = [m for m, x in zip(model.marker_names, markers, strict=True) if not np.isfinite(x).all()]
    if absent:
        raise DataError(
            f"model markers {', '.join(absent)} are missing in every frame of the static window",
            trial=trial.name,
            file=file,
            field="static.window",
        )
    shoulder = static_shoulder(trial, rec, frames, calibration)
    mech = build_mechanics(model, 0.01)
    q_start = translated_pose(model, model.q0, shoulder)
    try:
        result = solve_ik(mech, markers[None], q_start=q_start, shoulder=shoulder[None], max_iter=max_iter)
    except ArmocapError as exc:
        raise DataError(f"the static pose's IK failed: {exc.message}", trial=trial.name, file=file) from None
    res = result.residuals[0]
    rms = float(1000.0 * np.sqrt(np.nanmean(res**2)))
    too_far = max_rms_mm is not None and rms > max_rms_mm
    if not bool(result.converged[0]) or not np.isfinite(rms) or too_far:
        raise DataError(
            f"the static pose's IK did not converge or fit (converged {bool(result.converged[0])}, "
            f"{int(result.iterations[0])} of {max_iter} iterations, marker RMS {rms:.1f} mm"
            + (f", at most {max_rms_mm:g})" if max_rms_mm is not None else ")"),
            trial=trial.name,
            file=file,
            field=field,
        )
    q = result.q[0]
    t = rec.times()[frames]
    thorax = trial_thorax(entry, t, rec, forward)
    table = angle_table(
        model, t, np.tile(q, (len(t), 1)), thorax=thorax, side=entry.get("side") or "right", source="static"
    )
    row = table.iloc[[0]].copy()
    cols = [c for c in table.columns if c.endswith("_deg")]
    row[cols] = table[cols].mean(axis=0).to_numpy()[None]
    row["t"] = float(np.mean(t))
    row = row.reset_index(drop=True)
    row.attrs = dict(table.attrs)
    return StaticPose(
        q=q,
        angles=row,
        markers=markers,
        shoulder=shoulder,
        ik_rms_mm=rms,
        residuals_mm={m: float(1000.0 * r) for m, r in zip(model.marker_names, res, strict=True)},
        iterations=int(result.iterations[0]),
    )
