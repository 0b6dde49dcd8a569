"""Joint angles, their rates and the joint torques in the ISB conventions (docs/method.md#joint-angles).

Wu et al. (2005) define the thorax, humerus, forearm and hand frames and the joints' rotation
sequences; this module applies them to the model's pose ``q`` (and torques ``tau``):

* segment frames (X forward, Y proximal along the long axis, Z lateral for a right arm) from the
  model's joint centres and lateral directors ``d1`` (:func:`segment_frames`);
* the thorax from the ISB labels IJ, C7, PX, T8 (:func:`thorax_from_labels`), from the lab's axes
  (:func:`thorax_from_lab`) or from the acromions and the vertical (:func:`thorax_from_acromions`);
* the humerothoracic angles in the ISB sequence Y-X-Y and in the flexion-first sequence Z-X-Y; the
  elbow and wrist angles as the model's cardan coordinates about ``n_a`` and ``n_b`` measured from
  the anatomical position (:func:`joint_angles`);
* the joint torques as the generalised forces of these angles, so that the sum of torque times
  angle rate is the joint's power (:func:`joint_torques`);
* a left arm mirrored across the thorax's sagittal plane and reported with the right arm's signs
  (:func:`mirror_markers` for input data).

Plain numpy (pandas for :func:`angle_table` only); no CasADi, no pipeline code.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from armocap.config import VERTICAL_AXES
from armocap.errors import DataError
from armocap.model.arm import N_DOF, N_Q, ArmModel, body_slice

if TYPE_CHECKING:
    import pandas as pd

SHOULDER_ISB_ANGLES: tuple[str, str, str] = (
    "shoulder_plane_of_elevation",
    "shoulder_elevation",
    "shoulder_axial_rotation",
)
"""Humerothoracic Y-X-Y (Wu et al. 2005): plane of elevation (0 abduction, 90 forward flexion),
elevation (positive, 0 arm along the trunk), axial rotation (internal positive)."""

SHOULDER_FLEXION_ANGLES: tuple[str, str, str] = (
    "shoulder_flexion",
    "shoulder_abduction",
    "shoulder_rotation",
)
"""Humerothoracic Z-X-Y: flexion (positive forward) about the thorax's Z, abduction (positive away
from the trunk) about the floating axis, rotation (internal positive) about the humerus's Y."""

ELBOW_ANGLES: tuple[str, str] = ("elbow_flexion", "forearm_pronation")
"""Elbow flexion about n_a (0 at full extension, positive flexing) and forearm pronation about n_b
(0 supinated, the palm forward; positive pronating)."""

WRIST_ANGLES: tuple[str, str] = ("wrist_flexion", "wrist_deviation")
"""Wrist flexion about n_a (palmar positive) and deviation about n_b (ulnar positive)."""

ANGLE_NAMES: tuple[str, ...] = (*SHOULDER_ISB_ANGLES, *SHOULDER_FLEXION_ANGLES, *ELBOW_ANGLES, *WRIST_ANGLES)
"""Every angle, in the columns' order."""

SEQUENCES: dict[str, str] = {"shoulder_isb": "YXY", "shoulder_flexion": "ZXY", "elbow": "ZY", "wrist": "ZX"}
"""The rotation sequences (mobile axes of the thorax -> humerus, humerus -> forearm, forearm -> hand)."""

SIDES: tuple[str, str] = ("right", "left")

GIMBAL_TOL = 1e-9
"""|sin(elevation)| (Y-X-Y) or |cos(abduction)| (Z-X-Y) below which the sequence is in gimbal
lock: the first angle is set to 0 and the whole rotation about the (then common) axis goes to the
last angle."""

THORAX_LABELS: tuple[str, str, str, str] = ("IJ", "C7", "PX", "T8")
"""The ISB thorax landmarks: incisura jugularis, C7 and T8 spinous processes, processus xiphoideus."""

_FLIP = np.array([1.0, 1.0, -1.0])
"""The mirror across the thorax's sagittal (X-Y) plane, in thorax coordinates."""


def angle_columns() -> list[str]:
    """The columns of :func:`angle_table`: source, t, ``<angle>_deg``, ``<angle>_dps``, ``<angle>_Nm``."""
    return (
        ["source", "t"]
        + [f"{n}_deg" for n in ANGLE_NAMES]
        + [f"{n}_dps" for n in ANGLE_NAMES]
        + [f"{n}_Nm" for n in ANGLE_NAMES]
    )


# --------------------------------------------------------------------------- thorax
@dataclass(frozen=True)
class Thorax:
    """The thorax frame: ``rotation`` lab-from-thorax, columns X (forward), Y (up), Z (right), shape
    (3, 3) constant or (T, 3, 3) per frame; ``origin`` (m, (3,) or (T, 3), NaN when unknown);
    ``source`` says how it was obtained (reported with the angles)."""

    rotation: np.ndarray
    source: str
    origin: np.ndarray | None = None


def _unit(v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` (..., 3) normalised; a zero row becomes NaN."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, v / np.where(n > 0, n, 1.0), np.nan)


def _perp(v: np.ndarray, to: np.ndarray) -> np.ndarray:
    """Unit part of ``v`` perpendicular to the unit ``to`` (rows)."""
    return _unit(v - np.sum(v * to, axis=-1, keepdims=True) * to)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=-1)


def _frame(y: np.ndarray, lateral: np.ndarray) -> np.ndarray:
    """Rotation with columns X = Y x Z, Y = unit(y), Z = lateral made perpendicular to Y, (..., 3, 3)."""
    yy = _unit(y)
    zz = _perp(lateral, yy)
    return np.stack([np.cross(yy, zz), yy, zz], axis=-1)


def axis_vector(name: str) -> np.ndarray:
    """The unit vector of a lab axis named like the config's ``vertical`` ("+y", "-z", ...)."""
    if name not in VERTICAL_AXES:
        raise DataError(f"an axis must be one of {sorted(VERTICAL_AXES)}, got {name!r}", field="axis")
    v = np.zeros(3)
    v[VERTICAL_AXES[name]] = 1.0 if name.startswith("+") else -1.0
    return v


def thorax_from_lab(vertical: str, forward: str) -> Thorax:
    """A constant thorax aligned with the lab: Y the lab's ``vertical`` (up), X its ``forward`` (the
    subject's facing direction), Z = X x Y (right).  Both are axis names like "+y", "-z"."""
    y = axis_vector(vertical)
    x = axis_vector(forward)
    if abs(float(x @ y)) > 0:
        raise DataError(
            f"forward {forward!r} must be another axis than vertical {vertical!r}", field="forward"
        )
    return Thorax(
        rotation=np.column_stack([x, y, np.cross(x, y)]),
        source=f"lab axes (vertical {vertical}, forward {forward})",
        origin=np.full(3, np.nan),
    )


def _label_positions(markers: np.ndarray, labels: Sequence[str], wanted: Sequence[str]) -> list[np.ndarray]:
    lower = [str(x).lower() for x in labels]
    missing = [w for w in wanted if w.lower() not in lower]
    if missing:
        raise DataError(f"the thorax needs the labels {missing}; labels are {list(labels)}", field=missing[0])
    return [markers[:, lower.index(w.lower()), :] for w in wanted]


def thorax_from_labels(
    markers: np.ndarray, labels: Sequence[str], names: Mapping[str, str] | None = None
) -> Thorax:
    """The ISB thorax per frame (Wu et al. 2005) from markers (T, n, 3) with ``labels`` (n).

    Origin IJ; Y from the midpoint of PX and T8 to the midpoint of IJ and C7; Z perpendicular to the
    plane of IJ, C7 and the PX/T8 midpoint, pointing right; X = Y x Z, forward.  ``names`` maps an
    ISB landmark (:data:`THORAX_LABELS`) to the trial's label where they differ (case ignored).
    A frame missing a landmark has a NaN rotation.
    """
    m = np.asarray(markers, dtype=float)
    if m.ndim != 3 or m.shape[2] != 3 or m.shape[1] != len(labels):
        raise DataError(f"markers must be (T, {len(labels)}, 3), got {m.shape}", field="markers")
    names = dict(names or {})
    ij, c7, px, t8 = _label_positions(m, labels, [names.get(k, k) for k in THORAX_LABELS])
    low = 0.5 * (px + t8)
    y = 0.5 * (ij + c7) - low
    z = np.cross(c7 - ij, low - ij)
    return Thorax(rotation=_frame(y, z), source="ISB thorax from labels IJ, C7, PX, T8", origin=ij)


def thorax_from_acromions(
    right: np.ndarray, left: np.ndarray, vertical: str, sternum: np.ndarray | None = None
) -> Thorax:
    """A thorax from the acromion markers and the lab's vertical (not ISB; for a lab without
    IJ/C7/PX/T8): Y the lab's up, Z from the left to the right acromion made horizontal, X = Y x Z.
    ``right``, ``left`` (T, 3) or (3,), m; ``sternum`` (optional, e.g. IJ) is the origin."""
    r = np.atleast_2d(np.asarray(right, dtype=float))
    lf = np.atleast_2d(np.asarray(left, dtype=float))
    up = np.broadcast_to(axis_vector(vertical), r.shape)
    rot = _frame(up, r - lf)
    origin = np.full(r.shape, np.nan) if sternum is None else np.atleast_2d(np.asarray(sternum, dtype=float))
    return Thorax(
        rotation=rot, source=f"acromions and the lab's vertical {vertical} (not ISB)", origin=origin
    )


def mirror_markers(array: np.ndarray, vertical: str, forward: str) -> np.ndarray:
    """Positions (..., 3) mirrored across the lab's sagittal plane (spanned by ``vertical`` and
    ``forward``, through the origin): the third axis's coordinate negated.  A left arm's data so
    mirrored is a right arm's."""
    axis_vector(vertical), axis_vector(forward)  # validated
    iv, iff = VERTICAL_AXES[vertical], VERTICAL_AXES[forward]
    if iv == iff:
        raise DataError(
            f"forward {forward!r} must be another axis than vertical {vertical!r}", field="forward"
        )
    out = np.array(array, dtype=float, copy=True)
    out[..., 3 - iv - iff] *= -1.0
    return out


# --------------------------------------------------------------------------- the arm's vectors
def _points(q: np.ndarray, b: int, local: np.ndarray) -> np.ndarray:
    qb = q[:, body_slice(b)]
    return qb[:, 0:3] + local[0] * qb[:, 3:6] + local[1] * qb[:, 6:9] + local[2] * qb[:, 9:12]


def _axis(q: np.ndarray, b: int, local: np.ndarray) -> np.ndarray:
    qb = q[:, body_slice(b)]
    return local[0] * qb[:, 3:6] + local[1] * qb[:, 6:9] + local[2] * qb[:, 9:12]


def _arm_vectors(model: ArmModel, q: np.ndarray) -> dict[str, np.ndarray]:
    """The polar vectors (T, 3) the angles need, world: segment axes and the joints' axes."""
    e1 = np.array([1.0, 0.0, 0.0])
    e3 = np.array([0.0, 0.0, 1.0])
    el, wr = model.elbow, model.wrist
    return {
        # humerus: elbow centre -> glenohumeral centre, both fixed in the upper arm; d1 lateral
        "hum_y": _points(q, 0, model.shoulder_child) - _points(q, 0, el.parent_point),
        "hum_lat": _axis(q, 0, e1),
        "fore_y": _points(q, 1, el.child_point) - _points(q, 1, wr.parent_point),
        "fore_lat": _axis(q, 1, e1),
        "hand_y": -_axis(q, 2, e3),
        "hand_lat": _axis(q, 2, e1),
        "elbow_na": _axis(q, 0, el.parent_axis),
        "elbow_nb": _axis(q, 1, el.child_axis),
        "wrist_na": _axis(q, 1, wr.parent_axis),
        "wrist_nb": _axis(q, 2, wr.child_axis),
    }


def _to_thorax(v: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Thorax coordinates R^T v of world rows v (T, 3)."""
    if rot.ndim == 2:
        return v @ rot
    return np.einsum("tji,tj->ti", rot, v)


def _check(q: np.ndarray, thorax: Thorax, side: str) -> tuple[np.ndarray, np.ndarray]:
    if side not in SIDES:
        raise DataError(f"side must be one of {SIDES}, got {side!r}", field="side")
    q = np.atleast_2d(np.asarray(q, dtype=float))
    if q.shape[1] != N_Q:
        raise DataError(f"q must be (T, {N_Q}), got {q.shape}", field="q")
    rot = np.asarray(thorax.rotation, dtype=float)
    if rot.ndim == 3 and rot.shape[0] == 1:
        rot = rot[0]
    if rot.shape != (3, 3) and rot.shape != (q.shape[0], 3, 3):
        raise DataError(
            f"the thorax rotation must be (3, 3) or ({q.shape[0]}, 3, 3), got {rot.shape}", field="thorax"
        )
    return q, rot


def _thorax_vectors(model: ArmModel, q: np.ndarray, rot: np.ndarray, side: str) -> dict[str, np.ndarray]:
    """The arm's vectors in thorax coordinates; a left arm's mirrored across the sagittal plane."""
    flip = _FLIP if side == "left" else np.ones(3)
    return {k: _to_thorax(v, rot) * flip for k, v in _arm_vectors(model, q).items()}


def _segment_frames_t(v: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {
        "humerus": _frame(v["hum_y"], v["hum_lat"]),
        "forearm": _frame(v["fore_y"], v["fore_lat"]),
        "hand": _frame(v["hand_y"], v["hand_lat"]),
    }


def segment_frames(model: ArmModel, q: np.ndarray) -> dict[str, np.ndarray]:
    """ISB frames (world-from-segment, (T, 3, 3), columns X, Y, Z) of humerus, forearm and hand.

    Y: humerus from the elbow to the glenohumeral centre, forearm from the wrist to the elbow
    centre, hand along -d3 (towards the wrist); Z: the segment's d1 (epicondyle, styloid and the
    hand's wrist axis, lateral) made perpendicular to Y; X = Y x Z (forward in the anatomical
    position of a right arm; a left arm's X so built points back, see :func:`joint_angles`).
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    return _segment_frames_t(_arm_vectors(model, q))


def _oriented(axis: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``axis`` (unit) with the sign that makes it point along ``reference`` (both body-fixed)."""
    a = _unit(axis)
    return a * np.where(_dot(a, reference) < 0, -1.0, 1.0)[:, None]


def _signed_angle(a: np.ndarray, b: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Angle (rad) from ``a`` to ``b`` about the unit ``axis`` (both projected onto its plane)."""
    return np.arctan2(_dot(np.cross(a, b), axis), _dot(a, b) - _dot(a, axis) * _dot(b, axis))


# --------------------------------------------------------------------------- sequences
def yxy_angles(r: np.ndarray) -> np.ndarray:
    """(alpha, beta, gamma) (rad, (T, 3)) with r = Ry(alpha) Rx(beta) Ry(gamma), beta in [-pi, 0].

    Gimbal lock (|sin beta| < :data:`GIMBAL_TOL`): alpha = 0, the rotation about Y in gamma.
    """
    r = np.asarray(r, dtype=float).reshape(-1, 3, 3)
    s = np.hypot(r[:, 0, 1], r[:, 2, 1])
    beta = -np.arctan2(s, r[:, 1, 1])
    alpha = np.arctan2(-r[:, 0, 1], -r[:, 2, 1])
    gamma = np.arctan2(-r[:, 1, 0], r[:, 1, 2])
    lock = s < GIMBAL_TOL
    # at beta = 0: r = Ry(gamma); at beta = -pi: r diag(1, -1, -1) = Ry(-gamma)
    up = r[:, 1, 1] >= 0
    g0 = np.arctan2(r[:, 0, 2], r[:, 0, 0])
    g_pi = -np.arctan2(-r[:, 0, 2], r[:, 0, 0])
    alpha = np.where(lock, 0.0, alpha)
    gamma = np.where(lock, np.where(up, g0, g_pi), gamma)
    return np.column_stack([alpha, beta, gamma])


def zxy_angles(r: np.ndarray) -> np.ndarray:
    """(a, b, c) (rad, (T, 3)) with r = Rz(a) Rx(b) Ry(c), b in [-pi/2, pi/2].

    Gimbal lock (|cos b| < :data:`GIMBAL_TOL`): c = 0, the rest in a.
    """
    r = np.asarray(r, dtype=float).reshape(-1, 3, 3)
    cb = np.hypot(r[:, 2, 0], r[:, 2, 2])
    b = np.arctan2(r[:, 2, 1], cb)
    a = np.arctan2(-r[:, 0, 1], r[:, 1, 1])
    c = np.arctan2(-r[:, 2, 0], r[:, 2, 2])
    lock = cb < GIMBAL_TOL
    a = np.where(lock, np.arctan2(r[:, 1, 0], r[:, 0, 0]), a)
    c = np.where(lock, 0.0, c)
    return np.column_stack([a, b, c])


def rot_x(a: float) -> np.ndarray:
    """Rotation by ``a`` (rad) about X."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation by ``a`` (rad) about Y."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation by ``a`` (rad) about Z."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# --------------------------------------------------------------------------- angles and axes
def _joint_geometry(model: ArmModel, q: np.ndarray, thorax: Thorax, side: str) -> dict[str, np.ndarray]:
    """Angles (rad, (T,)) and their rotation axes (thorax coordinates, unit, (T, 3)), right-arm signs."""
    q, rot = _check(q, thorax, side)
    v = _thorax_vectors(model, q, rot, side)
    frames = _segment_frames_t(v)
    hum, fore, hand = frames["humerus"], frames["forearm"], frames["hand"]
    n = q.shape[0]
    ey, ez = (np.broadcast_to(np.eye(3)[i], (n, 3)) for i in (1, 2))
    out: dict[str, np.ndarray] = {}
    # shoulder, Y-X-Y: thorax Y, floating Ry(alpha) X, humerus Y; elevation = -beta
    alpha, beta, gamma = yxy_angles(hum).T
    float_yxy = np.column_stack([np.cos(alpha), np.zeros(n), -np.sin(alpha)])
    out |= {
        "shoulder_plane_of_elevation": alpha,
        "shoulder_elevation": -beta,
        "shoulder_axial_rotation": gamma,
    }
    axes = {
        "shoulder_plane_of_elevation": ey,
        "shoulder_elevation": -float_yxy,
        "shoulder_axial_rotation": hum[:, :, 1],
    }
    # shoulder, Z-X-Y: thorax Z, floating Rz(a) X, humerus Y; abduction = -b
    a, b, c = zxy_angles(hum).T
    float_zxy = np.column_stack([np.cos(a), np.sin(a), np.zeros(n)])
    out |= {"shoulder_flexion": a, "shoulder_abduction": -b, "shoulder_rotation": c}
    axes |= {"shoulder_flexion": ez, "shoulder_abduction": -float_zxy, "shoulder_rotation": hum[:, :, 1]}
    # elbow: flexion about n_a (lateral) of n_b from the humerus's distal axis; pronation about the
    # forearm's proximal axis of its lateral axis d1 from n_a
    na = _oriented(v["elbow_na"], hum[:, :, 2])
    distal = _oriented(v["elbow_nb"], -fore[:, :, 1])
    out["elbow_flexion"] = _signed_angle(_perp(-hum[:, :, 1], na), distal, na)
    out["forearm_pronation"] = _signed_angle(na, _perp(v["fore_lat"], distal), -distal)
    axes |= {"elbow_flexion": na, "forearm_pronation": -distal}
    # wrist: flexion about n_a (lateral) of the palm normal n_b from the forearm's palmar direction;
    # deviation about the palmar n_b of the hand's d1 from n_a
    wa = _oriented(v["wrist_na"], fore[:, :, 2])
    palmar = _oriented(v["wrist_nb"], hand[:, :, 0])
    forearm_palmar = np.cross(wa, _perp(-fore[:, :, 1], wa))  # lateral x distal: palmar at zero
    out["wrist_flexion"] = _signed_angle(forearm_palmar, palmar, wa)
    out["wrist_deviation"] = _signed_angle(wa, _perp(v["hand_lat"], palmar), palmar)
    axes |= {"wrist_flexion": wa, "wrist_deviation": palmar}
    return {"angles": np.column_stack([out[k] for k in ANGLE_NAMES]), **{f"axis:{k}": axes[k] for k in axes}}


def joint_angles(
    model: ArmModel, q: np.ndarray, thorax: Thorax, side: str = "right"
) -> dict[str, np.ndarray]:
    """The angles (deg, (T,) each, :data:`ANGLE_NAMES`) of the poses ``q`` (T, 36) relative to
    ``thorax``; a left arm (``side="left"``) mirrored across the thorax's sagittal plane first, so
    that its angles have the right arm's signs (docs/method.md#joint-angles)."""
    geo = _joint_geometry(model, q, thorax, side)
    return {k: np.degrees(geo["angles"][:, i]) for i, k in enumerate(ANGLE_NAMES)}


def joint_axes(model: ArmModel, q: np.ndarray, thorax: Thorax, side: str = "right") -> dict[str, np.ndarray]:
    """Each angle's rotation axis (unit, thorax coordinates, mirrored for a left arm, (T, 3)): the
    relative angular velocity is the sum over a sequence of angle rate times axis."""
    geo = _joint_geometry(model, q, thorax, side)
    return {k: geo[f"axis:{k}"] for k in ANGLE_NAMES}


def _torque_vectors(model: ArmModel, q: np.ndarray, tau: np.ndarray) -> dict[str, np.ndarray]:
    """World torque vectors (N m, (T, 3)): the shoulder's on the upper arm, the elbow's on the forearm
    (tau_a n_a + tau_b n_b), the wrist's on the hand."""
    v = _arm_vectors(model, q)
    return {
        "shoulder": tau[:, 0:3],
        "elbow": tau[:, 3:4] * v["elbow_na"] + tau[:, 4:5] * v["elbow_nb"],
        "wrist": tau[:, 5:6] * v["wrist_na"] + tau[:, 6:7] * v["wrist_nb"],
    }


_JOINT_OF = {**dict.fromkeys((*SHOULDER_ISB_ANGLES, *SHOULDER_FLEXION_ANGLES), "shoulder")}
_JOINT_OF |= dict.fromkeys(ELBOW_ANGLES, "elbow") | dict.fromkeys(WRIST_ANGLES, "wrist")


def joint_torques(
    model: ArmModel, q: np.ndarray, tau: np.ndarray, thorax: Thorax, side: str = "right"
) -> dict[str, np.ndarray]:
    """Each angle's generalised force (N m, (T,)): the joint's torque vector dotted with the angle's
    rotation axis (:func:`joint_axes`), so that sum(torque x angle rate) over a sequence is the
    joint's power.  ``tau`` (T, 7) in :data:`armocap.model.arm.TORQUE_NAMES` order."""
    q, rot = _check(q, thorax, side)
    tau = np.atleast_2d(np.asarray(tau, dtype=float))
    if tau.shape != (q.shape[0], N_DOF):
        raise DataError(f"tau must be ({q.shape[0]}, {N_DOF}), got {tau.shape}", field="tau")
    axial = -_FLIP if side == "left" else np.ones(3)  # a torque is an axial vector
    m = {k: _to_thorax(t, rot) * axial for k, t in _torque_vectors(model, q, tau).items()}
    axes = joint_axes(model, q, thorax, side)
    return {k: _dot(m[_JOINT_OF[k]], axes[k]) for k in ANGLE_NAMES}


def angle_rates(t: np.ndarray, angles_deg: np.ndarray) -> np.ndarray:
    """d angle / dt (deg/s) of an angle series (T,) or (T, k): central differences, one-sided at the
    ends (``numpy.gradient``, edge order 1), of the series unwrapped across +-180 deg; NaN for T < 2."""
    a = np.asarray(angles_deg, dtype=float)
    t = np.asarray(t, dtype=float)
    if a.shape[0] < 2:
        return np.full(a.shape, np.nan)
    ok = np.isfinite(a)
    unwrapped = np.degrees(np.unwrap(np.radians(np.where(ok, a, 0.0)), axis=0))
    return np.where(ok, np.gradient(unwrapped, t, axis=0, edge_order=1), np.nan)


def angle_table(
    model: ArmModel,
    t: np.ndarray,
    q: np.ndarray,
    tau: np.ndarray | None = None,
    *,
    thorax: Thorax,
    side: str = "right",
    source: str = "ik",
) -> pd.DataFrame:
    """One row per time: ``source``, ``t``, then ``<angle>_deg``, ``<angle>_dps``, ``<angle>_Nm`` for
    every angle of :data:`ANGLE_NAMES` (:func:`angle_columns`); the torques NaN without ``tau`` (an
    IK result).  ``attrs`` records the thorax's source, the side and the sequences."""
    import pandas as pd

    q = np.atleast_2d(np.asarray(q, dtype=float))
    t = np.asarray(t, dtype=float).reshape(-1)
    if t.shape[0] != q.shape[0]:
        raise DataError(f"t has {t.shape[0]} times, q {q.shape[0]} poses", field="t")
    ang = joint_angles(model, q, thorax, side)
    deg = np.column_stack([ang[k] for k in ANGLE_NAMES])
    dps = angle_rates(t, deg)
    if tau is None:
        nm = np.full(deg.shape, np.nan)
    else:
        tq = joint_torques(model, q, tau, thorax, side)
        nm = np.column_stack([tq[k] for k in ANGLE_NAMES])
    cols: dict[str, object] = {"source": [source] * len(t), "t": t}
    for i, k in enumerate(ANGLE_NAMES):
        cols[f"{k}_deg"] = deg[:, i]
    for i, k in enumerate(ANGLE_NAMES):
        cols[f"{k}_dps"] = dps[:, i]
    for i, k in enumerate(ANGLE_NAMES):
        cols[f"{k}_Nm"] = nm[:, i]
    df = pd.DataFrame(cols, columns=angle_columns())
    df.attrs.update({"thorax": thorax.source, "side": side, "sequences": dict(SEQUENCES)})
    return df


def trajectory_angle_table(
    model: ArmModel, trajectory: pd.DataFrame, *, thorax: Thorax, side: str = "right", source: str = "ik"
) -> pd.DataFrame:
    """:func:`angle_table` of a ``trajectory.tsv`` table (columns ``t``, ``q0..q35`` and, for a
    solve, ``tau0..tau6``)."""
    q = trajectory[[f"q{i}" for i in range(N_Q)]].to_numpy(dtype=float)
    tau_cols = [f"tau{i}" for i in range(N_DOF)]
    tau = trajectory[tau_cols].to_numpy(dtype=float) if set(tau_cols) <= set(trajectory.columns) else None
    return angle_table(
        model, trajectory["t"].to_numpy(dtype=float), q, tau, thorax=thorax, side=side, source=source
    )
