"""The paper's result figures (Figs. 3-9) and companions, drawn from result tables.

Every function here reads result tables only (``trajectory.tsv``, ``errors.tsv``,
``error_evolution.tsv`` as pandas DataFrames; see the column contracts below), never solver
objects, and returns a matplotlib Figure styled with :func:`armocap.plots.style.apply_style`; save it
with :func:`armocap.plots.style.save_figure`.

Column contracts
----------------
trajectory
    One row per node k = 0..N: ``t`` (s, recording clock), ``q0``..``q35``, ``tau0``..``tau6``
    (N m; tau_k acts on [t_k, t_{k+1}], last row NaN; 0-2 shoulder, 3-4 elbow about n_a, n_b,
    5-6 wrist about n_a, n_b), ``<m>_x/_y/_z`` and ``<m>_res`` (m) for each model marker (the
    paper's six, or the trial's own set), joint centres ``shoulder_x`` .. ``wrist_z``.
errors
    One row per solve: ``trial``, ``objective``, ``init``, ``rate_n``, ``rate_hz``, ``status``,
    ``iterations``, ``solve_s``, ``error_mean``, ``error_std``, ``heldout_residual_rms`` and,
    where a truth exists, ``elbow_err_mean_mm`` .. ``wrist_err_max_mm`` and, where it has the
    segment rotations, ``upper_arm_ori_mean_deg`` .. ``hand_ori_max_deg``.
error evolution
    ``trial``, ``objective``, ``init``, ``rate_n``, ``rate_hz``, ``k``, ``t`` (s, from the window
    start), ``error``.

The figures live in :mod:`armocap.plots.trajectory_figures` (Figs. 3, 7-9, the torque smoothness),
:mod:`armocap.plots.grid_figures` (Figs. 4-6, the solver effort) and
:mod:`armocap.plots.truth_figures` (the errors against a known truth), their shared styles and
helpers in :mod:`armocap.plots.series`; this module gathers them under one name.

Measurement-rate axes are drawn linear in the sampling interval 1/rate (so the 13 rates of the
paper are evenly spaced and decrease from left to right) and are labelled in Hz.
"""

from __future__ import annotations

from armocap.plots.grid_figures import (
    plot_error_evolution,
    plot_error_vs_rate,
    plot_solver_effort,
)
from armocap.plots.series import (
    EXPERIMENTS_FIG3,
    FAILED_LABEL,
    JOINT_TORQUES,
    LABELS,
    T_COMPARE,
    SeriesStyle,
    series_style,
    time_in_motion,
)
from armocap.plots.trajectory_figures import (
    plot_joint_torques,
    plot_marker_residuals,
    smoothness_of,
    torque_smoothness,
)
from armocap.plots.truth_figures import (
    ORIENTATION_COLUMNS,
    has_joint_centre_truth,
    has_orientation_truth,
    plot_joint_centre_errors,
    plot_orientation_errors,
)

__all__ = [
    "EXPERIMENTS_FIG3",
    "FAILED_LABEL",
    "JOINT_TORQUES",
    "LABELS",
    "ORIENTATION_COLUMNS",
    "T_COMPARE",
    "SeriesStyle",
    "has_joint_centre_truth",
    "has_orientation_truth",
    "plot_error_evolution",
    "plot_error_vs_rate",
    "plot_joint_centre_errors",
    "plot_joint_torques",
    "plot_marker_residuals",
    "plot_orientation_errors",
    "plot_solver_effort",
    "series_style",
    "smoothness_of",
    "time_in_motion",
    "torque_smoothness",
]
