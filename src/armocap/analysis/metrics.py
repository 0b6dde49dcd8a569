"""Metrics of the grid (paper section 4.3) and the interpolation baseline, from result files.

Error of a solve (Figs. 4-6): ||q_k - q_k^ref|| at nodes k = 0..k_max, where the reference is
the same objective and initial guess at n = 1 and k_max is the last node that every configured
rate includes (39 for N = 49 and n = 1..13, as in the paper).  With a truth file, the elbow and
wrist centres are compared with the true joint centres over the same nodes (mm) and, where the
truth file has the true segment rotations (columns ``<body>_R<i><j>``), each body's orientation
error relative to node 0 (deg, :func:`armocap.measures.orientation_errors_deg`).  The held-out
residual (``heldout_residual_rms``) covers the same window: the measured (not gap-filled)
marker samples at the nodes 0..k_max that a rate leaves out of eq. 5.

The baseline ``ik_spline`` is what a lab does without optimal control: the IK poses at the
included measurements joined by a cubic spline in the redundant coordinates (not-a-knot; held
after the last included node), projected onto the constraint manifold by the same chained least
squares as the initial guesses.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from armocap.errors import DataError
from armocap.measures import body_rotations, heldout_residual_rms, orientation_errors_deg, reduced_rate
from armocap.mechanics.dnsm import Mechanics
from armocap.model.arm import N_Q
from armocap.names import BASELINE, BODY_NAMES, JOINT_NAMES
from armocap.ocp.guess import included_nodes, project_chain

Q_COLUMNS = [f"q{i}" for i in range(N_Q)]
JOINTS = ("elbow", "wrist")


def rotation_columns(body: str) -> list[str]:
    """The truth's columns of ``body``'s rotation lab-from-segment, row-major: ``<body>_R00`` .. ``_R22``."""
    return [f"{body}_R{i}{j}" for i in range(3) for j in range(3)]


def common_last_node(n_steps: int, rates: Iterable[int]) -> int:
    """The last node that every rate includes in eq. 5: min over n of n (N div n)."""
    return int(min(n * (n_steps // n) for n in rates))


def spline_baseline(
    mech: Mechanics, q0: np.ndarray, ik_q: np.ndarray, rate: int, shoulder: np.ndarray | None = None
) -> np.ndarray:
    """The ``ik_spline`` poses (N+1, 36) at measurement rate n (see the module docstring), on the
    shoulder path ``shoulder`` (N+1, 3) of a moving shoulder (None: fixed), as every solve."""
    from scipy.interpolate import CubicSpline

    n_steps = ik_q.shape[0] - 1
    nodes = included_nodes(n_steps, rate)
    k = np.arange(n_steps + 1, dtype=float)
    targets = np.empty_like(ik_q)
    if nodes.size >= 4:
        spline = CubicSpline(nodes, ik_q[nodes], axis=0)
        inside = k <= nodes[-1]
        targets[inside] = spline(k[inside])
    else:  # too few nodes for a cubic: linear
        inside = k <= nodes[-1]
        for i in range(N_Q):
            targets[inside, i] = np.interp(k[inside], nodes, ik_q[nodes, i])
    targets[~inside] = ik_q[nodes[-1]]
    targets[0] = q0
    # no NLP, no bound: the lab's baseline
    q, _ = project_chain(mech, q0, targets, u_bound=None, shoulder=shoulder)
    return q


def baseline_table(
    mech: Mechanics,
    q0: np.ndarray,
    ik_q: np.ndarray,
    times: np.ndarray,
    mbar: np.ndarray,
    rates: Sequence[int],
    shoulder: np.ndarray | None = None,
) -> pd.DataFrame:
    """All rates of the baseline in one long table: rate_n, k, t, q0..q35, joint centres, residuals."""
    rows = []
    for n in rates:
        q = spline_baseline(mech, q0, ik_q, n, shoulder)
        df = pd.DataFrame(q, columns=Q_COLUMNS)
        df.insert(0, "t", times)
        df.insert(0, "k", np.arange(len(q)))
        df.insert(0, "rate_n", n)
        centres = (q @ mech.joint_centre_matrix.T).reshape(len(q), 3, 3)
        for j, name in enumerate(JOINT_NAMES):
            for a, ax in enumerate("xyz"):
                df[f"{name}_{ax}"] = centres[:, j, a]
        sim = (q @ mech.marker_matrix.T).reshape(len(q), -1, 3)
        res = np.linalg.norm(sim - mbar, axis=2)
        for j, m in enumerate(mech.marker_names):
            df[f"{m}_res"] = res[:, j]
        rows.append(df)
    return pd.concat(rows, ignore_index=True)


def read_truth(path: str | Path, times: np.ndarray, trial: str) -> pd.DataFrame:
    """Truth rows at the trajectory's times (t matched to 1e-6 s); a mismatch is a DataError.

    Required: ``t`` and the joint centres ``shoulder_x`` .. ``wrist_z`` (m).  Optional: the true
    segment rotations :func:`rotation_columns` of each body (an older truth file has none; then
    ``errors.tsv`` has no orientation columns).
    """
    try:
        truth = pd.read_csv(path, sep="\t")
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise DataError(f"cannot read the truth file: {exc}", trial=trial, file=str(path)) from exc
    need = ["t", *(f"{j}_{a}" for j in ("shoulder", *JOINTS) for a in "xyz")]
    missing = [c for c in need if c not in truth.columns]
    if missing:
        raise DataError(f"truth file lacks columns {missing}", trial=trial, file=str(path), field=missing[0])
    idx = np.searchsorted(truth["t"].to_numpy(), times - 1e-6)
    idx = np.clip(idx, 0, len(truth) - 1)
    if np.abs(truth["t"].to_numpy()[idx] - times).max() > 1e-6:
        raise DataError(
            "the truth file's clock does not cover the analysed window",
            trial=trial,
            file=str(path),
            field="t",
        )
    return truth.iloc[idx].reset_index(drop=True)


def _truth_errors(traj: pd.DataFrame, truth: pd.DataFrame | None, k_max: int) -> dict[str, float]:
    if truth is None:
        return {}
    out = {}
    for j in JOINTS:
        cols = [f"{j}_{a}" for a in "xyz"]
        d = 1000.0 * np.linalg.norm(
            traj[cols].to_numpy()[: k_max + 1] - truth[cols].to_numpy()[: k_max + 1], axis=1
        )
        out[f"{j}_err_mean_mm"] = float(d.mean())
        out[f"{j}_err_max_mm"] = float(d.max())
    for b, body in enumerate(BODY_NAMES):
        if not set(rotation_columns(body)) <= set(truth.columns):
            continue  # an older truth file without the true rotations
        r_true = truth[rotation_columns(body)].to_numpy(dtype=float)[: k_max + 1].reshape(-1, 3, 3)
        r_est = body_rotations(traj[Q_COLUMNS].to_numpy(dtype=float)[: k_max + 1], b)
        e = orientation_errors_deg(r_est, r_true)
        out[f"{body}_ori_mean_deg"] = float(e.mean())
        out[f"{body}_ori_max_deg"] = float(e.max())
    return out


def _truth_error_columns(truth: pd.DataFrame | None) -> list[str]:
    """The truth-error columns of ``errors.tsv`` that ``truth`` supports (none without a truth).

    Joint centres always; a body's ``<body>_ori_mean_deg`` and ``_ori_max_deg`` only when the
    truth has all nine of its rotation columns.
    """
    if truth is None:
        return []
    cols = [f"{j}_err_{s}_mm" for j in JOINTS for s in ("mean", "max")]
    for body in BODY_NAMES:
        if set(rotation_columns(body)) <= set(truth.columns):
            cols += [f"{body}_ori_mean_deg", f"{body}_ori_max_deg"]
    return cols


def grid_metrics(
    trial: str,
    solves: Mapping[tuple[str, str, int], tuple[pd.DataFrame, Mapping[str, Any]]],
    baseline: pd.DataFrame,
    *,
    markers: Sequence[str],
    rates: Sequence[int],
    filled: np.ndarray,
    truth: pd.DataFrame | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``errors.tsv`` (one row per solve and baseline rate) and ``error_evolution.tsv`` (per node).

    ``solves`` maps (objective, init, n) to (trajectory table, stats dict); ``filled`` (N+1,
    markers), bool: the clean table's ``<marker>_filled`` flags in ``markers``' order (a filled
    sample is no measurement: the held-out residual leaves it out).
    """
    any_traj = next(iter(solves.values()))[0] if solves else baseline[baseline["rate_n"] == rates[0]]
    n_steps = len(any_traj) - 1
    k_max = common_last_node(n_steps, rates)
    measured = ~np.asarray(filled, dtype=bool)  # NaN residuals (missing markers) are left out too
    t = any_traj["t"].to_numpy(dtype=float)
    rows, evo = [], []

    def add(
        objective: str,
        init: str,
        n: int,
        traj: pd.DataFrame | None,
        ref: pd.DataFrame | None,
        stats: Mapping[str, Any],
    ) -> None:
        ok = stats.get("status") == "success" and traj is not None
        row: dict[str, Any] = {
            "trial": trial,
            "objective": objective,
            "init": init,
            "rate_n": n,
            "rate_hz": reduced_rate(t, n),
            "status": stats.get("status", "missing"),
            "iterations": stats.get("iterations", np.nan),
            "build_s": stats.get("build_s", np.nan),
            "solve_s": stats.get("solve_s", np.nan),
            "error_mean": np.nan,
            "error_std": np.nan,
            "heldout_residual_rms": np.nan,
        }
        row.update(dict.fromkeys(_truth_error_columns(truth), np.nan))
        if ok and ref is not None:
            e = np.linalg.norm(
                traj[Q_COLUMNS].to_numpy()[: k_max + 1] - ref[Q_COLUMNS].to_numpy()[: k_max + 1], axis=1
            )
            row["error_mean"], row["error_std"] = float(e.mean()), float(e.std(ddof=0))
            for k in range(k_max + 1):
                evo.append(
                    {
                        "trial": trial,
                        "objective": objective,
                        "init": init,
                        "rate_n": n,
                        "rate_hz": row["rate_hz"],
                        "k": k,
                        "t": float(t[k] - t[0]),
                        "error": float(e[k]),
                    }
                )
        if ok:
            residuals = traj[[f"{m}_res" for m in markers]].to_numpy(dtype=float)
            row["heldout_residual_rms"] = heldout_residual_rms(
                residuals, included_nodes(n_steps, n), window_end=k_max, measured=measured
            )
            row.update(_truth_errors(traj, truth, k_max))
        for key in (
            "eq5_margin",
            "torque_zigzag_ratio",
            "max_constraint_violation",
            "epsilon",
            "return_status",
            "solver",  # the NLP solver that made the row (none for the baseline)
        ):
            row[key] = stats.get(key, np.nan)
        rows.append(row)

    for (objective, init, n), (traj, stats) in sorted(solves.items()):
        ref_entry = solves.get((objective, init, 1))
        ref = ref_entry[0] if ref_entry and ref_entry[1].get("status") == "success" else None
        add(objective, init, n, traj, ref, stats)
    base_ref = (
        baseline[baseline["rate_n"] == 1].reset_index(drop=True) if (baseline["rate_n"] == 1).any() else None
    )
    for n in rates:
        traj = baseline[baseline["rate_n"] == n].reset_index(drop=True)
        add(
            BASELINE,
            "none",
            n,
            traj,
            base_ref,
            {"status": "success", "iterations": 0, "build_s": 0.0, "solve_s": 0.0, "solver": "none"},
        )
    errors = pd.DataFrame(rows)
    errors["k_max"] = k_max
    return errors, pd.DataFrame(evo)


LEVER_COLUMNS: tuple[str, ...] = ("variant", "contact", "weights", "marker_set", "max_contact_violation")
"""The columns ``errors.tsv`` has after ``k_max``: which variant of the trial's solves a row is
(``base``: the trial's own settings, the paper's grid; docs/method.md#levers), its levers, and
the largest distance of the grip point from the wheel's rim (m; NaN without a contact)."""


def with_levers(
    errors: pd.DataFrame, variant: str, levers: Mapping[str, Any], stats: Sequence[Any]
) -> pd.DataFrame:
    """``errors`` of one variant with the :data:`LEVER_COLUMNS` (``stats``: each row's stats
    dict, or None for a baseline row)."""
    out = errors.copy()
    baseline = (out["objective"] == BASELINE).to_numpy() if "objective" in out else np.zeros(len(out), bool)
    out["variant"] = variant
    # the IK + spline baseline: the IK of every marker with its configured weight, no contact
    out["contact"] = np.where(baseline, "none", levers["contact"])
    out["weights"] = np.where(baseline, "uniform", levers["weights"])
    out["marker_set"] = np.where(baseline, "all", levers["marker_set"])
    out["max_contact_violation"] = [
        np.nan if s is None else s.get("max_contact_violation", np.nan) for s in stats
    ]
    return out


def base_rows(table: pd.DataFrame) -> pd.DataFrame:
    """The rows of the trial's own grid (variant ``base``) of ``errors.tsv`` or ``timings.tsv``;
    a table without a ``variant`` column is all base."""
    if "variant" not in table.columns:
        return table
    return table[table["variant"] == "base"].reset_index(drop=True)


TIMING_COLUMNS: tuple[str, ...] = ("build_s", "solve_s")
"""Wall-clock columns: they differ from run to run, so they live in ``timings.tsv``, not ``errors.tsv``."""


def split_timings(table: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(``errors.tsv``, ``timings.tsv``) from :func:`grid_metrics`' table.

    ``errors.tsv`` keeps everything that the same config and data reproduce byte for byte;
    ``timings.tsv`` has per solve ``trial``, ``objective``, ``init``, ``rate_n``, ``rate_hz``,
    ``status``, ``iterations``, ``build_s`` and ``solve_s`` (s).
    """
    keys = ["trial", "objective", "init", "rate_n", "rate_hz", "status", "iterations"]
    keys += ["variant"] if "variant" in table.columns else []
    return table.drop(columns=list(TIMING_COLUMNS)), table[keys + list(TIMING_COLUMNS)].copy()


def load_solves(
    paths: Iterable[tuple[str, str, int, str, str]],
) -> dict[tuple[str, str, int], tuple[pd.DataFrame, dict]]:
    """Read (objective, init, n, trajectory path, stats path) entries."""
    out = {}
    for objective, init, n, tpath, spath in paths:
        out[(objective, init, int(n))] = (pd.read_csv(tpath, sep="\t"), json.loads(Path(spath).read_text()))
    return out
