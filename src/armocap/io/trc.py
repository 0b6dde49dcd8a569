"""OpenSim / Motion Analysis TRC (``PathFileType 4``), read into a :class:`~armocap.io.common.Recording`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from armocap.errors import DataError
from armocap.io.common import (
    _UNIT_NAMES,
    LENGTH_UNITS,
    Recording,
    _assemble_xyz,
    _check_magnitude,
    _check_time_column,
    _check_unique,
    _data_block,
    _frame_and_time,
    _parse_rate,
    _read_text,
    _to_numbers,
    _unit_from_name,
)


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


def _shown_line(line: str, limit: int = 240) -> str:
    """A header line for a message: tabs shown as <TAB>, at most ``limit`` characters."""
    shown = line.rstrip("\r\n").replace("\t", "<TAB>")
    return shown if len(shown) <= limit else shown[: limit - 3] + "..."


def _header_pairs(names_line: str, values_line: str) -> dict[str, str]:
    """Match the values line of a TRC header to its names line, by name.

    Both lines are split into white-space separated tokens (tabs, repeated tabs and spaces
    alike) and the n-th value belongs to the n-th name, so an older Motion Analysis export that
    separates its values by two tabs reads as OpenSim reads it (OpenSim's TRC reader splits on
    tabs and drops the empty cells). A values line with an empty field (two tabs around
    nothing, where the names line has one) has fewer tokens than names: it is then matched by
    tab-separated cells, if the two lines have as many. A header matched both ways, pairing
    differently (a cell holding a space), or neither way (more or fewer values than names,
    which OpenSim refuses too), is refused naming both lines.
    """
    names = names_line.split()
    values = values_line.split()
    by_tokens = dict(zip(names, values)) if len(values) == len(names) else None
    name_cells = [c.strip() for c in names_line.rstrip("\r\n").split("\t")]
    value_cells = [c.strip() for c in values_line.rstrip("\r\n").split("\t")]
    while name_cells and not name_cells[-1]:  # some writers end a line with a tab
        name_cells.pop()
    while len(value_cells) > len(name_cells) and not value_cells[-1]:
        value_cells.pop()
    by_cells = (
        dict(zip(name_cells, value_cells))
        if "\t" in names_line and all(name_cells) and len(value_cells) == len(name_cells)
        else None
    )
    lines = f"line 2: '{_shown_line(names_line)}'", f"line 3: '{_shown_line(values_line)}'"
    if by_tokens is not None and by_cells is not None and by_tokens != by_cells:
        differ = [name for name in by_tokens if by_tokens[name] != by_cells.get(name)]
        raise DataError(
            f"the TRC header's names ({lines[0]}) and values ({lines[1]}) pair differently by "
            f"white space and by tabs (e.g. {differ[0]}: '{by_tokens[differ[0]]}' or "
            f"'{by_cells.get(differ[0], '')}'); export the file again",
            field="TRC header",
        )
    if by_tokens is not None:
        return by_tokens
    if by_cells is not None:
        return by_cells
    raise DataError(
        f"the TRC header's {len(names)} names ({lines[0]}) and {len(values)} values ({lines[1]}) "
        f"cannot be matched, by white space nor by tabs; export the file again",
        field="TRC header",
    )


def _read_trc(path: Path) -> Recording:
    """Read an OpenSim / Motion Analysis TRC file (``PathFileType 4``).

    The header's names (line 2) and values (line 3) are matched by name (:func:`_header_pairs`);
    the first line may be separated by spaces or tabs; line ends may be CRLF.
    """
    text = _read_text(path)
    lines = text.splitlines()
    first = lines[0].strip()
    if not first.startswith("PathFileType"):
        raise DataError(
            f"not a TRC file: the first line must begin with 'PathFileType', found '{first[:40]}'",
            field="PathFileType",
        )
    if len(lines) < 5:
        raise DataError(
            "the TRC header is cut: it needs 5 lines (PathFileType, keys, values, marker names, X/Y/Z)",
            field="PathFileType",
        )
    if "DataRate" not in lines[1].split():
        delimiter = " (the file seems comma-separated; TRC is tab-separated)" if "," in lines[1] else ""
        raise DataError(
            f"malformed TRC header: line 2 must name DataRate, CameraRate, NumFrames, "
            f"NumMarkers, Units ... and line 3 give their values{delimiter}",
            field="DataRate",
        )
    header = _header_pairs(lines[1], lines[2])
    if not header.get("Units"):
        raise DataError("the TRC header has no 'Units' value", field="Units")
    units = _unit_from_name(header["Units"], _UNIT_NAMES, "Units")
    rate_field = "DataRate" if header.get("DataRate") else "CameraRate"
    rate = _parse_rate(header.get(rate_field), rate_field)

    name_cells = _tab_cells(lines[3])
    if not name_cells or not name_cells[0].strip().startswith("Frame"):
        raise DataError(
            "line 4 of a TRC file must begin with 'Frame#' and 'Time' and name the markers", field="Frame#"
        )
    labels = [c.strip() for c in name_cells[2:] if c.strip()]
    if not labels:
        raise DataError("the TRC file names no markers on line 4", field="NumMarkers")
    _check_unique(labels, field="Frame#")
    declared_markers = _whole_number(header.get("NumMarkers") or str(len(labels)), "NumMarkers")
    declared_frames = _whole_number(header["NumFrames"], "NumFrames") if header.get("NumFrames") else None
    if declared_markers != len(labels):
        raise DataError(
            f"the header says NumMarkers {declared_markers} but line 4 names {len(labels)} markers",
            field="NumMarkers",
        )

    width = 2 + 3 * len(labels)
    rows = [(number, _tab_cells(line)) for number, line in enumerate(lines[5:], start=6)]
    cells, line_numbers = _data_block(rows, width, "Frame#")
    if declared_frames is not None and declared_frames != cells.shape[0]:
        raise DataError(
            f"the header says NumFrames {declared_frames} but the file has "
            f"{cells.shape[0]} data rows (cut or edited file?)",
            field="NumFrames",
        )
    frames, times = _frame_and_time(cells, line_numbers, "Frame#", "Time")
    _check_time_column(times, rate, line_numbers, time_field="Time", rate_field=rate_field)
    names = [f"{lab} {a}" for lab in labels for a in ("X", "Y", "Z")]
    columns = np.arange(2, width)
    fields = [lab for lab in labels for _ in range(3)]
    values_, empty, nan_text = _to_numbers(cells[:, 2:], names, fields, line_numbers, columns + 1)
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
    return Recording.from_arrays(
        times, labels, xyz_m, rate=rate, path=path, format="trc", source_units=units, meta=meta
    )
