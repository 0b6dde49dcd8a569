"""The marker fit and the grid's solves over windowed horizons (docs/method.md#windowed-horizons).

A window is solved as a trial of its own (:func:`window_data`): its nodes, its included nodes in
the trial's phase, its start pose held, and a free start (the arm moves there; the trial's own
start holds at node 0 only).  Window 0 starts from the personalised pose; window i > 0 from the
IK pose of its first node, half an overlap before the first node it keeps.  Each window of a
solve takes epsilon from the marker fit of the same window, which is a feasible point of its
eq. 5 as the full-rate marker fit is of a single horizon's.

:func:`stitch_marker_fit` and :func:`stitch_solve` stitch the windows' answers into the trial's
usual ``trajectory.tsv`` and ``stats.json``: the solution checks (constraints, eq. 2 inside the
windows, eq. 3, the task contact) are made again on the stitched nodes, the objective is
evaluated on them, and every window and every cut is recorded (:func:`armocap.ocp.horizon.cut_report`).
Eq. 5 is each window's, held by each window's own solve; the stitched nodes against a single
horizon's epsilon give ``eq5_margin`` and ``stitched_eq5_held``, which the status does not
require (the windows' bounds are not a single horizon's).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from armocap.errors import DataError
from armocap.files import Columns, read_columns
from armocap.measures import reduced_rate
from armocap.mechanics.dnsm import base_velocity
from armocap.model.arm import N_DOF, N_Q
from armocap.names import GRID_OBJECTIVES, MARKER_FIT
from armocap.ocp.guess import included_nodes
from armocap.ocp.horizon import HorizonSettings, Window, cut_nodes, cut_report, stitch
from armocap.ocp.solver import (
    OCPSettings,
    SolveResult,
    SolverSettings,
    check_solution,
    epsilon_for,
    full_rate_epsilon,
    measurement_weights,
)
from armocap.ocp.steps import TrialData, _tables, marker_fit_record

U_COLUMNS = [f"u{i}" for i in range(N_DOF)]
Q_COLUMNS = [f"q{i}" for i in range(N_Q)]
TAU_COLUMNS = [f"tau{i}" for i in range(N_DOF)]
WINDOW_KEYS = (
    "status", "return_status", "iterations", "objective", "epsilon", "eq5_margin", "marker_residual_sum",
    "max_g_violation", "max_eq2_residual", "max_eq3_residual", "build_s", "solve_s",
)  # fmt: skip
"""What the stitched ``stats.json`` keeps of each window's own stats (its ``windows`` list)."""


def window_data(data: TrialData, window: Window) -> TrialData:
    """``data`` cut to ``window``'s nodes: window 0 keeps the trial's start and pose, a later one
    starts free from the IK pose of its first node.  The whole window 0..N returns ``data``."""
    if window.start == 0 and window.end == data.n_steps:
        return data
    sl = slice(window.start, window.end + 1)
    later = window.start > 0
    return replace(
        data,
        times=data.times[sl],
        mbar=data.mbar[sl],
        ik_q=data.ik_q[sl],
        filled=data.filled[sl],
        shoulder=None if data.shoulder is None else data.shoulder[sl],
        start="free" if later else data.start,
        node_offset=window.start,
        start_pose=np.array(data.ik_q[window.start]) if later else None,
    )


def window_outputs(
    table: Columns, stats: dict[str, Any], result: SolveResult, window: Window, settings: HorizonSettings
) -> tuple[Columns, dict[str, Any]]:
    """A window's tables: the trajectory with its rotation parameters u_{k+1} per row k (the last
    row empty), which the stitch needs, and the stats with the window and the trial's nodes."""
    u = np.vstack([result.u, np.full((1, N_DOF), np.nan)])
    table = {**table, **{c: u[:, i] for i, c in enumerate(U_COLUMNS)}}
    stats = {
        **stats,
        "window": window.to_dict(),
        "horizon": {"max_nodes": settings.max_nodes, "overlap": settings.overlap},
        "trial_included_nodes": [int(k) + window.start for k in result.included_nodes],
    }
    return table, stats


@dataclass(frozen=True, eq=False)
class WindowPart:
    """One window's answer as its files hold it: q (L, 36), tau (L - 1, 7), u (L - 1, 7), stats."""

    window: Window
    q: np.ndarray
    tau: np.ndarray
    u: np.ndarray
    stats: dict[str, Any]


def read_window_part(
    trajectory: str | Path, stats: Mapping[str, Any], window: Window, *, trial: str
) -> WindowPart:
    """A window's answer from its ``trajectory.tsv`` and (read) ``stats.json``; a file of another
    window, or without u, is a DataError."""
    try:
        cols = read_columns(trajectory)
    except (OSError, ValueError) as exc:
        raise DataError(
            f"cannot read a window's trajectory: {exc}", trial=trial, file=str(trajectory)
        ) from exc
    return window_part(cols, stats, window, trial=trial, file=str(trajectory))


def window_part(
    cols: Mapping[str, Any], stats: Mapping[str, Any], window: Window, *, trial: str, file: str | None = None
) -> WindowPart:
    """A window's answer from its trajectory's columns (:func:`window_outputs`) and stats."""
    missing = [c for c in (*Q_COLUMNS, *TAU_COLUMNS, *U_COLUMNS) if c not in cols]
    made = stats.get("window")
    if missing or made != window.to_dict() or len(cols["q0"]) != window.n_steps + 1:
        what = f"lacks {missing[0]}" if missing else f"is of window {made}, not {window.to_dict()}"
        raise DataError(
            f"the window's trajectory {what}: rerun the trial's windows",
            trial=trial,
            file=file,
            field=missing[0] if missing else "window",
        )
    q = np.column_stack([np.asarray(cols[c], dtype=float) for c in Q_COLUMNS])
    tau = np.column_stack([np.asarray(cols[c], dtype=float) for c in TAU_COLUMNS])[:-1]
    u = np.column_stack([np.asarray(cols[c], dtype=float) for c in U_COLUMNS])[:-1]
    return WindowPart(window=window, q=q, tau=tau, u=u, stats=dict(stats))


def _node_weights(data: TrialData, parts: Sequence[WindowPart]) -> np.ndarray:
    """(N+1, m): each node's markers' weights, those of the window that keeps the node (a
    window's fit may weigh the markers its own way: weights ``sta``)."""
    names = data.mech.marker_names
    rows = []
    for part in parts:
        recorded = part.stats.get("marker_weights")
        w = data.mech.marker_weights if recorded is None else np.array([float(recorded[n]) for n in names])
        rows.append(np.tile(w, (part.window.n_steps + 1, 1)))
    return stitch([p.window for p in parts], rows, data.n_steps + 1)


def _objective_value(name: str, h: float, tau: np.ndarray, s_sum: float, cuts: Sequence[int] = ()) -> float:
    """The objective ``name`` (paper 3.2) of a stitched trajectory over the whole window;
    ``cuts``: the cut nodes c whose torque change tau_c - tau_{c-1}, which joins two windows,
    is left out (min. torque change; the other objectives have no term across a cut)."""
    if name == MARKER_FIT:
        return s_sum
    if name == "feasible":
        return 1.0
    if name == "min_torque":
        return float(0.5 * h * np.sum(tau**2))
    change = np.sum(((tau[1:] - tau[:-1]) / h) ** 2, axis=1)  # row k: tau_{k+1} - tau_k
    keep = np.ones(change.size, dtype=bool)
    keep[np.asarray(cuts, dtype=int) - 1] = False
    return float(0.5 * h * np.sum(change[keep]))


def _same_weights(parts: Sequence[WindowPart]) -> dict[str, float] | None:
    """The markers' weights every window used, None where they differ (or none recorded)."""
    first = parts[0].stats.get("marker_weights")
    return first if all(p.stats.get("marker_weights") == first for p in parts) else None


def _stitched(
    data: TrialData,
    parts: Sequence[WindowPart],
    *,
    objective: str,
    init: str,
    rate: int,
    epsilon: float,
    settings: OCPSettings,
    solver: SolverSettings,
    horizon: HorizonSettings,
) -> tuple[SolveResult, TrialData, dict[str, Any]]:
    """The stitched SolveResult, the data its tables are made with, and the windowed record."""
    windows = [p.window for p in parts]
    mech, n = data.mech, data.n_steps
    q = stitch(windows, [p.q for p in parts], n + 1)
    tau = stitch(windows, [p.tau for p in parts], n)
    u = stitch(windows, [p.u for p in parts], n)
    nodes = included_nodes(n, rate)
    w = measurement_weights(data.mbar, nodes) * _node_weights(data, parts)
    path = mech.shoulder_path(data.shoulder, n + 1)
    p0 = mech.rest_momentum(base_velocity(path, mech.h)) if mech.moving else None
    inside = np.ones(n, dtype=bool)  # the nodes whose eq. 2 (index 0: eq. 3) the re-check counts
    cuts_at = np.array(cut_nodes(windows), dtype=int)
    # eq. 2 at nodes c - 1 and c reaches across a cut c (q_c, resp. q_{c-1} and tau_{c-1}, from
    # the other window): there it measures the jump (cut_report), not the windows' dynamics
    inside[np.concatenate([cuts_at - 1, cuts_at])] = False
    inside[0] = data.start == "rest"
    hard = objective in GRID_OBJECTIVES
    checks = check_solution(
        mech, q, tau, path=path, p0=p0, mbar=data.mbar, w=w, epsilon=epsilon if hard else np.inf,
        dynamics_nodes=inside, contact=data.contact_marker, circle=data.circle,
    )  # fmt: skip
    statuses = [p.stats["status"] for p in parts]
    all_ok = all(s == "success" for s in statuses)
    # eq. 5 is each window's own (its status); the stitched margin is recorded, not required
    ok = all_ok and checks.hold(settings.check_tolerance, eq5=False)
    words = sorted({str(p.stats["return_status"]) for p in parts})
    return_status = f"{len(parts)} windows, {statuses.count('success')} successful: {'; '.join(words)}"
    if all_ok and not ok:
        return_status += " (the stitched nodes failed the re-check of constraints, eq. 2 or the task contact)"
    margin = checks.eq5_margin
    result = SolveResult(
        objective_name=objective,
        init=init,
        rate=int(rate),
        solver=solver.name,
        status="success" if ok else "failed",
        return_status=return_status,
        iterations=int(sum(int(p.stats["iterations"]) for p in parts)),
        objective=_objective_value(objective, mech.h, tau, checks.marker_residual_sum),
        epsilon=float(epsilon) if hard else float("nan"),
        included_nodes=nodes,
        q=q,
        u=u,
        tau=tau,
        marker_residual_sum=checks.marker_residual_sum,
        eq5_margin=margin,
        max_g_violation=checks.max_g_violation,
        max_del_residual=checks.max_del_residual,
        build_s=float(sum(float(p.stats["build_s"]) for p in parts)),
        solve_s=float(sum(float(p.stats["solve_s"]) for p in parts)),
        settings=settings,
        solver_settings=solver,
        max_contact_violation=checks.max_contact_violation,
        start=data.start,
        eq3_residual=checks.eq3_residual,
    )
    weights = _same_weights(parts)
    table_data = data
    if weights is not None:  # the stats' sample counts with the weights the windows used
        names = mech.marker_names
        table_data = replace(data, mech=replace(mech, marker_weights=np.array([weights[k] for k in names])))
    cuts = cut_report(mech, windows, [p.q for p in parts], [p.tau for p in parts], q, tau, data.times)
    record: dict[str, Any] = {
        "horizon": {"max_nodes": horizon.max_nodes, "overlap": horizon.overlap, "n_windows": len(parts)},
        "windows": [
            {
                **p.window.to_dict(),
                "start_mode": p.stats.get("start"),
                **{k: p.stats.get(k) for k in WINDOW_KEYS},
            }
            for p in parts
        ],
        "objective_without_cuts": _objective_value(
            objective, mech.h, tau, checks.marker_residual_sum, cut_nodes(windows)
        ),
        "stitched_eq5_held": bool(margin >= -1e-6) if np.isfinite(margin) else None,
        "cuts": cuts,
        "max_cut_joint_centre_jump_mm": max((c["joint_centre_jump_mm"] for c in cuts), default=0.0),
        "max_cut_eq2_residual": max((c["eq2_residual"] for c in cuts), default=0.0),
        # the windows run as parallel jobs: the longest one bounds the wall time with enough cores
        "solve_s_longest_window": max(float(p.stats["solve_s"]) for p in parts),
        "guess_max_abs_u_unbounded": max(float(p.stats["guess_max_abs_u_unbounded"]) for p in parts),
        "guess_bound_excess": _max_or_none(p.stats.get("guess_bound_excess") for p in parts),
    }
    if weights is not None:
        record["marker_weights"] = weights
    if "levers" in parts[0].stats:
        record["levers"] = parts[0].stats["levers"]
    return result, table_data, record


def _max_or_none(values: Any) -> float | None:
    vals = [float(v) for v in values if v is not None]
    return max(vals) if vals else None


def stitch_marker_fit(
    data: TrialData,
    parts: Sequence[WindowPart],
    *,
    settings: OCPSettings,
    solver: SolverSettings,
    horizon: HorizonSettings,
    trial: str,
) -> tuple[Columns, dict[str, Any], SolveResult]:
    """The trial's marker fit stitched from its windows' fits: ``residual_per_node`` and
    epsilon at the full rate from the kept nodes of each window (each window's own S per node)."""
    result, table_data, record = _stitched(
        data, parts, objective=MARKER_FIT, init="ik", rate=1, epsilon=np.inf,
        settings=settings, solver=solver, horizon=horizon,
    )  # fmt: skip
    windows = [p.window for p in parts]
    per_node = stitch(
        windows, [np.asarray(p.stats["residual_per_node"], dtype=float) for p in parts], data.n_steps + 1
    )
    extra = {**marker_fit_record(data, result, per_node, settings=settings, trial=trial), **record}
    for entry, part in zip(extra["windows"], parts):
        if "sta_fit" in part.stats:
            entry["sta_fit"] = part.stats["sta_fit"]
            entry["marker_weights"] = part.stats["marker_weights"]
    table, stats = _tables(table_data, result, extra)
    return table, stats, result


def stitch_solve(
    data: TrialData,
    parts: Sequence[WindowPart],
    residual_per_node: np.ndarray,
    *,
    objective: str,
    init: str,
    rate: int,
    settings: OCPSettings,
    solver: SolverSettings,
    horizon: HorizonSettings,
    trial: str,
) -> tuple[Columns, dict[str, Any], SolveResult]:
    """One solve of the grid stitched from its windows.  ``residual_per_node``: the stitched
    marker fit's, whose epsilon at the trial's included nodes (a single horizon's) measures the
    stitched eq. 5 (``epsilon``, ``eq5_margin``); each window held its own (``windows``)."""
    nodes = included_nodes(data.n_steps, rate)
    epsilon = epsilon_for(residual_per_node, nodes, settings)
    result, table_data, record = _stitched(
        data, parts, objective=objective, init=init, rate=rate, epsilon=epsilon,
        settings=settings, solver=solver, horizon=horizon,
    )  # fmt: skip
    extra = {
        "trial": trial,
        "rate_hz": reduced_rate(data.times, rate),
        "epsilon_rule": settings.epsilon_rule,
        "epsilon_full_rate": full_rate_epsilon(residual_per_node, settings),
        "guess_max_projection_error": max(float(p.stats["guess_max_projection_error"]) for p in parts),
        **record,
    }
    table, stats = _tables(table_data, result, extra)
    return table, stats, result
