"""Forward simulation with the discrete null space method: NUMERIC solving only.

At every node the reduced forced discrete Euler-Lagrange equations (paper eq. 2) are solved for
the increment u_{k+1} by Newton's method, with the exact Jacobian from CasADi
(:attr:`armocap.mechanics.dnsm.Mechanics.del_step`), and q_{k+1} = F_d(u_{k+1}, q_k).  The first step
solves the discrete Legendre transform P^T(q_0) [p_0 + D1 L_d(q_0, q_1) + h/2 B^T(q_0) tau_0] = 0
for q_1 (second order); at rest p_0 = 0.

Convergence test: the max-norm of the 7 reduced residuals (N m s; generalised momenta) is at most
``tol``.  A step that does not reach it within ``max_iter`` Newton iterations raises
:class:`~armocap.errors.ArmocapError` naming the step.  The residual's round-off floor grows like
1/h (it holds differences of q divided by h): about 1e-14 at h = 0.01 and 4e-13 at h = 1.6e-4 s
for the test arm, so tolerances below about 1e-11 need h >= 1e-3.  Torques are interval values:
to sample a continuous torque keep tau_k = tau(t_k + h/2) (sampling at t_k is first order).
Under gravity the passive arm whips its light hand at up to about 100 rad/s; at h = 0.01 such a
swing can outrun the step (the solution branch of eq. 2 ends and Newton fails).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from armocap.errors import ArmocapError
from armocap.mechanics.dnsm import Mechanics
from armocap.model.arm import N_DOF, N_Q

__all__ = ["SimResult", "forward_step", "random_admissible_configuration", "random_velocity", "simulate"]


@dataclass(frozen=True, eq=False)
class SimResult:
    """A simulated trajectory.

    Attributes
    ----------
    t
        Node times (s), shape (N + 1,), starting at 0.
    q
        Configurations q_0..q_N, shape (N + 1, 36).
    u
        Increments u_1..u_N with q_{k+1} = F_d(u_{k+1}, q_k), shape (N, 7).
    iterations
        Newton iterations of each step (step 0 is the start condition), shape (N,).
    residuals
        Max-norm of the reduced residual at the accepted u of each step (N m s), shape (N,).
    status
        ``"converged"`` (a failure raises instead).
    tol
        The residual tolerance used (N m s).
    """

    t: np.ndarray
    q: np.ndarray
    u: np.ndarray
    iterations: np.ndarray
    residuals: np.ndarray
    status: str
    tol: float


class _StepEvaluator:
    """Low-overhead evaluation of a Newton Function ``(u, *fixed) -> (r, dr_du, q_next)``.

    CasADi's FunctionBuffer reads and writes numpy arrays in place; converting numpy arrays to DM
    on every call would cost several times the evaluation itself.
    """

    def __init__(self, fun: ca.Function) -> None:
        if not all(fun.sparsity_out(i).is_dense() for i in range(fun.n_out())):
            raise ArmocapError(f"{fun.name()}: the Newton Function must have dense outputs")
        self.args = [np.zeros(fun.nnz_in(i)) for i in range(fun.n_in())]
        self.res = [np.zeros(fun.nnz_out(i)) for i in range(fun.n_out())]
        self._buffer, self._eval = fun.buffer()
        for i, a in enumerate(self.args):
            self._buffer.set_arg(i, memoryview(a))
        for i, r in enumerate(self.res):
            self._buffer.set_res(i, memoryview(r))
        self._n_u = self.args[0].size

    def set_fixed(self, values: list[np.ndarray]) -> None:
        """Copy the inputs after u (they stay fixed during one Newton solve)."""
        for a, v in zip(self.args[1:], values):
            a[:] = np.asarray(v, dtype=float).ravel()

    def __call__(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(r (7,), dr_du (7, 7), q_next (36,)) at u; the arrays are overwritten by the next call."""
        self.args[0][:] = u
        self._eval()
        n = self._n_u
        # CasADi stores the dense Jacobian column by column: the C-order reshape is its transpose
        return self.res[0], self.res[1].reshape(n, n).T, self.res[2]


def _newton(
    step: _StepEvaluator, u0: np.ndarray, fixed: list[np.ndarray], tol: float, max_iter: int, k: int
) -> tuple[np.ndarray, np.ndarray, int, float]:
    """Solve r(u) = 0 by Newton's method; return (u, q_next, iterations, max-norm of r)."""
    step.set_fixed(fixed)
    u = np.array(u0, dtype=float)
    rn = float("nan")
    for it in range(max_iter + 1):
        r, jac, q_next = step(u)
        rn = float(np.max(np.abs(r)))
        if not np.isfinite(rn):
            break
        if rn <= tol:
            return u, q_next.copy(), it, rn
        if it == max_iter:
            break
        try:
            u = u - np.linalg.solve(jac, r)
        except np.linalg.LinAlgError as exc:
            raise ArmocapError(f"simulation step {k}: singular Newton matrix ({exc})") from exc
    raise ArmocapError(
        f"simulation step {k} (solving for q_{k + 1}): Newton's method did not reach the residual "
        f"tolerance {tol:g} within {max_iter} iterations (last max-norm {rn:.3g}); reduce the time "
        "step or the torques, or relax tol"
    )


def forward_step(
    mech: Mechanics,
    q_prev: np.ndarray,
    q: np.ndarray,
    tau_prev: np.ndarray,
    tau: np.ndarray,
    u_guess: np.ndarray,
    *,
    shoulder: tuple[np.ndarray, np.ndarray] | None = None,
    k: int = 1,
    tol: float = 1e-12,
    max_iter: int = 20,
) -> tuple[np.ndarray, np.ndarray, int, float]:
    """Solve eq. 2 at one node k >= 1 for u_{k+1} and q_{k+1} = F_d(u_{k+1}, q_k).

    Parameters
    ----------
    mech
        The model's one-step Functions.
    q_prev, q
        q_{k-1}, q_k, shape (36,).
    tau_prev, tau
        tau_{k-1}, tau_k (N m), shape (7,).
    u_guess
        Newton's starting point, shape (7,) (e.g. u_k).
    shoulder
        The shoulder centre at nodes k and k + 1 (m), each shape (3,); needed for a moving
        shoulder, None for a fixed one.
    k
        The node's index, for the error message only.
    tol, max_iter
        As in :func:`simulate`.

    Returns
    -------
    tuple
        ``(u_next (7,), q_next (36,), iterations, residual max-norm (N m s))``.
    """
    s, s_next = mech.shoulder_path(None, 2) if shoulder is None else shoulder
    fixed = [q_prev, q, tau_prev, tau, s, s_next]
    return _newton(_StepEvaluator(mech.del_step), u_guess, fixed, tol, max_iter, k)


def simulate(
    mech: Mechanics,
    q0: np.ndarray,
    taus: np.ndarray,
    *,
    v0: np.ndarray | None = None,
    shoulder: np.ndarray | None = None,
    tol: float = 1e-12,
    max_iter: int = 20,
) -> SimResult:
    """Simulate N steps of the forced discrete null space method.

    Parameters
    ----------
    mech
        The model's one-step Functions (time step ``mech.h``).
    q0
        Admissible initial configuration, shape (36,).
    taus
        Joint torques tau_0..tau_{N-1} (N m), constant on [t_k, t_{k+1}], shape (N, 7).
    v0
        Initial velocity (m/s and 1/s per director component), shape (36,); tangent to the
        constraints (e.g. ``P(q0) nu``).  ``None``: start at rest.  The start solves the discrete
        Legendre transform with p_0 = M v_0.  On a moving shoulder v_0 is the velocity in the
        lab (at rest relative to the shoulder: the base velocity on every centre of mass, see
        :meth:`~armocap.mechanics.dnsm.Mechanics.rest_momentum`).
    shoulder
        The prescribed shoulder centre s(t_k) (m), shape (N + 1, 3), for a moving shoulder
        (docs/method.md#moving-shoulder); None for a fixed one.  s_0 must be q0's shoulder point.
    tol
        Tolerance on the max-norm of the reduced residual (N m s).  The angular momentum drifts by
        up to about tol per step, so use 1e-13 at h = 0.01 to conserve it to round-off.
    max_iter
        Newton iterations allowed per step.

    Returns
    -------
    SimResult

    Raises
    ------
    ArmocapError
        If a step does not converge (the message names the step) or the inputs have wrong shapes.
    """
    q0 = np.asarray(q0, dtype=float).ravel()
    taus = np.asarray(taus, dtype=float)
    if q0.shape != (N_Q,):
        raise ArmocapError(f"q0 must have shape ({N_Q},), got {q0.shape}")
    if taus.ndim != 2 or taus.shape[1] != N_DOF or taus.shape[0] < 1:
        raise ArmocapError(f"taus must have shape (N, {N_DOF}) with N >= 1, got {taus.shape}")
    n = taus.shape[0]
    h = mech.h
    q = np.empty((n + 1, N_Q))
    u = np.empty((n, N_DOF))
    iters = np.empty(n, dtype=int)
    res = np.empty(n)
    q[0] = q0
    path = mech.shoulder_path(shoulder, n + 1)

    if v0 is None:
        p0 = np.zeros(N_Q)
        guess = np.zeros(N_DOF)
    else:
        v0 = np.asarray(v0, dtype=float).ravel()
        if v0.shape != (N_Q,):
            raise ArmocapError(f"v0 must have shape ({N_Q},), got {v0.shape}")
        p0 = mech.mass_diagonal * v0
        nu0 = np.linalg.lstsq(np.asarray(mech.null_space(q0)), v0, rcond=None)[0]
        guess = h * nu0  # first-order start, only the Newton guess
    start = _StepEvaluator(mech.start_step)
    u[0], q[1], iters[0], res[0] = _newton(
        start, guess, [q0, taus[0], p0, path[0], path[1]], tol, max_iter, 0
    )

    step = _StepEvaluator(mech.del_step)
    for k in range(1, n):
        # eq. 2 at node k for u_{k+1}; guess: the previous increment
        u[k], q[k + 1], iters[k], res[k] = _newton(
            step, u[k - 1], [q[k - 1], q[k], taus[k - 1], taus[k], path[k], path[k + 1]], tol, max_iter, k
        )
    return SimResult(
        t=h * np.arange(n + 1), q=q, u=u, iterations=iters, residuals=res, status="converged", tol=tol
    )


def random_admissible_configuration(
    mech: Mechanics, rng: np.random.Generator, scale: float = 0.5
) -> np.ndarray:
    """An admissible configuration F_d(u, q0) with u uniform in [-scale, scale]^7.

    Parameters
    ----------
    mech
        The model's Functions; ``mech.model.q0`` is the reference pose.
    rng
        Random generator.
    scale
        Bound on each Cayley parameter (about rad for small values).

    Returns
    -------
    numpy.ndarray
        Shape (36,).
    """
    u = rng.uniform(-scale, scale, N_DOF)
    xs = mech.shoulder_point
    return np.asarray(mech.reparametrise(u, mech.model.q0, xs, xs)).ravel()


def random_velocity(
    mech: Mechanics, q: np.ndarray, rng: np.random.Generator, scale: float = 1.0
) -> np.ndarray:
    """An admissible velocity P(q) nu with nu ~ normal(0, scale^2) per component.

    Parameters
    ----------
    mech
        The model's Functions.
    q
        Admissible configuration, shape (36,).
    rng
        Random generator.
    scale
        Standard deviation of the 7 independent rates (rad/s).

    Returns
    -------
    numpy.ndarray
        Velocity, shape (36,), with G(q) v = 0.
    """
    nu = scale * rng.standard_normal(N_DOF)
    return np.asarray(mech.null_space(np.asarray(q, dtype=float))).dot(nu).ravel()
