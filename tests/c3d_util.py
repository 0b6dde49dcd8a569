"""Helpers for tests that write C3D files with ezc3d and change bytes of them on purpose.

Every file is written by the test that uses it (with armocap's writer or ezc3d's); these helpers
find a parameter's bytes in such a file and patch them, so that a test can reproduce a layout
another vendor writes, or a damage, one field at a time.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

BLOCK = 512


@dataclass(frozen=True)
class Record:
    """One group or parameter record of a C3D parameter section (Intel format)."""

    offset: int  # its name-length byte
    group: str  # the group's name (for a group record, its own name)
    name: str  # the parameter's name ('' for a group record)
    kind: int  # -1 char, 1 byte, 2 int16, 4 float32 (0 for a group record)
    dims: tuple[int, ...]
    values: int  # byte offset of its first value (of the description for a group record)


def records(raw: bytes) -> tuple[list[Record], int]:
    """The records of a well-formed parameter section and the offset of its end record."""
    position = (raw[0] - 1) * BLOCK + 4
    groups: dict[int, str] = {}
    found = []
    while True:
        n_chars = struct.unpack_from("<b", raw, position)[0]
        if n_chars == 0:
            return found, position
        record_id = struct.unpack_from("<b", raw, position + 1)[0]
        label = raw[position + 2 : position + 2 + abs(n_chars)].decode()
        link_at = position + 2 + abs(n_chars)
        link = struct.unpack_from("<h", raw, link_at)[0]
        if record_id < 0:
            groups[-record_id] = label
            found.append(Record(position, label, "", 0, (), link_at + 2))
        else:
            kind, n_dims = struct.unpack_from("<bB", raw, link_at + 2)
            dims = tuple(raw[link_at + 4 : link_at + 4 + n_dims])
            found.append(Record(position, groups[record_id], label, kind, dims, link_at + 4 + n_dims))
        if link == 0:
            return found, link_at + 2
        position = link_at + link


def record(raw: bytes, group: str, name: str) -> Record:
    """The record of GROUP:NAME."""
    for r in records(raw)[0]:
        if r.group == group and r.name == name:
            return r
    raise KeyError(f"{group}:{name}")


def data_start(raw: bytes) -> int:
    """Byte offset of the data section, as the header gives it."""
    return (struct.unpack_from("<H", raw, 16)[0] - 1) * BLOCK


def patched(raw: bytes, *edits: tuple[int, str, float | int | bytes]) -> bytes:
    """``raw`` with each (offset, struct format, value) written in place."""
    out = bytearray(raw)
    for offset, fmt, value in edits:
        struct.pack_into(fmt, out, offset, value)
    return bytes(out)


def set_parameter(raw: bytes, group: str, name: str, value: float) -> bytes:
    """``raw`` with the first value of the numeric parameter GROUP:NAME set to ``value``."""
    r = record(raw, group, name)
    fmt = {1: "<b", 2: "<h", 4: "<f"}[r.kind]
    return patched(raw, (r.values, fmt, value))


def rename(raw: bytes, group: str, name: str, new: str) -> bytes:
    """``raw`` with the parameter GROUP:NAME renamed (same length)."""
    assert len(new) == len(name)
    r = record(raw, group, name)
    return patched(raw, (r.offset + 2, f"{len(new)}s", new.encode()))


def header_words(raw: bytes, **values: float) -> bytes:
    """``raw`` with header words changed: n_points, analog, first, last, scale, data_block, rate."""
    where = {
        "n_points": (2, "<H"),
        "analog": (4, "<H"),
        "first": (6, "<H"),
        "last": (8, "<H"),
        "scale": (12, "<f"),
        "data_block": (16, "<H"),
        "subframes": (18, "<H"),
        "rate": (20, "<f"),
    }
    return patched(raw, *((where[k][0], where[k][1], v) for k, v in values.items()))


def ezc3d_file(
    path: Path,
    *,
    n_points: int = 2,
    n_frames: int = 10,
    rate: float = 100.0,
    analog_channels: int = 0,
    analog_rate: float = 1000.0,
    plates: int = 0,
    padding: int = 0,
    extra: dict[tuple[str, str], list[float]] | None = None,
) -> bytes:
    """Write a float C3D with ezc3d (points on a known ramp, analog channels of known values)
    and return its bytes. ``padding`` characters more in three MANUFACTURER parameters move the
    end of the parameter section by as many bytes; ``extra`` adds (GROUP, NAME) -> values
    parameters (ezc3d stores numbers as floats: see :func:`retyped`)."""
    import ezc3d

    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(f"P{i}" for i in range(n_points))
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    points = np.ones((4, n_points, n_frames))
    points[:3] = 100.0 + np.arange(3 * n_points * n_frames, dtype=float).reshape(3, n_points, n_frames)
    c3d["data"]["points"] = points
    if analog_channels:
        ratio = round(analog_rate / rate)
        c3d["parameters"]["ANALOG"]["RATE"]["value"] = [analog_rate]
        c3d["parameters"]["ANALOG"]["LABELS"]["value"] = tuple(f"F{i}" for i in range(analog_channels))
        c3d["parameters"]["ANALOG"]["SCALE"]["value"] = np.ones(analog_channels)
        c3d["parameters"]["ANALOG"]["GEN_SCALE"]["value"] = np.array([1.0])
        samples = np.arange(analog_channels * n_frames * ratio, dtype=float).reshape(analog_channels, -1)
        c3d["data"]["analogs"] = (1.0 + samples / 7.0)[None]
    if plates:
        c3d["parameters"]["FORCE_PLATFORM"]["USED"]["value"] = [plates]
    c3d.add_parameter("MANUFACTURER", "SOFTWARE", ["test"])
    for (group, name), values in (extra or {}).items():
        c3d.add_parameter(group, name, list(values))
    for k in range(3):  # each at most 255 characters (a dimension is one byte)
        c3d.add_parameter("MANUFACTURER", f"NOTE{k}", ["x" * (1 + min(254, max(0, padding - 254 * k)))])
    c3d.write(str(path))
    return path.read_bytes()


def ending_on_the_last_byte(path: Path, **kw) -> bytes:
    """Write :func:`ezc3d_file` with MANUFACTURER:SOFTWARE grown until the parameter section's
    end record (its zero name length) is the last byte before the data section, as in Kistler's
    force-plate export; the file ezc3d writes is valid, and ezc3d reads it."""
    for padding in range(3 * 254):
        raw = ezc3d_file(path, padding=padding, **kw)
        if records(raw)[1] == data_start(raw) - 1:
            return raw
    raise AssertionError("no padding puts the end record on the last byte of the parameter section")


def without_points(raw: bytes, *, rotations: int = 0) -> bytes:
    """``raw`` with POINT:USED and the header's point count set to 0 (a file of analog channels,
    force plates or rotations only), and ROTATION:USED set when ``rotations``."""
    out = header_words(set_parameter(raw, "POINT", "USED", 0), n_points=0)
    if rotations:
        out = set_parameter(out, "ROTATION", "USED", rotations)
    return out


def retyped(raw: bytes, group: str, name: str, kind: int) -> bytes:
    """``raw`` with the numeric parameter GROUP:NAME stored as another type (1 byte, 2 int16,
    4 float32), its values unchanged: the record's pointer to the next grows by the bytes it
    gains, and as many zero bytes at the end of the parameter section give way, so the records
    after it and the data stay valid."""
    r = record(raw, group, name)
    count = int(np.prod(r.dims)) if r.dims else 1
    letter = {1: "b", 2: "h", 4: "f"}
    values = struct.unpack_from(f"<{count}{letter[r.kind]}", raw, r.values)
    new = struct.pack(f"<{count}{letter[kind]}", *(float(v) if kind == 4 else int(v) for v in values))
    grown = len(new) - count * abs(r.kind)
    start = data_start(raw)
    section = raw[(raw[0] - 1) * BLOCK : start]
    free = len(section) - len(section.rstrip(b"\0"))
    assert free > grown + 1, "no room in the parameter section"
    link_at = r.offset + 2 + len(r.name)
    link = struct.unpack_from("<h", raw, link_at)[0]
    head = patched(raw[: r.values], (link_at, "<h", link + grown if link else 0), (link_at + 2, "<b", kind))
    body = raw[r.values + count * abs(r.kind) : start]
    body = body[: len(body) - grown] if grown >= 0 else body + bytes(-grown)
    return head + new + body + raw[start:]


def _dec_floats(raw: bytearray, offset: int, count: int) -> None:
    """Rewrite ``count`` Intel float32 values at ``offset`` in DEC's format, in place: the two
    16-bit words swapped and the exponent two more (the IEEE reading of the bytes is 4 x)."""
    ieee = np.frombuffer(bytes(raw[offset : offset + 4 * count]), dtype="<f4") * np.float32(4.0)
    raw[offset : offset + 4 * count] = (
        ieee.astype("<f4").view(np.uint8).reshape(count, 4)[:, [2, 3, 0, 1]].tobytes()
    )


def to_dec(raw: bytes) -> bytes:
    """``raw`` (an Intel C3D) as a DEC (VAX) processor writes it: processor type 85 and every
    float32 in DEC's format (the header's scale and rate, the float parameters, and the data
    samples where POINT:SCALE says float storage); integers are little-endian in both."""
    out = bytearray(raw)
    out[(raw[0] - 1) * BLOCK + 3] = 85
    _dec_floats(out, 12, 1)
    _dec_floats(out, 20, 1)
    for r in records(raw)[0]:
        if r.kind == 4:
            _dec_floats(out, r.values, int(np.prod(r.dims)) if r.dims else 1)
    scale = struct.unpack_from("<f", raw, record(raw, "POINT", "SCALE").values)[0]
    if scale < 0:
        start = data_start(raw)
        _dec_floats(out, start, (len(raw) - start) // 4)
    return bytes(out)
