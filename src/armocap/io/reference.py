"""A lab's own joint angles (a reference to compare armocap's angles with), read onto the recording's clock.

The UE ADL database's ``<trial>angles.csv`` is the example: one header row of column names
(``Finger Velocity``, ``Scap_X`` .. ``wrist radial-ulnar deviation``), one row per frame, degrees,
and no time column: the rows run from the movement's onset to its offset (3 % of peak finger
velocity, the fingertip marker RFTP), at the marker recording's rate (100 Hz; the file's
``Finger Velocity`` matches RFTP's speed frame by frame, about 20 x its value in m/s).

Time modes (``time``):

``"<column>"``
    A time column of the file, s, taken as the recording's clock.
``{"offset": s}``
    Row ``i`` is at ``offset + i / rate`` (``rate`` required).
``{"onset": marker, "threshold": 0.03, ...}``
    Row ``i`` is at ``onset_s + i / rate``, ``onset_s`` the onset of ``marker``'s speed in the
    recording. The window is found by :func:`armocap.preprocess.onset.movement_window` and passed
    in as ``window=`` (its record): io lies below preprocess, so this module does not run the
    detector itself. ``rate`` defaults to the recording's (``window['rate_hz']`` or the caller's).
    The file's row count must match the window's frames within ``max(tolerance_frames,
    tolerance_fraction x rows)`` (default 5 frames or 20 %): on the UE ADL trials the detector's
    window is 1-17 frames (up to 16 %) longer or shorter than the lab's, the reaches' offsets
    differing most (docs/method.md#movement-onset).

The result: a DataFrame with ``t`` (s, the recording's clock) and one column per mapped armocap
angle name (deg), in the order of ``columns``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from armocap.errors import ConfigError, DataError

ANGLE_NAMES: tuple[str, ...] = (
    "elbow_flexion",
    "forearm_pronation",
    "wrist_flexion",
    "wrist_deviation",
    "shoulder_flexion",
    "shoulder_abduction",
    "shoulder_rotation",
    "shoulder_plane_of_elevation",
    "shoulder_elevation",
    "shoulder_axial_rotation",
)
"""armocap's angle names a reference column can be mapped to."""

REFERENCE_FORMATS = {"csv": ",", "tsv": "\t"}
"""Reference file format -> field separator."""

TOLERANCE_FRAMES = 5
"""Row count - window frames mismatch always tolerated (frames)."""

TOLERANCE_FRACTION = 0.2
"""Row count - window frames mismatch tolerated as a fraction of the file's rows."""


def _read_table(path: Path, format: str, trial: str | None) -> pd.DataFrame:
    if format not in REFERENCE_FORMATS:
        raise ConfigError(
            f"unknown reference format '{format}'; known: {', '.join(REFERENCE_FORMATS)}",
            trial=trial,
            file=path,
            field="reference.format",
        )
    if not path.is_file():
        raise DataError("the reference file does not exist", trial=trial, file=path, field="reference.file")
    try:
        table = pd.read_csv(path, sep=REFERENCE_FORMATS[format], encoding="utf-8-sig")
    except (ValueError, OSError, UnicodeError, pd.errors.ParserError) as error:
        raise DataError(
            f"could not read the reference as {format}: {type(error).__name__}: {error}",
            trial=trial,
            file=path,
            field="reference.format",
        ) from error
    table.columns = [str(c).strip() for c in table.columns]
    if table.empty:
        raise DataError("the reference file holds no rows", trial=trial, file=path, field="reference.file")
    return table


def _numeric(table: pd.DataFrame, column: str, field: str, path: Path, trial: str | None) -> np.ndarray:
    if column not in table.columns:
        raise DataError(
            f"no column '{column}' in the reference; its columns: {', '.join(table.columns)}",
            trial=trial,
            file=path,
            field=field,
        )
    values = pd.to_numeric(table[column], errors="coerce").to_numpy(dtype=np.float64)
    bad = np.flatnonzero(np.isnan(values) & table[column].notna().to_numpy())
    if bad.size:
        raise DataError(
            f"column '{column}' holds a non-numeric cell at data row {int(bad[0]) + 1} "
            f"({table[column].iloc[bad[0]]!r})",
            trial=trial,
            file=path,
            field=field,
        )
    return values


def _rate(rate: float | None, fallback: float | None, path: Path, trial: str | None) -> float:
    value = rate if rate is not None else fallback
    if value is None or not np.isfinite(value) or value <= 0:
        raise ConfigError(
            "the reference has no time column: give its rate (Hz, > 0)",
            trial=trial,
            file=path,
            field="reference.rate",
        )
    return float(value)


def read_reference(
    path: str | os.PathLike[str],
    *,
    format: str = "csv",
    columns: Mapping[str, str],
    time: str | Mapping[str, Any],
    rate: float | None = None,
    window: Mapping[str, Any] | None = None,
    recording_rate: float | None = None,
    tolerance_frames: int = TOLERANCE_FRAMES,
    tolerance_fraction: float = TOLERANCE_FRACTION,
    trial: str | None = None,
) -> pd.DataFrame:
    """Read a lab's angles file onto the recording's clock.

    Parameters
    ----------
    path
        The angles file.
    format
        ``"csv"`` or ``"tsv"``: one header row of column names, then one row per sample.
    columns
        armocap angle name (one of :data:`ANGLE_NAMES`) -> the file's column name.
    time
        A time column's name, ``{"offset": s}`` or ``{"onset": marker, "threshold": ...}`` (see the
        module's docstring).
    rate
        The file's rate (Hz), for the modes without a time column; in the onset mode it defaults
        to ``recording_rate``.
    window
        The onset mode's window: the record of :func:`armocap.preprocess.onset.movement_window`
        on the recording's ``t`` and ``time['onset']``'s positions.
    recording_rate
        The recording's rate (Hz).
    tolerance_frames, tolerance_fraction
        The onset mode's largest row count - window frames mismatch: the larger of the two.
    trial
        For error messages.

    Returns
    -------
    pandas.DataFrame
        ``t`` (s, the recording's clock) and the mapped angle columns (deg); ``attrs['reference']``
        is a JSON-able record: file, time mode, rate, rows, first and last t, the columns mapped and, in the
        onset mode, the window's frames and the mismatch.

    Raises
    ------
    ConfigError
        An unknown angle name, format or time mode, or a missing rate or window.
    DataError
        A missing file or column, a non-numeric cell, a time column that does not increase, or
        a row count that disagrees with the onset window beyond the tolerance.
    """
    path = Path(path)
    if not columns:
        raise ConfigError(
            "map at least one angle to a column", trial=trial, file=path, field="reference.columns"
        )
    for name in columns:
        if name not in ANGLE_NAMES:
            raise ConfigError(
                f"'{name}' is not an armocap angle name; known: {', '.join(ANGLE_NAMES)}",
                trial=trial,
                file=path,
                field=f"reference.columns.{name}",
            )
    table = _read_table(path, format, trial)
    n = len(table)
    out: dict[str, np.ndarray] = {}
    record: dict[str, Any] = {"file": str(path), "format": format, "n_rows": n, "columns": dict(columns)}
    if isinstance(time, str):
        t = _numeric(table, time, "reference.time", path, trial)
        if np.isnan(t).any() or not np.all(np.diff(t) > 0):
            raise DataError(
                f"the time column '{time}' must be present in every row and increase",
                trial=trial,
                file=path,
                field="reference.time",
            )
        record.update(time_mode="column", time_column=time)
    elif isinstance(time, Mapping) and set(time) == {"offset"}:
        hz = _rate(rate, None, path, trial)
        t = float(time["offset"]) + np.arange(n) / hz
        record.update(time_mode="offset", offset_s=float(time["offset"]), rate_hz=hz)
    elif isinstance(time, Mapping) and "onset" in time:
        if window is None:
            raise ConfigError(
                f"the onset of '{time['onset']}' is needed: pass the movement_window record of the recording",
                trial=trial,
                file=path,
                field="reference.time.onset",
            )
        hz = _rate(rate, recording_rate if recording_rate is not None else window.get("rate_hz"), path, trial)
        frames = int(window["n_frames"])
        allowed = max(int(tolerance_frames), int(np.floor(tolerance_fraction * n)))
        if abs(n - frames) > allowed:
            raise DataError(
                f"the reference holds {n} rows but the onset-offset window of '{time['onset']}' holds {frames} "
                f"frames (onset {window['onset_s']:g} s, offset {window['offset_s']:g} s); more than the "
                f"{allowed} frames tolerated apart: another marker, threshold or rate, or not this recording's angles",
                trial=trial,
                file=path,
                field="reference.time.onset",
            )
        t = float(window["onset_s"]) + np.arange(n) / hz
        record.update(
            time_mode="onset",
            marker=time["onset"],
            threshold=window.get("threshold"),
            rate_hz=hz,
            window_frames=[int(window["onset_frame"]), int(window["offset_frame"])],
            n_frames_window=frames,
            rows_minus_frames=n - frames,
            tolerated_frames=allowed,
        )
    else:
        raise ConfigError(
            f"reference.time must be a column name, {{offset: s}} or {{onset: marker, threshold: ...}}, got {time!r}",
            trial=trial,
            file=path,
            field="reference.time",
        )
    out["t"] = t
    for name, column in columns.items():
        out[name] = _numeric(table, column, f"reference.columns.{name}", path, trial)
    record.update(t_first=float(t[0]), t_last=float(t[-1]))
    result = pd.DataFrame(out)
    result.attrs["reference"] = record
    return result
