"""The project's own writers for motion-capture recordings.

They write the layouts :mod:`armocap.io.readers` reads, as real lab exports look:
:func:`write_optitrack_csv` (OptiTrack Motive CSV, Format Version 1.2x), :func:`write_c3d`
(integer or float C3D through ezc3d), :func:`write_trc` (OpenSim TRC) and
:func:`write_vicon_csv` (Vicon Nexus CSV).

All take ``positions``: label -> array of shape (n_frames, 3) in metres, NaN for occluded
samples (all three coordinates), and convert to ``units``. Files are written atomically: to a
temporary file in the same folder, then moved into place with :func:`os.replace`.
"""

from __future__ import annotations

import hashlib
import os
import struct
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from armocap.errors import DataError
from armocap.files import atomic_path
from armocap.io.common import LENGTH_UNITS, TRC_KEYS

MOTIVE_UNIT_NAMES: dict[str, str] = {"mm": "Millimeters", "cm": "Centimeters", "m": "Meters"}
"""Length unit -> the 'Length Units' value Motive writes."""

INT16_RANGE = 32000
"""Largest magnitude of a stored integer C3D sample (int16 max is 32767; the rest is headroom)."""

_CAPTURE_START_TIME = "2024-01-01 12.00.00.000 PM"


# --------------------------------------------------------------------------------------------
# Shared helpers
# --------------------------------------------------------------------------------------------


def _validate(
    path: Path, times: np.ndarray, positions: Mapping[str, np.ndarray], units: str, rate: float
) -> tuple[np.ndarray, list[str], np.ndarray]:
    """Check writer inputs and return them as arrays in the target units.

    Parameters
    ----------
    path
        Target file (for messages).
    times
        Shape (n_frames,), s, strictly increasing.
    positions
        label -> shape (n_frames, 3), m, NaN for occluded samples (whole rows).
    units
        'mm', 'cm' or 'm'.
    rate
        Frame rate, Hz.

    Returns
    -------
    times
        Shape (n_frames,), float64, s.
    labels
        The labels in the order given.
    xyz
        Shape (n_frames, n_labels, 3), in ``units``, NaN for occluded samples.
    """
    if units not in LENGTH_UNITS:
        raise DataError(
            f"units must be one of {', '.join(LENGTH_UNITS)}, got '{units}'", file=path, field="units"
        )
    if not np.isfinite(rate) or rate <= 0:
        raise DataError(f"rate must be a positive number of Hz, got {rate}", file=path, field="rate")
    t = np.asarray(times, dtype=np.float64)
    if t.ndim != 1 or t.size == 0 or not np.isfinite(t).all():
        raise DataError("times must be a non-empty 1-D array of finite seconds", file=path, field="times")
    if t.size > 1 and np.any(np.diff(t) <= 0):
        raise DataError("times must increase strictly", file=path, field="times")
    labels = list(positions)
    if not labels:
        raise DataError("no markers to write", file=path, field="positions")
    arrays = []
    for label in labels:
        if not isinstance(label, str) or not label.strip() or any(c in label for c in "\t\r\n"):
            raise DataError(
                f"marker label {label!r} must be a non-empty string without tabs or line breaks",
                file=path,
                field="positions",
            )
        xyz = np.asarray(positions[label], dtype=np.float64)
        if xyz.shape != (t.size, 3):
            raise DataError(
                f"positions of '{label}' have shape {xyz.shape}, expected ({t.size}, 3)",
                file=path,
                field=label,
            )
        if np.isinf(xyz).any():
            raise DataError(f"positions of '{label}' contain inf", file=path, field=label)
        nan = np.isnan(xyz)
        if np.any(nan.any(axis=1) & ~nan.all(axis=1)):
            raise DataError(
                f"positions of '{label}' have samples with only some coordinates NaN; occlude all three",
                file=path,
                field=label,
            )
        arrays.append(xyz)
    return t, labels, np.stack(arrays, axis=1) / LENGTH_UNITS[units]


def _atomic_write(path: Path, write: Callable[[Path], None], suffix: str = ".tmp") -> None:
    """Call ``write(temporary_path)`` for a file in ``path``'s folder, then move it to ``path``.

    Parameters
    ----------
    path
        Final file.
    write
        Writes the whole file to the path it is given.
    suffix
        Ending of the temporary file's name (ezc3d needs '.c3d').
    """
    with atomic_path(path, suffix=suffix) as temporary_path:
        write(temporary_path)


def _write_text(path: Path, text: str) -> None:
    """Write ``text`` atomically with '\\n' line ends, UTF-8."""

    def write(target: Path) -> None:
        with open(target, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)

    _atomic_write(path, write)


def _number_rows(frames: np.ndarray, times: np.ndarray, values: np.ndarray, sep: str) -> list[str]:
    """Format data rows: frame number, time and values with 6 decimals; NaN as empty cells.

    Parameters
    ----------
    frames
        Shape (n,), integer frame numbers.
    times
        Shape (n,), s.
    values
        Shape (n, m).
    sep
        Cell separator.
    """
    template = sep.join(["%d", "%.6f"] + ["%.6f"] * values.shape[1])
    # '%.6f' % nan is 'nan'; no formatted number contains those letters
    return [
        (template % (f, t, *row)).replace("nan", "")
        for f, t, row in zip(frames.tolist(), times.tolist(), values.tolist())
    ]


# --------------------------------------------------------------------------------------------
# OptiTrack Motive CSV
# --------------------------------------------------------------------------------------------


def _csv_cell(text: str) -> str:
    """Quote a CSV cell when it holds a comma or a quote."""
    if any(c in text for c in ',"'):
        return '"' + text.replace('"', '""') + '"'
    return text


def _motive_id(name: str) -> str:
    """A deterministic 32-hex-digit asset ID, quoted as Motive writes them."""
    return '"' + hashlib.md5(name.encode("utf-8"), usedforsecurity=False).hexdigest().upper() + '"'


def _fit_rigid(local: np.ndarray, world: np.ndarray, visible: np.ndarray) -> tuple[Rotation, np.ndarray]:
    """Least-squares rigid motions with ``world[f, i] ~ R[f] @ local[i] + t[f]`` (Kabsch).

    In each frame only the visible points are fitted: both point sets are centred on the
    visible points' centroids and :meth:`scipy.spatial.transform.Rotation.align_vectors` gives
    the proper rotation that best maps the centred ``local`` points onto the centred ``world``
    points (equal weights); the translation then maps the local centroid onto the world one.

    Parameters
    ----------
    local
        Shape (k, 3), the body's points in its own frame, length units of ``world``.
    world
        Shape (n, k, 3), measured points (any value where not visible).
    visible
        Shape (n, k), bool, the points to fit; at least 3 non-collinear points per frame.

    Returns
    -------
    rotation
        ``n`` proper rotations from the body's frame to the world frame.
    t
        Shape (n, 3), translations, length units of ``world``.
    """
    rotations = []
    shift = np.empty((len(world), 3))
    for f, seen in enumerate(visible):
        local_centre = local[seen].mean(axis=0)
        world_centre = world[f, seen].mean(axis=0)
        rotation, _ = Rotation.align_vectors(world[f, seen] - world_centre, local[seen] - local_centre)
        rotations.append(rotation)
        shift[f] = world_centre - rotation.apply(local_centre)
    return Rotation.concatenate(rotations), shift


def _solve_rigid_body(xyz: np.ndarray, name: str, path: Path) -> dict[str, np.ndarray]:
    """Solve a rigid body from its markers the way Motive reports it.

    The body's shape is its markers at the first frame where all are visible; its pivot is their
    centroid and its axes are the world axes at that frame (identity rotation there). In each
    frame with at least 3 visible markers the shape is fitted to them (:func:`_fit_rigid`).

    Parameters
    ----------
    xyz
        Shape (n_frames, k, 3), k >= 3, NaN where occluded.
    name
        Rigid body name (for messages).
    path
        Target file (for messages).

    Returns
    -------
    dict
        'quaternion' (n_frames, 4) x, y, z, w (scalar last, w >= 0) of the rotation R with
        world = R @ body + position; 'position' (n_frames, 3) pivot; 'error'
        (n_frames,) mean distance fitted-to-measured marker; 'solved' (n_frames, k, 3) fitted
        marker positions; 'quality' (n_frames, k) 1 where the marker was seen, else 0. All NaN
        where the body is not tracked.
    """
    n_frames, k = xyz.shape[:2]
    visible = ~np.isnan(xyz).any(axis=2)
    complete = np.flatnonzero(visible.all(axis=1))
    if k < 3 or complete.size == 0:
        raise DataError(
            f"rigid body '{name}' needs at least 3 markers, all visible in one frame", file=path, field=name
        )
    local = xyz[complete[0]] - xyz[complete[0]].mean(axis=0)
    tracked = visible.sum(axis=1) >= 3
    weight = visible[tracked].astype(np.float64)
    world = np.nan_to_num(xyz[tracked])
    rotation, shift = _fit_rigid(local, world, visible[tracked])
    solved = np.einsum("nab,kb->nka", rotation.as_matrix(), local) + shift[:, None, :]
    distance = np.linalg.norm(solved - world, axis=2)
    out = {
        "quaternion": np.full((n_frames, 4), np.nan),
        "position": np.full((n_frames, 3), np.nan),
        "error": np.full(n_frames, np.nan),
        "solved": np.full((n_frames, k, 3), np.nan),
        "quality": np.full((n_frames, k), np.nan),
    }
    if tracked.any():
        out["quaternion"][tracked] = rotation.as_quat(canonical=True)  # x, y, z, w; w >= 0
        out["position"][tracked] = shift
        out["error"][tracked] = (distance * weight).sum(axis=1) / weight.sum(axis=1)
        out["solved"][tracked] = solved
        out["quality"][tracked] = weight
    return out


def write_optitrack_csv(
    path: str | os.PathLike[str],
    times: np.ndarray,
    positions: Mapping[str, np.ndarray],
    *,
    units: str = "mm",
    rate: float,
    rigid_bodies: Mapping[str, list[str]] | None = None,
    take_name: str = "armocap",
    version: str = "1.23",
) -> None:
    """Write an OptiTrack Motive CSV export.

    Layout: header pairs line, empty line, ``Type``/``Name``/``ID`` rows, the
    Rotation/Position row, ``Frame,Time (Seconds),X,Y,Z,...`` and one row per frame, numbers with
    6 decimals, occluded samples as empty cells. Each rigid body gives a "Rigid Body" group
    (Rotation X, Y, Z, W: the unit quaternion, scalar last with W >= 0, of the rotation from the
    body's frame to the world frame; Position X, Y, Z; Mean Marker Error) followed by its
    "Rigid Body Marker" groups (solved Position X, Y, Z and Marker Quality); then every label of
    ``positions`` follows as a "Marker" group.

    Parameters
    ----------
    path
        Target file.
    times
        Shape (n_frames,), s.
    positions
        label -> shape (n_frames, 3), m, NaN when occluded.
    units
        Length unit written: 'mm', 'cm' or 'm'.
    rate
        Frame rate, Hz (Capture and Export Frame Rate).
    rigid_bodies
        Rigid body name -> labels of its markers (keys of ``positions``, at least 3; by Motive's
        convention named like ``"Shoulder:Marker1"``). The body is solved from them (see
        :func:`_solve_rigid_body`).
    take_name
        'Take Name' header value.
    version
        'Format Version' header value.
    """
    path = Path(path)
    t, labels, xyz = _validate(path, times, positions, units, rate)
    bodies = dict(rigid_bodies or {})
    header = [
        "Format Version",
        version,
        "Take Name",
        take_name,
        "Take Notes",
        "",
        "Capture Frame Rate",
        f"{rate:.6f}",
        "Export Frame Rate",
        f"{rate:.6f}",
        "Capture Start Time",
        _CAPTURE_START_TIME,
        "Total Frames in Take",
        str(t.size),
        "Total Exported Frames",
        str(t.size),
        "Rotation Type",
        "Quaternion",
        "Length Units",
        MOTIVE_UNIT_NAMES[units],
        "Coordinate Space",
        "Global",
    ]
    # columns: (type, name, id, component, axis, values (n_frames,))
    columns: list[tuple[str, str, str, str, str, np.ndarray]] = []
    for body, members in bodies.items():
        unknown = [m for m in members if m not in positions]
        if unknown:
            raise DataError(
                f"rigid body '{body}' lists markers not in positions: {', '.join(unknown)}",
                file=path,
                field=body,
            )
        solved = _solve_rigid_body(xyz[:, [labels.index(m) for m in members]], body, path)
        for a, axis in enumerate("XYZW"):
            columns.append(
                ("Rigid Body", body, _motive_id(body), "Rotation", axis, solved["quaternion"][:, a])
            )
        for a, axis in enumerate("XYZ"):
            columns.append(("Rigid Body", body, _motive_id(body), "Position", axis, solved["position"][:, a]))
        columns.append(("Rigid Body", body, _motive_id(body), "Mean Marker Error", "", solved["error"]))
        for m, member in enumerate(members):
            marker_id = _motive_id(f"{body}/{member}")
            for a, axis in enumerate("XYZ"):
                columns.append(
                    ("Rigid Body Marker", member, marker_id, "Position", axis, solved["solved"][:, m, a])
                )
            columns.append(
                ("Rigid Body Marker", member, marker_id, "Marker Quality", "", solved["quality"][:, m])
            )
    for i, label in enumerate(labels):
        for a, axis in enumerate("XYZ"):
            columns.append(("Marker", label, _motive_id(f"marker/{label}"), "Position", axis, xyz[:, i, a]))

    def row(first: str, second: str, cells: list[str]) -> str:
        return ",".join([first, second, *cells])

    lines = [
        ",".join(_csv_cell(c) for c in header),
        "",
        row("", "Type", [c[0] for c in columns]),
        row("", "Name", [_csv_cell(c[1]) for c in columns]),
        row("", "ID", [c[2] for c in columns]),
        row("", "", [c[3] for c in columns]),
        row("Frame", "Time (Seconds)", [c[4] for c in columns]),
    ]
    values = np.stack([c[5] for c in columns], axis=1)
    lines.extend(_number_rows(np.arange(t.size), t, values, ","))
    _write_text(path, "\n".join(lines) + "\n")


# --------------------------------------------------------------------------------------------
# TRC
# --------------------------------------------------------------------------------------------


def write_trc(
    path: str | os.PathLike[str],
    times: np.ndarray,
    positions: Mapping[str, np.ndarray],
    *,
    units: str = "mm",
    rate: float,
    style: str = "armocap",
) -> None:
    """Write an OpenSim TRC file (``PathFileType 4``, tab-separated).

    Layout: ``PathFileType 4 (X/Y/Z) <file name>``, the key line ``DataRate CameraRate NumFrames
    NumMarkers Units OrigDataRate OrigDataStartFrame OrigNumFrames`` and its values, the line
    ``Frame# Time M1 (2 empty) M2 ...``, the line ``(2 empty) X1 Y1 Z1 X2 ...``, an empty line,
    then one row per frame (frame numbers from 1, 6 decimals, occluded samples as empty cells).

    ``style='opensim'`` writes what OpenSim's own TRCFileAdapter writes instead: rates as given,
    OrigDataStartFrame 0, three tabs after every marker name, a tab after every cell of the
    X/Y/Z line and of the data rows, 17 significant digits and occluded samples as ``nan``.

    Parameters
    ----------
    path
        Target file.
    times
        Shape (n_frames,), s.
    positions
        label -> shape (n_frames, 3), m, NaN when occluded.
    units
        Length unit written: 'mm', 'cm' or 'm'.
    rate
        Frame rate, Hz.
    """
    path = Path(path)
    t, labels, xyz = _validate(path, times, positions, units, rate)
    n_frames, n_labels = xyz.shape[:2]
    lines = [
        "\t".join(["PathFileType", "4", "(X/Y/Z)", path.name]),
        "\t".join(TRC_KEYS),
        "\t".join(
            [
                f"{rate:.6f}",
                f"{rate:.6f}",
                str(n_frames),
                str(n_labels),
                units,
                f"{rate:.6f}",
                "1",
                str(n_frames),
            ]
        ),
        "\t".join(["Frame#", "Time"] + [cell for label in labels for cell in (label, "", "")]),
        "\t".join(["", ""] + [f"{a}{i + 1}" for i in range(n_labels) for a in "XYZ"]),
        "",
    ]
    if style == "opensim":
        lines = [
            "\t".join(["PathFileType", "4", "(X/Y/Z)", str(path)]),
            lines[1],
            "\t".join(
                [
                    f"{rate:.17g}",
                    f"{rate:.17g}",
                    str(n_frames),
                    str(n_labels),
                    units,
                    f"{rate:.17g}",
                    "0",
                    str(n_frames),
                ]
            ),
            "".join(["Frame#\tTime\t"] + [f"{label}\t\t\t" for label in labels]),
            "\t\t" + "".join(f"{a}{i + 1}\t" for i in range(n_labels) for a in "XYZ"),
            "",
        ]
        for k in range(n_frames):
            cells = [f"{k + 1}", f"{t[k]:.17g}"] + [f"{v:.17g}" for v in xyz[k].reshape(-1)]
            lines.append("\t".join(cells) + "\t")
    elif style == "armocap":
        lines.extend(_number_rows(np.arange(1, n_frames + 1), t, xyz.reshape(n_frames, -1), "\t"))
    else:
        raise DataError(f"unknown TRC style '{style}' (armocap or opensim)", file=path, field="style")
    _write_text(path, "\n".join(lines) + "\n")


# --------------------------------------------------------------------------------------------
# Vicon Nexus CSV
# --------------------------------------------------------------------------------------------


def write_vicon_csv(
    path: str | os.PathLike[str],
    times: np.ndarray,
    positions: Mapping[str, np.ndarray],
    *,
    units: str = "mm",
    rate: float,
    subject: str | None = "Subject",
    first_frame: int = 1,
    devices: bool = False,
) -> None:
    """Write a Vicon Nexus CSV export (a 'Trajectories' section).

    Layout: ``Trajectories``, the rate line, the label row (``Subject:Marker`` over each X),
    ``Frame,Sub Frame,X,Y,Z,...``, the units row, then one row per frame (Frame from
    ``first_frame``, Sub Frame 0, 6 decimals, occluded samples as empty cells) and a blank line.

    Parameters
    ----------
    path
        Target file.
    times
        Shape (n_frames,), s, on the frame grid: Frame = first_frame + round((t - t_0) rate).
    positions
        label -> shape (n_frames, 3), m, NaN when occluded.
    units
        Length unit written: 'mm', 'cm' or 'm'.
    rate
        Frame rate, Hz.
    subject
        The subject name prefixed to every label (``Subject:label``), or None for none.
    first_frame
        Frame number of the first row.
    devices
        Also write a 'Devices' section first (one force plate at 10 samples per frame, zeros), as
        exports with analog devices have.
    """
    path = Path(path)
    t, labels, xyz = _validate(path, times, positions, units, rate)
    n_frames, n_labels = xyz.shape[:2]
    frames = first_frame + np.rint((t - t[0]) * rate).astype(np.int64)
    if frames.size > 1 and np.any(np.diff(frames) <= 0):
        raise DataError("times must lie on distinct frames of the rate", file=path, field="times")
    lines: list[str] = []
    if devices:
        lines += [
            "Devices",
            f"{10 * rate:g}",
            ",,Force Plate 1 - Force,,",
            "Frame,Sub Frame,Fx,Fy,Fz",
            ",,N,N,N",
            *(f"{f},{s},0.000000,0.000000,0.000000" for f in frames.tolist() for s in range(10)),
            "",
        ]
    names = [f"{subject}:{label}" if subject else label for label in labels]
    lines += [
        "Trajectories",
        f"{rate:g}",
        ",".join(["", ""] + [cell for name in names for cell in (_csv_cell(name), "", "")]),
        ",".join(["Frame", "Sub Frame"] + ["X", "Y", "Z"] * n_labels),
        ",".join(["", ""] + [units] * (3 * n_labels)),
    ]
    template = ",".join(["%d", "0"] + ["%.6f"] * (3 * n_labels))
    lines += [
        (template % (f, *row)).replace("nan", "")
        for f, row in zip(frames.tolist(), xyz.reshape(n_frames, -1).tolist())
    ]
    _write_text(path, "\n".join(lines) + "\n\n")


# --------------------------------------------------------------------------------------------
# C3D
# --------------------------------------------------------------------------------------------


def _c3d_parameter_data(raw: bytes | bytearray, group: str, name: str) -> tuple[int, int, int]:
    """Locate the data of parameter GROUP:NAME in an Intel-format C3D.

    Returns
    -------
    offset
        Byte offset of the parameter's first value.
    kind
        C3D type code (-1 char, 1 byte, 2 int16, 4 float32).
    count
        Number of values (product of the dimensions).
    """
    start = (raw[0] - 1) * 512
    if raw[start + 3] != 84:
        raise DataError("only Intel-format C3D files can be converted to integer storage", field="processor")
    groups: dict[int, str] = {}
    parameters: list[tuple[int, str, int]] = []
    position = start + 4
    while position + 2 < len(raw):
        n_chars = abs(struct.unpack_from("<b", raw, position)[0])
        group_id = struct.unpack_from("<b", raw, position + 1)[0]
        if n_chars == 0:
            break
        label = bytes(raw[position + 2 : position + 2 + n_chars]).decode("ascii").upper()
        link = position + 2 + n_chars
        step = struct.unpack_from("<h", raw, link)[0]
        if group_id < 0:
            groups[-group_id] = label
        else:
            parameters.append((group_id, label, link + 2))
        if step == 0:
            break
        position = link + step
    for group_id, label, data in parameters:
        if groups.get(group_id) == group and label == name:
            kind = struct.unpack_from("<b", raw, data)[0]
            n_dims = raw[data + 1]
            count = int(np.prod([raw[data + 2 + d] for d in range(n_dims)])) if n_dims else 1
            return data + 2 + n_dims, kind, count
    raise DataError(
        f"parameter {group}:{name} not found in the C3D written by ezc3d", field=f"{group}:{name}"
    )


def _to_integer_c3d(
    raw: bytes, xyz: np.ndarray, analog: np.ndarray, point_scale: float, analog_scales: np.ndarray
) -> bytes:
    """Turn an Intel float C3D written by ezc3d into integer (int16) storage.

    ezc3d always writes float storage (it flips a positive POINT:SCALE to negative), so the
    data block is re-encoded here from the original float64 values, and the header scale
    factor, POINT:SCALE and ANALOG:SCALE are patched. Stored value = round(value / scale);
    occluded points get X = Y = Z = 0 and a residual word of -1 (valid points: 0).

    Parameters
    ----------
    raw
        The float C3D ezc3d wrote for the same data (header and parameters are kept).
    xyz
        Shape (n_frames, n_points, 3), file units, NaN where occluded.
    analog
        Shape (n_frames * ratio, n_channels), or (0, 0) without analog data.
    point_scale
        POINT:SCALE (> 0), file units per integer step.
    analog_scales
        Shape (n_channels,), ANALOG:SCALE per channel (GEN_SCALE is 1, OFFSET 0).

    Returns
    -------
    bytes
        The integer C3D.
    """
    n_frames, n_points = xyz.shape[:2]
    n_channels = analog.shape[1] if analog.size else 0
    data_start = struct.unpack_from("<H", raw, 16)[0]
    if struct.unpack_from("<HH", raw, 2) != (n_points, analog.size // max(n_frames, 1)):
        raise DataError("unexpected point/analog counts in the C3D written by ezc3d", field="POINT:USED")
    occluded = np.isnan(xyz).any(axis=2)
    stored_xyz = np.rint(np.where(occluded[:, :, None], 0.0, xyz) / point_scale)
    word = np.where(occluded, -1.0, 0.0)[:, :, None]
    stored = [np.concatenate([stored_xyz, word], axis=2).reshape(n_frames, -1)]
    if n_channels:
        stored.append(np.rint(analog / analog_scales).reshape(n_frames, -1))
    block_values = np.concatenate(stored, axis=1)
    if np.abs(block_values).max(initial=0.0) > 32767:
        raise DataError("values do not fit int16 storage", field="POINT:SCALE")
    block = block_values.astype("<i2").tobytes()
    block += b"\x00" * (-len(block) % 512)
    out = bytearray(raw[: (data_start - 1) * 512]) + block
    struct.pack_into("<f", out, 12, point_scale)
    offset, kind, _ = _c3d_parameter_data(out, "POINT", "SCALE")
    if kind != 4:
        raise DataError("POINT:SCALE is not a float parameter", field="POINT:SCALE")
    struct.pack_into("<f", out, offset, point_scale)
    if n_channels:
        offset, kind, count = _c3d_parameter_data(out, "ANALOG", "SCALE")
        if kind != 4 or count != n_channels:
            raise DataError("ANALOG:SCALE does not have one float per channel", field="ANALOG:SCALE")
        struct.pack_into(f"<{n_channels}f", out, offset, *analog_scales.astype(float))
    return bytes(out)


def _int16_scale(values: np.ndarray) -> float:
    """Scale (units per integer step, float32-exact) so that ``values`` fit int16 storage."""
    finite = np.abs(values[np.isfinite(values)])
    largest = float(finite.max()) if finite.size else 0.0
    return float(np.float32(largest / INT16_RANGE)) if largest > 0 else 1.0


def write_c3d(
    path: str | os.PathLike[str],
    times: np.ndarray,
    positions: Mapping[str, np.ndarray],
    *,
    units: str = "mm",
    rate: float,
    integer: bool = False,
    analog: np.ndarray | None = None,
    analog_rate: float | None = None,
) -> None:
    """Write a C3D file with ezc3d.

    Float storage (POINT:SCALE = -1, float32 samples) by default; integer storage (int16 samples,
    POINT:SCALE > 0) with ``integer=True``: the scale is chosen so the largest coordinate is
    stored as 32000, so the round-off is at most ``POINT:SCALE / 2`` per coordinate (file units);
    analog channels get their own ANALOG:SCALE likewise. Occluded samples are written as
    X = Y = Z = 0 with residual -1. Only the frame rate is stored: ``times`` are checked but a
    reader gets ``t = i / rate``.

    Parameters
    ----------
    path
        Target file.
    times
        Shape (n_frames,), s.
    positions
        label -> shape (n_frames, 3), m, NaN when occluded.
    units
        POINT:UNITS: 'mm', 'cm' or 'm'.
    rate
        POINT:RATE, Hz.
    integer
        Integer (True) or float (False) storage.
    analog
        Shape (n_frames * analog_rate / rate, n_channels), analog samples (channels labelled
        ``analog_1`` ...), or None.
    analog_rate
        ANALOG:RATE, Hz, an integer multiple of ``rate``; required with ``analog``.
    """
    import ezc3d

    path = Path(path)
    _, labels, xyz = _validate(path, times, positions, units, rate)
    n_frames, n_labels = xyz.shape[:2]
    occluded = np.isnan(xyz).any(axis=2)

    samples = np.empty((0, 0))
    if analog is not None:
        samples = np.asarray(analog, dtype=np.float64)
        if analog_rate is None or not np.isfinite(analog_rate) or analog_rate <= 0:
            raise DataError("analog data need a positive analog_rate", file=path, field="analog_rate")
        ratio = analog_rate / rate
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise DataError(
                f"analog_rate {analog_rate} Hz must be an integer multiple of the frame rate {rate} Hz",
                file=path,
                field="analog_rate",
            )
        if samples.ndim != 2 or samples.shape[0] != n_frames * round(ratio) or samples.shape[1] < 1:
            raise DataError(
                f"analog must have shape ({n_frames * round(ratio)}, n_channels), got {samples.shape}",
                file=path,
                field="analog",
            )
        if not np.isfinite(samples).all():
            raise DataError("analog data must be finite", file=path, field="analog")

    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [float(rate)]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(labels)
    c3d["parameters"]["POINT"]["UNITS"]["value"] = [units]
    c3d["parameters"]["POINT"]["SCALE"]["value"] = [-1.0]
    points = np.ones((4, n_labels, n_frames))
    points[:3] = np.where(occluded[:, :, None], 0.0, xyz).transpose(2, 1, 0)
    c3d["data"]["points"] = points
    residuals = np.where(occluded, -1.0, 0.0).T[None, :, :]
    c3d["data"]["meta_points"]["residuals"] = residuals
    n_channels = samples.shape[1] if analog is not None else 0
    if n_channels:
        c3d["parameters"]["ANALOG"]["RATE"]["value"] = [float(analog_rate)]
        c3d["parameters"]["ANALOG"]["LABELS"]["value"] = tuple(f"analog_{i + 1}" for i in range(n_channels))
        c3d["parameters"]["ANALOG"]["SCALE"]["value"] = np.ones(n_channels)
        c3d["parameters"]["ANALOG"]["GEN_SCALE"]["value"] = np.array([1.0])
        c3d["data"]["analogs"] = samples.T[None, :, :].copy()
    c3d.add_parameter("MANUFACTURER", "SOFTWARE", ["armocap"])

    def write(target: Path) -> None:
        c3d.write(str(target))
        if integer:
            analog_scales = np.array([_int16_scale(samples[:, c]) for c in range(n_channels)])
            converted = _to_integer_c3d(target.read_bytes(), xyz, samples, _int16_scale(xyz), analog_scales)
            target.write_bytes(converted)

    _atomic_write(path, write, suffix=".c3d")
