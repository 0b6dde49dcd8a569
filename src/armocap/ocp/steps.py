"""The paper's numerical experiments as steps: the marker fit (deriving epsilon) and one grid solve.

Each step reads the pipeline's result files (model.json, markers_clean.tsv, ik.tsv, the marker
fit's stats.json), runs one solve and returns the contract tables; the scripts only write them.

Measured samples only: with ``cleaning.fit_filled`` false the gap-filled samples of the clean
table are missing (NaN) in the marker array the fits use, so they enter neither the marker fit
nor eq. 5; every ``stats.json`` counts the marker samples that entered its fit
(``n_measured_samples``: included nodes x measured markers of weight > 0) and the filled samples
at its included nodes that were left out (``n_filled_samples_excluded``).

Any marker set: the model's markers (``model.json``, in its order, each with its weight) are taken
by name from the clean table, whose own order may differ.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from armocap.errors import ConfigError, DataError
from armocap.files import Columns, read_columns
from armocap.io.tables import filled_mask, measured_marker_array, read_clean_columns, shoulder_path
from armocap.measures import reduced_rate
from armocap.mechanics.dnsm import Mechanics, build_mechanics
from armocap.model.arm import N_Q, ArmModel
from armocap.names import GRID_OBJECTIVES, PAPER_EPSILON, STARTS
from armocap.ocp.guess import included_nodes, initial_guess, projected_guess
from armocap.ocp.levers import Levers, lever_weights, set_mask, sta_weights
from armocap.ocp.problem import marker_residual_norms
from armocap.ocp.solver import (
    OCPSettings,
    SolveResult,
    SolverSettings,
    backend_for,
    epsilon_for,
    fit_weights,
    full_rate_epsilon,
    run_solve,
    stats_dict,
    trajectory_table,
)
from armocap.ocp.stages import load_stages
from armocap.provenance import versions


@dataclass(frozen=True, eq=False)
class TrialData:
    """What every solve of a trial needs: mechanics, measured markers, clock and IK poses."""

    model: ArmModel
    mech: Mechanics
    times: np.ndarray  # (N+1,) s, the recording's clock
    mbar: np.ndarray  # (N+1, m, 3) m, the model's markers in its order: NaN where not measured (or filled)
    ik_q: np.ndarray  # (N+1, 36)
    filled: np.ndarray  # (N+1, m) bool, the clean table's <marker>_filled flags, the model's order
    fit_filled: bool  # cleaning.fit_filled: whether the filled samples stay in mbar
    source: str = ""  # the clean-marker file the window came from (named in errors)
    shoulder: np.ndarray | None = None  # (N+1, 3) m, a moving shoulder's path s(t); None: fixed
    contact: tuple[str, Any] | None = None  # (the hand marker, its Circle): the task contact
    stages: dict[str, Any] | None = None  # compiled stage Functions (armocap.ocp.stages); None: interpreted
    start: str = "rest"  # the window's start (docs/method.md#at-rest-start): rest (eq. 3) or free
    # a window of a windowed horizon (docs/method.md#windowed-horizons): its first node in the
    # trial, and its start pose (None: the personalised pose model.q0, the trial's node 0)
    node_offset: int = 0
    start_pose: np.ndarray | None = None

    @property
    def q0(self) -> np.ndarray:
        """The pose held at node 0 (eq. 3's q_0): the personalised pose, or a window's own start."""
        return self.model.q0 if self.start_pose is None else self.start_pose

    @property
    def contact_marker(self) -> str | None:
        """The marker the task contact holds on its circle, None without a contact."""
        return None if self.contact is None else self.contact[0]

    @property
    def circle(self) -> Any:
        """The task contact's circle (:class:`armocap.preprocess.task.Circle`), None without one."""
        return None if self.contact is None else self.contact[1]

    @property
    def n_steps(self) -> int:
        return len(self.times) - 1

    @property
    def measured(self) -> np.ndarray:
        """(N+1, m) bool: the marker is measured, neither missing nor gap-filled (whatever
        ``fit_filled`` says: the held-out residual counts measurements only; whatever the
        marker's weight: a distance to a measurement)."""
        return np.isfinite(self.mbar).all(axis=2) & ~self.filled

    def sample_counts(self, nodes: np.ndarray) -> dict[str, int]:
        """``n_measured_samples`` (marker samples in the fit at ``nodes``: measured, of weight > 0)
        and ``n_filled_samples_excluded`` (filled samples at ``nodes`` of markers of weight > 0,
        left out of it)."""
        w = fit_weights(self.mech, self.mbar, nodes)
        weighed = self.mech.marker_weights > 0
        excluded = 0 if self.fit_filled else int((self.filled[nodes] & weighed[None, :]).sum())
        return {"n_measured_samples": int((w > 0).sum()), "n_filled_samples_excluded": excluded}


def solver_time_step(times: np.ndarray, *, trial: str, file: str) -> float:
    """The time step h (s) of the clean markers' clock ``times``, rounded to 1e-9 s so that a
    recording's float time stamps give one reproducible step; unequal steps are a DataError."""
    steps = np.diff(times)
    h = float(np.median(steps))
    if np.abs(steps - h).max() > 1e-6 * max(h, 1.0):
        raise DataError("the clean markers are not equally spaced in time", trial=trial, file=file, field="t")
    return round(h, 9)


def trial_mechanics(model_path: str | Path, clean_path: str | Path, trial: str) -> Mechanics:
    """The mechanics every NLP of a trial is built from: the model at the clean markers' step."""
    times = read_clean_columns(str(clean_path))["t"]
    return build_mechanics(
        ArmModel.from_json(model_path), solver_time_step(times, trial=trial, file=str(clean_path))
    )


def load_trial_data(
    model_path: str | Path,
    clean_path: str | Path,
    ik_path: str | Path,
    trial: str,
    *,
    fit_filled: bool,
    task_path: str | Path | None = None,
    contact: bool = False,
    stages_dir: str | Path | None = None,
    start: str = "rest",
) -> TrialData:
    """Read the model, the clean markers and the IK poses, and build the mechanics at their h.

    ``fit_filled`` is ``cleaning.fit_filled``: false leaves the gap-filled samples out of
    ``mbar`` (NaN), true keeps them as measurements.  The markers are the model's, in its order,
    taken by name from the clean table (a model marker the table lacks is a DataError).
    ``contact``: the solves hold the task's circle, read from ``task_path`` (``task.json``'s
    ``task``, written by the rule task; a file without one is a DataError).
    ``stages_dir``: the rule stages' directory (:func:`armocap.ocp.stages.load_stages`), whose
    compiled stage Functions every NLP of the trial is then built from; None: interpreted.
    ``start``: the trial's effective start (``trials.<trial>.start``, else ``ocp.start``), that
    of every NLP built from the data.
    """
    if start not in STARTS:
        raise ConfigError(f"unknown start {start!r}; one of {STARTS}", trial=trial, field="ocp.start")
    model = ArmModel.from_json(model_path)
    clean = read_clean_columns(str(clean_path))
    times = clean["t"]
    h = solver_time_step(times, trial=trial, file=str(clean_path))
    try:
        ik = read_columns(ik_path)
    except (OSError, ValueError) as exc:
        raise DataError(f"cannot read the IK table: {exc}", trial=trial, file=str(ik_path)) from exc
    cols = [f"q{i}" for i in range(N_Q)]
    missing = [c for c in cols if c not in ik]
    if missing:
        raise DataError(
            f"IK table lacks columns {missing[:3]}...", trial=trial, file=str(ik_path), field=missing[0]
        )
    n_ik = len(ik[cols[0]])
    if n_ik != len(times):
        raise DataError(
            f"IK table has {n_ik} rows but the clean markers {len(times)}", trial=trial, file=str(ik_path)
        )
    shoulder = None
    if model.shoulder_mode == "moving":
        shoulder = shoulder_path(clean)
        if not np.isfinite(shoulder).all():
            raise DataError(
                "the moving shoulder's centre is missing at some frames of the clean table",
                trial=trial,
                file=str(clean_path),
                field="shoulder_x",
            )
    try:
        mbar = measured_marker_array(clean, fit_filled=fit_filled, names=model.marker_names)
        filled = filled_mask(clean, model.marker_names)
    except DataError as exc:
        raise exc.with_context(trial=trial, file=str(clean_path)) from None
    held = None
    if contact:  # the task contact's circle, from task.json
        from armocap.preprocess.task import Circle

        if task_path is None:
            raise DataError("a task contact needs the task's circle (task.json)", trial=trial)
        try:
            task = json.loads(Path(task_path).read_text()).get("task")
        except (OSError, json.JSONDecodeError) as exc:
            raise DataError(
                f"cannot read the task's circle: {exc}", trial=trial, file=str(task_path)
            ) from exc
        if task is None:
            raise DataError(
                "the task file has no circle (the trial has no wheel: trials.<trial>.task.wheel)",
                trial=trial,
                file=str(task_path),
                field="task",
            )
        held = (str(task["marker"]), Circle.from_dict(task["circle"]))
    mech = build_mechanics(model, h)
    return TrialData(
        model=model,
        mech=mech,
        shoulder=shoulder,
        times=times,
        mbar=mbar,
        ik_q=np.column_stack([ik[c] for c in cols]),
        filled=filled,
        fit_filled=bool(fit_filled),
        source=str(clean_path),
        contact=held,
        stages=None if stages_dir is None else load_stages(stages_dir, mech, trial=trial),
        start=start,
    )


def with_weights(data: TrialData, weights: np.ndarray) -> TrialData:
    """``data`` with the model markers' weights ``weights`` (m,): the mechanics rebuilt and the IK
    poses that seed the guesses solved again with them (docs/method.md#levers), so that a marker
    of weight 0 enters neither the fits nor the guesses.  The same weights return ``data``."""
    w = np.asarray(weights, dtype=float)
    if np.array_equal(w, data.mech.marker_weights):
        return data
    from armocap.mechanics.ik import solve_ik

    markers = {n: replace(site, weight=float(wj)) for (n, site), wj in zip(data.model.markers.items(), w)}
    model = replace(data.model, markers=markers)
    # the weights enter no Function of the mechanics (they are the NLP's parameters): no rebuild
    mech = replace(data.mech, marker_weights=model.marker_weights)
    ik = solve_ik(mech, data.mbar, q_start=data.q0, shoulder=data.shoulder)
    # a later window starts from its first IK pose (armocap.ocp.windowed.window_data): the one
    # of these weights, so that a marker of weight 0 holds no start either
    start_pose = None if data.start_pose is None else np.array(ik.q[0])
    return replace(data, model=model, mech=mech, ik_q=np.asarray(ik.q), start_pose=start_pose)


def rule_trial_data(inputs: Any, params: Any, levers: Levers) -> TrialData:
    """:func:`load_trial_data` from a marker fit's or a solve's Snakemake ``input`` (model, clean,
    ik, and task: the wheel's file, or none) and ``params`` (trial, fit_filled, start), under ``levers``."""
    return load_trial_data(
        inputs.model,
        inputs.clean,
        inputs.ik,
        params.trial,
        fit_filled=params.fit_filled,
        task_path=inputs.task[0] if inputs.task else None,
        contact=levers.contact == "wheel",
        stages_dir=getattr(inputs, "stages", None),
        start=params.start,
    )


def _check_rate(rate: int, n_steps: int, trial: str, file: str = "") -> None:
    if not 1 <= rate <= n_steps:
        raise ConfigError(
            f"rate n = {rate} is outside 1..{n_steps} (the window has {n_steps + 1} samples): lower "
            "grid.rates or lengthen the trial's window",
            trial=trial,
            file=file or None,
            field="grid.rates",
        )


def _tables(data: TrialData, result: SolveResult, extra: dict[str, Any]) -> tuple[Columns, dict[str, Any]]:
    table = trajectory_table(data.mech, result, data.times, data.mbar)
    residuals = marker_residual_norms(data.mech, result.q, data.mbar)
    extra = {**extra, **data.sample_counts(result.included_nodes), "versions": versions()}
    # the same numbers either way (docs/pipeline.md#compiled-stages); recorded for the timings
    extra["stage_functions"] = "interpreted" if data.stages is None else "compiled"
    if data.contact is not None:  # the task contact: which marker, and its distance from the circle
        extra["contact_marker"] = data.contact_marker
        extra["max_contact_violation"] = result.max_contact_violation
        # node 0 is the personalised pose, held by no contact row: how far its point is off
        j = data.mech.marker_names.index(data.contact_marker)
        start = (data.mech.marker_matrix @ data.q0).reshape(-1, 3)[j]
        extra["contact_start_distance"] = float(data.circle.distances(start[None, :])[0])
    stats = stats_dict(result, data.mbar, residuals, measured=data.measured, extra=extra)
    return table, stats


def _guess_stats(guess_max_abs_u_unbounded: float, settings: OCPSettings) -> dict[str, Any]:
    """The guess against the u bound: the max |u| of the unbounded projection, and its excess."""
    bound = settings.u_bound
    return {
        "guess_max_abs_u_unbounded": guess_max_abs_u_unbounded,
        "guess_bound_excess": None if bound is None else max(guess_max_abs_u_unbounded - bound, 0.0),
    }


def _fit(data: TrialData, settings: OCPSettings, solver: SolverSettings) -> tuple[SolveResult, Any]:
    """The full-rate marker fit of ``data`` from its IK poses: (result, guess)."""
    t0 = time.perf_counter()
    backend = backend_for(solver)
    problem = backend.formulate(
        data.mech,
        data.n_steps,
        "marker_fit",
        contact=data.contact_marker,
        stages=data.stages,
        start=data.start,
    )
    build_s = time.perf_counter() - t0
    targets = np.vstack([data.q0, data.ik_q[1:]])
    guess = projected_guess(data.mech, data.q0, targets, u_bound=settings.u_bound, shoulder=data.shoulder)
    result = run_solve(
        data.mech, problem, q0=data.q0, mbar=data.mbar, rate=1, init="ik", guess=guess,
        epsilon=np.inf, settings=settings, solver=solver, build_s=build_s, shoulder=data.shoulder, circle=data.circle,
        node_offset=data.node_offset, backend=backend,
    )  # fmt: skip
    return result, guess


def _lever_data(
    data: TrialData,
    levers: Levers,
    *,
    settings: OCPSettings,
    solver: SolverSettings,
    trial: str,
    custom: Mapping[str, float] | None,
) -> tuple[TrialData, dict[str, Any]]:
    """``data`` under the levers' weighting and marker set, and what the stats record of it.

    ``sta`` first fits the markers with uniform weights (same contact and marker set) and takes
    the weights from that fit's residuals (:func:`armocap.ocp.levers.sta_weights`)."""
    names = list(data.mech.marker_names)
    record: dict[str, Any] = {"levers": levers.to_dict()}
    sta = None
    if levers.weights == "sta":
        uniform = replace(levers, weights="uniform")
        w_u = lever_weights(names, data.mech.marker_weights, uniform, trial=trial)
        data_u = with_weights(data, w_u)
        first, _ = _fit(data_u, settings, solver)
        if first.status != "success":
            raise DataError(
                f"the uniform marker fit that gives the sta weights failed ({first.return_status})",
                trial=trial,
                field="sta_fit",
            )
        residuals = marker_residual_norms(data_u.mech, first.q, data_u.mbar)
        mask = set_mask(names, levers, trial=trial) & (data.mech.marker_weights > 0)
        sta, sd = sta_weights(residuals, mask, names=names, trial=trial)
        record["sta_fit"] = {
            "status": first.status,
            "return_status": first.return_status,
            "iterations": first.iterations,
            "residual_sd_mm": {
                n: (None if not np.isfinite(v) else 1000 * float(v)) for n, v in zip(names, sd)
            },
        }
    w = lever_weights(names, data.mech.marker_weights, levers, custom=custom, sta=sta, trial=trial)
    record["marker_weights"] = dict(zip(names, map(float, w)))
    return with_weights(data, w), record


def marker_fit_step(
    data: TrialData,
    *,
    settings: OCPSettings,
    solver: SolverSettings,
    trial: str,
    levers: Levers | None = None,
    custom_weights: Mapping[str, float] | None = None,
) -> tuple[Columns, dict[str, Any], SolveResult]:
    """Paper section 3.2.1 at the full rate, initialised with the IK poses; derives epsilon.

    ``levers`` (docs/method.md#levers): its weighting and marker set set the markers' weights
    (``custom_weights``: ``ocp.weights``' map), recorded in the stats (``levers``,
    ``marker_weights``, and for ``sta`` the uniform fit it came from); the contact is ``data``'s.
    None or the paper's levers leave the model's weights and add nothing to the stats.
    """
    lever_record: dict[str, Any] = {}
    if levers is not None and not levers.is_paper:
        data, lever_record = _lever_data(
            data, levers, settings=settings, solver=solver, trial=trial, custom=custom_weights
        )
    result, guess = _fit(data, settings, solver)
    residuals = marker_residual_norms(data.mech, result.q, data.mbar)
    # r_k = sum_j w_j ||C_j q_k - mbar_kj||^2 over the measured markers: the fit's S per node
    per_node = np.nansum(data.mech.marker_weights * residuals**2, axis=1)
    extra = {
        **marker_fit_record(data, result, per_node, settings=settings, trial=trial),
        **_guess_stats(guess.max_abs_u_unbounded, settings),
        **lever_record,
    }
    table, stats = _tables(data, result, extra)
    return table, stats, result


def marker_fit_record(
    data: TrialData, result: SolveResult, per_node: np.ndarray, *, settings: OCPSettings, trial: str
) -> dict[str, Any]:
    """What a marker fit's ``stats.json`` says of epsilon: the residual per node r_k (m^2), the
    full-rate epsilon from it, the slack, the paper's epsilon and the largest distance of the
    fit's poses from the IK poses (one horizon's fit, or the windows' stitched)."""
    return {
        "trial": trial,
        "residual_per_node": np.asarray(per_node, dtype=float).tolist(),
        "epsilon": full_rate_epsilon(per_node, settings),
        "epsilon_slack": settings.epsilon_slack,
        "paper_epsilon": PAPER_EPSILON,
        "ik_max_pose_difference": float(np.abs(result.q - data.ik_q).max()),
    }


def marker_fit_weights(
    stats: Mapping[str, Any], names: Sequence[str], *, trial: str, file: str, levers: Levers | None = None
) -> np.ndarray | None:
    """The marker weights a marker fit's stats recorded (``marker_weights``), in ``names``' order,
    or None if it used the model's.  With ``levers``: the fit must have been made with them (a
    variant's directory is named against its trial's base, so a config edit can change what a
    name means; a stale fit is a DataError)."""
    if levers is not None:
        made = stats.get("levers")
        wanted = None if levers.is_paper else levers.to_dict()
        if made != wanted:
            raise DataError(
                f"the marker fit was made with the levers {made}, this solve has {wanted}: rerun the "
                "marker fit (snakemake --forcerun marker_fit_variant)",
                trial=trial,
                file=file,
                field="levers",
            )
    recorded = stats.get("marker_weights")
    if recorded is None:
        return None
    missing = [n for n in names if n not in recorded]
    if missing:
        raise DataError(
            f"the marker fit's weights lack {', '.join(missing)}",
            trial=trial,
            file=file,
            field="marker_weights",
        )
    return np.array([float(recorded[n]) for n in names])


def read_marker_fit(
    stats_path: str | Path, trial: str, *, start: str | None = None
) -> tuple[np.ndarray, dict[str, Any]]:
    """The marker fit's residual per node (m^2) and its stats; a failed fit is an error, and so
    is, with ``start``, a fit of another start (its epsilon is another problem's; a fit from
    before the start was recorded was at rest)."""
    try:
        stats = json.loads(Path(stats_path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise DataError(
            f"cannot read the marker fit's stats: {exc}", trial=trial, file=str(stats_path)
        ) from exc
    if stats.get("status") != "success":
        raise DataError(
            f"the marker fit failed ({stats.get('return_status')}), so epsilon is undefined",
            trial=trial,
            file=str(stats_path),
            field="status",
        )
    made = stats.get("start", "rest")
    if start is not None and made != start:
        raise DataError(
            f"the marker fit was made with a {made} start, this solve has a {start} start: rerun the "
            "marker fit (snakemake --forcerun marker_fit)",
            trial=trial,
            file=str(stats_path),
            field="start",
        )
    return np.asarray(stats["residual_per_node"], dtype=float), stats


def solve_step(
    data: TrialData,
    residual_per_node: np.ndarray,
    *,
    objective: str,
    init: str,
    rate: int,
    settings: OCPSettings,
    solver: SolverSettings,
    trial: str,
    levers: Levers | None = None,
    weights: np.ndarray | None = None,
) -> tuple[Columns, dict[str, Any], SolveResult]:
    """One solve of the grid: ``objective`` with the ``init`` guess at measurement rate n.

    ``weights`` (m,): the markers' weights of the marker fit that gave epsilon
    (:func:`marker_fit_weights`), None for the model's; ``levers`` are recorded in the stats
    unless they are the paper's.
    """
    if objective not in GRID_OBJECTIVES:
        raise ConfigError(f"unknown objective {objective!r}", trial=trial, field="grid.objectives")
    _check_rate(rate, data.n_steps, trial, data.source)
    lever_record: dict[str, Any] = {}
    if levers is not None and not levers.is_paper:
        lever_record["levers"] = levers.to_dict()
    if weights is not None:
        data = with_weights(data, weights)
        lever_record["marker_weights"] = dict(zip(data.mech.marker_names, map(float, weights)))
    t0 = time.perf_counter()
    backend = backend_for(solver)
    problem = backend.formulate(
        data.mech, data.n_steps, objective, contact=data.contact_marker, stages=data.stages, start=data.start
    )
    guess = initial_guess(
        data.mech, data.q0, data.ik_q, rate, init, u_bound=settings.u_bound, shoulder=data.shoulder,
        node_offset=data.node_offset,
    )  # fmt: skip
    build_s = time.perf_counter() - t0
    nodes = included_nodes(data.n_steps, rate, data.node_offset)
    epsilon = epsilon_for(residual_per_node, nodes, settings)
    result = run_solve(
        data.mech, problem, q0=data.q0, mbar=data.mbar, rate=rate, init=init, guess=guess,
        epsilon=epsilon, settings=settings, solver=solver, build_s=build_s, shoulder=data.shoulder, circle=data.circle,
        node_offset=data.node_offset, backend=backend,
    )  # fmt: skip
    extra = {
        "trial": trial,
        "rate_hz": reduced_rate(data.times, rate),
        "epsilon_rule": settings.epsilon_rule,
        "epsilon_full_rate": full_rate_epsilon(residual_per_node, settings),
        "guess_max_projection_error": float(guess.projection_error.max()),
        **_guess_stats(guess.max_abs_u_unbounded, settings),
        **lever_record,
    }
    table, stats = _tables(data, result, extra)
    return table, stats, result
