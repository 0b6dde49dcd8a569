"""Exports for OpenSim: joint angles (.mot), torques (.sto), markers (.trc) and plain tables (.csv).

Every file is written atomically (:func:`armocap.files.atomic_path`): a refused input or a failed
write leaves no file, not a partial one.  The same input gives the same bytes.

Header forms, and why
---------------------
``.mot`` and ``.sto`` are written in OpenSim's *Storage* form (``Storage::writeHeader`` and
``Storage::writeDescription`` in opensim-core's ``OpenSim/Common/Storage.cpp``), the form that
OpenSim's own Inverse Kinematics and Inverse Dynamics tools write, in OpenSim 4 as in 3::

    <name>
    version=1
    nRows=<rows>
    nColumns=<columns, time included>
    inDegrees=yes|no
    [description lines]
    endheader
    time<TAB><column><TAB>...
    <rows: every number as '%16.8f' (OpenSim's default double format), tab-separated>

Reference files (opensim-org/opensim-models, commit a26e12cb6aaecb8b00fa937fbd19680cced90007):
``Tutorials/Computed_Muscle_Control/OutputReference/InverseKinematics/arm26_InverseKinematics.mot``
(name ``Coordinates``, with the IK tool's description ``Units are S.I. units ...`` / ``Angles are
in degrees.`` between blank lines) and
``Tutorials/Computed_Muscle_Control/OutputReference/InverseDynamics/FilteredResults/arm26_InverseDynamics.sto``
(no description; columns ``<coordinate>_moment``).

The OpenSim 4 table form (``STOFileAdapter``: sorted metadata keys, then ``DataType=double``,
``version=3``, ``OpenSimVersion=<build>``, numbers with 16 significant digits; e.g.
opensim-core's ``OpenSim/Examples/Moco/example3DWalking/coordinates.sto``) is *not* written:
``OpenSimVersion`` would name an OpenSim build that did not write the file, and the Storage form
is read by both generations (OpenSim 4's ``Storage`` reads version-1 files with its own parser,
``TimeSeriesTable``/``STOFileAdapter`` reads the key=value lines of any header), while OpenSim 3
does not know version 3.

NaN and infinities are refused in ``.mot`` and ``.sto``: OpenSim's tools have no notion of a
missing coordinate or torque (IK never writes one; ID and the GUI fit splines through every
column, which a NaN spoils), and ``printf('%f')`` of NaN is platform-dependent text.  In ``.trc``
a missing marker is the format's own convention: empty fields, which OpenSim's
``TRCFileAdapter`` reads as NaN.

``.trc`` follows the layout of OpenSim's example marker files (opensim-models, commit
8a187e2680a0d9e1f8b57f7124ceee29a5d1e4e8,
``Tutorials/Computed_Muscle_Control/InverseKinematics/arm26_elbow_flex.trc``, and
``Pipelines/Gait2354_Simbody/subject01_walk1.trc``): ``PathFileType 4 (X/Y/Z) <file name>``,
the eight header keys and their values, ``Frame# Time <marker> (two empty cells) ...``,
``(two empty) X1 Y1 Z1 X2 ...``, an empty line, then the rows; a tab ends every marker name,
X/Y/Z label and data row (as OpenSim's ``TRCFileAdapter`` writes).  Numbers are the shortest
text that reads back to the same double.

Coordinate names
----------------
:data:`OPENSIM_COORDINATES` renames armocap's ISB angles (docs/method.md#joint-angles) to the
coordinate names of OpenSim's upper-extremity models: ``elbow_flexion``, ``pro_sup``,
``flexion``, ``deviation`` are the coordinates of opensim-models' ``Models/WristModel/wrist.osim``
(commit 84b487c4e3245359a64381e01f01b9cf4772d457); ``elv_angle``, ``shoulder_elv`` and
``shoulder_rot`` are the humerothoracic plane of elevation, elevation and axial rotation (the
Y-X-Y sequence of Wu et al. 2005) of MoBL-ARMS (distributed on SimTK, not part of opensim-models,
and not checked here).  The names say which angle a column holds; the zero pose and the signs
are armocap's (docs/method.md#joint-angles), which a model's own coordinate may not share.  The
flexion-first shoulder sequence keeps armocap's names (``shoulder_flexion``, ...), which no
OpenSim model uses.  Pass ``names`` to export any other names.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from armocap.errors import DataError
from armocap.files import atomic_path
from armocap.io.common import LENGTH_UNITS, RATE_TOLERANCE, TRC_KEYS

if TYPE_CHECKING:
    import pandas as pd

OPENSIM_COORDINATES: Mapping[str, str] = {
    "shoulder_plane_of_elevation": "elv_angle",
    "shoulder_elevation": "shoulder_elv",
    "shoulder_axial_rotation": "shoulder_rot",
    "elbow_flexion": "elbow_flexion",
    "forearm_pronation": "pro_sup",
    "wrist_flexion": "flexion",
    "wrist_deviation": "deviation",
}
"""armocap angle name (docs/method.md#joint-angles) -> OpenSim coordinate name; see the module notes."""

OPENSIM_MOMENTS: Mapping[str, str] = {k: f"{v}_moment" for k, v in OPENSIM_COORDINATES.items()}
"""armocap torque name (the torque about an angle's axis, named as the angle) -> the
``<coordinate>_moment`` name OpenSim's Inverse Dynamics writes."""

STORAGE_FORMAT = "%16.8f"
"""OpenSim's default double format for Storage files (``IO::_DoubleFormat``: pad 8, precision 8)."""

IK_DESCRIPTION = "\nUnits are S.I. units (second, meters, Newtons, ...)\nAngles are in {unit}.\n"
"""The description OpenSim's Inverse Kinematics tool writes between ``inDegrees`` and ``endheader``."""


# --------------------------------------------------------------------------------------------
# Checks shared by the writers
# --------------------------------------------------------------------------------------------


def _check_label(label: object, path: Path, field: str, what: str) -> str:
    """Refuse a column/marker name OpenSim cannot read back (empty, white space, line breaks)."""
    if not isinstance(label, str) or not label or any(c.isspace() for c in label):
        raise DataError(
            f"{what} {label!r} must be a non-empty name without spaces, tabs or line breaks "
            "(OpenSim splits header lines on white space)",
            file=path,
            field=field,
        )
    return label


def _check_name(name: object, path: Path) -> str:
    if not isinstance(name, str) or not name.strip() or any(c in name for c in "\r\n"):
        raise DataError(f"name {name!r} must be one non-empty line", file=path, field="name")
    if name.strip() == "endheader" or "=" in name:
        raise DataError(f"name {name!r} would read as a header key", file=path, field="name")
    return name


def _check_time(t: object, path: Path) -> np.ndarray:
    """Return ``t`` as a float array; refuse empty, non-finite or not strictly increasing times."""
    times = np.asarray(t, dtype=np.float64)
    if times.ndim != 1 or times.size == 0:
        raise DataError(
            f"time must be a non-empty 1-D array, got shape {times.shape}", file=path, field="time"
        )
    if not np.isfinite(times).all():
        k = int(np.flatnonzero(~np.isfinite(times))[0])
        raise DataError(f"time is not finite at row {k} ({times[k]})", file=path, field="time")
    steps = np.diff(times)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        raise DataError(
            f"time must increase strictly: row {k} is {times[k]!r} s, row {k + 1} is {times[k + 1]!r} s",
            file=path,
            field="time",
        )
    return times


def _renamed_columns(
    path: Path,
    n_rows: int,
    columns: Mapping[str, object],
    names: Mapping[str, str] | None,
    default: Mapping[str, str],
) -> dict[str, np.ndarray]:
    """Checked columns under their exported names, in the given order.

    ``names`` (armocap name -> exported name) must only name given columns; without it
    ``default`` renames those columns it knows.  Every value must be finite.
    """
    if not columns:
        raise DataError("no columns to write", file=path, field="columns")
    if names is not None:
        unknown = [k for k in names if k not in columns]
        if unknown:
            raise DataError(
                f"names maps {', '.join(map(repr, unknown))}, which are not among the columns "
                f"({', '.join(map(str, columns))})",
                file=path,
                field=str(unknown[0]),
            )
    mapping = default if names is None else names
    out: dict[str, np.ndarray] = {}
    for key, values in columns.items():
        label = _check_label(mapping.get(key, key), path, str(key), "column name")
        if label.lower() == "time":
            raise DataError(
                "a column may not be named 'time' (pass the times as t)", file=path, field=str(key)
            )
        if label in out:
            raise DataError(f"two columns would both be written as {label!r}", file=path, field=str(key))
        array = np.asarray(values, dtype=np.float64)
        if array.shape != (n_rows,):
            raise DataError(
                f"column {key!r} has shape {array.shape}, time has {n_rows} rows", file=path, field=str(key)
            )
        bad = ~np.isfinite(array)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise DataError(
                f"column {key!r} is {array[k]} at row {k} ({int(bad.sum())} such rows); OpenSim "
                "motion/storage files hold no missing values: drop or fill those rows",
                file=path,
                field=str(key),
            )
        out[label] = array
    return out


def _storage_text(
    name: str, t: np.ndarray, columns: Mapping[str, np.ndarray], in_degrees: bool, description: str
) -> str:
    """The text of an OpenSim Storage file (header, labels, '%16.8f' rows)."""
    header = [
        name,
        "version=1",
        f"nRows={t.size}",
        f"nColumns={len(columns) + 1}",
        f"inDegrees={'yes' if in_degrees else 'no'}",
    ]
    text = "\n".join(header) + "\n" + description + "endheader\n"
    text += "\t".join(["time", *columns]) + "\n"
    data = np.column_stack([t, *columns.values()])
    row = "\t".join([STORAGE_FORMAT] * data.shape[1]) + "\n"
    return text + "".join(row % tuple(r) for r in data.tolist())


def _write(path: Path, text: str) -> None:
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="") as handle:
        handle.write(text)


# --------------------------------------------------------------------------------------------
# .mot, .sto
# --------------------------------------------------------------------------------------------


def write_mot(
    path: str | os.PathLike[str],
    t: np.ndarray,
    columns: Mapping[str, np.ndarray],
    *,
    name: str = "Coordinates",
    in_degrees: bool = True,
    names: Mapping[str, str] | None = None,
) -> None:
    """Write joint angles as an OpenSim motion file (Storage form, as OpenSim's IK tool writes).

    Parameters
    ----------
    path
        Target file (``.mot``).
    t
        Shape (T,), s, strictly increasing.
    columns
        armocap angle name -> shape (T,), **radians**, finite; written in the given order.
    name
        The file's first line (OpenSim's IK writes ``Coordinates``).
    in_degrees
        Write degrees (converted here) and ``inDegrees=yes``; else radians and ``inDegrees=no``.
    names
        armocap name -> exported name, for the columns it names (every key must be a column);
        default :data:`OPENSIM_COORDINATES`. Other columns keep their names.

    Raises
    ------
    DataError
        Mismatched lengths, non-increasing time, NaN or inf, a name unknown to ``columns``, a
        name OpenSim cannot read, two columns with one exported name; no file is written.
    """
    path = Path(path)
    name = _check_name(name, path)
    times = _check_time(t, path)
    data = _renamed_columns(path, times.size, columns, names, OPENSIM_COORDINATES)
    if in_degrees:
        data = {k: np.degrees(v) for k, v in data.items()}
    description = IK_DESCRIPTION.format(unit="degrees" if in_degrees else "radians") + "\n"
    _write(path, _storage_text(name, times, data, in_degrees, description))


def write_sto(
    path: str | os.PathLike[str],
    t: np.ndarray,
    columns: Mapping[str, np.ndarray],
    *,
    name: str = "Inverse Dynamics Generalized Forces",
    names: Mapping[str, str] | None = None,
) -> None:
    """Write joint torques as an OpenSim storage file (the form OpenSim's ID tool writes).

    Parameters
    ----------
    path
        Target file (``.sto``).
    t
        Shape (T,), s, strictly increasing.
    columns
        armocap torque name -> shape (T,), N m, finite (drop the trajectory's last row, where the
        torques are empty); written in the given order, with ``inDegrees=no``.
    name
        The file's first line (OpenSim's ID tool writes ``Inverse Dynamics Generalized Forces``).
    names
        armocap name -> exported name (every key must be a column); default
        :data:`OPENSIM_MOMENTS`. Other columns keep their names.

    Raises
    ------
    DataError
        As :func:`write_mot`; no file is written.
    """
    path = Path(path)
    name = _check_name(name, path)
    times = _check_time(t, path)
    data = _renamed_columns(path, times.size, columns, names, OPENSIM_MOMENTS)
    _write(path, _storage_text(name, times, data, False, ""))


# --------------------------------------------------------------------------------------------
# .trc
# --------------------------------------------------------------------------------------------


def _shortest(x: float) -> str:
    """The shortest text that reads back to the same double, without a trailing '.0'; NaN empty."""
    if x != x:
        return ""
    text = repr(float(x))
    return text[:-2] if text.endswith(".0") else text


def write_trc(
    path: str | os.PathLike[str],
    t: np.ndarray,
    markers: Mapping[str, np.ndarray],
    *,
    units: str = "mm",
    rate: float,
) -> None:
    """Write marker positions as an OpenSim TRC file (``PathFileType 4``, tab-separated).

    Parameters
    ----------
    path
        Target file (``.trc``); its name is written on the first line, as OpenSim's files do.
    t
        Shape (T,), s, strictly increasing, stepping by ``1/rate`` (median or mean within 1 %,
        the tolerance of armocap's TRC reader).
    markers
        label -> shape (T, 3), **metres**, NaN (all three coordinates) where a marker is missing;
        written as empty fields.
    units
        The file's length unit: 'mm' (OpenSim's usual), 'cm' or 'm'.
    rate
        Frame rate, Hz: DataRate, CameraRate and OrigDataRate.

    Raises
    ------
    DataError
        Bad units or rate, mismatched shapes, non-increasing time or time off the rate, inf, a
        sample with only some coordinates NaN, a label OpenSim cannot read; no file is written.
    """
    path = Path(path)
    if units not in LENGTH_UNITS:
        raise DataError(
            f"units must be one of {', '.join(LENGTH_UNITS)}, got {units!r}", file=path, field="units"
        )
    try:
        rate = float(rate)
    except (TypeError, ValueError):
        rate = math.nan
    if not math.isfinite(rate) or rate <= 0:
        raise DataError(f"rate must be a positive number of Hz, got {rate!r}", file=path, field="rate")
    times = _check_time(t, path)
    if times.size > 1:
        steps = np.diff(times)
        mean = (times[-1] - times[0]) / (times.size - 1)
        if min(abs(float(np.median(steps)) * rate - 1), abs(mean * rate - 1)) > RATE_TOLERANCE:
            raise DataError(
                f"time steps by a median of {float(np.median(steps)):.6g} s, not 1/rate = {1 / rate:.6g} s",
                file=path,
                field="rate",
            )
    if not markers:
        raise DataError("no markers to write", file=path, field="markers")
    labels = [_check_label(label, path, str(label), "marker label") for label in markers]
    if len(set(labels)) != len(labels):
        raise DataError("marker labels must be unique", file=path, field="markers")
    blocks = []
    for label in labels:
        xyz = np.asarray(markers[label], dtype=np.float64)
        if xyz.shape != (times.size, 3):
            raise DataError(
                f"marker {label!r} has shape {xyz.shape}, expected ({times.size}, 3)", file=path, field=label
            )
        if np.isinf(xyz).any():
            raise DataError(f"marker {label!r} has infinite coordinates", file=path, field=label)
        nan = np.isnan(xyz)
        partial = nan.any(axis=1) & ~nan.all(axis=1)
        if partial.any():
            k = int(np.flatnonzero(partial)[0])
            raise DataError(
                f"marker {label!r} has only some coordinates NaN at row {k}; a missing marker "
                "misses all three",
                file=path,
                field=label,
            )
        blocks.append(xyz / LENGTH_UNITS[units])
    values = np.concatenate(blocks, axis=1)
    rate_text = _shortest(rate)
    n = times.size
    lines = [
        f"PathFileType\t4\t(X/Y/Z)\t{path.name}\n",
        "\t".join(TRC_KEYS) + "\n",
        "\t".join([rate_text, rate_text, str(n), str(len(labels)), units, rate_text, "1", str(n)]) + "\n",
        "Frame#\tTime\t" + "".join(f"{label}\t\t\t" for label in labels) + "\n",
        "\t\t" + "".join(f"{a}{i}\t" for i in range(1, len(labels) + 1) for a in "XYZ") + "\n",
        "\n",
    ]
    for k, (time, row) in enumerate(zip(times.tolist(), values.tolist()), start=1):
        lines.append(f"{k}\t{_shortest(time)}\t" + "".join(_shortest(v) + "\t" for v in row) + "\n")
    _write(path, "".join(lines))


# --------------------------------------------------------------------------------------------
# .csv
# --------------------------------------------------------------------------------------------


def write_csv(path: str | os.PathLike[str], table: pd.DataFrame) -> None:
    """Write a table as plain CSV: header row, no index, ',' separated, '\\n' line ends.

    Floats are the shortest text that reads back to the same double (deterministic, exact);
    NaN is an empty cell.  Column names must be unique, non-empty strings.

    Raises
    ------
    DataError
        Not a DataFrame, an empty/duplicate/non-string column name; no file is written.
    """
    import pandas as pd

    path = Path(path)
    if not isinstance(table, pd.DataFrame):
        raise DataError(f"expected a pandas DataFrame, got {type(table).__name__}", file=path, field="table")
    for column in table.columns:
        if not isinstance(column, str) or not column or any(c in column for c in "\r\n"):
            raise DataError(
                f"column name {column!r} must be a non-empty one-line string", file=path, field="table"
            )
    if table.columns.duplicated().any():
        duplicate = str(table.columns[table.columns.duplicated()][0])
        raise DataError(f"column {duplicate!r} appears twice", file=path, field=duplicate)
    with atomic_path(path) as tmp:
        table.to_csv(tmp, index=False, na_rep="", lineterminator="\n", float_format=None)
