"""The ablation figure: each lever's errors against the rate, with the paper's solve and IK + spline.

Reads an :func:`armocap.analysis.ablation.ablation_table` only and returns a matplotlib Figure in
the house style (:func:`armocap.plots.style.apply_style`); save it with
:func:`armocap.plots.style.save_figure`.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import seaborn as sns
from matplotlib.lines import Line2D

from armocap.analysis.ablation import BASE, HELDOUT
from armocap.errors import DataError
from armocap.names import BASELINE
from armocap.plots.series import (
    _dodge,
    _failed_handle,
    _failure_slots,
    _is_failed,
    _mark_failed,
    _rate_axis,
    _rate_x,
    _reserve_failure_strip,
)
from armocap.plots.style import apply_style

FIGURE_MEASURES: tuple[str, ...] = (
    "elbow_err_mean_mm",
    "wrist_err_mean_mm",
    "forearm_ori_mean_deg",
    "hand_ori_mean_deg",
)
"""The panels with a truth, those the table has, in this order; without a truth one panel of the
held-out residual."""

_TITLES = {
    "elbow_err_mean_mm": "elbow joint centre",
    "wrist_err_mean_mm": "wrist joint centre",
    "forearm_ori_mean_deg": "forearm orientation",
    "hand_ori_mean_deg": "hand orientation",
    HELDOUT: "held-out marker residual",
}
_YLABELS = {
    "elbow_err_mean_mm": "mean error (mm)",
    "wrist_err_mean_mm": "mean error (mm)",
    "forearm_ori_mean_deg": "mean error (deg)",
    "hand_ori_mean_deg": "mean error (deg)",
    HELDOUT: "RMS residual (mm)",
}
_REQUIRED = ("trial", "method", "variant", "objective", "rate_n", "rate_hz", "status")
_MARKERS = ("o", "s", "^", "v", "P", "X", "<", ">", "*", "h")
_LINESTYLES = ("-", ":", "-.", (0, (5, 1)))


def figure_measures(table: pd.DataFrame) -> list[str]:
    """The measures :func:`plot_ablation` draws: :data:`FIGURE_MEASURES` present, else the held-out residual."""
    drawn = [m for m in FIGURE_MEASURES if m in table.columns]
    return drawn or [HELDOUT]


def _method_styles(rows: pd.DataFrame) -> dict[str, dict[str, object]]:
    """Per method (in the table's order): baseline dashed grey, the paper's solves black, variants coloured."""
    palette = sns.color_palette("colorblind", 10)
    colours = [c for i, c in enumerate(palette) if i != 7]  # palette 7 is grey: the baseline's
    methods = list(dict.fromkeys(rows["method"]))
    first = rows.drop_duplicates("method").set_index("method")
    variants = [v for v in dict.fromkeys(rows["variant"]) if v != BASE]
    solves = rows[rows["objective"] != BASELINE]
    combos = list(dict.fromkeys(zip(solves["objective"], solves["init"])))
    styles: dict[str, dict[str, object]] = {}
    for method in methods:
        r = first.loc[method]
        if r["objective"] == BASELINE:
            styles[method] = dict(color="0.45", marker="D", linestyle="--")
            continue
        k = combos.index((r["objective"], r["init"]))
        if r["variant"] == BASE:
            styles[method] = dict(color="black", marker="o", linestyle=_LINESTYLES[k % len(_LINESTYLES)])
        else:
            v = variants.index(r["variant"])
            styles[method] = dict(
                color=colours[v % len(colours)],
                marker=_MARKERS[(v + 1) % len(_MARKERS)],
                linestyle=_LINESTYLES[k % len(_LINESTYLES)],
            )
    return styles


def plot_ablation(table: pd.DataFrame, *, trial: str) -> plt.Figure:
    """The ablation figure of one trial: one panel per measure, error against the measurement rate.

    Parameters
    ----------
    table
        An :func:`armocap.analysis.ablation.ablation_table`; uses ``trial``, ``method``,
        ``variant``, ``objective``, ``init``, ``rate_n``, ``rate_hz`` (Hz), ``status`` and the
        measures of :func:`figure_measures`.
    trial
        The trial to draw.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per truth mean (elbow and wrist joint-centre error in mm, forearm and hand
        orientation error in deg, those the table has) or, without a truth, one panel of the
        held-out marker residual (mm). The rate axis runs from high to low rates (linear in the
        sampling interval, labelled in Hz, as Figs. 4 and 5). One line per method (labelled with
        the method): IK + spline dashed grey, the paper's solve solid black, each variant in its
        own colour. A failed solve draws no point and breaks its line; it is an 'x' in the
        method's colour in a strip below zero. A legend names every method (and "failed").

    Raises
    ------
    DataError
        When a column is missing or the table has no rows of ``trial``.
    """
    missing = [c for c in _REQUIRED if c not in table.columns]
    if missing:
        raise DataError(f"ablation table lacks the column(s) {missing}", trial=trial, field=missing[0])
    rows = table[table["trial"] == trial]
    if rows.empty:
        trials = list(pd.unique(table["trial"]))
        raise DataError(
            f"ablation table has no rows for this trial (has {trials})", trial=trial, field="trial"
        )
    measures = figure_measures(rows)
    if measures == [HELDOUT] and HELDOUT not in rows.columns:
        raise DataError(
            "ablation table has neither truth means nor the held-out residual", trial=trial, field=HELDOUT
        )
    apply_style()
    n = len(measures)
    ncols = 1 if n <= 2 else 2
    nrows = -(-n // ncols)
    fig, axes = plt.subplots(
        nrows,
        ncols,
        figsize=(7.4 if ncols == 2 else 7.0, 2.6 * nrows + 1.3),
        sharex=True,
        squeeze=False,
        layout="constrained",
    )
    styles = _method_styles(rows)
    series = {m: rows[rows["method"] == m].sort_values("rate_n", kind="stable") for m in styles}
    slots = _failure_slots(series)
    for p, (ax, measure) in enumerate(zip(axes.flat, measures)):
        for i, (method, mrows) in enumerate(series.items()):
            style = styles[method]
            failed = _is_failed(mrows)
            x = _rate_x(mrows["rate_hz"]) + _dodge(i, len(series), 0.0006)
            y = np.where(failed, np.nan, mrows[measure].to_numpy(dtype=float))
            ax.plot(x, y, lw=1.4, markersize=4.5, label=method, **style)
            _mark_failed(ax, x[failed], slots.get(method, 0), style["color"])
        ax.set_ylim(bottom=0.0)  # errors from zero; failures in a strip below it
        _reserve_failure_strip(ax, len(slots))
        ax.set_title(f"({chr(ord('a') + p)}) {_TITLES[measure]}", loc="left", fontsize=10)
        ax.set_ylabel(_YLABELS[measure])
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for j in range(ncols):
        visible = [ax for ax in axes[:, j] if ax.get_visible()]
        _rate_axis(visible[-1], rows["rate_hz"], rotate=True)
        visible[-1].xaxis.set_tick_params(labelbottom=True)
    handles = [
        Line2D([], [], lw=1.4, markersize=4.5, label=method, **style) for method, style in styles.items()
    ]
    if slots:
        handles.append(_failed_handle())
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 3), frameon=False)
    fig.suptitle(f"{trial}: ablation, error against the measurement rate", fontsize=11)
    return fig
