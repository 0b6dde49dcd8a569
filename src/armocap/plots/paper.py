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

Measurement-rate axes are drawn linear in the sampling interval 1/rate (so the 13 rates of the
paper are evenly spaced and decrease from left to right) and are labelled in Hz.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import matplotlib.colors as mcolors
import matplotlib.pyplot as plt
import matplotlib.ticker as mticker
import matplotlib.transforms as mtransforms
import numpy as np
import pandas as pd
import seaborn as sns
from matplotlib.axes import Axes
from matplotlib.lines import Line2D

from armocap.errors import DataError
from armocap.io.tables import residual_marker_names
from armocap.measures import format_rate, reduced_rate, torque_deviation, zigzag_ratio
from armocap.names import BASELINE, BODY_NAMES, GRID_OBJECTIVES, INITS, MARKER_FIT, MODEL_MARKERS
from armocap.plots.style import apply_style, marker_colours

EXPERIMENTS_FIG3: tuple[str, ...] = (MARKER_FIT, *GRID_OBJECTIVES)
"""The four experiments of Fig. 3 (Section 3.2.1 first)."""

LABELS: Mapping[str, str] = MappingProxyType(
    {
        "marker_fit": "marker fit",
        "feasible": "feasible",
        "min_torque": "min. torque",
        "min_torque_change": "min. torque change",
        BASELINE: "IK + cubic spline",
    }
)
"""Display names of the experiments / objectives."""

JOINT_TORQUES: Mapping[str, tuple[tuple[str, str], ...]] = MappingProxyType(
    {
        "shoulder": (("tau0", "component 1"), ("tau1", "component 2"), ("tau2", "component 3")),
        "elbow": (("tau3", r"about $n_a$"), ("tau4", r"about $n_b$")),
        "wrist": (("tau5", r"about $n_a$"), ("tau6", r"about $n_b$")),
    }
)
"""Torque columns of each joint with the axis each component acts about."""

T_COMPARE = 0.39
"""End of the comparison window (s, time in the motion): m_39 is the last measurement of every run."""

FAILED_LABEL = "failed"
"""Legend label (and artist gid) of the markers drawn for failed solves."""

_TIME_LABEL = "time in the motion (s)"
_RATE_LABEL = "measurement rate (Hz)"
_Q_ERROR_LABEL = r"$\|q_k - q_k^{\mathrm{ref}}\|$ (dimensionless)"


@dataclass(frozen=True)
class SeriesStyle:
    """How one objective's series is drawn (colour, marker and line style, for redundancy)."""

    label: str
    color: tuple[float, float, float] | str
    marker: str
    linestyle: str


def series_style(objective: str) -> SeriesStyle:
    """The drawing style of ``objective``; the ik_spline baseline is dashed grey.

    Parameters
    ----------
    objective
        One of :data:`GRID_OBJECTIVES`, ``"marker_fit"`` or :data:`BASELINE`; other names get a
        neutral style.
    """
    palette = sns.color_palette("colorblind", 10)
    styles = {
        "feasible": SeriesStyle(LABELS["feasible"], palette[0], "o", "-"),
        "min_torque": SeriesStyle(LABELS["min_torque"], palette[1], "s", "-"),
        "min_torque_change": SeriesStyle(LABELS["min_torque_change"], palette[2], "^", "-"),
        "marker_fit": SeriesStyle(LABELS["marker_fit"], palette[4], "v", "-"),
        BASELINE: SeriesStyle(LABELS[BASELINE], "0.45", "D", "--"),
    }
    return styles.get(objective, SeriesStyle(objective, palette[7], "P", "-."))


# ----------------------------------------------------------------------------------------------
# table helpers


def _require_columns(df: pd.DataFrame, columns: Iterable[str], what: str) -> None:
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise DataError(
            f"{what} lacks the column(s) {missing}; see armocap.plots.paper' contracts", field=missing[0]
        )


def _one_trial(df: pd.DataFrame, trial: str | None, what: str) -> pd.DataFrame:
    """Rows of ``trial``; with ``trial=None`` the table must hold exactly one trial."""
    _require_columns(df, ["trial"], what)
    trials = list(pd.unique(df["trial"]))
    if trial is None:
        if len(trials) != 1:
            raise DataError(f"{what} holds trials {trials}; pass trial= to choose one", field="trial")
        return df
    out = df[df["trial"] == trial]
    if out.empty:
        raise DataError(f"{what} has no rows for this trial (has {trials})", trial=trial, field="trial")
    return out


def _series_rows(table: pd.DataFrame, objective: str, init: str | None) -> pd.DataFrame:
    """Rows of one objective, sorted by rate_n; ``init=None`` (and the baseline) ignore the init."""
    rows = table[table["objective"] == objective]
    if init is not None and objective != BASELINE:
        rows = rows[rows["init"] == init]
    return rows.sort_values("rate_n")


def _present(objectives: Sequence[str], table: pd.DataFrame) -> list[str]:
    have = set(table["objective"])
    return [o for o in objectives if o in have]


def time_in_motion(trajectory: pd.DataFrame) -> np.ndarray:
    """Time since the window start, t - t[0] (s), shape (N + 1,)."""
    t = trajectory["t"].to_numpy(dtype=float)
    return t - t[0]


def _is_failed(rows: pd.DataFrame) -> np.ndarray:
    return (rows["status"].astype(str) != "success").to_numpy()


# ----------------------------------------------------------------------------------------------
# axis helpers


def _rate_x(rate_hz: np.ndarray | pd.Series) -> np.ndarray:
    """Abscissa of a measurement rate: its sampling interval 1/rate (s)."""
    return 1.0 / np.asarray(rate_hz, dtype=float)


def _rate_axis(ax: Axes, rates_hz: Iterable[float], rotate: bool = False) -> None:
    """Ticks at each rate (labelled in Hz), decreasing rates from left to right."""
    rates = np.unique(np.asarray(list(rates_hz), dtype=float))[::-1]
    x = _rate_x(rates)
    ax.set_xticks(x, [format_rate(r) for r in rates])
    if rotate:
        ax.tick_params(axis="x", labelrotation=45)
        for label in ax.get_xticklabels():
            label.set_horizontalalignment("right")
            label.set_rotation_mode("anchor")
    step = np.min(np.diff(x)) if len(x) > 1 else 0.1 * x[0]
    ax.set_xlim(x.min() - 0.5 * step, x.max() + 0.5 * step)
    ax.grid(True, axis="x", alpha=0.15)
    ax.set_xlabel(_RATE_LABEL)


def _dodge(index: int, count: int, width: float) -> float:
    """Horizontal offset of series ``index`` of ``count`` so that error bars do not overlap."""
    return (index - 0.5 * (count - 1)) * width


_STRIP_ROW = 0.06
"""Height (axes fraction) of one row of failure markers in the strip at the bottom of an axis."""


def _strip_height(slot: int) -> float:
    return 0.5 * _STRIP_ROW + _STRIP_ROW * slot


def _failure_slots(series: Mapping[Hashable, pd.DataFrame]) -> dict[Hashable, int]:
    """Row of the failure strip of each series that has a failed solve (0 = lowest)."""
    failing = [name for name, rows in series.items() if _is_failed(rows).any()]
    return {name: i for i, name in enumerate(failing)}


def _reserve_failure_strip(ax: Axes, n_rows: int) -> None:
    """Lower a linear, non-negative y axis so that y = 0 sits just above ``n_rows`` marker rows.

    The failure markers then live below zero, where no error can be, and cannot be mistaken
    for data; a thin line marks y = 0.
    """
    top = ax.get_ylim()[1]
    if n_rows == 0:
        ax.set_ylim(0.0, top)
        return
    f0 = _STRIP_ROW * n_rows + 0.025
    ticks = [v for v in ax.get_yticks() if 0.0 <= v <= top]  # no negative error ticks in the strip
    ax.set_yticks(ticks)
    ax.set_ylim(-f0 * top / (1.0 - f0), top)
    ax.axhline(0.0, color="0.3", lw=0.7, zorder=1)


def _mark_failed(ax: Axes, x: np.ndarray, slot: int, color: object, y: np.ndarray | None = None) -> None:
    """Draw an 'x' for each failed solve: at ``y`` where given and finite, else at the axis bottom.

    The bottom markers sit in row ``slot`` of the failure strip (see
    :func:`_reserve_failure_strip`) so that failures of several series at one rate do not hide
    each other. Artists carry ``gid='failed'``.
    """
    if len(x) == 0:
        return
    style = dict(marker="x", linestyle="none", color=color, markersize=8, markeredgewidth=2.0, zorder=5)
    y = np.full(len(x), np.nan) if y is None else np.asarray(y, dtype=float)
    at_value = np.isfinite(y)
    if at_value.any():
        ax.plot(x[at_value], y[at_value], gid=FAILED_LABEL, label="_nolegend_", **style)
    if (~at_value).any():
        trans = mtransforms.blended_transform_factory(ax.transData, ax.transAxes)
        heights = np.full((~at_value).sum(), _strip_height(slot))
        ax.plot(
            x[~at_value],
            heights,
            transform=trans,
            clip_on=False,
            gid=FAILED_LABEL,
            label="_nolegend_",
            **style,
        )


def _failed_handle() -> Line2D:
    return Line2D(
        [],
        [],
        marker="x",
        linestyle="none",
        color="0.15",
        markersize=8,
        markeredgewidth=2.0,
        label=FAILED_LABEL,
    )


def _style_handle(style: SeriesStyle, **overrides: object) -> Line2D:
    kw = dict(
        color=style.color, marker=style.marker, linestyle=style.linestyle, label=style.label, markersize=5
    )
    kw.update(overrides)
    return Line2D([], [], **kw)


# ----------------------------------------------------------------------------------------------
# Fig. 3


def plot_marker_residuals(trajectories: Mapping[str, pd.DataFrame]) -> plt.Figure:
    """Fig. 3: residual of each marker (mm) over the time in the motion, one panel per experiment.

    Parameters
    ----------
    trajectories
        Experiment name (e.g. ``"marker_fit"``, ``"feasible"``, ``"min_torque"``,
        ``"min_torque_change"``) -> its trajectory table at 100 Hz; panels follow the mapping's
        order. Needs ``t`` and ``<m>_res`` (m) for the model markers (any set: each table's
        ``<m>_res`` columns are drawn); NaN residuals (unmeasured markers) are left as gaps.

    Returns
    -------
    matplotlib.figure.Figure
        A grid of ``len(trajectories)`` panels (two columns) sharing both axes.
    """
    if not trajectories:
        raise DataError("no trajectories given for the marker-residual figure")
    apply_style()
    n = len(trajectories)
    ncols = 2 if n > 1 else 1
    nrows = -(-n // ncols)
    fig, axes = plt.subplots(
        nrows,
        ncols,
        figsize=(7.0, 2.3 * nrows + 0.7),
        sharex=True,
        sharey=True,
        squeeze=False,
        layout="constrained",
    )
    linestyles = {"el": "-", "wr": "--", "ha": ":"}  # by the paper's names; other markers "-."
    markers = {name: residual_marker_names(traj) for name, traj in trajectories.items()}
    colours = marker_colours(list(dict.fromkeys(m for names in markers.values() for m in names)))
    for i, (ax, (name, traj)) in enumerate(zip(axes.flat, trajectories.items())):
        _require_columns(traj, ["t"], f"trajectory of '{name}'")
        if not markers[name]:
            raise DataError(
                f"trajectory of '{name}' has no <marker>_res column; see armocap.plots.paper' contracts",
                field="<marker>_res",
            )
        t = time_in_motion(traj)
        for m in markers[name]:
            ax.plot(
                t,
                1000.0 * traj[f"{m}_res"].to_numpy(dtype=float),
                color=colours[m],
                linestyle=linestyles.get(m[:2], "-."),
                lw=1.5,
                label=m,
            )
        ax.set_title(f"({chr(ord('a') + i)}) {LABELS.get(name, name)}", loc="left", fontsize=10)
        ax.set_ylim(bottom=0.0)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax in axes[:, 0]:
        ax.set_ylabel("residual (mm)")
    for j in range(ncols):
        visible = [ax for ax in axes[:, j] if ax.get_visible()]
        visible[-1].set_xlabel(_TIME_LABEL)
        visible[-1].xaxis.set_tick_params(labelbottom=True)
    legend: dict[str, Any] = {}  # every marker drawn, once, in the order drawn
    for ax in axes.flat[:n]:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            legend.setdefault(label, handle)
    fig.legend(
        list(legend.values()),
        list(legend),
        loc="outside upper center",
        ncols=min(len(legend), len(MODEL_MARKERS)),
        frameon=False,
        handlelength=2.6,
    )
    return fig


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


def _ordinal(n: int) -> str:
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def _draw_measurement_nodes(ax: Axes, rows: pd.DataFrame, n: int) -> None:
    """Faint vertical lines at the nodes k (multiples of n) whose measurement was included."""
    nodes = rows.drop_duplicates("k").sort_values("k")
    for t in nodes.loc[nodes["k"] % n == 0, "t"].to_numpy(dtype=float):
        ax.axvline(t, color="0.55", lw=0.8, alpha=0.6, zorder=0)


# ----------------------------------------------------------------------------------------------
# Figs. 7-9


def _step_torque(trajectory: pd.DataFrame, column: str, t_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Node times and torques for a 'steps-post' plot of ``column`` over [0, t_max].

    tau_k is constant on [t_k, t_{k+1}]; the value at the last node (t_max) repeats the
    previous torque so that the final step ends flat at t_max instead of jumping to tau_K.
    """
    t = time_in_motion(trajectory)
    keep = t <= t_max + 1e-9
    t, tau = t[keep], trajectory[column].to_numpy(dtype=float)[keep].copy()
    if len(tau) > 1:
        tau[-1] = tau[-2]
    return t, tau


def _darken(color: object, amount: float) -> tuple[float, float, float]:
    """``color`` mixed with ``amount`` (0..1) of black."""
    rgb = np.asarray(mcolors.to_rgb(color))
    return tuple((1.0 - amount) * rgb)


def plot_joint_torques(
    trajectories: Mapping[tuple[str, int], pd.DataFrame],
    joint: str,
    *,
    experiments: Sequence[str] = GRID_OBJECTIVES,
    rates_n: Sequence[int] = (1, 12),
    t_max: float = T_COMPARE,
) -> plt.Figure:
    """Figs. 7 (shoulder), 8 (elbow), 9 (wrist): joint torques over [0, t_max] as steps.

    Parameters
    ----------
    trajectories
        (objective, rate_n) -> trajectory table (the paper: linear init). Uses ``t`` and the
        joint's ``tau`` columns (N m); missing keys (e.g. a failed solve) are skipped and
        named in the panel.
    joint
        ``"shoulder"``, ``"elbow"`` or ``"wrist"``.
    experiments
        One column of panels per objective.
    rates_n
        Rates to overlay: the first solid, the second dashed (the paper: 100 Hz and 8.33 Hz).
    t_max
        End of the drawn window (s, time in the motion); the paper shows [0, 0.39] s.

    Returns
    -------
    matplotlib.figure.Figure
        A grid of axes: rows are the torque components, columns the experiments; rows share
        their torque axis so that experiments compare directly.
    """
    if joint not in JOINT_TORQUES:
        raise DataError(f"unknown joint '{joint}'; one of {list(JOINT_TORQUES)}", field="joint")
    components = JOINT_TORQUES[joint]
    linestyles = ("-", "--", ":", "-.")
    shades = (0.0, 0.45, 0.25, 0.6)  # fraction of black mixed into the series colour, per rate
    apply_style()
    fig, axes = plt.subplots(
        len(components),
        len(experiments),
        figsize=(7.4, 1.85 * len(components) + 0.9),
        sharex=True,
        sharey="row",
        squeeze=False,
        layout="constrained",
    )
    rate_labels: dict[int, str] = {}
    for j, objective in enumerate(experiments):
        style = series_style(objective)
        missing = []
        for r, n in enumerate(rates_n):
            traj = trajectories.get((objective, n))
            if traj is None:
                missing.append(n)
                continue
            _require_columns(traj, ["t", *(c for c, _ in components)], f"trajectory of ({objective}, n={n})")
            rate_labels.setdefault(r, f"{format_rate(reduced_rate(traj['t'].to_numpy(dtype=float), n))} Hz")
            for i, (column, _) in enumerate(components):
                t, tau = _step_torque(traj, column, t_max)
                axes[i, j].plot(
                    t,
                    tau,
                    drawstyle="steps-post",
                    color=_darken(style.color, shades[r % len(shades)]),
                    linestyle=linestyles[r % len(linestyles)],
                    lw=2.0 if r == 0 else 1.2,
                    alpha=0.8 if r == 0 else 1.0,
                )
        axes[0, j].set_title(style.label, fontsize=10)
        if missing:
            axes[0, j].text(
                0.98,
                0.04,
                "missing: n = " + ", ".join(map(str, missing)),
                transform=axes[0, j].transAxes,
                ha="right",
                va="bottom",
                fontsize=7,
                color="0.3",
            )
    for i, (_, about) in enumerate(components):
        axes[i, 0].set_ylabel(f"{joint} torque\n{about} (N m)")
        for ax in axes[i]:
            ax.axhline(0.0, color="0.4", lw=0.6, zorder=0)
    for ax in axes[-1]:
        ax.set_xlabel(_TIME_LABEL)
        ax.set_xlim(0.0, t_max)
    handles = [
        Line2D(
            [],
            [],
            color=_darken("0.55", shades[r % len(shades)]),
            linestyle=linestyles[r % len(linestyles)],
            lw=2.0 if r == 0 else 1.2,
            label=rate_labels.get(r, f"every {_ordinal(n)} measurement"),
        )
        for r, n in enumerate(rates_n)
    ]
    fig.legend(
        handles=handles, loc="outside upper center", ncols=len(handles), frameon=False, handlelength=3.0
    )
    return fig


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


# ----------------------------------------------------------------------------------------------
# joint-centre error against a known truth


_TRUTH_COLUMNS: tuple[str, ...] = (
    "elbow_err_mean_mm",
    "elbow_err_max_mm",
    "wrist_err_mean_mm",
    "wrist_err_max_mm",
)


def _plain_log_axis(ax: Axes) -> None:
    """Log y axis with plain tick labels at 1, 2 and 5 times powers of ten."""
    ax.set_yscale("log")
    ax.yaxis.set_major_locator(mticker.LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(mticker.FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_formatter(mticker.NullFormatter())


def _converged(rows: pd.DataFrame, column: str, failed: np.ndarray) -> np.ndarray:
    """``rows[column]`` as floats, NaN where the solve failed (a failed solve draws no point)."""
    return np.where(failed, np.nan, rows[column].to_numpy(dtype=float))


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


# ----------------------------------------------------------------------------------------------
# torque smoothness


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def smoothness_of(trajectory: pd.DataFrame, t_max: float = T_COMPARE) -> dict[str, float]:
    """Torque-change and zig-zag RMS of one trajectory over the torques acting in [0, t_max].

    The torques tau_k with t_{k+1} - t_0 <= t_max are used (k = 0..38 for the paper's window:
    the intervals inside [0, 0.39] s, as drawn in Figs. 7-9).

    Parameters
    ----------
    trajectory
        Trajectory table; uses ``t`` (s) and ``tau0``..``tau6`` (N m).
    t_max
        End of the window (s, time in the motion).

    Returns
    -------
    dict
        For each joint j in shoulder, elbow, wrist and ``all``: ``dtau_rms_<j>`` = RMS over k and
        components of (tau_{k+1} - tau_k)/h (N m/s); ``zigzag_rms_<j>`` = RMS of the second
        difference tau_{k+1} - 2 tau_k + tau_{k-1} (N m); ``zigzag_ratio_<j>`` =
        zigzag_rms / (h dtau_rms) (dimensionless: 2 for a pure odd-even zig-zag
        tau_k = (-1)^k c, near 0 for a smooth torque); ``tau_peak_<j>`` = max |tau| over k and
        components (N m); plus ``h`` (s) and ``n_torques``.
    """
    t = time_in_motion(trajectory)
    h = float(t[1] - t[0])
    groups = _window_torques(trajectory, t_max)
    out: dict[str, float] = {"h": h, "n_torques": float(len(groups["all"]))}
    for joint, tau in groups.items():
        first = np.diff(tau, axis=0)
        second = np.diff(tau, n=2, axis=0)
        out[f"dtau_rms_{joint}"] = _rms(first / h)
        out[f"zigzag_rms_{joint}"] = _rms(second)
        out[f"zigzag_ratio_{joint}"] = zigzag_ratio(tau)
        out[f"tau_peak_{joint}"] = float(np.max(np.abs(tau)))
    return out


def _window_torques(trajectory: pd.DataFrame, t_max: float) -> dict[str, np.ndarray]:
    """Per joint and ``all``: the torques acting inside [0, t_max] (rows k, columns the components)."""
    columns = [c for comps in JOINT_TORQUES.values() for c, _ in comps]
    _require_columns(trajectory, ["t", *columns], "trajectory")
    t = time_in_motion(trajectory)
    inside = np.flatnonzero(np.append(t[1:], np.inf) <= t_max + 1e-9)
    if len(inside) < 3:
        raise DataError(
            f"fewer than 3 torque intervals inside [0, {t_max}] s; cannot measure smoothness", field="t"
        )
    groups = {**{j: [c for c, _ in comps] for j, comps in JOINT_TORQUES.items()}, "all": columns}
    return {joint: trajectory[cols].to_numpy(dtype=float)[inside] for joint, cols in groups.items()}


def torque_smoothness(
    trajectories: Mapping[Hashable, pd.DataFrame],
    *,
    key_names: Sequence[str] = ("objective", "init", "rate_n"),
    t_max: float = T_COMPARE,
) -> pd.DataFrame:
    """Torque smoothness summary, one row per solve (see :func:`smoothness_of` for the columns).

    Parameters
    ----------
    trajectories
        Solve key -> trajectory table. A tuple key is spread over ``key_names`` (same length);
        any other key goes into a single column named ``key_names[0]``.
    key_names
        Names of the key columns of the result.
    t_max
        End of the window (s, time in the motion).

    Returns
    -------
    pandas.DataFrame
        Key columns then ``h``, ``n_torques`` and ``dtau_rms_*`` (N m/s), ``zigzag_rms_*``
        (N m), ``zigzag_ratio_*`` (dimensionless), ``tau_peak_*`` (N m) for shoulder, elbow,
        wrist and all. A solve whose ratio is close to 2 carries the odd-even zig-zag torque
        mode. With a ``rate_n`` key column, also ``tau_dev_*`` (dimensionless,
        :func:`armocap.measures.torque_deviation`): how far the solve's torques moved from those
        of the same solve at ``rate_n`` = 1 (the other keys equal), NaN without that reference.
    """
    rows, windows = [], {}
    for key, traj in trajectories.items():
        values = key if isinstance(key, tuple) else (key,)
        names = key_names if isinstance(key, tuple) else key_names[:1]
        if len(values) != len(names):
            raise DataError(
                f"solve key {key!r} does not match key_names {list(key_names)}", field="key_names"
            )
        rows.append({**dict(zip(names, values)), **smoothness_of(traj, t_max)})
        windows[values] = _window_torques(traj, t_max)
    if "rate_n" in key_names:
        at = list(key_names).index("rate_n")
        for row, (values, groups) in zip(rows, windows.items()):
            ref = windows.get((*values[:at], 1, *values[at + 1 :])) if len(values) == len(key_names) else None
            for joint, tau in groups.items():
                same = ref is not None and ref[joint].shape == tau.shape
                row[f"tau_dev_{joint}"] = torque_deviation(tau, ref[joint]) if same else np.nan
    return pd.DataFrame(rows)
