"""The ``markers_clean.tsv`` contract: its columns, a checked reader and the marker array.

Kept apart from :mod:`armocap.preprocess.cleaning` so that the solve jobs, which only read the clean table,
do not import the readers, the config validator and their dependencies (start-up time per job).

The table holds any marker set (names and number: the trial's, in the trial's order): ``t``, then
``<m>_x, <m>_y, <m>_z`` per model marker m, then ``shoulder_x, shoulder_y, shoulder_z``, then
``<m>_filled`` per marker in the same order.  The ``<m>_filled`` columns name the markers and give
their order (:func:`clean_marker_names`); for the paper's six the columns are :data:`CLEAN_COLUMNS`.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

from armocap.errors import DataError
from armocap.names import MODEL_MARKERS

FILLED_SUFFIX = "_filled"
"""The suffix of a clean table's gap-filled flag column, one per model marker."""

RESIDUAL_SUFFIX = "_res"
"""The suffix of a result table's marker residual column (m), one per model marker."""

_NOT_MARKERS = frozenset({"t", "shoulder"})
"""Names a marker may not have: they would collide with the clean table's other columns."""


def clean_columns(names: Sequence[str]) -> tuple[str, ...]:
    """The columns of a ``markers_clean.tsv`` with the model markers ``names``, in order.

    Parameters
    ----------
    names
        The model markers, in the trial's order (any number >= 1).

    Returns
    -------
    tuple of str
        ``t``, ``<m>_x, <m>_y, <m>_z`` per marker, ``shoulder_x .. _z``, ``<m>_filled`` per marker.
    """
    return (
        "t",
        *(f"{m}_{a}" for m in names for a in "xyz"),
        *(f"shoulder_{a}" for a in "xyz"),
        *(f"{m}{FILLED_SUFFIX}" for m in names),
    )


CLEAN_COLUMNS: tuple[str, ...] = clean_columns(MODEL_MARKERS)
"""The columns of the paper's six-marker ``markers_clean.tsv``, in order."""


def _column_names(table_or_columns: pd.DataFrame | dict[str, np.ndarray] | Iterable[str]) -> list[str]:
    """The column names of a DataFrame (``.columns``), a column dict (its keys) or a list of names."""
    columns = getattr(table_or_columns, "columns", table_or_columns)
    return [str(c) for c in columns]


def clean_marker_names(
    table_or_columns: pd.DataFrame | dict[str, np.ndarray] | Iterable[str],
) -> tuple[str, ...]:
    """The model markers of a clean table and their order, from its ``<m>_filled`` columns.

    Parameters
    ----------
    table_or_columns
        A clean table (DataFrame or the column dict of :func:`read_clean_columns`) or its column
        names, in column order.

    Returns
    -------
    tuple of str
        The marker names in the order of their ``_filled`` columns (the trial's order); empty
        when the table has none.
    """
    return tuple(
        c[: -len(FILLED_SUFFIX)]
        for c in _column_names(table_or_columns)
        if c.endswith(FILLED_SUFFIX) and len(c) > len(FILLED_SUFFIX)
    )


def residual_marker_names(
    table_or_columns: pd.DataFrame | dict[str, np.ndarray] | Iterable[str],
) -> tuple[str, ...]:
    """The model markers of a result table (``trajectory.tsv``, ``ik.tsv``, the baseline), from its
    ``<m>_res`` columns, in column order (the model's marker order)."""
    return tuple(
        c[: -len(RESIDUAL_SUFFIX)]
        for c in _column_names(table_or_columns)
        if c.endswith(RESIDUAL_SUFFIX) and len(c) > len(RESIDUAL_SUFFIX)
    )


def _check_clean(columns: Sequence[str], path: str) -> None:
    """DataError naming the first missing column when ``columns`` do not make a clean table."""
    names = clean_marker_names(columns)
    if not names:
        raise DataError(
            "cleaned-marker table has no <marker>_filled column, so it names no model marker", file=path
        )
    clash = [m for m in names if m in _NOT_MARKERS]
    if clash:
        raise DataError(
            f"cleaned-marker table has a marker named {clash[0]!r}, which is reserved",
            file=path,
            field=f"{clash[0]}{FILLED_SUFFIX}",
        )
    have = set(columns)
    missing = [c for c in clean_columns(names) if c not in have]
    if missing:
        raise DataError(f"cleaned-marker table lacks columns {missing}", file=path, field=missing[0])


def read_clean(path: str) -> pd.DataFrame:
    """Read ``markers_clean.tsv`` and check its columns (DataError naming the missing ones)."""
    import pandas as pd

    try:
        df = pd.read_csv(path, sep="\t")
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise DataError(f"cannot read cleaned markers: {exc}", file=path) from exc
    _check_clean(_column_names(df), path)
    return df


def read_clean_columns(path: str) -> dict[str, np.ndarray]:
    """:func:`read_clean` without pandas (for the solve jobs): the table as float columns."""
    from armocap.files import read_columns

    try:
        cols = read_columns(path)
    except (OSError, ValueError) as exc:
        raise DataError(f"cannot read cleaned markers: {exc}", file=path) from exc
    _check_clean(list(cols), path)
    return cols


def _names(table: pd.DataFrame | dict[str, np.ndarray], names: Sequence[str] | None) -> tuple[str, ...]:
    """``names``, or the table's own markers; a name without its columns is a DataError."""
    names = clean_marker_names(table) if names is None else tuple(names)
    have = set(_column_names(table))
    for m in names:
        for c in (*(f"{m}_{a}" for a in "xyz"), f"{m}{FILLED_SUFFIX}"):
            if c not in have:
                raise DataError(f"the clean table has no column {c!r} for the model marker {m!r}", field=c)
    return names


def marker_array(
    table: pd.DataFrame | dict[str, np.ndarray], names: Sequence[str] | None = None
) -> np.ndarray:
    """Model marker positions from a clean table, shape (n_frames, n_markers, 3), m, NaN where missing.

    ``names``: the markers to take, in this order (e.g. the model's ``marker_names``); default the
    table's own (:func:`clean_marker_names`).  A marker the table lacks is a DataError.
    """
    return np.stack(
        [
            np.column_stack([np.asarray(table[f"{m}_{a}"], dtype=float) for a in "xyz"])
            for m in _names(table, names)
        ],
        axis=1,
    )


def filled_mask(
    table: pd.DataFrame | dict[str, np.ndarray], names: Sequence[str] | None = None
) -> np.ndarray:
    """Where a clean table's gaps were filled by interpolation, shape (n_frames, n_markers), bool.

    ``names`` as in :func:`marker_array`.
    """
    return np.column_stack(
        [np.asarray(table[f"{m}{FILLED_SUFFIX}"], dtype=float) != 0 for m in _names(table, names)]
    )


def shoulder_path(table: pd.DataFrame | dict[str, np.ndarray]) -> np.ndarray:
    """The shoulder centre per frame (``shoulder_x..z``), shape (n_frames, 3), m: for a moving
    shoulder the prescribed path s(t) of every fit (docs/method.md#moving-shoulder)."""
    return np.column_stack([np.asarray(table[f"shoulder_{a}"], dtype=float) for a in "xyz"])


def measured_marker_array(
    table: pd.DataFrame | dict[str, np.ndarray], *, fit_filled: bool, names: Sequence[str] | None = None
) -> np.ndarray:
    """The marker array the fits use (IK, the marker fit, eq. 5, the baseline), (n_frames, n_markers, 3), m.

    :func:`marker_array`, with the gap-filled samples set to NaN (missing, so the fits skip them as
    they skip a gap left open) unless ``fit_filled`` (``cleaning.fit_filled``) counts them as
    measurements.  The clean table itself keeps the filled values.  ``names`` as in
    :func:`marker_array` (default the table's own markers, in its order).
    """
    names = _names(table, names)
    markers = marker_array(table, names)
    if not fit_filled:
        markers[filled_mask(table, names)] = np.nan
    return markers
