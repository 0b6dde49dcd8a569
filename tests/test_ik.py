"""Inverse kinematics: exact recovery of known poses from noise-free markers, gaps, weights.

Noise-free markers of admissible poses have a zero-residual minimum; Gauss-Newton converges
quadratically to it, so the poses must come back to 1e-8 m (marker and joint positions) and the
configuration to 1e-8.
"""

from __future__ import annotations

import numpy as np
import pytest

from armocap.errors import ArmocapError
from armocap.mechanics.dnsm import Mechanics, build_mechanics
from armocap.mechanics.ik import solve_ik
from armocap.model.arm import N_DOF
from conftest import make_arm_model


@pytest.fixture(scope="module")
def mech() -> Mechanics:
    return build_mechanics(make_arm_model())


def true_trajectory(mech: Mechanics, n: int = 50) -> np.ndarray:
    """n admissible poses: a start 0.3 rad-ish away from q0, then smooth increments."""
    rng = np.random.default_rng(4)
    amp, freq, phase = rng.uniform(0.01, 0.04, N_DOF), rng.uniform(0.5, 2, N_DOF), rng.uniform(0, 6, N_DOF)
    q = np.asarray(
        mech.reparametrise(
            rng.uniform(-0.3, 0.3, N_DOF), mech.model.q0, mech.shoulder_point, mech.shoulder_point
        )
    ).ravel()
    out = []
    for i in range(n):
        q = np.asarray(
            mech.reparametrise(
                amp * np.sin(freq * 0.1 * i + phase), q, mech.shoulder_point, mech.shoulder_point
            )
        ).ravel()
        out.append(q)
    return np.array(out)


def markers_of(mech: Mechanics, q: np.ndarray) -> np.ndarray:
    return (q @ mech.marker_matrix.T).reshape(len(q), -1, 3)


def joint_error(mech: Mechanics, qa: np.ndarray, qb: np.ndarray) -> float:
    return float(np.abs((qa - qb) @ mech.joint_centre_matrix.T).max())


def test_recovers_known_poses_from_noise_free_markers(mech: Mechanics) -> None:
    q_true = true_trajectory(mech)
    res = solve_ik(mech, markers_of(mech, q_true), q_start=mech.model.q0)
    assert res.q.shape == q_true.shape and res.residuals.shape == (50, 6)
    assert res.converged.all()
    assert np.abs(res.q - q_true).max() < 1e-8
    assert np.nanmax(res.residuals) < 1e-8
    assert joint_error(mech, res.q, q_true) < 1e-8
    assert max(np.abs(np.asarray(mech.constraints(q, mech.shoulder_point))).max() for q in res.q) < 1e-12
    # the increments chain the poses: q_i = F_d(u_i, q_{i-1})
    q_prev = mech.model.q0
    for qi, ui in zip(res.q, res.u):
        assert (
            np.abs(
                np.asarray(mech.reparametrise(ui, q_prev, mech.shoulder_point, mech.shoulder_point)).ravel()
                - qi
            ).max()
            < 1e-14
        )
        q_prev = qi


def test_recovers_poses_with_one_marker_missing(mech: Mechanics) -> None:
    q_true = true_trajectory(mech)
    m = markers_of(mech, q_true)
    m[:, 2, :] = np.nan  # el_tip missing throughout
    m[10:20, 3, 1] = np.nan  # wr_th partly missing (one coordinate is enough to drop it)
    m[10:20, 2, :] = markers_of(mech, q_true)[10:20, 2, :]  # ... while el_tip is back
    res = solve_ik(mech, m, q_start=mech.model.q0)
    assert res.converged.all()
    assert np.abs(res.q - q_true).max() < 1e-8
    missing = ~np.all(np.isfinite(m), axis=2)
    assert np.array_equal(np.isnan(res.residuals), missing)
    assert np.nanmax(res.residuals) < 1e-8


def test_unobserved_hand_keeps_the_previous_wrist_angles(mech: Mechanics) -> None:
    q_true = true_trajectory(mech, n=5)
    m = markers_of(mech, q_true)
    m[:, 5, :] = np.nan  # the hand marker alone observes the wrist
    res = solve_ik(mech, m, q_start=mech.model.q0)
    assert np.abs(res.u[:, 5:]).max() < 1e-12
    assert np.nanmax(res.residuals) < 1e-8  # the other markers still fit exactly


def test_weights_and_noise(mech: Mechanics) -> None:
    q_true = true_trajectory(mech, n=10)
    rng = np.random.default_rng(9)
    m = markers_of(mech, q_true) + 0.002 * rng.standard_normal((10, 6, 3))
    res = solve_ik(mech, m, q_start=mech.model.q0, weights=np.array([1, 1, 0.5, 1, 1, 2.0]))
    assert res.converged.all()
    assert np.nanmax(res.residuals) < 0.01  # of the order of the noise
    assert joint_error(mech, res.q, q_true) < 0.01
    # a zero weight is the same as a gap
    w0 = solve_ik(mech, m, q_start=mech.model.q0, weights=np.array([1, 1, 0, 1, 1, 1.0]))
    gap = m.copy()
    gap[:, 2] = np.nan
    g0 = solve_ik(mech, gap, q_start=mech.model.q0)
    assert np.allclose(w0.q, g0.q, atol=1e-10)


def test_bad_input_is_an_armocap_error(mech: Mechanics) -> None:
    with pytest.raises(ArmocapError, match="markers"):
        solve_ik(mech, np.zeros((3, 5, 3)), q_start=mech.model.q0)
    with pytest.raises(ArmocapError, match="weights"):
        solve_ik(mech, np.zeros((3, 6, 3)), q_start=mech.model.q0, weights=-np.ones(6))
    with pytest.raises(ArmocapError, match="q_start"):
        solve_ik(mech, np.zeros((3, 6, 3)), q_start=np.zeros(12))
