"""Inverse kinematics: the admissible pose per measured frame, NUMERIC solving only.

Per frame i, the 7 rotation increments u of the nodal reparametrisation minimise the weighted
marker residual (the per-frame part of the marker fit, paper section 3.2.1)

    min_u  sum_j w_j || C_j F_d(u, q_{i-1}) - mbar_{i,j} ||^2,        q_i = F_d(u*, q_{i-1}),

so every pose is admissible by construction (g(q_i) = 0), warm-started from the previous frame's
pose (u = 0; frame 0 starts from ``q_start``).  With a moving shoulder (docs/method.md#moving-shoulder)
F_d also carries the base from s_{i-1} to s_i, so frame i's pose has its shoulder at s_i.  A missing marker (any NaN coordinate) gets zero
weight in that frame; the rule ``ik`` passes gap-filled samples as missing too, unless
``cleaning.fit_filled`` counts them (:func:`armocap.io.tables.measured_marker_array`).  Solver: Levenberg-Marquardt (Gauss-Newton with an adaptive damping
``lambda * max(diag(J^T J)) I``), with the exact Jacobian C dF_d/du from CasADi.  Degrees of
freedom that no present marker observes receive no step (the gradient has no component along
them), so they keep the previous frame's values.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from armocap.errors import ArmocapError
from armocap.mechanics.dnsm import Mechanics, build_mechanics
from armocap.model.arm import N_DOF, N_Q, ArmModel

__all__ = ["IKResult", "place_in_frame", "solve_ik"]


@dataclass(frozen=True, eq=False)
class IKResult:
    """Poses per frame.

    Attributes
    ----------
    q
        Admissible configurations, shape (n, 36).
    u
        Increments with q[i] = F_d(u[i], q[i-1]) (q[-1] := q_start), shape (n, 7).
    residuals
        Euclidean distance model marker - measured marker (m), shape (n, n_markers); NaN where
        the marker is missing.
    iterations
        Jacobian evaluations per frame, shape (n,).
    converged
        Whether the frame met the step tolerance within ``max_iter``, shape (n,).
    cost
        Weighted sum of squared residuals per frame (m^2), shape (n,).
    """

    q: np.ndarray
    u: np.ndarray
    residuals: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray
    cost: np.ndarray


def _frame_targets(frame: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(present (n_markers,), sqrt-weights per coordinate (3 n,), target with zeros for gaps (3 n,))."""
    present = np.all(np.isfinite(frame), axis=1)
    sw = np.repeat(np.sqrt(np.where(present, weights, 0.0)), 3)
    target = np.where(present[:, None], frame, 0.0).ravel()
    return present, sw, target


def _solve_frame(
    mech: Mechanics,
    q_prev: np.ndarray,
    s: tuple[np.ndarray, np.ndarray],
    sw: np.ndarray,
    target: np.ndarray,
    tol: float,
    max_iter: int,
) -> tuple[np.ndarray, np.ndarray, int, bool, float]:
    """Levenberg-Marquardt on one frame, the shoulder from ``s`` = (previous, this frame's);
    returns (u, q, iterations, converged, cost)."""
    c = mech.marker_matrix
    fun = mech.reparametrise_jacobian

    def evaluate(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        q_dm, dq_dm = fun(u, q_prev, *s)
        q = np.asarray(q_dm).ravel()
        e = sw * (c @ q - target)
        return q, e, sw[:, None] * (c @ np.asarray(dq_dm)), float(e @ e)

    u = np.zeros(N_DOF)
    q, e, jac, cost = evaluate(u)
    lam = 1e-9
    iterations = 1
    while iterations <= max_iter:
        a, grad = jac.T @ jac, jac.T @ e
        scale = max(float(np.max(np.diag(a))), 1e-300)
        accepted = False
        while lam < 1e10:
            du = -np.linalg.solve(a + lam * scale * np.eye(N_DOF), grad)
            if float(np.max(np.abs(du))) <= tol:
                return u, q, iterations, True, cost  # the step vanishes: a minimum
            q_new, e_new, jac_new, cost_new = evaluate(u + du)
            iterations += 1
            if cost_new < cost:
                u, q, e, jac, cost = u + du, q_new, e_new, jac_new, cost_new
                lam = max(lam / 10.0, 1e-12)
                accepted = True
                break
            lam *= 10.0
            if iterations > max_iter:
                break
        if not accepted:
            # no damped step lowers the cost: the minimum to round-off, unless out of budget
            return u, q, iterations, iterations <= max_iter, cost
        if float(np.max(np.abs(du))) <= tol:
            return u, q, iterations, True, cost
    return u, q, iterations, False, cost


def solve_ik(
    mech: Mechanics,
    markers: np.ndarray,
    *,
    q_start: np.ndarray,
    weights: np.ndarray | None = None,
    shoulder: np.ndarray | None = None,
    tol: float = 1e-10,
    max_iter: int = 100,
) -> IKResult:
    """Inverse kinematics of a marker trajectory, frame by frame.

    Parameters
    ----------
    mech
        The model's Functions (``marker_matrix`` and ``reparametrise_jacobian`` are used).
    markers
        Measured marker positions (m), shape (n, n_markers, 3), markers in ``mech.marker_names``
        order; NaN marks a missing marker.
    q_start
        Admissible starting pose of frame 0, shape (36,) (e.g. the personalised model's q0).
    weights
        Marker weights w_j, shape (n_markers,), >= 0; default the model's
        (``mech.marker_weights``: ones for the paper's markers).  A weight of 0 leaves the marker
        out of the fit (its residual is still reported).
    shoulder
        The shoulder centre per frame (m), shape (n, 3), for a moving shoulder
        (docs/method.md#moving-shoulder): frame i's pose has its shoulder point at
        ``shoulder[i]`` (``q_start``'s must be at ``shoulder[0]``).  None for a fixed shoulder.
    tol
        Convergence: the Levenberg-Marquardt step's max-norm in u (rotation parameters, about
        rad) at most ``tol``.
    max_iter
        Jacobian evaluations allowed per frame.

    Returns
    -------
    IKResult

    Raises
    ------
    ArmocapError
        On wrong shapes or negative weights.
    """
    markers = np.asarray(markers, dtype=float)
    n_mark = len(mech.marker_names)
    if markers.ndim != 3 or markers.shape[1:] != (n_mark, 3):
        raise ArmocapError(f"markers must have shape (n, {n_mark}, 3), got {markers.shape}", field="markers")
    q_prev = np.asarray(q_start, dtype=float).ravel()
    if q_prev.shape != (N_Q,):
        raise ArmocapError(f"q_start must have shape ({N_Q},), got {q_prev.shape}", field="q_start")
    w = np.asarray(mech.marker_weights if weights is None else weights, dtype=float).ravel()
    if w.shape != (n_mark,) or np.any(w < 0) or not np.all(np.isfinite(w)):
        raise ArmocapError(f"weights must be {n_mark} finite numbers >= 0, got {w}", field="weights")

    n = markers.shape[0]
    path = mech.shoulder_path(shoulder, n)
    q_out, u_out = np.empty((n, N_Q)), np.empty((n, N_DOF))
    res = np.full((n, n_mark), np.nan)
    iters, conv, cost = np.empty(n, dtype=int), np.empty(n, dtype=bool), np.empty(n)
    for i in range(n):
        present, sw, target = _frame_targets(markers[i], w)
        u_out[i], q_out[i], iters[i], conv[i], cost[i] = _solve_frame(
            mech, q_prev, (path[max(i - 1, 0)], path[i]), sw, target, tol, max_iter
        )
        model_markers = (mech.marker_matrix @ q_out[i]).reshape(n_mark, 3)
        dist = np.linalg.norm(model_markers - np.where(present[:, None], markers[i], 0.0), axis=1)
        res[i, present] = dist[present]
        q_prev = q_out[i]
    return IKResult(q=q_out, u=u_out, residuals=res, iterations=iters, converged=conv, cost=cost)


def place_in_frame(model: ArmModel, markers: np.ndarray, shoulder: np.ndarray) -> ArmModel:
    """The model (built in another pose, e.g. a static trial's) placed into one measured frame.

    Every body is translated so that the shoulder point is ``shoulder`` (m, (3,)), then the
    rotations are found by inverse kinematics on ``markers`` ((n_markers, 3), m, the model's
    order, NaN where missing), from that pose; the model's geometry (lengths, axes, marker
    sites) is unchanged, only its initial pose q0 and shoulder point move.
    """
    shift = np.asarray(shoulder, dtype=float) - np.asarray(model.shoulder_point, dtype=float)
    moved = []
    for body in model.bodies:
        q0 = np.array(body.q0, dtype=float)
        q0[:3] += shift
        moved.append(dataclasses.replace(body, q0=q0))
    start = dataclasses.replace(model, bodies=tuple(moved), shoulder_point=np.asarray(shoulder, dtype=float))
    mech = build_mechanics(start, 0.01)
    path = np.asarray(shoulder, dtype=float)[None] if mech.moving else None
    result = solve_ik(mech, np.asarray(markers, dtype=float)[None], q_start=start.q0, shoulder=path)
    q = result.q[0]
    placed = tuple(dataclasses.replace(b, q0=q[12 * i : 12 * i + 12]) for i, b in enumerate(start.bodies))
    return dataclasses.replace(start, bodies=placed)  # type: ignore[arg-type]
