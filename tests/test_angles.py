"""Joint angles, rates and torques in the ISB conventions (armocap.analysis.angles).

Poses are built from known rotations with the joints' constraints exact (a common joint centre,
n_a . n_b = 0), in a lab with Y up, -Z forward and +X to the subject's right.
"""

from __future__ import annotations

import numpy as np
import pytest

from armocap.analysis import angles as A
from armocap.model.arm import ArmModel, SegmentInertia, from_geometry
from conftest import make_arm_model

TOL_DEG = 1e-9
LAB = A.thorax_from_lab("+y", "-z")  # X forward (-z), Y up, Z right (+x)
SEGMENTS = (
    SegmentInertia(mass=2.0, com_fraction=0.58, inertia=(0.013, 0.015, 0.004)),
    SegmentInertia(mass=1.2, com_fraction=0.46, inertia=(0.006, 0.0064, 0.0012)),
    SegmentInertia(mass=0.46, com_fraction=0.36, inertia=(0.001, 0.0013, 0.0004)),
)


def build(shoulder, elbow, wrist, hand, elbow_axis, wrist_axis) -> ArmModel:
    pts = [np.asarray(x, dtype=float) for x in (shoulder, elbow, wrist, hand)]
    return from_geometry(
        shoulder=pts[0],
        elbow=pts[1],
        wrist=pts[2],
        hand_direction_point=pts[3],
        elbow_axis=np.asarray(elbow_axis, dtype=float),
        wrist_axis=np.asarray(wrist_axis, dtype=float),
        hand_length=0.19,
        segments=SEGMENTS,
        radii=(0.045, 0.037),
        hand_width=0.085,
        hand_thickness=0.03,
        marker_positions={"hand": (2, pts[3])},
        gravity=np.array([0.0, -9.81, 0.0]),
    )


def anatomical_model() -> ArmModel:
    """A right arm in the anatomical position: hanging, elbow straight, palm forward."""
    return build((0.2, 1.4, 0), (0.2, 1.1, 0), (0.2, 0.85, 0), (0.2, 0.75, 0), (1, 0, 0), (1, 0, 0))


GENERIC = ((0.20, 1.05, 0.0), (0.27, 0.78, -0.14), (0.24, 0.86, -0.38), (0.23, 0.90, -0.47))
GENERIC_AXES = ((1.0, 0.10, 0.25), (0.90, -0.35, 0.10))


def generic_model(mirror: bool = False) -> ArmModel:
    """An arm not aligned with any axis (the conftest geometry); mirrored: its left twin."""
    pts = [np.array(p) for p in GENERIC]
    axes = [np.array(a) for a in GENERIC_AXES]
    if mirror:
        pts = [A.mirror_markers(p, "+y", "-z") for p in pts]
        axes = [A.mirror_markers(a, "+y", "-z") for a in axes]
    return build(*pts, *axes)


def rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


def pose(model: ArmModel, g_shoulder=None, elbow=(0.0, 0.0), wrist=(0.0, 0.0)) -> np.ndarray:
    """q after a world rotation ``g_shoulder`` of the upper arm from q0, then rotations (rad) about
    the elbow's n_a, n_b and the wrist's n_a, n_b (model axes as stored, from q0)."""
    g_shoulder = np.eye(3) if g_shoulder is None else g_shoulder
    q0 = model.q0
    r0 = [q0[12 * b + 3 : 12 * b + 12].reshape(3, 3).T for b in range(3)]
    na_e, nb_e = r0[0] @ model.elbow.parent_axis, r0[1] @ model.elbow.child_axis
    na_w, nb_w = r0[1] @ model.wrist.parent_axis, r0[2] @ model.wrist.child_axis
    rel_e = rodrigues(na_e, elbow[0]) @ rodrigues(nb_e, elbow[1])
    rel_w = rodrigues(na_w, wrist[0]) @ rodrigues(nb_w, wrist[1])
    r = [g_shoulder @ r0[0], g_shoulder @ rel_e @ r0[1], g_shoulder @ rel_e @ rel_w @ r0[2]]
    gh = model.shoulder_point
    phi0 = gh - r[0] @ model.shoulder_child
    e = phi0 + r[0] @ model.elbow.parent_point
    phi1 = e - r[1] @ model.elbow.child_point
    w = phi1 + r[1] @ model.wrist.parent_point
    phi2 = w - r[2] @ model.wrist.child_point
    return np.concatenate([np.concatenate([p, ri.T.ravel()]) for p, ri in zip((phi0, phi1, phi2), r)])


def lab_rotation(r_thorax_local: np.ndarray) -> np.ndarray:
    """A rotation given in thorax coordinates as a world rotation (lab thorax)."""
    return LAB.rotation @ r_thorax_local @ LAB.rotation.T


def angles_of(model, q, thorax=LAB, side="right") -> dict[str, float]:
    return {k: float(v[0]) for k, v in A.joint_angles(model, np.atleast_2d(q), thorax, side).items()}


def assert_angles(got: dict[str, float], want: dict[str, float], tol: float = TOL_DEG) -> None:
    for k, v in want.items():
        assert abs(got[k] - v) < tol, (k, got[k], v)


def test_the_anatomical_position_is_zero_for_every_angle() -> None:
    got = angles_of(anatomical_model(), anatomical_model().q0)
    assert_angles(got, dict.fromkeys(A.ANGLE_NAMES, 0.0))


@pytest.mark.parametrize(
    ("plane", "elev", "axial"),
    [(0.0, 90.0, 0.0), (90.0, 90.0, 0.0), (37.0, 64.0, -21.0), (-120.0, 150.0, 75.0)],
)
def test_yxy_angles_of_a_built_pose_are_recovered(plane: float, elev: float, axial: float) -> None:
    model = anatomical_model()
    r = A.rot_y(np.radians(plane)) @ A.rot_x(-np.radians(elev)) @ A.rot_y(np.radians(axial))
    q = pose(model, lab_rotation(r), elbow=(np.radians(35.0), np.radians(-50.0)), wrist=(0.3, -0.2))
    got = angles_of(model, q)
    assert_angles(got, {"shoulder_plane_of_elevation": plane, "shoulder_elevation": elev})
    assert_angles(got, {"shoulder_axial_rotation": axial})
    # the cardan coordinates of the distal joints are untouched by the shoulder
    assert_angles(got, {"elbow_flexion": 35.0, "forearm_pronation": 50.0})
    assert_angles(got, {"wrist_flexion": np.degrees(0.3), "wrist_deviation": np.degrees(0.2)})


@pytest.mark.parametrize(("flex", "abd", "rot"), [(90.0, 0.0, 0.0), (0.0, 90.0, 0.0), (40.0, 25.0, -60.0)])
def test_zxy_angles_of_a_built_pose_are_recovered(flex: float, abd: float, rot: float) -> None:
    model = anatomical_model()
    r = A.rot_z(np.radians(flex)) @ A.rot_x(-np.radians(abd)) @ A.rot_y(np.radians(rot))
    got = angles_of(model, pose(model, lab_rotation(r)))
    assert_angles(got, {"shoulder_flexion": flex, "shoulder_abduction": abd, "shoulder_rotation": rot})


def test_signs_mean_what_anatomy_says_for_a_right_arm() -> None:
    """Each positive angle moves the segment as its name says (thorax: X forward, Z right)."""
    model = anatomical_model()
    fwd, _, right = LAB.rotation.T
    centres = model.joint_centres
    # arm forward: flexion 90, plane of elevation 90, elevation 90
    q = pose(model, lab_rotation(A.rot_z(np.pi / 2)))
    c = centres(q)
    assert (c["elbow"] - c["shoulder"]) @ fwd == pytest.approx(0.3)
    assert_angles(angles_of(model, q), {"shoulder_flexion": 90, "shoulder_plane_of_elevation": 90})
    assert_angles(angles_of(model, q), {"shoulder_elevation": 90})
    # arm sideways to the right: abduction 90, plane 0, elevation 90
    q = pose(model, lab_rotation(A.rot_x(-np.pi / 2)))
    c = centres(q)
    assert (c["elbow"] - c["shoulder"]) @ right == pytest.approx(0.3)
    assert_angles(angles_of(model, q), {"shoulder_abduction": 90, "shoulder_plane_of_elevation": 0})
    # elbow flexed 90: the forearm points forward; then internal rotation 90 turns it medially
    q = pose(model, elbow=(np.pi / 2, 0.0))
    c = centres(q)
    assert (c["wrist"] - c["elbow"]) @ fwd == pytest.approx(0.25)
    assert_angles(angles_of(model, q), {"elbow_flexion": 90})
    q = pose(model, lab_rotation(A.rot_y(np.pi / 2)), elbow=(np.pi / 2, 0.0))
    c = centres(q)
    assert (c["wrist"] - c["elbow"]) @ right == pytest.approx(-0.25)
    assert_angles(angles_of(model, q), {"shoulder_axial_rotation": 90, "shoulder_rotation": 90})
    # pronation 90: the radial styloid (forearm d1) turns from lateral to forward
    q = pose(model, elbow=(0.0, -np.pi / 2))
    assert q[15:18] @ fwd == pytest.approx(1.0)
    assert_angles(angles_of(model, q), {"forearm_pronation": 90})
    # palmar flexion 90: the hand points forward (the palm faces forward); ulnar deviation: medially
    q = pose(model, wrist=(np.pi / 2, 0.0))
    assert q[33:36] @ fwd == pytest.approx(1.0)
    assert_angles(angles_of(model, q), {"wrist_flexion": 90})
    q = pose(model, wrist=(0.0, -np.radians(30.0)))
    assert q[33:36] @ right == pytest.approx(-0.5)
    assert_angles(angles_of(model, q), {"wrist_deviation": 30})


def test_gimbal_lock_of_yxy_puts_the_rotation_in_axial_rotation() -> None:
    model = anatomical_model()
    for plane, axial in ((0.0, 40.0), (25.0, 15.0), (-170.0, 30.0)):
        r = A.rot_y(np.radians(plane)) @ A.rot_y(np.radians(axial))
        got = angles_of(model, pose(model, lab_rotation(r)))
        total = (plane + axial + 180.0) % 360.0 - 180.0
        assert_angles(got, {"shoulder_plane_of_elevation": 0, "shoulder_elevation": 0})
        assert_angles(got, {"shoulder_axial_rotation": total})
    # straight up (elevation 180): plane 0, and the composed rotation is rebuilt exactly
    r = A.rot_y(np.radians(30.0)) @ A.rot_x(-np.pi) @ A.rot_y(np.radians(10.0))
    alpha, beta, gamma = A.yxy_angles(r)[0]
    assert alpha == 0.0
    assert beta == pytest.approx(-np.pi, abs=1e-12)
    np.testing.assert_allclose(A.rot_y(alpha) @ A.rot_x(beta) @ A.rot_y(gamma), r, atol=1e-12)


def test_sequences_round_trip_random_rotations() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        r = rodrigues(rng.standard_normal(3), rng.uniform(0, np.pi))
        a, b, c = A.yxy_angles(r)[0]
        assert -np.pi <= b <= 0
        np.testing.assert_allclose(A.rot_y(a) @ A.rot_x(b) @ A.rot_y(c), r, atol=1e-12)
        a, b, c = A.zxy_angles(r)[0]
        np.testing.assert_allclose(A.rot_z(a) @ A.rot_x(b) @ A.rot_y(c), r, atol=1e-12)


def test_distal_angles_are_the_cardan_coordinates_of_a_generic_model() -> None:
    """On a model aligned with nothing: a rotation about n_a changes flexion by exactly its angle,
    one about n_b pronation (deviation) by minus it (n_b distal, dorsal), nothing else."""
    model = make_arm_model()
    base = angles_of(model, model.q0)
    g = rodrigues([0.3, -0.5, 0.8], 0.7)
    moved = angles_of(model, pose(model, g, elbow=(0.4, 0.25), wrist=(-0.3, 0.15)))
    want = {
        "elbow_flexion": base["elbow_flexion"] + np.degrees(0.4),
        "forearm_pronation": base["forearm_pronation"] - np.degrees(0.25),
        "wrist_flexion": base["wrist_flexion"] - np.degrees(0.3),
        "wrist_deviation": base["wrist_deviation"] - np.degrees(0.15),
    }
    assert_angles(moved, want)
    assert abs(base["wrist_deviation"]) < TOL_DEG  # the hand's d1 is the wrist's n_a at frame 0


def test_angles_do_not_depend_on_where_the_trunk_faces() -> None:
    """The same arm relative to a rotated trunk (per-frame thorax) gives the same angles."""
    model = generic_model()
    q = pose(model, rodrigues([0.1, 0.9, -0.2], 0.8), elbow=(0.6, -0.4), wrist=(0.2, 0.1))
    turn = rodrigues([0.4, 1.0, 0.3], 1.1)
    qt = q.copy()
    for b in range(3):
        for i in range(4):
            qt[12 * b + 3 * i : 12 * b + 3 * i + 3] = turn @ q[12 * b + 3 * i : 12 * b + 3 * i + 3]
    trunk = A.Thorax(rotation=(turn @ LAB.rotation)[None], source="test")
    assert_angles(angles_of(model, qt, trunk), angles_of(model, q), tol=1e-9)


def mirror_pose(q: np.ndarray) -> np.ndarray:
    """A right arm's q mirrored to its left twin: positions and d1, d3 mirrored, d2 = d3 x d1."""
    out = A.mirror_markers(q.reshape(12, 3), "+y", "-z").reshape(-1)
    for b in range(3):
        d1, d3 = out[12 * b + 3 : 12 * b + 6], out[12 * b + 9 : 12 * b + 12]
        out[12 * b + 6 : 12 * b + 9] = np.cross(d3, d1)
    return out


def test_a_mirrored_left_arm_has_the_right_arms_angles_and_torques() -> None:
    right, left = generic_model(), generic_model(mirror=True)
    q = pose(right, rodrigues([0.2, 0.7, -0.4], 0.9), elbow=(0.8, 0.3), wrist=(-0.25, 0.2))
    ql = mirror_pose(q)
    np.testing.assert_allclose(
        left.joint_centres(ql)["wrist"],
        A.mirror_markers(right.joint_centres(q)["wrist"], "+y", "-z"),
        atol=1e-12,
    )
    assert_angles(angles_of(left, ql, side="left"), angles_of(right, q), tol=1e-9)
    # torques: each world torque vector mirrored as an axial vector (-M m), then split on the left axes
    tau = np.array([[3.0, -2.0, 1.5, 4.0, -1.0, 0.7, 0.3]])
    m_mirror = np.diag([-1.0, 1.0, 1.0])
    world = A._torque_vectors(right, q[None], tau)
    vl = A._arm_vectors(left, ql[None])
    tau_l = [*(-m_mirror @ world["shoulder"][0])]
    for joint in ("elbow", "wrist"):
        m = -m_mirror @ world[joint][0]
        tau_l += [m @ vl[f"{joint}_na"][0], m @ vl[f"{joint}_nb"][0]]
    got = A.joint_torques(left, ql[None], np.array([tau_l]), LAB, side="left")
    want = A.joint_torques(right, q[None], tau, LAB)
    for k in A.ANGLE_NAMES:
        assert got[k][0] == pytest.approx(want[k][0], abs=1e-12), k


def test_a_torque_about_n_a_is_the_flexion_torque_and_about_n_b_minus_pronation() -> None:
    model = make_arm_model()
    q = pose(model, rodrigues([0.3, 0.2, 0.9], 0.5), elbow=(0.3, 0.2))[None]
    tq = A.joint_torques(model, q, np.array([[0, 0, 0, 2.5, 0, 0, 0]]), LAB)
    assert tq["elbow_flexion"][0] == pytest.approx(2.5, abs=1e-12)
    assert tq["forearm_pronation"][0] == pytest.approx(0.0, abs=1e-12)
    assert all(
        abs(tq[k][0]) < 1e-12 for k in A.ANGLE_NAMES if not k.startswith("elbow") and k != "forearm_pronation"
    )
    tq = A.joint_torques(model, q, np.array([[0, 0, 0, 0, 1.5, -0.8, 0.6]]), LAB)
    assert tq["forearm_pronation"][0] == pytest.approx(-1.5, abs=1e-12)  # n_b points distally
    assert tq["wrist_flexion"][0] == pytest.approx(-0.8, abs=1e-12)
    assert tq["wrist_deviation"][0] == pytest.approx(-0.6, abs=1e-12)  # n_b = d2 is dorsal


def test_shoulder_torques_are_the_power_conjugates_of_the_angle_rates() -> None:
    """sum_i Q_i d(theta_i)/dt = tau . omega for both sequences (omega by differences of R)."""
    model = anatomical_model()
    tau_s = np.array([2.0, -3.0, 1.2])

    def r_of(t: float) -> np.ndarray:
        return lab_rotation(A.rot_y(0.4 + 0.3 * t) @ A.rot_x(-0.9 - 0.5 * t) @ A.rot_y(0.2 + 0.7 * t))

    t0, h = 0.3, 1e-6
    ts = np.array([t0 - h, t0, t0 + h])
    q = np.stack([pose(model, r_of(t)) for t in ts])
    w_hat = (r_of(t0 + h) - r_of(t0 - h)) / (2 * h) @ r_of(t0).T
    omega = np.array([w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]])
    tau = np.zeros((3, 7))
    tau[:, :3] = tau_s
    tq = A.joint_torques(model, q, tau, LAB)
    ang = A.joint_angles(model, q, LAB)
    for names in (A.SHOULDER_ISB_ANGLES, A.SHOULDER_FLEXION_ANGLES):
        rates = [np.radians(ang[k][2] - ang[k][0]) / (2 * h) for k in names]
        power = sum(tq[k][1] * r for k, r in zip(names, rates))
        assert power == pytest.approx(tau_s @ omega, abs=1e-6)


def test_thorax_from_labels_recovers_a_rotated_trunk() -> None:
    local = {"IJ": (0.06, 0, 0), "C7": (-0.06, 0, 0), "PX": (0.08, -0.2, 0), "T8": (-0.08, -0.2, 0)}
    rots = [rodrigues([0.2, 1.0, 0.1], 0.6), rodrigues([1.0, -0.3, 0.5], 1.9)]
    origin = np.array([0.5, 1.3, -0.2])
    labels = ["t8", "Px", "other", "C7", "IJ"]
    markers = np.zeros((2, 5, 3))
    for k, r in enumerate(rots):
        for j, name in enumerate(labels):
            p = local.get(name.upper(), (0.3, 0.3, 0.3))
            markers[k, j] = origin + r @ np.asarray(p)
    th = A.thorax_from_labels(markers, labels)
    np.testing.assert_allclose(th.rotation, np.stack(rots), atol=1e-12)
    np.testing.assert_allclose(th.origin[0], origin + rots[0] @ np.asarray(local["IJ"]), atol=1e-12)
    assert "IJ, C7, PX, T8" in th.source
    with pytest.raises(A.DataError, match=r"\['IJ', 'C7'\]"):
        A.thorax_from_labels(markers[:, :3], labels[:3])


def test_thorax_from_lab_and_acromions_are_right_handed_with_x_forward() -> None:
    np.testing.assert_allclose(LAB.rotation, [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=0)
    for vertical, forward in (("+z", "+x"), ("-y", "+z"), ("+x", "-y")):
        r = A.thorax_from_lab(vertical, forward).rotation
        assert np.linalg.det(r) == pytest.approx(1.0)
        np.testing.assert_array_equal(r[:, 0], A.axis_vector(forward))
        np.testing.assert_array_equal(r[:, 1], A.axis_vector(vertical))
    th = A.thorax_from_acromions(np.array([0.18, 1.45, 0.02]), np.array([-0.18, 1.44, -0.02]), "+y")
    np.testing.assert_allclose(th.rotation[0], LAB.rotation, atol=0.12)
    assert np.linalg.det(th.rotation[0]) == pytest.approx(1.0)
    with pytest.raises(A.DataError):
        A.thorax_from_lab("+y", "-y")


def test_angle_table_columns_rates_and_missing_torques() -> None:
    model = anatomical_model()
    t = np.linspace(0.0, 0.5, 11)
    q = np.stack([pose(model, elbow=(np.radians(10.0 + 30.0 * tk), 0.0)) for tk in t])
    df = A.angle_table(model, t, q, thorax=LAB, source="ik")
    assert list(df.columns) == A.angle_columns()
    assert set(df["source"]) == {"ik"}
    assert df.attrs["thorax"] == LAB.source
    np.testing.assert_allclose(df["elbow_flexion_deg"], 10.0 + 30.0 * t, atol=1e-9)
    np.testing.assert_allclose(df["elbow_flexion_dps"], 30.0, atol=1e-6)
    assert df[[f"{k}_Nm" for k in A.ANGLE_NAMES]].isna().all().all()
    tau = np.tile([0, 0, 0, 1.0, 0, 0, 0], (11, 1))
    tau[-1] = np.nan  # trajectory.tsv's last row
    df = A.angle_table(model, t, q, tau, thorax=LAB, source="min_torque")
    assert df["elbow_flexion_Nm"].iloc[:-1].tolist() == pytest.approx([1.0] * 10)
    assert np.isnan(df["elbow_flexion_Nm"].iloc[-1])


def test_rates_unwrap_across_180_degrees() -> None:
    t = np.array([0.0, 0.1, 0.2])
    np.testing.assert_allclose(A.angle_rates(t, np.array([170.0, 179.0, -172.0])), [90.0, 90.0, 90.0])
