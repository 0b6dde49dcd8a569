"""The calibration stage's input: its frames read and cleaned as the motion window is.

The calibration recording (``trials.<trial>.calibration``: a recording of its own, the static
trial or the motion window) is cleaned with the trial's own label mapping and cleaning settings
(:func:`armocap.preprocess.cleaning.clean_recording`), its gaps left open (a frame where a marker
is missing lacks that marker, whatever the gap's length), with the technical markers that
``calibration.segments`` names cleaned beside the model markers; the shoulder labels are read
raw.  Every error names the trial, the calibration file and the field.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from armocap.calibration.stage import CalibrationData, select_frames
from armocap.config import CleaningSettings, MarkerSpec, TrialConfig
from armocap.errors import ArmocapError, DataError
from armocap.io.readers import naming_read_warnings, read_recording
from armocap.io.tables import marker_array, shoulder_path
from armocap.preprocess.cleaning import _resolve_labels, clean_recording, window_frames

__all__ = ["calibration_recording", "motion_labels", "read_calibration", "shoulder_labels"]

TECH_PREFIX = "tech_"
"""Names of the technical markers in the calibration's clean table: ``tech_<body>_<i>``."""


def calibration_recording(trial: TrialConfig) -> tuple[Path, str | None, tuple[float, float] | None, str]:
    """(file, format, window or None for the whole file, field) of the trial's calibration frames."""
    cal = trial.calibration
    assert cal is not None
    field = f"trials.{trial.name}.calibration"
    if cal.source == "calibration":
        assert cal.file is not None
        return cal.file, cal.format, cal.window, f"{field}.file"
    if cal.source == "static":
        assert trial.static is not None
        return (
            trial.static.file,
            trial.static.format,
            cal.window or trial.static.window,
            f"trials.{trial.name}.static",
        )
    return trial.file, trial.format, cal.window or trial.window, f"trials.{trial.name}.file"


def _calibration_trial(
    trial: TrialConfig, file: Path, fmt: str | None, window: tuple[float, float]
) -> TrialConfig:
    """The trial as the calibration recording's cleaning sees it: its file and window, the
    technical markers added (weight 0), the shoulder's centre from the labels (a calibrated
    centre comes from this very stage), no fixed-shoulder motion limit."""
    cal = trial.calibration
    assert cal is not None
    specs = dict(trial.specs)
    for body, labels in cal.segments.items():
        for i, label in enumerate(labels):
            specs[f"{TECH_PREFIX}{body}_{i}"] = MarkerSpec(
                label=label, body=body, source="motion", weight=0.0
            )
    spec = trial.shoulder_spec
    if spec is not None and spec.centre == "calibrated":
        spec = dataclasses.replace(spec, centre="centroid")
    return dataclasses.replace(
        trial,
        file=file,
        format=fmt,
        window=window,
        marker_specs=specs,
        markers={m: s.label for m, s in specs.items()},
        shoulder_spec=spec,
        shoulder_max_motion=None,
    )


def _technical_field(field: str, trial: TrialConfig) -> str:
    """``markers.tech_<body>_<i>`` in a cleaning error, as the config names it:
    ``trials.<trial>.calibration.segments.<body>[<i>]``."""
    import re

    return re.sub(
        rf"markers\.{TECH_PREFIX}([a-z_]+?)_(\d+)",
        lambda m: f"trials.{trial.name}.calibration.segments.{m.group(1)}[{m.group(2)}]",
        field,
    )


def shoulder_labels(
    trial: TrialConfig, file: Path, fmt: str | None, window: tuple[float, float]
) -> np.ndarray:
    """The shoulder labels' raw positions over ``window`` of ``file``, shape (n, n_labels, 3), m."""
    rec = read_recording(file, fmt, trial=trial.name)
    entries = [(f"shoulder[{i}]", label) for i, label in enumerate(trial.shoulder)]
    resolved, _ = _resolve_labels(rec, trial, entries, file=file)
    first, last = window_frames(rec.times(), window, rec.rate)
    return rec.positions([resolved[n] for n, _ in entries])[first : last + 1]


def read_calibration(
    trial: TrialConfig, settings: CleaningSettings
) -> tuple[CalibrationData, pd.DataFrame, int, dict[str, Any]]:
    """The calibration frames of ``trial``: (data, the selected frames' clean table, the reference
    frame's index in them, the cleaning summary).

    The frames used are at most ``calibration.frames``, evenly spread over the window's frames
    in which the trunk has a pose; the reference frame is the first of them in which every model
    marker is measured (not gap-filled).

    Raises
    ------
    DataError
        A recording, label, window or gap the cleaning refuses (naming the calibration's file and
        field), or no frame with every model marker.
    """
    cal = trial.calibration
    assert cal is not None
    file, fmt, window, field = calibration_recording(trial)
    try:
        rec = read_recording(file, fmt, trial=trial.name)
        if window is None:
            t = rec.times()
            window = (0.0, float(t[-1] - t[0]))
        ctrial = _calibration_trial(trial, file, fmt, window)
        # gaps left open: a filled sample counts as missing here anyway, so a gap of any length
        # only leaves frames out, and a frame without shoulder labels is simply not used
        open_gaps = dataclasses.replace(settings, gap_fill="none")
        with naming_read_warnings(rec):
            clean, report = clean_recording(rec, ctrial, open_gaps, allow_undefined_shoulder=True)
            labels = shoulder_labels(trial, file, fmt, window)
    except ArmocapError as exc:
        if exc.field and TECH_PREFIX in exc.field:  # name the config's own key
            exc = type(exc)(
                exc.message, trial=exc.trial, file=exc.file, field=_technical_field(exc.field, trial)
            )
        raise exc.with_context(trial=trial.name, file=str(file), field=field) from exc
    order = [n for n in clean.columns if n.endswith("_filled")]
    clean_names = [n[: -len("_filled")] for n in order]
    model_names = tuple(n for n in clean_names if not n.startswith(TECH_PREFIX))
    markers = marker_array(clean, names=model_names)
    filled = np.stack([clean[f"{n}_filled"].to_numpy() for n in model_names], axis=1).astype(bool)
    measured = np.where(filled[:, :, None], np.nan, markers)
    technical: dict[str, np.ndarray] = {}
    technical_labels: dict[str, tuple[str, ...]] = {}
    for body, tlabels in cal.segments.items():  # gap-filled samples are missing here too
        cols = [f"{TECH_PREFIX}{body}_{i}" for i in range(len(tlabels))]
        tfilled = np.stack([clean[f"{n}_filled"].to_numpy() for n in cols], axis=1).astype(bool)
        technical[body] = np.where(tfilled[:, :, None], np.nan, marker_array(clean, names=cols))
        technical_labels[body] = tuple(tlabels)
    complete = np.isfinite(measured).all(axis=(1, 2))
    if not complete.any():
        raise DataError(
            "no calibration frame has every model marker measured, which the reference pose needs",
            trial=trial.name,
            file=str(file),
            field=field,
        )
    trunk_ok = np.isfinite(labels).all(axis=2).sum(axis=1) >= min(3, labels.shape[1])
    pick = select_frames(trunk_ok, cal.frames)
    first_complete = int(np.flatnonzero(complete & trunk_ok)[0]) if (complete & trunk_ok).any() else None
    if first_complete is None:
        raise DataError(
            "no calibration frame has every model marker measured and the shoulder labels present",
            trial=trial.name,
            file=str(file),
            field=field,
        )
    if first_complete not in pick:
        pick = np.sort(np.append(pick, first_complete))
    ref = int(np.flatnonzero(pick == first_complete)[0])
    summary = report.to_dict()
    data = CalibrationData(
        times=clean["t"].to_numpy()[pick],
        markers=measured[pick],
        marker_names=model_names,
        shoulder_labels=labels[pick],
        shoulder_path=shoulder_path(clean)[pick],
        technical={b: x[pick] for b, x in technical.items()},
        technical_labels=technical_labels,
        source=cal.source,
        file=str(file),
        window=window,
        n_frames_window=len(clean),
        shoulder_record=summary.get("shoulder") or {},
    )
    model_clean = clean.iloc[pick].reset_index(drop=True)
    keep = ["t", *(f"{n}_{a}" for n in model_names for a in "xyz"), "shoulder_x", "shoulder_y", "shoulder_z"]
    keep += [f"{n}_filled" for n in model_names]
    return data, model_clean[keep], ref, summary


def motion_labels(trial: TrialConfig) -> np.ndarray:
    """The shoulder labels over the motion window, shape (N+1, n_labels, 3), m."""
    try:
        return shoulder_labels(trial, trial.file, trial.format, trial.window)
    except ArmocapError as exc:
        raise exc.with_context(
            trial=trial.name, file=str(trial.file), field=f"trials.{trial.name}.shoulder"
        ) from exc
