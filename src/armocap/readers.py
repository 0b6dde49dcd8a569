"""Readers for optical motion-capture recordings.

Four formats are read into one tidy table (:class:`Recording`):

``optitrack_csv``
    OptiTrack Motive CSV export (the 1.2x Format Versions, e.g. 1.21 .. 1.25; others are
    refused): a first line of
    comma-separated ``key,value`` header pairs, an empty line, the description rows ``Type``,
    ``Name``, ``ID`` (Motive 3 may add ``Parent``), the component row (``Rotation``, ``Position``,
    ``Mean Marker Error``, ``Marker Quality``), the axis row ``Frame,Time (Seconds),X,Y,Z,...``
    and the data rows; occluded samples are empty cells.
``c3d``
    C3D (integer or float storage), read with :mod:`ezc3d`.
``trc``
    OpenSim / Motion Analysis TRC (``PathFileType 4``), tab-separated.
``vicon_csv``
    Vicon Nexus CSV export, its 'Trajectories' section (``Subject:Marker`` labels, a units
    row); never chosen from the extension, which ``.csv`` gives to ``optitrack_csv``.

Every problem with a file raises :class:`~armocap.errors.DataError` naming the trial, the file and
the header field, column or marker involved.
"""

from __future__ import annotations

import csv
import difflib
import io
import os
import re
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from armocap.errors import DataError

FORMATS: tuple[str, ...] = ("optitrack_csv", "c3d", "trc", "vicon_csv")
"""The recording formats :func:`read_recording` understands."""

EXTENSIONS: dict[str, str] = {".csv": "optitrack_csv", ".c3d": "c3d", ".trc": "trc"}
"""File extension (lower case) -> format, used when no format is given."""

LENGTH_UNITS: dict[str, float] = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
"""Length unit -> metres per unit."""

RATE_TOLERANCE = 0.01
"""Largest relative disagreement allowed between the header frame rate and the time column."""

MOTIVE_FORMAT_VERSION = re.compile(r"1\.2[0-9]*")
"""The 'Format Version' values whose layout this reader implements (the 1.2x family, e.g. 1.21
.. 1.25); a file of another version is refused rather than read by guesswork."""

MAX_ABS_COORDINATE_M = 1e6
"""Largest coordinate magnitude (m) read as a position; larger values are damaged cells. It is
far beyond any capture volume, even in millimetres declared as metres (which personalisation
refuses as implausible segment lengths)."""

MAX_ABS_TIME_S = 1e9
"""Largest time stamp magnitude (s, about 32 years) read as a time."""

_NUMBER_CHARS = frozenset("0123456789.+-eE") | frozenset("naifty") | frozenset("NAIFTY")
"""Characters a number cell may hold (digits, sign, point, exponent, 'nan', 'inf(inity)')."""

_UNIT_NAMES = {"millimeters": "mm", "centimeters": "cm", "meters": "m", "millimetres": "mm",
               "centimetres": "cm", "metres": "m", "mm": "mm", "cm": "cm", "m": "m"}
_C3D_ERRORS = (RuntimeError, OSError, ValueError, IndexError, TypeError, MemoryError)
_PARSE_ERRORS = (ValueError, IndexError, KeyError, TypeError, OSError, UnicodeError,
                 ArithmeticError, MemoryError, csv.Error)


# --------------------------------------------------------------------------------------------
# The recording
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Recording:
    """One motion-capture recording as a tidy long table.

    Attributes
    ----------
    data
        Columns ``frame`` (int64, 0-based index in file order), ``t`` (float64, s, the file's own
        clock), ``label`` (str), ``x``, ``y``, ``z`` (float64, m, NaN where occluded); sorted by
        frame, then by label in file order; ``n_frames * n_labels`` rows.
    rate
        Frame rate in Hz from the header (cross-checked against the time column).
    labels
        Marker labels in file order.
    path
        The file read.
    format
        One of :data:`FORMATS`.
    source_units
        The length unit the file declared: ``'mm'``, ``'cm'`` or ``'m'``.
    meta
        Anything else useful from the header (take name, software, rigid bodies, analog data...).
        ``meta['trial']`` is the trial name given to the reader, if any; ``meta['time_field']``
        names the column or parameter the times come from (for messages).
    """

    data: pd.DataFrame
    rate: float
    labels: tuple[str, ...]
    path: Path
    format: str
    source_units: str
    meta: dict[str, Any]

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return len(self.data) // max(len(self.labels), 1)

    def times(self) -> np.ndarray:
        """Time of each frame.

        Returns
        -------
        numpy.ndarray
            Shape (n_frames,), s, the file's own clock.
        """
        return self.data["t"].to_numpy(dtype=np.float64)[:: len(self.labels)].copy()

    def positions(self, labels: Sequence[str]) -> np.ndarray:
        """Marker positions for the given labels.

        Parameters
        ----------
        labels
            Marker labels, in the order wanted (a single string is taken as one label).

        Returns
        -------
        numpy.ndarray
            Shape (n_frames, len(labels), 3), m, NaN where the marker is occluded.

        Raises
        ------
        DataError
            A label is not in the recording; the message lists the labels present and the
            closest match.
        """
        wanted = [labels] if isinstance(labels, str) else list(labels)
        index = {label: i for i, label in enumerate(self.labels)}
        resolved = [self.resolve_label(label) for label in wanted]
        xyz = self.data[["x", "y", "z"]].to_numpy(dtype=np.float64)
        xyz = xyz.reshape(self.n_frames, len(self.labels), 3)
        return xyz[:, [index[label] for label in resolved], :].copy()

    def resolve_label(self, label: str, field: str | None = None) -> str:
        """The file's label that a configured label names (see :func:`match_label`).

        Parameters
        ----------
        label
            A label as configured: the file's label itself, or the part after a subject or
            asset prefix (``RElbowIn`` for ``Subject1:RElbowIn``).
        field
            The error's field (default: ``label``).

        Raises
        ------
        DataError
            No label matches (the message lists the labels present and the closest match), or
            several do (labels of two subjects or assets).
        """
        matches = match_label(label, self.labels)
        if len(matches) == 1:
            return matches[0]
        context = {"trial": self.meta.get("trial"), "file": self.path, "field": field or label}
        if matches:
            raise DataError(ambiguous_label_message(label, matches), **context)
        hint = _closest_hint(label, self.labels)
        raise DataError(f"marker '{label}' is not in this recording{hint}; "
                        f"labels present: {', '.join(self.labels)}", **context)


def match_label(label: str, labels: Sequence[str]) -> list[str]:
    """The labels of a file that a configured label can name.

    A label names itself; failing that, it names every label that ends in ``':' + label``:
    Vicon Nexus prefixes each marker with its subject (``Subject1:RElbowIn``), Motive names rigid
    body markers ``Body:Marker1``. One match is unambiguous (cleaning reports it); several mean
    the file holds two subjects or assets with that marker, and the full label must be given.

    Returns
    -------
    list of str
        ``[label]`` for an exact match, else the prefixed matches in file order (maybe none).
    """
    if label in labels:
        return [label]
    return [candidate for candidate in labels if candidate.endswith(":" + label)]


def ambiguous_label_message(label: str, matches: Sequence[str]) -> str:
    """The message for a configured label that several of a file's labels end in."""
    listed = " and ".join(f"'{m}'" for m in matches)
    return (f"label '{label}' is ambiguous: the file holds {listed} (labels of {len(matches)} "
            f"subjects or assets); write the full label, e.g. '{matches[0]}'")


# --------------------------------------------------------------------------------------------
# Public entry points
# --------------------------------------------------------------------------------------------


def detect_format(
    path: str | os.PathLike[str], format: str | None = None, *, trial: str | None = None
) -> str:
    """Decide the format of a recording file.

    Parameters
    ----------
    path
        The recording file.
    format
        An explicit format (one of :data:`FORMATS`); it wins over the extension.
    trial
        Trial name for error messages.

    Returns
    -------
    str
        One of :data:`FORMATS`.

    Raises
    ------
    DataError
        The explicit format is unknown, or the extension is not one of :data:`EXTENSIONS`.
    """
    if format is not None:
        if format in FORMATS:
            return format
        raise DataError(
            f"unknown recording format '{format}'{_closest_hint(format, FORMATS)}; "
            f"known formats: {', '.join(FORMATS)}",
            trial=trial,
            file=path,
            field="format",
        )
    suffix = Path(path).suffix.lower()
    if suffix in EXTENSIONS:
        return EXTENSIONS[suffix]
    known = ", ".join(f"{ext} ({fmt})" for ext, fmt in EXTENSIONS.items())
    raise DataError(
        f"cannot tell the recording format from the extension '{suffix or '(none)'}'; "
        f"use one of {known} or give the format explicitly",
        trial=trial,
        file=path,
        field="format",
    )


def read_recording(
    path: str | os.PathLike[str], format: str | None = None, *, trial: str | None = None
) -> Recording:
    """Read a motion-capture recording.

    Parameters
    ----------
    path
        The recording file.
    format
        One of :data:`FORMATS`; by default taken from the extension (:func:`detect_format`).
    trial
        Trial name, used in error messages and kept as ``meta['trial']``.

    Returns
    -------
    Recording
        Positions in metres, NaN where occluded.

    Raises
    ------
    DataError
        The file is missing, empty, of an unknown format, malformed or inconsistent.
    """
    path = Path(path)
    fmt = detect_format(path, format, trial=trial)
    _check_file(path, trial)
    readers = {"optitrack_csv": _read_optitrack_csv, "c3d": _read_c3d, "trc": _read_trc,
               "vicon_csv": _read_vicon_csv}
    try:
        recording = readers[fmt](path)
    except DataError as error:
        raise error.with_context(trial=trial, file=path) from error
    except _PARSE_ERRORS as error:  # a case the checks above did not foresee: keep the context
        raise DataError(
            f"could not read the file as {fmt}: {type(error).__name__}: {error}",
            trial=trial,
            file=path,
            field="format",
        ) from error
    recording.meta["trial"] = trial
    return recording


# --------------------------------------------------------------------------------------------
# Shared helpers
# --------------------------------------------------------------------------------------------


def _closest_hint(word: str, choices: Sequence[str]) -> str:
    """Return ``" (closest match: 'x')"`` for the closest of ``choices`` to ``word``, or ``""``."""
    match = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.0)
    return f" (closest match: '{match[0]}')" if match else ""


def _check_file(path: Path, trial: str | None) -> None:
    """Raise DataError unless ``path`` is an existing, non-empty regular file."""
    if not path.exists():
        raise DataError("file not found; check the path in the config", trial=trial, file=path,
                        field="path")
    if not path.is_file():
        raise DataError("path is not a regular file", trial=trial, file=path, field="path")
    if path.stat().st_size == 0:
        raise DataError("file is empty (0 bytes); re-export the recording", trial=trial,
                        file=path, field="path")


def _read_text(path: Path) -> str:
    """Read a text export (UTF-8 with optional BOM, else Latin-1); refuse binary files."""
    raw = path.read_bytes()
    if b"\x00" in raw[:65536]:
        raise DataError("file is binary, not a text export; check the format", field="format")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    if not text.strip():
        raise DataError("file holds only white space; re-export the recording", field="path")
    return text


def _tidy(times: np.ndarray, labels: Sequence[str], xyz_m: np.ndarray) -> pd.DataFrame:
    """Build the tidy long table.

    Parameters
    ----------
    times
        Shape (n_frames,), s.
    labels
        n_labels marker labels.
    xyz_m
        Shape (n_frames, n_labels, 3), m.

    Returns
    -------
    pandas.DataFrame
        Columns frame, t, label, x, y, z (see :class:`Recording`).
    """
    n_frames, n_labels = xyz_m.shape[:2]
    return pd.DataFrame(
        {
            "frame": np.repeat(np.arange(n_frames, dtype=np.int64), n_labels),
            "t": np.repeat(np.asarray(times, dtype=np.float64), n_labels),
            "label": np.tile(np.array(list(labels), dtype=object), n_frames),
            "x": xyz_m[:, :, 0].reshape(-1).astype(np.float64),
            "y": xyz_m[:, :, 1].reshape(-1).astype(np.float64),
            "z": xyz_m[:, :, 2].reshape(-1).astype(np.float64),
        }
    )


def _check_magnitude(xyz_m: np.ndarray, labels: Sequence[str], where: Sequence[str]) -> None:
    """Refuse coordinates beyond :data:`MAX_ABS_COORDINATE_M` (damaged cells, not positions).

    Parameters
    ----------
    xyz_m
        Shape (n_frames, n_labels, 3), m, NaN in gaps.
    labels
        n_labels marker labels (the error's field).
    where
        n_frames descriptions of each frame for messages (e.g. ``"line 12"``, ``"frame 3"``).
    """
    with np.errstate(invalid="ignore"):
        huge = np.abs(xyz_m) > MAX_ABS_COORDINATE_M
    if huge.any():
        frame, label, axis = np.argwhere(huge)[0]
        raise DataError(f"coordinate {xyz_m[frame, label, axis]:g} m of marker "
                        f"'{labels[label]}' {'XYZ'[axis]} at {where[frame]} is beyond "
                        f"+-{MAX_ABS_COORDINATE_M:g} m: not a position in a capture volume "
                        f"(a damaged cell?)", field=labels[label])


def _parse_rate(value: str | float | None, field: str) -> float:
    """Parse a frame rate in Hz; raise DataError unless it is a finite positive number."""
    try:
        rate = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise DataError(f"frame rate '{value}' is not a number", field=field) from None
    if not np.isfinite(rate) or rate <= 0:
        raise DataError(f"frame rate must be a positive number of Hz, got '{value}'", field=field)
    return rate


def _check_unique(labels: Sequence[str], field: str) -> None:
    """Raise DataError if a label occurs twice."""
    seen: set[str] = set()
    for label in labels:
        if label in seen:
            raise DataError(f"marker label '{label}' occurs more than once; labels must be unique",
                            field=field)
        seen.add(label)


def _check_time_column(times: np.ndarray, rate: float, lines: np.ndarray, *, time_field: str,
                       rate_field: str) -> None:
    """Check that times increase strictly and agree with the header frame rate.

    Parameters
    ----------
    times
        Shape (n_frames,), s.
    rate
        Header frame rate, Hz.
    lines
        Shape (n_frames,), the 1-based line of each frame in the file.
    time_field, rate_field
        Names of the time column and of the header rate field, for messages.

    Notes
    -----
    The rate is accepted if either the median step or the mean step over the whole recording is
    within :data:`RATE_TOLERANCE` of ``1/rate``: the median is robust to dropped frames, the mean
    to time stamps rounded to few decimals.
    """
    if times.size < 2:
        return
    steps = np.diff(times)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        pairs = "; ".join(
            f"frames {i} and {i + 1} (lines {lines[i]} and {lines[i + 1]}): "
            f"{times[i]:.6g} s then {times[i + 1]:.6g} s"
            for i in bad[:3]
        )
        more = f" and {bad.size - 3} more" if bad.size > 3 else ""
        kind = "duplicated" if np.all(steps[bad] == 0) else "duplicated or decreasing"
        raise DataError(f"{kind} time stamps at {pairs}{more}; time must increase strictly",
                        field=time_field)
    median_dt = float(np.median(steps))
    mean_dt = float((times[-1] - times[0]) / (times.size - 1))
    expected = 1.0 / rate
    if min(abs(median_dt - expected), abs(mean_dt - expected)) > RATE_TOLERANCE * expected:
        raise DataError(
            f"the header says {rate:g} Hz (step {expected * 1e3:.4g} ms) but the time column "
            f"'{time_field}' steps by a median of {median_dt * 1e3:.4g} ms "
            f"({1.0 / median_dt:.4g} Hz); fix the header or re-export the recording",
            field=rate_field,
        )


def _to_numbers(cells: np.ndarray, names: Sequence[str], fields: Sequence[str],
                lines: np.ndarray, columns: np.ndarray,
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Convert a block of text cells to numbers.

    Parameters
    ----------
    cells
        Shape (n_rows, n_cols), str.
    names
        n_cols column descriptions for messages (e.g. ``"RElbowIn X"``).
    fields
        n_cols error fields (e.g. the marker label ``"RElbowIn"``).
    lines
        Shape (n_rows,), 1-based file line of each row.
    columns
        Shape (n_cols,), 1-based column number of each cell in its row.

    Returns
    -------
    values
        Shape (n_rows, n_cols), float64, NaN for empty cells and for ``nan`` text.
    empty
        Shape (n_rows, n_cols), bool, the cell is empty.
    nan_text
        Shape (n_rows, n_cols), bool, the cell says ``nan``.

    Raises
    ------
    DataError
        A cell is not a number (names the column, line and text).
    """
    stripped = np.char.strip(cells.astype(str))
    empty = stripped == ""

    def not_a_number(row: int, col: int) -> DataError:
        return DataError(f"'{stripped[row, col]}' in column '{names[col]}' (column "
                         f"{columns[col]}) at line {lines[row]} is not a number",
                         field=fields[col])

    # Python's float() also takes '1_000' and non-ASCII digits: refuse what a number cell of an
    # export never holds before converting
    foreign = set("".join(stripped.ravel().tolist())) - _NUMBER_CHARS
    if foreign:
        for (row, col), text in np.ndenumerate(stripped):
            if any(c in foreign for c in text):
                raise not_a_number(row, col)
    try:
        values = np.where(empty, "nan", stripped).astype(np.float64)
    except ValueError:
        for (row, col), text in np.ndenumerate(stripped):
            if text == "":
                continue
            try:
                float(text)
            except ValueError:
                raise not_a_number(row, col) from None
        raise  # unreachable: astype failed, so some cell does not parse
    nan_text = np.isnan(values) & ~empty
    return values, empty, nan_text


def _frame_and_time(cells: np.ndarray, lines: np.ndarray, frame_field: str, time_field: str
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Parse the first two columns (file frame number, time in s) of a data block.

    Parameters
    ----------
    cells
        Shape (n_rows, n_cols >= 2), str.
    lines
        Shape (n_rows,), 1-based line numbers.
    frame_field, time_field
        Header names of the two columns.

    Returns
    -------
    frames, times
        Shape (n_rows,) each, float64.
    """
    names = [frame_field, time_field]
    values, empty, nan_text = _to_numbers(cells[:, :2], names, names, lines, np.array([1, 2]))
    bad = empty | nan_text | ~np.isfinite(values)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise DataError(f"column '{names[col]}' has no valid number at line {lines[row]}",
                        field=names[col])
    huge = np.abs(values) > MAX_ABS_TIME_S
    if huge.any():
        row, col = np.argwhere(huge)[0]
        raise DataError(f"column '{names[col]}' holds {values[row, col]:g} at line {lines[row]}, "
                        f"beyond +-{MAX_ABS_TIME_S:g}: a damaged cell", field=names[col])
    return values[:, 0], values[:, 1]


def _assemble_xyz(values: np.ndarray, empty: np.ndarray, nan_text: np.ndarray,
                  labels: Sequence[str], lines: np.ndarray, *, nan_is_gap: bool) -> np.ndarray:
    """Check gaps and non-finite values of X/Y/Z triples and return positions.

    Parameters
    ----------
    values, empty, nan_text
        Shape (n_rows, 3 * n_labels), from :func:`_to_numbers`, columns X, Y, Z per label.
    labels
        n_labels marker labels.
    lines
        Shape (n_rows,), 1-based line numbers.
    nan_is_gap
        Whether a triple of ``nan`` texts marks a gap (TRC writers do this); otherwise only
        empty cells mark gaps.

    Returns
    -------
    numpy.ndarray
        Shape (n_rows, n_labels, 3), in the file's units, NaN in gaps.
    """
    n_rows = values.shape[0]
    shape = (n_rows, len(labels), 3)
    v, e, nt = values.reshape(shape), empty.reshape(shape), nan_text.reshape(shape)
    inf = np.isinf(v)
    missing = e | nt if nan_is_gap else e
    problems = [
        (inf, "non-finite coordinate 'inf'"),
        (np.zeros_like(nt) if nan_is_gap else nt,
         "non-finite coordinate 'nan' written as text; occluded samples must be empty cells"),
        (missing.any(axis=2) & ~missing.all(axis=2),
         "only some of X, Y, Z are present; a sample must be complete or entirely empty"),
    ]
    for mask, message in problems:
        hits = np.argwhere(mask.reshape(n_rows, len(labels), -1).any(axis=2))
        if hits.size:
            row, lab = hits[0]
            raise DataError(f"{message} (marker '{labels[lab]}', line {lines[row]})",
                            field=labels[lab])
    return np.where(missing, np.nan, v)


def _unit_from_name(text: str, table: dict[str, str], field: str) -> str:
    """Map a unit name to 'mm'/'cm'/'m' or raise DataError saying it is not a length."""
    key = text.strip().lower()
    if key in table:
        return table[key]
    raise DataError(
        f"unit '{text}' is not a length unit; positions must be in millimetres, centimetres or "
        f"metres", field=field)


# --------------------------------------------------------------------------------------------
# OptiTrack Motive CSV
# --------------------------------------------------------------------------------------------


def _csv_rows(text: str) -> list[tuple[int, list[str]]]:
    """Split CSV text into (1-based line number, cells) rows; blank lines give empty lists."""
    reader = csv.reader(io.StringIO(text, newline=""))
    rows = []
    for cells in reader:
        rows.append((reader.line_num, cells))
    return rows


def _motive_header(cells: list[str]) -> dict[str, str]:
    """Parse the first line of a Motive export into key -> value, checking it is one."""
    first = cells[0].strip() if cells else ""
    if first != "Format Version":
        for delimiter, name in ((";", "semicolon"), ("\t", "tab")):
            if delimiter in first:
                raise DataError(
                    f"the file is {name}-separated, but Motive CSV exports are comma-separated; "
                    f"re-export from Motive (or convert the delimiter to ',')",
                    field="delimiter",
                )
    if first in VICON_SECTIONS:
        raise DataError(
            f"not an OptiTrack Motive CSV export: the first line is '{first}', which begins a "
            f"section of a Vicon Nexus CSV export; set the trial's format to vicon_csv "
            f"(--format vicon_csv on the command line)",
            field="Format Version",
        )
    if first != "Format Version":
        raise DataError(
            f"not an OptiTrack Motive CSV export: the first line must begin with "
            f"'Format Version', found '{first[:40]}'; export with 'Header information' enabled",
            field="Format Version",
        )
    header: dict[str, str] = {}
    for i in range(0, len(cells) - 1, 2):
        key = cells[i].strip()
        if key:
            header[key] = cells[i + 1].strip()
    return header


def _motive_layout(rows: list[tuple[int, list[str]]]) -> tuple[dict[str, list[str]], int]:
    """Find the description rows and the axis row of a Motive export.

    Returns
    -------
    described
        Row key -> cells: 'Type', 'Name', 'ID' (and 'Parent' when present), 'component' (the
        Rotation/Position row) and 'axis' (the ``Frame,Time (Seconds),X,...`` row).
    first_data
        Index in ``rows`` of the first data row.
    """
    described: dict[str, list[str]] = {}
    unnamed: list[str] | None = None
    for index in range(1, len(rows)):
        _, cells = rows[index]
        if not cells or not any(c.strip() for c in cells):
            continue
        if cells[0].strip() == "Frame":
            if len(cells) < 2 or not cells[1].strip().startswith("Time"):
                raise DataError("the axis row must begin with 'Frame,Time (Seconds)'",
                                field="Time (Seconds)")
            described["axis"] = cells
            if unnamed is not None:
                described["component"] = unnamed
            for key in ("Type", "Name", "component"):
                if key not in described:
                    what = "the Rotation/Position row" if key == "component" else f"the '{key}' row"
                    raise DataError(f"malformed Motive header: {what} is missing above the "
                                    f"'Frame,Time (Seconds)' row", field=key)
            return described, index + 1
        key = cells[1].strip() if len(cells) > 1 and not cells[0].strip() else ""
        if key:
            described[key] = cells
        elif not cells[0].strip():
            unnamed = cells
        else:
            break
    raise DataError(
        "malformed Motive header: no 'Frame,Time (Seconds),X,Y,Z,...' row found after the "
        "Type/Name/ID rows; the file may be cut or not a Motive export",
        field="Frame",
    )


def _cell(row: list[str], index: int) -> str:
    """The stripped cell ``row[index]``, or "" past the end of a short row."""
    return row[index].strip() if index < len(row) else ""


def _motive_columns(described: dict[str, list[str]]) -> dict[tuple[str, str, str], dict[str, int]]:
    """Group data columns by (type, name, component) -> axis -> column index."""
    width = len(described["axis"])
    groups: dict[tuple[str, str, str], dict[str, int]] = {}
    for j in range(2, width):
        kind, name, component, axis = (_cell(described.get(key, []), j)
                                       for key in ("Type", "Name", "component", "axis"))
        if not kind and not name:
            continue
        groups.setdefault((kind, name, component), {})
        if axis in groups[(kind, name, component)]:
            raise DataError(f"column {j + 1}: '{kind}' '{name}' has two '{component} {axis}' "
                            f"columns; names must be unique", field=name)
        groups[(kind, name, component)][axis] = j
    return groups


def _motive_select(groups: dict[tuple[str, str, str], dict[str, int]]
                   ) -> tuple[list[str], list[int], dict[str, Any]]:
    """Choose the labels to return and their X, Y, Z columns.

    Returns "Marker" positions, "Rigid Body" positions (label = rigid body name) and
    "Rigid Body Marker" solved positions only where no "Marker" of the same name exists.

    Returns
    -------
    labels
        In file order.
    columns
        3 column indices (X, Y, Z) per label, flattened.
    info
        'rigid_bodies' (name -> its rigid body marker names), 'unlabeled', 'solved_only'
        (labels taken from "Rigid Body Marker" columns), 'ignored_types'.
    """
    positions = sorted(((key, axes) for key, axes in groups.items() if key[2] == "Position"),
                       key=lambda item: min(item[1].values()))
    markers = {name for (kind, name, _), _ in positions if kind == "Marker"}
    chosen: list[tuple[int, str, dict[str, int]]] = []
    rigid_bodies: dict[str, list[str]] = {}
    solved_only: list[str] = []
    ignored: set[str] = set()
    body = ""
    for (kind, name, _), axes in positions:
        if kind == "Rigid Body Marker":  # follows its rigid body; else named "Body:Marker"
            owner = body or name.split(":", 1)[0]
            rigid_bodies.setdefault(owner, []).append(name)
            if name in markers:
                continue
            solved_only.append(name)
        elif kind == "Rigid Body":
            body = name
            rigid_bodies.setdefault(name, [])
        elif kind != "Marker":
            body = ""
            ignored.add(kind)
            continue
        else:
            body = ""
        missing = [a for a in ("X", "Y", "Z") if a not in axes]
        if missing:
            raise DataError(f"'{kind}' '{name}' has no Position {'/'.join(missing)} column; the "
                            f"header is malformed", field=name)
        chosen.append((min(axes.values()), name, axes))
    labels = [name for _, name, _ in chosen]
    _check_unique(labels, field="Name")
    columns = [axes[a] for _, _, axes in chosen for a in ("X", "Y", "Z")]
    info = {
        "rigid_bodies": rigid_bodies,
        "unlabeled": [lab for lab in labels if lab.startswith("Unlabeled")],
        "solved_only": solved_only,
        "ignored_types": sorted(ignored),
    }
    return labels, columns, info


def _data_block(rows: list[tuple[int, list[str]]], width: int, what: str
                ) -> tuple[np.ndarray, np.ndarray]:
    """Collect data rows into a (n_rows, width) str array, checking each row is complete.

    Parameters
    ----------
    rows
        (line, cells) data rows; blank rows are skipped.
    width
        Number of cells the header announces.
    what
        Name of the first column (frame number) for messages.

    Returns
    -------
    cells
        Shape (n_rows, width), str.
    lines
        Shape (n_rows,), 1-based line numbers.
    """
    kept: list[list[str]] = []
    lines: list[int] = []
    for line, cells in rows:
        if not "".join(cells).strip():
            continue
        if len(cells) < width:
            frame = cells[0].strip() if cells else "?"
            raise DataError(
                f"line {line} ({what} {frame}) has {len(cells)} cells but the header has "
                f"{width}; the row is cut (incomplete export or copy?)",
                field=what,
            )
        if len(cells) > width and any(c.strip() for c in cells[width:]):
            raise DataError(f"line {line} has {len(cells)} cells but the header has {width}",
                            field=what)
        kept.append(cells[:width])
        lines.append(line)
    if not kept:
        raise DataError("the file has a header but no data rows", field=what)
    return np.array(kept, dtype=str).reshape(len(kept), width), np.array(lines, dtype=np.int64)


def _read_optitrack_csv(path: Path) -> Recording:
    """Read an OptiTrack Motive CSV export (see the module docstring)."""
    rows = _csv_rows(_read_text(path))
    header = _motive_header(rows[0][1])
    version = header.get("Format Version", "")
    if not MOTIVE_FORMAT_VERSION.fullmatch(version):
        raise DataError(
            f"Format Version '{version}' is not a Motive CSV layout armocap reads (1.2x, e.g. "
            f"1.21 to 1.25); re-export the take with a current Motive",
            field="Format Version")
    if "Length Units" not in header:
        raise DataError("the header has no 'Length Units' field; export with Motive 1.10 or "
                        "later, or add e.g. 'Length Units,Millimeters' to the first line",
                        field="Length Units")
    units = _unit_from_name(header["Length Units"], _UNIT_NAMES, "Length Units")
    rate_field = "Export Frame Rate" if header.get("Export Frame Rate") else "Capture Frame Rate"
    if not header.get(rate_field):
        raise DataError("the header has neither 'Export Frame Rate' nor 'Capture Frame Rate'",
                        field="Export Frame Rate")
    rate = _parse_rate(header[rate_field], rate_field)

    described, first_data = _motive_layout(rows)
    labels, columns, info = _motive_select(_motive_columns(described))
    if not labels:
        raise DataError("no marker or rigid body positions in the export; enable 'Markers' in "
                        "the CSV export options", field="Type")
    width = len(described["axis"])
    cells, lines = _data_block(rows[first_data:], width, "Frame")
    time_field = described["axis"][1].strip()
    frames, times = _frame_and_time(cells, lines, "Frame", time_field)
    _check_time_column(times, rate, lines, time_field=time_field, rate_field=rate_field)

    names = [f"{lab} {a}" for lab in labels for a in ("X", "Y", "Z")]
    fields = [lab for lab in labels for _ in range(3)]
    values, empty, nan_text = _to_numbers(cells[:, columns], names, fields, lines,
                                          np.asarray(columns) + 1)
    xyz = _assemble_xyz(values, empty, nan_text, labels, lines, nan_is_gap=False)
    xyz_m = xyz * LENGTH_UNITS[units]
    _check_magnitude(xyz_m, labels, [f"line {line}" for line in lines])
    meta: dict[str, Any] = {
        "header": header,
        "software": f"OptiTrack Motive (Format Version {header.get('Format Version', '?')})",
        "format_version": header.get("Format Version"),
        "take_name": header.get("Take Name"),
        "capture_frame_rate": header.get("Capture Frame Rate"),
        "export_frame_rate": header.get("Export Frame Rate"),
        "capture_start_time": header.get("Capture Start Time"),
        "total_exported_frames": header.get("Total Exported Frames"),
        "rotation_type": header.get("Rotation Type"),
        "coordinate_space": header.get("Coordinate Space"),
        "first_file_frame": int(frames[0]),
        "time_field": time_field,
        **info,
    }
    return Recording(
        data=_tidy(times, labels, xyz_m),
        rate=rate,
        labels=tuple(labels),
        path=path,
        format="optitrack_csv",
        source_units=units,
        meta=meta,
    )


# --------------------------------------------------------------------------------------------
# Vicon Nexus CSV
# --------------------------------------------------------------------------------------------

VICON_SECTIONS: tuple[str, ...] = ("Devices", "Joints", "Model Outputs", "Segments",
                                   "Trajectories")
"""Section titles of a Vicon Nexus CSV export; only 'Trajectories' is read."""


def _vicon_sections(rows: list[tuple[int, list[str]]]) -> dict[str, int]:
    """Index in ``rows`` of each section title row (a row of one cell naming a section)."""
    found: dict[str, int] = {}
    for index, (_, cells) in enumerate(rows):
        first = cells[0].strip() if cells else ""
        if first in VICON_SECTIONS and not any(c.strip() for c in cells[1:]):
            found.setdefault(first, index)
    return found


def _read_vicon_csv(path: Path) -> Recording:
    """Read the 'Trajectories' section of a Vicon Nexus CSV export.

    Layout of a section: its title, the rate line (Hz), the label row (``Subject:Marker`` at
    the first column of each marker's group), the component row ``Frame,Sub Frame,X,Y,Z,...``
    (a group may also hold derivatives such as ``X'``; only X, Y, Z are read), the units row
    (``mm`` under every coordinate), then one row per frame up to a blank line, the next section
    or the end. Empty cells are occluded samples. t = (Frame - 1) / rate.
    """
    rows = _csv_rows(_read_text(path))
    first = rows[0][1][0].strip() if rows[0][1] else ""
    if first == "Format Version":
        raise DataError("this is an OptiTrack Motive CSV export, not a Vicon Nexus one; set the "
                        "trial's format to optitrack_csv", field="format")
    sections = _vicon_sections(rows)
    if "Trajectories" not in sections:
        found = ", ".join(sections) or "none"
        raise DataError(f"no 'Trajectories' section (a line saying only 'Trajectories'); sections "
                        f"found: {found}; export the trajectories from Nexus, or check the format",
                        field="Trajectories")
    start = sections["Trajectories"]
    if start + 4 >= len(rows):
        raise DataError("the 'Trajectories' section is cut: it needs a rate line, a label row, a "
                        "component row and a units row", field="Trajectories")
    rate_cells = rows[start + 1][1]
    rate = _parse_rate(rate_cells[0].strip() if rate_cells else "", "rate")
    label_row, axis_row, unit_row = (rows[start + k][1] for k in (2, 3, 4))
    if len(axis_row) < 2 or axis_row[0].strip() != "Frame" or axis_row[1].strip() != "Sub Frame":
        raise DataError(f"line {rows[start + 3][0]} must begin with 'Frame,Sub Frame' (the "
                        f"component row of the Trajectories section)", field="Frame")
    width = len(axis_row)
    while width > 2 and not axis_row[width - 1].strip():
        width -= 1
    # group the coordinate columns by label: a label cell opens a group
    groups: list[tuple[str, dict[str, int]]] = []
    for j in range(2, width):
        label = _cell(label_row, j)
        if label:
            groups.append((label, {}))
        elif not groups:
            raise DataError(f"column {j + 1} of the component row has no marker label above it",
                            field="labels")
        axis = axis_row[j].strip()
        if axis in groups[-1][1]:
            raise DataError(f"marker '{groups[-1][0]}' has two '{axis}' columns", field=groups[-1][0])
        groups[-1][1][axis] = j
    if not groups:
        raise DataError("the Trajectories section names no markers", field="labels")
    labels = [label for label, _ in groups]
    _check_unique(labels, field="labels")
    for label, axes in groups:
        missing = [a for a in "XYZ" if a not in axes]
        if missing:
            raise DataError(f"marker '{label}' has no {'/'.join(missing)} column", field=label)
    columns = [axes[a] for _, axes in groups for a in "XYZ"]
    units_found = {_cell(unit_row, j) for j in columns}
    if "" in units_found:
        raise DataError(f"the units row (line {rows[start + 4][0]}) does not give a unit under "
                        f"every coordinate; armocap never guesses units", field="units")
    units_set = {_unit_from_name(u, _UNIT_NAMES, "units") for u in units_found}
    if len(units_set) > 1:
        raise DataError(f"the coordinates are in different units ({', '.join(sorted(units_found))})",
                        field="units")
    units = units_set.pop()

    data_rows = []
    for line, cells in rows[start + 5:]:
        if not "".join(cells).strip():
            break  # a blank line ends the section
        data_rows.append((line, cells))
    cells, lines = _data_block(data_rows, width, "Frame")
    frames, sub_frames = _frame_and_time(cells, lines, "Frame", "Sub Frame")
    bad = np.flatnonzero((frames != np.round(frames)) | (sub_frames != 0))
    if bad.size:
        row = int(bad[0])
        field = "Frame" if frames[row] != round(frames[row]) else "Sub Frame"
        raise DataError(f"line {lines[row]}: Frame must be a whole number and Sub Frame 0 in the "
                        f"Trajectories section, got {frames[row]:g}, {sub_frames[row]:g}",
                        field=field)
    times = (frames - 1.0) / rate
    _check_time_column(times, rate, lines, time_field="Frame", rate_field="rate")
    names = [f"{lab} {a}" for lab in labels for a in "XYZ"]
    fields = [lab for lab in labels for _ in range(3)]
    values, empty, nan_text = _to_numbers(cells[:, columns], names, fields, lines,
                                          np.asarray(columns) + 1)
    xyz = _assemble_xyz(values, empty, nan_text, labels, lines, nan_is_gap=False)
    xyz_m = xyz * LENGTH_UNITS[units]
    _check_magnitude(xyz_m, labels, [f"line {line}" for line in lines])
    subjects = sorted({lab.split(":", 1)[0] for lab in labels if ":" in lab})
    meta: dict[str, Any] = {
        "software": "Vicon Nexus CSV",
        "sections": list(sections),
        "subjects": subjects,
        "first_file_frame": int(frames[0]),
        "time_field": "Frame",
    }
    return Recording(
        data=_tidy(times, labels, xyz_m),
        rate=rate,
        labels=tuple(labels),
        path=path,
        format="vicon_csv",
        source_units=units,
        meta=meta,
    )


# --------------------------------------------------------------------------------------------
# TRC
# --------------------------------------------------------------------------------------------


def _whole_number(text: str, field: str) -> int:
    """Parse a header count (e.g. NumFrames); raise DataError unless it is a whole number >= 0."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not np.isfinite(value) or value < 0 or value != round(value) or value > 2**53:
        raise DataError(f"{field} must be a whole number, got '{text}'", field=field)
    return int(value)


def _tab_cells(line: str) -> list[str]:
    """Split a TRC line on tabs (keeping empty cells); fall back to white space if no tab."""
    line = line.rstrip("\r\n")
    return line.split("\t") if "\t" in line else line.split()


def _read_trc(path: Path) -> Recording:
    """Read an OpenSim / Motion Analysis TRC file (``PathFileType 4``)."""
    text = _read_text(path)
    lines = text.splitlines()
    first = lines[0].strip()
    if not first.startswith("PathFileType"):
        raise DataError(f"not a TRC file: the first line must begin with 'PathFileType', found "
                        f"'{first[:40]}'", field="PathFileType")
    if len(lines) < 5:
        raise DataError("the TRC header is cut: it needs 5 lines (PathFileType, keys, values, "
                        "marker names, X/Y/Z)", field="PathFileType")
    keys = [c.strip() for c in _tab_cells(lines[1])]
    values = [c.strip() for c in _tab_cells(lines[2])]
    while keys and not keys[-1]:  # some writers end the key line with a tab
        keys.pop()
    if "DataRate" not in keys or len(values) < len(keys):
        delimiter = " (the file seems comma-separated; TRC is tab-separated)" if "," in lines[1] \
            else ""
        raise DataError(f"malformed TRC header: line 2 must name DataRate, CameraRate, NumFrames, "
                        f"NumMarkers, Units ... and line 3 give their values{delimiter}",
                        field="DataRate")
    header = dict(zip(keys, values))
    if not header.get("Units"):
        raise DataError("the TRC header has no 'Units' value", field="Units")
    units = _unit_from_name(header["Units"], _UNIT_NAMES, "Units")
    rate_field = "DataRate" if header.get("DataRate") else "CameraRate"
    rate = _parse_rate(header.get(rate_field), rate_field)

    name_cells = _tab_cells(lines[3])
    if not name_cells or not name_cells[0].strip().startswith("Frame"):
        raise DataError("line 4 of a TRC file must begin with 'Frame#' and 'Time' and name the "
                        "markers", field="Frame#")
    labels = [c.strip() for c in name_cells[2:] if c.strip()]
    if not labels:
        raise DataError("the TRC file names no markers on line 4", field="NumMarkers")
    _check_unique(labels, field="Frame#")
    declared_markers = _whole_number(header.get("NumMarkers") or str(len(labels)), "NumMarkers")
    declared_frames = _whole_number(header["NumFrames"], "NumFrames") \
        if header.get("NumFrames") else None
    if declared_markers != len(labels):
        raise DataError(f"the header says NumMarkers {declared_markers} but line 4 names "
                        f"{len(labels)} markers", field="NumMarkers")

    width = 2 + 3 * len(labels)
    rows = [(number, _tab_cells(line)) for number, line in enumerate(lines[5:], start=6)]
    cells, line_numbers = _data_block(rows, width, "Frame#")
    if declared_frames is not None and declared_frames != cells.shape[0]:
        raise DataError(f"the header says NumFrames {declared_frames} but the file has "
                        f"{cells.shape[0]} data rows (cut or edited file?)", field="NumFrames")
    frames, times = _frame_and_time(cells, line_numbers, "Frame#", "Time")
    _check_time_column(times, rate, line_numbers, time_field="Time", rate_field=rate_field)
    names = [f"{lab} {a}" for lab in labels for a in ("X", "Y", "Z")]
    columns = np.arange(2, width)
    fields = [lab for lab in labels for _ in range(3)]
    values_, empty, nan_text = _to_numbers(cells[:, 2:], names, fields, line_numbers,
                                           columns + 1)
    xyz = _assemble_xyz(values_, empty, nan_text, labels, line_numbers, nan_is_gap=True)
    xyz_m = xyz * LENGTH_UNITS[units]
    _check_magnitude(xyz_m, labels, [f"line {line}" for line in line_numbers])
    meta: dict[str, Any] = {
        "header": header,
        "path_file_type": first,
        "software": "TRC",
        "camera_rate": header.get("CameraRate"),
        "orig_data_rate": header.get("OrigDataRate"),
        "orig_data_start_frame": header.get("OrigDataStartFrame"),
        "orig_num_frames": header.get("OrigNumFrames"),
        "first_file_frame": int(frames[0]),
        "time_field": "Time",
    }
    return Recording(
        data=_tidy(times, labels, xyz_m),
        rate=rate,
        labels=tuple(labels),
        path=path,
        format="trc",
        source_units=units,
        meta=meta,
    )


# --------------------------------------------------------------------------------------------
# C3D
# --------------------------------------------------------------------------------------------


def _c3d_param(c3d: Any, group: str, name: str) -> Any:
    """Return the value of parameter GROUP:NAME, or None when absent."""
    parameters = c3d["parameters"]
    if group in parameters and name in parameters[group]:
        return parameters[group][name]["value"]
    return None


def _c3d_strings(c3d: Any, group: str, name: str) -> list[str]:
    """Concatenate GROUP:NAME, GROUP:NAME2, GROUP:NAME3 ... string parameters (stripped)."""
    out: list[str] = []
    value = _c3d_param(c3d, group, name)
    index = 2
    while value is not None:
        out.extend(str(v).strip() for v in np.ravel(np.asarray(value, dtype=object)))
        value = _c3d_param(c3d, group, f"{name}{index}")
        index += 1
    return out


def _c3d_number(c3d: Any, group: str, name: str) -> float | None:
    """First value of a numeric parameter GROUP:NAME, or None when absent or empty."""
    value = _c3d_param(c3d, group, name)
    if value is None or np.size(value) == 0:
        return None
    return float(np.ravel(value)[0])


_C3D_PROCESSORS = {84: "Intel", 85: "DEC", 86: "MIPS"}


@dataclass(frozen=True)
class _C3DLayout:
    """What the header and parameter section of a C3D file declare (checked to be consistent)."""

    processor: str
    n_points: int
    analog_per_frame: int
    first_frame: int
    last_frame: int
    float_storage: bool
    data_start: int  # byte offset of the data section
    declared_frames: int | None  # None when the header's frame range is saturated (> 65535)


def _c3d_layout(raw: bytes) -> _C3DLayout:
    """Check the header and the parameter section of a C3D file before ezc3d reads it.

    ezc3d trusts the file: a damaged parameter section or header can make it crash the process
    (segmentation fault), hang or allocate without bound. This walks the same structures in
    Python and refuses anything that does not hold together: every group and parameter record
    must lie inside the parameter section (which ends where the data section begins), have a
    known type and at most 7 dimensions, and point to the next record; the header's data block
    must fit the file.

    Raises
    ------
    DataError
        Field ``C3D header`` or ``C3D parameters`` (or the ``GROUP:NAME`` involved).
    """
    size = len(raw)
    if size < 1024:
        raise DataError(f"the file has {size} bytes, fewer than a C3D header and one parameter "
                        f"block (1024); truncated or not a C3D file", field="C3D header")
    if raw[1] != 0x50:
        raise DataError(f"byte 2 of the header is {raw[1]}, not the C3D key 80 (0x50); not a C3D "
                        f"file", field="C3D header")
    parameter_block = raw[0]
    if parameter_block < 2 or (parameter_block - 1) * 512 + 4 > size:
        raise DataError(f"the header puts the parameter section at block {parameter_block}, "
                        f"outside the file of {size} bytes", field="C3D header")
    start = (parameter_block - 1) * 512
    processor = raw[start + 3]
    if processor not in _C3D_PROCESSORS:
        raise DataError(f"unknown processor type {processor} in the parameter section (84 Intel, "
                        f"85 DEC, 86 MIPS); the file is damaged", field="C3D parameters")
    if processor == 86:
        raise DataError("big-endian (MIPS) C3D files are not supported by ezc3d; convert the "
                        "file to Intel format (e.g. with Mokka or the vendor's software)",
                        field="C3D parameters")
    n_points, analog_per_frame, first, last = struct.unpack_from("<4H", raw, 2)
    data_block = struct.unpack_from("<H", raw, 16)[0]
    sign_byte = raw[13] if processor == 85 else raw[15]  # DEC: sign in the first 16-bit word
    float_storage = bool(sign_byte & 0x80)
    if data_block <= parameter_block or (data_block - 1) * 512 > size:
        raise DataError(f"the header puts the data at block {data_block}, which is not after "
                        f"the parameter section (block {parameter_block}) and inside the file "
                        f"({size} bytes)", field="C3D header")
    data_start = (data_block - 1) * 512
    parameters = _c3d_walk_parameters(raw, start + 4, data_start)
    if analog_per_frame:
        _c3d_check_analog(raw, parameters, analog_per_frame)

    declared: int | None = None
    if last < 65535:
        if last < first:
            raise DataError(f"the header's last frame {last} is before its first frame {first}",
                            field="C3D header")
        declared = last - first + 1
        frame_bytes = (4 * n_points + analog_per_frame) * (4 if float_storage else 2)
        if declared * frame_bytes > size - data_start:
            held = (size - data_start) // frame_bytes if frame_bytes else 0
            raise DataError(f"the header announces {declared} frames but the data block holds "
                            f"only {held}; the file is truncated", field="POINT:FRAMES")
    return _C3DLayout(_C3D_PROCESSORS[processor], n_points, analog_per_frame, first, last,
                      float_storage, data_start, declared)


_C3DParameters = dict[tuple[int, str], tuple[int, tuple[int, ...], int]]


def _printable(text: str, limit: int = 40) -> str:
    """``text`` for a message: non-printable characters as '?', at most ``limit`` characters."""
    shown = "".join(c if c.isascii() and c.isprintable() else "?" for c in text)
    return shown if len(shown) <= limit else shown[: limit - 3] + "..."


def _c3d_walk_parameters(raw: bytes, position: int, end: int) -> dict[str, _C3DParameters]:
    """Walk the group and parameter records from ``position``; all must lie before ``end``.

    Returns
    -------
    dict
        ``'groups'``: group name (upper case) -> group id; ``'parameters'``: (group id,
        parameter name in upper case) -> (type, dimensions, byte offset of the values). Read
        values with :func:`_c3d_parameter_values`.
    """
    groups: dict[int, str] = {}
    found: _C3DParameters = {}

    def done() -> dict[str, Any]:
        return {"groups": {name: gid for gid, name in groups.items()}, "parameters": found}

    for _ in range(end):  # each record takes at least 4 bytes: this bounds the walk
        if position + 2 > end:
            raise DataError("the parameter section runs into the data section without an end "
                            "record; the file is damaged", field="C3D parameters")
        n_chars, record_id = struct.unpack_from("<bb", raw, position)
        if n_chars == 0:
            return done()
        name_end = position + 2 + abs(n_chars)
        name = raw[position + 2: min(name_end, end)].decode("latin-1")
        group = groups.get(abs(record_id), f"group {abs(record_id)}")
        where = _printable(name if record_id < 0 else f"{group}:{name}")
        if record_id == 0:
            raise DataError(f"parameter record '{name}' has group id 0; the parameter section "
                            f"is damaged", field="C3D parameters")
        if name_end + 2 > end:
            raise DataError(f"record '{where}' runs past the parameter section", field=where)
        link = struct.unpack_from("<h", raw, name_end)[0]
        body = name_end + 2
        if record_id < 0:
            groups[-record_id] = name.upper()
            content_end = body + 1 + (raw[body] if body < end else 0)
        else:
            if body + 2 > end:
                raise DataError(f"parameter '{where}' runs past the parameter section", field=where)
            kind = struct.unpack_from("<b", raw, body)[0]
            n_dims = raw[body + 1]
            if kind not in (-1, 1, 2, 4):
                raise DataError(f"parameter '{where}' has type {kind}, not one of -1 (char), 1 "
                                f"(byte), 2 (int16), 4 (float); the file is damaged", field=where)
            if n_dims > 7 or body + 2 + n_dims > end:
                raise DataError(f"parameter '{where}' has {n_dims} dimensions (at most 7)",
                                field=where)
            dims = tuple(raw[body + 2 + d] for d in range(n_dims))
            count = int(np.prod(dims)) if n_dims else 1
            values_end = body + 2 + n_dims + abs(kind) * count
            found[(record_id, name.upper())] = (kind, dims, body + 2 + n_dims)
            content_end = values_end + 1 + (raw[values_end] if values_end < end else 0)
        if content_end > end:
            raise DataError(f"record '{where}' runs past the parameter section (into the data "
                            f"section at byte {end})", field=where)
        if link == 0:
            return done()
        following = name_end + link
        if following < content_end or following > end:
            raise DataError(f"record '{where}' points to the next record at byte {following}, "
                            f"outside {content_end}..{end}; the parameter section is damaged",
                            field=where)
        position = following
    raise DataError("the parameter section does not end", field="C3D parameters")


def _c3d_parameter_values(raw: bytes, walked: dict[str, Any], group: str, name: str
                          ) -> np.ndarray | None:
    """Numeric values of GROUP:NAME (float64, flattened), or None when absent or textual."""
    gid = walked["groups"].get(group)
    entry = walked["parameters"].get((gid, name)) if gid is not None else None
    if entry is None or entry[0] == -1:
        return None
    kind, dims, offset = entry
    count = int(np.prod(dims)) if dims else 1
    dtype = {1: "<i1", 2: "<i2", 4: "<f4"}[kind]
    return np.frombuffer(raw, dtype=dtype, count=count, offset=offset).astype(np.float64)


def _c3d_check_analog(raw: bytes, walked: dict[str, Any], analog_per_frame: int) -> None:
    """Check that ANALOG:USED, SCALE, OFFSET and GEN_SCALE describe the header's analog data.

    ezc3d indexes the scale and offset of every channel without checking that they exist.
    """
    used = _c3d_parameter_values(raw, walked, "ANALOG", "USED")
    if used is None or used.size == 0 or used[0] < 1:
        raise DataError(f"the header announces {analog_per_frame} analog samples per frame but "
                        f"ANALOG:USED does not give a channel count", field="ANALOG:USED")
    channels = int(used[0])
    if analog_per_frame % channels:
        raise DataError(f"the header's {analog_per_frame} analog samples per frame are not a "
                        f"multiple of ANALOG:USED = {channels}", field="ANALOG:USED")
    for name in ("SCALE", "OFFSET"):
        total, index = 0, 1
        while True:
            values = _c3d_parameter_values(raw, walked, "ANALOG",
                                           name if index == 1 else f"{name}{index}")
            if values is None:
                break
            total += values.size
            index += 1
        if total < channels:
            raise DataError(f"ANALOG:{name} gives {total} values for {channels} analog channels",
                            field=f"ANALOG:{name}")
    gen_scale = _c3d_parameter_values(raw, walked, "ANALOG", "GEN_SCALE")
    if gen_scale is None or gen_scale.size == 0:
        raise DataError("ANALOG:GEN_SCALE is missing", field="ANALOG:GEN_SCALE")


def _read_c3d(path: Path) -> Recording:
    """Read a C3D file (integer or float storage) with ezc3d."""
    import ezc3d

    layout = _c3d_layout(path.read_bytes())
    try:
        c3d = ezc3d.c3d(str(path))
    except _C3D_ERRORS as error:
        raise DataError(f"ezc3d could not read the file (truncated or not a C3D file?): {error}",
                        field="C3D") from error

    labels = _c3d_strings(c3d, "POINT", "LABELS")
    points = np.asarray(c3d["data"]["points"], dtype=np.float64)
    n_points, n_frames = points.shape[1], points.shape[2]
    if n_points == 0:
        raise DataError("the C3D file holds no 3D points", field="POINT:USED")
    if len(labels) < n_points:
        raise DataError(f"{n_points} points but only {len(labels)} labels", field="POINT:LABELS")
    labels = labels[:n_points]
    if any(not lab for lab in labels):
        raise DataError("a point has an empty label", field="POINT:LABELS")
    _check_unique(labels, field="POINT:LABELS")

    unit_text = _c3d_strings(c3d, "POINT", "UNITS")
    if not unit_text or not unit_text[0]:
        raise DataError("the C3D file does not declare POINT:UNITS", field="POINT:UNITS")
    units = _unit_from_name(unit_text[0], _UNIT_NAMES, "POINT:UNITS")
    rate_value = _c3d_number(c3d, "POINT", "RATE")
    rate = _parse_rate(rate_value if rate_value is not None else
                       c3d["header"]["points"]["frame_rate"], "POINT:RATE")

    # ezc3d silently returns the frames it could read from a cut data block (and adjusts the
    # header and POINT:FRAMES it returns): compare with the frame count the file's header declares
    expected = layout.declared_frames
    if expected is not None and n_frames < expected:
        raise DataError(f"the header announces {expected} frames but the data block holds "
                        f"only {n_frames}; the file is truncated", field="POINT:FRAMES")
    if n_frames == 0:
        raise DataError("the C3D file holds no frames", field="POINT:FRAMES")

    xyz = points[:3].transpose(2, 1, 0)  # (n_frames, n_points, 3)
    residuals = np.asarray(c3d["data"]["meta_points"]["residuals"], dtype=np.float64)
    occluded = (residuals[0].T < 0) if residuals.size else np.zeros(xyz.shape[:2], dtype=bool)
    occluded |= np.isnan(xyz).any(axis=2)
    inf_hits = np.argwhere(np.isinf(xyz).any(axis=2) & ~occluded)
    if inf_hits.size:
        frame, point = inf_hits[0]
        raise DataError(f"non-finite coordinate at frame {frame} for a point marked valid",
                        field=labels[point])
    xyz = np.where(occluded[:, :, None], np.nan, xyz)
    xyz_m = xyz * LENGTH_UNITS[units]
    _check_magnitude(xyz_m, labels, [f"frame {i}" for i in range(n_frames)])

    analogs = np.asarray(c3d["data"]["analogs"], dtype=np.float64)
    scale = _c3d_number(c3d, "POINT", "SCALE")
    meta: dict[str, Any] = {
        "software": ", ".join(_c3d_strings(c3d, "MANUFACTURER", "SOFTWARE")) or None,
        "point_scale": scale,
        "storage": "integer" if scale is not None and scale > 0 else "float",
        "first_frame": int(c3d["header"]["points"]["first_frame"]),
        "time_field": "POINT:RATE",  # t = frame / rate
        "n_occluded": int(occluded.sum()),
        "analog_labels": _c3d_strings(c3d, "ANALOG", "LABELS")[: analogs.shape[1]],
        "analog_rate": _c3d_number(c3d, "ANALOG", "RATE") if analogs.shape[1] else None,
        "analog_units": _c3d_strings(c3d, "ANALOG", "UNITS")[: analogs.shape[1]],
        "analog": analogs[0].T.copy() if analogs.shape[1] else np.empty((0, 0)),
    }
    times = np.arange(n_frames, dtype=np.float64) / rate
    return Recording(
        data=_tidy(times, labels, xyz_m),
        rate=rate,
        labels=tuple(labels),
        path=path,
        format="c3d",
        source_units=units,
        meta=meta,
    )


# --------------------------------------------------------------------------------------------
# Command line: what is in a file
# --------------------------------------------------------------------------------------------


def describe(recording: Recording) -> list[str]:
    """Lines describing a recording: format, units, rate, duration, and each label's samples.

    For each label: the samples missing, the times of its first and last sample (s from the
    first sample of the file) and its median position (m), so that the labels, the window and
    the vertical axis (the coordinate in which the shoulder is highest) can be chosen.
    """
    times = recording.times()
    t0 = float(times[0])
    xyz = recording.positions(list(recording.labels))
    present = ~np.isnan(xyz).any(axis=2)
    software = recording.meta.get("software")
    lines = [
        f"file: {recording.path}",
        f"format: {recording.format}" + (f" ({software})" if software else ""),
        f"units: {recording.source_units} (read as metres)",
        f"rate: {recording.rate:g} Hz, {recording.n_frames} frames, "
        f"{float(times[-1]) - t0:.3f} s (the file's clock starts at {t0:g} s)",
        f"labels ({len(recording.labels)}): samples missing, first and last sample present (s "
        f"from the first sample), median x y z (m):",
    ]
    width = max(len(label) for label in recording.labels)
    for j, label in enumerate(recording.labels):
        seen = np.flatnonzero(present[:, j])
        if seen.size:
            median = np.median(xyz[seen, j], axis=0)
            span = (f"{times[seen[0]] - t0:8.3f} {times[seen[-1]] - t0:8.3f}  "
                    f"{median[0]:7.3f} {median[1]:7.3f} {median[2]:7.3f}")
        else:
            span = "   never present"
        lines.append(f"  {label:<{width}}  {recording.n_frames - seen.size:6d} missing  {span}")
    bodies = recording.meta.get("rigid_bodies") or {}
    for body, members in bodies.items():
        lines.append(f"rigid body {body}: {', '.join(members) or '(no markers)'}")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m armocap.readers FILE [--format F]``: print what a recording holds."""
    import argparse
    import sys

    parser = argparse.ArgumentParser(
        prog="python -m armocap.readers",
        description="List the labels, units, rate and duration of a motion-capture recording "
                    "(to fill in a trial's entry in the config).")
    parser.add_argument("file", help="the recording (.csv, .c3d, .trc)")
    parser.add_argument("--format", choices=FORMATS, default=None,
                        help="the format, if the extension does not say it (vicon_csv always)")
    args = parser.parse_args(argv)
    try:
        recording = read_recording(args.file, args.format)
    except DataError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    print("\n".join(describe(recording)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
