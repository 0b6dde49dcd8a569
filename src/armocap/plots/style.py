"""Figures: one consistent style, PNG at print resolution and SVG, units on every axis.

Figures read result tables (never solver objects) and return matplotlib figures;
:func:`save_figure` writes them atomically.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import pandas as pd
import seaborn as sns

from armocap.files import atomic_path

PRINT_DPI = 300
MARKER_COLOURS = dict(
    zip(("el_in", "el_out", "el_tip", "wr_th", "wr_pi", "hand"), sns.color_palette("colorblind", 6))
)
"""The colour of each of the paper's six markers, the same in every figure."""


def marker_colours(names: Sequence[str]) -> dict[str, tuple[float, float, float]]:
    """A colour per marker of any set: the paper's markers keep :data:`MARKER_COLOURS`, the others
    take the colour-blind palette's remaining colours in ``names`` order (then evenly spaced hues)."""
    extra = [n for n in names if n not in MARKER_COLOURS]
    pool = list(sns.color_palette("colorblind", 10))[len(MARKER_COLOURS) :]
    if len(extra) > len(pool):
        pool += list(sns.color_palette("husl", len(extra) - len(pool)))
    return {n: MARKER_COLOURS[n] if n in MARKER_COLOURS else pool[extra.index(n)] for n in names}


def apply_style() -> None:
    """The project's plotting style (seaborn 'ticks', colour-blind palette, readable fonts)."""
    sns.set_theme(context="paper", style="ticks", palette="colorblind", font_scale=1.1)
    plt.rcParams.update(
        {
            "figure.dpi": 100,
            "savefig.dpi": PRINT_DPI,
            "axes.grid": True,
            "grid.alpha": 0.3,
            "svg.hashsalt": "armocap",  # deterministic SVG ids
            "svg.fonttype": "none",
        }
    )


def save_figure(
    fig: plt.Figure, png: str | os.PathLike[str], svg: str | os.PathLike[str] | None = None
) -> None:
    """Save ``fig`` as PNG (print resolution) and optionally SVG, atomically; closes the figure."""
    try:
        with atomic_path(png) as tmp:
            fig.savefig(tmp, format="png", dpi=PRINT_DPI, bbox_inches="tight", metadata={"Software": None})
        if svg is not None:
            with atomic_path(svg) as tmp:
                fig.savefig(tmp, format="svg", bbox_inches="tight", metadata={"Date": None})
    finally:
        plt.close(fig)


def plot_sta_distances(series: pd.DataFrame, stats: pd.DataFrame, trial: str) -> plt.Figure:
    """Pairwise distances of markers on rigid segments over time (Table 1 as a figure).

    One panel per pair: the distance minus its mean (mm) over time, with the mean and standard
    deviation in the panel title; gaps (missing or filled samples) are left blank.
    """
    apply_style()
    n = len(stats)
    fig, axes = plt.subplots(n, 1, figsize=(6.5, 1.6 * n + 0.6), sharex=True, squeeze=False)
    t = series["t"].to_numpy(dtype=float)
    for ax, (_, row) in zip(axes[:, 0], stats.iterrows()):
        d = series[row["pair"]].to_numpy(dtype=float)
        ax.plot(t, 1000 * (d - row["mean_m"]), lw=1.4, color="C0")
        ax.axhline(0.0, color="0.4", lw=0.8)
        ax.set_ylabel("dev. (mm)")
        ax.set_title(
            f"{row['name']}: mean {1000 * row['mean_m']:.1f} mm, sd {1000 * row['std_m']:.2f} mm",
            fontsize=9,
            loc="left",
        )
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(f"{trial}: distances between markers on rigid segments", fontsize=10)
    fig.tight_layout()
    return fig
