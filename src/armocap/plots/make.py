"""All figures and derived tables of one trial, from its result files.

Rule ``trajectory_figures`` calls :func:`make_trajectory_figures` (a few solves, drawn during the
grid); rule ``figures`` calls :func:`make_figures` (the whole grid's metrics, the findings); rule
``truth_figure`` calls :func:`make_truth_figures` (trials with a truth file).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

from armocap.analysis.findings import paper_findings
from armocap.analysis.metrics import base_rows
from armocap.names import GRID_OBJECTIVES, MARKER_FIT
from armocap.plots.paper import (
    has_orientation_truth,
    plot_error_evolution,
    plot_error_vs_rate,
    plot_joint_centre_errors,
    plot_joint_torques,
    plot_marker_residuals,
    plot_orientation_errors,
    plot_solver_effort,
    torque_smoothness,
)
from armocap.plots.plan import figure_rates
from armocap.plots.style import apply_style, save_figure


def make_trajectory_figures(
    *,
    marker_fit_path: str | Path,
    trajectories: Mapping[tuple[str, str, int], str | Path],
    rates: Sequence[int],
    out: Mapping[str, tuple[str | Path, str | Path]],
) -> None:
    """Fig. 3 (residuals at 100 Hz) and Figs. 7-9 (torques at 100 Hz and the low rate)."""
    _, low = figure_rates(rates)
    traj = {key: pd.read_csv(p, sep="\t") for key, p in trajectories.items()}
    full = {"marker_fit": pd.read_csv(marker_fit_path, sep="\t")}
    for o in GRID_OBJECTIVES:
        if (o, "linear", 1) in traj:
            full[o] = traj[(o, "linear", 1)]
    torques = {(o, n): t for (o, i, n), t in traj.items() if i == "linear" and n in (1, low)}
    figs = {
        "fig3_residuals": lambda: plot_marker_residuals(full),
        "fig7_shoulder_torques": lambda: plot_joint_torques(torques, "shoulder", rates_n=(1, low)),
        "fig8_elbow_torques": lambda: plot_joint_torques(torques, "elbow", rates_n=(1, low)),
        "fig9_wrist_torques": lambda: plot_joint_torques(torques, "wrist", rates_n=(1, low)),
    }
    for name, (png, svg) in out.items():
        save_figure(figs[name](), png, svg)


def make_figures(
    *,
    trial: str,
    errors_path: str | Path,
    evolution_path: str | Path,
    timings_path: str | Path,
    marker_fit_stats_path: str | Path,
    trajectories: Mapping[tuple[str, str, int], str | Path],
    rates: Sequence[int],
    out: Mapping[str, tuple[str | Path, str | Path]],
    findings_path: str | Path,
    smoothness_path: str | Path,
    marker_fit_path: str | Path | None = None,
    trial_data: str = "this trial's data",
) -> pd.DataFrame:
    """Figs. 4-6 and the solver effort (``out``: name -> (png, svg)); the findings and smoothness tables.

    ``marker_fit_path``: the marker fit's trajectory.tsv; with it the smoothness table has a
    row for the marker fit (init ``ik``, n = 1) and the findings check Fig. 3's residuals and
    the marker fit's torques.  ``trial_data``: what the trial's data are, for the findings
    (:func:`armocap.analysis.findings.trial_data_text`).
    """
    from armocap.files import write_tsv_atomic

    # the trial's own grid (the paper's figures); the variants are the ablation's
    errors = base_rows(pd.read_csv(errors_path, sep="\t"))
    evolution = pd.read_csv(evolution_path, sep="\t")
    timings = base_rows(pd.read_csv(timings_path, sep="\t"))
    mid, low = figure_rates(rates)
    traj = {key: pd.read_csv(p, sep="\t") for key, p in trajectories.items()}
    figs = {
        "fig4_errors_constant": lambda: plot_error_vs_rate(errors, "constant", trial=trial),
        "fig5_errors_linear": lambda: plot_error_vs_rate(errors, "linear", trial=trial),
        "fig6_error_evolution": lambda: plot_error_evolution(evolution, rates_n=(mid, low), trial=trial),
        "solver_effort": lambda: plot_solver_effort(timings, trial=trial),
    }
    for name, (png, svg) in out.items():
        save_figure(figs[name](), png, svg)
    marker_fit = pd.read_csv(marker_fit_path, sep="\t") if marker_fit_path is not None else None
    smooth = torque_smoothness(traj if marker_fit is None else {**traj, (MARKER_FIT, "ik", 1): marker_fit})
    write_tsv_atomic(smoothness_path, smooth)
    full_rate = {o: traj[(o, "linear", 1)] for o in GRID_OBJECTIVES if (o, "linear", 1) in traj}
    residuals = full_rate if marker_fit is None else {MARKER_FIT: marker_fit, **full_rate}
    findings = paper_findings(
        errors,
        json.loads(Path(marker_fit_stats_path).read_text()),
        smooth,
        evolution=evolution,
        residuals=residuals,
        low_rate=low,
        trial_data=trial_data,
    )
    write_tsv_atomic(findings_path, findings)
    return findings


def make_truth_figures(
    *, trial: str, errors_path: str | Path, out: Mapping[str, tuple[str | Path, str | Path]]
) -> list[str]:
    """The figures against a known truth (``out``: name -> (png, svg)); returns the names drawn as notes.

    ``orientation_errors`` needs the truth's segment rotations: with an older truth file (joint
    centres only) it is a figure that says so, so that the rule's outputs exist either way.
    """
    errors = base_rows(pd.read_csv(errors_path, sep="\t"))
    notes = []

    def orientation() -> plt.Figure:
        if has_orientation_truth(errors):
            return plot_orientation_errors(errors, trial=trial)
        notes.append("orientation_errors")
        return _note_figure(
            "No orientation errors: this trial's truth file has no segment rotations "
            "(columns <body>_R00 .. <body>_R22); regenerate it with python -m armocap.synth."
        )

    figs = {
        "joint_centre_errors": lambda: plot_joint_centre_errors(errors, trial=trial),
        "orientation_errors": orientation,
    }
    for name, (png, svg) in out.items():
        save_figure(figs[name](), png, svg)
    return notes


def _note_figure(text: str) -> plt.Figure:
    """A figure that holds a sentence only, for an output whose data this trial lacks."""
    apply_style()
    fig = plt.figure(figsize=(7.0, 1.4))
    fig.text(0.5, 0.5, text, ha="center", va="center", wrap=True, fontsize=10)
    return fig
