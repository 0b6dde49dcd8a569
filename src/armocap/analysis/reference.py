"""armocap's joint angles against a lab's own (:func:`armocap.io.reference.read_reference`).

Per joint ``<name>``: ours is the column ``<name>_deg`` of a table with ``t`` (s), the reference's
the column ``<name>`` of a table with ``t`` (s, the same clock). Ours is linearly interpolated
onto the reference's times inside the overlap of the two time ranges (no extrapolation); samples
where either is NaN are dropped. Then, with ``d = ref - ours``:

``n``           samples compared
``corr``        Pearson correlation of ours and ref (NaN if either is constant or n < 2)
``rms_deg``     sqrt(mean(d^2))
``offset_deg``  mean(d), the reference minus ours
``rms_centred_deg``  sqrt(mean((d - mean d)^2)), the RMS after removing the mean offset
``max_abs_deg`` max |d|

Deterministic: no randomness, rows in the order of the reference's columns.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

COMPARE_COLUMNS = ("joint", "n", "corr", "rms_deg", "offset_deg", "rms_centred_deg", "max_abs_deg")


def compare_angles(ours: pd.DataFrame, ref: pd.DataFrame) -> pd.DataFrame:
    """One row per joint present in both tables (see the module's docstring for the measures).

    Parameters
    ----------
    ours
        ``t`` (s) and ``<name>_deg`` columns.
    ref
        ``t`` (s) and ``<name>`` columns (deg).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`COMPARE_COLUMNS`.
    """
    t_ours = ours["t"].to_numpy(dtype=np.float64)
    t_ref = ref["t"].to_numpy(dtype=np.float64)
    order = np.argsort(t_ours, kind="stable")
    t_ours = t_ours[order]
    inside = (t_ref >= t_ours[0]) & (t_ref <= t_ours[-1]) if len(t_ours) else np.zeros(len(t_ref), bool)
    rows = []
    for name in (c for c in ref.columns if c != "t"):
        if f"{name}_deg" not in ours.columns:
            continue
        a = ours[f"{name}_deg"].to_numpy(dtype=np.float64)[order]
        b = ref[name].to_numpy(dtype=np.float64)
        ok_a = np.isfinite(a)
        ours_at = np.full(len(t_ref), np.nan)
        if ok_a.sum() >= 2:
            # a NaN sample of ours leaves the reference's times next to it NaN (no bridging of gaps)
            ours_at = np.interp(t_ref, t_ours, np.where(ok_a, a, 0.0))
            gap = np.interp(t_ref, t_ours, (~ok_a).astype(float)) > 0
            ours_at[gap] = np.nan
        keep = inside & np.isfinite(ours_at) & np.isfinite(b)
        x, y = ours_at[keep], b[keep]
        d = y - x
        n = int(keep.sum())
        if n == 0:
            rows.append((name, 0, np.nan, np.nan, np.nan, np.nan, np.nan))
            continue
        corr = float(np.corrcoef(x, y)[0, 1]) if n >= 2 and np.std(x) > 0 and np.std(y) > 0 else float("nan")
        offset = float(np.mean(d))
        rows.append(
            (
                name,
                n,
                corr,
                float(np.sqrt(np.mean(d**2))),
                offset,
                float(np.sqrt(np.mean((d - offset) ** 2))),
                float(np.max(np.abs(d))),
            )
        )
    return pd.DataFrame(rows, columns=list(COMPARE_COLUMNS))


def match_offset(
    column: np.ndarray, speed: np.ndarray, t: np.ndarray, *, max_lag_s: float | None = None
) -> dict:
    """The time of a reference file's row 0 on the recording's clock, by the lag at which the file's
    own speed column (any unit: only its shape counts) best correlates with a marker's speed.

    ``column`` (R,), the file's speed per row at the recording's rate; ``speed`` (T,) and ``t``
    (T,) the marker's speed (m/s, NaN where missing) and the recording's times.  Every integer lag
    ``k`` that keeps the R rows inside the recording is tried, row ``i`` against frame ``k + i``
    (at most ``max_lag_s`` from the start when given); the lag of the largest Pearson
    correlation over the rows both have wins, the earliest on a tie.  Returns a JSON-able record:
    the lag (frames), ``offset_s`` (``t[lag]``), the correlation there and the runner-up's.
    """
    column = np.asarray(column, dtype=np.float64)
    speed = np.asarray(speed, dtype=np.float64)
    r, n = len(column), len(speed)
    if r < 3 or r > n:
        raise ValueError(f"the file has {r} rows, the recording {n} frames: no lag to try")
    last = n - r
    if max_lag_s is not None:
        last = min(last, int(np.searchsorted(t, t[0] + max_lag_s, side="right")) - 1)
    scores = np.full(last + 1, -np.inf)
    for k in range(last + 1):
        a, b = column, speed[k : k + r]
        ok = np.isfinite(a) & np.isfinite(b)
        if ok.sum() >= 3 and np.std(a[ok]) > 0 and np.std(b[ok]) > 0:
            scores[k] = float(np.corrcoef(a[ok], b[ok])[0, 1])
    best = int(np.argmax(scores))
    if not np.isfinite(scores[best]):
        raise ValueError("the file's speed column and the marker's speed overlap at no lag")
    others = np.delete(scores, range(max(0, best - 5), min(len(scores), best + 6)))
    return {
        "lag_frames": best,
        "offset_s": float(t[best]),
        "corr": float(scores[best]),
        "corr_runner_up": float(others.max()) if others.size and np.isfinite(others.max()) else None,
    }
