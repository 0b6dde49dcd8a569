"""The ``markers_clean.tsv`` contract: its columns, a checked reader and the marker array.

Kept apart from :mod:`armocap.preprocess.cleaning` so that the solve jobs, which only read the clean table,
do not import the readers, the config validator and their dependencies (start-up time per job).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

from armocap.errors import DataError
from armocap.names import MODEL_MARKERS

CLEAN_COLUMNS: tuple[str, ...] = (
    "t",
    *(f"{m}_{a}" for m in MODEL_MARKERS for a in "xyz"),
    *(f"shoulder_{a}" for a in "xyz"),
    *(f"{m}_filled" for m in MODEL_MARKERS),
)
"""The columns of ``markers_clean.tsv``, in order."""


def read_clean(path: str) -> pd.DataFrame:
    """Read ``markers_clean.tsv`` and check its columns (DataError naming the missing ones)."""
    import pandas as pd

    try:
        df = pd.read_csv(path, sep="\t")
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise DataError(f"cannot read cleaned markers: {exc}", file=path) from exc
    missing = [c for c in CLEAN_COLUMNS if c not in df.columns]
    if missing:
        raise DataError(f"cleaned-marker table lacks columns {missing}", file=path, field=missing[0])
    return df


def read_clean_columns(path: str) -> dict[str, np.ndarray]:
    """:func:`read_clean` without pandas (for the solve jobs): the table as float columns."""
    from armocap.files import read_columns

    try:
        cols = read_columns(path)
    except (OSError, ValueError) as exc:
        raise DataError(f"cannot read cleaned markers: {exc}", file=path) from exc
    missing = [c for c in CLEAN_COLUMNS if c not in cols]
    if missing:
        raise DataError(f"cleaned-marker table lacks columns {missing}", file=path, field=missing[0])
    return cols


def marker_array(table: pd.DataFrame | dict[str, np.ndarray]) -> np.ndarray:
    """Model marker positions from a clean table, shape (n_frames, 6, 3), m, NaN where missing."""
    return np.stack(
        [np.column_stack([np.asarray(table[f"{m}_{a}"], dtype=float) for a in "xyz"]) for m in MODEL_MARKERS],
        axis=1,
    )


def filled_mask(table: pd.DataFrame | dict[str, np.ndarray]) -> np.ndarray:
    """Where a clean table's gaps were filled by interpolation, shape (n_frames, 6), bool."""
    return np.column_stack([np.asarray(table[f"{m}_filled"], dtype=float) != 0 for m in MODEL_MARKERS])


def shoulder_path(table: pd.DataFrame | dict[str, np.ndarray]) -> np.ndarray:
    """The shoulder centre per frame (``shoulder_x..z``), shape (n_frames, 3), m: for a moving
    shoulder the prescribed path s(t) of every fit (docs/method.md#moving-shoulder)."""
    return np.column_stack([np.asarray(table[f"shoulder_{a}"], dtype=float) for a in "xyz"])


def measured_marker_array(table: pd.DataFrame | dict[str, np.ndarray], *, fit_filled: bool) -> np.ndarray:
    """The marker array the fits use (IK, the marker fit, eq. 5, the baseline), (n_frames, 6, 3), m.

    :func:`marker_array`, with the gap-filled samples set to NaN (missing, so the fits skip them as
    they skip a gap left open) unless ``fit_filled`` (``cleaning.fit_filled``) counts them as
    measurements.  The clean table itself keeps the filled values.
    """
    markers = marker_array(table)
    if not fit_filled:
        markers[filled_mask(table)] = np.nan
    return markers
