"""The discrete null space method: exact identities, conservation laws and the order of accuracy.

Tolerances: identities that hold exactly in exact arithmetic (G P = 0, g(F_d(u, q)) = 0,
P^T B^T = I_7) are checked to 1e-12, a few hundred round-off units for entries of order 1.
Conservation and convergence come from one call of :func:`run_checks` (a real 10 s run).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from armocap.errors import ArmocapError
from armocap.mechanics.dnsm import Mechanics, build_mechanics, cayley
from armocap.mechanics.simulate import random_admissible_configuration, random_velocity, simulate
from armocap.mechanics.verification import ChecksResult, run_checks
from armocap.model.arm import N_CONSTRAINTS, N_DOF, N_Q, body_point, directors
from conftest import make_arm_model

SEEDS = [0, 1, 2, 3, 4]


def arr(x) -> np.ndarray:
    return np.asarray(x, dtype=float)


def fixed_step(mech: Mechanics, u: np.ndarray, q: np.ndarray) -> np.ndarray:
    """F_d(u, q) on the fixed shoulder (its two base positions are X_s), shape (36,)."""
    xs = mech.shoulder_point
    return arr(mech.reparametrise(u, q, xs, xs)).ravel()


@pytest.fixture(scope="module")
def mech() -> Mechanics:
    return build_mechanics(make_arm_model(), h=0.01)


@pytest.fixture(scope="module")
def checks() -> ChecksResult:
    return run_checks(make_arm_model(), seed=0, h=0.01, duration=10.0)


def central_differences(fun, x: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """Jacobian of fun at x by central differences, one column per coordinate of x."""
    cols = [(arr(fun(x + eps * e)) - arr(fun(x - eps * e))).ravel() / (2 * eps) for e in np.eye(x.size)]
    return np.column_stack(cols)


def configurations(mech: Mechanics) -> list[np.ndarray]:
    return [random_admissible_configuration(mech, np.random.default_rng(s), 0.5) for s in SEEDS]


# ---------------------------------------------------------------- rotations
def test_cayley_is_an_exact_rotation_by_two_arctan_half_norm() -> None:
    rng = np.random.default_rng(3)
    for _ in range(5):
        u = rng.normal(size=3)
        r = cayley(u)
        assert np.allclose(r.T @ r, np.eye(3), atol=1e-14)
        assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-14)
        assert np.allclose(r @ u, u, atol=1e-14)  # the axis is u
        angle = np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1))
        assert angle == pytest.approx(2 * np.arctan(np.linalg.norm(u) / 2), abs=1e-12)
    assert np.array_equal(cayley(np.zeros(3)), np.eye(3))


def test_reparametrise_turns_the_upper_arm_by_cayley(mech: Mechanics) -> None:
    q0 = mech.model.q0
    u = np.array([0.2, -0.3, 0.1, 0, 0, 0, 0])
    q1 = fixed_step(mech, u, q0)
    assert np.allclose(directors(q1, 0), cayley(u[:3]) @ directors(q0, 0), atol=1e-15)
    # elbow and wrist fixed: the whole arm turns rigidly about the shoulder point
    xs = mech.model.shoulder_point
    for b in range(3):
        phi0, phi1 = q0[12 * b : 12 * b + 3], q1[12 * b : 12 * b + 3]
        assert np.allclose(phi1 - xs, cayley(u[:3]) @ (phi0 - xs), atol=1e-15)


# ---------------------------------------------------------------- constraints and null space
def test_constraints_vanish_at_the_model_pose(mech: Mechanics) -> None:
    g = arr(mech.constraints(mech.model.q0, mech.shoulder_point)).ravel()
    assert g.shape == (N_CONSTRAINTS,)
    assert np.abs(g).max() < 1e-12


def test_null_space_is_annihilated_by_the_constraint_jacobian(mech: Mechanics) -> None:
    for q in configurations(mech):
        big_g, p = arr(mech.constraint_jacobian(q)), arr(mech.null_space(q))
        assert big_g.shape == (N_CONSTRAINTS, N_Q) and p.shape == (N_Q, N_DOF)
        assert np.abs(big_g @ p).max() < 1e-12
        assert np.linalg.matrix_rank(p) == N_DOF
        assert np.linalg.matrix_rank(big_g) == N_CONSTRAINTS
        assert np.linalg.svd(p, compute_uv=False).min() > 0.1  # far from rank deficient


def test_reparametrise_keeps_every_constraint(mech: Mechanics) -> None:
    for seed, q in zip(SEEDS, configurations(mech)):
        rng = np.random.default_rng(100 + seed)
        for _ in range(10):
            u = rng.uniform(-0.5, 0.5, N_DOF)
            q_next = fixed_step(mech, u, q)
            assert np.abs(arr(mech.constraints(q_next, mech.shoulder_point))).max() < 1e-12
            assert np.abs(q_next - q).max() > 1e-3  # it moved


def test_repeated_reparametrisation_stays_admissible(mech: Mechanics) -> None:
    rng = np.random.default_rng(5)
    q = mech.model.q0
    for _ in range(200):
        q = fixed_step(mech, rng.uniform(-0.5, 0.5, N_DOF), q)
    assert np.abs(arr(mech.constraints(q, mech.shoulder_point))).max() < 1e-12


def test_reparametrise_has_the_null_space_as_derivative_at_zero(mech: Mechanics) -> None:
    # dF_d/du (0, q) = P(q): the 7 rates of P and the 7 increments of F_d are the same coordinates
    for q in configurations(mech)[:2]:
        jac = central_differences(lambda u, q=q: fixed_step(mech, u, q), np.zeros(N_DOF))
        assert np.abs(jac - arr(mech.null_space(q))).max() < 1e-8


def test_constraint_jacobian_equals_finite_differences(mech: Mechanics) -> None:
    # g is quadratic, so central differences are exact up to round-off (about 1e-16 / eps)
    q = configurations(mech)[1]
    fd = central_differences(lambda x: mech.constraints(x, mech.shoulder_point), q)
    assert np.abs(fd - arr(mech.constraint_jacobian(q))).max() < 1e-8


# ---------------------------------------------------------------- forces
def test_input_matrix_is_dual_to_the_null_space(mech: Mechanics) -> None:
    for q in configurations(mech):
        bt = arr(mech.input_matrix(q))
        assert np.abs(arr(mech.null_space(q)).T @ bt - np.eye(N_DOF)).max() < 1e-12
        assert np.abs(bt[[0, 1, 2, 12, 13, 14, 24, 25, 26]]).max() == 0.0  # no force on phi


def test_input_matrix_gives_each_body_its_net_joint_torque(mech: Mechanics) -> None:
    model = mech.model
    q = configurations(mech)[2]
    tau = np.array([0.3, -0.2, 0.5, 1.1, -0.7, 0.4, 0.25])
    f = arr(mech.input_matrix(q)) @ tau
    d = [directors(q, b) for b in range(3)]
    m_e = tau[3] * d[0] @ model.elbow.parent_axis + tau[4] * d[1] @ model.elbow.child_axis
    m_w = tau[5] * d[1] @ model.wrist.parent_axis + tau[6] * d[2] @ model.wrist.child_axis
    for b, expected in enumerate([tau[:3] - m_e, m_e - m_w, m_w]):
        net = sum(np.cross(d[b][:, i], f[12 * b + 3 + 3 * i : 12 * b + 6 + 3 * i]) for i in range(3))
        assert np.allclose(net, expected, atol=1e-14)


# ---------------------------------------------------------------- markers and joints
def test_markers_are_a_constant_linear_map(mech: Mechanics) -> None:
    model = mech.model
    assert mech.marker_names == model.marker_names
    for q in configurations(mech)[:3]:
        m = arr(mech.marker_positions(q)).ravel()
        assert np.allclose(m, mech.marker_matrix @ q, atol=1e-15)
        for j, name in enumerate(mech.marker_names):
            site = model.markers[name]
            assert np.allclose(m[3 * j : 3 * j + 3], body_point(q, site.body, site.local), atol=1e-15)
    # the map is linear: f(a q1 + b q2) = a f(q1) + b f(q2) for any (even inadmissible) q
    q1, q2 = configurations(mech)[:2]
    lhs = arr(mech.marker_positions(2.0 * q1 - 0.5 * q2)).ravel()
    rhs = 2.0 * arr(mech.marker_positions(q1)).ravel() - 0.5 * arr(mech.marker_positions(q2)).ravel()
    assert np.allclose(lhs, rhs, atol=1e-14)


def test_joint_centres_agree_with_the_model(mech: Mechanics) -> None:
    q = configurations(mech)[3]
    out = mech.joint_centres(q=q)
    for name, x in mech.model.joint_centres(q).items():
        assert np.allclose(arr(out[name]).ravel(), x, atol=1e-15)
    assert np.allclose(arr(out["shoulder"]).ravel(), mech.model.shoulder_point, atol=1e-14)
    elbow_from_upper_arm = body_point(q, 0, mech.model.elbow.parent_point)
    assert np.allclose(arr(out["elbow"]).ravel(), elbow_from_upper_arm, atol=1e-14)


# ---------------------------------------------------------------- discrete equations
def test_del_residual_equals_the_explicit_formula(mech: Mechanics) -> None:
    # eq. 2 with D2 L_d(q_{k-1}, q_k) = M (q_k - q_{k-1}) / h + h/2 w and
    # D1 L_d(q_k, q_{k+1}) = -M (q_{k+1} - q_k) / h + h/2 w, w = -dV/dq (gravity force)
    rng = np.random.default_rng(11)
    qa = configurations(mech)[0]
    qb = fixed_step(mech, rng.uniform(-0.05, 0.05, N_DOF), qa)
    qc = fixed_step(mech, rng.uniform(-0.05, 0.05, N_DOF), qb)
    ta, tb = rng.normal(size=N_DOF), rng.normal(size=N_DOF)
    h, m, w = mech.h, mech.mass_diagonal, mech.gravity_force
    p, bt = arr(mech.null_space(qb)), arr(mech.input_matrix(qb))
    expected = p.T @ (m * (qb - qa) / h - m * (qc - qb) / h + h * w + 0.5 * h * bt @ (ta + tb))
    assert np.allclose(arr(mech.del_residual(qa, qb, qc, ta, tb)).ravel(), expected, atol=1e-13)
    p0 = rng.normal(size=N_Q)
    expected0 = arr(mech.null_space(qa)).T @ (
        p0 - m * (qb - qa) / h + 0.5 * h * w + 0.5 * h * arr(mech.input_matrix(qa)) @ ta
    )
    assert np.allclose(arr(mech.start_residual(qa, qb, ta, p0)).ravel(), expected0, atol=1e-13)


def test_odd_even_torque_mode_is_invisible_to_eq_2(mech: Mechanics) -> None:
    # adding (-1)^k c to tau_k: tau_{k-1} + tau_k is unchanged, so eq. 2 is, for k >= 1
    rng = np.random.default_rng(12)
    qa = configurations(mech)[1]
    qb = fixed_step(mech, rng.uniform(-0.05, 0.05, N_DOF), qa)
    qc = fixed_step(mech, rng.uniform(-0.05, 0.05, N_DOF), qb)
    ta, tb, c = rng.normal(size=N_DOF), rng.normal(size=N_DOF), 5.0 * rng.normal(size=N_DOF)
    for k in (1, 2):
        sign = (-1.0) ** k
        r0 = arr(mech.del_residual(qa, qb, qc, ta, tb))
        r1 = arr(mech.del_residual(qa, qb, qc, ta - sign * c, tb + sign * c))
        assert np.abs(r1 - r0).max() < 1e-14
    # only the start condition sees it
    p0 = np.zeros(N_Q)
    diff = arr(mech.start_residual(qa, qb, ta + c, p0)) - arr(mech.start_residual(qa, qb, ta, p0))
    assert np.allclose(diff.ravel(), 0.5 * mech.h * c, atol=1e-13)  # P^T B^T = I


def test_one_step_functions_map_over_a_horizon(mech: Mechanics) -> None:
    n = 4
    rng = np.random.default_rng(13)
    qs = [mech.model.q0]
    for _ in range(n + 1):
        qs.append(fixed_step(mech, rng.uniform(-0.05, 0.05, N_DOF), qs[-1]))
    q = np.column_stack(qs)
    taus = rng.normal(size=(N_DOF, n + 1))
    mapped = arr(
        mech.del_residual.map(n)(q[:, :n], q[:, 1 : n + 1], q[:, 2 : n + 2], taus[:, :n], taus[:, 1:])
    )
    for k in range(n):
        single = arr(mech.del_residual(q[:, k], q[:, k + 1], q[:, k + 2], taus[:, k], taus[:, k + 1])).ravel()
        assert np.allclose(mapped[:, k], single, atol=1e-15)


# ---------------------------------------------------------------- simulation
def test_rest_without_gravity_or_torque_stays_at_rest() -> None:
    mech = build_mechanics(make_arm_model(gravity=(0.0, 0.0, 0.0)), h=0.01)
    sim = simulate(mech, mech.model.q0, np.zeros((20, N_DOF)))
    assert np.abs(sim.q - mech.model.q0).max() < 1e-15
    assert sim.status == "converged"


def test_newton_failure_names_the_step(mech: Mechanics) -> None:
    with pytest.raises(ArmocapError, match="step 0"):
        simulate(mech, mech.model.q0, np.zeros((3, N_DOF)), max_iter=0)
    taus = np.zeros((30, N_DOF))
    taus[10:, 5] = 50.0  # 50 N m on the hand: the wrist outruns h = 0.01 within a few steps
    with pytest.raises(ArmocapError, match=r"step \d+ \(solving for q_\d+\)"):
        simulate(mech, mech.model.q0, taus)


def test_simulate_meets_its_tolerance_and_keeps_the_constraints(mech: Mechanics) -> None:
    rng = np.random.default_rng(21)
    v0 = random_velocity(mech, mech.model.q0, rng, 1.0)
    assert np.abs(arr(mech.constraint_jacobian(mech.model.q0)) @ v0).max() < 1e-12
    taus = 0.1 * rng.normal(size=(40, N_DOF))
    sim = simulate(mech, mech.model.q0, taus, v0=v0, tol=1e-12)
    assert sim.q.shape == (41, N_Q) and sim.u.shape == (40, N_DOF)
    assert sim.residuals.max() <= 1e-12 and sim.iterations.max() <= 5
    for k in range(1, 40):
        r = arr(mech.del_residual(sim.q[k - 1], sim.q[k], sim.q[k + 1], taus[k - 1], taus[k]))
        assert np.abs(r).max() < 1e-10
        assert np.abs(arr(mech.constraints(sim.q[k + 1], mech.shoulder_point))).max() < 1e-12


def test_free_motion_conserves_angular_momentum(checks: ChecksResult) -> None:
    s = checks.summary
    assert s["duration"] == 10.0 and len(checks.free) == 1001
    ang = checks.free_series[["L_x", "L_y", "L_z"]].to_numpy()
    assert np.linalg.norm(ang[0]) > 1e-2  # a real rotation, not a trivial zero
    assert s["angular_momentum_drift_free"] < 1e-10


def test_free_motion_energy_is_bounded_without_drift(checks: ChecksResult) -> None:
    # Criterion: (i) the range of E over 10 s is below 0.5 % of E_0; (ii) the largest error
    # |E_k - E_0| of the last second does not exceed that of the first nine seconds (a drift puts
    # its largest error at the end; a first-versus-last-second comparison is no test here, since
    # this trajectory moves slowest, and errs least, in its first second); (iii) a least-squares
    # line through E_k - E_0 moves by less than half the range over the 10 s.
    ser = checks.free_series
    err = (ser["E"] - ser["E"].iloc[0]).to_numpy() / abs(ser["E"].iloc[0])
    t = ser["t"].to_numpy()
    assert checks.summary["energy_error_range_free"] < 5e-3
    assert np.abs(err[t > 9.0]).max() <= np.abs(err[t <= 9.0]).max()
    slope = np.polyfit(t, err, 1)[0]
    assert abs(slope) * 10.0 < 0.5 * np.ptp(err)


def test_motion_with_gravity_has_bounded_energy(checks: ChecksResult) -> None:
    # The passive arm under gravity swings and whips (hand up to about 100 rad/s): bounded means
    # the energy error stays below 10 % of the largest kinetic energy, with no growth at the end.
    ser = checks.gravity_series
    err = (ser["E"] - ser["E"].iloc[0]).to_numpy()
    t = ser["t"].to_numpy()
    assert np.ptp(err) < 0.1 * ser["T"].max()
    assert np.abs(err[t > 9.0]).max() <= np.abs(err[t <= 9.0]).max()
    # rotations about the vertical through the shoulder remain a symmetry
    assert checks.summary["vertical_angular_momentum_drift_gravity"] < 1e-10


def test_constraints_hold_along_both_runs(checks: ChecksResult) -> None:
    assert checks.summary["max_constraint_violation"] < 1e-12


def test_del_residual_at_every_accepted_step(checks: ChecksResult) -> None:
    for ser in (checks.free_series, checks.gravity_series):
        assert ser["del_residual"].max() < 1e-10
    assert checks.summary["max_del_residual"] < 1e-10


def test_observed_order_is_two(checks: ChecksResult) -> None:
    conv = checks.convergence
    assert list(conv["h"]) == pytest.approx([0.01 / 2**i for i in range(5)])
    assert checks.summary["observed_order"] == pytest.approx(2.0, abs=0.15)
    assert np.all(np.diff(conv["error"].to_numpy()) < 0)


def test_trajectory_tables(checks: ChecksResult) -> None:
    assert list(checks.free.columns) == ["t"] + [f"q{i}" for i in range(N_Q)]
    assert checks.free["t"].iloc[-1] == pytest.approx(10.0)
    assert checks.gravity["t"].iloc[-1] == pytest.approx(10.0)
    assert dataclasses.is_dataclass(checks)


def test_a_passive_run_that_loses_its_solution_runs_again_at_half_the_step(monkeypatch) -> None:
    """Where Newton loses the chaotic passive arm's solution (at a step that depends on the
    machine's last bits), the run is repeated at h/2, then h/4, each retry recorded; a third
    failure is the error naming mechanics_checks.h."""
    import armocap.mechanics.verification as verification
    from armocap.errors import ArmocapError

    real = verification.simulate
    failing = {0.005}

    def flaky(mech, q0, taus, **kwargs):  # the passive runs of 0.2 s, not the step-size study's
        if mech.h in failing and len(taus) == round(0.2 / mech.h):
            raise ArmocapError("simulation step 9: Newton's method did not reach the residual tolerance")
        return real(mech, q0, taus, **kwargs)

    monkeypatch.setattr(verification, "simulate", flaky)
    checks = run_checks(make_arm_model(), seed=0, h=0.01, duration=0.2, study_levels=2, reference_factor=4)
    assert checks.summary["gravity_h"] == 0.0025 and checks.summary["free_h"] == 0.01
    (note,) = checks.summary["retries"]
    assert note.startswith(
        "(b) free motion with gravity lost its solution at h = 0.005 s (seed 0: simulation step 9"
    )
    assert note.endswith("run again at h = 0.0025 s")
    assert len(checks.gravity) == 81 and len(checks.free) == 21  # 0.2 s at 2.5 ms and at 10 ms
    assert checks.summary["max_constraint_violation"] < 1e-12
    failing |= {0.0025, 0.00125}
    with pytest.raises(
        ArmocapError, match=r"at h = 0.00125 s \(seed 0, after 2 halvings of 0.005 s\)"
    ) as err:
        run_checks(make_arm_model(), seed=0, h=0.01, duration=0.2, study_levels=2, reference_factor=4)
    assert err.value.field == "mechanics_checks.h"
