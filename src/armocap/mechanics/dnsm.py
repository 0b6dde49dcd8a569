"""The discrete null space method in director coordinates: SYMBOLIC construction only.

Paper section 3.2 (eq. 2); docs/method.md#mechanics.  :func:`build_mechanics` turns an
:class:`~armocap.model.arm.ArmModel` into CasADi Functions (built from SX, with named inputs and
outputs) that evaluate ONE node or ONE step, so that the optimal-control code can ``.map()`` them
over a horizon and the numeric code (:mod:`armocap.mechanics.simulate`, :mod:`armocap.mechanics.ik`) can call them.

Conventions (binding, from :mod:`armocap.model.arm`):

* ``q`` in R^36, per body ``b = 0, 1, 2`` (upper arm, forearm, hand)
  ``q[12 b : 12 b + 12] = (phi, d1, d2, d3)``; a body point with body coordinates ``X`` is at
  ``phi + X[0] d1 + X[1] d2 + X[2] d3``.
* Constant mass matrix ``M = diag(m I3, E1 I3, E2 I3, E3 I3)`` per body.
* ``u`` in R^7: incremental rotation parameters (shoulder 3 in world components, elbow about
  n_a and n_b, wrist about n_a and n_b).  ``tau`` in R^7: joint torques in the same layout
  (N m), constant on [t_k, t_{k+1}].

Rotation parametrisation: the Cayley transform
``cay(u) = (I - u^/2)^-1 (I + u^/2) = I + 4 / (4 + |u|^2) (u^ + u^ u^ / 2)``,
an exact rotation about ``u / |u|`` by the angle ``2 atan(|u| / 2)``; rational in ``u`` (no
branch, smooth for automatic differentiation, regular at ``u = 0`` with derivative ``u^``).
Its parameters are not angles: a Cayley parameter of 0.5 turns by 0.490 rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from armocap.errors import ArmocapError
from armocap.model.arm import N_CONSTRAINTS, N_DOF, N_Q, ArmModel

__all__ = ["Mechanics", "base_velocity", "build_mechanics", "cayley", "skew"]


# --------------------------------------------------------------------------- numeric helpers
def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix ``v^`` with ``v^ w = v x w``, shape (3, 3)."""
    x, y, z = np.asarray(v, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def cayley(u: np.ndarray) -> np.ndarray:
    """Numeric Cayley transform: the rotation matrix for the parameters ``u``.

    Parameters
    ----------
    u
        Cayley parameters, shape (3,), dimensionless: the rotation axis times ``2 tan(angle / 2)``.

    Returns
    -------
    numpy.ndarray
        ``I + 4 / (4 + |u|^2) (u^ + u^ u^ / 2)``, shape (3, 3); a rotation by ``2 atan(|u| / 2)``
        rad about ``u / |u|`` (the identity at ``u = 0``).
    """
    u = np.asarray(u, dtype=float)
    w = skew(u)
    return np.eye(3) + 4.0 / (4.0 + u @ u) * (w + 0.5 * w @ w)


# --------------------------------------------------------------------------- symbolic helpers
def _cayley_sx(u: ca.SX) -> ca.SX:
    """Symbolic Cayley transform of ``u`` (3x1 SX), the same formula as :func:`cayley`."""
    w = ca.skew(u)
    return ca.SX.eye(3) + 4.0 / (4.0 + ca.dot(u, u)) * (w + 0.5 * ca.mtimes(w, w))


def _phi(q: ca.SX, b: int) -> ca.SX:
    """Centre of mass of body ``b`` (3x1)."""
    return q[12 * b : 12 * b + 3]


def _frame(q: ca.SX, b: int) -> ca.SX:
    """Director matrix ``[d1 d2 d3]`` of body ``b`` (3x3)."""
    i0 = 12 * b + 3
    return ca.horzcat(q[i0 : i0 + 3], q[i0 + 3 : i0 + 6], q[i0 + 6 : i0 + 9])


def _pack(phis: list[ca.SX], frames: list[ca.SX]) -> ca.SX:
    """Stack (phi_b, d1_b, d2_b, d3_b) of the three bodies into q (36x1)."""
    parts = []
    for phi, frame in zip(phis, frames):
        parts += [phi, frame[:, 0], frame[:, 1], frame[:, 2]]
    return ca.vertcat(*parts)


def _dm(a: np.ndarray) -> ca.DM:
    return ca.DM(np.asarray(a, dtype=float))


@dataclass(frozen=True)
class _Geometry:
    """Body-fixed joint data of the model as CasADi constants (internal)."""

    x_s: ca.DM  # shoulder point, world (3,)
    s_1: ca.DM  # shoulder centre in the upper-arm frame
    e_1: ca.DM  # elbow centre in the upper-arm frame
    e_2: ca.DM  # elbow centre in the forearm frame
    na_e: ca.DM  # elbow n_a in the upper-arm frame
    nb_e: ca.DM  # elbow n_b in the forearm frame
    w_2: ca.DM  # wrist centre in the forearm frame
    w_3: ca.DM  # wrist centre in the hand frame
    na_w: ca.DM  # wrist n_a in the forearm frame
    nb_w: ca.DM  # wrist n_b in the hand frame

    @classmethod
    def of(cls, model: ArmModel) -> _Geometry:
        return cls(
            x_s=_dm(model.shoulder_point),
            s_1=_dm(model.shoulder_child),
            e_1=_dm(model.elbow.parent_point),
            e_2=_dm(model.elbow.child_point),
            na_e=_dm(model.elbow.parent_axis),
            nb_e=_dm(model.elbow.child_axis),
            w_2=_dm(model.wrist.parent_point),
            w_3=_dm(model.wrist.child_point),
            na_w=_dm(model.wrist.parent_axis),
            nb_w=_dm(model.wrist.child_axis),
        )


# --------------------------------------------------------------------------- expressions
def _constraints_expr(q: ca.SX, geo: _Geometry, s: ca.SX | None) -> ca.SX:
    """The 29 holonomic constraints g(q) (docs/method.md#model), in this order.

    Rows 0-17: internal, per body b: 1/2 (d_i . d_i - 1) for i = 1, 2, 3, then d1.d2, d1.d3, d2.d3;
    rows 18-20: shoulder spherical, phi_1 + rho_1 - X_s (fixed shoulder, ``s`` None) or
    phi_1 + rho_1 - s (a prescribed shoulder centre s(t_k), docs/method.md#moving-shoulder); rows 21-24: elbow cardan,
    phi_1 + rho_1e - phi_2 - rho_2e (3) and n_a . n_b (1); rows 25-28: wrist likewise.
    Units: dimensionless (internal, axes) and m (spherical parts).
    """
    rows = []
    frames = [_frame(q, b) for b in range(3)]
    for d in frames:
        rows += [0.5 * (ca.dot(d[:, i], d[:, i]) - 1.0) for i in range(3)]
        rows += [ca.dot(d[:, 0], d[:, 1]), ca.dot(d[:, 0], d[:, 2]), ca.dot(d[:, 1], d[:, 2])]
    d1, d2, d3 = frames
    rows.append(_phi(q, 0) + ca.mtimes(d1, geo.s_1) - (geo.x_s if s is None else s))
    rows.append(_phi(q, 0) + ca.mtimes(d1, geo.e_1) - _phi(q, 1) - ca.mtimes(d2, geo.e_2))
    rows.append(ca.dot(ca.mtimes(d1, geo.na_e), ca.mtimes(d2, geo.nb_e)))
    rows.append(_phi(q, 1) + ca.mtimes(d2, geo.w_2) - _phi(q, 2) - ca.mtimes(d3, geo.w_3))
    rows.append(ca.dot(ca.mtimes(d2, geo.na_w), ca.mtimes(d3, geo.nb_w)))
    return ca.vertcat(*rows)


def _joint_rate_maps(q: ca.SX, geo: _Geometry) -> tuple[list[ca.SX], list[ca.SX]]:
    """Angular velocities Omega_b (3x7) and centre-of-mass velocities V_b (3x7) per body.

    The joint kinematics of P_ext: omega_1 = nu[0:3]; omega_2 = omega_1 + nu[3] n_a + nu[4] n_b
    (elbow axes, world at q); omega_3 = omega_2 + nu[5] n_a + nu[6] n_b (wrist axes); each body's
    centre of mass follows from the velocity of its proximal joint centre,
    phi_dot + omega x rho = joint-point velocity (the fixed shoulder point has none).
    """
    d1, d2, d3 = (_frame(q, b) for b in range(3))
    sel = ca.DM.eye(N_DOF)
    na_e, nb_e = ca.mtimes(d1, geo.na_e), ca.mtimes(d2, geo.nb_e)
    na_w, nb_w = ca.mtimes(d2, geo.na_w), ca.mtimes(d3, geo.nb_w)
    om1 = ca.SX(sel[0:3, :])
    om2 = om1 + ca.mtimes(na_e, sel[3, :]) + ca.mtimes(nb_e, sel[4, :])
    om3 = om2 + ca.mtimes(na_w, sel[5, :]) + ca.mtimes(nb_w, sel[6, :])
    # world vectors from the centres of mass to the joint centres
    r_s1, r_e1, r_e2 = ca.mtimes(d1, geo.s_1), ca.mtimes(d1, geo.e_1), ca.mtimes(d2, geo.e_2)
    r_w2, r_w3 = ca.mtimes(d2, geo.w_2), ca.mtimes(d3, geo.w_3)
    v1 = ca.mtimes(ca.skew(r_s1), om1)  # phi_dot_1 = -omega_1 x r_s1
    v2 = v1 - ca.mtimes(ca.skew(r_e1), om1) + ca.mtimes(ca.skew(r_e2), om2)
    v3 = v2 - ca.mtimes(ca.skew(r_w2), om2) + ca.mtimes(ca.skew(r_w3), om3)
    return [om1, om2, om3], [v1, v2, v3]


def _internal_null_space_expr(q: ca.SX) -> ca.SX:
    """P_int(q), 36x18: per body the twist (phi_dot, omega) -> (phi_dot, omega x d_i)."""
    p = ca.SX.zeros(N_Q, 18)
    for b in range(3):
        d = _frame(q, b)
        p[12 * b : 12 * b + 3, 6 * b : 6 * b + 3] = ca.SX.eye(3)
        for i in range(3):
            r0 = 12 * b + 3 + 3 * i
            p[r0 : r0 + 3, 6 * b + 3 : 6 * b + 6] = -ca.skew(d[:, i])
    return p


def _external_null_space_expr(q: ca.SX, geo: _Geometry) -> ca.SX:
    """P_ext(q), 18x7: the 7 independent rates -> the three twists (phi_dot_b, omega_b)."""
    oms, vs = _joint_rate_maps(q, geo)
    return ca.vertcat(*[ca.vertcat(v, om) for v, om in zip(vs, oms)])


def _null_space_expr(q: ca.SX, geo: _Geometry) -> ca.SX:
    """P(q) = P_int(q) P_ext(q), 36x7, with G(q) P(q) = 0 at admissible q."""
    return ca.mtimes(_internal_null_space_expr(q), _external_null_space_expr(q, geo))


def _reparametrise_expr(u: ca.SX, q: ca.SX, geo: _Geometry, base: tuple[ca.SX, ca.SX] | None) -> ca.SX:
    """Nodal reparametrisation q_next = F_d(u, q) (paper section 3.2; docs/method.md#reparametrisation).

    Upper arm: R_1 = cay(u[0:3]), d_i <- R_1 d_i, phi_1 <- X_s + R_1 (phi_1 - X_s) for the fixed
    shoulder (``base`` None); for a prescribed shoulder centre, ``base`` = (s_k, s_k+1) and
    phi_1 <- s_k+1 + R_1 (phi_1 - s_k): every body moves with the base by s_k+1 - s_k on top of
    the rotation about the shoulder point, so a pose whose shoulder point is s_k goes to one whose
    shoulder point is s_k+1 (docs/method.md#moving-shoulder).  The same form as the fixed
    shoulder's, so that the NLP's Jacobian has the same sparsity (the solver's work is the same).
    Forearm: R_2 = R_1 cay(u[3] n_a) cay(u[4] n_b) with the elbow axes n_a, n_b taken (world) at
    q, d_i <- R_2 d_i, phi_2 from the elbow's spherical constraint.  Hand: R_3 = R_2
    cay(u[5] n_a) cay(u[6] n_b) with the wrist axes at q, phi_3 from the wrist's constraint.
    The order matters: with R_2 = R_1 A B (A about n_a, B about n_b), the new axes are
    R_1 n_a and R_1 A n_b, and n_a . A n_b = n_a . n_b = 0 exactly.  Any u keeps an admissible q
    admissible; F_d does not repair a q that violates g.
    """
    d1, d2, d3 = (_frame(q, b) for b in range(3))
    r1 = _cayley_sx(u[0:3])
    r2 = ca.mtimes(
        [r1, _cayley_sx(u[3] * ca.mtimes(d1, geo.na_e)), _cayley_sx(u[4] * ca.mtimes(d2, geo.nb_e))]
    )
    r3 = ca.mtimes(
        [r2, _cayley_sx(u[5] * ca.mtimes(d2, geo.na_w)), _cayley_sx(u[6] * ca.mtimes(d3, geo.nb_w))]
    )
    f1, f2, f3 = ca.mtimes(r1, d1), ca.mtimes(r2, d2), ca.mtimes(r3, d3)
    if base is None:
        phi1 = geo.x_s + ca.mtimes(r1, _phi(q, 0) - geo.x_s)
    else:
        phi1 = base[1] + ca.mtimes(r1, _phi(q, 0) - base[0])
    phi2 = phi1 + ca.mtimes(f1, geo.e_1) - ca.mtimes(f2, geo.e_2)
    phi3 = phi2 + ca.mtimes(f2, geo.w_2) - ca.mtimes(f3, geo.w_3)
    return _pack([phi1, phi2, phi3], [f1, f2, f3])


def _input_matrix_expr(q: ca.SX, geo: _Geometry) -> ca.SX:
    """B^T(q), 36x7: joint torques tau (N m) -> redundant forces on q.

    Net torque per body: upper arm m_1 = tau_s - m_e, forearm m_2 = m_e - m_w, hand m_3 = m_w,
    with tau_s = tau[0:3] (world), m_e = tau[3] n_a + tau[4] n_b (elbow axes), m_w likewise
    (wrist axes).  A torque m on a body enters as f_phi = 0 and f_{d_i} = 1/2 m x d_i, so that
    sum_i d_i x f_{d_i} = m; then P^T B^T = I_7 at admissible q.
    """
    d1, d2, d3 = (_frame(q, b) for b in range(3))
    sel = ca.DM.eye(N_DOF)
    tau_s = ca.SX(sel[0:3, :])
    m_e = ca.mtimes(ca.mtimes(d1, geo.na_e), sel[3, :]) + ca.mtimes(ca.mtimes(d2, geo.nb_e), sel[4, :])
    m_w = ca.mtimes(ca.mtimes(d2, geo.na_w), sel[5, :]) + ca.mtimes(ca.mtimes(d3, geo.nb_w), sel[6, :])
    torques = [tau_s - m_e, m_e - m_w, m_w]
    bt = ca.SX.zeros(N_Q, N_DOF)
    for b, (d, m) in enumerate(zip((d1, d2, d3), torques)):
        for i in range(3):
            r0 = 12 * b + 3 + 3 * i
            bt[r0 : r0 + 3, :] = -0.5 * ca.mtimes(ca.skew(d[:, i]), m)  # 1/2 m x d_i
    return bt


def _potential_expr(q: ca.SX, gravity_force: np.ndarray) -> ca.SX:
    """V(q) = -sum_b m_b g . phi_b (J), linear in q: V = -w . q with w the gravity force."""
    return -ca.dot(_dm(gravity_force), q)


def _discrete_lagrangian_expr(
    q0: ca.SX, q1: ca.SX, mass_diagonal: np.ndarray, gravity_force: np.ndarray, h: float
) -> ca.SX:
    """L_d(q0, q1) = h/2 v^T M v - h/2 (V(q0) + V(q1)), v = (q1 - q0) / h (J s)."""
    v = (q1 - q0) / h
    kinetic = 0.5 * ca.dot(v, _dm(mass_diagonal) * v)
    return h * kinetic - 0.5 * h * (_potential_expr(q0, gravity_force) + _potential_expr(q1, gravity_force))


# --------------------------------------------------------------------------- the container
@dataclass(frozen=True, eq=False)
class Mechanics:
    """The model's one-node and one-step CasADi Functions and numeric constants.

    All Functions are SXFunctions of column vectors: ``q*`` (36), ``u`` (7), ``tau*`` (7),
    ``p0`` (36), ``s``, ``s_next`` (3: the shoulder centre at the node, at the next node; m).
    Inputs -> outputs (shapes):

    ``constraints``          q, s -> g (29)
    ``constraint_jacobian``  q -> G (29x36)
    ``null_space``           q -> P (36x7)
    ``reparametrise``        u, q, s, s_next -> q_next (36)                (F_d)
    ``reparametrise_jacobian`` u, q, s, s_next -> q_next (36), dq_du (36x7) (F_d, dF_d/du)
    ``input_matrix``         q -> BT (36x7)                                (B^T)
    ``discrete_lagrangian``  q, q_next -> L_d (1)                          (J s)
    ``del_residual``         q_prev, q, q_next, tau_prev, tau -> r (7)     (eq. 2, N m s)
    ``start_residual``       q0, q1, tau0, p0 -> r (7)                     (discrete Legendre)
    ``del_step``             u, q_prev, q, tau_prev, tau, s, s_next -> r (7), dr_du (7x7), q_next (36)
    ``start_step``           u, q0, tau0, p0, s, s_next -> r (7), dr_du (7x7), q_next (36)
    ``marker_positions``     q -> m (3 n_markers, stacked x, y, z per marker in marker_names order)
    ``joint_centres``        q -> shoulder, elbow, wrist (3 each)
    ``energy``               q, q_next -> T, V, E (1 each, J)
    ``angular_momentum``     q, q_next -> L (3, N m s, about the fixed shoulder point X_s)

    The shoulder inputs: with the fixed shoulder of the paper (``moving`` false) ``s`` and
    ``s_next`` are accepted and IGNORED (the Functions use X_s, the model's ``shoulder_point``,
    exactly as before), so that every caller passes the shoulder path the same way; with a
    prescribed shoulder centre (``moving`` true, docs/method.md#moving-shoulder) they are the
    shoulder centre s(t_k), s(t_{k+1}) of the data.  G, P, B^T, L_d and eq. 2 do not depend on
    s: the base's motion enters through q only.

    Attributes
    ----------
    model
        The model the Functions were built from.
    h
        Time step (s).
    moving
        Whether the shoulder centre is prescribed data s(t) (the model's ``shoulder_mode`` is
        ``moving``) rather than the fixed point X_s.
    shoulder_point
        X_s, the model's shoulder point (m), shape (3,): the fixed shoulder, or s(t_0).
    mass_diagonal
        Diagonal of the constant mass matrix M, shape (36,) (kg, kg m^2).
    gravity_force
        Generalised gravity force w = -dV/dq, shape (36,) (N): m_b g on each phi_b.
    marker_names
        Order of the markers in ``marker_positions`` and ``marker_matrix``.
    marker_matrix
        Constant C, shape (3 n_markers, 36), with C q the stacked marker positions (m).
    marker_weights
        The model's marker weights w_j >= 0 in ``marker_names`` order, shape (n_markers,): the
        weight of each marker in every residual sum (IK, the marker fit, eq. 5).
    joint_centre_matrix
        Constant, shape (9, 36): q -> shoulder, elbow, wrist centres (m).
    """

    model: ArmModel
    h: float
    moving: bool
    shoulder_point: np.ndarray
    mass_diagonal: np.ndarray
    gravity_force: np.ndarray
    marker_names: tuple[str, ...]
    marker_matrix: np.ndarray
    marker_weights: np.ndarray
    joint_centre_matrix: np.ndarray
    constraints: ca.Function
    constraint_jacobian: ca.Function
    null_space: ca.Function
    reparametrise: ca.Function
    reparametrise_jacobian: ca.Function
    input_matrix: ca.Function
    discrete_lagrangian: ca.Function
    del_residual: ca.Function
    start_residual: ca.Function
    del_step: ca.Function
    start_step: ca.Function
    marker_positions: ca.Function
    joint_centres: ca.Function
    energy: ca.Function
    angular_momentum: ca.Function

    @property
    def n_markers(self) -> int:
        """The number of model markers m (any set: the model's)."""
        return len(self.marker_names)

    def shoulder_path(self, shoulder: np.ndarray | None, n_nodes: int) -> np.ndarray:
        """The shoulder centre at each of ``n_nodes`` nodes (m), shape (n_nodes, 3).

        ``shoulder``: the prescribed path s(t_k), shape (n_nodes, 3), or None for a fixed
        shoulder (X_s at every node).  A moving shoulder needs its path.
        """
        if shoulder is None:
            if self.moving:
                raise ArmocapError(
                    "this model's shoulder moves (shoulder mode 'moving'): its path s(t) is needed",
                    field="shoulder",
                )
            return np.tile(self.shoulder_point, (n_nodes, 1))
        path = np.asarray(shoulder, dtype=float)
        if path.shape != (n_nodes, 3) or not np.isfinite(path).all():
            raise ArmocapError(
                f"the shoulder path must be {n_nodes} finite points, shape ({n_nodes}, 3); got "
                f"shape {path.shape}" + ("" if np.isfinite(path).all() else " with NaN"),
                field="shoulder",
            )
        return path

    def rest_momentum(self, base_velocity: np.ndarray | None = None) -> np.ndarray:
        """p_0 of an arm at rest relative to its shoulder, shape (36,) (N s).

        At rest on a fixed shoulder p_0 = 0 (eq. 3).  On a shoulder moving with velocity
        ``base_velocity`` (m/s, shape (3,)) every body translates with it: p_0 = M v_0 with v_0
        the base velocity on each centre of mass and zero director rates.
        """
        p0 = np.zeros(N_Q)
        if base_velocity is None:
            return p0
        v = np.asarray(base_velocity, dtype=float)
        for b in range(3):
            p0[12 * b : 12 * b + 3] = self.mass_diagonal[12 * b] * v
        return p0


def base_velocity(path: np.ndarray, h: float) -> np.ndarray:
    """The shoulder centre's velocity at the first node (m/s), shape (3,).

    The one-sided three-point difference (-3 s_0 + 4 s_1 - s_2) / (2 h), exact for a path
    quadratic in time (so for constant velocity and constant acceleration); with two nodes only,
    the forward difference.
    """
    s = np.asarray(path, dtype=float)
    if len(s) >= 3:
        return (-3.0 * s[0] + 4.0 * s[1] - s[2]) / (2.0 * h)
    return (s[1] - s[0]) / h


def build_mechanics(model: ArmModel, h: float = 0.01) -> Mechanics:
    """Build every one-step Function of the discrete null space method for ``model``.

    Parameters
    ----------
    model
        The arm (geometry, inertia, joints, markers, gravity).
    h
        Time step (s), > 0.

    Returns
    -------
    Mechanics
        Frozen container of the CasADi Functions and constants (see :class:`Mechanics`).
    """
    h = float(h)
    if not h > 0.0:
        raise ValueError(f"the time step h must be positive, got {h}")
    geo = _Geometry.of(model)
    mdiag = model.mass_matrix_diagonal()
    wgrav = np.zeros(N_Q)
    for b, body in enumerate(model.bodies):
        wgrav[12 * b : 12 * b + 3] = body.mass * np.asarray(model.gravity, dtype=float)
    c_markers = model.marker_matrix()
    c_joints = model.joint_centre_matrix()

    q, q_prev, q_next = ca.SX.sym("q", N_Q), ca.SX.sym("q_prev", N_Q), ca.SX.sym("q_next", N_Q)
    u = ca.SX.sym("u", N_DOF)
    tau, tau_prev = ca.SX.sym("tau", N_DOF), ca.SX.sym("tau_prev", N_DOF)
    p0 = ca.SX.sym("p0", N_Q)
    s, s_next = ca.SX.sym("s", 3), ca.SX.sym("s_next", 3)
    moving = model.shoulder_mode == "moving"

    g = _constraints_expr(q, geo, s if moving else None)
    assert g.shape[0] == N_CONSTRAINTS
    p_mat = _null_space_expr(q, geo)
    bt = _input_matrix_expr(q, geo)
    f_d = _reparametrise_expr(u, q, geo, (s, s_next) if moving else None)

    def lag(a: ca.SX, b: ca.SX) -> ca.SX:
        return _discrete_lagrangian_expr(a, b, mdiag, wgrav, h)

    # D1 L_d(q, q_next) and D2 L_d(q_prev, q), by differentiation of the definition.
    d1_l = ca.gradient(lag(q, q_next), q)
    d2_l = ca.gradient(lag(q_prev, q), q)
    # eq. 2: P^T(q_k) [D2 L_d(q_{k-1}, q_k) + D1 L_d(q_k, q_{k+1}) + f_{k-1}^+ + f_k^-] = 0,
    # with f_{k-1}^+ + f_k^- = h/2 B^T(q_k) (tau_{k-1} + tau_k).
    r_del = ca.mtimes(p_mat.T, d2_l + d1_l + 0.5 * h * ca.mtimes(bt, tau_prev + tau))
    # start: P^T(q_0) [p_0 + D1 L_d(q_0, q_1) + h/2 B^T(q_0) tau_0] = 0.
    r_start = ca.mtimes(p_mat.T, p0 + d1_l + 0.5 * h * ca.mtimes(bt, tau))

    f = ca.Function
    del_residual = f(
        "del_residual", [q_prev, q, q_next, tau_prev, tau], [r_del],
        ["q_prev", "q", "q_next", "tau_prev", "tau"], ["r"],
    )  # fmt: skip
    start_residual = f("start_residual", [q, q_next, tau, p0], [r_start], ["q0", "q1", "tau0", "p0"], ["r"])

    # Newton residuals in terms of u (q_next = F_d(u, q)) with their exact Jacobians.
    r_del_u = ca.substitute(r_del, q_next, f_d)
    r_start_u = ca.substitute(r_start, q_next, f_d)
    del_step = f(
        "del_step", [u, q_prev, q, tau_prev, tau, s, s_next],
        [r_del_u, ca.densify(ca.jacobian(r_del_u, u)), f_d],
        ["u", "q_prev", "q", "tau_prev", "tau", "s", "s_next"], ["r", "dr_du", "q_next"],
    )  # fmt: skip
    start_step = f(
        "start_step", [u, q, tau, p0, s, s_next], [r_start_u, ca.densify(ca.jacobian(r_start_u, u)), f_d],
        ["u", "q0", "tau0", "p0", "s", "s_next"], ["r", "dr_du", "q_next"],
    )  # fmt: skip

    # Discrete energy of the step (q_k, q_{k+1}): T_d = 1/2 v^T M v with v = (q_{k+1} - q_k)/h,
    # V_d = (V(q_k) + V(q_{k+1}))/2, so that L_d = h (T_d - V_d); E_d = T_d + V_d.
    v = (q_next - q) / h
    t_d = 0.5 * ca.dot(v, _dm(mdiag) * v)
    v_d = 0.5 * (_potential_expr(q, wgrav) + _potential_expr(q_next, wgrav))
    # Discrete momentum map about X_s (Noether, rotations about X_s): J = sum x_k x M (x_{k+1}-x_k)/h
    # over x = phi_b - X_s and d_i_b, i.e. the rotational part of p_k^- = -D1 L_d(q_k, q_{k+1}).
    ang = ca.SX.zeros(3)
    for b in range(3):
        i0 = 12 * b
        ang += ca.cross(_phi(q, b) - geo.x_s, mdiag[i0] * v[i0 : i0 + 3])
        for i in range(3):
            j0 = i0 + 3 + 3 * i
            ang += ca.cross(q[j0 : j0 + 3], mdiag[j0] * v[j0 : j0 + 3])

    cm = _dm(c_markers)
    cj = _dm(c_joints)
    return Mechanics(
        model=model,
        h=h,
        moving=moving,
        shoulder_point=np.asarray(model.shoulder_point, dtype=float).copy(),
        mass_diagonal=mdiag,
        gravity_force=wgrav,
        marker_names=tuple(model.marker_names),
        marker_matrix=c_markers,
        marker_weights=model.marker_weights,
        joint_centre_matrix=c_joints,
        constraints=f("constraints", [q, s], [g], ["q", "s"], ["g"]),
        constraint_jacobian=f("constraint_jacobian", [q], [ca.jacobian(g, q)], ["q"], ["G"]),
        null_space=f("null_space", [q], [p_mat], ["q"], ["P"]),
        reparametrise=f("reparametrise", [u, q, s, s_next], [f_d], ["u", "q", "s", "s_next"], ["q_next"]),
        reparametrise_jacobian=f(
            "reparametrise_jacobian",
            [u, q, s, s_next],
            [f_d, ca.jacobian(f_d, u)],
            ["u", "q", "s", "s_next"],
            ["q_next", "dq_du"],
        ),
        input_matrix=f("input_matrix", [q], [bt], ["q"], ["BT"]),
        discrete_lagrangian=f("discrete_lagrangian", [q, q_next], [lag(q, q_next)], ["q", "q_next"], ["L_d"]),
        del_residual=del_residual,
        start_residual=start_residual,
        del_step=del_step,
        start_step=start_step,
        marker_positions=f("marker_positions", [q], [ca.mtimes(cm, q)], ["q"], ["m"]),
        joint_centres=f(
            "joint_centres",
            [q],
            [ca.mtimes(cj[3 * i : 3 * i + 3, :], q) for i in range(3)],
            ["q"],
            ["shoulder", "elbow", "wrist"],
        ),
        energy=f("energy", [q, q_next], [t_d, v_d, t_d + v_d], ["q", "q_next"], ["T", "V", "E"]),
        angular_momentum=f("angular_momentum", [q, q_next], [ang], ["q", "q_next"], ["L"]),
    )
