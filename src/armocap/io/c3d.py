"""C3D (integer or float storage), checked before and read with :mod:`ezc3d` into a :class:`~armocap.io.common.Recording`.

Where the header and the parameter section disagree, the parameter section is believed, as *The
C3D File Format User Guide* (Motion Lab Systems, c3d.org) prescribes, once the data block is seen
to hold what it describes; see :func:`_c3d_layout`.
"""

from __future__ import annotations

import math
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
_BLOCK = 512
"""Bytes in a C3D block: the header, the parameter section and the data section start on one."""
_EZC3D_INTEGERS = (("POINT", "USED"), ("POINT", "FRAMES"), ("ANALOG", "USED"))
"""Counts ezc3d reads only when they are stored as integers (it fails on a float one)."""
_KINDS = {-1: "text", 1: "a byte", 2: "an int16", 4: "a float"}
_HEADER_RANGE = "the header's frame range"
"""Where the frame count comes from when POINT:FRAMES is missing or 0 (as in ezc3d)."""


def _c3d_floats(raw: bytes, offset: int, count: int, dec: bool) -> np.ndarray:
    """``count`` float32 values at ``offset``: Intel, or DEC (16-bit words swapped, exponent bias
    two more than IEEE's, so the same bits read as IEEE are four times the DEC value)."""
    if not dec:
        return np.frombuffer(raw, dtype="<f4", count=count, offset=offset).astype(np.float64)
    words = np.frombuffer(raw, dtype=np.uint8, count=4 * count, offset=offset).reshape(count, 4)
    return words[:, [2, 3, 0, 1]].copy().view("<f4").ravel().astype(np.float64) / 4.0


def _storage(float_storage: bool) -> str:
    return "float" if float_storage else "integer"


def _shown(value: float | None) -> str:
    return "missing" if value is None else f"{value:g}"


@dataclass(frozen=True)
class _C3DHeader:
    """The first 12 words of a C3D file: copies of parameters, for simple utilities."""

    n_points: int  # word 2
    analog_per_frame: int  # word 3: analog samples per 3D frame, all channels together
    first_frame: int  # word 4: raw frame number of the first frame
    last_frame: int  # word 5
    scale: float  # words 7-8: POINT:SCALE's copy; its sign gives the storage
    data_block: int  # word 9: first block of the data section
    subframes: int  # word 10: analog samples per channel per 3D frame
    rate: float  # words 11-12: POINT:RATE's copy

    @classmethod
    def read(cls, raw: bytes, dec: bool) -> _C3DHeader:
        n_points, analog, first, last = struct.unpack_from("<4H", raw, 2)
        data_block, subframes = struct.unpack_from("<2H", raw, 16)
        scale, rate = (
            float(v) for v in _c3d_floats(raw, 12, 1, dec).tolist() + _c3d_floats(raw, 20, 1, dec).tolist()
        )
        return cls(n_points, analog, first, last, scale, data_block, subframes, rate)

    @property
    def float_storage(self) -> bool:
        return self.scale < 0  # as ezc3d decides the analog samples' storage: -0.0 is integer

    @property
    def n_frames(self) -> int | None:
        """The frame count words 4 and 5 imply, or None when they imply none (65535: saturated)."""
        if self.last_frame == 65535 or self.last_frame < self.first_frame:
            return None
        return self.last_frame - self.first_frame + 1

    def frame_bytes(self) -> int:
        return (4 * self.n_points + self.analog_per_frame) * (4 if self.float_storage else 2)


_ParameterIndex = dict[tuple[int, str], tuple[int, tuple[int, ...], int]]


@dataclass(frozen=True)
class _C3DParameters:
    """The parameter section as walked by :func:`_c3d_walk_parameters`: where each value is."""

    raw: bytes
    groups: dict[str, int]  # group name (upper case) -> group id
    entries: _ParameterIndex  # (group id, NAME) -> (type, dimensions, byte offset of the values)
    dec: bool = False

    def has_group(self, group: str) -> bool:
        return group in self.groups

    def values(self, group: str, name: str) -> np.ndarray | None:
        """Numeric values of GROUP:NAME (float64, flattened), or None when absent or textual."""
        gid = self.groups.get(group)
        entry = self.entries.get((gid, name)) if gid is not None else None
        if entry is None or entry[0] == -1:
            return None
        kind, dims, offset = entry
        count = int(np.prod(dims)) if dims else 1
        if kind == 4:
            return _c3d_floats(self.raw, offset, count, self.dec)
        dtype = {1: "<i1", 2: "<i2"}[kind]
        return np.frombuffer(self.raw, dtype=dtype, count=count, offset=offset).astype(np.float64)

    def kind(self, group: str, name: str) -> int | None:
        """The type of GROUP:NAME (-1 char, 1 byte, 2 int16, 4 float), or None when absent."""
        gid = self.groups.get(group)
        entry = self.entries.get((gid, name)) if gid is not None else None
        return None if entry is None else entry[0]

    def first(self, group: str, name: str) -> float | None:
        """The first value of GROUP:NAME, or None when absent, empty or textual."""
        values = self.values(group, name)
        return None if values is None or values.size == 0 else float(values[0])

    def count(self, group: str, name: str) -> int | None:
        """The first value of GROUP:NAME as a count: integers read unsigned (the C3D format
        extends the 16-bit counts to 0..65535), a float one must be a whole number."""
        gid = self.groups.get(group)
        entry = self.entries.get((gid, name)) if gid is not None else None
        value = self.first(group, name)
        if entry is None or value is None:
            return None
        kind = entry[0]
        if kind in (1, 2):
            return int(value) % (256 if kind == 1 else 65536)
        if not np.isfinite(value) or value < 0 or value != round(value) or value > 2**31:
            raise DataError(f"{group}:{name} is {value:g}, not a count", field=f"{group}:{name}")
        return int(value)

    def long_word(self, group: str, name: str) -> int | None:
        """A 32-bit count stored as two 16-bit words, low word first (TRIAL:ACTUAL_START_FIELD)."""
        values = self.values(group, name)
        if values is None or values.size < 2:
            return None
        low, high = (int(v) % 65536 for v in values[:2])
        return low + 65536 * high


def _c3d_layout(raw: bytes) -> _C3DLayout:
    """Check the header and the parameter section of a C3D file before ezc3d reads it.

    ezc3d trusts the file: a damaged parameter section or header can make it crash the process
    (segmentation fault), hang, allocate without bound, or silently return other numbers than
    the file holds. This walks the same structures in Python and refuses what would do that,
    and, beyond it, only a file without 3D points (rule 5: ezc3d reads it, armocap needs
    markers). The rules, in order (``tests/test_c3d_contract.py`` holds, for each but rule 5, a
    file that breaks it and shows what ezc3d does with that file):

    1. the file holds a header and a parameter block, and its key byte is 0x50;
    2. the parameter section lies inside the file; its processor is Intel or DEC (ezc3d reads no
       MIPS file);
    3. the data section starts after the parameter section and inside the file, at the block
       ``POINT:DATA_START`` gives when the file has it (ezc3d reads from the header's block);
    4. every group and parameter record lies before the data section, has a group id, a known
       type and at most 7 dimensions, and points forward to the next record; a zero name length
       (or a zero pointer) ends the records, as in ezc3d; ``POINT:USED``, ``POINT:FRAMES`` and
       ``ANALOG:USED`` are integers (ezc3d fails on a float one);
    5. the file holds 3D points, ``POINT:USED`` > 0; a file of force plates, analog channels or
       rotations only is refused as such, never as damaged;
    6. ``POINT:SCALE`` is a finite number other than 0, of either sign (as ezc3d reads it,
       below 0 says float storage and anything else integers times the scale: every
       coordinate would be 0); the data block holds the frames the parameter section
       describes: ``POINT:FRAMES``
       frames of ``POINT:USED`` points and ``ANALOG:USED`` channels of ``ANALOG:RATE`` /
       ``POINT:RATE`` samples (ezc3d returns, silently, the frames it could read from a shorter
       block), or ends exactly after a whole frame short of them, off a block boundary (a
       writer that stopped without updating the count: those frames are read, with a note
       that is also a warning, since a copy cut exactly at a frame boundary looks the same);
       and where the header disagrees with the parameter section, or ``POINT:FRAMES`` is 65535
       and ``POINT:LONG_FRAMES`` or the ``TRIAL`` range gives the count, the data block is the
       parameter section's layout, with at most the padding to a 512-byte block over (ezc3d
       would read by a parameter section the data contradict, be they the header's layout or
       neither's, or read on past the count, up to 65535 frames); ``POINT:LONG_FRAMES`` and the
       ``TRIAL`` range, where both are given, agree;
    7. when ezc3d reads analog channels: ``ANALOG:SCALE`` and ``ANALOG:OFFSET`` give a value per
       channel and ``ANALOG:GEN_SCALE`` one (ezc3d indexes them unchecked, or assumes 1), and
       the header's scale stores the samples as ``POINT:SCALE`` does (ezc3d takes the points'
       storage from ``POINT:SCALE``, the analog samples' from the header).

    Which part is believed follows *The C3D File Format User Guide* (Motion Lab Systems,
    c3d.org). "Header Section": the header holds copies of parameters for simple utilities; the
    location of the data and the other parameters are to be read from the parameter section.
    "Notes for programmers - C3D Header" and "Maintaining C3D frame count compatibility": header
    words 4 and 5 are the raw frame numbers of the capture, not the file's frame count. "Reading
    the frame count": the count is ``POINT:FRAMES``; where that is 65535, ``POINT:LONG_FRAMES`` or
    ``TRIAL:ACTUAL_START_FIELD`` .. ``ACTUAL_END_FIELD``, which must agree where both are given.
    "The POINT group": ``POINT:USED`` = 0 says the data section holds no 3D points. "Group
    format", "Parameter format" and "Notes for Programmers - Parameters": the records, and the
    zero bytes after the last one. So where the header disagrees with the parameter section
    (points, frame count or range, scale, rate, analog samples per frame) and the data block
    holds what the parameter section describes, the file is read by the parameter section, and
    each disagreement becomes a note (:attr:`_C3DLayout.notes`, the recording's
    ``meta['notes']``, ``cleaning.json``'s notes).

    Raises
    ------
    DataError
        Field ``C3D header`` or ``C3D parameters``, or the ``GROUP:NAME`` involved.
    """
    size = len(raw)
    if size < 2 * _BLOCK:
        raise DataError(
            f"the file has {size} bytes, fewer than a C3D header and one parameter "
            f"block (1024); truncated or not a C3D file" + _what_it_is(raw),
            field="C3D header",
        )
    if raw[1] != 0x50:
        raise DataError(
            f"byte 2 of the header is {raw[1]}, not the C3D key 80 (0x50); not a C3D file" + _what_it_is(raw),
            field="C3D header",
        )
    parameter_block = raw[0]
    if parameter_block < 2 or (parameter_block - 1) * _BLOCK + 4 > size:
        raise DataError(
            f"the header puts the parameter section at block {parameter_block}, "
            f"outside the file of {size} bytes",
            field="C3D header",
        )
    start = (parameter_block - 1) * _BLOCK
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
    header = _C3DHeader.read(raw, dec=processor == 85)
    if header.data_block <= parameter_block or (header.data_block - 1) * _BLOCK > size:
        raise DataError(
            f"the header puts the data at block {header.data_block}, which is not after "
            f"the parameter section (block {parameter_block}) and inside the file "
            f"({size} bytes)",
            field="C3D header",
        )
    data_start = (header.data_block - 1) * _BLOCK
    walked = _c3d_walk_parameters(raw, start + 4, data_start)
    parameters = _C3DParameters(raw, walked["groups"], walked["parameters"], dec=processor == 85)
    declared_start = parameters.count("POINT", "DATA_START")
    if declared_start and declared_start != header.data_block:  # 0: not given (ezc3d's default)
        raise DataError(
            f"the header puts the data at block {header.data_block} but POINT:DATA_START at block "
            f"{declared_start}; ezc3d reads from the header's block, and the file does not say "
            f"which is right; the file is damaged",
            field="POINT:DATA_START",
        )
    for group, name in _EZC3D_INTEGERS:
        kind = parameters.kind(group, name)
        if kind not in (None, 1, 2):
            raise DataError(
                f"{group}:{name} is stored as {_KINDS.get(kind, f'type {kind}')}, not as an integer "
                f"as the C3D format stores it; ezc3d fails on it ('{name} parameter is not an "
                f"INT'); the file is damaged",
                field=f"{group}:{name}",
            )
    n_points = parameters.count("POINT", "USED")
    if not n_points:
        raise DataError(_no_points_message(parameters, header, n_points), field="POINT:USED")

    channels = parameters.count("ANALOG", "USED") or 0
    point_scale = parameters.first("POINT", "SCALE")
    if point_scale is not None and (point_scale == 0 or not math.isfinite(point_scale)):
        # ezc3d stores floats where POINT:SCALE < 0, integers times POINT:SCALE otherwise
        raise DataError(
            f"POINT:SCALE is {point_scale:g}: ezc3d reads the points as integers times "
            f"POINT:SCALE (floats only where it is below 0), so every coordinate would be "
            f"{'0' if point_scale == 0 else 'nan'}; the file is damaged",
            field="POINT:SCALE",
        )
    float_storage = point_scale is None or point_scale < 0  # as ezc3d: float below 0; -1 if missing
    rate = parameters.first("POINT", "RATE")
    if rate is not None and rate != 0:
        _parse_rate(rate, "POINT:RATE")
    subframes = _ezc3d_subframes(parameters, header, rate) if channels else 0
    n_frames, frames_field = _c3d_frame_count(parameters, header)
    # ezc3d reads POINT:FRAMES frames, or as many as the data block holds: where that is 65535
    # and POINT:LONG_FRAMES or the TRIAL range give the count, it reads frames past the count
    reads_past = frames_field in ("POINT:LONG_FRAMES", _TRIAL_RANGE)
    frame_bytes = (4 * n_points + channels * subframes) * (4 if float_storage else 2)
    data_bytes = size - data_start
    differs = _c3d_disagreements(
        header, n_points, n_frames, frames_field, point_scale, rate, channels, subframes
    )
    need = n_frames * frame_bytes
    header_need = None if header.n_frames is None else header.n_frames * header.frame_bytes()
    header_fits = header_need is not None and header_need <= data_bytes
    header_exact = header_need is not None and 0 <= data_bytes - header_need < _BLOCK
    described = (
        f"{n_frames} frames ({frames_field}) of {n_points} points"
        + (f" and {channels} x {subframes} analog samples" if channels else "")
        + f", {frame_bytes} bytes each"
    )
    disagree = ", ".join(dict.fromkeys(f for f, _ in differs))
    if need > data_bytes:
        if differs and header_fits:
            raise DataError(
                f"the parameter section describes {described}, more than the data block's "
                f"{data_bytes} bytes, which hold the header's layout instead; the two disagree on "
                f"{disagree}; the file is damaged",
                field=differs[0][0],
            )
        held = data_bytes // frame_bytes
        if not (held and data_bytes % frame_bytes == 0 and data_bytes % _BLOCK):
            also = f" (nor the header's {header.n_frames})" if differs and header.n_frames is not None else ""
            raise DataError(
                f"the parameter section announces {n_frames} frames ({frames_field}) but the data "
                f"block holds only {held}{also}; the file is truncated",
                field="POINT:FRAMES",
            )
        # the data end exactly after a whole frame, not on a 512-byte block as a finished C3D
        # data section does: the writer stopped there without updating the count, as NDI's
        # Optotrak export does (ezc3d, too, reads these frames); a copy cut at that byte looks
        # the same, hence a warning as well as a note
        stopped = (
            f"{frames_field} announces {n_frames} frames"
            + (" (as does the header's frame range)" if header.n_frames == n_frames else "")
            + f" but the data block holds {held}, ending exactly after the last of them, with no "
            f"partial frame and no padding to a 512-byte block, as where a writer stopped without "
            f"updating the count (NDI Optotrak's export): {held} frames are read. A copy "
            f"truncated exactly at a frame boundary would look the same: if the recording had "
            f"the {n_frames} frames announced, the last {n_frames - held} are missing from this file"
        )
        n_frames, need = held, held * frame_bytes
    else:
        stopped = None
    leftover = data_bytes - need
    if reads_past and not differs and leftover >= _BLOCK:
        raise DataError(
            f"POINT:FRAMES is 65535, and {frames_field} gives {n_frames} frames, but the data "
            f"block runs {leftover} bytes ({leftover // frame_bytes} whole frames of {frame_bytes} "
            f"bytes) past them, more than the padding to a 512-byte block (ezc3d would read those "
            f"frames too, up to 65535); the file does not say which count is right; the file is "
            f"damaged",
            field=frames_field.split("..")[0],
        )
    if differs and leftover >= _BLOCK:  # more than the padding to a block: the data confirm neither
        if header_exact:
            raise DataError(
                f"the data block ({data_bytes} bytes) is the size of the header's layout "
                f"({header.n_frames} frames of {header.frame_bytes()} bytes), not of the parameter "
                f"section's ({described}, which leaves bytes over); the two disagree on {disagree}, "
                f"and ezc3d would read by the parameter section; the file is damaged",
                field=differs[0][0],
            )
        header_layout = (
            "which gives no frame count"
            if header.n_frames is None
            else f"{header.n_frames} frames of {header.frame_bytes()} bytes, {header_need} bytes"
        )
        raise DataError(
            f"the data block ({data_bytes} bytes) holds neither the parameter section's layout "
            f"({described}, {need} bytes: {leftover} bytes over, more than the padding to a "
            f"512-byte block) nor the header's ({header_layout}); the two disagree on {disagree}, "
            f"and ezc3d would read by the parameter section; the file is damaged",
            field=differs[0][0],
        )
    if channels:
        _c3d_check_analog(parameters, channels)
        if header.float_storage != float_storage:
            raise DataError(
                f"the header's scale {header.scale:g} stores the samples as "
                f"{_storage(header.float_storage)}s but POINT:SCALE {_shown(point_scale)} as "
                f"{_storage(float_storage)}s; ezc3d would read the points one way and the "
                f"{channels} analog channels the other; the file is damaged",
                field="POINT:SCALE",
            )
    notes = [
        f"{text}; read by the parameter section, as the C3D format prescribes"
        for f, text in differs
        if f != "POINT:RATE"
    ]
    warnings = tuple(
        _rate_warning(header.rate, rate, n_frames) for f, _ in differs if f == "POINT:RATE" and rate
    ) + ((stopped,) if stopped else ())
    notes += warnings
    if frames_field == _HEADER_RANGE:
        notes.append(f"POINT:FRAMES is missing or 0: the header's frame range ({n_frames} frames) is read")
    if rate is None or rate == 0:
        notes.append(f"POINT:RATE is {_shown(rate)}: the header's rate {header.rate:g} Hz is used")
    return _C3DLayout(
        _C3D_PROCESSORS[processor],
        n_points,
        n_frames,
        frames_field,
        subframes,
        float_storage,
        data_start,
        tuple(notes),
        warnings,
    )


_MAGIC = (
    (b"\x1f\x8b", "a gzip archive: decompress it first (gunzip, or 7-Zip), then read the .c3d inside"),
    (b"PK\x03\x04", "a ZIP archive: extract the .c3d from it first"),
    (b"BZh", "a bzip2 archive: decompress it first (bunzip2)"),
    (b"\xfd7zXZ\x00", "an xz archive: decompress it first (unxz)"),
    (b"7z\xbc\xaf\x27\x1c", "a 7-Zip archive: extract the .c3d from it first"),
)
"""Leading bytes of the archive formats a recording is sent in, and what to do with each."""


def _what_it_is(raw: bytes) -> str:
    """': it is ...' for a file whose first bytes are an archive's, else ''."""
    for magic, what in _MAGIC:
        if raw.startswith(magic):
            return f": the file is {what}"
    return ""


def _rate_warning(header_rate: float, rate: float, n_frames: int) -> str:
    """The warning of a header rate (words 11-12) that disagrees with POINT:RATE: both numbers,
    the rule followed and what the other reading would give."""
    other = f"{(n_frames - 1) / header_rate:.3f} s" if header_rate > 0 else "no duration"
    return (
        f"the header's rate {header_rate:g} Hz disagrees with POINT:RATE {rate:g} Hz: read at "
        f"{rate:g} Hz, by POINT:RATE, as the C3D format prescribes and ezc3d does (the parameter "
        f"times the samples; the header holds a copy that must be identical): the recording runs "
        f"0-{(n_frames - 1) / rate:.3f} s ({n_frames} frames), where the header's rate would give "
        f"{other}; if the header is right, the file's POINT:RATE is wrong and every time, speed, "
        f"gap length and window in s is off by a factor {rate / header_rate if header_rate > 0 else float('nan'):.3g}"
    )


@dataclass(frozen=True)
class _C3DLayout:
    """What ezc3d will read from a C3D file, checked against its header and its data block."""

    processor: str
    n_points: int  # POINT:USED
    n_frames: int  # by the parameter section (POINT:FRAMES, POINT:LONG_FRAMES or TRIAL)
    frames_field: str  # where n_frames comes from
    analog_subframes: int  # analog samples per channel per frame, as ezc3d reads them
    float_storage: bool
    data_start: int  # byte offset of the data section
    notes: tuple[str, ...]  # where the header disagrees with the parameter section
    warnings: tuple[str, ...] = ()  # the notes that may say the file is damaged (also in notes)


def _no_points_message(parameters: _C3DParameters, header: _C3DHeader, n_points: int | None) -> str:
    """Why a file without 3D points is refused, and what it holds instead."""
    held = []
    channels = parameters.count("ANALOG", "USED")
    analog_rate = parameters.first("ANALOG", "RATE")
    if channels:
        held.append(f"{channels} analog channels" + (f" at {analog_rate:g} Hz" if analog_rate else ""))
    plates = parameters.count("FORCE_PLATFORM", "USED")
    if plates:
        held.append(f"{plates} force plate{'s' if plates > 1 else ''}")
    rotations = parameters.count("ROTATION", "USED")
    rotation_rate = parameters.first("ROTATION", "RATE")
    if rotations:
        held.append(
            f"{rotations} rotations (segment poses, the ROTATION group)"
            + (f" at {rotation_rate:g} Hz" if rotation_rate else "")
        )
    what = (
        f"it holds {' and '.join(held)} instead"
        if held
        else "it holds no analog channels, force plates or rotations either"
    )
    if n_points is None:
        source = (
            "the file has no POINT group, which ezc3d reads as 0 points"
            if not parameters.has_group("POINT")
            else "the POINT group has no USED parameter, which ezc3d reads as 0"
        )
        what = f"{source}; {what}"
    if header.n_points:
        what += f" (the header's copy says {header.n_points} points; the parameter section is authoritative)"
    return (
        f"the C3D file holds no 3D points (POINT:USED = 0): {what}; armocap needs marker "
        f"trajectories: export the markers into the C3D file, or use another recording of them"
    )


_TRIAL_RANGE = "TRIAL:ACTUAL_START_FIELD..ACTUAL_END_FIELD"


def _c3d_frame_count(parameters: _C3DParameters, header: _C3DHeader) -> tuple[int, str]:
    """The frame count and the parameter it comes from ("Reading the frame count": where
    POINT:FRAMES is 65535, POINT:LONG_FRAMES and the TRIAL range give it, and must agree)."""
    frames = parameters.count("POINT", "FRAMES")
    if frames == 65535:
        long_frames = parameters.count("POINT", "LONG_FRAMES")
        first = parameters.long_word("TRIAL", "ACTUAL_START_FIELD")
        last = parameters.long_word("TRIAL", "ACTUAL_END_FIELD")
        trial = None if first is None or last is None else last - first + 1
        if trial is not None and trial < 1:
            raise DataError(
                f"POINT:FRAMES is 65535 and the TRIAL range ends at field {last}, before it starts "
                f"({first}); the file is damaged",
                field="TRIAL:ACTUAL_END_FIELD",
            )
        if long_frames is not None and trial is not None and long_frames != trial:
            raise DataError(
                f"POINT:FRAMES is 65535, and the two counts that replace it disagree: "
                f"POINT:LONG_FRAMES = {long_frames} frames, {_TRIAL_RANGE} = {first}..{last} "
                f"({trial} frames); the C3D format requires them to agree, and the file does not "
                f"say which is right; the file is damaged",
                field="POINT:LONG_FRAMES",
            )
        if long_frames is not None:
            return long_frames, "POINT:LONG_FRAMES"
        if trial is not None:
            return trial, _TRIAL_RANGE
    if frames:
        return frames, "POINT:FRAMES"
    if header.n_frames is None:  # ezc3d, too, takes the header's range when POINT:FRAMES is 0
        raise DataError(
            f"POINT:FRAMES is missing or 0 and the header's frame range {header.first_frame}-"
            f"{header.last_frame} gives no frame count; the file is damaged",
            field="POINT:FRAMES",
        )
    return header.n_frames, _HEADER_RANGE


def _c3d_disagreements(
    header: _C3DHeader,
    n_points: int,
    n_frames: int,
    frames_field: str,
    point_scale: float | None,
    rate: float | None,
    channels: int,
    subframes: int,
) -> list[tuple[str, str]]:
    """(field, what differs) for each header value that disagrees with the parameter section."""
    out = []
    if header.n_points != n_points:
        out.append(("POINT:USED", f"the header announces {header.n_points} points, POINT:USED {n_points}"))
    saturated = header.last_frame == 65535 and n_frames >= 65535 - header.first_frame + 1
    if frames_field != _HEADER_RANGE and header.n_frames != n_frames and not saturated:
        implied = "no frame count" if header.n_frames is None else f"{header.n_frames} frames"
        out.append(
            (
                frames_field.split("..")[0],
                f"the header's frame range {header.first_frame}-{header.last_frame} ({implied}) "
                f"disagrees with {frames_field} = {n_frames}",
            )
        )
    if point_scale is not None and point_scale != header.scale:
        out.append(
            (
                "POINT:SCALE",
                f"the header's scale {header.scale:g} ({_storage(header.float_storage)}) disagrees "
                f"with POINT:SCALE {point_scale:g} ({_storage(point_scale < 0)})",
            )
        )
    if rate and not abs(rate - header.rate) <= 1e-6 * abs(rate):
        out.append(
            ("POINT:RATE", f"the header's rate {header.rate:g} Hz disagrees with POINT:RATE {rate:g} Hz")
        )
    if channels * subframes != header.analog_per_frame or (channels and subframes != header.subframes):
        field = "ANALOG:RATE" if header.analog_per_frame == channels * header.subframes else "ANALOG:USED"
        out.append(
            (
                field,
                f"the header announces {header.analog_per_frame} analog samples per frame "
                f"({header.subframes} per channel), the parameter section {channels} channels "
                f"(ANALOG:USED) x {subframes} (ANALOG:RATE / POINT:RATE)",
            )
        )
    return out


def _printable(text: str, limit: int = 40) -> str:
    """``text`` for a message: non-printable characters as '?', at most ``limit`` characters."""
    shown = "".join(c if c.isascii() and c.isprintable() else "?" for c in text)
    return shown if len(shown) <= limit else shown[: limit - 3] + "..."


def _c3d_walk_parameters(raw: bytes, position: int, end: int) -> dict[str, Any]:
    """Walk the group and parameter records from ``position``; all must lie before ``end``.

    The records end at a zero name length (the section's unused bytes are zeros), which may be
    the last byte before the data section, or at a record whose pointer to the next is zero.

    Returns
    -------
    dict
        ``'groups'``: group name (upper case) -> group id; ``'parameters'``: (group id,
        parameter name in upper case) -> (type, dimensions, byte offset of the values). Read
        values through :class:`_C3DParameters`.
    """
    groups: dict[int, str] = {}
    found: _ParameterIndex = {}

    def done() -> dict[str, Any]:
        return {"groups": {name: gid for gid, name in groups.items()}, "parameters": found}

    for _ in range(end):  # each record takes at least 4 bytes: this bounds the walk
        if position >= end:
            raise DataError(
                "the parameter section runs into the data section without an end record; the file is damaged",
                field="C3D parameters",
            )
        n_chars = struct.unpack_from("<b", raw, position)[0]
        if n_chars == 0:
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


def _ezc3d_subframes(parameters: _C3DParameters, header: _C3DHeader, rate: float | None) -> int:
    """The analog samples per channel per frame ezc3d reads: ANALOG:RATE / POINT:RATE
    (truncated), 1 when POINT:RATE is 0 or missing."""
    analog_rate = parameters.first("ANALOG", "RATE") or 0.0
    if not rate:
        return 1
    ratio = analog_rate / rate
    if not np.isfinite(ratio) or ratio < 0 or ratio > 65535:
        raise DataError(
            f"ANALOG:RATE {analog_rate:g} Hz / POINT:RATE {rate:g} Hz is not a number of analog "
            f"samples per frame; the file is damaged",
            field="ANALOG:RATE",
        )
    if header.subframes == 1 and int(ratio) != 1 and parameters.has_group("SHADOW"):
        return 1  # ezc3d keeps the header's 1 for SHADOW's files, which leave ANALOG:RATE unset
    return int(ratio)


def _c3d_check_analog(parameters: _C3DParameters, channels: int) -> None:
    """Check that ANALOG:SCALE, OFFSET and GEN_SCALE describe the ``channels`` ezc3d reads.

    ezc3d indexes the scale and offset of every channel without checking that they exist, and
    assumes a general scale of 1 where the file gives none.
    """
    for name in ("SCALE", "OFFSET"):
        total, index = 0, 1
        while True:
            values = parameters.values("ANALOG", name if index == 1 else f"{name}{index}")
            if values is None:
                break
            total += values.size
            index += 1
        if total < channels:
            raise DataError(
                f"ANALOG:{name} gives {total} values for {channels} analog channels", field=f"ANALOG:{name}"
            )
    gen_scale = parameters.values("ANALOG", "GEN_SCALE")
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
    residuals = np.asarray(c3d["data"]["meta_points"]["residuals"], dtype=np.float64)
    analogs = np.asarray(c3d["data"]["analogs"], dtype=np.float64)
    # ezc3d reads POINT:FRAMES frames or as many as the data block holds (a frame of padding
    # among them; up to 65535 where POINT:LONG_FRAMES or TRIAL give the count): keep the frames
    # the parameter section announces, which the data block was seen to hold
    points, residuals = points[:, :, : layout.n_frames], residuals[:, :, : layout.n_frames]
    analogs = analogs[:, :, : layout.n_frames * layout.analog_subframes]
    n_points, n_frames = points.shape[1], points.shape[2]
    if n_points == layout.n_points and n_frames == 65535 < layout.n_frames:  # as ezc3d 1.7.2 does
        raise DataError(
            f"the file holds {layout.n_frames} frames ({layout.frames_field}), and ezc3d reads only "
            f"the first 65535 of them; the file is valid, but armocap reads a recording whole or "
            f"not at all: export the take in parts of at most 65535 frames",
            field=layout.frames_field.split("..")[0],
        )
    if n_points != layout.n_points or n_frames != layout.n_frames:
        raise DataError(
            f"ezc3d read {n_points} points x {n_frames} frames where the parameter section "
            f"announces {layout.n_points} (POINT:USED) x {layout.n_frames} ({layout.frames_field})",
            field="POINT:USED" if n_points != layout.n_points else layout.frames_field.split("..")[0],
        )
    if n_frames == 0:
        raise DataError("the C3D file holds no frames", field="POINT:FRAMES")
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

    xyz = points[:3].transpose(2, 1, 0)  # (n_frames, n_points, 3)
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

    scale = _c3d_number(c3d, "POINT", "SCALE")
    meta: dict[str, Any] = {
        "software": ", ".join(_c3d_strings(c3d, "MANUFACTURER", "SOFTWARE")) or None,
        "point_scale": scale,
        "storage": _storage(layout.float_storage),
        "first_frame": int(c3d["header"]["points"]["first_frame"]),
        "time_field": "POINT:RATE",  # t = frame / rate
        "n_occluded": int(occluded.sum()),
        "analog_labels": _c3d_strings(c3d, "ANALOG", "LABELS")[: analogs.shape[1]],
        "analog_rate": _c3d_number(c3d, "ANALOG", "RATE") if analogs.shape[1] else None,
        "analog_units": _c3d_strings(c3d, "ANALOG", "UNITS")[: analogs.shape[1]],
        "analog": analogs[0].T.copy() if analogs.shape[1] else np.empty((0, 0)),
        "notes": list(layout.notes),
        "warnings": list(layout.warnings),
    }
    times = np.arange(n_frames, dtype=np.float64) / rate
    return Recording.from_arrays(
        times, labels, xyz_m, rate=rate, path=path, format="c3d", source_units=units, meta=meta
    )
