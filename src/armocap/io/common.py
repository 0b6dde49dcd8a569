"""The tidy recording every reader returns, and the checks and parsing helpers the format readers share."""

from __future__ import annotations

import csv
import difflib
import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from armocap.errors import DataError

FORMATS: tuple[str, ...] = ("optitrack_csv", "c3d", "trc", "vicon_csv")
"""The recording formats :func:`read_recording` understands."""


LENGTH_UNITS: dict[str, float] = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
"""Length unit -> metres per unit."""

TRC_KEYS = (
    "DataRate",
    "CameraRate",
    "NumFrames",
    "NumMarkers",
    "Units",
    "OrigDataRate",
    "OrigDataStartFrame",
    "OrigNumFrames",
)
"""The TRC header keys (line 2), in the order OpenSim reads and writes them."""


RATE_TOLERANCE = 0.01
"""Largest relative disagreement allowed between the header frame rate and the time column."""


MAX_ABS_COORDINATE_M = 1e6
"""Largest coordinate magnitude (m) read as a position; larger values are damaged cells. It is
far beyond any capture volume, even in millimetres declared as metres (which personalisation
refuses as implausible segment lengths)."""


MAX_ABS_TIME_S = 1e9
"""Largest time stamp magnitude (s, about 32 years) read as a time."""


_NUMBER_CHARS = frozenset("0123456789.+-eE") | frozenset("naifty") | frozenset("NAIFTY")
"""Characters a number cell may hold (digits, sign, point, exponent, 'nan', 'inf(inity)')."""


_UNIT_NAMES = {
    "millimeters": "mm",
    "centimeters": "cm",
    "meters": "m",
    "millimetres": "mm",
    "centimetres": "cm",
    "metres": "m",
    "mm": "mm",
    "cm": "cm",
    "m": "m",
}


_PARSE_ERRORS = (
    ValueError,
    IndexError,
    KeyError,
    TypeError,
    OSError,
    UnicodeError,
    ArithmeticError,
    MemoryError,
    csv.Error,
)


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
        names the column or parameter the times come from (for messages); ``meta['notes']``
        (when present) lists what the file declares in two disagreeing ways and which was read,
        for the cleaning summary.
    """

    data: pd.DataFrame
    rate: float
    labels: tuple[str, ...]
    path: Path
    format: str
    source_units: str
    meta: dict[str, Any]

    @classmethod
    def from_arrays(
        cls,
        times: np.ndarray,
        labels: Sequence[str],
        xyz_m: np.ndarray,
        *,
        rate: float,
        path: Path,
        format: str,
        source_units: str,
        meta: dict[str, Any],
    ) -> Recording:
        """The recording of a reader's arrays: ``times`` (n_frames,) s, ``labels``, ``xyz_m``
        (n_frames, n_labels, 3) m, NaN where occluded."""
        return cls(
            data=_tidy(times, labels, xyz_m),
            rate=rate,
            labels=tuple(labels),
            path=path,
            format=format,
            source_units=source_units,
            meta=meta,
        )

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
        raise DataError(
            f"marker '{label}' is not in this recording{hint}; labels present: {', '.join(self.labels)}",
            **context,
        )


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
    return (
        f"label '{label}' is ambiguous: the file holds {listed} (labels of {len(matches)} "
        f"subjects or assets); write the full label, e.g. '{matches[0]}'"
    )


def _closest_hint(word: str, choices: Sequence[str]) -> str:
    """Return ``" (closest match: 'x')"`` for the closest of ``choices`` to ``word``, or ``""``."""
    match = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.0)
    return f" (closest match: '{match[0]}')" if match else ""


def _check_file(path: Path, trial: str | None) -> None:
    """Raise DataError unless ``path`` is an existing, non-empty regular file."""
    if not path.exists():
        raise DataError("file not found; check the path in the config", trial=trial, file=path, field="path")
    if not path.is_file():
        raise DataError("path is not a regular file", trial=trial, file=path, field="path")
    if path.stat().st_size == 0:
        raise DataError(
            "file is empty (0 bytes); re-export the recording", trial=trial, file=path, field="path"
        )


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
        raise DataError(
            f"coordinate {xyz_m[frame, label, axis]:g} m of marker "
            f"'{labels[label]}' {'XYZ'[axis]} at {where[frame]} is beyond "
            f"+-{MAX_ABS_COORDINATE_M:g} m: not a position in a capture volume "
            f"(a damaged cell?)",
            field=labels[label],
        )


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
            raise DataError(
                f"marker label '{label}' occurs more than once; labels must be unique", field=field
            )
        seen.add(label)


def _check_time_column(
    times: np.ndarray, rate: float, lines: np.ndarray, *, time_field: str, rate_field: str
) -> None:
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
        raise DataError(f"{kind} time stamps at {pairs}{more}; time must increase strictly", field=time_field)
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


def _to_numbers(
    cells: np.ndarray,
    names: Sequence[str],
    fields: Sequence[str],
    lines: np.ndarray,
    columns: np.ndarray,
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
        return DataError(
            f"'{stripped[row, col]}' in column '{names[col]}' (column "
            f"{columns[col]}) at line {lines[row]} is not a number",
            field=fields[col],
        )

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


def _frame_and_time(
    cells: np.ndarray, lines: np.ndarray, frame_field: str, time_field: str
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
        raise DataError(f"column '{names[col]}' has no valid number at line {lines[row]}", field=names[col])
    huge = np.abs(values) > MAX_ABS_TIME_S
    if huge.any():
        row, col = np.argwhere(huge)[0]
        raise DataError(
            f"column '{names[col]}' holds {values[row, col]:g} at line {lines[row]}, "
            f"beyond +-{MAX_ABS_TIME_S:g}: a damaged cell",
            field=names[col],
        )
    return values[:, 0], values[:, 1]


def _assemble_xyz(
    values: np.ndarray,
    empty: np.ndarray,
    nan_text: np.ndarray,
    labels: Sequence[str],
    lines: np.ndarray,
    *,
    nan_is_gap: bool,
) -> np.ndarray:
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
        (
            np.zeros_like(nt) if nan_is_gap else nt,
            "non-finite coordinate 'nan' written as text; occluded samples must be empty cells",
        ),
        (
            missing.any(axis=2) & ~missing.all(axis=2),
            "only some of X, Y, Z are present; a sample must be complete or entirely empty",
        ),
    ]
    for mask, message in problems:
        hits = np.argwhere(mask.reshape(n_rows, len(labels), -1).any(axis=2))
        if hits.size:
            row, lab = hits[0]
            raise DataError(f"{message} (marker '{labels[lab]}', line {lines[row]})", field=labels[lab])
    return np.where(missing, np.nan, v)


def _unit_from_name(text: str, table: dict[str, str], field: str) -> str:
    """Map a unit name to 'mm'/'cm'/'m' or raise DataError saying it is not a length."""
    key = text.strip().lower()
    if key in table:
        return table[key]
    raise DataError(
        f"unit '{text}' is not a length unit; positions must be in millimetres, centimetres or metres",
        field=field,
    )


def _csv_rows(text: str) -> list[tuple[int, list[str]]]:
    """Split CSV text into (1-based line number, cells) rows; blank lines give empty lists."""
    reader = csv.reader(io.StringIO(text, newline=""))
    rows = []
    for cells in reader:
        rows.append((reader.line_num, cells))
    return rows


def _cell(row: list[str], index: int) -> str:
    """The stripped cell ``row[index]``, or "" past the end of a short row."""
    return row[index].strip() if index < len(row) else ""


def _data_block(rows: list[tuple[int, list[str]]], width: int, what: str) -> tuple[np.ndarray, np.ndarray]:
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
            raise DataError(f"line {line} has {len(cells)} cells but the header has {width}", field=what)
        kept.append(cells[:width])
        lines.append(line)
    if not kept:
        raise DataError("the file has a header but no data rows", field=what)
    return np.array(kept, dtype=str).reshape(len(kept), width), np.array(lines, dtype=np.int64)


VICON_SECTIONS: tuple[str, ...] = ("Devices", "Joints", "Model Outputs", "Segments", "Trajectories")
"""Section titles of a Vicon Nexus CSV export; only 'Trajectories' is read."""
