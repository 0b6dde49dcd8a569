"""Initial guesses for the optimal control problems (paper section 4.1), NUMERIC only.

From the inverse-kinematics poses at the included measurement nodes k = 0, n, 2n, ...:

``constant``
    each included pose held until the next included node (piecewise constant);
``linear``
    the redundant coordinates interpolated linearly between included nodes, held after the last.

Interpolated (and jumping) redundant coordinates violate the constraints g(q) = 0, so the guess is
projected onto the constraint manifold by a chained least squares in u: starting from the
personalised pose q_0, for k = 0..N-1

    u_{k+1} = argmin_u || F_d(u, q_k) - qbar_{k+1} ||^2,     q_{k+1} = F_d(u_{k+1}, q_k),

(Gauss-Newton with the exact Jacobian dF_d/du), so every q_k of the guess is admissible by
construction and u is consistent with the lifted recursion.  At n = 1 both guesses are the IK
poses themselves.  Torques are zero.

The bound.  The NLP bounds every rotation parameter, |u_i| <= ``ocp.u_bound``; a guess outside
it is moved by the solver before the first iteration (IPOPT pushes it into the box), so the
solve would not start from the guess it names.  The constant guess jumps at every included node
(on the shipped trial up to |u| = 0.40 at n = 12 against the bound 0.25), so with a bound a
step whose least squares leaves the box is clipped to it, |u_i| <= u_bound componentwise, and
the chain goes on from the pose the clipped step reaches: the following targets are still
ahead, so the next steps' least squares take up the rest and the guess catches up as fast as
the bound allows.  Clipping rather than the least squares in the box: u holds one joint's
increment per component (the shoulder's three, then the elbow's and the wrist's relative to
the segment above), so a clipped step moves every joint as far towards its own target as the
bound allows, whereas the least squares in the box, which measures the distance in the
absolute director coordinates, turns the joints that are not at the bound past their own
targets to make up for those that are; on the shipped trial that guess violated eq. 5 more
(up to 13 times epsilon against 4 at n = 13) and IPOPT needed more iterations, two
``feasible`` solves stopping at its acceptable level (docs/method.md#initial-guesses).  Steps whose least squares stays within the box are kept
unchanged (bit for bit), so a guess that never meets the bound (on the shipped trial the
linear guess at n >= 2) is the unbounded one.  Torques start at zero, inside any
``ocp.tau_bound``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from armocap.mechanics.dnsm import Mechanics
from armocap.model.arm import N_DOF, N_Q
from armocap.names import INITS


def included_nodes(n_steps: int, rate: int, node_offset: int = 0) -> np.ndarray:
    """Nodes k = 0, n, 2n, ... <= N that enter eq. 5 at measurement rate n (every n-th sample).

    ``node_offset``: the trial's node of a horizon's node 0 (a window of a windowed horizon,
    docs/method.md#windowed-horizons): the local nodes whose trial node is a multiple of n, so
    that every window keeps the trial's phase."""
    if rate < 1:
        raise ValueError(f"the rate n must be at least 1, got {rate}")
    return np.arange((-int(node_offset)) % rate, n_steps + 1, rate)


def target_poses(ik_q: np.ndarray, nodes: np.ndarray, init: str) -> np.ndarray:
    """The unprojected guess qbar_k for k = 0..N from the IK poses ik_q (N+1, 36) at ``nodes``."""
    n_nodes = ik_q.shape[0]
    k = np.arange(n_nodes)
    if init == "constant":
        last = nodes[np.searchsorted(nodes, k, side="right") - 1]
        return ik_q[last].copy()
    if init == "linear":
        out = np.empty_like(ik_q)
        for i in range(N_Q):
            out[:, i] = np.interp(k, nodes, ik_q[nodes, i])  # held beyond the last node
        return out
    raise ValueError(f"unknown initial guess {init!r}; one of {INITS}")


@dataclass(frozen=True, eq=False)
class Guess:
    """An admissible initial guess: q (N+1, 36), u (N, 7) with q_{k+1} = F_d(u_{k+1}, q_k), tau (N, 7)."""

    q: np.ndarray
    u: np.ndarray
    tau: np.ndarray
    projection_error: np.ndarray  # ||q_k - qbar_k|| after projection, (N+1,)
    max_abs_u_unbounded: float  # max |u| the projection would have had without the u bound


def project_chain(
    mech: Mechanics,
    q0: np.ndarray,
    targets: np.ndarray,
    *,
    u_bound: float | None,
    shoulder: np.ndarray | None = None,
    tol: float = 1e-12,
    max_iter: int = 30,
) -> tuple[np.ndarray, np.ndarray]:
    """Chained least squares in u onto ``targets`` (N+1, 36); returns q (N+1, 36), u (N, 7).

    With ``u_bound`` (not None) a step whose least squares leaves the box |u_i| <= u_bound is
    clipped to it and the chain goes on from there (module docstring); a step inside the box is
    kept exactly.  ``shoulder``: the prescribed shoulder centre per node (N+1, 3) of a moving
    shoulder (q_{k+1} = F_d(u_{k+1}, q_k; s_k, s_{k+1})), None for a fixed one.
    """
    f = mech.reparametrise_jacobian
    n = targets.shape[0] - 1
    path = mech.shoulder_path(shoulder, n + 1)
    q = np.empty_like(targets)
    u = np.zeros((n, N_DOF))
    q[0] = q0
    for k in range(n):
        uk = np.zeros(N_DOF)
        for _ in range(max_iter):
            qn, jac = f(uk, q[k], path[k], path[k + 1])
            r = np.asarray(qn).ravel() - targets[k + 1]
            j = np.asarray(jac)
            step = np.linalg.lstsq(j, -r, rcond=None)[0]
            uk = uk + step
            if np.max(np.abs(step)) < tol:
                break
        if u_bound is not None and np.max(np.abs(uk)) > u_bound:
            uk = np.clip(uk, -u_bound, u_bound)  # the next steps catch up
        u[k] = uk
        q[k + 1] = np.asarray(mech.reparametrise(uk, q[k], path[k], path[k + 1])).ravel()
    return q, u


def projected_guess(
    mech: Mechanics,
    q0: np.ndarray,
    targets: np.ndarray,
    *,
    u_bound: float | None,
    shoulder: np.ndarray | None = None,
) -> Guess:
    """The admissible guess for the NLP with the bound ``u_bound`` from ``targets`` (N+1, 36),
    on the shoulder path ``shoulder`` (N+1, 3; None for a fixed shoulder).

    The unbounded projection first (its max |u| is recorded); only if it leaves the box is the
    chain projected again with the bound, so a guess within the bound is the unbounded one.
    """
    q0 = np.asarray(q0, dtype=float)
    q, u = project_chain(mech, q0, targets, u_bound=None, shoulder=shoulder)
    unbounded = float(np.abs(u).max()) if u.size else 0.0
    if u_bound is not None and unbounded > u_bound:
        q, u = project_chain(mech, q0, targets, u_bound=u_bound, shoulder=shoulder)
    return Guess(
        q=q,
        u=u,
        tau=np.zeros((targets.shape[0] - 1, N_DOF)),
        projection_error=np.linalg.norm(q - targets, axis=1),
        max_abs_u_unbounded=unbounded,
    )


def initial_guess(
    mech: Mechanics,
    q0: np.ndarray,
    ik_q: np.ndarray,
    rate: int,
    init: str,
    *,
    u_bound: float | None,
    shoulder: np.ndarray | None = None,
    node_offset: int = 0,
) -> Guess:
    """The ``init`` guess at measurement rate n = ``rate`` from the IK poses (N+1, 36), within
    the NLP's bound |u_i| <= ``u_bound`` (``ocp.u_bound``; None for none), on the shoulder path
    ``shoulder`` (N+1, 3; None for a fixed shoulder): the same s as the IK poses'.
    ``node_offset``: a window's first node in the trial (:func:`included_nodes`); the window's
    start pose anchors the guess whether or not its node is included."""
    nodes = included_nodes(ik_q.shape[0] - 1, rate, node_offset)
    if nodes[0] != 0:
        nodes = np.concatenate([[0], nodes])
    targets = target_poses(ik_q, nodes, init)
    targets[0] = q0  # the start pose is the personalised one (eq. 3)
    return projected_guess(mech, q0, targets, u_bound=u_bound, shoulder=shoulder)


def constraint_violation(mech: Mechanics, q: np.ndarray, shoulder: np.ndarray | None = None) -> np.ndarray:
    """max |g(q_k)| per node for q (n, 36) on the shoulder path ``shoulder`` (n, 3; None: fixed)."""
    path = mech.shoulder_path(shoulder, q.shape[0])
    g = np.asarray(mech.constraints.map(q.shape[0])(ca.DM(q.T), ca.DM(path.T)))
    return np.abs(g).max(axis=0)
