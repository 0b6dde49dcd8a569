"""Soft-tissue artefact statistics: the paper's Table 1.

Distances between markers on the same rigid segment would be constant in an ideal world; their
spread over the analysed window measures soft-tissue artefacts (and noise).  Only measured
samples enter the statistics: frames where either marker was missing or gap-filled are left out,
so interpolated positions do not make the segment look more rigid than it is.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from armocap.errors import ConfigError
from armocap.names import PAPER_TABLE1


@dataclass(frozen=True)
class MarkerPair:
    """Two model markers on one rigid segment, with the name used in tables."""

    a: str
    b: str
    name: str

    @property
    def key(self) -> str:
        return f"{self.a}-{self.b}"


def pairs_from_config(pairs: Sequence[Mapping[str, Any]]) -> list[MarkerPair]:
    """Marker pairs from the config's ``sta.pairs`` list (``a``, ``b``, optional ``name``)."""
    out = []
    for i, p in enumerate(pairs):
        a, b = str(p["a"]), str(p["b"])
        if a == b:
            raise ConfigError(f"a pair needs two different markers, got '{a}' twice", field=f"sta.pairs[{i}]")
        out.append(MarkerPair(a=a, b=b, name=str(p.get("name") or f"{a}/{b}")))
    return out


def pairs_of_trial(
    pairs: Sequence[MarkerPair], markers: Sequence[str]
) -> tuple[list[MarkerPair], list[MarkerPair]]:
    """The pairs both of whose markers the trial has, and those left out (a marker set without
    ``el_tip`` has no elbow-tip pairs)."""
    kept = [p for p in pairs if p.a in markers and p.b in markers]
    return kept, [p for p in pairs if p not in kept]


def distance_series(clean: pd.DataFrame, pairs: Sequence[MarkerPair]) -> pd.DataFrame:
    """Per-frame distances (m) of each pair; NaN where a marker is missing or was gap-filled.

    Returns a table with ``t`` and one column per pair (named ``<a>-<b>``).
    """
    out = {"t": clean["t"].to_numpy(dtype=float)}
    for p in pairs:
        xa = clean[[f"{p.a}_{c}" for c in "xyz"]].to_numpy(dtype=float)
        xb = clean[[f"{p.b}_{c}" for c in "xyz"]].to_numpy(dtype=float)
        d = np.linalg.norm(xa - xb, axis=1)
        interpolated = (clean[f"{p.a}_filled"].to_numpy() > 0) | (clean[f"{p.b}_filled"].to_numpy() > 0)
        d[interpolated] = np.nan
        out[p.key] = d
    return pd.DataFrame(out)


def distance_statistics(series: pd.DataFrame, pairs: Sequence[MarkerPair]) -> pd.DataFrame:
    """Table 1: one row per pair with mean, standard deviation, range and the paper's values.

    Columns: ``pair``, ``name``, ``marker_a``, ``marker_b``, ``n_frames``, ``mean_m``, ``std_m``
    (sample standard deviation, ddof = 1), ``min_m``, ``max_m``, ``range_m``, ``paper_mean_m``,
    ``paper_std_m`` (empty where the paper has no such pair).
    """
    rows = []
    for p in pairs:
        d = series[p.key].to_numpy(dtype=float)
        d = d[np.isfinite(d)]
        paper = PAPER_TABLE1.get((p.a, p.b)) or PAPER_TABLE1.get((p.b, p.a))
        rows.append(
            {
                "pair": p.key,
                "name": p.name,
                "marker_a": p.a,
                "marker_b": p.b,
                "n_frames": int(d.size),
                "mean_m": float(d.mean()) if d.size else np.nan,
                "std_m": float(d.std(ddof=1)) if d.size > 1 else np.nan,
                "min_m": float(d.min()) if d.size else np.nan,
                "max_m": float(d.max()) if d.size else np.nan,
                "range_m": float(d.max() - d.min()) if d.size else np.nan,
                "paper_mean_m": paper[0] if paper else np.nan,
                "paper_std_m": paper[1] if paper else np.nan,
            }
        )
    return pd.DataFrame(rows)
