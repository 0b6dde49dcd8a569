"""Model personalisation from the first measured frame and the subject's height and mass.

Paper section 4.1: geometry (joint centres, segment lengths and radii, joint axes, body frames,
marker placement) comes from the first measurement mbar_0; mass, centre of mass and inertia from
an anthropometric table scaled to the subject.

Geometry from frame 0 (lab frame, m):

* shoulder centre: the centroid of the shoulder labels (``shoulder_x..z`` of the clean table);
* elbow centre: the midpoint of the epicondyle markers ``el_in``, ``el_out``; flexion axis along
  them (lateral minus medial);
* wrist centre: the midpoint of the styloid markers ``wr_th``, ``wr_pi``; flexion axis along them
  (radial minus ulnar);
* hand long axis: from the wrist centre towards the hand marker;
* cylinder radii: half the epicondyle and half the styloid distance; hand box width: the styloid
  distance.

Markers are placed on the bodies where they were measured in frame 0: the epicondyles on the upper
arm, elbow tip and styloids on the forearm, the hand marker on the hand.

Inertia: de Leva (1996), Table 4 (male), which adjusts Zatsiorsky-Seluyanov's segment inertia
parameters to joint-centre landmarks: segment mass as a fraction of body mass, centre of mass as a
fraction of the segment length from the proximal joint, radii of gyration (sagittal, transverse,
longitudinal) as fractions of the segment length.  The measured segment lengths are used for the
upper arm and forearm; the hand's length (wrist centre to the third metacarpale) is de Leva's,
scaled by the subject's height over de Leva's mean male stature (1.741 m).
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from armocap.config import MarkerSpec, TrialConfig
from armocap.errors import DataError
from armocap.model.arm import ArmModel, SegmentInertia, from_geometry
from armocap.names import BODY_NAMES, JOINT_LANDMARKS, MODEL_MARKERS

DE_LEVA_SOURCE = (
    "P. de Leva (1996). Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters. "
    "Journal of Biomechanics 29(9):1223-1230, Table 4 (males)."
)
DRILLIS_SOURCE = (
    "R. Drillis, R. Contini (1966). Body segment parameters. Technical Report 1166-03, New York "
    "University (segment lengths as fractions of body height: upper arm 0.186 H, forearm 0.146 H), "
    "as tabulated in D. A. Winter, Biomechanics and Motor Control of Human Movement, 4th ed. (2009), Fig. 4.1."
)
DE_LEVA_STATURE = 1.741
"""m, the mean stature of de Leva's male sample."""


@dataclass(frozen=True)
class SegmentTable:
    """One row of de Leva (1996) Table 4: fractions of body mass and of segment length."""

    mass_fraction: float
    length_m: float
    com_fraction: float
    r_sagittal: float
    r_transverse: float
    r_longitudinal: float


DE_LEVA_MALE: dict[str, SegmentTable] = {
    "upper_arm": SegmentTable(0.0271, 0.2817, 0.5772, 0.285, 0.269, 0.158),
    "forearm": SegmentTable(0.0162, 0.2689, 0.4574, 0.276, 0.265, 0.121),
    "hand": SegmentTable(0.0061, 0.0862, 0.7900, 0.628, 0.513, 0.401),
}


EXPECTED_LENGTH_RATIO = {"upper_arm": 0.186, "forearm": 0.146}
"""Drillis and Contini (1966): segment length / body height."""
LENGTH_RATIO_TOLERANCE = 0.45
log = logging.getLogger(__name__)  # a child of the steps' "armocap" logger: in the rule's log and on stderr

LENGTH_RATIO_WARN = 0.15
"""A segment length this far (fraction) from its ratio to the height is warned about."""
"""Relative deviation from the expected ratio beyond which a length is called implausible."""

GEOMETRY_FIELDS: dict[str, str] = {
    "upper arm axis": "shoulder, markers.el_in, markers.el_out",
    "forearm axis": "markers.el_in, markers.el_out, markers.wr_th, markers.wr_pi",
    "hand axis": "markers.wr_th, markers.wr_pi, markers.hand",
    "elbow axis": "markers.el_in, markers.el_out",
    "elbow flexion axis": "markers.el_in, markers.el_out",
    "wrist axis": "markers.wr_th, markers.wr_pi",
    "wrist axis (hand)": "markers.wr_th, markers.wr_pi",
}
"""The config keys behind each axis the model is built from (for errors)."""


def segment_inertia(table: SegmentTable, body_mass: float, length: float) -> SegmentInertia:
    """Mass, centre-of-mass fraction and principal moments (J1, J2, J3) about (d1, d2, d3).

    d1 is the flexion axis (medio-lateral: de Leva's transverse axis), d2 the antero-posterior
    axis (sagittal), d3 the long axis (longitudinal).
    """
    m = table.mass_fraction * body_mass
    j1 = m * (table.r_transverse * length) ** 2
    j2 = m * (table.r_sagittal * length) ** 2
    j3 = m * (table.r_longitudinal * length) ** 2
    return SegmentInertia(mass=m, com_fraction=table.com_fraction, inertia=(j1, j2, j3))


def _check_plausible(name: str, length: float, height: float, trial: TrialConfig, fields: str) -> None:
    """Refuse a segment length more than LENGTH_RATIO_TOLERANCE off Drillis and Contini's ratio
    to the height (naming the markers and ``subject.height``: either can be wrong); warn with the
    numbers beyond LENGTH_RATIO_WARN (the hand's length is scaled from the height)."""
    expected = EXPECTED_LENGTH_RATIO[name] * height
    if LENGTH_RATIO_WARN < abs(length / expected - 1.0) <= LENGTH_RATIO_TOLERANCE:
        log.warning(
            "trial '%s': the %s is %.3f m in frame 0, %+.0f %% of the %.3f m expected for a subject of "
            "%g m (Drillis and Contini 1966; more than %.0f %% off): check subject.height, which also "
            "scales the hand's length (%.3f m) and every segment's inertia",
            trial.name,
            name.replace("_", " "),
            length,
            100.0 * (length / expected - 1.0),
            expected,
            height,
            100.0 * LENGTH_RATIO_WARN,
            DE_LEVA_MALE["hand"].length_m * height / DE_LEVA_STATURE,
        )
    if abs(length / expected - 1.0) > LENGTH_RATIO_TOLERANCE:
        factor = length / expected
        hint = ""
        for unit, f in (
            ("millimetres declared as metres", 1000.0),
            ("centimetres declared as metres", 100.0),
            ("metres declared as millimetres", 1e-3),
        ):
            if 0.5 < factor / f < 2.0:
                hint = f" This looks like {unit}: check the file's length unit."
        raise DataError(
            f"implausible {name.replace('_', ' ')} length {length:.4g} m in frame 0 for a subject of "
            f"{height:g} m (expected about {expected:.3f} m, Drillis and Contini 1966; more than "
            f"{100 * LENGTH_RATIO_TOLERANCE:.0f} % off): "
            + (hint.strip() if hint else "the markers or subject.height are wrong."),
            trial=trial.name,
            file=str(trial.file),
            field=fields if hint else f"{fields}, subject.height",  # a wrong unit is the file's
        )


def shoulder_motion(clean: pd.DataFrame, shoulder: np.ndarray, trial: TrialConfig) -> float:
    """Largest distance (m) of the shoulder labels' centroid from ``shoulder`` within the window.

    The model's shoulder is a fixed point in space; a recording whose shoulder moves (a trunk
    that leans, a marker on the humerus instead of the acromion) cannot be fitted by it, and the
    motion would be absorbed into the arm's angles.  Beyond ``trial.shoulder_max_motion`` this is
    an error that says where and by how much.
    """
    track = clean[["shoulder_x", "shoulder_y", "shoulder_z"]].to_numpy(dtype=float)
    dist = np.linalg.norm(track - shoulder, axis=1)
    if not np.isfinite(dist).any():
        return float("nan")
    k = int(np.nanargmax(dist))
    worst = float(dist[k])
    limit = trial.shoulder_max_motion if trial.shoulder_mode == "fixed" else None  # moving: it may
    if limit is not None and worst > limit:
        raise DataError(
            f"the shoulder moves {1000 * worst:.0f} mm from its first position within the window "
            f"(largest at frame {k}, t = {clean['t'].iloc[k]:.3f} s); in shoulder mode 'fixed' the "
            f"model's shoulder is one point in space and the limit is {1000 * limit:.0f} mm. If the trunk "
            f"moves, set trials.{trial.name}.shoulder to {{labels: [...], mode: moving}} so that the "
            "shoulder follows its measured centre (docs/method.md#moving-shoulder); otherwise choose "
            "shoulder labels on the acromion or thorax of a seated subject, a window in which the trunk "
            f"is still, or raise trials.{trial.name}.shoulder_max_motion (null: no check) knowing that "
            "the arm's angles will absorb the motion",
            trial=trial.name,
            file=str(trial.file),
            field=f"trials.{trial.name}.shoulder_max_motion",
        )
    return worst


def _order(specs: Mapping[str, MarkerSpec]) -> list[str]:
    """The model's marker order: the paper's for the paper's six, else the config's (as cleaning's)."""
    return list(MODEL_MARKERS) if set(specs) == set(MODEL_MARKERS) else list(specs)


def _static_points(
    pose: Mapping[str, Any] | None, names: list[str], trial: TrialConfig
) -> dict[str, np.ndarray]:
    """The static trial's mean positions of ``names`` (m); a name the static trial lacks is an error."""
    pose = pose or {}
    missing = [n for n in names if pose.get(n) is None]
    if missing:
        raise DataError(
            f"personalise.from static needs every model marker and the shoulder centre in the static "
            f"trial; it lacks {', '.join(missing)} (a marker tracked only in the motion trial, or a lab-"
            "frame shoulder centre): use personalise.from: first_frame, or record them in the static trial",
            trial=trial.name,
            file=str(trial.static.file) if trial.static else str(trial.file),
            field=f"trials.{trial.name}.personalise.from",
        )
    return {n: np.asarray(pose[n], dtype=float) for n in names}


def check_joint_landmarks(specs: Mapping[str, MarkerSpec], trial: TrialConfig) -> None:
    """Each joint needs what defines it (names.JOINT_LANDMARKS); a set that cannot define one is an
    error naming the joint and the missing markers."""
    roles = {
        "elbow": "its centre (the midpoint) and flexion axis from the two epicondyles",
        "wrist": "its centre (the midpoint) and flexion axis from the two styloids",
        "hand": "its long axis from the wrist centre to the hand marker",
    }
    for joint, needed in JOINT_LANDMARKS.items():
        missing = [m for m in needed if m not in specs]
        if missing:
            raise DataError(
                f"the marker set cannot define the {joint}: personalisation takes {roles[joint]} "
                f"({', '.join(needed)}); missing: {', '.join(missing)}. Map them to labels (or to "
                "landmarks of a static trial carried by a cluster: source static)",
                trial=trial.name,
                file=str(trial.file),
                field=f"trials.{trial.name}.markers",
            )


def _shoulder_rule(trial: TrialConfig) -> str:
    """How the model's shoulder was found, for ``info.rules``."""
    if trial.shoulder_spec is None:
        return "centroid of the shoulder labels, frame 0"
    what = {
        "centroid": "centroid of the shoulder labels",
        "sphere_fit": "sphere fit of the elbow centre in the shoulder cluster's frame",
        "calibrated": "the calibration stage's centre, fixed in the shoulder labels' frame",
    }[trial.shoulder_centre]
    if trial.shoulder_mode == "moving":
        return f"{what}, every frame (a prescribed, moving shoulder centre)"
    return f"{what}, frame 0"


def personalise(
    clean: pd.DataFrame,
    trial: TrialConfig,
    *,
    frame: int = 0,
    shoulder_record: dict[str, Any] | None = None,
    static_pose: Mapping[str, Any] | None = None,
) -> ArmModel:
    """Build the personalised model from one frame of the clean table (default: the first).

    The shoulder centre is the clean table's ``shoulder_x..z`` at that frame: the labels'
    centroid, or the sphere fit's centre (cleaning decides, ``trials.<name>.shoulder.centre``).
    With ``shoulder.mode: moving`` the model's shoulder follows the clean table's centre s(t)
    (docs/method.md#moving-shoulder): the model records the mode, the source of s and the
    cleaning summary's ``shoulder`` record (``shoulder_record``: the sphere fit's radius,
    residual and frames), and the fixed shoulder's motion limit does not apply.

    With ``personalise.from: static`` the geometry comes from the static trial's mean pose
    (``static_pose``: name -> position (m) of every model marker and ``shoulder``, from the
    cleaning summary); the model is then in that pose, and
    :func:`armocap.mechanics.ik.place_in_frame` puts it into the motion's first frame.

    Raises
    ------
    DataError
        If a marker is missing in that frame or a segment length is implausible for the subject.
    """
    row = clean.iloc[frame]

    def point(name: str) -> np.ndarray:
        x = row[[f"{name}_x", f"{name}_y", f"{name}_z"]].to_numpy(dtype=float)
        if not np.isfinite(x).all():
            raise DataError(
                f"marker '{name}' is missing in frame {frame} (t = {row['t']:.3f} s), which personalisation "
                "needs: fill the gap (cleaning.gap_fill) or start the window elsewhere",
                trial=trial.name,
                file=str(trial.file),
                field=f"markers.{name}" if name != "shoulder" else "shoulder",
            )
        return x

    specs = trial.specs
    check_joint_landmarks(specs, trial)
    if trial.personalise_from == "static":
        p = _static_points(static_pose, [*specs, "shoulder"], trial)
    else:
        p = {m: point(m) for m in (*specs, "shoulder")}
    shoulder = p["shoulder"]
    elbow = 0.5 * (p["el_in"] + p["el_out"])
    wrist = 0.5 * (p["wr_th"] + p["wr_pi"])
    l_upper = float(np.linalg.norm(elbow - shoulder))
    l_fore = float(np.linalg.norm(wrist - elbow))
    # the lengths first: in a wrong length unit every motion looks 1000 times too large
    _check_plausible("upper_arm", l_upper, trial.height, trial, "shoulder, markers.el_in, markers.el_out")
    _check_plausible(
        "forearm", l_fore, trial.height, trial, "markers.el_in, markers.el_out, markers.wr_th, markers.wr_pi"
    )
    motion = shoulder_motion(clean, point("shoulder"), trial)
    elbow_breadth = float(np.linalg.norm(p["el_out"] - p["el_in"]))
    wrist_breadth = float(np.linalg.norm(p["wr_th"] - p["wr_pi"]))
    l_hand = DE_LEVA_MALE["hand"].length_m * trial.height / DE_LEVA_STATURE
    segments = (
        segment_inertia(DE_LEVA_MALE["upper_arm"], trial.mass, l_upper),
        segment_inertia(DE_LEVA_MALE["forearm"], trial.mass, l_fore),
        segment_inertia(DE_LEVA_MALE["hand"], trial.mass, l_hand),
    )
    info = {
        "trial": trial.name,
        "frame": frame,
        "t0": float(row["t"]),
        "subject": {"height_m": trial.height, "mass_kg": trial.mass},
        "joint_centres_frame0": {"shoulder": shoulder, "elbow": elbow, "wrist": wrist},
        "shoulder_motion_max_m": motion,
        "shoulder_max_motion_m": trial.shoulder_max_motion,
        "segment_lengths_m": {"upper_arm": l_upper, "forearm": l_fore, "hand": l_hand},
        "expected_lengths_m": {k: v * trial.height for k, v in EXPECTED_LENGTH_RATIO.items()},
        "elbow_breadth_m": elbow_breadth,
        "wrist_breadth_m": wrist_breadth,
        "rules": {
            "shoulder": _shoulder_rule(trial),
            "elbow": "midpoint of el_in and el_out; flexion axis el_out - el_in",
            "wrist": "midpoint of wr_th and wr_pi; flexion axis wr_th - wr_pi",
            "hand_axis": "wrist centre towards the hand marker",
            "inertia": "de Leva (1996) Table 4 male fractions; measured lengths (upper arm, forearm), "
            "hand length scaled by height",
        },
    }
    if trial.personalise_from == "static":
        info["personalised_from"] = "static trial (mean pose), placed in the motion's first frame by IK"
    if trial.shoulder_spec is not None:  # the object form: what the shoulder is, on record
        info["shoulder"] = {"mode": trial.shoulder_mode, "centre": trial.shoulder_centre}
        info["shoulder"] |= dict(shoulder_record or {})
    source = str((shoulder_record or {}).get("source", trial.shoulder_centre))
    try:
        model = from_geometry(
            shoulder=shoulder,
            elbow=elbow,
            wrist=wrist,
            hand_direction_point=p["hand"],
            elbow_axis=p["el_out"] - p["el_in"],
            wrist_axis=p["wr_th"] - p["wr_pi"],
            hand_length=l_hand,
            segments=segments,
            radii=(0.5 * elbow_breadth, 0.5 * wrist_breadth),
            hand_width=wrist_breadth,
            hand_thickness=0.35 * wrist_breadth,
            marker_positions={m: (BODY_NAMES.index(str(specs[m].body)), p[m]) for m in _order(specs)},
            gravity=trial.gravity(),
            sources=(
                DE_LEVA_SOURCE,
                DRILLIS_SOURCE,
                "Gail et al., section 4.1 (personalisation from frame 0)",
            ),
            info=info,
            shoulder_mode=trial.shoulder_mode,
            shoulder_source=source if trial.shoulder_mode == "moving" else "",
        )
    except DataError as error:  # a zero-length axis: name the markers it is built from
        what = error.field or ""
        raise DataError(
            f"{error.message} in frame {frame} (two markers at one point, or an axis along its "
            f"segment): check the labels of these markers",
            trial=trial.name,
            file=str(trial.file),
            field=GEOMETRY_FIELDS.get(what, what or None),
        ) from error
    weights = {m: specs[m].weight for m in model.markers}
    if any(w != 1.0 for w in weights.values()):  # the paper's markers all weigh 1
        sites = {m: dataclasses.replace(site, weight=weights[m]) for m, site in model.markers.items()}
        model = dataclasses.replace(model, markers=sites)
    return model
