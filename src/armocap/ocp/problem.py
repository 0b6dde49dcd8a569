"""The DMOCC optimal control problems as CasADi NLPs (paper section 3.2; docs/method.md#optimal-control-problems).

Symbolic construction only: :func:`build_problem` returns the NLP of one objective for one
horizon and model, built ONCE and reused for every measurement rate and initial guess, because
everything that varies between those solves enters as a parameter or a bound:

* parameters ``p = [q_0 (36), mbar (3 m (N+1)), w (m (N+1)), 1/epsilon (1)]`` for the model's m
  markers (any set; the paper's six: m = 6): the initial pose, the measured markers per node, the
  weight of each marker at each node (the marker's weight w_j where it is measured and the node
  is included, else 0) and the reciprocal of the bound epsilon of eq. 5; for a
  moving shoulder (docs/method.md#moving-shoulder) followed by the shoulder centre per node
  ``s_0..s_N (3 (N+1))`` and the start momentum ``p_0 (36)`` of an arm at rest relative to it;
* bounds: on the per-step rotation parameters u and, optionally, on the torques.

Decision variables, lifted (docs/method.md#optimal-control-problems): ``x = [u_1..u_N (7 N), tau_0..tau_{N-1} (7 N),
q_1..q_N (36 N)]``, then the running sums of a lifted eq. 5 and, with a free start, the start's
offset from rest ``pi (7)``.  Constraints, in this order:

1. the reparametrisation ``q_{k+1} - F_d(u_{k+1}, q_k; s_k, s_{k+1}) = 0`` for k = 0..N-1 (36 N);
2. the at-rest start (eq. 3) ``P^T(q_0)[p_0 + D1 L_d(q_0, q_1) + h/2 B^T(q_0) tau_0] / h = 0``
   (7; p_0 = 0 on a fixed shoulder), with a free start ``... / h - pi = 0`` (so that the 7 rows
   hold nothing: see :func:`build_problem`), and
   the reduced forced discrete Euler-Lagrange equations (eq. 2) divided by h (so in N m, the
   scale of the torques) at k = 1..N-1 (7 (N-1));
3. for ``feasible``, ``min_torque``, ``min_torque_change``: eq. 5 scaled,
   ``S(q) / epsilon - 1 <= 0``, with ``S`` the weighted marker residual sum.

Objectives exactly as in the paper: ``marker_fit`` S(q) (3.2.1); ``feasible`` the constant 1
(3.2.2); ``min_torque`` h/2 sum_k tau_k^T tau_k (3.2.3); ``min_torque_change``
h/2 sum_k ||(tau_{k+1} - tau_k)/h||^2 (3.2.4).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from armocap.mechanics.dnsm import Mechanics
from armocap.model.arm import N_DOF, N_Q
from armocap.names import GRID_OBJECTIVES, MODEL_MARKERS, OBJECTIVES, STARTS
from armocap.ocp.stages import stage_functions

N_MARKERS = len(MODEL_MARKERS)
"""The paper's six markers: the default of :attr:`Layout.n_markers` (a problem's own count is
``len(mech.marker_names)``)."""
N_CIRCLE = 7
"""Parameters of a contact circle: centre (3), unit axis (3), radius (1)."""


def _block(sizes: dict[str, int], block: str, vector: str) -> slice:
    """The slice of ``block`` in a vector made of ``sizes``' blocks in their order."""
    start = 0
    for name, size in sizes.items():
        if name == block:
            return slice(start, start + size)
        start += size
    raise ValueError(f"{vector} has no block {block!r}; its blocks are {', '.join(sizes)}")


@dataclass(frozen=True)
class Layout:
    """Index bookkeeping of the decision vector, the parameters and the constraints.

    ``n`` is the number of steps N (nodes 0..N); ``n_sigma`` is N when the residual sum of eq. 5
    is lifted into running sums sigma_1..sigma_N (see :func:`build_problem`), else 0;
    ``moving``: the shoulder centre is a parameter per node (and so is p_0); ``n_markers``: the
    number m of model markers (the paper's six by default); ``contact``: the task contact (a
    hand point on a circle) adds two equality rows per node k = 1..N before eq. 5 and the
    circle's centre, axis and radius (7) as the last parameters; ``free_start``: the start is
    free (docs/method.md#at-rest-start), and the last 7 variables of x are pi, eq. 3's left-hand
    side divided by h (the rows and the parameters stay as at rest).
    """

    n: int
    n_sigma: int = 0
    moving: bool = False
    n_markers: int = N_MARKERS
    contact: bool = False
    free_start: bool = False

    @property
    def start(self) -> str:
        """``rest`` or ``free`` (:data:`armocap.names.STARTS`)."""
        return "free" if self.free_start else "rest"

    # -- the blocks: the only place that slices x, p and g (the index methods below follow) --

    def x_slice(self, block: str) -> slice:
        """The block of x: ``u`` (u_1..u_N, 7 N), ``tau`` (tau_0..tau_{N-1}, 7 N), ``q``
        (q_1..q_N, 36 N), ``sigma`` (the lifted running sums, n_sigma) or ``pi`` (a free
        start's offset, n_start), in this order; each node's numbers together within a block."""
        sizes = {
            "u": N_DOF * self.n,
            "tau": N_DOF * self.n,
            "q": N_Q * self.n,
            "sigma": self.n_sigma,
            "pi": self.n_start,
        }
        return _block(sizes, block, "x")

    def p_slice(self, block: str) -> slice:
        """The block of p: ``q0`` (36), ``mbar`` (3 m (N+1)), ``w`` (m (N+1)), ``inv_eps`` (1),
        ``shoulder`` (s_0..s_N, 3 (N+1)) and ``p0`` (36) on a moving shoulder, ``circle`` (7) with
        a contact; a block a layout lacks is empty."""
        nodes = self.n + 1
        sizes = {
            "q0": N_Q,
            "mbar": 3 * self.n_markers * nodes,
            "w": self.n_markers * nodes,
            "inv_eps": 1,
            "shoulder": 3 * nodes if self.moving else 0,
            "p0": N_Q if self.moving else 0,
            "circle": N_CIRCLE if self.contact else 0,
        }
        return _block(sizes, block, "p")

    def g_slice(self, block: str, objective: str) -> slice:
        """The block of g of ``objective``'s NLP: ``stages`` (per node k = 0..N-1 the 36
        reparametrisation rows, then the 7 rows of eq. 3 at k = 0 and eq. 2 at k = 1..N-1),
        ``chain`` (the lifted running sums), ``contact`` (2 per node 1..N), ``eq5`` (1, the
        hard-constraint objectives), in this order."""
        sizes = {
            "stages": (N_Q + N_DOF) * self.n,
            "chain": self.n_sigma,
            "contact": 2 * self.n if self.contact else 0,
            "eq5": 1 if objective in GRID_OBJECTIVES else 0,
        }
        return _block(sizes, block, "g")

    def eq5_row(self, objective: str) -> int:
        """The row of eq. 5 in g (``objective`` must have one: the hard-constraint objectives)."""
        rows = self.g_slice("eq5", objective)
        if rows.stop == rows.start:
            raise ValueError(f"the objective {objective!r} has no eq. 5 row")
        return rows.start

    @property
    def n_start(self) -> int:
        """The number of start variables pi: 7 with a free start, else 0."""
        return N_DOF if self.free_start else 0

    @property
    def n_x(self) -> int:
        return self.x_slice("pi").stop

    @property
    def n_p(self) -> int:
        return self.p_slice("circle").stop

    @property
    def circle_offset(self) -> int:
        """Index of the circle's parameters (centre 3, axis 3, radius 1) in p: the last ones."""
        return self.p_slice("circle").start

    def contact_rows(self) -> np.ndarray:
        """(N, 2) rows of g of the contact constraints at nodes 1..N (empty without contact):
        column 0 the point's distance from the circle's plane, column 1 its radial deviation."""
        rows = self.g_slice("contact", "marker_fit")
        return np.arange(rows.start, rows.stop).reshape(-1, 2)

    @property
    def inv_eps_index(self) -> int:
        """Index of 1/epsilon in p (after q_0, the markers and their weights)."""
        return self.p_slice("inv_eps").start

    @property
    def shoulder_offset(self) -> int:
        """Index of s_0 in p (a moving shoulder's parameters follow 1/epsilon)."""
        return self.p_slice("shoulder").start

    def _x_index(self, block: str, width: int) -> np.ndarray:
        sl = self.x_slice(block)
        return np.arange(sl.start, sl.stop).reshape(-1, width) if width else np.arange(sl.start, sl.stop)

    def u_index(self) -> np.ndarray:
        """(N, 7) indices of u_1..u_N in x."""
        return self._x_index("u", N_DOF)

    def tau_index(self) -> np.ndarray:
        """(N, 7) indices of tau_0..tau_{N-1} in x."""
        return self._x_index("tau", N_DOF)

    def q_index(self) -> np.ndarray:
        """(N, 36) indices of q_1..q_N in x."""
        return self._x_index("q", N_Q)

    def sigma_index(self) -> np.ndarray:
        """(n_sigma,) indices of the running residual sums sigma_1..sigma_N in x (empty if not lifted)."""
        return self._x_index("sigma", 0)

    def start_index(self) -> np.ndarray:
        """(n_start,) indices of a free start's pi in x, the last ones (empty at rest)."""
        return self._x_index("pi", 0)

    def stage_rows(self) -> np.ndarray:
        """(N, 43) rows of g per node k = 0..N-1: 36 of the reparametrisation, then 7 of eq. 3
        (k = 0) or eq. 2 (k >= 1)."""
        rows = self.g_slice("stages", "marker_fit")
        return np.arange(rows.start, rows.stop).reshape(self.n, N_Q + N_DOF)

    def start_rows(self) -> np.ndarray:
        """(7,) rows of g of eq. 3 (at rest or, with a free start, freed by pi)."""
        return self.stage_rows()[0, N_Q:]

    def chain_rows(self) -> np.ndarray:
        """(n_sigma,) rows of g of the running-sum constraints (empty if not lifted)."""
        rows = self.g_slice("chain", "marker_fit")
        return np.arange(rows.start, rows.stop)

    def n_g(self, objective: str) -> int:
        return self.g_slice("eq5", objective).stop

    def pack_x(
        self,
        u: np.ndarray,
        tau: np.ndarray,
        q: np.ndarray,
        sigma: np.ndarray | None = None,
        start: np.ndarray | None = None,
    ) -> np.ndarray:
        """Decision vector from u (N, 7), tau (N, 7), q_1..q_N (N, 36), if lifted sigma (N,) and,
        with a free start, pi (7,)."""
        parts = [np.ravel(u), np.ravel(tau), np.ravel(q)]
        if self.n_sigma:
            if sigma is None or np.size(sigma) != self.n_sigma:
                raise ValueError(
                    f"this layout lifts the residual sum: pack_x needs sigma of length {self.n_sigma}"
                )
            parts.append(np.ravel(sigma))
        if self.n_start:
            if start is None or np.size(start) != self.n_start:
                raise ValueError(f"this layout has a free start: pack_x needs pi of length {self.n_start}")
            parts.append(np.ravel(start))
        return np.concatenate(parts)

    def unpack_x(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """u (N, 7), tau (N, 7), q_1..q_N (N, 36) from the decision vector."""
        x = np.asarray(x, dtype=float).ravel()
        return x[self.u_index()], x[self.tau_index()], x[self.q_index()]

    def unpack_start(self, x: np.ndarray) -> np.ndarray | None:
        """A free start's pi (7,) from the decision vector (N m: eq. 3's left-hand side over h); None at rest."""
        if not self.n_start:
            return None
        return np.asarray(x, dtype=float).ravel()[self.start_index()]

    def pack_p(
        self,
        q0: np.ndarray,
        mbar: np.ndarray,
        w: np.ndarray,
        epsilon: float,
        shoulder: np.ndarray | None = None,
        p0: np.ndarray | None = None,
        circle: tuple[np.ndarray, np.ndarray, float] | None = None,
    ) -> np.ndarray:
        """Parameter vector from q0 (36,), mbar (N+1, m, 3) (m, NaN allowed where w = 0), w (N+1, m);
        for a moving shoulder also its path s (N+1, 3) and the start momentum p0 (36,); with
        contact the circle (centre (3,), unit axis (3,), radius)."""
        shape = (self.n + 1, self.n_markers)
        if np.shape(mbar) != (*shape, 3) or np.shape(w) != shape:
            raise ValueError(
                f"mbar {np.shape(mbar)} and w {np.shape(w)} must have shapes {(*shape, 3)} and {shape}"
            )
        mbar = np.where(np.isnan(mbar), 0.0, mbar)
        inv_eps = 0.0 if not np.isfinite(epsilon) or epsilon <= 0 else 1.0 / epsilon
        parts = [np.ravel(q0), np.ravel(mbar), np.ravel(w), [inv_eps]]
        if self.moving:
            if shoulder is None or p0 is None:
                raise ValueError("a moving shoulder's parameters need its path s and the start momentum p0")
            parts += [np.ravel(np.asarray(shoulder, dtype=float)), np.ravel(np.asarray(p0, dtype=float))]
        if self.contact:
            if circle is None:
                raise ValueError("a contact layout needs the circle (centre, axis, radius)")
            centre, axis, radius = circle
            parts += [np.ravel(centre), np.ravel(axis), [float(radius)]]
        return np.concatenate(parts)


@dataclass(frozen=True, eq=False)
class Problem:
    """One objective's NLP: the CasADi dict ``{x, p, f, g}``, its exact derivatives and layout.

    ``jac_g`` (x, p) -> (g, dg/dx) and ``hess_lag`` (x, p, lam_f, lam_g) -> the upper triangle
    of the Hessian of the Lagrangian are assembled from per-stage SX derivatives (see
    :func:`build_problem`) and handed to the solver, which then never differentiates the whole
    horizon itself.
    """

    objective: str
    layout: Layout
    nlp: dict
    h: float
    jac_g: ca.Function
    hess_lag: ca.Function
    contact: str | None = None  # the model marker kept on a circle (a task contact), if any

    @property
    def start(self) -> str:
        """``rest`` (eq. 3 imposed) or ``free`` (the start momentum a decision variable)."""
        return self.layout.start


class _Assembler:
    """Sums per-stage sparse blocks into one global sparse matrix through a constant map.

    Each call to :meth:`add` registers the nonzeros of a stack of stage matrices (a mapped
    Function's output) with their global row and column for every stage; entries whose global
    index is negative (parameters such as q_0) are dropped.  :meth:`build` returns the global
    sparse MX, its nonzeros a constant sparse matrix times the stacked stage nonzeros.
    """

    def __init__(self, n_rows: int, n_cols: int, upper: bool) -> None:
        self.shape = (n_rows, n_cols)
        self.upper = upper
        self.rows: list[np.ndarray] = []
        self.cols: list[np.ndarray] = []
        self.values: list[ca.MX] = []

    def add(
        self, stacked: ca.MX, stage_sparsity: ca.Sparsity, row_map: np.ndarray, col_map: np.ndarray
    ) -> None:
        """``stacked``: horzcat of n_stage matrices of ``stage_sparsity``; maps (n_stage, n_local)."""
        r_loc, c_loc = (np.asarray(a, dtype=int) for a in stage_sparsity.get_triplet())
        rows = row_map[:, r_loc].ravel()
        cols = col_map[:, c_loc].ravel()
        if self.upper:
            rows, cols = np.minimum(rows, cols), np.maximum(rows, cols)
        self.rows.append(rows)
        self.cols.append(cols)
        self.values.append(stacked.nz[:])

    def build(self) -> ca.MX:
        rows = np.concatenate(self.rows)
        cols = np.concatenate(self.cols)
        keep = np.flatnonzero((rows >= 0) & (cols >= 0))
        lin = cols[keep] * self.shape[0] + rows[keep]  # column-major order of CasADi
        uniq, pos = np.unique(lin, return_inverse=True)
        # both sparsities straight in compressed-column form (uniq is sorted column-major; a has
        # one entry, 1, in each kept column): no triplet sort, linear in the number of nonzeros
        colind = np.searchsorted(uniq // self.shape[0], np.arange(self.shape[1] + 1))
        sp = ca.Sparsity(self.shape[0], self.shape[1], colind.tolist(), (uniq % self.shape[0]).tolist())
        n_all = int(rows.size)
        kept = np.zeros(n_all, dtype=int)
        kept[keep] = 1
        a_sp = ca.Sparsity(
            int(uniq.size), n_all, np.concatenate([[0], np.cumsum(kept)]).tolist(), pos.tolist()
        )
        a = ca.DM(a_sp, 1.0)
        return ca.MX(sp, ca.mtimes(a, ca.vertcat(*self.values)))


def _contact_rows(
    mech: Mechanics, marker: str, lay: Layout, q_free: ca.MX, p: ca.MX, lam_g: ca.MX
) -> tuple[ca.MX, ca.MX, ca.MX]:
    """The task contact's rows, their Jacobian and their Hessian (docs/method.md#task-contact).

    The model point of ``marker`` (a hand marker: p_k = C q_k, linear in q) lies on the circle
    (centre c, unit axis a, radius r; parameters) at every node k = 1..N:

        a . (p_k - c) = 0                       (m: the distance from the circle's plane)
        (|p_k - c|^2 - r^2) / (2 r) = 0         (m to first order: the radial deviation)

    The first is linear in q; the second's Hessian is (lambda / r) C^T C per node.
    """
    n = lay.n
    j = mech.marker_names.index(marker)
    c_point = np.asarray(mech.marker_matrix[3 * j : 3 * j + 3])  # (3, 36)
    cols = np.flatnonzero(np.abs(c_point).sum(axis=0))  # the hand body's coordinates
    c_dm = ca.DM(c_point)
    circle = p[lay.p_slice("circle")]  # centre (3), unit axis (3), radius (1)
    centre, axis, radius = circle[:3], circle[3:6], circle[6]
    pts = ca.mtimes(c_dm, q_free) - ca.repmat(centre, 1, n)  # (3, N): p_k - c
    plane = ca.mtimes(axis.T, pts)  # (1, N)
    radial = (ca.sum1(pts**2) - radius**2) / (2.0 * radius)  # (1, N)
    g_c = ca.reshape(ca.vertcat(plane, radial), -1, 1)  # rows in node order: (plane, radial) per node
    qi = lay.q_index()
    rows = np.repeat(np.arange(2 * n), cols.size)
    col_idx = np.concatenate([qi[k, cols] for k in range(n) for _ in (0, 1)])
    d_plane = ca.mtimes(axis.T, c_dm[:, cols.tolist()])  # (1, 12), the same at every node
    d_radial = ca.mtimes(pts.T, c_dm[:, cols.tolist()]) / radius  # (N, 12)
    # an MX's nonzeros are in column-major order: per node, per column, its (plane, radial) rows
    both = ca.vertcat(ca.repmat(d_plane, 1, n), ca.reshape(d_radial.T, 1, cols.size * n))
    values = ca.reshape(both, -1, 1)
    j_c = ca.MX(ca.Sparsity.triplet(2 * n, lay.n_x, rows.tolist(), col_idx.tolist()), values)
    lam_radial = lam_g[lay.contact_rows()[:, 1].tolist()]
    block = np.triu(c_point[:, cols].T @ c_point[:, cols])
    br, bc = np.nonzero(block)
    order = np.lexsort((br, bc))  # column-major, as the MX's nonzeros
    br, bc = br[order], bc[order]
    h_rows = np.concatenate([qi[k, cols][br] for k in range(n)])
    h_cols = np.concatenate([qi[k, cols][bc] for k in range(n)])
    h_vals = ca.reshape(ca.mtimes(ca.DM(block[br, bc]), lam_radial.T / radius), -1, 1)
    sp = ca.Sparsity.triplet(lay.n_x, lay.n_x, h_rows.tolist(), h_cols.tolist())
    return g_c, j_c, ca.MX(sp, h_vals)


def build_problem(
    mech: Mechanics,
    n_steps: int,
    objective: str,
    *,
    lift_residual_sum: bool = False,
    contact: str | None = None,
    stages: dict[str, ca.Function] | None = None,
    start: str = "rest",
) -> Problem:
    """Build the NLP of ``objective`` over N = ``n_steps`` steps of ``mech``'s time step.

    The horizon is made of one SX Function per stage type (with its exact Jacobian and Hessian),
    mapped over the nodes; the global Jacobian and Hessian are sums of the stage blocks through
    a constant sparse map, so the build is linear in N and takes a fraction of a second.

    ``lift_residual_sum`` (hard-constraint objectives only) writes eq. 5 through running sums
    sigma_k = sigma_{k-1} + S_k(q_k) (sigma_0 = S_0(q_0), N extra variables and equalities) and
    sigma_N / epsilon - 1 <= 0.  Same problem, same solutions; but the Jacobian has no dense row
    over all of q, which a QR-factorising QP solver (sqpmethod with qrqp) fills in disastrously.

    ``contact`` (a model marker's name, on the hand) keeps that marker's model point on a circle
    at every node 1..N (:func:`_contact_rows`; the circle is a parameter, ``Layout.pack_p``).

    ``stages``: the per-stage Functions (:func:`armocap.ocp.stages.load_stages`: compiled, the
    same values bit for bit); None builds the interpreted ones (:func:`armocap.ocp.stages.stage_functions`).

    ``start`` (docs/method.md#at-rest-start): ``rest`` imposes eq. 3 (the paper); ``free`` makes
    the start momentum a decision variable.  Only its projection P^T(q_0) p_0 enters the problem,
    so a free start adds 7 variables pi = P^T(q_0)(p_rest - p_0) / h (p_rest the rest momentum,
    0 on a fixed shoulder), and eq. 3's rows become ``eq. 3 / h - pi = 0``: at any x they are
    solved by one pi, so they constrain nothing else.  The rows, their order, the parameters and
    the stage Functions stay those of the rest start (the rows' Jacobian gains -I in pi, the
    Hessian nothing), so every index of the rest problem keeps its meaning, pi's multipliers are
    zero at a solution, and the rows' regularity is untouched: no row is left unbounded for the
    solver to classify.  A solution's h pi is eq. 3's left-hand side, the reduced start momentum
    off rest (N m s).
    """
    if objective not in OBJECTIVES:
        raise ValueError(f"unknown objective {objective!r}; one of {OBJECTIVES}")
    if start not in STARTS:
        raise ValueError(f"unknown start {start!r}; one of {STARTS}")
    n = int(n_steps)
    if n < 2:
        raise ValueError(f"the horizon needs at least 2 steps, got {n}")
    h = mech.h
    hard = objective in GRID_OBJECTIVES
    lift = hard and lift_residual_sum
    m = mech.n_markers
    lay = Layout(n, n if lift else 0, mech.moving, m, contact is not None, start == "free")
    n_g = lay.n_g(objective)
    # compiled stages: the NLP's expression of g calls interpreted value Functions (the same
    # values bit for bit), which CasADi can differentiate for the final multipliers
    stage = stage_functions(mech) if stages is None else {**stages, **stage_functions(mech, values_only=True)}
    x = ca.MX.sym("x", lay.n_x)
    p = ca.MX.sym("p", lay.n_p)
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", n_g)
    u = ca.reshape(x[lay.x_slice("u")], N_DOF, n)  # column k = u_{k+1}
    tau = ca.reshape(x[lay.x_slice("tau")], N_DOF, n)  # column k = tau_k
    q_free = ca.reshape(x[lay.x_slice("q")], N_Q, n)  # column k = q_{k+1}
    # the running residual sums sigma_1..sigma_N (lifted eq. 5 only), before a free start's pi
    sigma = x[lay.x_slice("sigma")]
    q0 = p[lay.p_slice("q0")]
    mbar = ca.reshape(p[lay.p_slice("mbar")], 3 * m, n + 1)
    w = ca.reshape(p[lay.p_slice("w")], m, n + 1)
    inv_eps = p[lay.inv_eps_index]
    if mech.moving:  # the shoulder path s_0..s_N and p_0 are parameters
        s_path = ca.reshape(p[lay.p_slice("shoulder")], 3, n + 1)
        start_extra = [q0, p[lay.p_slice("p0")]]
    else:  # ignored by the fixed shoulder's F_d
        s_path = ca.DM(np.tile(mech.shoulder_point[:, None], (1, n + 1)))
        start_extra = [q0]
    q_all = ca.horzcat(q0, q_free)  # columns q_0..q_N
    lam_st = ca.reshape(lam_g[lay.g_slice("stages", objective)], N_Q + N_DOF, n)

    # stage evaluations (mapped SX Functions)
    z_rep = ca.vertcat(q_all[:, :n], q_all[:, 1:], u)
    s_steps = ca.vertcat(s_path[:, :n], s_path[:, 1:])  # column k: [s_k; s_k+1]
    c_rep, j_rep = stage["rep"].map(n)(z_rep, s_steps)
    h_rep = stage["rep_hess"].map(n)(z_rep, lam_st[:N_Q, :], s_steps)
    z_start = ca.vertcat(q_all[:, 1], tau[:, 0])
    c_start, j_start = stage["start"](z_start, *start_extra)
    h_start = stage["start_hess"](z_start, lam_st[N_Q:, 0], *start_extra)
    c_start_value = stage["start_value"](z_start, *start_extra)
    if lay.free_start:  # eq. 3 / h - pi: the start's offset from rest is free
        pi = x[lay.x_slice("pi")]
        c_start, c_start_value = c_start - pi, c_start_value - pi
    z_del = ca.vertcat(q_all[:, : n - 1], q_all[:, 1:n], q_all[:, 2:], tau[:, : n - 1], tau[:, 1:])
    c_del, j_del = stage["del"].map(n - 1)(z_del)
    h_del = stage["del_hess"].map(n - 1)(z_del, lam_st[N_Q:, 1:])
    g_stage = ca.reshape(ca.vertcat(c_rep, ca.horzcat(c_start, c_del)), -1, 1)  # for jac_g
    # the NLP's g evaluates value-only stage Functions: IPOPT calls g twice per iteration
    g_value = ca.reshape(
        ca.vertcat(
            stage["rep_value"].map(n)(z_rep, s_steps),
            ca.horzcat(c_start_value, stage["del_value"].map(n - 1)(z_del)),
        ),
        -1,
        1,
    )

    # global indices of the local variables of every stage (-1: a parameter)
    qi = np.vstack([np.full(N_Q, -1), lay.q_index()])  # row k = q_k
    ui, ti = lay.u_index(), lay.tau_index()
    ks = np.arange(n)
    col_rep = np.hstack([qi[ks], qi[ks + 1], ui[ks]])
    col_start = np.hstack([qi[1], ti[0]])[None, :]
    kd = np.arange(1, n)
    col_del = np.hstack([qi[kd - 1], qi[kd], qi[kd + 1], ti[kd - 1], ti[kd]])
    row_rep = lay.stage_rows()[:, :N_Q]
    row_dyn = lay.stage_rows()[:, N_Q:]

    # marker residual sum S and its derivatives (node 0's pose is fixed)
    c_m = ca.DM(mech.marker_matrix)
    w3 = ca.repmat(w, 1, 1)[[j // 3 for j in range(3 * m)], :]  # w_kj per coordinate, (3 m, N+1)
    d = ca.mtimes(c_m, q_all) - mbar
    s_node = ca.sum1(w3 * d**2)  # (1, N+1): S_k
    s_sum = ca.sum2(s_node)
    grad_s_q = 2.0 * ca.mtimes(c_m.T, w3 * d)[:, 1:]  # dS/dq_k, k = 1..N
    if lift:  # node k's marker Hessian weighs with minus its running-sum multiplier
        lam_chain = lam_g[lay.g_slice("chain", objective)]
        mh = stage["marker_hess"].map(n)(w[:, 1:] * ca.repmat(-lam_chain.T, m, 1))
    else:
        mh = stage["marker_hess"].map(n)(w[:, 1:])

    # Jacobian of g
    jac = _Assembler(lay.g_slice("stages", objective).stop, lay.n_x, upper=False)
    jac.add(j_rep, stage["rep"].sparsity_out(1), row_rep, col_rep)
    jac.add(j_start, stage["start"].sparsity_out(1), row_dyn[:1], col_start)
    jac.add(j_del, stage["del"].sparsity_out(1), row_dyn[1:], col_del)
    if lay.free_start:  # d(eq. 3 / h - pi)/d pi = -I
        eye = ca.Sparsity.diag(N_DOF)
        jac.add(ca.MX(ca.DM(eye, -1.0)), eye, row_dyn[:1], lay.start_index()[None, :])
    j_g = jac.build()
    g, g_nlp = g_stage, g_value
    q_cols = lay.q_index().ravel().tolist()
    eq5 = eq5_row = None
    if lift:
        prev = ca.vertcat(s_node[0], sigma[: n - 1])
        chain = sigma - prev - s_node[1:].T  # sigma_k - sigma_{k-1} - S_k = 0, k = 1..N
        g, g_nlp = ca.vertcat(g, chain), ca.vertcat(g_nlp, chain)
        si = lay.sigma_index()
        j_sig = ca.DM.triplet(
            list(range(n)) + list(range(1, n)),
            si.tolist() + si[:-1].tolist(),
            ca.DM([1.0] * n + [-1.0] * (n - 1)),
            n,
            lay.n_x,
        )
        j_chain_q = ca.MX(
            ca.Sparsity.triplet(n, lay.n_x, np.repeat(np.arange(n), N_Q).tolist(), q_cols),
            ca.reshape(-grad_s_q, -1, 1),
        )
        j_g = ca.vertcat(j_g, j_chain_q + j_sig)
        eq5 = sigma[n - 1] * inv_eps - 1.0  # eq. 5, scaled
        eq5_row = ca.MX(ca.Sparsity.triplet(1, lay.n_x, [0], [int(si[-1])]), inv_eps)
    elif hard:
        eq5 = s_sum * inv_eps - 1.0  # eq. 5, scaled
        eq5_row = ca.MX(
            ca.Sparsity.triplet(1, lay.n_x, [0] * (N_Q * n), q_cols), ca.reshape(grad_s_q * inv_eps, -1, 1)
        )
    contact_hess = None
    if contact is not None:  # the task contact: a hand point on a circle at nodes 1..N
        g_c, j_c, contact_hess = _contact_rows(mech, contact, lay, q_free, p, lam_g)
        g, g_nlp, j_g = ca.vertcat(g, g_c), ca.vertcat(g_nlp, g_c), ca.vertcat(j_g, j_c)
    if eq5 is not None:
        g, g_nlp, j_g = ca.vertcat(g, eq5), ca.vertcat(g_nlp, eq5), ca.vertcat(j_g, eq5_row)

    # objective (paper section 3.2) and its Hessian
    tau_i = ti.ravel()
    hess_obj = None
    if objective == "marker_fit":
        f = s_sum
    elif objective == "feasible":
        f = ca.MX(1.0)
    elif objective == "min_torque":
        f = 0.5 * h * ca.sumsqr(tau)
        hess_obj = ca.DM.triplet(tau_i.tolist(), tau_i.tolist(), ca.DM.ones(tau_i.size) * h, lay.n_x, lay.n_x)
    else:
        f = 0.5 * h * ca.sumsqr((tau[:, 1:] - tau[:, :-1]) / h)
        # upper triangle of D^T D / h, D the first differences (tau_{k+1} - tau_k): per torque
        # component 1, 2, .., 2, 1 on the diagonal and -1 next to it, built banded (O(N))
        i = np.arange(N_DOF * n)
        diag = np.where((i < N_DOF) | (i >= N_DOF * (n - 1)), 1.0, 2.0)
        j = np.arange(N_DOF * (n - 1))
        r = np.concatenate([i, j])
        c = np.concatenate([i, j + N_DOF])
        vals = np.concatenate([diag, -np.ones(j.size)]) / h
        order = np.lexsort((c, r))  # row-major, as np.nonzero of the dense triangle gave them
        r, c, vals = r[order], c[order], vals[order]
        hess_obj = ca.DM.triplet(tau_i[r].tolist(), tau_i[c].tolist(), ca.DM(vals), lay.n_x, lay.n_x)

    hes = _Assembler(lay.n_x, lay.n_x, upper=True)
    hes.add(h_rep, stage["rep_hess"].sparsity_out(0), col_rep, col_rep)
    hes.add(h_start, stage["start_hess"].sparsity_out(0), col_start, col_start)
    hes.add(h_del, stage["del_hess"].sparsity_out(0), col_del, col_del)
    if objective == "marker_fit":
        marker_scale = lam_f
    elif hard:
        marker_scale = (
            None if lift else lam_g[lay.eq5_row(objective)] * inv_eps
        )  # lifted: the weights are in mh
    else:
        marker_scale = None
    hm = _Assembler(lay.n_x, lay.n_x, upper=True)
    hm.add(mh, stage["marker_hess"].sparsity_out(0), qi[1:], qi[1:])
    hess = hes.build()
    if marker_scale is not None:
        hess = hess + marker_scale * hm.build()
    elif lift:
        hess = hess + hm.build()
    if hess_obj is not None:
        hess = hess + lam_f * hess_obj
    if contact_hess is not None:
        hess = hess + contact_hess
    hess = ca.triu(hess)

    nlp = {"x": x, "p": p, "f": f, "g": g_nlp}
    jac_g = ca.Function("nlp_jac_g", [x, p], [g, j_g], ["x", "p"], ["g", "jac_g_x"])
    hess_lag = ca.Function(
        "nlp_hess_l", [x, p, lam_f, lam_g], [hess], ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]
    )
    return Problem(
        objective=objective, layout=lay, nlp=nlp, h=h, jac_g=jac_g, hess_lag=hess_lag, contact=contact
    )


def constraint_bounds(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """lbg, ubg: equalities = 0, eq. 5 <= 0."""
    n_g = problem.layout.n_g(problem.objective)
    lbg = np.zeros(n_g)
    ubg = np.zeros(n_g)
    if problem.objective in GRID_OBJECTIVES:
        lbg[problem.layout.eq5_row(problem.objective)] = -np.inf
    return lbg, ubg


def variable_bounds(
    layout: Layout, u_bound: float | None, tau_bound: float | None
) -> tuple[np.ndarray, np.ndarray]:
    """lbx, ubx: |u| <= u_bound componentwise, |tau| <= tau_bound, q free."""
    lbx = np.full(layout.n_x, -np.inf)
    ubx = np.full(layout.n_x, np.inf)
    if u_bound is not None:
        lbx[layout.u_index().ravel()] = -u_bound
        ubx[layout.u_index().ravel()] = u_bound
    if tau_bound is not None:
        lbx[layout.tau_index().ravel()] = -tau_bound
        ubx[layout.tau_index().ravel()] = tau_bound
    return lbx, ubx


def weighted_squared_residuals(mech: Mechanics, q: np.ndarray, mbar: np.ndarray, w: np.ndarray) -> np.ndarray:
    """w_kj ||C_j q_k - mbar_kj||^2 (m^2), shape (N+1, m); 0 where w = 0 (unmeasured, left out or
    of weight 0).  ``w`` (N+1, m): the solve's weights, the measurement mask times the markers'
    weights (:func:`armocap.ocp.solver.fit_weights`)."""
    res = marker_residual_norms(mech, q, mbar)
    return np.where(w > 0, w * np.nan_to_num(res) ** 2, 0.0)


def marker_residual_sum(mech: Mechanics, q: np.ndarray, mbar: np.ndarray, w: np.ndarray) -> float:
    """S = sum_k sum_j w_kj ||C_j q_k - mbar_kj||^2 (m^2) for q (N+1, 36), mbar (N+1, m, 3), w (N+1, m)."""
    return float(np.nansum(weighted_squared_residuals(mech, q, mbar, w)))


def marker_residual_norms(mech: Mechanics, q: np.ndarray, mbar: np.ndarray) -> np.ndarray:
    """||C_j q_k - mbar_kj|| (m), shape (N+1, m) for the model's m markers; NaN where the marker is
    not measured.  ``q`` (N+1, 36), ``mbar`` (N+1, m, 3) in ``mech.marker_names`` order."""
    sim = (np.asarray(q) @ mech.marker_matrix.T).reshape(len(q), mech.n_markers, 3)
    return np.linalg.norm(sim - mbar, axis=2)
