"""The movement's onset and offset from a marker's speed (a threshold on a fraction of its peak).

The definition (docs/method.md#movement-onset), for the speed ``v`` of one marker:

1. The positions (m) are low-passed, if ``smooth`` is a cut-off in Hz: a 4th-order Butterworth
   filter run forward and backward (zero phase), on each contiguous run of present samples
   separately (a run not longer than the pad length, 15 samples, is left as it is).
2. ``v[i]`` (m/s) is the norm of the central difference ``(x[i+1] - x[i-1]) / (t[i+1] - t[i-1])``
   (one-sided at the ends of a run); NaN where the marker is missing, so a gap is neither above
   nor below the threshold.
3. The peak speed ``v_max`` is the largest finite ``v``; the threshold speed is
   ``threshold * v_max`` (by default 3 %, the UE ADL database's "3 % of peak finger velocity").
4. ``span="whole"`` (the default, the UE ADL convention, which keeps a drinking task's pauses
   inside the window): the onset is the first frame whose speed is at or above the threshold
   speed and the offset the last such frame, i.e. the first upward crossing, which comes before
   (or at) the peak, and the last downward crossing, which comes after it.
   ``span="peak"``: the crossings nearest the peak, i.e. the one sub-movement that holds the peak
   (a gap inside it does not end it).
5. The onset and offset are frames of the recording, their times ``t[frame]``: exact to one frame,
   no interpolation between samples. Both frames are included in the window.

Nothing is random; the same input gives the same window.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from armocap.errors import DataError

DEFAULT_THRESHOLD = 0.03
"""Fraction of the peak speed that marks the onset and offset (UE ADL: 3 % of peak finger velocity)."""

DEFAULT_SMOOTH_HZ = 10.0
"""Cut-off (Hz) of the low-pass applied to the positions before differencing (UE ADL: 10 Hz)."""

FILTER_ORDER = 4
"""Order of one pass of the Butterworth low-pass."""

MIN_PEAK_SPEED = 0.05
"""m/s: a peak speed below this is marker noise (about 0.01-0.02 m/s at 100 Hz), not a movement."""

SPANS = ("whole", "peak")


def _runs(present: np.ndarray) -> list[tuple[int, int]]:
    """Inclusive (first, last) index pairs of the True runs of a boolean array."""
    d = np.diff(np.concatenate([[0], present.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1).tolist(), (np.flatnonzero(d == -1) - 1).tolist()))


def marker_speed(
    t: np.ndarray, positions: np.ndarray, *, smooth: float | None = DEFAULT_SMOOTH_HZ
) -> np.ndarray:
    """The speed (m/s) of one marker, NaN where it is missing (steps 1-2 of the module's definition).

    Parameters
    ----------
    t
        Shape (T,), s, increasing.
    positions
        Shape (T, 3), m, a row NaN where the marker is missing.
    smooth
        Low-pass cut-off in Hz, or None for no low-pass.
    """
    t = np.asarray(t, dtype=np.float64)
    x = np.asarray(positions, dtype=np.float64)
    present = np.isfinite(x).all(axis=1)
    speed = np.full(len(t), np.nan)
    sos = None
    if smooth is not None:
        rate = (len(t) - 1) / (t[-1] - t[0])
        from scipy.signal import butter  # imported here: the solver jobs never filter

        sos = butter(FILTER_ORDER, smooth, fs=rate, output="sos")
    padlen = 3 * (FILTER_ORDER + 1)
    for first, last in _runs(present):
        if last == first:
            continue
        seg = x[first : last + 1]
        if sos is not None and len(seg) > padlen:
            from scipy.signal import sosfiltfilt

            seg = sosfiltfilt(sos, seg, axis=0, padtype="odd", padlen=padlen)
        velocity = np.gradient(seg, t[first : last + 1], axis=0)
        speed[first : last + 1] = np.linalg.norm(velocity, axis=1)
    return speed


def movement_window(
    t: np.ndarray,
    positions: np.ndarray,
    *,
    threshold: float = DEFAULT_THRESHOLD,
    smooth: float | None = DEFAULT_SMOOTH_HZ,
    span: str = "whole",
    min_peak_speed: float = MIN_PEAK_SPEED,
    marker: str | None = None,
    trial: str | None = None,
    file: str | None = None,
    field: str = "window.auto",
) -> tuple[float, float, dict[str, Any]]:
    """The movement's onset and offset (s, the clock of ``t``) from a marker's speed.

    Parameters
    ----------
    t
        Shape (T,), s, the recording's clock, increasing.
    positions
        Shape (T, 3), m, NaN where the marker is missing.
    threshold
        Fraction of the peak speed, in (0, 1); 0.03 as in the UE ADL database.
    smooth
        Low-pass cut-off (Hz) of the positions before differencing; None for none.
    span
        ``"whole"`` (first to last frame above the threshold) or ``"peak"`` (the crossings
        around the peak); see the module's docstring.
    min_peak_speed
        m/s; a smaller peak speed is refused as no movement.
    marker, trial, file, field
        For the record and error messages.

    Returns
    -------
    onset_s, offset_s
        ``t[onset_frame]``, ``t[offset_frame]``.
    record
        JSON-able: threshold, marker, smoothing, span, peak speed and its time, threshold speed,
        onset and offset in s (the clock of ``t``), in s from the first sample (``window_s``, the
        form of a trial's ``window``) and as frames, the window's number of frames, notes.

    Raises
    ------
    DataError
        Bad arguments, the marker missing in every frame, a peak speed below ``min_peak_speed``, or
        the speed at or above the threshold at the first or last present sample (the recording
        starts or ends inside the movement: no crossing to find).
    """
    where = {"trial": trial, "file": file, "field": field}
    name = f"marker '{marker}'" if marker else "the marker"
    t = np.asarray(t, dtype=np.float64)
    x = np.asarray(positions, dtype=np.float64)
    if t.ndim != 1 or x.shape != (len(t), 3):
        raise DataError(f"expected t (T,) and positions (T, 3), got {t.shape} and {x.shape}", **where)
    if not 0.0 < threshold < 1.0:
        raise DataError(f"threshold {threshold:g} is not a fraction of the peak speed in (0, 1)", **where)
    if span not in SPANS:
        raise DataError(f"span '{span}' is not one of {', '.join(SPANS)}", **where)
    if len(t) < 3 or not np.all(np.diff(t) > 0):
        raise DataError("the time stamps must increase over at least 3 samples", **where)
    present = np.isfinite(x).all(axis=1)
    if not present.any():
        raise DataError(
            f"{name} is missing in every frame: no speed to find the movement's onset in", **where
        )
    speed = marker_speed(t, x, smooth=smooth)
    finite = np.isfinite(speed)
    if not finite.any():
        raise DataError(f"{name} is never present in two consecutive frames: no speed", **where)
    peak_frame = int(np.nanargmax(speed))
    peak = float(speed[peak_frame])
    if peak < min_peak_speed:
        raise DataError(
            f"the speed of {name} never exceeds {min_peak_speed:g} m/s (peak {peak:.4g} m/s): no movement "
            f"to find an onset in (threshold {threshold:g} of the peak)",
            **where,
        )
    level = threshold * peak
    above = finite & (speed >= level)
    if span == "whole":
        onset, offset = int(np.flatnonzero(above)[0]), int(np.flatnonzero(above)[-1])
    else:  # the run of frames around the peak that are above the threshold or missing
        below = finite & ~above
        before = np.flatnonzero(below[:peak_frame])
        after = np.flatnonzero(below[peak_frame:])
        onset = int(before[-1]) + 1 if before.size else int(np.flatnonzero(finite)[0])
        offset = peak_frame + int(after[0]) - 1 if after.size else int(np.flatnonzero(finite)[-1])
        while not finite[onset]:
            onset += 1
        while not finite[offset]:
            offset -= 1
    first_present, last_present = int(np.flatnonzero(finite)[0]), int(np.flatnonzero(finite)[-1])
    if onset == first_present or offset == last_present:
        edge = "starts" if onset == first_present else "ends"
        frame = onset if onset == first_present else offset
        raise DataError(
            f"the speed of {name} is at or above {threshold:g} x its peak ({level:.4g} m/s) at its "
            f"{'first' if edge == 'starts' else 'last'} present sample (frame {frame}, "
            f"{speed[frame]:.4g} m/s): the recording {edge} inside the movement, so there is no crossing to "
            "take as the onset/offset; record the rest before and after the movement or give the window",
            **where,
        )
    notes = []
    for label, frame, step in (("onset", onset, -1), ("offset", offset, 1)):
        if not finite[frame + step]:
            notes.append(
                f"the {label} (frame {frame}) is next to a gap of {name}: the crossing may lie inside the gap"
            )
    onset_s, offset_s = float(t[onset]), float(t[offset])
    record = {
        "method": "speed threshold",
        "marker": marker,
        "threshold": float(threshold),
        "smooth_hz": None if smooth is None else float(smooth),
        "span": span,
        "peak_speed_m_s": peak,
        "peak_s": float(t[peak_frame]),
        "peak_frame": peak_frame,
        "threshold_speed_m_s": float(level),
        "onset_s": onset_s,
        "offset_s": offset_s,
        "window_s": [onset_s - float(t[0]), offset_s - float(t[0])],
        "onset_frame": onset,
        "offset_frame": offset,
        "n_frames": offset - onset + 1,
        "notes": notes,
    }
    return onset_s, offset_s, record
