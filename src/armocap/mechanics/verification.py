"""Numerical verification of the integrator: conservation laws and the order of accuracy.

:func:`run_checks` simulates (a) free motion without gravity or torque, (b) the same initial state
with gravity, and (c) a step-size study with gravity and a smooth torque, and summarises what a
symplectic-momentum scheme must show (docs/method.md#mechanics): constraints kept to round-off, angular
momentum about the shoulder conserved to round-off in (a), a bounded energy error without drift,
and second-order convergence.  Pure computation: no plotting, no file I/O.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
import pandas as pd

from armocap.errors import ArmocapError
from armocap.mechanics.dnsm import Mechanics, build_mechanics
from armocap.mechanics.simulate import SimResult, random_velocity, simulate
from armocap.model.arm import N_DOF, N_Q, ArmModel

__all__ = ["ChecksResult", "run_checks", "smooth_torque", "step_series", "trajectory_frame"]


@dataclass(frozen=True, eq=False)
class ChecksResult:
    """Everything :func:`run_checks` computed.

    Attributes
    ----------
    free, gravity
        Trajectories of (a) and (b): columns ``t`` (s) and ``q0`` .. ``q35``, one row per node.
    free_series, gravity_series
        Per step k (see :func:`step_series`): energy, angular momentum, constraint violation,
        DEL residual, Newton iterations.
    convergence
        Step-size study (c): columns ``h`` (s), ``steps``, ``error`` (Euclidean norm of q at the
        final time against the reference, mixed units m and 1).
    summary
        JSON-able numbers for ``mechanics.json`` (keys documented in :func:`run_checks`).
    """

    free: pd.DataFrame
    gravity: pd.DataFrame
    free_series: pd.DataFrame
    gravity_series: pd.DataFrame
    convergence: pd.DataFrame
    summary: dict[str, Any]


def trajectory_frame(sim: SimResult) -> pd.DataFrame:
    """Trajectory as a table: ``t`` (s) and ``q0`` .. ``q35``, shape (N + 1, 37)."""
    frame = pd.DataFrame(sim.q, columns=[f"q{i}" for i in range(N_Q)])
    frame.insert(0, "t", sim.t)
    return frame


def smooth_torque(t: np.ndarray) -> np.ndarray:
    """A smooth test torque (N m) at times ``t`` (s), shape (len(t), 7).

    Sines of 0.7-2 Hz with amplitudes 0.15 (shoulder), 0.09 (elbow), 0.015 (wrist) N m and
    different phases.  They change the final pose of the 0.5 s study by about 3 (norm of q),
    yet keep the light hand slow enough for h = 0.01 (with 1 N m at the shoulder the swing
    outruns h = 0.01 within 0.4 s).  Interval values of a continuous torque must be sampled at
    the midpoints t_k + h/2: sampled at t_k the scheme is only first order.
    """
    t = np.asarray(t, dtype=float)[:, None]
    amp = np.array([0.15, 0.15, 0.15, 0.09, 0.09, 0.015, 0.015])
    freq = np.array([1.0, 1.3, 0.7, 1.5, 1.1, 2.0, 1.7])
    phase = np.arange(N_DOF) * 0.9
    return amp * np.sin(2.0 * np.pi * freq * t + phase)


def step_series(mech: Mechanics, sim: SimResult, taus: np.ndarray, p0: np.ndarray) -> pd.DataFrame:
    """Per-step diagnostics of a simulation, one row per step k = 0..N-1.

    Columns: ``t`` (s, the step's midpoint t_k + h/2); ``T``, ``V``, ``E`` (J, the discrete
    energy of the step (q_k, q_{k+1}), see ``Mechanics.energy``); ``L_x``, ``L_y``, ``L_z``
    (N m s, the discrete angular momentum about the shoulder point); ``constraint_violation``
    (max |g(q_{k+1})|); ``del_residual`` (max-norm of eq. 2 at node k recomputed from the stored
    q, N m s; at k = 0 the start condition); ``newton_iterations``.
    """
    q = sim.q
    n = q.shape[0] - 1
    qa, qb = q[:-1].T, q[1:].T
    t_d, v_d, e_d = (np.asarray(x).ravel() for x in mech.energy.map(n)(qa, qb))
    ang = np.asarray(mech.angular_momentum.map(n)(qa, qb)).T
    path = mech.shoulder_path(None, n).T  # these checks run on the fixed shoulder
    gmax = np.abs(np.asarray(mech.constraints.map(n)(qb, path))).max(axis=0)
    res = np.empty(n)
    res[0] = np.abs(np.asarray(mech.start_residual(q[0], q[1], taus[0], p0))).max()
    if n > 1:
        r = mech.del_residual.map(n - 1)(q[:-2].T, q[1:-1].T, q[2:].T, taus[:-1].T, taus[1:].T)
        res[1:] = np.abs(np.asarray(r)).max(axis=0)
    return pd.DataFrame(
        {
            "t": sim.t[:-1] + 0.5 * mech.h,
            "T": t_d,
            "V": v_d,
            "E": e_d,
            "L_x": ang[:, 0],
            "L_y": ang[:, 1],
            "L_z": ang[:, 2],
            "constraint_violation": gmax,
            "del_residual": res,
            "newton_iterations": sim.iterations,
        }
    )


def _energy_range(series: pd.DataFrame) -> float:
    """(max E - min E) / |E_0| over the run."""
    e = series["E"].to_numpy()
    return float((e.max() - e.min()) / abs(e[0]))


def _momentum_drift(series: pd.DataFrame, axis: np.ndarray | None = None) -> float:
    """max_k |L_k - L_0| / |L_0|, or of the component along ``axis`` (unit) if given."""
    ang = series[["L_x", "L_y", "L_z"]].to_numpy()
    dl = ang - ang[0]
    size = np.abs(dl @ axis) if axis is not None else np.linalg.norm(dl, axis=1)
    return float(size.max() / np.linalg.norm(ang[0]))


PASSIVE_HALVINGS = 2
"""How many times a passive run that loses its solution is run again at half the step."""


def _passive_run(
    model: ArmModel,
    q0: np.ndarray,
    v0: np.ndarray,
    tol: float,
    what: str,
    h: float,
    duration: float,
    seed: int,
    notes: list[str],
) -> tuple[Mechanics, SimResult, np.ndarray, float]:
    """simulate() of the passive arm over ``duration`` at step ``h``, run again at h/2 and h/4
    where Newton loses the solution (each retry a line in ``notes``): (mechanics, result,
    torques, the step used). A failure at h/4 says which run it was and which settings to change.

    The passive arm from random joint rates is a chaotic triple pendulum: where its light hand
    whips past what the step resolves, the discrete equations lose their solution branch, and
    when that happens depends on the last bits of the arithmetic (the machine's BLAS kernels).
    Halving the step is what the step-size study (c) shows converges; the conservation the check
    measures holds at any step.
    """
    step = h
    for attempt in range(PASSIVE_HALVINGS + 1):
        mech = build_mechanics(model, step)
        taus = np.zeros((int(round(duration / step)), N_DOF))
        try:
            return mech, simulate(mech, q0, taus, v0=v0, tol=tol), taus, step
        except ArmocapError as exc:
            if attempt == PASSIVE_HALVINGS:
                raise ArmocapError(
                    f"mechanics check {what} at h = {step:g} s (seed {seed}, after {attempt} halvings "
                    f"of {h:g} s) lost its solution: {exc.message}. The passive arm from random joint "
                    "rates is chaotic, and on some arms and seeds its light hand outruns the step; "
                    "this is a limit of the test run, not of the solves: set mechanics_checks.seed "
                    "to another value or mechanics_checks.h smaller",
                    field="mechanics_checks.h",
                ) from exc
            notes.append(
                f"{what} lost its solution at h = {step:g} s (seed {seed}: {exc.message}); run again "
                f"at h = {step / 2:g} s"
            )
            step /= 2
    raise AssertionError("unreachable")


def run_checks(
    model: ArmModel,
    *,
    seed: int = 0,
    h: float = 0.01,
    duration: float = 10.0,
    h_gravity: float | None = None,
    velocity_scale: float = 1.0,
    study_duration: float = 0.5,
    study_levels: int = 5,
    reference_factor: int = 64,
    tol: float = 1e-13,
) -> ChecksResult:
    """Simulate the verification cases and summarise them.

    Parameters
    ----------
    model
        The arm; its gravity is used in (b) and (c), replaced by zero in (a).
    seed
        Seed of the random initial velocity ``P(q0) nu``, ``nu ~ N(0, velocity_scale^2)`` (rad/s).
    h
        Time step of (a) and the coarsest step of (c) (s).
    duration
        Length of (a) and (b) (s).
    h_gravity
        Time step of (b) (s); default ``h / 2``.  The passive arm under gravity is a chaotic
        triple pendulum whose light hand whips at up to about 100 rad/s: at h = 0.01 the discrete
        equations of such a swing lose their solution branch within 10 s for most seeds (Newton
        then fails), at h = 0.005 none of 8 tested seeds failed.
    velocity_scale
        Standard deviation of the initial independent rates (rad/s).
    study_duration
        Horizon of the step-size study (s).
    study_levels
        Steps h, h/2, ..., h / 2^(levels-1) of the study.
    reference_factor
        The study's reference uses h / reference_factor.
    tol
        Newton tolerance (max-norm of the reduced residual, N m s) of (a) and (b); round-off
        allows about 1e-14 at h = 0.01.  The study uses max(tol, 1e-11): the residual's
        round-off floor grows like 1/h (about 4e-13 at h = 1.6e-4 s), and 1e-11 is far below
        its discretisation errors.

    Returns
    -------
    ChecksResult
        ``summary`` keys: ``h``, ``gravity_h``, ``duration``, ``seed``,
        ``max_constraint_violation`` (over (a) and (b)), ``energy_error_range_free`` and
        ``energy_error_range_gravity`` ((max E - min E) / |E_0|; with gravity E_0 includes the
        potential relative to the lab origin), ``energy_range_free_J``,
        ``energy_range_gravity_J`` (J), ``angular_momentum_drift_free`` (max |L_k - L_0| / |L_0|),
        ``vertical_angular_momentum_drift_gravity`` (the conserved vertical component in (b),
        relative to |L_0|), ``max_del_residual`` (over accepted steps of (a) and (b), recomputed),
        ``newton_tol``, ``max_newton_iterations``, ``observed_order``, ``study_h``,
        ``study_errors``, ``study_reference_h``, ``study_duration``, ``casadi_version``.
    """
    h_grav = 0.5 * h if h_gravity is None else float(h_gravity)
    # conservation is a fixed shoulder's: a moving one's arm is checked with its shoulder fixed at
    # s(t_0) here, and on its moving base by armocap.mechanics.moving_base
    model = dataclasses.replace(model, shoulder_mode="fixed", shoulder_source="")
    free_model = dataclasses.replace(model, gravity=np.zeros(3))
    mech_free = build_mechanics(free_model, h)
    q0 = model.q0
    v0 = random_velocity(mech_free, q0, np.random.default_rng(seed), velocity_scale)
    p0 = mech_free.mass_diagonal * v0
    retries: list[str] = []

    # (a) free motion: no gravity, no torque
    what_a = "(a) free motion without gravity"
    mech_a, sim_a, zeros, h_free = _passive_run(free_model, q0, v0, tol, what_a, h, duration, seed, retries)
    ser_a = step_series(mech_a, sim_a, zeros, p0)

    # (b) the same initial state with gravity
    what_b = "(b) free motion with gravity"
    mech_b, sim_b, zeros_b, h_grav = _passive_run(model, q0, v0, tol, what_b, h_grav, duration, seed, retries)
    ser_b = step_series(mech_b, sim_b, zeros_b, p0)

    # (c) step-size study: gravity and a smooth torque, sampled at the interval midpoints
    study_tol = max(tol, 1e-11)

    def final_q(step: float) -> np.ndarray:
        mech = build_mechanics(model, step)
        n = int(round(study_duration / step))
        taus = smooth_torque(step * (np.arange(n) + 0.5))
        return simulate(mech, q0, taus, v0=v0, tol=study_tol).q[-1]

    q_ref = final_q(h / reference_factor)
    hs = [h / 2**i for i in range(study_levels)]
    errors = [float(np.linalg.norm(final_q(s) - q_ref)) for s in hs]
    order = float(np.polyfit(np.log(hs), np.log(errors), 1)[0])
    convergence = pd.DataFrame(
        {"h": hs, "steps": [int(round(study_duration / s)) for s in hs], "error": errors}
    )

    g_unit = np.asarray(model.gravity, dtype=float)
    g_unit = g_unit / np.linalg.norm(g_unit) if np.linalg.norm(g_unit) > 0 else None
    summary: dict[str, Any] = {
        "h": h,
        "gravity_h": h_grav,
        "duration": duration,
        "seed": seed,
        "max_constraint_violation": float(
            max(ser_a["constraint_violation"].max(), ser_b["constraint_violation"].max())
        ),
        "energy_error_range_free": _energy_range(ser_a),
        "energy_error_range_gravity": _energy_range(ser_b),
        "energy_range_free_J": float(np.ptp(ser_a["E"].to_numpy())),
        "energy_range_gravity_J": float(np.ptp(ser_b["E"].to_numpy())),
        "angular_momentum_drift_free": _momentum_drift(ser_a),
        "vertical_angular_momentum_drift_gravity": (
            None if g_unit is None else _momentum_drift(ser_b, g_unit)
        ),
        "max_del_residual": float(max(ser_a["del_residual"].max(), ser_b["del_residual"].max())),
        "newton_tol": tol,
        "max_newton_iterations": int(max(sim_a.iterations.max(), sim_b.iterations.max())),
        "observed_order": order,
        "study_h": hs,
        "study_errors": errors,
        "study_reference_h": h / reference_factor,
        "study_duration": study_duration,
        "casadi_version": ca.__version__,
    }
    if retries:  # a run that lost its solution and was run again at a smaller step
        summary["free_h"] = h_free
        summary["retries"] = retries
    return ChecksResult(
        free=trajectory_frame(sim_a),
        gravity=trajectory_frame(sim_b),
        free_series=ser_a,
        gravity_series=ser_b,
        convergence=convergence,
        summary=summary,
    )
