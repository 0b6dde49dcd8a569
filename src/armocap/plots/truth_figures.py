"""The figures against a known truth: the joint-centre and segment-orientation errors per rate
(see :mod:`armocap.plots.paper` for the column contracts).
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.lines import Line2D

from armocap.errors import DataError
from armocap.names import BASELINE, BODY_NAMES, GRID_OBJECTIVES, INITS
from armocap.plots.series import (
    SeriesStyle,
    _converged,
    _dodge,
    _failed_handle,
    _failure_slots,
    _is_failed,
    _mark_failed,
    _one_trial,
    _present,
    _rate_axis,
    _rate_x,
    _require_columns,
    _reserve_failure_strip,
    _series_rows,
    _style_handle,
    series_style,
)
from armocap.plots.style import apply_style

# ----------------------------------------------------------------------------------------------
# joint-centre error against a known truth


_TRUTH_COLUMNS: tuple[str, ...] = (
    "elbow_err_mean_mm",
    "elbow_err_max_mm",
    "wrist_err_mean_mm",
    "wrist_err_max_mm",
)


def _rate_line(
    ax: Axes, x: np.ndarray, y: np.ndarray, style: SeriesStyle, *, markersize: float, lw: float
) -> None:
    """One series against the rate, in its objective's colour, line style and marker."""
    ax.plot(
        x, y, color=style.color, linestyle=style.linestyle, marker=style.marker, markersize=markersize, lw=lw
    )


def _has_finite(errors: pd.DataFrame, columns: Sequence[str]) -> bool:
    """Whether ``errors`` has every one of ``columns`` and some finite value in them."""
    if not all(c in errors.columns for c in columns):
        return False
    return bool(np.isfinite(errors[list(columns)].to_numpy(dtype=float)).any())


def has_joint_centre_truth(errors: pd.DataFrame) -> bool:
    """Whether ``errors`` carries true joint-centre errors (all four columns, some finite)."""
    return _has_finite(errors, _TRUTH_COLUMNS)


def plot_joint_centre_errors(
    errors: pd.DataFrame,
    *,
    init: str = "linear",
    trial: str | None = None,
    objectives: Sequence[str] = (*GRID_OBJECTIVES, BASELINE),
) -> plt.Figure:
    """Error of the estimated elbow and wrist centres against a known truth (mm) vs rate.

    Parameters
    ----------
    errors
        The ``errors.tsv`` table of a trial with a truth (synthetic data); needs
        ``elbow_err_mean_mm``, ``elbow_err_max_mm``, ``wrist_err_mean_mm``, ``wrist_err_max_mm``
        (check with :func:`has_joint_centre_truth`).
    init
        Initial-guess strategy of the objectives' solves; the baseline is drawn whatever its init.
    trial
        Trial to draw; may be omitted when the table holds one trial.
    objectives
        Series to draw, in order; absent ones are skipped.

    Returns
    -------
    matplotlib.figure.Figure
        Two stacked axes (elbow, wrist) sharing the rate axis: mean error as a line with
        markers, maximum as a lighter marker of the same shape, failed solves as an 'x' at the
        axis bottom.
    """
    if not has_joint_centre_truth(errors):
        raise DataError(
            "errors table has no true joint-centre errors (no truth for this trial)",
            field="elbow_err_mean_mm",
        )
    _require_columns(errors, ["objective", "init", "rate_n", "rate_hz", "status"], "errors table")
    table = _one_trial(errors, trial, "errors table")
    present = [o for o in _present(objectives, table) if not _series_rows(table, o, init).empty]
    apply_style()
    fig, axes = plt.subplots(2, 1, figsize=(7.0, 5.0), sharex=True, layout="constrained")
    series = {o: _series_rows(table, o, init) for o in present}
    slots = _failure_slots(series)
    for i, (objective, rows) in enumerate(series.items()):
        style = series_style(objective)
        failed = _is_failed(rows)
        x = _rate_x(rows["rate_hz"]) + _dodge(i, len(present), 0.0008)
        for ax, centre in zip(axes, ("elbow", "wrist")):
            _rate_line(
                ax, x, _converged(rows, f"{centre}_err_mean_mm", failed), style, markersize=4.5, lw=1.4
            )
            peak = _converged(rows, f"{centre}_err_max_mm", failed)
            ax.plot(
                x, peak, color=style.color, linestyle="none", marker=style.marker, markersize=5, alpha=0.35
            )
            _mark_failed(ax, x[failed], slots.get(objective, 0), style.color)
    for ax, centre in zip(axes, ("elbow", "wrist")):
        ax.set_ylabel(f"{centre} centre error (mm)")
        _reserve_failure_strip(ax, len(slots))
        ax.set_title(f"({'ab'[centre == 'wrist']}) {centre} joint centre", loc="left", fontsize=10)
    _rate_axis(axes[-1], table.loc[table["objective"].isin(present), "rate_hz"])
    handles = [_style_handle(series_style(o)) for o in present]
    handles.append(Line2D([], [], color="0.2", marker="o", linestyle="-", markersize=4.5, label="mean"))
    handles.append(
        Line2D([], [], color="0.2", marker="o", linestyle="none", markersize=5, alpha=0.35, label="max")
    )
    if slots:
        handles.append(_failed_handle())
    fig.legend(handles=handles, loc="outside upper center", ncols=min(len(handles), 4), frameon=False)
    return fig


# ----------------------------------------------------------------------------------------------
# segment orientation error against a known truth


ORIENTATION_COLUMNS: tuple[str, ...] = tuple(f"{b}_ori_mean_deg" for b in BODY_NAMES)
"""The ``errors.tsv`` columns of the orientation figure: each body's mean orientation error (deg)."""


def has_orientation_truth(errors: pd.DataFrame) -> bool:
    """Whether ``errors`` carries true orientation errors (all three bodies' columns, some finite)."""
    return _has_finite(errors, ORIENTATION_COLUMNS)


def plot_orientation_errors(
    errors: pd.DataFrame,
    *,
    trial: str | None = None,
    inits: Sequence[str] = INITS[::-1],
    objectives: Sequence[str] = (*GRID_OBJECTIVES, BASELINE),
) -> plt.Figure:
    """Mean orientation error of each segment against a known truth (deg) vs the measurement rate.

    Parameters
    ----------
    errors
        The ``errors.tsv`` table of a trial whose truth has the segment rotations; needs
        ``upper_arm_ori_mean_deg``, ``forearm_ori_mean_deg``, ``hand_ori_mean_deg`` (mean over
        nodes 0..k_max of the error relative to node 0, :func:`armocap.measures.orientation_errors_deg`;
        check with :func:`has_orientation_truth`), ``objective``, ``init``, ``rate_n``,
        ``rate_hz`` and ``status``.
    trial
        Trial to draw; may be omitted when the table holds one trial.
    inits
        One row of panels per initial guess (default: linear on top, constant below); inits
        without solves are skipped. The baseline, which has no guess, is drawn in every row.
    objectives
        Series to draw, in order; absent ones are skipped.

    Returns
    -------
    matplotlib.figure.Figure
        A grid of axes, rows the initial guesses, columns the segments (upper arm, forearm,
        hand), all sharing both axes: mean error as a line with markers, failed solves as an 'x'
        in a strip below zero (as in Figs. 4 and 5).
    """
    if not has_orientation_truth(errors):
        raise DataError(
            "errors table has no true orientation errors (no truth rotations for this trial)",
            field=ORIENTATION_COLUMNS[0],
        )
    _require_columns(errors, ["objective", "init", "rate_n", "rate_hz", "status"], "errors table")
    table = _one_trial(errors, trial, "errors table")
    rows_init = [i for i in inits if (table["init"] == i).any()]
    if not rows_init:
        raise DataError(f"errors table has no solves with init in {list(inits)}", trial=trial, field="init")
    apply_style()
    fig, axes = plt.subplots(
        len(rows_init),
        len(BODY_NAMES),
        figsize=(7.6, 2.5 * len(rows_init) + 0.8),
        sharex=True,
        sharey=True,
        squeeze=False,
        layout="constrained",
    )
    n_strip = 0
    for r, init in enumerate(rows_init):
        present = [o for o in _present(objectives, table) if not _series_rows(table, o, init).empty]
        series = {o: _series_rows(table, o, init) for o in present}
        slots = _failure_slots(series)
        n_strip = max(n_strip, len(slots))
        for c, body in enumerate(BODY_NAMES):
            ax = axes[r, c]
            for i, (objective, rows) in enumerate(series.items()):
                style = series_style(objective)
                failed = _is_failed(rows)
                x = _rate_x(rows["rate_hz"]) + _dodge(i, len(present), 0.0008)
                mean = _converged(rows, f"{body}_ori_mean_deg", failed)
                _rate_line(ax, x, mean, style, markersize=4.0, lw=1.3)
                _mark_failed(ax, x[failed], slots.get(objective, 0), style.color)
            ax.set_title(
                f"({chr(ord('a') + r * len(BODY_NAMES) + c)}) {body.replace('_', ' ')}, {init} guess",
                loc="left",
                fontsize=9,
            )
    _reserve_failure_strip(axes[0, 0], n_strip)  # after all panels; the y axis is shared by all
    for ax in axes.flat:
        ax.axhline(0.0, color="0.3", lw=0.7, zorder=1)
    for r in range(len(rows_init)):
        axes[r, 0].set_ylabel("mean orientation\nerror (deg)")
    for ax in axes[-1]:
        _rate_axis(ax, table["rate_hz"], rotate=True)
        labels = [t.get_text() for t in ax.get_xticklabels()]
        if len(labels) > 7:  # narrow panels: every other rate labelled, the first and last kept
            keep = set(range(0, len(labels), 2)) | {len(labels) - 1}
            ax.set_xticklabels([t if i in keep else "" for i, t in enumerate(labels)])
    handles = [_style_handle(series_style(o)) for o in _present(objectives, table)]
    if n_strip:
        handles.append(_failed_handle())
    fig.legend(handles=handles, loc="outside upper center", ncols=min(len(handles), 5), frameon=False)
    return fig
