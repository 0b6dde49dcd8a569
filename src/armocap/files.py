"""Atomic file output: write to a temporary name in the same folder, then rename.

A half-written file is never taken as complete: if the process dies mid-write, only a hidden
temporary file is left, which no rule declares as its output.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any, Iterator, Mapping

import numpy as np
import pandas as pd

FLOAT_FORMAT: str | None = None
"""Float format of result tables: None writes the shortest text that reads back to the same
double (exact round trip, deterministic); re-read poses keep g(q) = 0 to round-off."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it to ``path``, else delete it.

    The file gets the ordinary permissions of a new file (0666 less the umask), not the 0600 of
    :func:`tempfile.mkstemp`.  ``suffix`` is the temporary name's ending (ezc3d needs '.c3d').
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def jsonable(x: Any) -> Any:
    """Convert numpy scalars/arrays (nested in mappings and sequences) to plain JSON types."""
    if isinstance(x, Mapping):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, np.floating):
        return float(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, Path):
        return str(x)
    return x


def write_json_atomic(path: str | os.PathLike[str], data: Any) -> None:
    """Write JSON (indented, key order kept, NaN written as null) atomically."""
    def nan_to_none(x: Any) -> Any:
        if isinstance(x, float) and not np.isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: nan_to_none(v) for k, v in x.items()}
        if isinstance(x, list):
            return [nan_to_none(v) for v in x]
        return x

    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(nan_to_none(jsonable(data)), indent=2) + "\n")


def write_tsv_atomic(path: str | os.PathLike[str], df: pd.DataFrame, float_format: str | None = FLOAT_FORMAT) -> None:
    """Write a tab-separated table (no index, empty cells for NaN) atomically."""
    with atomic_path(path) as tmp:
        df.to_csv(tmp, sep="\t", index=False, float_format=float_format, na_rep="", lineterminator="\n")


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write a text file atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
