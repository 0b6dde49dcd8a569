"""The task's geometry from the markers: the circle a hand point moves on (a steering wheel's rim).

NUMERIC only.  :func:`fit_circle` fits a circle in 3D to a point's path: the plane first (the
least-squares plane through the points: their centroid and the direction of least spread, from a
singular value decomposition), then the circle in that plane (the algebraic least squares of
Kasa (1976), refined by Gauss-Newton on the geometric distances; the fits Chernov (2010) surveys).
A hand that grips a turning wheel moves rigidly with it, so every hand-fixed point moves on a
circle about the wheel's axis; the fit of the hand marker's path gives the circle of that point.

A fit is refused when the path cannot determine the circle: points on a line (the plane is
undetermined), an arc too short for its curvature to be told from noise (``min_arc_deg``), or a
residual beyond ``max_residual``.

* I. Kasa (1976). A circle fitting procedure and its error analysis. IEEE Transactions on
  Instrumentation and Measurement IM-25(1):8-14.
* N. Chernov (2010). Circular and Linear Regression: Fitting Circles and Lines by Least Squares.
  Chapman & Hall/CRC.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from armocap.errors import DataError

__all__ = ["Circle", "fit_circle"]

MIN_POINTS = 5
"""Fewest finite points a circle fit takes."""


@dataclass(frozen=True, eq=False)
class Circle:
    """A circle in 3D and how well a path fits it.

    Attributes
    ----------
    centre
        Shape (3,), m.
    axis
        Shape (3,), the unit normal of the circle's plane (its largest component positive).
    radius
        m.
    rms_residual, max_residual
        m, the points' distances from the circle (in the plane and out of it together).
    out_of_plane_rms
        m, the points' distances from the plane alone.
    arc_deg
        The arc the points span about the centre (degrees; 360 less the largest angular gap).
    n_points
        The finite points used.
    """

    centre: np.ndarray
    axis: np.ndarray
    radius: float
    rms_residual: float
    max_residual: float
    out_of_plane_rms: float
    arc_deg: float
    n_points: int

    def distances(self, points: np.ndarray) -> np.ndarray:
        """Each point's distance from the circle (m), shape (n,)."""
        d = np.asarray(points, dtype=float) - self.centre
        normal = d @ self.axis
        radial = np.linalg.norm(d - np.outer(normal, self.axis), axis=1) - self.radius
        return np.sqrt(radial**2 + normal**2)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Circle:
        """A circle from :meth:`to_dict`'s output."""
        return cls(
            centre=np.asarray(d["centre_m"], dtype=float),
            axis=np.asarray(d["axis"], dtype=float),
            radius=float(d["radius_m"]),
            rms_residual=float(d["rms_residual_m"]),
            max_residual=float(d["max_residual_m"]),
            out_of_plane_rms=float(d["out_of_plane_rms_m"]),
            arc_deg=float(d["arc_deg"]),
            n_points=int(d["n_points"]),
        )

    @classmethod
    def given(cls, centre: Any, axis: Any, radius: float, points: np.ndarray) -> Circle:
        """A circle given in the config (axis normalised), with ``points``' distances from it."""
        a = np.asarray(axis, dtype=float)
        circle = cls(
            np.asarray(centre, dtype=float), a / np.linalg.norm(a), float(radius), 0.0, 0.0, 0.0, 0.0, 0
        )
        x = np.asarray(points, dtype=float)
        x = x[np.isfinite(x).all(axis=1)]
        dist = circle.distances(x)
        out = float(np.sqrt(np.mean(((x - circle.centre) @ circle.axis) ** 2))) if len(x) else float("nan")
        xy_arc = 0.0
        if len(x) >= 2:
            e1 = np.linalg.svd(np.eye(3) - np.outer(circle.axis, circle.axis))[0][:, :2]
            xy = (x - circle.centre) @ e1
            xy_arc = _arc_deg(xy, np.zeros(2))
        return cls(
            circle.centre, circle.axis, circle.radius, float(np.sqrt(np.mean(dist**2))) if len(x) else float("nan"),
            float(dist.max()) if len(x) else float("nan"), out, xy_arc, len(x),
        )  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types (m, degrees)."""
        return {
            "centre_m": [float(v) for v in self.centre],
            "axis": [float(v) for v in self.axis],
            "radius_m": float(self.radius),
            "rms_residual_m": float(self.rms_residual),
            "max_residual_m": float(self.max_residual),
            "out_of_plane_rms_m": float(self.out_of_plane_rms),
            "arc_deg": float(self.arc_deg),
            "n_points": int(self.n_points),
        }


def _plane(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Centroid (3,), in-plane basis (2, 3), unit normal (3,) and singular values of the plane fit."""
    centroid = points.mean(axis=0)
    _, sv, vt = np.linalg.svd(points - centroid, full_matrices=False)
    normal = vt[2] if vt[2][np.argmax(np.abs(vt[2]))] > 0 else -vt[2]
    return centroid, vt[:2], normal, sv


def _circle_2d(xy: np.ndarray, iterations: int = 50) -> tuple[np.ndarray, float]:
    """Centre (2,) and radius of the circle through 2D points: Kasa's algebraic fit, refined by
    Gauss-Newton on the geometric distances |x - c| - r."""
    a = np.column_stack([2.0 * xy, np.ones(len(xy))])
    sol = np.linalg.lstsq(a, (xy**2).sum(axis=1), rcond=None)[0]
    c = sol[:2]
    r = float(np.sqrt(sol[2] + c @ c))
    for _ in range(iterations):
        d = xy - c
        rho = np.linalg.norm(d, axis=1)
        res = rho - r
        jac = np.column_stack([-d / rho[:, None], -np.ones(len(xy))])
        step = np.linalg.lstsq(jac, -res, rcond=None)[0]
        c, r = c + step[:2], r + float(step[2])
        if np.abs(step).max() < 1e-14:
            break
    return c, r


def _arc_deg(xy: np.ndarray, centre: np.ndarray) -> float:
    angles = np.sort(np.arctan2(xy[:, 1] - centre[1], xy[:, 0] - centre[0]))
    gaps = np.diff(np.concatenate([angles, [angles[0] + 2.0 * np.pi]]))
    return float(np.degrees(2.0 * np.pi - gaps.max()))


HAND_WHEEL_RADII = (0.05, 1.0)
"""m: the radii a wheel turned by hand has (a steering wheel's is 0.15-0.25 m); a fitted circle
outside them that also fits badly is named as a likely unit error."""


def fit_circle(
    points: np.ndarray,
    *,
    max_residual: float,
    min_arc_deg: float,
    context: Mapping[str, Any] | None = None,
) -> Circle:
    """The least-squares circle of a path (plane, then circle in it); refused when ill-posed.

    Parameters
    ----------
    points
        Shape (n, 3), m, NaN rows ignored.
    max_residual
        m, the largest RMS distance of the points from the circle.
    min_arc_deg
        Degrees, the least arc the points must span about the centre.
    context
        ``trial``, ``file``, ``field`` for the error messages.

    Raises
    ------
    DataError
        Fewer than :data:`MIN_POINTS` points; points on a line; an arc below ``min_arc_deg``; an
        RMS residual above ``max_residual``.
    """
    ctx = dict(context or {})
    x = np.asarray(points, dtype=float)
    x = x[np.isfinite(x).all(axis=1)]
    if len(x) < MIN_POINTS:
        raise DataError(f"a circle fit needs {MIN_POINTS} points or more, got {len(x)}", **ctx)
    centroid, basis, normal, sv = _plane(x)
    if not sv[1] > 1e-6 * max(sv[0], 1e-300):
        raise DataError(
            "the hand's path is a straight line: no circle (and no wheel plane) is determined; "
            "give the wheel in the config (task.wheel) or choose a window in which the hand turns it",
            **ctx,
        )
    xy = (x - centroid) @ basis.T
    c2, radius = _circle_2d(xy)
    arc = _arc_deg(xy, c2)
    if not arc >= min_arc_deg:
        raise DataError(
            f"the hand's path spans an arc of {arc:.1f} degrees about the fitted centre (need "
            f"{min_arc_deg:g}): too short for its curvature to be told from noise (radius "
            f"{radius:.3f} m); give the wheel in the config (task.wheel), lengthen the window, or "
            "lower task.min_arc_deg",
            **ctx,
        )
    centre = centroid + c2 @ basis
    circle = Circle(centre, normal, radius, 0.0, 0.0, 0.0, arc, len(x))
    dist = circle.distances(x)
    rms = float(np.sqrt(np.mean(dist**2)))
    out = float(np.sqrt(np.mean(((x - centre) @ normal) ** 2)))
    if not rms <= max_residual:
        unit = (
            ""
            if HAND_WHEEL_RADII[0] <= radius <= HAND_WHEEL_RADII[1]
            else f"; a radius of {radius:.3g} m is no hand wheel's: are the positions in the unit the file declares?"
        )
        raise DataError(
            f"the hand's path is not a circle: RMS distance {1000 * rms:.1f} mm from the best circle "
            f"(radius {radius:.3f} m; {1000 * out:.1f} mm out of its plane) exceeds "
            f"{1000 * max_residual:g} mm (task.max_residual): the hand does not hold the rim in this "
            f"window, or the marker slides; give the wheel in the config or choose another window{unit}",
            **ctx,
        )
    return Circle(centre, normal, float(radius), rms, float(dist.max()), out, arc, len(x))


WRIST_MARKERS = ("wr_th", "wr_pi")
"""The markers whose midpoint is the hand segment's proximal end in the hand-turn check."""

MIN_HAND_LEVER = 0.02
"""m: the shortest median length of the wrist-to-marker vector in the circle's plane for which
the hand's turn about the axis is measured (a hand held along the axis turns unseen)."""


def hand_turn(circle: Circle, path: np.ndarray, wrist: np.ndarray) -> float | None:
    """How far the hand turns about the circle's axis per unit of angle the marker travels along
    the circle: the least-squares slope of the angle of the wrist-to-marker vector in the
    circle's plane against the marker's own angle about the centre (both unwrapped).

    A hand on a rim turns with it, whether it grips or slides (its palm stays on the rim): about
    1 (0.96-1.08 on the benchmark set's trials).  A path that only looks like an arc, a reach or
    a drink, leaves the hand's orientation behind (-0.24 to 0.27 on the UE ADL reaches).  None
    where it cannot be measured: fewer than :data:`MIN_POINTS` frames with both points, or the
    wrist-to-marker vector shorter than :data:`MIN_HAND_LEVER` in the plane.
    """
    ok = np.isfinite(path).all(axis=1) & np.isfinite(wrist).all(axis=1)
    x, w = path[ok], wrist[ok]
    if len(x) < MIN_POINTS:
        return None
    n = circle.axis
    e1 = np.linalg.svd(np.eye(3) - np.outer(n, n))[0][:, 0]
    e2 = np.cross(n, e1)

    def in_plane(v: np.ndarray) -> np.ndarray:
        return np.column_stack([v @ e1, v @ e2])

    lever = in_plane(x - w)
    if not np.median(np.linalg.norm(lever, axis=1)) >= MIN_HAND_LEVER:
        return None
    along = in_plane(x - circle.centre)
    theta = np.unwrap(np.arctan2(along[:, 1], along[:, 0]))
    phi = np.unwrap(np.arctan2(lever[:, 1], lever[:, 0]))
    dt, dp = theta - theta.mean(), phi - phi.mean()
    return float(dt @ dp / (dt @ dt)) if dt @ dt > 0 else None


def _check_hand_turn(
    trial: Any, circle: Circle, path: np.ndarray, clean: Mapping[str, Any]
) -> dict[str, Any]:
    """The hand-turn record of ``task.json`` (``hand_turn``); a turn outside ``task.hand_turn``
    is a DataError naming ``trials.<trial>.task``."""
    task = trial.task
    if task.hand_turn is None:
        return {"ratio": None, "range": None, "note": "not checked (task.hand_turn null)"}
    try:
        wrist = 0.5 * sum(
            np.column_stack([np.asarray(clean[f"{m}_{ax}"], dtype=float) for ax in "xyz"])
            for m in WRIST_MARKERS
        )
    except KeyError:
        return {"ratio": None, "range": list(task.hand_turn), "note": "not measured: no wr_th and wr_pi"}
    ratio = hand_turn(circle, path, wrist)
    if ratio is None:
        return {
            "ratio": None,
            "range": list(task.hand_turn),
            "note": "not measured: the hand lies along the circle's axis, or too few frames",
        }
    low, high = task.hand_turn
    if not low <= ratio <= high:
        raise DataError(
            f"the {task.marker} marker's path lies on a circle (radius {1000 * circle.radius:.1f} mm, "
            f"arc {circle.arc_deg:.0f} degrees, {1000 * circle.rms_residual:.1f} mm RMS) but the hand "
            f"does not turn with it: it turns {ratio:.2f} degrees about the circle's axis per degree "
            f"along it, outside task.hand_turn [{low:g}, {high:g}] (a hand on a rim turns with it, "
            f"about 1): the path only looks like an arc; this trial has no wheel. Leave task out "
            f"(or contact none), or, for a wheel the hand turns on in its own way, widen "
            f"task.hand_turn or set it null",
            trial=trial.name,
            file=str(trial.file),
            field=f"trials.{trial.name}.task",
        )
    return {"ratio": ratio, "range": [low, high]}


def task_record(trial: Any, clean: Mapping[str, Any]) -> dict[str, Any] | None:
    """The trial's wheel (``task.json``'s ``task``), None for a trial without one.

    ``trial``: its :class:`armocap.config.TrialConfig`; ``clean``: the clean table (columns
    ``<marker>_x, _y, _z`` over the window, the hand less its offset, short gaps filled).  The
    circle is the config's ``task.wheel``, or the least-squares fit of the contact marker's path
    (:func:`fit_circle`; an ill-posed or poor fit is a DataError naming the trial, the file and
    ``trials.<trial>.task``).  Fitted after the arm is personalised, so that a recording in the
    wrong unit is named as such by the arm's own checks first.
    """
    task = trial.task
    if task is None:
        return None
    try:
        path = np.column_stack([np.asarray(clean[f"{task.marker}_{ax}"], dtype=float) for ax in "xyz"])
    except KeyError:
        raise DataError(
            f"the clean table has no marker {task.marker!r} (task.marker)",
            trial=trial.name,
            file=str(trial.file),
            field=f"trials.{trial.name}.task.marker",
        ) from None
    if task.wheel is not None:
        circle, source = Circle.given(*task.wheel, path), "config (task.wheel)"
        if not circle.rms_residual <= task.max_residual:
            raise DataError(
                f"the {task.marker} marker's path is {1000 * circle.rms_residual:.1f} mm RMS from the "
                f"configured circle (largest {1000 * circle.max_residual:.1f} mm), more than "
                f"{1000 * task.max_residual:g} mm (task.max_residual): task.wheel is the circle of the "
                f"marker's own point (the hand less hand_offset), not the rim's; or leave it out for a fit",
                trial=trial.name,
                file=str(trial.file),
                field=f"trials.{trial.name}.task.wheel",
            )
    else:
        context = {"trial": trial.name, "file": str(trial.file), "field": f"trials.{trial.name}.task"}
        circle = fit_circle(
            path, max_residual=task.max_residual, min_arc_deg=task.min_arc_deg, context=context
        )
        source = f"a circle fit of {task.marker}'s path over the window"
    turn = _check_hand_turn(trial, circle, path, clean)
    return {
        "contact": task.contact,
        "marker": task.marker,
        "source": source,
        "circle": circle.to_dict(),
        "hand_turn": turn,
    }


def describe(record: Mapping[str, Any]) -> str:
    """One log line of a :func:`task_record`."""
    c = record["circle"]
    return (
        f"task: {record['marker']} on a circle ({record['source']}): radius {1000 * c['radius_m']:.1f} mm, "
        f"the path {1000 * c['rms_residual_m']:.2f} mm RMS from it (largest {1000 * c['max_residual_m']:.2f} "
        f"mm), arc {c['arc_deg']:.1f} degrees; contact in the trial's own grid: {record['contact']}"
        + _turn_text(record.get("hand_turn"))
    )


def _turn_text(turn: Mapping[str, Any] | None) -> str:
    if not turn:
        return ""
    if turn["ratio"] is None:
        return f"; hand turn {turn['note']}"
    return f"; the hand turns {turn['ratio']:.2f} degrees about the axis per degree along the circle"
