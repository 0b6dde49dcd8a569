"""All figures and derived tables of one trial, from its result files (rule ``figures``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Mapping, Sequence

import pandas as pd

from armocap.figures import save_figure
from armocap.findings import paper_findings
from armocap.paper_figures import (
    plot_error_evolution,
    plot_error_vs_rate,
    plot_joint_torques,
    plot_marker_residuals,
    plot_solver_effort,
    torque_smoothness,
)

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


def solve_keys(paths: Sequence[str | Path]) -> dict[tuple[str, str, int], str]:
    """(objective, init, n) for each path ``.../solves/<objective>/<init>/n<rate>/trajectory.tsv``."""
    out = {}
    for p in paths:
        parts = Path(p).parts
        objective, init, rate = parts[-4], parts[-3], parts[-2]
        out[(objective, init, int(rate[1:]))] = str(p)
    return out


def figure_rates(rates: Sequence[int]) -> tuple[int, int]:
    """The mid and low rates of Figs. 6-9: n = 3 and 12 as in the paper when configured."""
    rates = sorted(rates)
    mid = 3 if 3 in rates else rates[len(rates) // 2]
    low = 12 if 12 in rates else rates[-1]
    return mid, low


def make_figures(
    *,
    trial: str,
    errors_path: str | Path,
    evolution_path: str | Path,
    marker_fit_path: str | Path,
    marker_fit_stats_path: str | Path,
    trajectories: Mapping[tuple[str, str, int], str | Path],
    rates: Sequence[int],
    out: Mapping[str, tuple[str | Path, str | Path]],
    findings_path: str | Path,
    smoothness_path: str | Path,
) -> pd.DataFrame:
    """Draw every figure in ``out`` (name -> (png, svg)) and write the findings and smoothness tables."""
    from armocap.files import write_tsv_atomic

    errors = pd.read_csv(errors_path, sep="\t")
    evolution = pd.read_csv(evolution_path, sep="\t")
    mid, low = figure_rates(rates)
    traj = {key: pd.read_csv(p, sep="\t") for key, p in trajectories.items()}
    full = {"marker_fit": pd.read_csv(marker_fit_path, sep="\t")}
    for o in ("feasible", "min_torque", "min_torque_change"):
        if (o, "linear", 1) in traj:
            full[o] = traj[(o, "linear", 1)]
    torques = {(o, n): t for (o, i, n), t in traj.items() if i == "linear" and n in (1, low)}
    figs = {
        "fig3_residuals": lambda: plot_marker_residuals(full),
        "fig4_errors_constant": lambda: plot_error_vs_rate(errors, "constant", trial=trial),
        "fig5_errors_linear": lambda: plot_error_vs_rate(errors, "linear", trial=trial),
        "fig6_error_evolution": lambda: plot_error_evolution(evolution, rates_n=(mid, low), trial=trial),
        "fig7_shoulder_torques": lambda: plot_joint_torques(torques, "shoulder", rates_n=(1, low)),
        "fig8_elbow_torques": lambda: plot_joint_torques(torques, "elbow", rates_n=(1, low)),
        "fig9_wrist_torques": lambda: plot_joint_torques(torques, "wrist", rates_n=(1, low)),
        "solver_effort": lambda: plot_solver_effort(errors, trial=trial),
    }
    for name, (png, svg) in out.items():
        save_figure(figs[name](), png, svg)
    smooth = torque_smoothness({k: v for k, v in traj.items()})
    write_tsv_atomic(smoothness_path, smooth)
    findings = paper_findings(errors, json.loads(Path(marker_fit_stats_path).read_text()), smooth)
    write_tsv_atomic(findings_path, findings)
    return findings
