"""The styles and helpers that the result figures share (:mod:`armocap.plots.paper`).

Each objective's drawing style, the experiments' display names, the table and axis helpers, and the
strip of crosses that marks failed solves on a rate axis.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import matplotlib.ticker as mticker
import matplotlib.transforms as mtransforms
import numpy as np
import pandas as pd
import seaborn as sns
from matplotlib.axes import Axes
from matplotlib.lines import Line2D

from armocap.errors import DataError
from armocap.measures import format_rate
from armocap.names import BASELINE, GRID_OBJECTIVES, MARKER_FIT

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


def _ordinal(n: int) -> str:
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def _plain_log_axis(ax: Axes) -> None:
    """Log y axis with plain tick labels at 1, 2 and 5 times powers of ten."""
    ax.set_yscale("log")
    ax.yaxis.set_major_locator(mticker.LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(mticker.FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_formatter(mticker.NullFormatter())


def _converged(rows: pd.DataFrame, column: str, failed: np.ndarray) -> np.ndarray:
    """``rows[column]`` as floats, NaN where the solve failed (a failed solve draws no point)."""
    return np.where(failed, np.nan, rows[column].to_numpy(dtype=float))
