"""The study figure: per trial the marker fit's RMS and the elbow against the lab, and the
held-out marker residual against rate across trials (median and interquartile range)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from armocap.names import BASELINE
from armocap.plots.style import apply_style


def plot_study(study: pd.DataFrame, rates: pd.DataFrame) -> plt.Figure:
    """Three panels: the marker fit's RMS residual per trial (mm, coloured by subject), the elbow
    flexion's RMS difference and mean offset against the lab's per trial (deg, where a trial has a
    reference), and the held-out residual (mm) against rate per objective and guess (median, IQR)."""
    apply_style()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    ax = axes[0]
    subjects = [s or "(none)" for s in study["subject"].fillna("")]
    palette = dict(zip(sorted(set(subjects)), plt.get_cmap("tab10").colors, strict=False))
    x = np.arange(len(study))
    ax.bar(x, study["marker_fit_rms_mm"], color=[palette[s] for s in subjects])
    ax.set_xticks(x, study["trial"], rotation=60, ha="right", fontsize=7)
    ax.set_ylabel("marker fit RMS residual (mm)")
    ax.set_title("marker fit per trial (colour: subject)", fontsize=9)
    ax = axes[1]
    has = study["ref_elbow_rms_deg"].notna()
    if has.any():
        xs = x[has.to_numpy()]
        ax.bar(xs - 0.2, study.loc[has, "ref_elbow_rms_deg"], width=0.4, label="RMS difference")
        ax.bar(xs + 0.2, study.loc[has, "ref_elbow_rms_centred_deg"], width=0.4, label="RMS, offset removed")
        ax.plot(xs, study.loc[has, "ref_elbow_offset_deg"], "kD", ms=4, label="mean offset (lab - armocap)")
        ax.legend(fontsize=7, frameon=False)
    else:
        ax.text(0.5, 0.5, "no trial has the lab's angles", ha="center", va="center", transform=ax.transAxes)
    ax.set_xticks(x, study["trial"], rotation=60, ha="right", fontsize=7)
    ax.set_ylabel("elbow flexion against the lab (deg)")
    ax.set_title("IK's elbow flexion against the lab's", fontsize=9)
    ax = axes[2]
    grid = rates[rates["objective"] != BASELINE] if "objective" in rates else rates
    for (o, i), g in grid.groupby(["objective", "init"], sort=True):
        g = g.sort_values("rate_hz")
        line = ax.plot(
            g["rate_hz"], g["heldout_residual_rms_mm_median"], marker="o", ms=3, label=f"{o} / {i}"
        )
        ax.fill_between(
            g["rate_hz"],
            g["heldout_residual_rms_mm_q1"],
            g["heldout_residual_rms_mm_q3"],
            alpha=0.2,
            color=line[0].get_color(),
        )
    ax.set_xscale("log")
    ax.set_xlabel("measurement rate (Hz)")
    ax.set_ylabel("held-out marker residual RMS (mm)")
    ax.set_title(
        f"across {int(rates['trials'].max()) if len(rates) else 0} trials: median and IQR", fontsize=9
    )
    ax.legend(fontsize=6, frameon=False)
    fig.tight_layout()
    return fig
