"""C3D (integer or float storage), checked before and read with :mod:`ezc3d` into a :class:`~armocap.io.common.Recording`."""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from armocap.errors import DataError
from armocap.io.common import (
    _UNIT_NAMES,
    LENGTH_UNITS,
    Recording,
    _check_magnitude,
    _check_unique,
    _parse_rate,
    _unit_from_name,
)

_C3D_ERRORS = (RuntimeError, OSError, ValueError, IndexError, TypeError, MemoryError)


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
        raise DataError(
            f"the file has {size} bytes, fewer than a C3D header and one parameter "
            f"block (1024); truncated or not a C3D file",
            field="C3D header",
        )
    if raw[1] != 0x50:
        raise DataError(
            f"byte 2 of the header is {raw[1]}, not the C3D key 80 (0x50); not a C3D file", field="C3D header"
        )
    parameter_block = raw[0]
    if parameter_block < 2 or (parameter_block - 1) * 512 + 4 > size:
        raise DataError(
            f"the header puts the parameter section at block {parameter_block}, "
            f"outside the file of {size} bytes",
            field="C3D header",
        )
    start = (parameter_block - 1) * 512
    processor = raw[start + 3]
    if processor not in _C3D_PROCESSORS:
        raise DataError(
            f"unknown processor type {processor} in the parameter section (84 Intel, "
            f"85 DEC, 86 MIPS); the file is damaged",
            field="C3D parameters",
        )
    if processor == 86:
        raise DataError(
            "big-endian (MIPS) C3D files are not supported by ezc3d; convert the "
            "file to Intel format (e.g. with Mokka or the vendor's software)",
            field="C3D parameters",
        )
    n_points, analog_per_frame, first, last = struct.unpack_from("<4H", raw, 2)
    data_block = struct.unpack_from("<H", raw, 16)[0]
    sign_byte = raw[13] if processor == 85 else raw[15]  # DEC: sign in the first 16-bit word
    float_storage = bool(sign_byte & 0x80)
    if data_block <= parameter_block or (data_block - 1) * 512 > size:
        raise DataError(
            f"the header puts the data at block {data_block}, which is not after "
            f"the parameter section (block {parameter_block}) and inside the file "
            f"({size} bytes)",
            field="C3D header",
        )
    data_start = (data_block - 1) * 512
    parameters = _c3d_walk_parameters(raw, start + 4, data_start)
    if analog_per_frame:
        _c3d_check_analog(raw, parameters, analog_per_frame)

    declared: int | None = None
    if last < 65535:
        if last < first:
            raise DataError(
                f"the header's last frame {last} is before its first frame {first}", field="C3D header"
            )
        declared = last - first + 1
        frame_bytes = (4 * n_points + analog_per_frame) * (4 if float_storage else 2)
        if declared * frame_bytes > size - data_start:
            held = (size - data_start) // frame_bytes if frame_bytes else 0
            raise DataError(
                f"the header announces {declared} frames but the data block holds "
                f"only {held}; the file is truncated",
                field="POINT:FRAMES",
            )
    return _C3DLayout(
        _C3D_PROCESSORS[processor],
        n_points,
        analog_per_frame,
        first,
        last,
        float_storage,
        data_start,
        declared,
    )


_C3DParameters = dict[tuple[int, str], tuple[int, tuple[int, ...], int]]


def _printable(text: str, limit: int = 40) -> str:
    """``text`` for a message: non-printable characters as '?', at most ``limit`` characters."""
    shown = "".join(c if c.isascii() and c.isprintable() else "?" for c in text)
    return shown if len(shown) <= limit else shown[: limit - 3] + "..."


def _c3d_walk_parameters(raw: bytes, position: int, end: int) -> dict[str, _C3DParameters]:
    """Walk the group and parameter records from ``position``; all must lie before ``end``.

    The records end at a zero name length (the section's unused bytes are zeros), which may be
    the last byte before the data section, or at a record whose pointer to the next is zero.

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
        if position >= end:
            raise DataError(
                "the parameter section runs into the data section without an end record; the file is damaged",
                field="C3D parameters",
            )
        n_chars = struct.unpack_from("<b", raw, position)[0]
        if n_chars == 0:  # the end record is one byte: it may be the last before the data
            return done()
        if position + 2 > end:
            raise DataError(
                "the parameter section runs into the data section without an end record; the file is damaged",
                field="C3D parameters",
            )
        record_id = struct.unpack_from("<b", raw, position + 1)[0]
        name_end = position + 2 + abs(n_chars)
        name = raw[position + 2 : min(name_end, end)].decode("latin-1")
        group = groups.get(abs(record_id), f"group {abs(record_id)}")
        where = _printable(name if record_id < 0 else f"{group}:{name}")
        if record_id == 0:
            raise DataError(
                f"parameter record '{name}' has group id 0; the parameter section is damaged",
                field="C3D parameters",
            )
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
                raise DataError(
                    f"parameter '{where}' has type {kind}, not one of -1 (char), 1 "
                    f"(byte), 2 (int16), 4 (float); the file is damaged",
                    field=where,
                )
            if n_dims > 7 or body + 2 + n_dims > end:
                raise DataError(f"parameter '{where}' has {n_dims} dimensions (at most 7)", field=where)
            dims = tuple(raw[body + 2 + d] for d in range(n_dims))
            count = int(np.prod(dims)) if n_dims else 1
            values_end = body + 2 + n_dims + abs(kind) * count
            found[(record_id, name.upper())] = (kind, dims, body + 2 + n_dims)
            content_end = values_end + 1 + (raw[values_end] if values_end < end else 0)
        if content_end > end:
            raise DataError(
                f"record '{where}' runs past the parameter section (into the data section at byte {end})",
                field=where,
            )
        if link == 0:
            return done()
        following = name_end + link
        if following < content_end or following > end:
            raise DataError(
                f"record '{where}' points to the next record at byte {following}, "
                f"outside {content_end}..{end}; the parameter section is damaged",
                field=where,
            )
        position = following
    raise DataError("the parameter section does not end", field="C3D parameters")


def _c3d_parameter_values(raw: bytes, walked: dict[str, Any], group: str, name: str) -> np.ndarray | None:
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
        raise DataError(
            f"the header announces {analog_per_frame} analog samples per frame but "
            f"ANALOG:USED does not give a channel count",
            field="ANALOG:USED",
        )
    channels = int(used[0])
    if analog_per_frame % channels:
        raise DataError(
            f"the header's {analog_per_frame} analog samples per frame are not a "
            f"multiple of ANALOG:USED = {channels}",
            field="ANALOG:USED",
        )
    for name in ("SCALE", "OFFSET"):
        total, index = 0, 1
        while True:
            values = _c3d_parameter_values(raw, walked, "ANALOG", name if index == 1 else f"{name}{index}")
            if values is None:
                break
            total += values.size
            index += 1
        if total < channels:
            raise DataError(
                f"ANALOG:{name} gives {total} values for {channels} analog channels", field=f"ANALOG:{name}"
            )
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
        raise DataError(
            f"ezc3d could not read the file (truncated or not a C3D file?): {error}", field="C3D"
        ) from error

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
    rate = _parse_rate(
        rate_value if rate_value is not None else c3d["header"]["points"]["frame_rate"], "POINT:RATE"
    )

    # ezc3d silently returns the frames it could read from a cut data block (and adjusts the
    # header and POINT:FRAMES it returns): compare with the frame count the file's header declares
    expected = layout.declared_frames
    if expected is not None and n_frames < expected:
        raise DataError(
            f"the header announces {expected} frames but the data block holds "
            f"only {n_frames}; the file is truncated",
            field="POINT:FRAMES",
        )
    if n_frames == 0:
        raise DataError("the C3D file holds no frames", field="POINT:FRAMES")

    xyz = points[:3].transpose(2, 1, 0)  # (n_frames, n_points, 3)
    residuals = np.asarray(c3d["data"]["meta_points"]["residuals"], dtype=np.float64)
    occluded = (residuals[0].T < 0) if residuals.size else np.zeros(xyz.shape[:2], dtype=bool)
    occluded |= np.isnan(xyz).any(axis=2)
    inf_hits = np.argwhere(np.isinf(xyz).any(axis=2) & ~occluded)
    if inf_hits.size:
        frame, point = inf_hits[0]
        raise DataError(
            f"non-finite coordinate at frame {frame} for a point marked valid", field=labels[point]
        )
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
    return Recording.from_arrays(
        times, labels, xyz_m, rate=rate, path=path, format="c3d", source_units=units, meta=meta
    )
