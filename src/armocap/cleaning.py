"""Marker cleaning: the analysed window, model marker names, metres, gaps, optional low-pass.

Produces the contract table ``markers_clean.tsv``: ``t`` (s, the recording's clock),
``<marker>_x, _y, _z`` (m) for the six model markers, ``shoulder_x..z`` (the centroid of the
configured shoulder labels) and ``<marker>_filled`` flags (1 where a gap was filled).

Gaps are found and filled on the whole recording, so a gap at the window's edge is filled from
the samples just outside it; only gaps that reach into the window are checked against the
maximum length.  A gap with no data on one side (at the start or end of the recording) cannot be
interpolated and is left open (NaN) with a note in the report.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from armocap import MODEL_MARKERS
from armocap.clean_table import CLEAN_COLUMNS, marker_array, read_clean  # noqa: F401 (re-exported)
from armocap.config import CleaningSettings, TrialConfig
from armocap.errors import ArmocapError, DataError
from armocap.readers import Recording, read_recording

SPLINE_SUPPORT = 20
"""Valid samples on each side of a gap that the cubic spline is fitted to."""


@dataclass(frozen=True)
class Gap:
    """A run of missing samples of one marker (frame indices into the recording, inclusive)."""

    marker: str
    label: str
    first_frame: int
    last_frame: int
    t_first: float
    t_last: float
    action: str  # 'filled (cubic)', 'filled (linear)', 'left open', 'outside window'

    @property
    def n_frames(self) -> int:
        return self.last_frame - self.first_frame + 1


@dataclass
class CleaningReport:
    """What cleaning did, for the log and the report (JSON-able via :meth:`to_dict`)."""

    trial: str
    file: str
    format: str
    source_units: str
    rate: float
    n_frames_recording: int
    window: tuple[float, float]
    window_frames: tuple[int, int]
    gaps: list[Gap] = field(default_factory=list)
    lowpass: str = "off"
    shoulder_spread_m: float = float("nan")
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "trial": self.trial,
            "file": self.file,
            "format": self.format,
            "source_units": self.source_units,
            "rate_hz": self.rate,
            "n_frames_recording": self.n_frames_recording,
            "window_s": list(self.window),
            "window_frames": list(self.window_frames),
            "n_frames_window": self.window_frames[1] - self.window_frames[0] + 1,
            "gaps": [
                {
                    "marker": g.marker,
                    "label": g.label,
                    "first_frame": g.first_frame,
                    "last_frame": g.last_frame,
                    "n_frames": g.n_frames,
                    "t_first": g.t_first,
                    "t_last": g.t_last,
                    "action": g.action,
                }
                for g in self.gaps
            ],
            "lowpass": self.lowpass,
            "shoulder_spread_m": self.shoulder_spread_m,
            "notes": list(self.notes),
        }

    def lines(self) -> list[str]:
        """Human-readable log lines."""
        out = [
            f"trial {self.trial}: {self.file} ({self.format}, {self.source_units} -> m, {self.rate:g} Hz, "
            f"{self.n_frames_recording} frames)",
            f"window {self.window[0]:g}-{self.window[1]:g} s = frames {self.window_frames[0]}-{self.window_frames[1]} "
            f"({self.window_frames[1] - self.window_frames[0] + 1} samples)",
        ]
        if not self.gaps:
            out.append("no gaps")
        for g in self.gaps:
            out.append(
                f"gap {g.marker} ({g.label}): frames {g.first_frame}-{g.last_frame} "
                f"({g.n_frames} samples, {g.t_first:.3f}-{g.t_last:.3f} s): {g.action}"
            )
        out.append(f"low-pass: {self.lowpass}")
        out.append(f"shoulder centre spread over the window (max distance from its mean): {1000 * self.shoulder_spread_m:.2f} mm")
        out += [f"note: {n}" for n in self.notes]
        return out


def nan_runs(missing: np.ndarray) -> list[tuple[int, int]]:
    """Inclusive (first, last) index pairs of the True runs of a boolean array."""
    m = np.asarray(missing, dtype=bool)
    if not m.any():
        return []
    d = np.diff(np.concatenate([[0], m.astype(np.int8), [0]]))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    return list(zip(starts.tolist(), ends.tolist()))


def window_frames(times: np.ndarray, window: tuple[float, float], rate: float) -> tuple[int, int]:
    """First and last frame index of ``window`` (s from the first sample, both ends included).

    Raises
    ------
    ArmocapError
        If the window is not inside the recording (field ``window``).
    """
    rel = np.asarray(times, dtype=float) - float(times[0])
    tol = 0.25 / rate
    duration = float(rel[-1])
    if window[0] < -tol or window[1] > duration + tol:
        raise DataError(
            f"window {window[0]:g}-{window[1]:g} s lies outside the recording, which runs 0-{duration:g} s "
            f"from its first sample",
            field="window",
        )
    idx = np.flatnonzero((rel >= window[0] - tol) & (rel <= window[1] + tol))
    if idx.size < 2:
        raise DataError(f"window {window[0]:g}-{window[1]:g} s holds fewer than 2 samples", field="window")
    return int(idx[0]), int(idx[-1])


def _fill_gap(t: np.ndarray, x: np.ndarray, first: int, last: int, method: str) -> np.ndarray:
    """Interpolated values (n_gap, 3) for the gap first..last of series x (n, 3)."""
    valid = ~np.isnan(x).any(axis=1)
    before = np.flatnonzero(valid[:first])[-SPLINE_SUPPORT:]
    after = last + 1 + np.flatnonzero(valid[last + 1 :])[:SPLINE_SUPPORT]
    support = np.concatenate([before, after])
    from scipy.interpolate import CubicSpline  # imported here: the solver jobs never fill gaps

    tq = t[first : last + 1]
    if method == "linear" or support.size < 4:
        return np.column_stack([np.interp(tq, t[support], x[support, i]) for i in range(3)])
    return CubicSpline(t[support], x[support], axis=0)(tq)


def _lowpass(x: np.ndarray, rate: float, cutoff: float, order: int) -> tuple[np.ndarray, int]:
    """Zero-lag Butterworth filter applied to each contiguous valid run; returns (y, runs skipped)."""
    if cutoff >= rate / 2:
        raise ArmocapError(
            f"low-pass cut-off {cutoff:g} Hz is not below the Nyquist frequency {rate / 2:g} Hz",
            field="cleaning.lowpass.cutoff_hz",
        )
    from scipy.signal import butter, filtfilt  # imported here: the solver jobs never filter

    b, a = butter(order, cutoff / (rate / 2))
    padlen = 3 * max(len(a), len(b))
    y = x.copy()
    skipped = 0
    for first, last in nan_runs(~np.isnan(x).any(axis=1)):
        if last - first + 1 <= padlen:
            skipped += 1
            continue
        y[first : last + 1] = filtfilt(b, a, x[first : last + 1], axis=0)
    return y, skipped


def _closest(label: str, labels: tuple[str, ...]) -> str:
    close = difflib.get_close_matches(label, labels, n=1, cutoff=0.3)
    return f"; closest match: '{close[0]}'" if close else ""


def clean_recording(
    rec: Recording, trial: TrialConfig, settings: CleaningSettings
) -> tuple[pd.DataFrame, CleaningReport]:
    """Clean one recording for one trial (see the module docstring for what is done).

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
    for model_name, label in [*trial.markers.items(), *[(f"shoulder[{i}]", s) for i, s in enumerate(trial.shoulder)]]:
        if label not in rec.labels:
            field_name = f"markers.{model_name}" if not model_name.startswith("shoulder") else "shoulder"
            raise DataError(
                f"label '{label}' is not in the file{_closest(label, rec.labels)}; "
                f"labels present: {', '.join(rec.labels)}",
                trial=trial.name,
                file=trial.file,
                field=field_name,
            )
    series: dict[str, np.ndarray] = {}
    filled: dict[str, np.ndarray] = {}
    names = [*MODEL_MARKERS, *[f"shoulder[{i}]" for i in range(len(trial.shoulder))]]
    labels = [*(trial.markers[m] for m in MODEL_MARKERS), *trial.shoulder]
    positions = rec.positions(labels)
    for j, (name, label) in enumerate(zip(names, labels)):
        x = positions[:, j, :].copy()
        field_name = f"markers.{name}" if name in MODEL_MARKERS else "shoulder"
        if np.isnan(x[first_w : last_w + 1]).any(axis=1).all():
            raise DataError(
                f"marker '{name}' (label '{label}') is missing for the whole window "
                f"{trial.window[0]:g}-{trial.window[1]:g} s",
                trial=trial.name,
                file=trial.file,
                field=field_name,
            )
        flag = np.zeros(len(x), dtype=np.int8)
        for first, last in nan_runs(np.isnan(x).any(axis=1)):
            x[first : last + 1] = np.nan  # a partly missing sample counts as missing
            gap = dict(marker=name, label=label, first_frame=first, last_frame=last,
                       t_first=float(times[first]), t_last=float(times[last]))
            if last < first_w or first > last_w:
                report.gaps.append(Gap(**gap, action="outside window"))
                continue
            length_s = (last - first + 1) / rec.rate
            if settings.gap_fill == "none":
                report.gaps.append(Gap(**gap, action="left open"))
                continue
            if length_s > settings.max_gap + 1e-9:
                raise DataError(
                    f"gap of marker '{name}' (label '{label}') at frames {first}-{last} "
                    f"({times[first]:.3f}-{times[last]:.3f} s, {last - first + 1} samples = {length_s:.3f} s) "
                    f"is longer than the maximum fillable gap {settings.max_gap:g} s; raise "
                    f"cleaning.max_gap, set cleaning.gap_fill: none to leave it open, or shorten the window",
                    trial=trial.name,
                    file=trial.file,
                    field=field_name,
                )
            if first == 0 or last == len(x) - 1:
                report.gaps.append(Gap(**gap, action="left open (no data on one side)"))
                continue
            x[first : last + 1] = _fill_gap(times, x, first, last, settings.gap_fill)
            flag[first : last + 1] = 1
            report.gaps.append(Gap(**gap, action=f"filled ({settings.gap_fill})"))
        if settings.lowpass.enabled:
            x, skipped = _lowpass(x, rec.rate, settings.lowpass.cutoff_hz, settings.lowpass.order)
            if skipped:
                report.notes.append(f"{name}: {skipped} run(s) too short to low-pass, left unfiltered")
        series[name] = x
        filled[name] = flag
    if settings.lowpass.enabled:
        report.lowpass = (
            f"zero-lag Butterworth, order {settings.lowpass.order} (x2 passes), cut-off {settings.lowpass.cutoff_hz:g} Hz"
        )
    sl = slice(first_w, last_w + 1)
    shoulder = np.stack([series[f"shoulder[{i}]"][sl] for i in range(len(trial.shoulder))])
    with np.errstate(invalid="ignore"):
        shoulder_centre = np.nanmean(shoulder, axis=0) if np.isnan(shoulder).any() else shoulder.mean(axis=0)
    if np.isnan(shoulder_centre).any():
        raise DataError(
            "the shoulder centre is undefined at some frames (all shoulder labels missing)",
            trial=trial.name,
            file=trial.file,
            field="shoulder",
        )
    if np.isnan(shoulder).any():
        report.notes.append("shoulder centroid taken over the labels present where some were missing")
    report.shoulder_spread_m = float(np.linalg.norm(shoulder_centre - shoulder_centre.mean(axis=0), axis=1).max())
    offset = np.asarray(trial.hand_offset, dtype=float)
    cols: dict[str, np.ndarray] = {"t": times[sl]}
    for name in MODEL_MARKERS:
        x = series[name][sl] - (offset if name == "hand" else 0.0)
        for i, ax in enumerate("xyz"):
            cols[f"{name}_{ax}"] = x[:, i]
    for i, ax in enumerate("xyz"):
        cols[f"shoulder_{ax}"] = shoulder_centre[:, i]
    for name in MODEL_MARKERS:
        cols[f"{name}_filled"] = filled[name][sl]
    return pd.DataFrame(cols), report


def clean_trial(trial: TrialConfig, settings: CleaningSettings) -> tuple[pd.DataFrame, CleaningReport]:
    """Read the trial's file and clean it; every error names the trial and the file."""
    try:
        rec = read_recording(trial.file, trial.format, trial=trial.name)
        return clean_recording(rec, trial, settings)
    except ArmocapError as exc:
        raise exc.with_context(trial=trial.name, file=trial.file) from exc
