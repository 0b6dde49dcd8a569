"""The joint-angle figures: a trial's ISB angles and torques over time (docs/method.md#joint-angles)
and its angles against the lab's own (docs/method.md#the-labs-own-angles)."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import pandas as pd

from armocap.analysis.angles import ANGLE_NAMES
from armocap.plots.style import apply_style

LABELS = {
    "shoulder_plane_of_elevation": "shoulder plane of elevation",
    "shoulder_elevation": "shoulder elevation",
    "shoulder_axial_rotation": "shoulder axial rotation",
    "shoulder_flexion": "shoulder flexion",
    "shoulder_abduction": "shoulder abduction",
    "shoulder_rotation": "shoulder rotation (Z-X-Y)",
    "elbow_flexion": "elbow flexion",
    "forearm_pronation": "forearm pronation",
    "wrist_flexion": "wrist flexion",
    "wrist_deviation": "wrist ulnar deviation",
}
"""Each angle's name on an axis."""


def figure_sources(sources: Sequence[str], preferred: Sequence[str]) -> list[str]:
    """The sources a figure draws: ``ik``, ``marker_fit`` and those of ``preferred`` the table has."""
    return [s for s in ("ik", "marker_fit", *preferred) if s in set(sources)]


def plot_angles(
    table: pd.DataFrame, trial: str, sources: Sequence[str], thorax: str, side: str
) -> plt.Figure:
    """Every angle (deg) and, where a solve has them, its torque (N m) over time, one colour per
    source; a 2-row grid per angle (angle above, torque below)."""
    apply_style()
    n = len(ANGLE_NAMES)
    cols = 5
    rows = 2 * ((n + cols - 1) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.0 * cols, 2.1 * rows), sharex=True, squeeze=False)
    for i, name in enumerate(ANGLE_NAMES):
        block, col = divmod(i, cols)
        ax_a, ax_t = axes[2 * block, col], axes[2 * block + 1, col]
        for source in sources:
            rows_s = table[table["source"] == source]
            style = {"lw": 1.6 if source == "ik" else 1.1, "label": source}
            ax_a.plot(rows_s["t"], rows_s[f"{name}_deg"], **style)
            # the marker fit's torques only close its equations of motion (no cost on them): the
            # odd-even mode that the discrete equations do not see dominates them, so not drawn
            if source != "marker_fit" and rows_s[f"{name}_Nm"].notna().any():
                ax_t.plot(rows_s["t"], rows_s[f"{name}_Nm"], drawstyle="steps-post", **style)
        ax_a.set_title(LABELS[name], fontsize=9)
        ax_a.set_ylabel("deg")
        ax_t.set_ylabel("N m")
        ax_t.set_xlabel("t (s)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(
        handles, labels, loc="lower center", ncol=len(sources), frameon=False, bbox_to_anchor=(0.5, -0.02)
    )
    fig.suptitle(f"{trial}: joint angles and torques ({side} arm; thorax: {thorax})", fontsize=10)
    fig.tight_layout(rect=(0, 0.04, 1, 0.97))
    return fig


def plot_reference(
    ours: pd.DataFrame,
    ref: pd.DataFrame,
    comparison: pd.DataFrame,
    trial: str,
    source: str,
    *,
    zero: str = "anatomical",
) -> plt.Figure:
    """armocap's angles (one source) against the lab's, one panel per compared joint, with the
    correlation, RMS difference and mean offset in each title; ``zero`` ``static``: armocap's
    curves are shifted by its angles in the static posture, as the title says."""
    apply_style()
    joints = list(comparison["joint"])
    fig, axes = plt.subplots(1, len(joints), figsize=(3.4 * len(joints), 2.8), squeeze=False)
    for ax, joint in zip(axes[0], joints, strict=True):
        row = comparison[comparison["joint"] == joint].iloc[0]
        ax.plot(ours["t"], ours[f"{joint}_deg"], lw=1.4, label=f"armocap ({source})")
        ax.plot(ref["t"], ref[joint], lw=1.1, ls="--", label="lab")
        ax.set_title(
            f"{LABELS.get(joint, joint)}\nr = {row['corr']:.3f}, RMS {row['rms_deg']:.1f}, offset {row['offset_deg']:+.1f} deg",
            fontsize=8,
        )
        ax.set_xlabel("t (s)")
        ax.set_ylabel("deg")
    axes[0, 0].legend(fontsize=7, frameon=False)
    shifted = ", armocap's zero at the static posture" if zero == "static" else ""
    fig.suptitle(f"{trial}: joint angles against the lab's{shifted}", fontsize=10)
    fig.tight_layout()
    return fig
