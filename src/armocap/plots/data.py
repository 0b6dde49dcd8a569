"""Figures of the cleaned data, drawn from ``markers_clean.tsv`` and ``cleaning.json``.

Every function returns a matplotlib Figure in the project's style
(:func:`armocap.plots.style.apply_style`); save it with :func:`armocap.plots.style.save_figure`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from armocap.plots.style import apply_style

__all__ = ["plot_clusters", "plot_shoulder_centre"]


def _points(clean: pd.DataFrame, name: str) -> np.ndarray:
    return clean[[f"{name}_{a}" for a in "xyz"]].to_numpy(dtype=float)


def plot_shoulder_centre(
    clean: pd.DataFrame,
    summary: Mapping[str, Any],
    trial: str,
    *,
    mode: str,
    max_motion: float | None,
) -> plt.Figure:
    """Where the model's shoulder centre is, over the window (docs/method.md#moving-shoulder).

    Top: the shoulder centre's displacement from its first-frame position (mm, per lab axis and
    its distance), with the fixed mode's limit ``max_motion`` (m) where it applies; a fixed
    shoulder sits at the first frame's point throughout.  Bottom: the distance from the shoulder
    centre to the elbow centre (the epicondyle markers' midpoint), which the model holds at the
    upper arm's length from the first frame; for a sphere-fit centre the fitted radius and its
    RMS residual are drawn beside it.  ``summary`` is ``cleaning.json``.
    """
    apply_style()
    t = clean["t"].to_numpy(dtype=float)
    s = _points(clean, "shoulder")
    d = 1000.0 * (s - s[0])
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(6.5, 5.0), sharex=True)
    for i, a in enumerate("xyz"):
        ax.plot(t, d[:, i], lw=1.0, color=f"C{i}", label=f"{a}")
    dist = np.linalg.norm(d, axis=1)
    ax.plot(t, dist, lw=1.6, color="k", label="distance")
    if mode == "fixed" and max_motion is not None:
        ax.axhline(1000.0 * max_motion, color="C3", ls="--", lw=1.0, label="limit (fixed mode)")
    record = summary.get("shoulder") or {}
    source = record.get("source", "centroid of the shoulder labels")
    ax.set_title(
        f"shoulder centre ({source}), mode {mode}: moves up to {np.nanmax(dist):.1f} mm",
        fontsize=8.5,
        loc="left",
    )
    ax.set_ylabel("from frame 0 (mm)")
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.legend(loc="best", fontsize=7, ncols=5)
    elbow = 0.5 * (_points(clean, "el_in") + _points(clean, "el_out"))
    arm = 1000.0 * np.linalg.norm(elbow - s, axis=1)
    bx.plot(t, arm, color="C0", lw=1.2, label="|elbow centre - shoulder centre|")
    bx.axhline(arm[0], color="0.4", ls=":", lw=1.0, label=f"model's upper arm, {arm[0]:.1f} mm (frame 0)")
    fit = record.get("sphere_fit")
    if fit:
        r, rms = 1000.0 * fit["radius_m"], 1000.0 * fit["rms_residual_m"]
        bx.axhspan(r - rms, r + rms, color="C1", alpha=0.2, lw=0)
        bx.axhline(
            r,
            color="C1",
            lw=1.0,
            label=f"sphere fit: radius {r:.1f} +- {rms:.1f} mm RMS ({fit['n_frames']} frames)",
        )
    bx.set_ylabel("mm")
    bx.set_xlabel("time (s)")
    bx.legend(loc="best", fontsize=7)
    fig.suptitle(f"{trial}: the shoulder centre over the window", fontsize=10)
    fig.tight_layout()
    return fig


def plot_clusters(summary: Mapping[str, Any], trial: str, *, max_residual: float) -> plt.Figure:
    """The technical clusters: how rigid they are, and how well they carry the landmarks.

    Left: each cluster's rigid-fit RMS residual per frame of the motion window (mm), against the
    bound ``max_residual`` (m; beyond it a frame's landmarks are a gap).  Right: each landmark's
    reconstruction residual in the static trial (RMS and largest, mm): how far the cluster's
    fitted pose puts it from where it was measured.  ``summary`` is ``cleaning.json``.
    """
    apply_style()
    clusters = {b: c for b, c in (summary.get("clusters") or {}).items() if b != "static"}
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(9.0, 3.8), gridspec_kw={"width_ratios": [3, 2]})
    for i, (body, c) in enumerate(clusters.items()):
        rms = np.array([np.nan if v is None else 1000.0 * v for v in c.get("window_rms_m", [])], dtype=float)
        ax.plot(np.arange(rms.size), rms, color=f"C{i}", lw=1.2, label=f"{body} ({', '.join(c['labels'])})")
    ax.axhline(1000.0 * max_residual, color="C3", ls="--", lw=1.0, label="bound (a gap beyond it)")
    ax.set_xlabel("frame of the window")
    ax.set_ylabel("cluster fit RMS (mm)")
    ax.set_ylim(bottom=0.0)
    ax.set_title("rigidity in the motion trial", fontsize=9, loc="left")
    ax.legend(loc="upper left", fontsize=6.5)
    names, rms_l, max_l = [], [], []
    for c in clusters.values():
        for name, lm in c["static"]["landmarks"].items():
            names.append(name)
            rms_l.append(1000.0 * lm["residual_rms_m"])
            max_l.append(1000.0 * lm["residual_max_m"])
    y = np.arange(len(names))
    bx.barh(y - 0.2, rms_l, height=0.4, color="C0", label="RMS")
    bx.barh(y + 0.2, max_l, height=0.4, color="C1", label="largest")
    bx.set_yticks(y, names, fontsize=8)
    bx.axvline(1.0, color="0.4", ls=":", lw=1.0, label="1 mm")
    bx.set_xlabel("reconstruction residual (mm)")
    bx.set_title("landmarks in the static trial", fontsize=9, loc="left")
    bx.legend(loc="lower right", fontsize=7)
    fig.suptitle(f"{trial}: technical clusters and the landmarks they carry", fontsize=10)
    fig.tight_layout()
    return fig
