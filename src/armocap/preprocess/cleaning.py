"""Marker cleaning: the analysed window, model marker names, metres, gaps, swaps, optional low-pass.

Produces the contract table ``markers_clean.tsv``: ``t`` (s, the recording's clock),
``<marker>_x, _y, _z`` (m) for the six model markers, ``shoulder_x..z`` (the centroid of the
configured shoulder labels) and ``<marker>_filled`` flags (1 where a gap was filled).

Gaps are found and filled on the whole recording, so a gap at the window's edge is filled from
the samples just outside it; only gaps that reach into the window are checked against the
maximum length.  A gap with no data on one side (at the start or end of the recording) cannot be
interpolated and is left open (NaN) with a note in the report.

Before that, each configured label is matched to the file's (itself, or the one label that ends
in ``:<label>``, e.g. a Vicon subject prefix; two such labels are an error), and the window's
time stamps must step by 1/rate (a dropped or doubled frame is an error; stamps rounded to few
decimals are regularised, with a note).  After it, the raw positions of markers on one segment
are checked for marker swaps (:func:`check_marker_swaps`).

This module is the public entry (:func:`clean_trial`, :func:`clean_recording`) and re-exports the
parts: :mod:`~armocap.preprocess.record` (the report), :mod:`~armocap.preprocess.labels` (labels,
the window's clock), :mod:`~armocap.preprocess.gaps` (gap filling, the low-pass),
:mod:`~armocap.preprocess.swaps` (the swap checks) and :mod:`~armocap.preprocess.centres` (the
static trial, clusters and the shoulder centre).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from armocap.config import CleaningSettings, TrialConfig
from armocap.errors import ArmocapError, DataError
from armocap.io.common import Recording
from armocap.io.readers import naming_read_warnings, read_recording
from armocap.preprocess.centres import (
    _calibrated_shoulder,
    _carried_landmarks,
    _centroid,
    _check_static_vertical,
    _functional_shoulder,
    _mean_point,
    static_pose,
    static_shoulder,
)
from armocap.preprocess.gaps import (
    SPLINE_SUPPORT,
    _clean_series,
    _fill_gap,
    _lowpass,
    _Pass,
    nan_runs,
    window_frames,
)
from armocap.preprocess.labels import (
    TIME_REGULAR_TOLERANCE,
    _closest,
    _entry_field,
    _label_entries,
    _landmark_bodies,
    _resolve_labels,
    _window_times,
    marker_order,
)
from armocap.preprocess.outliers import check_series, check_speeds, remove_outliers
from armocap.preprocess.record import (
    CleaningReport,
    Gap,
)
from armocap.preprocess.swaps import (
    SEGMENT_PAIRS,
    SwapEvent,
    _pair_steps,
    _swap_error,
    check_marker_swaps,
    segment_pairs,
)
from armocap.preprocess.vertical import check_vertical

_log = logging.getLogger(__name__)  # under 'armocap': the step's log (armocap.pipeline.logs)


def clean_recording(
    rec: Recording,
    trial: TrialConfig,
    settings: CleaningSettings,
    *,
    calibration: Mapping[str, Any] | None = None,
    allow_undefined_shoulder: bool = False,
) -> tuple[pd.DataFrame, CleaningReport]:
    """Clean one recording for one trial (see the module docstring for what is done).

    ``calibration``: the calibration record (calibration.json), for ``shoulder.centre: calibrated``.
    ``allow_undefined_shoulder``: frames without any shoulder label get a NaN centroid instead of
    stopping the cleaning (the calibration stage's frames, which need not all be usable).

    Returns
    -------
    table
        The ``markers_clean.tsv`` contract table, one row per frame of the window.
    report
        What was done.
    """
    times = rec.times()
    first_w, last_w = window_frames(times, trial.window, rec.rate)
    report = CleaningReport(
        trial=trial.name,
        file=str(trial.file),
        format=rec.format,
        source_units=rec.source_units,
        rate=rec.rate,
        n_frames_recording=len(times),
        window=trial.window,
        window_frames=(first_w, last_w),
    )
    ctx = _Pass(times, first_w, last_w, rec.rate, trial, settings, report)
    resolved, label_notes = _resolve_labels(rec, trial)
    report.labels = dict(resolved)
    report.notes.extend(f"recording: {note}" for note in rec.meta.get("notes", []))
    for warning in rec.meta.get("warnings", []):  # a note that may mean a damaged file
        _log.warning("trial %s: %s: %s", trial.name, trial.file, warning)
    report.notes.extend(label_notes)
    window_t, correction = _window_times(times, first_w, last_w, rec, trial)
    if correction:
        report.notes.append(
            f"time stamps regularised to t_first + k / {rec.rate:g} Hz (largest "
            f"change {1e6 * correction:.3g} us: rounded time stamps)"
        )
    series: dict[str, np.ndarray] = {}
    filled: dict[str, np.ndarray] = {}
    specs = trial.specs
    order = marker_order(specs)
    motion = [m for m in order if specs[m].source == "motion"]
    names = [n for n, _ in _label_entries(trial)]
    labels = [resolved[name] for name in names]
    positions = rec.positions(labels)
    raw = {name: positions[:, j, :] for j, name in enumerate(names)}
    outliers = settings.outliers
    if outliers.enabled:  # spikes become gaps before anything is computed from the labels
        remove_outliers(raw, names, resolved, times, rec.rate, (first_w, last_w), outliers, report)
    carried_labels: dict[str, str] = {}
    if len(motion) < len(order):  # landmarks of the static trial, carried by their clusters
        landmarks, report.clusters, carried_labels = _carried_landmarks(
            raw, resolved, trial, settings, first_w, last_w
        )
        raw.update(landmarks)
        if outliers.enabled:
            remove_outliers(
                raw, list(landmarks), carried_labels, times, rec.rate, (first_w, last_w), outliers, report
            )
    # a sphere fit's labels are one rigid cluster: its pose, not each label, is what must be present
    sphere = trial.shoulder_centre in ("sphere_fit", "calibrated")
    for name in [*order, *[f"shoulder[{i}]" for i in range(len(trial.shoulder))]]:
        if sphere and name.startswith("shoulder"):
            continue
        label = carried_labels.get(name, resolved.get(name, ""))
        field_name = f"markers.{name}" if name in specs else "shoulder"
        series[name], filled[name] = _clean_series(raw[name], name, label, field_name, ctx)
    # on the raw positions, after the gaps were checked (a longer gap is the first problem)
    shoulder_pairs = [
        (f"shoulder[{i}]", f"shoulder[{j}]", "shoulder")
        for i in range(len(trial.shoulder))
        for j in range(i + 1, len(trial.shoulder))
    ]
    events, report.swap_check = check_marker_swaps(
        raw, resolved, [*segment_pairs(specs, motion), *shoulder_pairs], first_w, last_w, settings
    )
    if events:
        raise _swap_error(events, raw, resolved, times, settings, trial)
    if outliers.enabled:  # a jump that is no spike and no swap
        every = [*names, *(m for m in order if m not in names)]
        check_speeds(
            raw,
            every,
            {**resolved, **carried_labels},
            times,
            rec.rate,
            (first_w, last_w),
            outliers,
            trial,
            lambda m: f"markers.{m}" if m in specs else _entry_field(m),
            report.outlier_check,
        )
    if settings.lowpass.enabled:
        report.lowpass = f"zero-lag Butterworth, order {settings.lowpass.order} (x2 passes), cut-off {settings.lowpass.cutoff_hz:g} Hz"
    sl = slice(first_w, last_w + 1)
    shoulder_labels = [resolved[f"shoulder[{i}]"] for i in range(len(trial.shoulder))]
    if trial.shoulder_centre == "calibrated":
        if calibration is None:
            raise DataError(
                "shoulder.centre calibrated needs the calibration stage's record (calibration.json)",
                trial=trial.name,
                file=trial.file,
                field=f"trials.{trial.name}.shoulder.centre",
            )
        shoulder_centre, record = _calibrated_shoulder(raw, shoulder_labels, ctx, calibration)
        shoulder_centre = shoulder_centre[sl]
    elif sphere:
        shoulder_centre, record = _functional_shoulder(raw, shoulder_labels, ctx)
        shoulder_centre = shoulder_centre[sl]
    else:
        shoulder_centre = _centroid(series, len(trial.shoulder), sl, trial, report, allow_undefined_shoulder)
        record = {"source": f"centroid of {', '.join(shoulder_labels)}"}
    if outliers.enabled:
        shoulder_centre = _centre_outliers(shoulder_centre, window_t, ctx)
    if trial.shoulder_spec is not None:
        report.shoulder = {
            "mode": trial.shoulder_mode,
            "centre": trial.shoulder_centre,
            "labels": shoulder_labels,
        }
        report.shoulder |= record
    if trial.static is not None:  # the static trial's mean pose, for personalise.from: static
        report.clusters = report.clusters or {"static": {"file": str(trial.static.file)}}
        report.clusters["static"]["pose"] = static_pose(trial, record)
    if not allow_undefined_shoulder and "el_in" in series and "el_out" in series:
        report.vertical = check_vertical(
            shoulder_centre, 0.5 * (series["el_in"][sl] + series["el_out"][sl]), trial
        )
    report.shoulder_spread_m = float(
        np.linalg.norm(shoulder_centre - shoulder_centre.mean(axis=0), axis=1).max()
    )
    offset = np.asarray(trial.hand_offset, dtype=float)
    cols: dict[str, np.ndarray] = {"t": window_t}
    for name in order:
        x = series[name][sl] - (offset if name == "hand" else 0.0)
        for i, ax in enumerate("xyz"):
            cols[f"{name}_{ax}"] = x[:, i]
    for i, ax in enumerate("xyz"):
        cols[f"shoulder_{ax}"] = shoulder_centre[:, i]
    for name in order:
        cols[f"{name}_filled"] = filled[name][sl]
    return pd.DataFrame(cols), report


def _centre_outliers(centre: np.ndarray, window_t: np.ndarray, ctx: _Pass) -> np.ndarray:
    """The shoulder centre over the window (n, 3) with its outliers in time filled as gaps; a
    run at the window's edge, or with gap_fill none, is refused (field ``shoulder``)."""
    settings, report, trial = ctx.settings, ctx.report, ctx.trial
    check = check_series(centre, ctx.rate, settings.outliers)
    if not check.removed:
        return centre
    out = centre.copy()
    out[list(check.removed)] = np.nan
    for first, last in nan_runs(np.isnan(out).any(axis=1) & ~np.isnan(centre).any(axis=1)):
        frames = f"frames {ctx.first_w + first}-{ctx.first_w + last}"
        if first == 0 or last == len(out) - 1 or settings.gap_fill == "none":
            raise DataError(
                f"the shoulder centre has an outlier in time at {frames} (t = {window_t[first]:.3f} s: "
                f"an acceleration beyond {check.bound:.0f} m/s^2, cleaning.outliers) that cannot be "
                "filled (at the window's edge, or cleaning.gap_fill none); choose another window or "
                "check the shoulder labels there",
                trial=trial.name,
                file=trial.file,
                field="shoulder",
            )
        out[first : last + 1] = _fill_gap(window_t, out, first, last, settings.gap_fill)
    for frame, peak in zip(check.removed, check.peaks):
        report.outliers.append(
            {
                "marker": "shoulder centre",
                "label": "shoulder centre",
                "frame": int(ctx.first_w + frame),
                "t": float(window_t[frame]),
                "acceleration_m_s2": float(peak),
                "bound_m_s2": float(check.bound),
                "in_window": True,
            }
        )
        _log.warning(
            "trial %s: %s: the shoulder centre at frame %d (t = %.3f s) is an outlier in time "
            "(%.0f m/s^2 where its bound is %.0f m/s^2, cleaning.outliers): filled (%s)",
            trial.name,
            trial.file,
            ctx.first_w + frame,
            window_t[frame],
            peak,
            check.bound,
            settings.gap_fill,
        )
    return out


def clean_trial(
    trial: TrialConfig, settings: CleaningSettings, *, calibration: Mapping[str, Any] | None = None
) -> tuple[pd.DataFrame, CleaningReport]:
    """Read the trial's file and clean it; every error names the trial and the file."""
    try:
        rec = read_recording(trial.file, trial.format, trial=trial.name)
        with naming_read_warnings(rec):
            return clean_recording(rec, trial, settings, calibration=calibration)
    except ArmocapError as exc:
        raise exc.with_context(trial=trial.name, file=trial.file) from exc


__all__ = [
    "SEGMENT_PAIRS",
    "SPLINE_SUPPORT",
    "TIME_REGULAR_TOLERANCE",
    "CleaningReport",
    "Gap",
    "SwapEvent",
    "_Pass",
    "_calibrated_shoulder",
    "_carried_landmarks",
    "_centroid",
    "_check_static_vertical",
    "_clean_series",
    "_closest",
    "_entry_field",
    "_fill_gap",
    "_functional_shoulder",
    "_label_entries",
    "_landmark_bodies",
    "_lowpass",
    "_mean_point",
    "_pair_steps",
    "_resolve_labels",
    "_swap_error",
    "_window_times",
    "check_marker_swaps",
    "clean_recording",
    "clean_trial",
    "marker_order",
    "nan_runs",
    "segment_pairs",
    "static_pose",
    "static_shoulder",
    "window_frames",
]
