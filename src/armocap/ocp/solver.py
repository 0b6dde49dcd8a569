"""Solving the DMOCC problems: settings, epsilon, the solver call, checks and result tables.

NUMERIC code: the NLP comes from :mod:`armocap.ocp.problem`.  Every solve returns a
:class:`SolveResult`; a solve that does not converge, hits its iteration budget (or a wall-time
budget, if ``solver.max_wall_time`` sets one: by default none), raises inside the solver, or
whose solution fails the numerical re-check is recorded with ``status = 'failed'`` and the
solver's own words, never raised.

Epsilon (eq. 5).  The marker fit's residual per node r_k (m^2) at the full rate gives, for rate n
with included nodes I_n and slack delta,

* ``included_residual`` (default): eps_n = (1 + delta) sum_{k in I_n} r_k — the marker fit's own
  residual on the included nodes, so the feasible set always contains the per-frame optimum;
* ``proportional``: eps_n = (1 + delta) (sum_k r_k) |I_n| / (N + 1) — the paper's "reduced
  accordingly"; it can fall below what the included nodes allow (infeasible) or leave much room.

At n = 1 both rules give (1 + delta) times the marker fit's residual sum.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any, Protocol

import casadi as ca
import numpy as np

from armocap.measures import heldout_residual_rms, zigzag_ratio
from armocap.mechanics.dnsm import Mechanics, base_velocity
from armocap.model.arm import N_DOF, N_Q
from armocap.names import EPSILON_RULES, GRID_OBJECTIVES, JOINT_NAMES, MARKER_FIT, SOLVERS
from armocap.ocp.guess import Guess, included_nodes
from armocap.ocp.problem import (
    Problem,
    build_problem,
    constraint_bounds,
    marker_residual_norms,
    marker_residual_sum,
    variable_bounds,
    weighted_squared_residuals,
)

SQP_KEYS: tuple[str, ...] = ("eq5_multiplier_floor", "hessian_shift", "lift_residual_sum")
"""armocap's own keys under ``solver.sqpmethod``; the rest are sqpmethod's options, passed through.
Their defaults, and armocap's defaults of sqpmethod's own options, are in config/schema.yaml."""
IPOPT_SUCCESS = frozenset({"Solve_Succeeded"})
START_CURVATURE = 1.0
"""The curvature of a free start's pi in both solvers' Hessian where no objective term holds the
torques (:func:`start_curvature`)."""
TORQUELESS_OBJECTIVES: tuple[str, ...] = (MARKER_FIT, "feasible")
"""The objectives without a torque term: with a free start their torques are not unique."""


@dataclass(frozen=True)
class OCPSettings:
    """Problem settings shared by every solve of a trial.

    Attributes
    ----------
    epsilon_slack
        delta in eps = (1 + delta) * (marker fit residual); 0 collapses the feasible set.
    epsilon_rule
        ``included_residual`` or ``proportional`` (module docstring).
    u_bound
        Bound on every per-step rotation parameter |u_i| (Cayley parameter; the rotation angle
        of a step is 2 atan(|u|/2)), or None.
    tau_bound
        Bound on every torque component (N m), or None.
    check_tolerance
        Largest |g(q_k)| and |eq. 2| (N m s) a solution may have to count as a success.
    """

    epsilon_slack: float
    epsilon_rule: str
    u_bound: float | None
    tau_bound: float | None
    check_tolerance: float

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> OCPSettings:
        """From the validated ``ocp`` section (every key present: the schema fills the defaults)."""
        return cls(
            epsilon_slack=float(d["epsilon_slack"]),
            epsilon_rule=str(d["epsilon_rule"]),
            u_bound=None if d["u_bound"] is None else float(d["u_bound"]),
            tau_bound=None if d["tau_bound"] is None else float(d["tau_bound"]),
            check_tolerance=float(d["check_tolerance"]),
        )


@dataclass(frozen=True)
class SolverSettings:
    """Which NLP solver, its budget, and its own options (passed through unchanged).

    ``options`` are the solver's native options (IPOPT's names, e.g. ``tol``; sqpmethod's, e.g.
    ``qpsol``); ``max_iter`` and ``max_wall_time`` (s) are the budget of every solve.
    ``max_wall_time`` None (the default) sets no wall-time budget: IPOPT gets no
    ``max_wall_time`` option and sqpmethod no :class:`WallClock`, so the iteration budget alone
    ends a solve and no status depends on the machine.

    sqpmethod also takes armocap's own keys (:data:`SQP_KEYS`), which shape the QPs it solves:

    * ``lift_residual_sum`` (default true): eq. 5 through running sums (see
      :func:`armocap.ocp.problem.build_problem`), so that the QP's Jacobian has no dense row;
    * ``eq5_multiplier_floor`` (default 1): in the SQP's Hessian only, the eq. 5 multiplier is
      taken as at least this.  ``feasible`` has a constant objective and an inactive eq. 5, so
      its Lagrangian Hessian is the constraints' curvature with multipliers near zero: the QP's
      KKT matrix is singular.  The floor gives each step the curvature of the marker residual,
      i.e. the least marker-moving step back to the constraints.  It changes the steps, never
      the optimality conditions, which sqpmethod tests with the true gradients;
    * ``hessian_shift`` (default 1e-8): a multiple of the identity added to that Hessian.  At
      reduced rates the nodes left out of eq. 5 carry no marker curvature and the KKT matrix is
      singular again; the shift makes the step the smallest one there.

    Both act on the hard-constraint problems only: the marker fit's QPs are regular, and its
    reduced Hessian has eigenvalues down to 1e-12 that any shift would turn into a crawl.
    """

    name: str
    max_iter: int
    max_wall_time: float | None
    options: Mapping[str, Any]

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> SolverSettings:
        """From the validated ``solver`` section (or the part of it for the solver ``d['name']``
        alone, which is what a solve job receives): the budget and that solver's options."""
        name = str(d["name"])
        return cls(
            name=name,
            max_iter=int(d["max_iter"]),
            max_wall_time=None if d["max_wall_time"] is None else float(d["max_wall_time"]),
            options=dict(d[name]),
        )

    @property
    def lift_residual_sum(self) -> bool:
        """Whether the problems for this solver are built with eq. 5 lifted into running sums."""
        return self.name == "sqpmethod" and bool(self.options["lift_residual_sum"])

    def casadi_options(self, problem: Problem, *, torques_bounded: bool = False) -> dict[str, Any]:
        """Options for ``casadi.nlpsol``, with the exact structured derivatives of ``problem``
        (``torques_bounded``: ``ocp.tau_bound`` bounds the torques, see :func:`start_curvature`)."""
        if self.name == "ipopt":
            opts: dict[str, Any] = {
                "ipopt.print_level": 0,
                "ipopt.sb": "yes",
                "print_time": False,
                "ipopt.max_iter": self.max_iter,
                "jac_g": problem.jac_g,
                "hess_lag": ipopt_hessian(problem, torques_bounded),
            }
            if self.max_wall_time is not None:
                opts["ipopt.max_wall_time"] = self.max_wall_time
            opts.update({f"ipopt.{k}": v for k, v in self.options.items()})
            return opts
        if self.name == "sqpmethod":
            opts = {
                "print_time": False,
                "print_header": False,
                "print_iteration": False,
                "print_status": False,
                "max_iter": self.max_iter,
                "error_on_fail": False,
            }
            options = dict(self.options)
            own = {k: options.pop(k) for k in SQP_KEYS}
            hard = problem.objective in GRID_OBJECTIVES
            opts["hess_lag"] = sqp_hessian(
                problem,
                float(own["eq5_multiplier_floor"]) if hard else 0.0,
                float(own["hessian_shift"]) if hard else 0.0,
                torques_bounded,
            )
            qp_opts = dict(options.pop("qpsol_options", {}) or {})
            if options["qpsol"] == "qpoases":
                qp_opts.setdefault("printLevel", "none")
            elif options["qpsol"] == "qrqp":
                qp_opts.setdefault("print_iter", False)
                qp_opts.setdefault("print_header", False)
            opts["qpsol_options"] = {"error_on_fail": False, **qp_opts}
            opts.update(options)
            return opts
        raise ValueError(f"unknown solver {self.name!r}; one of {SOLVERS}")


class WallClock(ca.Callback):
    """An nlpsol iteration callback that asks the solver to stop once ``budget`` seconds have passed.

    sqpmethod has no wall-time option; this gives it the same budget as IPOPT's
    ``max_wall_time`` (checked once per SQP iteration).  :meth:`start` arms the clock.  Only
    built when ``solver.max_wall_time`` sets a budget.
    """

    def __init__(self, n_x: int, n_g: int, n_p: int, budget: float) -> None:
        ca.Callback.__init__(self)
        self.sizes = {"x": n_x, "lam_x": n_x, "g": n_g, "lam_g": n_g, "lam_p": n_p, "f": 1}
        self.budget = float(budget)
        self.t0 = time.perf_counter()
        self.stopped = False
        self.construct("wall_clock", {})

    def start(self) -> None:
        self.t0 = time.perf_counter()
        self.stopped = False

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        n = self.sizes.get(ca.nlpsol_out(i), 0)
        return ca.Sparsity.dense(n, 1) if n else ca.Sparsity(0, 0)

    def eval(self, arg):
        self.stopped = time.perf_counter() - self.t0 > self.budget
        return [1 if self.stopped else 0]


def start_curvature(problem: Problem, torques_bounded: bool = False) -> ca.DM | None:
    """The solvers' Hessian term of a free start without a torque term and without torque bounds,
    or None (every other problem).

    With a free start, tau_0 enters eq. 2 at k = 1 only, as tau_0 + tau_1, so an objective
    without torques (:data:`TORQUELESS_OBJECTIVES`) is the same along the zig-zag
    tau_k + (-1)^k c for any c (7): its solutions form a 7-dimensional family, and the KKT
    matrix of every Newton step is singular (IPOPT corrects the inertia with a multiple of the
    identity in every variable, which slows the steps in q; qrqp stops).  The family moves pi,
    eq. 3's rows over h, by c / 2, and it can absorb any change of pi, so a curvature
    :data:`START_CURVATURE` in pi alone makes the KKT matrix regular without changing a step in q
    or u: each step keeps pi where it is, and the solve ends with the guess's pi, the reduced
    start momentum of the guess's first step (its torques are zero).  It changes the steps, never
    the optimality test, which sees the true gradients.

    Not with ``torques_bounded``: bounds that bind pin the zig-zag, pi then follows q_1, and the
    curvature would hold back every step in q_1 (IPOPT took 1000 iterations instead of 29 on a
    trial that starts moving under a bound of 5 N m); IPOPT's barrier keeps the KKT matrix
    regular there.
    """
    lay = problem.layout
    if torques_bounded or not lay.free_start or problem.objective not in TORQUELESS_OBJECTIVES:
        return None
    si = lay.start_index().tolist()
    return ca.DM.triplet(si, si, ca.DM.ones(len(si)) * START_CURVATURE, lay.n_x, lay.n_x)


def ipopt_hessian(problem: Problem, torques_bounded: bool = False) -> ca.Function:
    """The Hessian IPOPT gets: the exact one (``problem.hess_lag`` itself), plus
    :func:`start_curvature` where a free start needs it."""
    extra = start_curvature(problem, torques_bounded)
    if extra is None:
        return problem.hess_lag
    h = problem.hess_lag
    x, p, lam_f, lam_g = (ca.MX.sym(h.name_in(i), h.sparsity_in(i)) for i in range(4))
    return ca.Function(
        "nlp_hess_l",
        [x, p, lam_f, lam_g],
        [h(x, p, lam_f, lam_g) + extra],
        ["x", "p", "lam_f", "lam_g"],
        ["triu_hess_gamma_x_x"],
    )


def sqp_hessian(
    problem: Problem, multiplier_floor: float, shift: float, torques_bounded: bool = False
) -> ca.Function:
    """The Hessian sqpmethod's QPs use: the exact one, with the eq. 5 multiplier floored, plus a shift.

    Both triangles (sqpmethod wants the full matrix).  With ``multiplier_floor`` = 0 and
    ``shift`` = 0 it is the exact Hessian of the Lagrangian (plus :func:`start_curvature` where
    a free start needs it).  Lifted problems carry eq. 5's multiplier mu as running-sum
    multipliers equal to -mu / epsilon at a KKT point; those are floored at -floor / epsilon.
    """
    h = problem.hess_lag
    x, p, lam_f, lam_g = (ca.MX.sym(h.name_in(i), h.sparsity_in(i)) for i in range(4))
    lay = problem.layout
    lam = lam_g
    if problem.objective in GRID_OBJECTIVES and multiplier_floor > 0:
        inv_eps = p[lay.inv_eps_index]  # not the last parameter on a moving shoulder
        if lay.n_sigma:
            rows = lay.g_slice("chain", problem.objective)
            lo, hi = rows.start, rows.stop
            lam = ca.vertcat(lam_g[:lo], ca.fmin(lam_g[rows], -multiplier_floor * inv_eps), lam_g[hi:])
        else:
            row = lay.eq5_row(problem.objective)
            lam = ca.vertcat(lam_g[:row], ca.fmax(lam_g[row], multiplier_floor), lam_g[row + 1 :])
    upper = h(x, p, lam_f, lam)
    extra = start_curvature(problem, torques_bounded)
    if extra is not None:  # diagonal: the strict upper triangle below is unchanged
        upper = upper + extra
    full = upper + ca.triu(upper, False).T
    if shift > 0:
        full = full + shift * ca.MX.eye(lay.n_x)
    return ca.Function(
        "nlp_hess_l", [x, p, lam_f, lam_g], [full], ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"]
    )


def slacked(residual_sum: float, settings: OCPSettings) -> float:
    """eps = (1 + delta) x a marker residual sum (m^2): the one place the slack delta enters."""
    return (1.0 + settings.epsilon_slack) * residual_sum


def full_rate_epsilon(residual_per_node: np.ndarray, settings: OCPSettings) -> float:
    """eps at n = 1: (1 + delta) times the marker fit's residual sum (m^2), under either rule."""
    return slacked(float(np.sum(residual_per_node)), settings)


def epsilon_for(residual_per_node: np.ndarray, nodes: np.ndarray, settings: OCPSettings) -> float:
    """eps_n for the included ``nodes`` from the marker fit's residual per node r_k (m^2)."""
    r = np.asarray(residual_per_node, dtype=float)
    if settings.epsilon_rule == "included_residual":
        base = float(r[nodes].sum())
    elif settings.epsilon_rule == "proportional":
        base = float(r.sum()) * len(nodes) / len(r)
    else:
        raise ValueError(f"unknown epsilon rule {settings.epsilon_rule!r}; one of {EPSILON_RULES}")
    return slacked(base, settings)


def measurement_weights(mbar: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """The measurement mask, shape (N+1, m): 1 where the marker is measured (finite) and the node is
    included, else 0.  ``mbar`` (N+1, m, 3), m; ``nodes``: the included node indices."""
    w = np.zeros(mbar.shape[:2])
    measured = np.isfinite(mbar).all(axis=2)
    w[nodes] = measured[nodes]
    return w


def fit_weights(mech: Mechanics, mbar: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """The weights w_kj of the marker fit and of eq. 5, shape (N+1, m): the measurement mask
    (:func:`measurement_weights`) times each marker's weight ``mech.marker_weights`` (1 for the
    paper's markers), so that S = sum_k sum_j w_kj ||C_j q_k - mbar_kj||^2 (m^2)."""
    return measurement_weights(mbar, nodes) * np.asarray(mech.marker_weights, dtype=float)[None, :]


@dataclass(frozen=True, eq=False)
class SolveResult:
    """One solve: solution, status and checks (all numbers as floats / arrays)."""

    objective_name: str
    init: str
    rate: int
    solver: str
    status: str
    return_status: str
    iterations: int
    objective: float
    epsilon: float
    included_nodes: np.ndarray
    q: np.ndarray  # (N+1, 36)
    u: np.ndarray  # (N, 7)
    tau: np.ndarray  # (N, 7)
    marker_residual_sum: float
    eq5_margin: float
    max_g_violation: float
    max_del_residual: float
    build_s: float
    solve_s: float
    settings: OCPSettings
    solver_settings: SolverSettings
    max_contact_violation: float | None = None  # m, with a task contact: the point's distance from the circle
    start: str = "rest"  # the problem's start: rest (eq. 3 imposed, in max_del_residual) or free
    eq3_residual: np.ndarray | None = None  # (7,) N m s, eq. 3's left-hand side at the solution

    @property
    def max_constraint_violation(self) -> float:
        return max(self.max_g_violation, self.max_del_residual)

    @property
    def max_eq3_residual(self) -> float:
        """max |eq. 3| (N m s): checked at rest; with a free start the reduced start momentum off
        rest that the solve found (not a violation)."""
        return float("nan") if self.eq3_residual is None else float(np.abs(self.eq3_residual).max())


def start_residual(
    mech: Mechanics, q: np.ndarray, tau: np.ndarray, p0: np.ndarray | None = None
) -> np.ndarray:
    """Eq. 3's left-hand side P^T(q_0)[p_0 + D1 L_d(q_0, q_1) + h/2 B^T(q_0) tau_0] (N m s), shape (7,).

    ``p0``: the rest momentum p_rest (36,), zero (at rest on a fixed shoulder) if None.  Zero at
    rest; with a free start P^T(q_0)(p_rest - p_s), p_s the start momentum of the solution: how
    far from rest the window starts, in reduced momentum."""
    p = np.zeros(N_Q) if p0 is None else p0
    return np.asarray(mech.start_residual(q[0], q[1], tau[0], p)).ravel()


def dynamics_residuals(
    mech: Mechanics, q: np.ndarray, tau: np.ndarray, p0: np.ndarray | None = None
) -> np.ndarray:
    """|eq. 3| at node 0 and |eq. 2| at nodes 1..N-1 (N m s), shape (N,): max over components.

    ``p0``: the start momentum (36,), zero (at rest on a fixed shoulder) if None."""
    n = tau.shape[0]
    r0 = start_residual(mech, q, tau, p0)
    rd = np.asarray(mech.del_residual.map(n - 1)(q[: n - 1].T, q[1:n].T, q[2:].T, tau[: n - 1].T, tau[1:].T))
    return np.concatenate([[np.abs(r0).max()], np.abs(rd).max(axis=0)])


@dataclass(frozen=True, eq=False)
class SolutionChecks:
    """The re-check of a solution, the same for every backend and for stitched windows: the
    largest |g(q_k)|, |eq. 2| (N m s) at the nodes checked (with eq. 3 where the start is at
    rest), eq. 3's left-hand side, the marker residual sum S (m^2), eq. 5's margin 1 - S / eps
    (NaN without a bound) and, with a task contact, the point's largest distance from the circle."""

    max_g_violation: float
    max_del_residual: float
    eq3_residual: np.ndarray
    marker_residual_sum: float
    eq5_margin: float
    max_contact_violation: float | None = None

    @classmethod
    def undefined(cls, *, contact: bool) -> SolutionChecks:
        """The checks of a solution that is not finite: every number NaN."""
        nan = float("nan")
        return cls(nan, nan, np.full(N_DOF, np.nan), nan, nan, nan if contact else None)

    def hold(self, tolerance: float, *, eq5: bool) -> bool:
        """Whether the solution passes: |g| and |eq. 2| within ``tolerance``, eq. 5 held (with
        ``eq5``: margin at least -1e-6) and the contact within ``tolerance``."""
        return (
            self.max_g_violation <= tolerance
            and self.max_del_residual <= tolerance
            and (not eq5 or self.eq5_margin >= -1e-6)
            and (self.max_contact_violation is None or self.max_contact_violation <= tolerance)
        )


def check_solution(
    mech: Mechanics,
    q: np.ndarray,
    tau: np.ndarray,
    *,
    path: np.ndarray,
    p0: np.ndarray | None,
    mbar: np.ndarray,
    w: np.ndarray,
    epsilon: float,
    dynamics_nodes: np.ndarray,
    contact: str | None = None,
    circle: Any = None,
) -> SolutionChecks:
    """:class:`SolutionChecks` of q (N+1, 36) and tau (N, 7) on the shoulder path ``path``
    (N+1, 3) with start momentum ``p0``, the markers ``mbar`` and weights ``w`` (N+1, m) of eq. 5
    and its bound ``epsilon`` (inf: none); ``dynamics_nodes`` (N,) bool: the nodes whose
    residual counts, index 0 eq. 3, k eq. 2 at node k; ``contact``: the marker held on
    ``circle`` at nodes 1..N."""
    n = tau.shape[0]
    max_g = float(np.abs(np.asarray(mech.constraints.map(n + 1)(q.T, path.T))).max())
    dyn = dynamics_residuals(mech, q, tau, p0)
    s_sum = marker_residual_sum(mech, q, mbar, w)
    max_contact = None
    if contact is not None:  # the contact point's distance from the circle at nodes 1..N
        point = (q[1:] @ mech.marker_matrix.T).reshape(n, -1, 3)[:, mech.marker_names.index(contact)]
        max_contact = float(circle.distances(point).max())
    return SolutionChecks(
        max_g_violation=max_g,
        max_del_residual=float(dyn[dynamics_nodes].max()),
        eq3_residual=start_residual(mech, q, tau, p0),
        marker_residual_sum=s_sum,
        eq5_margin=1.0 - s_sum / epsilon if np.isfinite(epsilon) else float("nan"),
        max_contact_violation=max_contact,
    )


M_TRIM_THRESHOLD, M_MMAP_MAX = -1, -4
"""glibc's mallopt parameters (malloc.h)."""

_FREED_MEMORY_KEPT: bool | None = None


def keep_freed_memory() -> bool:
    """Let glibc's allocator keep the memory a process frees instead of handing it back to the
    system (``mallopt``: no ``mmap`` for large blocks, no trimming of the heap); True where it
    took effect, False where the C library has no ``mallopt`` (macOS, musl), once per process.

    MUMPS allocates its factor's workspace afresh for every factorisation, 40-80 MB at
    N = 499-999; glibc serves each with ``mmap`` and unmaps it on ``free``, so every
    factorisation faults its pages in again, zero-filled by the kernel: 0.9 s of system time
    of a 7 s solve at N = 499 (min. torque change, n = 1), 6.5 s at N = 999. Kept, the pages are
    reused: the same arithmetic on the same numbers (the answers do not change by a bit), 14 %
    less wall time at N = 499 and 7 % more peak memory (docs/benchmarks.md#long-recordings).
    ``ARMOCAP_MALLOC=system`` in the environment leaves the allocator as it is.
    """
    global _FREED_MEMORY_KEPT
    if _FREED_MEMORY_KEPT is None and os.environ.get("ARMOCAP_MALLOC") == "system":
        _FREED_MEMORY_KEPT = False
    if _FREED_MEMORY_KEPT is None:
        import ctypes
        import ctypes.util

        try:
            mallopt = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").mallopt
        except (OSError, AttributeError):
            _FREED_MEMORY_KEPT = False
        else:
            mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
            _FREED_MEMORY_KEPT = bool(mallopt(M_MMAP_MAX, 0)) and bool(mallopt(M_TRIM_THRESHOLD, 2**31 - 1))
    return _FREED_MEMORY_KEPT


@dataclass(frozen=True, eq=False)
class NlpInputs:
    """The numbers of one solve of a :class:`~armocap.ocp.problem.Problem`: the start x0, the
    parameters p and the bounds on x and g."""

    x0: np.ndarray
    p: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray


@dataclass(frozen=True)
class SolverOutcome:
    """What a solver call gives back before the common re-check (:func:`run_solve`): x, the
    objective, the solver's words, iterations, its own success, and the seconds of building the
    solver (``build_s``) and of solving (``solve_s``)."""

    x: np.ndarray
    objective: float
    return_status: str
    iterations: int
    success: bool
    build_s: float
    solve_s: float


def nlpsol_call(
    problem: Problem, inputs: NlpInputs, *, settings: OCPSettings, solver: SolverSettings
) -> SolverOutcome:
    """IPOPT or sqpmethod through ``casadi.nlpsol`` with the problem's structured derivatives;
    never raises for a solver failure (an exception is an unsuccessful outcome with its words)."""
    lay = problem.layout
    keep_freed_memory()  # the linear solver's workspace, reused between factorisations
    t0 = time.perf_counter()
    build_s = 0.0
    clock = None
    try:
        opts = solver.casadi_options(problem, torques_bounded=settings.tau_bound is not None)
        if solver.name == "sqpmethod" and solver.max_wall_time is not None:
            clock = WallClock(lay.n_x, len(inputs.lbg), lay.n_p, solver.max_wall_time)
            opts["iteration_callback"] = clock
        nlp = ca.nlpsol("dmocc", solver.name, problem.nlp, opts)
        build_s = time.perf_counter() - t0
        t1 = time.perf_counter()
        if clock is not None:
            clock.start()
        sol = nlp(x0=inputs.x0, p=inputs.p, lbx=inputs.lbx, ubx=inputs.ubx, lbg=inputs.lbg, ubg=inputs.ubg)
        solve_s = time.perf_counter() - t1
        try:
            stats = nlp.stats()
        except RuntimeError:  # CasADi 3.8's sqpmethod can fail to report; the re-check decides
            stats = {"return_status": "unknown (the solver gave no statistics)", "success": False}
        return_status = str(stats.get("return_status", "unknown"))
        iterations = int(stats.get("iter_count", -1))
        success = bool(stats.get("success", False))
        if solver.name == "ipopt":
            success = return_status in IPOPT_SUCCESS
        elif clock is not None and clock.stopped:
            success, return_status = (
                False,
                f"{return_status} (stopped at the wall-time budget of {solver.max_wall_time:g} s)",
            )
        elif problem.objective == "feasible" and return_status == "Search_Direction_Becomes_Too_Small":
            # a constant objective: every point that satisfies the constraints is a KKT point
            # (lambda = 0), so the dual test, which only sees QP round-off here, cannot decide;
            # the re-check of g, eq. 2 and eq. 5 in run_solve does
            success = True
            return_status += " (feasible: a vanishing step at a point that passes the re-check is optimal)"
        x = np.asarray(sol["x"]).ravel()
        f_val = float(sol["f"])
    except RuntimeError as exc:  # an evaluation error or a solver crash is data, not a crash
        solve_s = time.perf_counter() - t0
        lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip() and "print_options" not in ln]
        return_status = f"exception: {' | '.join(lines)[-400:]}"
        iterations, success, x, f_val = -1, False, np.asarray(inputs.x0, dtype=float), float("nan")
    return SolverOutcome(x, f_val, return_status, iterations, success, build_s, solve_s)


class Backend(Protocol):
    """A solver of the DMOCC problems: it formulates the NLP its own way (:meth:`formulate`) and
    solves it (:meth:`call`); the start, the parameters, the bounds and the re-check of every
    answer are :func:`run_solve`'s, the same for every backend."""

    name: str

    def formulate(
        self,
        mech: Mechanics,
        n_steps: int,
        objective: str,
        *,
        contact: str | None = None,
        stages: Mapping[str, ca.Function] | None = None,
        start: str = "rest",
    ) -> Problem: ...

    def call(self, problem: Problem, inputs: NlpInputs, *, settings: OCPSettings) -> SolverOutcome: ...


@dataclass(frozen=True)
class NlpsolBackend:
    """IPOPT or sqpmethod (``solver.name``) through ``casadi.nlpsol``, fed the structured
    derivatives of :func:`armocap.ocp.problem.build_problem`; sqpmethod's problems lift eq. 5
    into running sums when its ``lift_residual_sum`` says so (docs/method.md#solvers)."""

    solver: SolverSettings

    @property
    def name(self) -> str:
        return self.solver.name

    def formulate(
        self,
        mech: Mechanics,
        n_steps: int,
        objective: str,
        *,
        contact: str | None = None,
        stages: Mapping[str, ca.Function] | None = None,
        start: str = "rest",
    ) -> Problem:
        return build_problem(
            mech,
            n_steps,
            objective,
            lift_residual_sum=self.solver.lift_residual_sum,
            contact=contact,
            stages=None if stages is None else dict(stages),
            start=start,
        )

    def call(self, problem: Problem, inputs: NlpInputs, *, settings: OCPSettings) -> SolverOutcome:
        return nlpsol_call(problem, inputs, settings=settings, solver=self.solver)


def backend_for(solver: SolverSettings) -> Backend:
    """The backend of ``solver.name`` (:data:`armocap.names.SOLVERS`)."""
    if solver.name in SOLVERS:
        return NlpsolBackend(solver)
    raise ValueError(f"unknown solver {solver.name!r}; one of {SOLVERS}")


def run_solve(
    mech: Mechanics,
    problem: Problem,
    *,
    q0: np.ndarray,
    mbar: np.ndarray,
    rate: int,
    init: str,
    guess: Guess,
    epsilon: float,
    settings: OCPSettings,
    solver: SolverSettings,
    build_s: float = 0.0,
    shoulder: np.ndarray | None = None,
    circle: Any = None,
    node_offset: int = 0,
    backend: Backend | None = None,
) -> SolveResult:
    """Solve ``problem`` once; never raises for a solver failure (status 'failed').

    ``shoulder``: the shoulder centre per node (N+1, 3) of a moving shoulder, None for a fixed
    one; the start momentum at rest is then that of an arm at rest relative to the shoulder
    (:meth:`~armocap.mechanics.dnsm.Mechanics.rest_momentum`, base velocity from
    :func:`~armocap.mechanics.dnsm.base_velocity`).

    The problem's start (``problem.start``) decides the re-check: at rest |eq. 3| counts with
    |eq. 2| (``max_del_residual``); with a free start eq. 3 holds nothing, so it does not count,
    and its left-hand side is recorded (``eq3_residual``) as the start momentum found.

    ``node_offset``: the trial's node of the horizon's node 0 (a window,
    docs/method.md#windowed-horizons), which keeps the included nodes in the trial's phase.
    ``backend``: the solver call (:class:`Backend`; None: :func:`backend_for` ``solver``)."""
    lay = problem.layout
    n = lay.n
    nodes = included_nodes(n, rate, node_offset)
    w = fit_weights(mech, mbar, nodes)
    hard = problem.objective in GRID_OBJECTIVES
    path = mech.shoulder_path(shoulder, n + 1)
    p0 = mech.rest_momentum(base_velocity(path, mech.h)) if mech.moving else None
    if lay.contact and circle is None:
        raise ValueError("a problem with a task contact needs its circle")
    circle_p = None if circle is None else (circle.centre, circle.axis, circle.radius)
    p = lay.pack_p(q0, mbar, w, epsilon if hard else np.inf, path, p0, circle_p)
    sigma0 = None
    if lay.n_sigma:  # running residual sums at the guess
        sigma0 = np.cumsum(weighted_squared_residuals(mech, guess.q, mbar, w).sum(axis=1))[1:]
    pi0 = None
    if lay.n_start:  # the guess's own offset from rest: eq. 3's rows hold at the guess
        pi0 = start_residual(mech, guess.q, guess.tau, p0) / mech.h
    x0 = lay.pack_x(guess.u, guess.tau, guess.q[1:], sigma0, pi0)
    lbx, ubx = variable_bounds(lay, settings.u_bound, settings.tau_bound)
    lbg, ubg = constraint_bounds(problem)
    backend = backend_for(solver) if backend is None else backend
    outcome = backend.call(
        problem, NlpInputs(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg), settings=settings
    )
    build_s += outcome.build_s
    x, f_val, solve_s = outcome.x, outcome.objective, outcome.solve_s
    return_status, iterations, success = outcome.return_status, outcome.iterations, outcome.success
    u, tau, q_free = lay.unpack_x(x)
    q = np.vstack([q0, q_free])
    if solver.max_wall_time is not None and solve_s > solver.max_wall_time and success:
        success, return_status = (
            False,
            f"{return_status} (over the wall-time budget of {solver.max_wall_time:g} s)",
        )
    finite = bool(np.isfinite(x).all())
    if finite:
        dynamics_nodes = np.ones(n, dtype=bool)
        dynamics_nodes[0] = not lay.free_start  # free: eq. 2 alone
        checks = check_solution(
            mech, q, tau, path=path, p0=p0, mbar=mbar, w=w, epsilon=epsilon if hard else np.inf,
            dynamics_nodes=dynamics_nodes, contact=problem.contact if lay.contact else None, circle=circle,
        )  # fmt: skip
    else:
        checks = SolutionChecks.undefined(contact=lay.contact)
    max_g, max_del, eq3 = checks.max_g_violation, checks.max_del_residual, checks.eq3_residual
    s_sum, margin, max_contact = checks.marker_residual_sum, checks.eq5_margin, checks.max_contact_violation
    ok = success and finite and checks.hold(settings.check_tolerance, eq5=hard)
    if success and not ok:
        contact = "" if max_contact is None else " or the task contact"
        return_status += f" (failed the re-check of constraints, eq. 2 or eq. 5{contact})"
    return SolveResult(
        objective_name=problem.objective,
        init=init,
        rate=int(rate),
        solver=solver.name,
        status="success" if ok else "failed",
        return_status=return_status,
        iterations=iterations,
        objective=f_val,
        epsilon=float(epsilon) if hard else float("nan"),
        included_nodes=nodes,
        q=q,
        u=u,
        tau=tau,
        marker_residual_sum=s_sum,
        eq5_margin=margin,
        max_g_violation=max_g,
        max_del_residual=max_del,
        max_contact_violation=max_contact,
        start=problem.start,
        eq3_residual=eq3,
        build_s=build_s,
        solve_s=solve_s,
        settings=settings,
        solver_settings=solver,
    )


def trajectory_table(
    mech: Mechanics, result: SolveResult, times: np.ndarray, mbar: np.ndarray
) -> dict[str, np.ndarray]:
    """The ``trajectory.tsv`` contract as columns, one row per node (see README, "Result files").

    ``t``, ``q0`` .. ``q35``, ``tau0`` .. ``tau6``, then ``<m>_x, <m>_y, <m>_z`` and ``<m>_res`` per
    model marker m in ``mech.marker_names`` order (any set), then the joint centres.  ``mbar``
    (N+1, m, 3), m.
    """
    q = result.q
    n1 = q.shape[0]
    cols: dict[str, np.ndarray] = {"t": np.asarray(times, dtype=float)}
    for i in range(N_Q):
        cols[f"q{i}"] = q[:, i]
    tau = np.vstack([result.tau, np.full((1, N_DOF), np.nan)])
    for i in range(N_DOF):
        cols[f"tau{i}"] = tau[:, i]
    sim = (q @ mech.marker_matrix.T).reshape(n1, mech.n_markers, 3)
    for j, m in enumerate(mech.marker_names):
        for a, ax in enumerate("xyz"):
            cols[f"{m}_{ax}"] = sim[:, j, a]
    res = marker_residual_norms(mech, q, mbar)
    for j, m in enumerate(mech.marker_names):
        cols[f"{m}_res"] = res[:, j]
    centres = (q @ mech.joint_centre_matrix.T).reshape(n1, 3, 3)
    for j, name in enumerate(JOINT_NAMES):
        for a, ax in enumerate("xyz"):
            cols[f"{name}_{ax}"] = centres[:, j, a]
    return cols


def stats_dict(
    result: SolveResult,
    mbar: np.ndarray,
    residuals: np.ndarray,
    *,
    measured: np.ndarray,
    extra: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The ``stats.json`` contract (issue 4) plus checks and settings.

    ``residuals`` (N+1, m): the solution's marker residual norms against ``mbar``; ``measured``
    (N+1, m), bool: the samples that are measurements (not missing, not gap-filled; a marker of
    weight 0 counts too: the held-out residual is a distance to the measurements, unweighted).
    ``heldout_residual_rms`` is the RMS residual at the measured samples of the nodes this solve
    leaves out of eq. 5 up to its own last included node (after it nothing constrains the
    motion; a solve does not know the grid's other rates, so ``errors.tsv`` recomputes it over
    the grid's common error window 0..k_max); NaN at n = 1.
    """
    nodes = result.included_nodes
    heldout = heldout_residual_rms(residuals, nodes, window_end=int(nodes[-1]), measured=measured)
    d: dict[str, Any] = {
        "status": result.status,
        "solver": result.solver,
        "return_status": result.return_status,
        "iterations": result.iterations,
        "objective": result.objective,
        "epsilon": result.epsilon,
        "marker_residual_sum": result.marker_residual_sum,
        "heldout_residual_rms": heldout,
        "max_constraint_violation": result.max_constraint_violation,
        "build_s": result.build_s,
        "solve_s": result.solve_s,
        "rate": result.rate,
        "init": result.init,
        "objective_name": result.objective_name,
        "included_nodes": [int(k) for k in result.included_nodes],
        "eq5_margin": result.eq5_margin,
        "max_g_violation": result.max_g_violation,
        "max_eq2_residual": result.max_del_residual,
        "start": result.start,
        "max_eq3_residual": result.max_eq3_residual,
        "eq3_residual": None if result.eq3_residual is None else [float(v) for v in result.eq3_residual],
        "torque_zigzag_ratio": zigzag_ratio(result.tau),
        "max_abs_u": float(np.abs(result.u).max()),
        "n_steps": int(result.tau.shape[0]),
        "settings": asdict(result.settings),
        "solver_settings": {
            "name": result.solver_settings.name,
            "max_iter": result.solver_settings.max_iter,
            "max_wall_time": result.solver_settings.max_wall_time,
            "options": dict(result.solver_settings.options),
        },
    }
    if extra:
        d.update(extra)
    return d


def summary_line(result: SolveResult) -> str:
    """One progress line per solve: status, iterations, time."""
    margin = "" if not np.isfinite(result.eq5_margin) else f", eq.5 margin {100 * result.eq5_margin:.2f} %"
    if result.start == "free":
        margin += f", free start (|eq.3| {result.max_eq3_residual:.3g} N m s)"
    return (
        f"{result.objective_name}/{result.init}/n{result.rate}: {result.status} ({result.return_status}), "
        f"{result.iterations} iterations, build {result.build_s:.2f} s, solve {result.solve_s:.2f} s, "
        f"residual sum {result.marker_residual_sum:.4g} m^2{margin}, "
        f"max |g| {result.max_g_violation:.1e}, max |eq.2| {result.max_del_residual:.1e}"
    )
