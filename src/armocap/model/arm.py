"""The three-body arm in redundant director coordinates (paper section 3.1; docs/method.md#model).

Conventions, used by every module:

* Bodies ``b = 0, 1, 2``: upper arm (cylinder), forearm (cylinder), hand (box).
* Configuration ``q`` in R^36, per body ``q[12 b : 12 b + 12] = (phi, d1, d2, d3)``: the centre of
  mass ``phi`` (world, m) and three orthonormal directors along the principal axes of inertia.
* A point with body coordinates ``X`` (m) is at ``phi + X[0] d1 + X[1] d2 + X[2] d3`` (world).
* Directors of the cylinders: ``d3`` along the long axis pointing distally; ``d1`` the flexion
  axis of the distal joint where it is perpendicular to ``d3`` (upper arm: the epicondyle axis;
  forearm: the styloid axis); ``d2 = d3 x d1``.  Hand box: ``d3`` from the wrist centre towards the
  hand, ``d1`` along the wrist flexion axis, ``d2 = d3 x d1`` (the palm normal, the deviation axis).
* Inertia ``J = (J1, J2, J3)``: principal moments about the centre of mass, about ``d1, d2, d3``.
* The constant mass matrix per body is ``diag(m I3, E1 I3, E2 I3, E3 I3)`` with
  ``E_i = (J1 + J2 + J3) / 2 - J_i`` (the Euler tensor in the director frame).

The model is plain data: this module holds no CasADi code.  ``model.json`` (written by the
``personalise`` rule) is its one source of truth; :meth:`ArmModel.to_json` writes the contract of
issue 3 and :meth:`ArmModel.from_json` reads it back.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from armocap.errors import DataError
from armocap.files import jsonable, write_json_atomic
from armocap.names import BODY_NAMES, SHOULDER_MODES

N_Q = 36
N_DOF = 7
N_CONSTRAINTS = 29
TORQUE_NAMES: tuple[str, ...] = (
    "shoulder_1",
    "shoulder_2",
    "shoulder_3",
    "elbow_a",
    "elbow_b",
    "wrist_a",
    "wrist_b",
)
"""The 7 joint torques: shoulder (3 world components on the upper arm), elbow about n_a and n_b,
wrist about n_a and n_b."""


def body_slice(b: int) -> slice:
    """Slice of body ``b``'s 12 coordinates in ``q``."""
    return slice(12 * b, 12 * b + 12)


def directors(q: np.ndarray, b: int) -> np.ndarray:
    """Rotation matrix of body ``b`` whose columns are d1, d2, d3, shape (3, 3)."""
    qb = np.asarray(q, dtype=float)[body_slice(b)]
    return np.column_stack([qb[3:6], qb[6:9], qb[9:12]])


def body_point(q: np.ndarray, b: int, local: np.ndarray) -> np.ndarray:
    """World position (m) of the point with body coordinates ``local`` (3,) on body ``b``."""
    qb = np.asarray(q, dtype=float)[body_slice(b)]
    return qb[0:3] + directors(q, b) @ np.asarray(local, dtype=float)


def point_matrix(b: int, local: Sequence[float]) -> np.ndarray:
    """Constant (3, 36) matrix ``A`` with ``A @ q`` the world position of a body point."""
    a = np.zeros((3, N_Q))
    i0 = 12 * b
    a[:, i0 : i0 + 3] = np.eye(3)
    for i in range(3):
        a[:, i0 + 3 + 3 * i : i0 + 6 + 3 * i] = local[i] * np.eye(3)
    return a


@dataclass(frozen=True)
class Body:
    """One rigid body.

    Attributes
    ----------
    name
        ``upper_arm``, ``forearm`` or ``hand``.
    mass
        kg.
    inertia
        Principal moments (J1, J2, J3) about the centre of mass along (d1, d2, d3), kg m^2.
    q0
        Initial coordinates (phi, d1, d2, d3), shape (12,).
    shape
        ``cylinder`` or ``box``.
    dimensions
        Geometry for drawing and reporting (m): cylinders ``length``, ``radius``; box ``length``,
        ``width``, ``thickness``.
    """

    name: str
    mass: float
    inertia: tuple[float, float, float]
    q0: np.ndarray
    shape: str = "cylinder"
    dimensions: Mapping[str, float] = field(default_factory=dict)

    def euler_moments(self) -> np.ndarray:
        """E_i = (J1 + J2 + J3) / 2 - J_i, kg m^2, shape (3,)."""
        j = np.asarray(self.inertia, dtype=float)
        return 0.5 * j.sum() - j


@dataclass(frozen=True)
class CardanJoint:
    """A cardan (universal) joint between a parent and a child body.

    ``parent_point``/``child_point``: the joint centre in each body's director frame (m).
    ``parent_axis`` (n_a, fixed in the parent) and ``child_axis`` (n_b, fixed in the child):
    unit vectors in the respective director frames, perpendicular in every admissible pose.
    """

    parent_point: np.ndarray
    child_point: np.ndarray
    parent_axis: np.ndarray
    child_axis: np.ndarray


@dataclass(frozen=True)
class MarkerSite:
    """A model marker: the body it sits on, its body coordinates and its weight in the fits.

    Attributes
    ----------
    body
        The body it sits on: 0 upper arm, 1 forearm, 2 hand.
    local
        Its body coordinates (m), shape (3,).
    weight
        w_j >= 0 (dimensionless) in every marker residual sum sum_j w_j ||C_j q - mbar_j||^2
        (IK, the marker fit, eq. 5); 1 for the paper's markers, 0 leaves the marker out of the fits.
    """

    body: int
    local: np.ndarray
    weight: float = 1.0

    def __post_init__(self) -> None:
        w = float(self.weight)
        if not np.isfinite(w) or w < 0:
            raise DataError(
                f"a marker's weight must be a finite number >= 0, got {self.weight!r}", field="weight"
            )


@dataclass(frozen=True)
class ArmModel:
    """The personalised arm: geometry, inertia, joints, markers and the initial pose.

    Attributes
    ----------
    bodies
        Upper arm, forearm, hand.
    shoulder_point
        The fixed shoulder centre X_s (world, m), shape (3,); with a moving shoulder, the
        shoulder centre s(t_0) of the first frame.
    shoulder_child
        The shoulder centre in the upper arm's director frame (m), shape (3,).
    elbow, wrist
        The cardan joints (upper arm -> forearm, forearm -> hand).
    markers
        Model marker name -> site, in the trial's marker order (any set, each marker on one body,
        each with a weight >= 0).
    gravity
        Gravity vector (world, m/s^2), shape (3,).
    sources
        Citations for every number not measured.
    info
        Further facts for reports (segment lengths, joint centres at frame 0, ...), JSON-able.
    shoulder_mode
        ``fixed`` (the paper's shoulder, fixed in space at ``shoulder_point``) or ``moving``
        (the shoulder centre is prescribed data s(t), docs/method.md#moving-shoulder).
    shoulder_source
        Where s(t) comes from (for a moving shoulder; e.g. the centroid of labels, or a sphere
        fit in a cluster's frame), for the record.
    """

    bodies: tuple[Body, Body, Body]
    shoulder_point: np.ndarray
    shoulder_child: np.ndarray
    elbow: CardanJoint
    wrist: CardanJoint
    markers: Mapping[str, MarkerSite]
    gravity: np.ndarray
    sources: tuple[str, ...] = ()
    info: Mapping[str, Any] = field(default_factory=dict)
    shoulder_mode: str = "fixed"
    shoulder_source: str = ""

    def __post_init__(self) -> None:
        if self.shoulder_mode not in SHOULDER_MODES:
            raise DataError(
                f"shoulder mode '{self.shoulder_mode}' is not one of {SHOULDER_MODES}", field="shoulder.mode"
            )

    # ------------------------------------------------------------------ derived data
    @property
    def q0(self) -> np.ndarray:
        """Initial configuration, shape (36,)."""
        return np.concatenate([np.asarray(b.q0, dtype=float) for b in self.bodies])

    @property
    def marker_names(self) -> tuple[str, ...]:
        """The model markers, in the trial's order (the order of every marker array and column)."""
        return tuple(self.markers)

    @property
    def marker_weights(self) -> np.ndarray:
        """The markers' weights w_j in :attr:`marker_names` order, shape (n_markers,), >= 0."""
        return np.array([float(s.weight) for s in self.markers.values()], dtype=float)

    def mass_matrix_diagonal(self) -> np.ndarray:
        """Diagonal of the constant mass matrix M, shape (36,)."""
        diag = []
        for b in self.bodies:
            e = b.euler_moments()
            diag += [b.mass] * 3 + [e[0]] * 3 + [e[1]] * 3 + [e[2]] * 3
        return np.asarray(diag, dtype=float)

    def marker_matrix(self, names: Sequence[str] | None = None) -> np.ndarray:
        """Constant matrix C, shape (3 n, 36), with C @ q the stacked marker positions (m)."""
        names = self.marker_names if names is None else tuple(names)
        return np.vstack([point_matrix(self.markers[n].body, self.markers[n].local) for n in names])

    def joint_centres(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """World positions (m) of the shoulder, elbow and wrist centres in pose ``q``."""
        return {
            "shoulder": body_point(q, 0, self.shoulder_child),
            "elbow": body_point(q, 1, self.elbow.child_point),
            "wrist": body_point(q, 2, self.wrist.child_point),
        }

    def joint_centre_matrix(self) -> np.ndarray:
        """Constant (9, 36) matrix mapping q to the stacked shoulder, elbow, wrist centres."""
        return np.vstack(
            [
                point_matrix(0, self.shoulder_child),
                point_matrix(1, self.elbow.child_point),
                point_matrix(2, self.wrist.child_point),
            ]
        )

    # ------------------------------------------------------------------ JSON contract
    def to_dict(self) -> dict[str, Any]:
        """The ``model.json`` contract (issue 3) as plain JSON types."""

        def vec(a: np.ndarray) -> list[float]:
            return [float(x) for x in np.asarray(a, dtype=float)]

        def joint(j: CardanJoint) -> dict[str, list[float]]:
            return {
                "parent_point": vec(j.parent_point),
                "child_point": vec(j.child_point),
                "parent_axis": vec(j.parent_axis),
                "child_axis": vec(j.child_axis),
            }

        shoulder: dict[str, Any] = {"type": "spherical", "child_point": vec(self.shoulder_child)}
        if self.shoulder_mode != "fixed":  # a fixed shoulder's record is the paper's, unchanged
            shoulder |= {"mode": self.shoulder_mode, "source": self.shoulder_source}
        return {
            "bodies": [
                {
                    "name": b.name,
                    "mass": float(b.mass),
                    "inertia": vec(b.inertia),
                    "q0": vec(b.q0),
                    "shape": b.shape,
                    "dimensions": {k: float(v) for k, v in b.dimensions.items()},
                }
                for b in self.bodies
            ],
            "shoulder_point": vec(self.shoulder_point),
            "joints": {
                "shoulder": shoulder,
                "elbow": {"type": "cardan", **joint(self.elbow)},
                "wrist": {"type": "cardan", **joint(self.wrist)},
            },
            "markers": {n: _marker_dict(s, vec) for n, s in self.markers.items()},
            "gravity": vec(self.gravity),
            "sources": list(self.sources),
            "info": jsonable(self.info),
        }

    def to_json(self, path: str | os.PathLike[str]) -> None:
        """Write ``model.json`` atomically (temporary file, then rename)."""
        write_json_atomic(path, self.to_dict())

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], *, file: str | None = None) -> ArmModel:
        """Read the ``model.json`` contract; a missing or malformed field is a DataError."""
        try:
            bodies = []
            for i, bd in enumerate(d["bodies"]):
                if bd["name"] != BODY_NAMES[i]:
                    raise DataError(
                        f"body {i} is '{bd['name']}', expected '{BODY_NAMES[i]}'", file=file, field="bodies"
                    )
                bodies.append(
                    Body(
                        name=bd["name"],
                        mass=float(bd["mass"]),
                        inertia=tuple(float(x) for x in bd["inertia"]),  # type: ignore[arg-type]
                        q0=_arr(bd["q0"], 12),
                        shape=bd.get("shape", "cylinder"),
                        dimensions=dict(bd.get("dimensions", {})),
                    )
                )
            j = d["joints"]

            def cardan(jd: Mapping[str, Any]) -> CardanJoint:
                return CardanJoint(
                    parent_point=_arr(jd["parent_point"], 3),
                    child_point=_arr(jd["child_point"], 3),
                    parent_axis=_arr(jd["parent_axis"], 3),
                    child_axis=_arr(jd["child_axis"], 3),
                )

            markers = {n: _site(n, m, file) for n, m in d["markers"].items()}
            if not markers:
                raise DataError("model description has no marker", file=file, field="markers")
            return cls(
                bodies=tuple(bodies),  # type: ignore[arg-type]
                shoulder_point=_arr(d["shoulder_point"], 3),
                shoulder_child=_arr(j["shoulder"]["child_point"], 3),
                elbow=cardan(j["elbow"]),
                wrist=cardan(j["wrist"]),
                markers=markers,
                gravity=_arr(d["gravity"], 3),
                sources=tuple(d.get("sources", ())),
                info=dict(d.get("info", {})),
                shoulder_mode=str(j["shoulder"].get("mode", "fixed")),
                shoulder_source=str(j["shoulder"].get("source", "")),
            )
        except KeyError as exc:
            raise DataError(f"model description lacks the field {exc}", file=file, field=str(exc)) from exc
        except (TypeError, ValueError) as exc:
            raise DataError(f"model description is malformed: {exc}", file=file) from exc

    @classmethod
    def from_json(cls, path: str | os.PathLike[str]) -> ArmModel:
        """Read ``model.json``."""
        path = Path(path)
        try:
            d = json.loads(path.read_text())
        except FileNotFoundError as exc:
            raise DataError("model file not found", file=path) from exc
        except json.JSONDecodeError as exc:
            raise DataError(f"not valid JSON: {exc}", file=path) from exc
        return cls.from_dict(d, file=str(path))


def _marker_dict(site: MarkerSite, vec: Any) -> dict[str, Any]:
    """One marker's record in ``model.json``: body and local, and its weight only when it is not 1
    (so that the paper's markers' records stay as they were)."""
    out: dict[str, Any] = {"body": BODY_NAMES[site.body], "local": vec(site.local)}
    if float(site.weight) != 1.0:
        out["weight"] = float(site.weight)
    return out


def _site(name: str, record: Mapping[str, Any], file: str | None) -> MarkerSite:
    """One marker's :class:`MarkerSite` from its ``model.json`` record (weight default 1)."""
    try:
        return MarkerSite(
            body=BODY_NAMES.index(record["body"]),
            local=_arr(record["local"], 3),
            weight=float(record.get("weight", 1.0)),
        )
    except DataError as exc:
        raise DataError(exc.message, file=file, field=f"markers.{name}.weight") from None


def _arr(x: Any, n: int) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.shape != (n,):
        raise ValueError(f"expected {n} numbers, got shape {a.shape}")
    return a


def _unit(v: np.ndarray, what: str) -> np.ndarray:
    n = float(np.linalg.norm(v))
    if n < 1e-9:
        raise DataError(f"degenerate geometry: {what} has zero length", field=what)
    return np.asarray(v, dtype=float) / n


def _perp(axis: np.ndarray, to: np.ndarray, what: str) -> np.ndarray:
    """Unit part of ``axis`` perpendicular to the unit vector ``to``."""
    return _unit(axis - np.dot(axis, to) * to, what)


@dataclass(frozen=True)
class SegmentInertia:
    """Mass and inertia data of one segment, scaled to the subject.

    ``com_fraction``: centre of mass from the proximal joint as a fraction of the segment length.
    ``inertia``: (J1, J2, J3) about (d1, d2, d3), kg m^2.
    """

    mass: float
    com_fraction: float
    inertia: tuple[float, float, float]


def from_geometry(
    *,
    shoulder: np.ndarray,
    elbow: np.ndarray,
    wrist: np.ndarray,
    hand_direction_point: np.ndarray,
    elbow_axis: np.ndarray,
    wrist_axis: np.ndarray,
    hand_length: float,
    segments: Sequence[SegmentInertia],
    radii: Sequence[float],
    hand_width: float,
    hand_thickness: float,
    marker_positions: Mapping[str, tuple[int, np.ndarray]],
    gravity: np.ndarray,
    sources: Sequence[str] = (),
    info: Mapping[str, Any] | None = None,
    shoulder_mode: str = "fixed",
    shoulder_source: str = "",
    marker_weights: Mapping[str, float] | None = None,
) -> ArmModel:
    """Build an admissible model in the pose given by world joint centres and axes.

    Parameters
    ----------
    shoulder, elbow, wrist
        Joint centres (world, m), shape (3,).
    hand_direction_point
        A world point distal to the wrist that fixes the hand's long axis d3 (for example the hand
        marker), shape (3,).
    elbow_axis, wrist_axis
        Flexion axes (world, any length, e.g. lateral minus medial epicondyle; radial minus ulnar
        styloid), shape (3,).  Each is made perpendicular to the distal segment's long axis so
        that the cardan constraint n_a . n_b = 0 holds exactly in the initial pose.
    hand_length
        Wrist centre to the hand's distal end (m).
    segments
        Mass data of upper arm, forearm, hand.
    radii
        Cylinder radii of upper arm and forearm (m).
    hand_width, hand_thickness
        Box dimensions (m), for drawing only.
    marker_positions
        Model marker name -> (body index, world position at this pose (m)), in the trial's order.
    marker_weights
        Model marker name -> its weight w_j >= 0 (:class:`MarkerSite`); a marker not named weighs 1.
    gravity
        World gravity vector (m/s^2).
    """
    shoulder, elbow, wrist = (np.asarray(x, dtype=float) for x in (shoulder, elbow, wrist))
    l1 = float(np.linalg.norm(elbow - shoulder))
    l2 = float(np.linalg.norm(wrist - elbow))
    e3 = _unit(elbow - shoulder, "upper arm axis")
    f3 = _unit(wrist - elbow, "forearm axis")
    h3 = _unit(np.asarray(hand_direction_point, dtype=float) - wrist, "hand axis")
    e1 = _perp(np.asarray(elbow_axis, dtype=float), e3, "elbow axis")
    r1 = np.column_stack([e1, np.cross(e3, e1), e3])
    f1 = _perp(np.asarray(wrist_axis, dtype=float), f3, "wrist axis")
    r2 = np.column_stack([f1, np.cross(f3, f1), f3])
    h1 = _perp(np.asarray(wrist_axis, dtype=float), h3, "wrist axis (hand)")
    r3 = np.column_stack([h1, np.cross(h3, h1), h3])
    n_elbow = _perp(np.asarray(elbow_axis, dtype=float), f3, "elbow flexion axis")  # n_a world
    lengths = (l1, l2, float(hand_length))
    rots = (r1, r2, r3)
    proximal = (shoulder, elbow, wrist)
    phis = [proximal[i] + segments[i].com_fraction * lengths[i] * rots[i][:, 2] for i in range(3)]

    def local(b: int, x: np.ndarray) -> np.ndarray:
        return rots[b].T @ (np.asarray(x, dtype=float) - phis[b])

    dims = (
        {"length": l1, "radius": float(radii[0])},
        {"length": l2, "radius": float(radii[1])},
        {"length": float(hand_length), "width": float(hand_width), "thickness": float(hand_thickness)},
    )
    bodies = tuple(
        Body(
            name=BODY_NAMES[i],
            mass=float(segments[i].mass),
            inertia=tuple(float(x) for x in segments[i].inertia),  # type: ignore[arg-type]
            q0=np.concatenate([phis[i], rots[i][:, 0], rots[i][:, 1], rots[i][:, 2]]),
            shape="box" if i == 2 else "cylinder",
            dimensions=dims[i],
        )
        for i in range(3)
    )
    return ArmModel(
        bodies=bodies,  # type: ignore[arg-type]
        shoulder_point=shoulder,
        shoulder_child=local(0, shoulder),
        elbow=CardanJoint(
            parent_point=local(0, elbow),
            child_point=local(1, elbow),
            parent_axis=r1.T @ n_elbow,
            child_axis=np.array([0.0, 0.0, 1.0]),
        ),
        wrist=CardanJoint(
            parent_point=local(1, wrist),
            child_point=local(2, wrist),
            parent_axis=r2.T @ h1,
            child_axis=np.array([0.0, 1.0, 0.0]),
        ),
        markers={
            n: MarkerSite(body=b, local=local(b, x), weight=float((marker_weights or {}).get(n, 1.0)))
            for n, (b, x) in marker_positions.items()
        },
        gravity=np.asarray(gravity, dtype=float),
        sources=tuple(sources),
        info=dict(info or {}),
        shoulder_mode=shoulder_mode,
        shoulder_source=shoulder_source,
    )
