"""A study of many trials and subjects in one table (docs/pipeline.md#the-study).

``results/study.tsv`` has one row per trial: its subject, side and number of frames, the marker
residual RMS (mm) of IK and of the marker fit, how many solves succeeded, the true joint-centre
errors where the trial has a truth, and the elbow's agreement with the lab's own angles where it
has a reference.  ``results/study_rates.tsv`` gives, per objective, initial guess and rate, the
median and interquartile range across the trials of the held-out marker residual and of the true
errors.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from armocap.names import BASELINE

RESIDUAL_SUFFIX = "_res"
STUDY_COLUMNS = (
    "trial",
    "subject",
    "side",
    "n_frames",
    "ik_marker_rms_mm",
    "marker_fit_rms_mm",
    "marker_fit_status",
    "solves",
    "solves_success",
    "elbow_err_mean_mm",
    "wrist_err_mean_mm",
    "truth_solve",
    "ref_elbow_corr",
    "ref_elbow_rms_deg",
    "ref_elbow_offset_deg",
    "ref_elbow_rms_centred_deg",
    "ref_joints",
)
"""The columns of study.tsv, in order."""

RATE_MEASURES = ("heldout_residual_rms", "elbow_err_mean_mm", "wrist_err_mean_mm")


def marker_rms_mm(table: pd.DataFrame) -> float:
    """The RMS (mm) over every marker and frame of a result table's ``<marker>_res`` columns (m)."""
    cols = [c for c in table.columns if c.endswith(RESIDUAL_SUFFIX)]
    r = table[cols].to_numpy(dtype=float).ravel()
    r = r[np.isfinite(r)]
    return float(np.sqrt(np.mean(r**2)) * 1000.0) if r.size else float("nan")


def study_row(
    name: str,
    subject: str,
    trial: Mapping[str, Any],
    ik: pd.DataFrame,
    marker_fit: pd.DataFrame,
    marker_fit_stats: Mapping[str, Any],
    errors: pd.DataFrame,
    reference: pd.DataFrame | None,
    truth_solve: tuple[str, str, int],
) -> dict[str, Any]:
    """One trial's row of study.tsv (see the module's docstring)."""
    base = errors["variant"].fillna("base") == "base" if "variant" in errors else True
    solves = errors[(errors["objective"] != BASELINE) & base]
    row: dict[str, Any] = {
        "trial": name,
        "subject": subject,
        "side": trial.get("side") or "right",
        "n_frames": len(ik),
        "ik_marker_rms_mm": marker_rms_mm(ik),
        "marker_fit_rms_mm": marker_rms_mm(marker_fit),
        "marker_fit_status": marker_fit_stats.get("status", ""),
        "solves": len(solves),
        "solves_success": int((solves["status"] == "success").sum()),
        "elbow_err_mean_mm": np.nan,
        "wrist_err_mean_mm": np.nan,
        "truth_solve": "",
        "ref_elbow_corr": np.nan,
        "ref_elbow_rms_deg": np.nan,
        "ref_elbow_offset_deg": np.nan,
        "ref_elbow_rms_centred_deg": np.nan,
        "ref_joints": "",
    }
    o, i, n = truth_solve
    pick = solves[(solves["objective"] == o) & (solves["init"] == i) & (solves["rate_n"] == n)]
    if len(pick) and "elbow_err_mean_mm" in pick and pick["elbow_err_mean_mm"].notna().any():
        row["elbow_err_mean_mm"] = float(pick["elbow_err_mean_mm"].iloc[0])
        row["wrist_err_mean_mm"] = float(pick["wrist_err_mean_mm"].iloc[0])
        row["truth_solve"] = f"{o}/{i}/n{n}"
    if reference is not None:
        ik_ref = reference[reference["source"] == "ik"]
        row["ref_joints"] = ",".join(ik_ref["joint"])
        elbow = ik_ref[ik_ref["joint"] == "elbow_flexion"]
        if len(elbow):
            e = elbow.iloc[0]
            row["ref_elbow_corr"] = float(e["corr"])
            row["ref_elbow_rms_deg"] = float(e["rms_deg"])
            row["ref_elbow_offset_deg"] = float(e["offset_deg"])
            row["ref_elbow_rms_centred_deg"] = float(e["rms_centred_deg"])
    return row


def study_rates(errors: pd.DataFrame) -> pd.DataFrame:
    """Per objective, init and rate (the base grid and the baseline): the number of trials and the
    median, first and third quartile across trials of each measure of :data:`RATE_MEASURES`."""
    base = errors[errors.get("variant", pd.Series("base", index=errors.index)).fillna("base") == "base"]
    rows = []
    for (o, i, n), g in base.groupby(["objective", "init", "rate_n"], sort=True):
        row: dict[str, Any] = {
            "objective": o,
            "init": i,
            "rate_n": int(n),
            "rate_hz": float(g["rate_hz"].iloc[0]),
        }
        row["trials"] = int(g["trial"].nunique())
        row["success"] = int((g["status"] == "success").sum()) if "status" in g else len(g)
        for m in RATE_MEASURES:
            # the truth's errors only where a trial has a truth (errors.tsv has them then)
            v = g[m].to_numpy(dtype=float) if m in g else np.array([])
            v = v[np.isfinite(v)]
            if m == "heldout_residual_rms":
                v = v * 1000.0
                m = "heldout_residual_rms_mm"
            q = np.percentile(v, [25, 50, 75]) if v.size else [np.nan] * 3
            row[f"{m}_n"] = int(v.size)
            row[f"{m}_median"] = float(q[1])
            row[f"{m}_q1"] = float(q[0])
            row[f"{m}_q3"] = float(q[2])
        rows.append(row)
    return pd.DataFrame(rows)
