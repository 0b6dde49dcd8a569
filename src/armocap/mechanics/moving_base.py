"""Exact checks of the prescribed (moving) shoulder centre: NUMERIC only.

A moving shoulder (docs/method.md#moving-shoulder) changes one thing in the mechanics: the
shoulder constraint phi_1 + rho_1 - s(t_k) = 0 is rheonomic, and the reparametrisation carries the
base's translation.  The translational part of L_d is quadratic and gravity's gradient is
constant, so two properties hold exactly for the discrete equations, to round-off and not to a
tolerance of the method:

* **Galilean invariance.**  A shoulder moving at constant velocity, s_k = X_s + v t_k, gives the
  torques of the same relative motion on a fixed shoulder.
* **Equivalence principle.**  A shoulder moving with constant acceleration, s_k = X_s + a t_k^2 / 2,
  gives the fixed-shoulder torques under gravity g - a.

Both are checked twice: by inverse dynamics (the torques that make a given trajectory satisfy
eqs. 3 and 2, :func:`inverse_dynamics`) and by forward simulation on the moving base with the
fixed run's torques (Newton on eq. 2 with q_{k+1} = F_d(u, q_k; s_{k+1})), whose relative motion
must be the fixed run's to the Newton tolerance.

Energy is not conserved on a moving base: the base does work.  The discrete balance follows from
the unreduced equations D2 L_d + D1 L_d + G^T(q_k) Lambda_k = 0 (Lambda_k the constraint impulses):
with v_{k+1/2} = (q_{k+1} - q_k) / h and a potential linear in q,

    E_{k+1/2} - E_{k-1/2} = Lambda_k . G(q_k) (q_{k+1} - q_{k-1}) / (2 h),

and the shoulder rows of G (q_{k+1} - q_{k-1}) are exactly s_{k+1} - s_{k-1}.  Their share is the
base's work W; the rest, from the quadratic internal and joint constraints, is the scheme's usual
bounded energy error (the same as on a fixed shoulder).  So E - E_0 - W stays bounded and shrinks
like h^2 (:func:`run_moving_base_checks` reports it at h and h/2).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
import pandas as pd

from armocap.mechanics.dnsm import Mechanics, build_mechanics
from armocap.mechanics.simulate import random_velocity, simulate
from armocap.model.arm import N_DOF, N_Q, ArmModel

__all__ = [
    "MovingBaseChecks",
    "base_work",
    "constraint_impulses",
    "inverse_dynamics",
    "run_moving_base_checks",
    "translate",
]

EXACT_TOLERANCE = 1e-9
"""Largest torque difference (N m), and largest pose difference (m and 1), between the moving and
the fixed shoulder in the exact cases that counts as round-off.  The inverse dynamics divides
second differences of q by h^2 and sums them node by node: at h = 0.01 over 50 nodes round-off
alone gives a few 1e-11 N m (the fixed run's own inverse dynamics reproduces its applied torques
to about 1e-11 N m, its Newton tolerance); the method's discretisation error is of order
h^2 = 1e-4 relative, and an arm's torques are of order 1-10 N m.  1e-9 N m lies between the two."""

SHOULDER_ROWS = slice(18, 21)
"""Rows of the shoulder's spherical constraint in g (docs/method.md#model)."""


def translate(q: np.ndarray, shift: np.ndarray) -> np.ndarray:
    """Poses (n, 36) with every body's centre of mass moved by ``shift`` (n, 3) (m)."""
    out = np.array(q, dtype=float, copy=True)
    for b in range(3):
        out[:, 12 * b : 12 * b + 3] += shift
    return out


def _one_step_matrix(mech: Mechanics, q: np.ndarray) -> np.ndarray:
    """h/2 P^T(q) B^T(q), (7, 7): how eq. 2 and eq. 3 depend on a torque (the identity times h/2
    at admissible q; solved rather than assumed)."""
    p = np.asarray(mech.null_space(q))
    bt = np.asarray(mech.input_matrix(q))
    return 0.5 * mech.h * p.T @ bt


def inverse_dynamics(mech: Mechanics, q: np.ndarray, p0: np.ndarray) -> np.ndarray:
    """The torques tau_0..tau_{N-1} (N m), shape (N, 7), that make ``q`` (N+1, 36) satisfy eq. 3
    (with the start momentum ``p0``, (36,)) and eq. 2 at nodes 1..N-1.

    Eq. 3 fixes tau_0; eq. 2 at node k is linear in tau_{k-1} + tau_k, so tau_k follows node by
    node.  Neither equation depends on the shoulder's path: it enters through q alone.
    """
    q = np.asarray(q, dtype=float)
    n = q.shape[0] - 1
    zero = np.zeros(N_DOF)
    tau = np.empty((n, N_DOF))
    r0 = np.asarray(mech.start_residual(q[0], q[1], zero, p0)).ravel()
    tau[0] = np.linalg.solve(_one_step_matrix(mech, q[0]), -r0)
    if n > 1:
        r = np.asarray(
            mech.del_residual.map(n - 1)(q[:-2].T, q[1:-1].T, q[2:].T, np.zeros((N_DOF, n - 1)), 0)
        )
        for k in range(1, n):
            both = np.linalg.solve(_one_step_matrix(mech, q[k]), -r[:, k - 1])
            tau[k] = both - tau[k - 1]
    return tau


def constraint_impulses(mech: Mechanics, q: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Lambda_k (N s), shape (N-1, 29), at nodes 1..N-1 with D2 L_d + D1 L_d + f + G^T Lambda = 0.

    The unreduced residual of eq. 2 lies in the range of G^T (its P^T projection vanishes), so
    Lambda is the least-squares solution of G^T Lambda = -(D2 L_d + D1 L_d + f).
    """
    n = q.shape[0] - 1
    lam = np.empty((n - 1, 29))
    q_sym = [ca.SX.sym(name, N_Q) for name in ("qp", "q", "qn")]
    t_sym = [ca.SX.sym(name, N_DOF) for name in ("tp", "t")]
    # the unreduced residual: D2 L_d(q_prev, q) + D1 L_d(q, q_next) + h/2 B^T(q) (tau_prev + tau)
    qp, qk, qn = q_sym
    lag = mech.discrete_lagrangian
    full = (
        ca.gradient(lag(qp, qk), qk)
        + ca.gradient(lag(qk, qn), qk)
        + 0.5 * mech.h * ca.mtimes(mech.input_matrix(qk), t_sym[0] + t_sym[1])
    )
    f_full = ca.Function("unreduced_del", [*q_sym, *t_sym], [full])
    for k in range(1, n):
        r = np.asarray(f_full(q[k - 1], q[k], q[k + 1], tau[k - 1], tau[k])).ravel()
        g = np.asarray(mech.constraint_jacobian(q[k]))
        lam[k - 1] = np.linalg.lstsq(g.T, -r, rcond=None)[0]
    return lam


def base_work(mech: Mechanics, q: np.ndarray, path: np.ndarray) -> np.ndarray:
    """The base's work on a torque-free arm (J) from step 0's midpoint to step k's, shape (N,).

    W_k = sum_{j=1..k} Lambda_j[shoulder] . (s_{j+1} - s_{j-1}) / (2 h); W_0 = 0.
    """
    n = q.shape[0] - 1
    lam = constraint_impulses(mech, q, np.zeros((n, N_DOF)))
    ds = (path[2:] - path[:-2]) / (2.0 * mech.h)
    increments = np.einsum("ij,ij->i", lam[:, SHOULDER_ROWS], ds)
    return np.concatenate([[0.0], np.cumsum(increments)])


@dataclass(frozen=True, eq=False)
class MovingBaseChecks:
    """What :func:`run_moving_base_checks` computed.

    Attributes
    ----------
    series
        The energy balance on a swaying base, one row per step: ``t`` (s, the step's midpoint),
        ``E`` (J), ``E_change`` (E - E_0), ``base_work`` (W), ``balance_error`` (E - E_0 - W),
        and the same run's torque-free fixed-shoulder energy change ``E_change_fixed`` (J).
    summary
        JSON-able numbers for ``moving_base.json`` (keys documented in :func:`run_moving_base_checks`).
    """

    series: pd.DataFrame
    summary: dict[str, Any]


def _exact_case(
    fixed: Mechanics,
    moving: Mechanics,
    q_fixed: np.ndarray,
    tau_fixed: np.ndarray,
    p0_fixed: np.ndarray,
    path: np.ndarray,
    base_v0: np.ndarray,
    tol: float,
) -> dict[str, float]:
    """Compare a fixed-shoulder run with the same relative motion on the base ``path``."""
    shift = path - fixed.shoulder_point
    q_moving = translate(q_fixed, shift)
    p0_moving = p0_fixed + moving.rest_momentum(base_v0)
    tau_id_fixed = inverse_dynamics(fixed, q_fixed, p0_fixed)
    tau_id_moving = inverse_dynamics(moving, q_moving, p0_moving)
    scale = float(np.abs(tau_id_fixed).max())
    # forward: the fixed run's torques on the moving base; its relative motion is the fixed one's
    sim = _simulate_with_momentum(moving, q_moving[0], tau_fixed, p0_moving, path, tol)
    rel = translate(sim, -shift)
    return {
        "max_torque_difference_Nm": float(np.abs(tau_id_moving - tau_id_fixed).max()),
        "max_torque_Nm": scale,
        "relative_torque_difference": float(np.abs(tau_id_moving - tau_id_fixed).max() / scale),
        "max_torque_error_fixed_Nm": float(np.abs(tau_id_fixed - tau_fixed).max()),
        "forward_max_pose_difference": float(np.abs(rel - q_fixed).max()),
        "max_constraint_violation": float(
            np.abs(np.asarray(moving.constraints.map(len(sim))(sim.T, path.T))).max()
        ),
    }


def _simulate_with_momentum(
    mech: Mechanics, q0: np.ndarray, taus: np.ndarray, p0: np.ndarray, path: np.ndarray, tol: float
) -> np.ndarray:
    """:func:`~armocap.mechanics.simulate.simulate` from the start momentum p0 (v0 = M^-1 p0)."""
    return simulate(mech, q0, taus, v0=p0 / mech.mass_diagonal, shoulder=path, tol=tol).q


def run_moving_base_checks(
    model: ArmModel,
    *,
    seed: int = 0,
    h: float = 0.01,
    duration: float = 0.5,
    base_velocity: tuple[float, float, float] = (0.3, -0.2, 0.4),
    base_acceleration: tuple[float, float, float] = (1.5, -2.0, 1.0),
    sway_amplitude: float = 0.05,
    sway_frequency: float = 1.0,
    velocity_scale: float = 1.0,
    tol: float = 1e-13,
) -> MovingBaseChecks:
    """The exact checks of the moving base and its energy balance on ``model``'s arm.

    Parameters
    ----------
    model
        The arm (its shoulder mode is ignored: both a fixed and a moving copy are built, the
        fixed shoulder at ``model.shoulder_point``); its gravity is used.
    seed, velocity_scale
        The random initial joint rates ``P(q0) nu``, ``nu ~ N(0, velocity_scale^2)`` (rad/s).
    h, duration
        Time step and length (s) of the runs; the torque is the smooth test torque of
        :func:`~armocap.mechanics.verification.smooth_torque` sampled at the interval midpoints.
    base_velocity
        v (m/s) of the Galilean case.
    base_acceleration
        a (m/s^2) of the equivalence case.
    sway_amplitude, sway_frequency
        The energy balance's base path s(t) = X_s + A sin(2 pi f t) (1, 1, 1) / sqrt(3), with a
        torque-free arm under gravity, at h and at h / 2.
    tol
        Newton tolerance of the simulations (N m s).

    Returns
    -------
    MovingBaseChecks
        ``summary`` keys: ``h``, ``duration``, ``seed``, ``galilean`` and ``equivalence`` (each:
        ``max_torque_difference_Nm`` between the moving and the fixed inverse dynamics,
        ``max_torque_Nm``, ``relative_torque_difference``, ``max_torque_error_fixed_Nm`` (the
        fixed run's inverse dynamics against its applied torques: the Newton tolerance's
        share), ``forward_max_pose_difference`` (the moving run's relative motion against the
        fixed run's, mixed units m and 1), ``max_constraint_violation``, and the base's
        ``base_velocity_m_s`` or ``base_acceleration_m_s2``), ``energy_balance`` (``amplitude_m``,
        ``frequency_hz``, ``max_base_work_J``, ``max_balance_error_J`` at h and
        ``max_balance_error_half_h_J`` at h/2, ``observed_order``, ``max_energy_error_fixed_J``:
        the same start's torque-free energy range on a fixed shoulder, for comparison), and
        ``passed`` (per check: the exact torques (N m) and forward runs within
        :data:`EXACT_TOLERANCE`, the constraints within 1e-12, the balance error's order 2 within
        0.3), ``all_passed`` and ``casadi_version``.
    """
    from armocap.mechanics.verification import smooth_torque

    fixed_model = dataclasses.replace(model, shoulder_mode="fixed", shoulder_source="")
    moving_model = dataclasses.replace(model, shoulder_mode="moving", shoulder_source="checks")
    fixed = build_mechanics(fixed_model, h)
    moving = build_mechanics(moving_model, h)
    n = int(round(duration / h))
    t = h * np.arange(n + 1)
    taus = smooth_torque(h * (np.arange(n) + 0.5))
    q0 = model.q0
    v0 = random_velocity(fixed, q0, np.random.default_rng(seed), velocity_scale)
    p0 = fixed.mass_diagonal * v0
    xs = fixed.shoulder_point

    # Galilean invariance: s_k = X_s + v t_k; at rest relative to the base, p_0 gains M v
    vel = np.asarray(base_velocity, dtype=float)
    q_fixed = simulate(fixed, q0, taus, v0=v0, tol=tol).q
    galilean = _exact_case(fixed, moving, q_fixed, taus, p0, xs + np.outer(t, vel), vel, tol)
    galilean["base_velocity_m_s"] = vel.tolist()

    # equivalence principle: s_k = X_s + a t_k^2 / 2 against a fixed shoulder under g - a
    acc = np.asarray(base_acceleration, dtype=float)
    g_minus_a = dataclasses.replace(fixed_model, gravity=np.asarray(model.gravity, dtype=float) - acc)
    fixed_ga = build_mechanics(g_minus_a, h)
    q_fixed_ga = simulate(fixed_ga, q0, taus, v0=v0, tol=tol).q
    path_a = xs + 0.5 * np.outer(t**2, acc)
    equivalence = _exact_case(fixed_ga, moving, q_fixed_ga, taus, p0, path_a, np.zeros(3), tol)
    equivalence["base_acceleration_m_s2"] = acc.tolist()

    # energy balance: a torque-free arm under gravity on a swaying base, at h and h/2
    direction = np.ones(3) / np.sqrt(3.0)

    def balance(step: float) -> tuple[pd.DataFrame, float]:
        mf = build_mechanics(fixed_model, step)
        mm = build_mechanics(moving_model, step)
        m = int(round(duration / step))
        tt = step * np.arange(m + 1)
        omega = 2.0 * np.pi * sway_frequency
        path = xs + sway_amplitude * np.outer(np.sin(omega * tt), direction)
        v_base = sway_amplitude * omega * direction  # ds/dt at t = 0
        zeros = np.zeros((m, N_DOF))
        p0_m = p0 + mm.rest_momentum(v_base)
        q = _simulate_with_momentum(mm, q0, zeros, p0_m, path, tol)
        e = np.asarray(mm.energy.map(m)(q[:-1].T, q[1:].T)[2]).ravel()
        work = base_work(mm, q, path)
        q_f = simulate(mf, q0, zeros, v0=v0, tol=tol).q
        e_f = np.asarray(mf.energy.map(m)(q_f[:-1].T, q_f[1:].T)[2]).ravel()
        frame = pd.DataFrame(
            {
                "t": tt[:-1] + 0.5 * step,
                "E": e,
                "E_change": e - e[0],
                "base_work": work,
                "balance_error": e - e[0] - work,
                "E_change_fixed": e_f - e_f[0],
            }
        )
        return frame, float(np.abs(frame["balance_error"]).max())

    series, err_h = balance(h)
    _, err_half = balance(0.5 * h)
    energy = {
        "amplitude_m": sway_amplitude,
        "frequency_hz": sway_frequency,
        "direction": direction.tolist(),
        "max_base_work_J": float(np.abs(series["base_work"]).max()),
        "max_balance_error_J": err_h,
        "max_balance_error_half_h_J": err_half,
        "observed_order": float(np.log2(err_h / err_half)) if err_half > 0 else float("inf"),
        "max_energy_error_fixed_J": float(np.abs(series["E_change_fixed"]).max()),
    }
    exact = [galilean, equivalence]
    passed = {
        "exact_torques": all(c["max_torque_difference_Nm"] <= EXACT_TOLERANCE for c in exact),
        "exact_forward": all(c["forward_max_pose_difference"] <= EXACT_TOLERANCE for c in exact),
        "constraints": all(c["max_constraint_violation"] <= 1e-12 for c in exact),
        "energy_balance_order_2": bool(abs(energy["observed_order"] - 2.0) <= 0.3),
    }
    summary: dict[str, Any] = {
        "h": h,
        "duration": duration,
        "seed": seed,
        "newton_tol": tol,
        "exact_tolerance": EXACT_TOLERANCE,
        "galilean": galilean,
        "equivalence": equivalence,
        "energy_balance": energy,
        "passed": passed,
        "all_passed": all(passed.values()),
        "casadi_version": ca.__version__,
    }
    return MovingBaseChecks(series=series, summary=summary)
