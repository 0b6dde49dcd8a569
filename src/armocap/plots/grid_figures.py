"""The figures of the whole grid: the error against the rate (Figs. 4 and 5), the per-node error
(Fig. 6) and the solver effort (see :mod:`armocap.plots.paper` for the column contracts).
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.lines import Line2D

from armocap.errors import DataError
from armocap.measures import format_rate
from armocap.names import BASELINE, GRID_OBJECTIVES
from armocap.plots.series import (
    _Q_ERROR_LABEL,
    _TIME_LABEL,
    LABELS,
    SeriesStyle,
    _converged,
    _dodge,
    _failed_handle,
    _failure_slots,
    _is_failed,
    _mark_failed,
    _one_trial,
    _ordinal,
    _plain_log_axis,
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
# Figs. 4 and 5


def _draw_error_series(ax: Axes, rows: pd.DataFrame, style: SeriesStyle, offset: float, slot: int) -> None:
    """Mean error with sd bars for one objective; NaN (failed) leaves a gap, failures get an 'x'."""
    x = _rate_x(rows["rate_hz"]) + offset
    failed = _is_failed(rows)
    mean = _converged(rows, "error_mean", failed)
    sd = _converged(rows, "error_std", failed)
    ok = np.isfinite(mean)
    ax.plot(x, mean, color=style.color, linestyle=style.linestyle, lw=1.4, label="_nolegend_")
    ax.errorbar(
        x[ok],
        mean[ok],
        yerr=np.nan_to_num(sd[ok]),
        fmt=style.marker,
        color=style.color,
        markersize=4.5,
        elinewidth=1.1,
        capsize=2.5,
        label=style.label,
    )
    _mark_failed(ax, x[failed], slot, style.color)


def plot_error_vs_rate(
    errors: pd.DataFrame,
    init: str,
    *,
    trial: str | None = None,
    objectives: Sequence[str] = (*GRID_OBJECTIVES, BASELINE),
    closeup_min_n: int = 8,
) -> plt.Figure:
    """Figs. 4 (``init="constant"``) and 5 (``init="linear"``): mean error +- sd against rate.

    Parameters
    ----------
    errors
        The ``errors.tsv`` table (one row per solve). Uses ``trial``, ``objective``, ``init``,
        ``rate_n``, ``rate_hz`` (Hz), ``status``, ``error_mean`` and ``error_std``
        (dimensionless, over nodes k = 0..39).
    init
        Initial-guess strategy of the objectives' solves (``"constant"`` or ``"linear"``); the
        baseline is drawn whatever its init.
    trial
        Trial to draw; may be omitted when the table holds one trial.
    objectives
        Series to draw, in order; absent ones are skipped.
    closeup_min_n
        The close-up panel shows the rates with ``rate_n >= closeup_min_n``.

    Returns
    -------
    matplotlib.figure.Figure
        Two axes: (a) all rates, (b) close-up of the low rates. A failed solve leaves a gap in
        its line and is marked by an 'x' (series colour) at the bottom of the axis; the legend
        has a "failed" entry whenever a solve failed.
    """
    _require_columns(
        errors,
        ["objective", "init", "rate_n", "rate_hz", "status", "error_mean", "error_std"],
        "errors table",
    )
    table = _one_trial(errors, trial, "errors table")
    present = [o for o in _present(objectives, table) if not _series_rows(table, o, init).empty]
    if not present:
        raise DataError(
            f"errors table has no solves with init '{init}' for {list(objectives)}", trial=trial, field="init"
        )
    apply_style()
    fig, (ax_all, ax_low) = plt.subplots(
        1, 2, figsize=(7.4, 3.6), width_ratios=(2.1, 1.0), layout="constrained"
    )
    series = {o: _series_rows(table, o, init) for o in present}
    low_series = {o: rows[rows["rate_n"] >= closeup_min_n] for o, rows in series.items()}
    for ax, drawn in ((ax_all, series), (ax_low, low_series)):
        slots = _failure_slots(drawn)
        for i, (objective, rows) in enumerate(drawn.items()):
            if not rows.empty:
                _draw_error_series(
                    ax,
                    rows,
                    series_style(objective),
                    _dodge(i, len(present), 0.0012),
                    slots.get(objective, 0),
                )
        _reserve_failure_strip(ax, len(slots))
    used = table[table["objective"].isin(present)]
    _rate_axis(ax_all, used["rate_hz"], rotate=True)
    low_rates = used.loc[used["rate_n"] >= closeup_min_n, "rate_hz"]
    if not low_rates.empty:
        _rate_axis(ax_low, low_rates, rotate=True)
    ax_all.set_ylabel("mean error " + _Q_ERROR_LABEL)
    ax_low.set_ylabel("mean error (dimensionless)")
    ax_all.set_title("(a) all rates", loc="left", fontsize=10)
    closeup_hz = format_rate(low_rates.max()) if not low_rates.empty else "-"
    ax_low.set_title(f"(b) close-up, ≤ {closeup_hz} Hz", loc="left", fontsize=10)
    handles = [_style_handle(series_style(o)) for o in present]
    if _failure_slots(series):
        handles.append(_failed_handle())
    fig.legend(handles=handles, loc="outside upper center", ncols=len(handles), frameon=False)
    return fig


# ----------------------------------------------------------------------------------------------
# Fig. 6


def plot_error_evolution(
    evolution: pd.DataFrame,
    *,
    rates_n: Sequence[int] = (3, 12),
    init: str = "linear",
    trial: str | None = None,
    objectives: Sequence[str] = GRID_OBJECTIVES,
) -> plt.Figure:
    """Fig. 6: configuration error per node against the time in the motion, one panel per rate.

    Parameters
    ----------
    evolution
        The ``error_evolution.tsv`` table: ``objective``, ``init``, ``rate_n``, ``rate_hz`` (Hz),
        ``k``, ``t`` (s, from the window start) and ``error`` (dimensionless).
    rates_n
        One panel per n (every n-th measurement included); the paper uses 3 (33.3 Hz) and
        12 (8.33 Hz).
    init
        Initial-guess strategy (the paper's Fig. 6 uses ``"linear"``).
    trial
        Trial to draw; may be omitted when the table holds one trial.
    objectives
        Lines to draw, in order (add :data:`BASELINE` to show the spline baseline).

    Returns
    -------
    matplotlib.figure.Figure
        ``len(rates_n)`` stacked axes sharing the time axis. Included measurement nodes
        (k a multiple of n) are faint vertical lines; an objective without a finite error at a
        rate (failed or missing solve) is named in that panel's "failed / missing" note.
    """
    _require_columns(
        evolution, ["objective", "init", "rate_n", "rate_hz", "k", "t", "error"], "error-evolution table"
    )
    table = _one_trial(evolution, trial, "error-evolution table")
    apply_style()
    fig, axes = plt.subplots(
        len(rates_n),
        1,
        figsize=(6.8, 2.5 * len(rates_n) + 0.6),
        sharex=True,
        squeeze=False,
        layout="constrained",
    )
    for i, (ax, n) in enumerate(zip(axes[:, 0], rates_n)):
        at_rate = table[table["rate_n"] == n]
        _draw_measurement_nodes(ax, at_rate if not at_rate.empty else table, n)
        missing = []
        for objective in objectives:
            rows = _series_rows(at_rate, objective, init).sort_values("k")
            err = rows["error"].to_numpy(dtype=float)
            if not np.isfinite(err).any():
                missing.append(LABELS.get(objective, objective))
                continue
            style = series_style(objective)
            ax.plot(
                rows["t"].to_numpy(dtype=float),
                err,
                color=style.color,
                linestyle=style.linestyle,
                marker=style.marker,
                markersize=3.2,
                lw=1.4,
                label=style.label,
            )
        hz = "" if at_rate.empty else f"{format_rate(float(at_rate['rate_hz'].iloc[0]))} Hz "
        ax.set_title(
            f"({chr(ord('a') + i)}) {hz}(every {_ordinal(n)} measurement)",
            loc="left",
            fontsize=10,
        )
        if missing:
            ax.text(
                0.99,
                0.95,
                "failed / missing: " + ", ".join(missing),
                transform=ax.transAxes,
                ha="right",
                va="top",
                fontsize=8,
                color="0.3",
            )
        ax.set_ylabel(_Q_ERROR_LABEL)
        ax.set_ylim(bottom=0.0)
    axes[-1, 0].set_xlabel(_TIME_LABEL)
    handles = [_style_handle(series_style(o)) for o in objectives]
    handles.append(Line2D([], [], color="0.55", lw=0.8, label="included measurement"))
    fig.legend(handles=handles, loc="outside upper center", ncols=len(handles), frameon=False)
    return fig


def _draw_measurement_nodes(ax: Axes, rows: pd.DataFrame, n: int) -> None:
    """Faint vertical lines at the nodes k (multiples of n) whose measurement was included."""
    nodes = rows.drop_duplicates("k").sort_values("k")
    for t in nodes.loc[nodes["k"] % n == 0, "t"].to_numpy(dtype=float):
        ax.axvline(t, color="0.55", lw=0.8, alpha=0.6, zorder=0)


# ----------------------------------------------------------------------------------------------
# solver effort


def plot_solver_effort(
    errors: pd.DataFrame,
    *,
    trial: str | None = None,
    objectives: Sequence[str] = (*GRID_OBJECTIVES, BASELINE),
) -> plt.Figure:
    """Iterations and solve time of every solve against the measurement rate.

    Parameters
    ----------
    errors
        The ``timings.tsv`` table (or any with its columns); uses ``objective``, ``init``,
        ``rate_n``, ``rate_hz`` (Hz), ``status``, ``iterations`` and ``solve_s`` (s).
    trial
        Trial to draw; may be omitted when the table holds one trial.
    objectives
        Objectives to draw; each (objective, init) pair is one line. Non-positive or NaN
        values are not drawn (log axes).

    Returns
    -------
    matplotlib.figure.Figure
        Two stacked axes sharing the rate axis: (a) iterations, (b) solve time (s), both log
        scale. Colour is the objective, line style the init (solid linear, dashed constant);
        failed solves are an 'x' at their value (or at the axis bottom when it is missing).
    """
    _require_columns(
        errors, ["objective", "init", "rate_n", "rate_hz", "status", "iterations", "solve_s"], "timings table"
    )
    table = _one_trial(errors, trial, "timings table")
    apply_style()
    fig, (ax_it, ax_s) = plt.subplots(2, 1, figsize=(7.0, 5.2), sharex=True, layout="constrained")
    init_style = {"linear": ("-", True), "constant": ("--", False)}
    series = {
        (o, init): _series_rows(table, o, init)
        for o in _present(objectives, table)
        for init in pd.unique(table.loc[table["objective"] == o, "init"])
    }
    slots = _failure_slots(series)
    for (objective, init), rows in series.items():
        style = series_style(objective)
        linestyle, filled = init_style.get(str(init), (style.linestyle, True))
        if objective == BASELINE:
            linestyle = style.linestyle
        failed = _is_failed(rows)
        x = _rate_x(rows["rate_hz"])
        for ax, column in ((ax_it, "iterations"), (ax_s, "solve_s")):
            y = rows[column].to_numpy(dtype=float)
            y = np.where(y > 0, y, np.nan)
            ax.plot(
                x,
                np.where(failed, np.nan, y),
                color=style.color,
                linestyle=linestyle,
                marker=style.marker,
                markersize=4.5,
                markerfacecolor=style.color if filled else "white",
                lw=1.3,
            )
            _mark_failed(ax, x[failed], slots.get((objective, init), 0), style.color, y[failed])
    for ax in (ax_it, ax_s):
        _plain_log_axis(ax)
    _rate_axis(ax_s, table["rate_hz"])
    ax_it.set_ylabel("iterations (count)")
    ax_s.set_ylabel("solve time (s)")
    ax_it.set_title("(a) iterations", loc="left", fontsize=10)
    ax_s.set_title("(b) wall-clock solve time", loc="left", fontsize=10)
    present = _present(objectives, table)
    handles = [_style_handle(series_style(o), linestyle="-") for o in present]
    inits = sorted({str(i) for o, i in series if o != BASELINE})
    handles += [
        Line2D(
            [],
            [],
            color="0.2",
            linestyle=init_style.get(i, ("-.", True))[0],
            label=f"{i} init",
            marker="o",
            markersize=4.5,
            markerfacecolor="0.2" if init_style.get(i, ("", True))[1] else "white",
        )
        for i in inits
    ]
    if slots:
        handles.append(_failed_handle())
    fig.legend(handles=handles, loc="outside upper center", ncols=min(len(handles), 4), frameon=False)
    return fig
