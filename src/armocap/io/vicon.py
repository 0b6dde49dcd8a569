"""Vicon Nexus CSV export (its 'Trajectories' section), read into a :class:`~armocap.io.common.Recording`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from armocap.errors import DataError
from armocap.io.common import (
    _UNIT_NAMES,
    LENGTH_UNITS,
    VICON_SECTIONS,
    Recording,
    _assemble_xyz,
    _cell,
    _check_magnitude,
    _check_time_column,
    _check_unique,
    _csv_rows,
    _data_block,
    _frame_and_time,
    _parse_rate,
    _read_text,
    _to_numbers,
    _unit_from_name,
)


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
        raise DataError(
            "this is an OptiTrack Motive CSV export, not a Vicon Nexus one; set the "
            "trial's format to optitrack_csv",
            field="format",
        )
    sections = _vicon_sections(rows)
    if "Trajectories" not in sections:
        found = ", ".join(sections) or "none"
        raise DataError(
            f"no 'Trajectories' section (a line saying only 'Trajectories'); sections "
            f"found: {found}; export the trajectories from Nexus, or check the format",
            field="Trajectories",
        )
    start = sections["Trajectories"]
    if start + 4 >= len(rows):
        raise DataError(
            "the 'Trajectories' section is cut: it needs a rate line, a label row, a "
            "component row and a units row",
            field="Trajectories",
        )
    rate_cells = rows[start + 1][1]
    rate = _parse_rate(rate_cells[0].strip() if rate_cells else "", "rate")
    label_row, axis_row, unit_row = (rows[start + k][1] for k in (2, 3, 4))
    if len(axis_row) < 2 or axis_row[0].strip() != "Frame" or axis_row[1].strip() != "Sub Frame":
        raise DataError(
            f"line {rows[start + 3][0]} must begin with 'Frame,Sub Frame' (the "
            f"component row of the Trajectories section)",
            field="Frame",
        )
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
            raise DataError(
                f"column {j + 1} of the component row has no marker label above it", field="labels"
            )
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
        raise DataError(
            f"the units row (line {rows[start + 4][0]}) does not give a unit under "
            f"every coordinate; armocap never guesses units",
            field="units",
        )
    units_set = {_unit_from_name(u, _UNIT_NAMES, "units") for u in units_found}
    if len(units_set) > 1:
        first = _unit_from_name(_cell(unit_row, columns[0]), _UNIT_NAMES, "units")
        odd = next(j for j in columns if _unit_from_name(_cell(unit_row, j), _UNIT_NAMES, "units") != first)
        label, axis = next((lab, a) for lab, axes in groups for a, k in axes.items() if k == odd)
        raise DataError(
            f"the coordinates are in different units ({', '.join(sorted(units_found))}): the units row "
            f"(line {rows[start + 4][0]}) gives '{_cell(unit_row, columns[0])}' under the first "
            f"coordinate but '{_cell(unit_row, odd)}' under {label} {axis} (column {odd + 1}); armocap "
            f"reads one length unit per file: export again with one unit",
            field=f"units ({label} {axis})",
        )
    units = units_set.pop()

    data_rows = []
    for line, cells in rows[start + 5 :]:
        if not "".join(cells).strip():
            break  # a blank line ends the section
        data_rows.append((line, cells))
    cells, lines = _data_block(data_rows, width, "Frame")
    frames, sub_frames = _frame_and_time(cells, lines, "Frame", "Sub Frame")
    bad = np.flatnonzero((frames != np.round(frames)) | (sub_frames != 0))
    if bad.size:
        row = int(bad[0])
        field = "Frame" if frames[row] != round(frames[row]) else "Sub Frame"
        raise DataError(
            f"line {lines[row]}: Frame must be a whole number and Sub Frame 0 in the "
            f"Trajectories section, got {frames[row]:g}, {sub_frames[row]:g}",
            field=field,
        )
    times = (frames - 1.0) / rate
    _check_time_column(times, rate, lines, time_field="Frame", rate_field="rate")
    names = [f"{lab} {a}" for lab in labels for a in "XYZ"]
    fields = [lab for lab in labels for _ in range(3)]
    values, empty, nan_text = _to_numbers(cells[:, columns], names, fields, lines, np.asarray(columns) + 1)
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
    return Recording.from_arrays(
        times, labels, xyz_m, rate=rate, path=path, format="vicon_csv", source_units=units, meta=meta
    )
