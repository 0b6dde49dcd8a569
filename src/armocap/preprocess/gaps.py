"""Gap filling and filters of the cleaning: the runs of missing samples, the window's frames, the
spline or linear fill of a gap, the zero-lag Butterworth low-pass, and one series cleaned by them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from armocap.config import CleaningSettings, TrialConfig
from armocap.errors import ArmocapError, DataError
from armocap.preprocess.record import (
    CleaningReport,
    Gap,
)

SPLINE_SUPPORT = 20
"""Valid samples on each side of a gap that the cubic spline is fitted to."""


def nan_runs(missing: np.ndarray) -> list[tuple[int, int]]:
    """Inclusive (first, last) index pairs of the True runs of a boolean array."""
    m = np.asarray(missing, dtype=bool)
    if not m.any():
        return []
    d = np.diff(np.concatenate([[0], m.astype(np.int8), [0]]))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    return list(zip(starts.tolist(), ends.tolist()))


def window_frames(
    times: np.ndarray, window: tuple[float, float], rate: float, field: str = "window"
) -> tuple[int, int]:
    """First and last frame index of ``window`` (s from the first sample, both ends included).

    Raises
    ------
    ArmocapError
        If the window is not inside the recording (``field``: ``window``, or ``static.window``
        and ``calibration.window`` for those recordings' windows).
    """
    rel = np.asarray(times, dtype=float) - float(times[0])
    tol = 0.25 / rate
    duration = float(rel[-1])
    if window[0] < -tol or window[1] > duration + tol:
        raise DataError(
            f"window {window[0]:g}-{window[1]:g} s lies outside the recording, which runs 0-{duration:g} s "
            f"from its first sample",
            field=field,
        )
    idx = np.flatnonzero((rel >= window[0] - tol) & (rel <= window[1] + tol))
    if idx.size < 2:
        raise DataError(f"window {window[0]:g}-{window[1]:g} s holds fewer than 2 samples", field=field)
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
    """Zero-lag Butterworth low-pass of each contiguous run of valid samples.

    The filter is designed with :func:`scipy.signal.butter` as second-order sections
    (``output="sos"``, cut-off given in Hz with ``fs=rate``, i.e. ``cutoff / (rate / 2)`` of the
    Nyquist frequency) and run forward and backward by :func:`scipy.signal.sosfiltfilt`. The
    cut-off is the -3 dB frequency of one pass; the two passes square the magnitude response, so
    the result has zero phase, -6 dB at ``cutoff`` and twice the order (no correction of the
    cut-off for the second pass is applied). Each run is extended by odd reflection
    (``padtype="odd"``) by ``3 (order + 1)`` samples at both ends (the default pad length of
    both :func:`scipy.signal.filtfilt` and :func:`scipy.signal.sosfiltfilt` for this filter); a
    run that is not longer than that is left unfiltered. Missing samples (NaN rows) stay NaN and
    separate the runs.

    Parameters
    ----------
    x
        Shape (n, 3), positions (any length unit), a row NaN where missing.
    rate
        Sample rate, Hz.
    cutoff
        Cut-off frequency, Hz, below ``rate / 2``.
    order
        Order of the Butterworth filter of one pass (>= 1).

    Returns
    -------
    y
        Shape (n, 3), the filtered positions, NaN where ``x`` is.
    skipped
        Number of runs too short to filter (left as they were).
    """
    if cutoff >= rate / 2:
        raise ArmocapError(
            f"low-pass cut-off {cutoff:g} Hz is not below the Nyquist frequency {rate / 2:g} Hz",
            field="cleaning.lowpass.cutoff_hz",
        )
    from scipy.signal import butter, sosfiltfilt  # imported here: the solver jobs never filter

    sos = butter(order, cutoff, fs=rate, output="sos")
    padlen = 3 * (order + 1)
    y = x.copy()
    skipped = 0
    for first, last in nan_runs(~np.isnan(x).any(axis=1)):
        if last - first + 1 <= padlen:
            skipped += 1
            continue
        y[first : last + 1] = sosfiltfilt(sos, x[first : last + 1], axis=0, padtype="odd", padlen=padlen)
    return y, skipped


@dataclass(frozen=True, eq=False)
class _Pass:
    """One cleaning pass: the recording's clock (s) and rate (Hz), the window's first and last
    frame, the trial, the settings, and the report being filled in."""

    times: np.ndarray
    first_w: int
    last_w: int
    rate: float
    trial: TrialConfig
    settings: CleaningSettings
    report: CleaningReport


def _clean_series(
    raw: np.ndarray, name: str, label: str, field_name: str, ctx: _Pass
) -> tuple[np.ndarray, np.ndarray]:
    """One position series (n, 3) of the recording: gaps found, checked, filled; optional low-pass.

    Returns the cleaned series and its filled flags (n,), int8; the gaps go into ``ctx.report``.
    """
    times, first_w, last_w, rate = ctx.times, ctx.first_w, ctx.last_w, ctx.rate
    trial, settings, report = ctx.trial, ctx.settings, ctx.report
    x = raw.copy()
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
        gap = dict(
            marker=name,
            label=label,
            first_frame=first,
            last_frame=last,
            t_first=float(times[first]),
            t_last=float(times[last]),
        )
        if last < first_w or first > last_w:
            report.gaps.append(Gap(**gap, action="outside window"))
            continue
        length_s = (last - first + 1) / rate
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
        x, skipped = _lowpass(x, rate, settings.lowpass.cutoff_hz, settings.lowpass.order)
        if skipped:
            report.notes.append(f"{name}: {skipped} run(s) too short to low-pass, left unfiltered")
    return x, flag
