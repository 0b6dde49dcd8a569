"""Figures of the mechanics checks, drawn from the result tables (never from solver objects).

Inputs are the tables of the ``verify_mechanics`` rule, read as pandas DataFrames:
``energy_momentum.tsv`` (columns in :mod:`armocap.mechanics.tables`) and ``convergence.tsv``
(``h`` (s), ``steps``, ``error``).  Every function returns a matplotlib Figure in the project's
style (:func:`armocap.plots.style.apply_style`); save it with :func:`armocap.plots.style.save_figure`.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from armocap.errors import DataError
from armocap.plots.style import apply_style

__all__ = ["plot_constraints", "plot_convergence", "plot_energy", "plot_momentum", "plot_moving_base"]

CASE_LABELS = {"no_gravity": "(a) no gravity", "gravity": "(b) gravity"}
CASE_COLOURS = {"no_gravity": "C0", "gravity": "C1"}
ROUND_OFF = float(np.finfo(float).eps)
"""Values below machine epsilon are drawn at epsilon on log axes (exact zeros have no logarithm)."""


def _case(table: pd.DataFrame, case: str) -> pd.DataFrame:
    part = table[table["case"] == case]
    if part.empty:
        raise DataError(f"the energy/momentum table holds no rows of case '{case}'", field="case")
    return part


def _floor(x: pd.Series) -> np.ndarray:
    return np.maximum(x.to_numpy(dtype=float), ROUND_OFF)


def plot_energy(table: pd.DataFrame, trial: str) -> plt.Figure:
    """Relative energy error (E - E_0) / |E_0| over time, one panel per case (different scales).

    Each panel is scaled by a power of ten named in its axis label; the panel title gives the
    case, its time step (from the ``t`` column), the range of the error and |E_0|.
    """
    apply_style()
    fig, axes = plt.subplots(2, 1, figsize=(6.5, 4.6), sharex=True)
    for ax, case in zip(axes, CASE_LABELS):
        part = _case(table, case)
        err = part["rel_energy_error"].to_numpy(dtype=float)
        peak = float(np.max(np.abs(err)))
        power = int(np.floor(np.log10(peak))) if peak > 0 else 0
        h = float(np.median(np.diff(part["t"].to_numpy(dtype=float))))
        ax.plot(part["t"], err / 10.0**power, lw=0.9, color=CASE_COLOURS[case])
        ax.axhline(0.0, color="0.4", lw=0.8)
        ax.set_ylabel(rf"$(E - E_0)/|E_0|$ ($10^{{{power}}}$)")
        ax.set_title(
            f"{CASE_LABELS[case]}, h = {h:g} s: range {np.ptp(err):.2e}, "
            rf"$|E_0|$ = {abs(part['E'].iloc[0]):.4g} J",
            fontsize=9,
            loc="left",
        )
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"{trial}: energy error of the passive arm (bounded, no drift expected)", fontsize=10)
    fig.tight_layout()
    return fig


def plot_momentum(table: pd.DataFrame, trial: str, tolerance: float = 1e-10) -> plt.Figure:
    """Relative angular-momentum drift |L - L_0| / |L_0| about the shoulder, no gravity, log y."""
    apply_style()
    part = _case(table, "no_gravity")
    fig, ax = plt.subplots(figsize=(6.5, 3.2))
    ax.semilogy(
        part["t"],
        _floor(part["rel_momentum_drift"]),
        lw=0.9,
        color=CASE_COLOURS["no_gravity"],
        label=r"$|L_k - L_0| / |L_0|$",
    )
    ax.axhline(tolerance, color="C3", lw=1.0, ls="--", label=f"tolerance {tolerance:.0e}")
    ax.axhline(ROUND_OFF, color="0.4", lw=0.8, ls=":", label="machine epsilon")
    ax.set_ylim(ROUND_OFF / 4, tolerance * 100)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("relative drift")
    ax.set_title(
        f"{trial}: angular momentum about the shoulder, (a) no gravity "
        f"(max {part['rel_momentum_drift'].max():.1e})",
        fontsize=10,
    )
    ax.legend(loc="upper left", fontsize=8, ncols=3)
    fig.tight_layout()
    return fig


def plot_constraints(
    table: pd.DataFrame, trial: str, tolerance: float = 1e-12, del_tolerance: float = 1e-10
) -> plt.Figure:
    """Per step: max constraint violation (top) and DEL residual (bottom), both cases, log y."""
    apply_style()
    fig, axes = plt.subplots(2, 1, figsize=(6.5, 4.8), sharex=True)
    panels = (
        ("constraint_violation", r"max $|g(q_{k+1})|$", tolerance),
        ("del_residual", "DEL residual (N m s)", del_tolerance),
    )
    for ax, (col, ylabel, tol) in zip(axes, panels):
        for case, label in CASE_LABELS.items():
            part = _case(table, case)
            ax.semilogy(
                part["t"],
                _floor(part[col]),
                lw=0.0,
                marker=".",
                ms=1.5,
                alpha=0.6,
                color=CASE_COLOURS[case],
                label=f"{label} (max {part[col].max():.1e})",
            )
        ax.axhline(tol, color="C3", lw=1.0, ls="--", label=f"tolerance {tol:.0e}")
        ax.set_ylim(ROUND_OFF / 4, tol * 100)
        ax.set_ylabel(ylabel)
        ax.legend(loc="upper right", fontsize=7, ncols=3, markerscale=6)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"{trial}: constraints and discrete Euler-Lagrange residual per step", fontsize=10)
    fig.tight_layout()
    return fig


def plot_convergence(convergence: pd.DataFrame, trial: str) -> plt.Figure:
    """Log-log error against step size with a slope-2 reference; the fitted order in the legend."""
    apply_style()
    h = convergence["h"].to_numpy(dtype=float)
    err = convergence["error"].to_numpy(dtype=float)
    order = float(np.polyfit(np.log(h), np.log(err), 1)[0])
    fig, ax = plt.subplots(figsize=(5.0, 3.8))
    ax.loglog(h, err, marker="o", color="C0", lw=1.4, label=f"final-time error, observed order {order:.3f}")
    ref = 0.3 * err[0] * (h / h[0]) ** 2  # offset below the data, so that both stay visible
    ax.loglog(h, ref, color="0.4", ls="--", lw=1.0, label="slope 2 (reference, offset)")
    ax.set_xlabel("time step h (s)")
    ax.set_ylabel(r"$\|q_N(h) - q_N^{\mathrm{ref}}\|$")
    horizon = float(convergence["steps"].iloc[0] * h[0])
    ax.set_title(f"{trial}: error after {horizon:g} s, gravity and a smooth torque", fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    return fig


def plot_moving_base(series: pd.DataFrame, summary: dict, trial: str) -> plt.Figure:
    """The moving shoulder's checks: the energy balance on a swaying base, and the exact cases.

    Top: the arm's energy change E - E_0, the base's work W and the balance error E - E_0 - W
    over time (``moving_base.tsv``), with the fixed shoulder's energy error from the same start
    for scale.  Bottom: the largest torque difference between the moving and the fixed inverse
    dynamics of the Galilean and the equivalence case, against the torque's size (log scale;
    ``moving_base.json``): round-off, not the method's error.
    """
    apply_style()
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(6.5, 5.2), gridspec_kw={"height_ratios": [3, 2]})
    t = series["t"].to_numpy(dtype=float)
    ax.plot(t, series["E_change"], color="C0", lw=1.2, label=r"$E - E_0$ (moving base)")
    ax.plot(t, series["base_work"], color="C1", lw=1.2, ls="--", label="base work W")
    ax.plot(t, series["balance_error"], color="C3", lw=1.2, label=r"balance error $E - E_0 - W$")
    ax.plot(t, series["E_change_fixed"], color="0.5", lw=0.9, label=r"$E - E_0$, fixed shoulder (scale)")
    eb = summary["energy_balance"]
    ax.set_title(
        f"torque-free arm on a base swaying {1000 * eb['amplitude_m']:g} mm at {eb['frequency_hz']:g} Hz: "
        f"balance error {eb['max_balance_error_J']:.2e} J at h, order {eb['observed_order']:.2f}",
        fontsize=8.5,
        loc="left",
    )
    ax.axhline(0.0, color="0.4", lw=0.6)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("J")
    ax.legend(loc="best", fontsize=7)
    cases = [("galilean", "constant velocity"), ("equivalence", "constant acceleration vs g - a")]
    values = [max(summary[c]["max_torque_difference_Nm"], ROUND_OFF) for c, _ in cases]
    scale = [summary[c]["max_torque_Nm"] for c, _ in cases]
    y = np.arange(len(cases))
    bx.barh(y, values, color="C2", label="max |torque (moving) - torque (fixed)|")
    bx.scatter(scale, y, color="k", marker="|", s=200, label="max |torque|")
    bx.set_yticks(y, [f"{label}" for _, label in cases], fontsize=8)
    bx.axvline(summary["exact_tolerance"], color="C3", ls="--", lw=1.0, label="round-off bound")
    bx.set_xscale("log")
    bx.set_xlim(1e-16, 10.0)
    bx.set_xlabel("N m")
    bx.legend(loc="lower right", fontsize=7)
    bx.set_title("exact cases: the moving base gives the fixed shoulder's torques", fontsize=8.5, loc="left")
    fig.suptitle(f"{trial}: checks of the moving shoulder", fontsize=10)
    fig.tight_layout()
    return fig
