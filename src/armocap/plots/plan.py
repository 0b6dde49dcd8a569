"""Which figures there are and which solves each one reads; light enough for the Snakefile.

The figures are drawn by two rules so that the ones that read a few trajectories only (Fig. 3 and
Figs. 7-9, from the 100 Hz and the low-rate solves) are drawn while the rest of the grid is still
solving, and only the figures of the whole grid (Figs. 4-6, the solver effort, the findings)
wait for the metrics.  A third rule draws the figures against a known truth, for the trials
that have one.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from armocap.keys import SolveKey

TRAJECTORY_FIGURES: tuple[str, ...] = (
    "fig3_residuals",
    "fig7_shoulder_torques",
    "fig8_elbow_torques",
    "fig9_wrist_torques",
)
"""Drawn from the marker fit and the linear-guess solves at n = 1 and the low rate (rule trajectory_figures)."""

GRID_FIGURES: tuple[str, ...] = (
    "fig4_errors_constant",
    "fig5_errors_linear",
    "fig6_error_evolution",
    "solver_effort",
)
"""Drawn from the grid's metrics (rule figures)."""

TRUTH_FIGURES: tuple[str, ...] = (
    "joint_centre_errors",
    "orientation_errors",
)
"""Drawn from ``errors.tsv`` for trials with a truth file only (rule truth_figure): the elbow and
wrist centres' and the segments' orientation errors against the truth, beside Figs. 4-5."""

FIGURES: tuple[str, ...] = (
    "fig3_residuals",
    "fig4_errors_constant",
    "fig5_errors_linear",
    "fig6_error_evolution",
    "fig7_shoulder_torques",
    "fig8_elbow_torques",
    "fig9_wrist_torques",
    "solver_effort",
)
assert set(FIGURES) == set(TRAJECTORY_FIGURES) | set(GRID_FIGURES)


def figure_rates(rates: Sequence[int]) -> tuple[int, int]:
    """The mid and low rates of Figs. 6-9: n = 3 and 12 as in the paper when configured."""
    rates = sorted(rates)
    mid = 3 if 3 in rates else rates[len(rates) // 2]
    low = 12 if 12 in rates else rates[-1]
    return mid, low


def trajectory_figure_keys(
    objectives: Sequence[str], inits: Sequence[str], rates: Sequence[int]
) -> list[tuple[str, str, int]]:
    """The (objective, init, n) solves that Fig. 3 and Figs. 7-9 read: linear guess, n = 1 and the low rate."""
    if "linear" not in inits:
        return []
    _, low = figure_rates(rates)
    return [(o, "linear", n) for o in objectives for n in sorted({1, low}) if n in rates]


def solve_keys(paths: Sequence[str | Path]) -> dict[tuple[str, str, int], str]:
    """(objective, init, n) for each path ``.../solves/<objective>/<init>/n<rate>/trajectory.tsv``."""
    return {SolveKey.from_path(p).grid: str(p) for p in paths}
