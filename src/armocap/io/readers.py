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
    C3D (integer or float storage), read with :mod:`ezc3d` once its header and parameter
    section are checked; by the parameter section where the header disagrees with it
    (:func:`armocap.io.c3d._c3d_layout`, after *The C3D File Format User Guide*).
``trc``
    OpenSim / Motion Analysis TRC (``PathFileType 4``): tab-separated rows, the header's values
    matched to its names by white-space tokens.
``vicon_csv``
    Vicon Nexus CSV export, its 'Trajectories' section (``Subject:Marker`` labels, a units
    row); never chosen from the extension, which ``.csv`` gives to ``optitrack_csv``.

Every problem with a file raises :class:`~armocap.errors.DataError` naming the trial, the file and
the header field, column or marker involved.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from armocap.errors import ArmocapError, DataError
from armocap.io.c3d import (
    _read_c3d,
)
from armocap.io.common import (
    _PARSE_ERRORS,
    FORMATS,
    Recording,
    _check_file,
    _closest_hint,
)
from armocap.io.motive import (
    _read_optitrack_csv,
)
from armocap.io.trc import (
    _read_trc,
)
from armocap.io.vicon import (
    _read_vicon_csv,
)

EXTENSIONS: dict[str, str] = {".csv": "optitrack_csv", ".c3d": "c3d", ".trc": "trc"}
"""File extension (lower case) -> format, used when no format is given."""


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
    readers = {
        "optitrack_csv": _read_optitrack_csv,
        "c3d": _read_c3d,
        "trc": _read_trc,
        "vicon_csv": _read_vicon_csv,
    }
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


@contextmanager
def naming_read_warnings(recording: Recording) -> Iterator[None]:
    """Every :class:`~armocap.errors.ArmocapError` raised inside names what reading
    ``recording`` warned of (a C3D cut short, a header rate that disagrees with POINT:RATE):
    a window outside the recording or a gap too long may follow from it, and the message that
    stops the run must say so."""
    try:
        yield
    except ArmocapError as exc:
        warnings = recording.meta.get("warnings", [])
        note = f"reading {Path(recording.path).name} warned: " + "; ".join(warnings)
        if not warnings or note in exc.noted:
            raise
        raise exc.with_note(note) from exc


def describe(recording: Recording) -> list[str]:
    """Lines describing a recording: format, units, rate, duration, and each label's samples.

    The reader's notes (``meta['notes']``: what the file says in two ways, and which was read)
    follow the rate, as ``warning:`` lines those that may mean a damaged file
    (``meta['warnings']``). For each label: the samples missing, the times of its first and last
    sample (s from the first sample of the file) and its median position (m), so that the
    labels, the window and the vertical axis (the coordinate in which the shoulder is highest)
    can be chosen.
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
    ]
    warnings = recording.meta.get("warnings", [])
    lines += [
        f"{'warning' if note in warnings else 'note'}: {note}" for note in recording.meta.get("notes", [])
    ]
    lines.append(
        f"labels ({len(recording.labels)}): samples missing, first and last sample present (s "
        f"from the first sample), median x y z (m):"
    )
    width = max(len(label) for label in recording.labels)
    for j, label in enumerate(recording.labels):
        seen = np.flatnonzero(present[:, j])
        if seen.size:
            median = np.median(xyz[seen, j], axis=0)
            span = (
                f"{times[seen[0]] - t0:8.3f} {times[seen[-1]] - t0:8.3f}  "
                f"{median[0]:7.3f} {median[1]:7.3f} {median[2]:7.3f}"
            )
        else:
            span = "   never present"
        lines.append(f"  {label:<{width}}  {recording.n_frames - seen.size:6d} missing  {span}")
    bodies = recording.meta.get("rigid_bodies") or {}
    for body, members in bodies.items():
        lines.append(f"rigid body {body}: {', '.join(members) or '(no markers)'}")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m armocap.io FILE [--format F]``: print what a recording holds."""
    import argparse
    import sys

    parser = argparse.ArgumentParser(
        prog="python -m armocap.io",
        description="List the labels, units, rate and duration of a motion-capture recording "
        "(to fill in a trial's entry in the config).",
    )
    parser.add_argument("file", help="the recording (.csv, .c3d, .trc)")
    parser.add_argument(
        "--format",
        choices=FORMATS,
        default=None,
        help="the format, if the extension does not say it (vicon_csv always)",
    )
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
