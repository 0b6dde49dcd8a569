"""The figures from solve trajectories: the marker residuals (Fig. 3), the joint torques
(Figs. 7-9) and the torque smoothness table (see :mod:`armocap.plots.paper` for the column contracts).
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping, Sequence
from typing import Any

import matplotlib.colors as mcolors
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.lines import Line2D

from armocap.errors import DataError
from armocap.io.tables import residual_marker_names
from armocap.measures import format_rate, reduced_rate, torque_deviation, zigzag_ratio
from armocap.names import GRID_OBJECTIVES, MODEL_MARKERS
from armocap.plots.series import (
    _TIME_LABEL,
    JOINT_TORQUES,
    LABELS,
    T_COMPARE,
    _ordinal,
    _require_columns,
    series_style,
    time_in_motion,
)
from armocap.plots.style import apply_style, marker_colours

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
