"""A synthetic, realistic OptiTrack recording of a quarter turn of a steering wheel, with its truth.

No recording of the paper is public, so the project ships this one: a right
arm turns a steering wheel through a quarter turn (paper section 2), the kinematic ground truth is
known exactly, and soft-tissue artefacts, white noise and short occlusion gaps make it look like a
Motive lab export.  The truth is KINEMATIC (a smooth task in the wheel's angle, solved by inverse
kinematics), never produced by the project's optimal control, so that comparing the pipeline's
results with it is a fair test.  Nor is it the mirror of the pipeline's model: its joint centres
are not the landmark midpoints, its flexion axes do not run through the landmark pairs, its
shoulder cluster sits centimetres from the glenohumeral centre and its markers are off their
landmarks from the first frame on (see `Where the truth differs from the model`_), so even
artefact-free markers do not give the true joint centres by the personalisation's rules.

Lab frame (Motive default, Y up, right-handed, metres internally)
-----------------------------------------------------------------
The subject sits facing **-Z**: +X is the subject's right, +Y is up, +Z points backwards (from the
wheel towards the driver).  The origin is on the floor, in the subject's mid-sagittal plane, under
the shoulders.  The right shoulder joint centre is fixed at ``shoulder_centre`` (default
(0.18, 1.05, 0.00) m: seat height about 0.45 m plus a seated shoulder height of about 0.6 m), or
moves about it with the trunk if a trunk sway is set (see `Trunk sway`_; off by default).

Arm (same joint structure as :mod:`armocap.model.arm`)
--------------------------------------------------
Three rigid segments, upper arm, forearm and hand, whose body frames coincide with the lab axes in
the **reference pose** (all seven angles zero): arm hanging vertically, elbow fully extended,
forearm in neutral rotation (thumb forwards, palm facing medially, i.e. towards -X), wrist neutral.
Segment lengths are fractions of the body height from Drillis & Contini (1966), as tabulated by
Winter (2009, Fig. 4.1): upper arm (shoulder to elbow centre) 0.186 H, forearm (elbow to wrist
centre) 0.146 H, hand (wrist centre to fingertip) 0.108 H; for H = 1.76 m: 0.327, 0.257, 0.190 m.

* D. A. Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed., Wiley, 2009, ch. 4,
  after R. Drillis & R. Contini, *Body Segment Parameters*, Report 1166-03, New York University,
  School of Engineering and Science, 1966.

Steering wheel (defaults): rim circle of radius 0.19 m centred at (0.00, 0.84, -0.46) m, i.e.
0.21 m below and 0.46 m in front of the shoulder, in the subject's mid-sagittal plane; the wheel
plane is tilted 25 degrees from vertical (its axis points backwards and up, as in a car).  The right
fist grips the rim from 4 o'clock (-30 degrees from 3 o'clock, counter-clockwise as seen by the
driver) and turns it to 1 o'clock (+60 degrees), a left turn.  The resulting joint ranges (deg):
sh_1 15..57, sh_2 -11..12, sh_3 -8..31, el_flex 76..85, el_pro -19..18, wr_flex -13..26,
wr_dev -25..2.

Joints and the seven angles (radians in the truth file; names as in the truth columns):

``sh_1, sh_2, sh_3``
    Shoulder, spherical: ``R_upper = Rx(sh_1) Rz(sh_2) Ry(sh_3)``, an intrinsic X-Z'-Y'' sequence
    of the reference (lab) axes: flexion about the lateral axis (+ = arm forwards), then abduction
    about the rotated forward axis (+ = arm away from the body, to +X), then internal rotation about
    the humerus' long axis (+ = internal).  Singular only at 90 degrees of abduction.
``el_flex, el_pro``
    Elbow, cardan about the true elbow centre: ``R_fore = R_upper Rot(n_a, el_flex) Rot(n_b,
    el_pro)`` with n_a the true flexion axis (medial -> lateral, fixed in the upper arm; + =
    flexion, 0 = full extension), ``elbow_axis_deviation`` = 6.6 deg from the epicondyle line
    (+X) and ``elbow_axes_angle`` = 88.1 deg from n_b (:func:`elbow_flexion_axis`), and n_b = +Y
    (the forearm's long axis, wrist -> elbow, fixed in the forearm; + = pronation, 0 = neutral).
``wr_flex, wr_dev``
    Wrist, cardan about the true wrist centre: ``R_hand = R_fore Rot(n_a, wr_flex) Rot(n_b,
    wr_dev)`` with n_a the true flexion axis (ulnar -> radial side, fixed in the forearm; + =
    palmar flexion), the styloid line (0, -0.1, -1)/|.| (the radial styloid lies a little more
    distal) turned by ``wrist_axis_deviation`` = 4 deg about n_b (:func:`wrist_flexion_axis`), and
    n_b = +X (the hand's palmar -> dorsal normal, fixed in the hand; + = radial deviation).

Body frames and orientations: each segment's frame is the lab's axes in the reference pose,
carried with the segment, so the truth's ``<body>_R<i><j>`` (lab <- segment, row-major) are
``R_upper``, ``R_fore`` and ``R_hand`` above (the identity in the reference pose).

Where the truth differs from the model
--------------------------------------
The personalisation (docs/method.md#personalisation) takes the elbow centre as the epicondyle
markers' midpoint, the wrist centre as the styloid markers' midpoint, the flexion axes along those
pairs and the shoulder centre as the shoulder labels' centroid, all from the first frame of the
window.  The generator's anatomy differs from each rule, by amounts of the size reported in the
literature (values, units and sources of every parameter: the truth's JSON sidecar):

* Elbow centre = epicondyle midpoint + ``elbow_centre_offset`` (default 4 mm anterior and 4 mm
  distal, 5.7 mm; upper arm frame).  The flexion axis runs through the centres of the trochlea and
  the capitellum (London 1981), not through the epicondyles, whose midpoint is the ISB's elbow
  centre by convention (Wu et al. 2005).  The offset's size is an ASSUMPTION of a few millimetres.
* Elbow flexion axis: 6.6 deg from the epicondyle line and 88.1 deg from the pronation axis,
  the means Chin et al. (2010) measured between the functional flexion axis and the line from the
  medial to the lateral epicondyle, and between the pronation-supination and flexion axes.  The
  direction of the tilt (the lateral end posterior and slightly proximal) is an assumption.
* Wrist centre = styloid midpoint + ``wrist_centre_offset`` (default 6 mm distal, 1 mm palmar,
  6.1 mm; forearm frame): the wrist's best-fit pivot lies in the proximal pole of the capitate
  (Rainbow et al. 2008), distal of the styloid processes.  The size is an ASSUMPTION of a few
  millimetres, the order of the scatter of the wrist's helical axes about that pivot (up to 4.5 mm,
  Rainbow et al. 2008) and of the distance between its flexion and deviation axes (3.9 mm, Neu et
  al. 2001).
* Wrist flexion axis: the styloid line turned by 4 deg (an ASSUMPTION of a few degrees; no
  landmark pair gives the flexion axis exactly, Neu et al. 2001).
* Shoulder: the Shoulder rigid body is an acromion cluster whose centroid lies
  ``shoulder_cluster_offset`` from the glenohumeral centre (default 5 mm lateral, 45 mm up, 10 mm
  back, 46 mm; an ASSUMPTION of centimetres, the cluster sitting on the acromion above the humeral
  head).  The glenohumeral centre is not palpable: the ISB recommends estimating it by regression or
  functionally (Wu et al. 2005), e.g. by regression on scapular landmarks (Meskers et al. 1998).
  The cluster is rigid on the trunk (fixed unless `Trunk sway`_ is set): its centroid moves only by
  its sub-millimetre artefact and noise (and with the trunk).  A pipeline that takes the centroid as the fixed shoulder centre fits the
  arm worse; it needs a functional or offset shoulder centre to fit well.
* Soft-tissue artefact at the start: each marker is off its landmark by a constant displacement
  (``sta_static_fraction`` = 0.5 of its peak sliding, e.g. 6 mm at the epicondyles) already in the
  static pose and the first frame, on top of the motion-dependent sliding (see Artefacts).

So inverse kinematics of the personalised model on the ARTEFACT-FREE landmarks, with the true
shoulder centre, still misses the true elbow and wrist centres by about 5.6 and 6.0 mm while
fitting the markers to about 1 mm (tests/test_synth.py).

* J. T. London (1981). Kinematics of the elbow. J Bone Joint Surg Am 63(4):529-535.
* G. Wu, F. C. T. van der Helm, H. E. J. Veeger et al. (2005). ISB recommendation on definitions of
  joint coordinate systems of various joints for the reporting of human joint motion - Part II:
  shoulder, elbow, wrist and hand. Journal of Biomechanics 38(5):981-992.
* C. G. M. Meskers, F. C. T. van der Helm, L. A. Rozendaal, P. M. Rozing (1998). In vivo
  estimation of the glenohumeral joint rotation center from scapular bony landmarks by linear
  regression. Journal of Biomechanics 31(1):93-96.
* A. Chin, D. Lloyd, J. Alderson, B. Elliott, P. Mills (2010). A marker-based mean finite helical
  axis model to determine elbow rotation axes and kinematics in vivo. Journal of Applied
  Biomechanics 26(3):305-315.
* C. P. Neu, J. J. Crisco, S. W. Wolfe (2001). In vivo kinematic behavior of the radio-capitate
  joint during wrist flexion-extension and radio-ulnar deviation. Journal of Biomechanics
  34(11):1429-1438.
* M. J. Rainbow et al. (2008). Gender differences in capitate kinematics are eliminated after
  accounting for variation in carpal size. Journal of Biomechanical Engineering 130(4):041003.
* A. Leardini, L. Chiari, U. Della Croce, A. Cappozzo (2005). Human movement analysis using
  stereophotogrammetry. Part 3. Soft tissue artifact assessment and compensation. Gait & Posture
  21(2):212-225 (soft-tissue artefacts in general; the amplitudes below are assumptions).

Markers: lab labels and model names
-----------------------------------
=================  ==========  ================================================================
lab label          model name  where (rigid on)
=================  ==========  ================================================================
``RElbowIn``       ``el_in``   medial epicondyle (upper arm)
``RElbowOut``      ``el_out``  lateral epicondyle (upper arm); 0.09 m from ``RElbowIn`` (Table 1)
``RElbowTip``      ``el_tip``  olecranon (forearm); 28 mm posterior, 17 mm proximal of the elbow
                               centre
``RWristThumb``    ``wr_th``   radial styloid (forearm); 0.284 m from the olecranon (measured with
                               the artefact: 0.277, Table 1: 0.28)
``RWristPinky``    ``wr_pi``   ulnar styloid (forearm); 0.264 m from the olecranon (measured:
                               0.257, Table 1: 0.26), 0.10 m from ``RWristThumb`` (Table 1)
``Hand``           ``hand``    rigid body (3 markers ``Hand:Marker1..3`` on the back of the
                               hand); its position is their centroid
``Shoulder``       (shoulder)  rigid body (``Shoulder:Marker1..3`` on the acromion); its
                               centroid is ``shoulder_cluster_offset`` (46 mm) from the
                               glenohumeral centre
``RUpperArm``      (ignored)   lateral upper arm, mid-shaft
=================  ==========  ================================================================

Motion
------
Rest for ``rest_before`` s, then ``cycles`` quarter-turn strokes in ``move_duration`` s, then rest
for ``rest_after`` s, sampled at ``rate`` Hz (t = frame / rate).  Stroke k turns the wheel from 0 to
``turn_angle`` (k even) or back (k odd) with the minimum-jerk law s(u) = 10u^3 - 15u^4 + 6u^5 (zero
velocity and acceleration at both ends).  Wheel angles are positive counter-clockwise as seen by
the driver (a left turn).  The hand grips the rim: the grip point moves on the rim circle and the
hand's orientation turns with the wheel.  The joint angles of each frame solve a weighted least
squares inverse kinematics (:func:`scipy.optimize.least_squares`, complex-step Jacobian) of that
6-D task plus a small regularisation towards a FIXED comfortable posture (never the previous frame),
then a minimum-norm Newton polish puts the grip point on the rim to round-off.  The 7-DOF arm has one
redundant degree of freedom (the elbow's swivel), resolved smoothly by the regularisation.

Defaults (the shipped trial): 91 frames, 0.0 .. 0.90 s; the movement runs 0.20 .. 0.70 s, so the
paper's analysis window [0.20, 0.69] s is its 50 samples, frames 20 .. 69, starting at rest.

Trunk sway
----------
Optionally the trunk rocks, as a driver's does: the shoulder joint centre follows
``s(t) = shoulder_centre + A sin(2 pi f t + phase) u`` (:func:`shoulder_path`, t = frame / rate)
with A = ``trunk_sway_amplitude`` (m), f = ``trunk_sway_frequency`` (Hz), phase =
``trunk_sway_phase`` (rad) and u the unit vector along ``trunk_sway_direction`` (lab; default +Z,
forwards and backwards).  The trunk translates without turning: the Shoulder rigid body (segment 0
of :class:`ArmGeometry`, the acromion cluster) moves with s(t), and so does every joint centre and
marker of the arm, computed by :func:`forward_kinematics` with the shoulder at s(t).  The wheel
stays fixed in the lab and the hand keeps gripping the rim: each frame's joint angles solve the
grip inverse kinematics with the shoulder at that frame's s(t), so the arm's angles change even
while the wheel is still.  The truth's ``shoulder_*`` columns hold s(t).  Artefacts, noise and
gaps are made as without sway (the motion-dependent sliding follows the joint excursion, now
including the sway's; the random draws are the same).  The default A = 0 is the shipped trial,
bit for bit: a fixed shoulder, and no sway entries in the sidecar (they are recorded only for
A > 0, with the sway's largest excursion from its first position within the analysis window).
The project's model has a FIXED shoulder and personalisation refuses a shoulder that moves more
than ``shoulder_max_motion`` (config, 0.05 m) within the window; a sway of 0.04 m at 1 Hz moves
it about 75 mm there (``derived.trunk_sway_excursion_in_window_m`` in the sidecar).

Artefacts
---------
* Soft-tissue artefacts: each marker is displaced from its landmark by ``d(t) = c + A * D^T
  (theta(t) - theta(0)) / max_t |...|`` in its segment's frame: a constant displacement c of size
  ``sta_static_fraction * A`` (present at the static pose and the first frame) plus a fixed random
  (seeded) linear map D of the joint excursion, scaled so that its peak over the trial is the
  stated amplitude A (zero at the start, growing with the motion); both are made mostly tangential
  to the skin.  Markers of one cluster (the two epicondyles; the two styloids; a rigid body's three
  markers) share most of their map and of c, as a sliding velcro jacket would (the epicondyle
  distance stays nearly constant, Table 1).
* White noise: i.i.d. normal, ``noise_sd`` per coordinate, on every marker.  Rigid body positions
  are the centroids of their noisy markers (empty when one of their markers is occluded).
* Gaps: ``(label, first_frame, n_frames)``; the samples are NaN (empty cells in the CSV).

Files
-----
* the Motive CSV (millimetres);
* the truth table ``<trial>.truth.tsv`` (m, rad; :func:`truth_columns`): ``t``; the true joint
  centres ``shoulder_*, elbow_*, wrist_*``; the artefact- and noise-free LANDMARK positions
  ``<marker>_*`` (which differ from the joint centres); the orientations ``<body>_R00 ..
  <body>_R22`` of ``upper_arm, forearm, hand`` (lab <- segment, row-major, printed to 1e-9);
  the seven angles; ``wheel_angle``;
* its sidecar ``<trial>.truth.json``: every :class:`SynthParams` field's value, unit and source
  (a citation, or "assumption" with the reason), derived quantities (segment lengths, offsets,
  axis angles) and the full citations; sorted keys.

Run ``python -m armocap.synth --csv data/raw/steering_quarter_turn.csv --truth
data/raw/steering_quarter_turn.truth.tsv`` to rebuild the shipped files (byte-identical).
"""

from __future__ import annotations

import argparse
import dataclasses
import numbers
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from armocap.errors import ConfigError
from armocap.files import atomic_path, jsonable, write_json_atomic
from armocap.io.writers import write_optitrack_csv

__all__ = [
    "ANGLE_NAMES",
    "LAB_LABELS",
    "PARAMETER_SOURCES",
    "SEGMENT_NAMES",
    "TRUNK_SWAY_FIELDS",
    "ArmGeometry",
    "SynthParams",
    "SyntheticTrial",
    "arm_geometry",
    "forward_kinematics",
    "generate",
    "main",
    "parameter_record",
    "shoulder_path",
    "sidecar_path",
    "solve_inverse_kinematics",
    "trunk_sway_excursion",
    "wheel_angle_law",
    "write_trial",
]

ANGLE_NAMES: tuple[str, ...] = ("sh_1", "sh_2", "sh_3", "el_flex", "el_pro", "wr_flex", "wr_dev")
"""The seven joint angles, in the order of the truth file's columns (see the module docstring)."""

SEGMENT_NAMES: tuple[str, ...] = ("upper_arm", "forearm", "hand")
"""The three bodies whose orientation (lab <- segment) the truth file holds."""

LAB_LABELS: Mapping[str, str] = MappingProxyType(
    {
        "el_in": "RElbowIn",
        "el_out": "RElbowOut",
        "el_tip": "RElbowTip",
        "wr_th": "RWristThumb",
        "wr_pi": "RWristPinky",
        "hand": "Hand",
    }
)
"""Model marker name -> label in the recording (``hand`` is the Hand rigid body's position)."""

SHOULDER_BODY = "Shoulder"
HAND_BODY = "Hand"
UPPER_ARM_LABEL = "RUpperArm"

# Drillis & Contini (1966) segment length / body height ratios, as tabulated by Winter (2009).
UPPER_ARM_RATIO = 0.186
FOREARM_RATIO = 0.146
HAND_RATIO = 0.108

# Physiological limits checked on the inverse kinematics (degrees).
ELBOW_FLEXION_LIMITS_DEG = (50.0, 130.0)
WRIST_LIMIT_DEG = 40.0

# --------------------------------------------------------------------------------------------
# Sources of the parameters (written to the truth's JSON sidecar)
# --------------------------------------------------------------------------------------------

GAIL = (
    "T. Gail, R. Hoffmann, M. Miezal, G. Bleser, S. Leyendecker. Towards bridging the gap between "
    "motion capturing and biomechanical optimal control simulations"
)
WU_2005 = (
    "G. Wu, F. C. T. van der Helm, H. E. J. Veeger et al. (2005). ISB recommendation on definitions of "
    "joint coordinate systems of various joints for the reporting of human joint motion - Part II: "
    "shoulder, elbow, wrist and hand. Journal of Biomechanics 38(5):981-992"
)
MESKERS_1998 = (
    "C. G. M. Meskers, F. C. T. van der Helm, L. A. Rozendaal, P. M. Rozing (1998). In vivo estimation "
    "of the glenohumeral joint rotation center from scapular bony landmarks by linear regression. "
    "Journal of Biomechanics 31(1):93-96"
)
LONDON_1981 = (
    "J. T. London (1981). Kinematics of the elbow. Journal of Bone and Joint Surgery (Am) 63(4):529-535"
)
CHIN_2010 = (
    "A. Chin, D. Lloyd, J. Alderson, B. Elliott, P. Mills (2010). A marker-based mean finite helical "
    "axis model to determine elbow rotation axes and kinematics in vivo. Journal of Applied "
    "Biomechanics 26(3):305-315"
)
NEU_2001 = (
    "C. P. Neu, J. J. Crisco, S. W. Wolfe (2001). In vivo kinematic behavior of the radio-capitate joint "
    "during wrist flexion-extension and radio-ulnar deviation. Journal of Biomechanics 34(11):1429-1438"
)
RAINBOW_2008 = (
    "M. J. Rainbow et al. (2008). Gender differences in capitate kinematics are eliminated after "
    "accounting for variation in carpal size. Journal of Biomechanical Engineering 130(4):041003"
)
LEARDINI_2005 = (
    "A. Leardini, L. Chiari, U. Della Croce, A. Cappozzo (2005). Human movement analysis using "
    "stereophotogrammetry. Part 3. Soft tissue artifact assessment and compensation. Gait & Posture "
    "21(2):212-225"
)
DRILLIS_WINTER = (
    "R. Drillis, R. Contini (1966). Body segment parameters. Report 1166-03, New York University; as "
    "tabulated by D. A. Winter (2009), Biomechanics and Motor Control of Human Movement, 4th ed., Fig. 4.1"
)

PARAMETER_SOURCES: Mapping[str, tuple[str, str]] = MappingProxyType(
    {
        "seed": ("1", "assumption: a fixed seed of numpy.random.default_rng makes the trial deterministic"),
        "rate": ("Hz", f"{GAIL}: the analysis window [0.20, 0.69] s of 50 samples, i.e. 100 Hz"),
        "rest_before": (
            "s",
            "assumption: stillness before the turn, so that the paper's window starts at rest",
        ),
        "move_duration": ("s", "assumption: a 0.5 s quarter turn fills the paper's 50-sample window"),
        "rest_after": ("s", "assumption: stillness after the turn"),
        "cycles": ("1", f"{GAIL}, section 2: one quarter turn of a steering wheel"),
        "turn_angle": ("deg", f"{GAIL}, section 2: a quarter turn"),
        "subject_height": ("m", "assumption: an adult male subject (config/config.yaml, subject.height)"),
        "shoulder_centre": (
            "m, lab",
            "assumption: seat height about 0.45 m plus a seated shoulder height of about 0.6 m, 0.18 m "
            "right of the mid-sagittal plane",
        ),
        "trunk_sway_amplitude": (
            "m",
            "assumption: a driver's trunk rocks by a few centimetres; 0 (the shipped trial) keeps the "
            "shoulder fixed",
        ),
        "trunk_sway_frequency": ("Hz", "assumption: a slow rocking of the trunk, about once a second"),
        "trunk_sway_phase": ("rad", "assumption: the sway's phase at t = 0"),
        "trunk_sway_direction": (
            "1, lab (normalised)",
            "assumption: forwards and backwards (+Z), as a driver's trunk rocks",
        ),
        "wheel_centre": ("m, lab", "assumption: a car-like seating position within the arm's reach"),
        "wheel_radius": ("m", "assumption: a passenger-car steering wheel of about 0.38 m diameter"),
        "wheel_tilt": ("deg", "assumption: a car-like tilt of the wheel plane from vertical"),
        "grip_start_angle": ("deg", "assumption: the right fist at 4 o'clock, turning to 1 o'clock"),
        "grip_back_tilt": ("deg", "assumption: a natural fist on the rim"),
        "grip_oblique": (
            "deg",
            "assumption: a natural fist on the rim (the rim runs obliquely across the palm)",
        ),
        "grip_point": (
            "m, hand frame",
            "assumption: the rim inside the fist, palmar and distal of the wrist",
        ),
        "comfort_posture": (
            "deg",
            "assumption: a comfortable driving posture; resolves the arm's redundancy",
        ),
        "ik_position_weight": ("1/m", "assumption: numerical weight of the generator's inverse kinematics"),
        "ik_orientation_weight": ("1", "assumption: numerical weight of the generator's inverse kinematics"),
        "ik_posture_weights": (
            "1/rad",
            "assumption: small numerical weights, they only fix the elbow's swivel",
        ),
        "shoulder_cluster_offset": (
            "m, lab",
            "assumption (centimetres, as for a cluster on the acromion above the humeral head): the glenohumeral "
            f"centre is not palpable and is estimated, not measured, by {WU_2005} (regression or "
            f"functional methods) and {MESKERS_1998} (regression from scapular landmarks)",
        ),
        "elbow_centre_offset": (
            "m, upper arm reference frame",
            f"assumption (a few millimetres, anterior and distal): the flexion axis passes through "
            f"the centres of the trochlea and the capitellum, {LONDON_1981}, not through the "
            f"epicondyles, whose midpoint is the elbow centre by convention in {WU_2005}",
        ),
        "elbow_axis_deviation": (
            "deg",
            f"{CHIN_2010}: the functional flexion-extension axis is angled at 6.6 deg to the line from "
            "the medial to the lateral epicondyle (mean)",
        ),
        "elbow_axes_angle": (
            "deg",
            f"{CHIN_2010}: the pronation-supination axis intersected the flexion-extension axis at 88.1 deg",
        ),
        "wrist_centre_offset": (
            "m, forearm reference frame",
            f"assumption (a few millimetres, distal and palmar): the wrist's best-fit pivot lies "
            f"in the proximal pole of the capitate, {RAINBOW_2008}, distal of the styloid processes, whose "
            f"midpoint is the usual marker-based wrist centre ({WU_2005} defines the forearm frame on them)",
        ),
        "wrist_axis_deviation": (
            "deg",
            "assumption (a few degrees): the wrist's flexion and deviation axes do not meet in one point "
            f"(3.9 mm apart, {NEU_2001}), and the helical axes lie up to 4.5 mm from the pivot "
            f"({RAINBOW_2008}); no landmark pair gives the flexion axis exactly",
        ),
        "sta_shoulder": (
            "m",
            f"assumption: a rigid acromion cluster over little soft tissue; STA in general: {LEARDINI_2005}",
        ),
        "sta_upper_arm": (
            "m",
            f"assumption: a mid-shaft marker over muscle slides most; STA in general: {LEARDINI_2005}",
        ),
        "sta_elbow": (
            "m",
            f"assumption: skin sliding over the epicondyles during flexion and pronation, sized to the "
            f"spread of the paper's Table 1 distances ({GAIL}); STA in general: {LEARDINI_2005}",
        ),
        "sta_elbow_tip": ("m", f"assumption: skin over the olecranon; STA in general: {LEARDINI_2005}"),
        "sta_wrist": ("m", f"assumption: thin skin over the styloids; STA in general: {LEARDINI_2005}"),
        "sta_hand": (
            "m",
            f"assumption: a rigid cluster on the back of the hand; STA in general: {LEARDINI_2005}",
        ),
        "sta_static_fraction": (
            "1",
            "assumption: a marker stuck on a palpated landmark is already off it in the static pose (palpation "
            f"and skin displacement), by half its peak sliding; STA in general: {LEARDINI_2005}",
        ),
        "sta_normal_fraction": ("1", "assumption: skin slides mostly tangentially"),
        "sta_individual_fraction": ("1", "assumption: markers of one cluster slide nearly alike"),
        "noise_sd": ("m", "assumption: sub-millimetre noise of an optical motion-capture system"),
        "gaps": ("(label, first frame, frames)", "assumption: short occlusions inside the analysis window"),
        "take_name": ("1", "the Motive take name written in the CSV header"),
        "check_physiology": ("1", "switch of the generator: refuse non-physiological postures"),
    }
)
"""SynthParams field -> (unit, source: a citation, or 'assumption' with the reason)."""

TRUNK_SWAY_FIELDS: tuple[str, ...] = (
    "trunk_sway_amplitude",
    "trunk_sway_frequency",
    "trunk_sway_phase",
    "trunk_sway_direction",
)
"""The trunk sway's SynthParams fields; in the sidecar only if the amplitude is non-zero."""

_X = (1.0, 0.0, 0.0)
_Y = (0.0, 1.0, 0.0)
_Z = (0.0, 0.0, 1.0)


# --------------------------------------------------------------------------------------------
# Parameters and results
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SynthParams:
    """Every setting of a synthetic trial; the defaults give the shipped trial.

    Lengths in metres, times in seconds, angles in DEGREES (the truth file's angles are radians),
    except ``trunk_sway_phase`` (rad, the phase of a sine).

    Attributes
    ----------
    seed
        Seed of the :func:`numpy.random.default_rng` that draws the soft-tissue artefact
        directions (first) and the noise (second).
    rate
        Sampling rate (Hz).
    rest_before, move_duration, rest_after
        Stillness before the movement, duration of the whole movement (all strokes), stillness
        after it (s).  Frames: ``round((rest_before + move_duration + rest_after) * rate) + 1``.
    cycles
        Number of quarter-turn strokes in the movement, alternating in direction: 1 is the single
        quarter turn, 2 turns there and back, 4 twice there and back, ...  Each stroke lasts
        ``move_duration / cycles`` and starts and ends at rest (minimum jerk).
    turn_angle
        Wheel angle of one stroke (deg); 90 is a quarter turn.
    subject_height
        Body height (m); segment lengths follow from Drillis & Contini's ratios.
    shoulder_centre
        Right shoulder joint centre in the lab (m): fixed, or the centre of its path with trunk sway.
    trunk_sway_amplitude
        Amplitude A (m, >= 0) of the trunk sway: the shoulder centre follows
        ``shoulder_centre + A sin(2 pi f t + phase) u`` (:func:`shoulder_path`); 0 (the default,
        the shipped trial) keeps it fixed.
    trunk_sway_frequency
        Frequency f of the sway (Hz, > 0).
    trunk_sway_phase
        Phase of the sway at t = 0 (rad).
    trunk_sway_direction
        Direction of the sway in the lab (3 numbers, not all zero; normalised to u): default +Z,
        forwards and backwards.
    wheel_centre
        Centre of the rim circle in the lab (m).
    wheel_radius
        Rim radius (m), measured to the centre line of the rim.
    wheel_tilt
        Tilt of the wheel plane from vertical (deg): the wheel's axis points backwards and up by
        this angle, so that the top of the rim is further from the driver than its bottom.
    grip_start_angle
        Position of the grip on the rim at wheel angle 0 (deg), counter-clockwise as seen by the
        driver from 3 o'clock; the grip ends at ``grip_start_angle + turn_angle``.
    grip_back_tilt
        Orientation of the fist on the rim (deg): the back of the hand faces radially outwards,
        tilted by this angle towards the driver.
    grip_oblique
        Obliquity of the rim across the palm (deg): the hand's radial (thumb) axis is the rim's
        tangent turned by this angle about the back-of-hand normal.
    grip_point
        The point of the hand on the rim's centre line (inside the fist), in the hand's reference
        frame relative to the wrist centre (m): palmar (-X) and distal (-Y) offsets.
    comfort_posture
        The fixed posture the inverse kinematics is regularised towards, the seven angles (deg)
        in the order of :data:`ANGLE_NAMES`.
    ik_position_weight, ik_orientation_weight
        Weights of the grip-point error (per metre) and of the hand's rotation-matrix error.
    ik_posture_weights
        Weights of the seven posture deviations (per radian): small, they only fix the swivel.
    shoulder_cluster_offset
        Centroid of the Shoulder rigid body's three markers minus the glenohumeral joint centre
        (m, lab axes): the cluster sits on the acromion, above, lateral and behind the joint centre.
    elbow_centre_offset
        True elbow centre minus the midpoint of the epicondyle landmarks (m, the upper arm's
        reference axes: +X lateral, +Y proximal, +Z posterior).
    elbow_axis_deviation
        Angle between the true elbow flexion axis and the epicondyle line (deg).
    elbow_axes_angle
        Angle between the true elbow flexion axis and the forearm's long (pronation) axis (deg);
        90 would be a perpendicular cardan joint.
    wrist_centre_offset
        True wrist centre minus the midpoint of the styloid landmarks (m, the forearm's reference
        axes: +X dorsal, +Y proximal, +Z ulnar).
    wrist_axis_deviation
        Angle between the true wrist flexion axis and the styloid line (deg), a turn about the
        hand's dorsal normal (+ = the radial end more distal).
    sta_shoulder, sta_upper_arm, sta_elbow, sta_elbow_tip, sta_wrist, sta_hand
        Peak motion-dependent soft-tissue artefact (m) over the trial of: the Shoulder rigid body
        (common to its 3 markers), RUpperArm, each epicondyle marker, the olecranon marker, each
        styloid marker, the Hand rigid body (common to its 3 markers).
    sta_static_fraction
        Size of each marker's constant displacement from its landmark (present from the first
        frame, the static pose included) as a fraction of its peak motion-dependent artefact.
    sta_normal_fraction
        Weight of the artefact's component normal to the skin relative to its tangential part.
    sta_individual_fraction
        How much the artefact of a marker differs from its cluster's (0 = identical).
    noise_sd
        Standard deviation of the white measurement noise per coordinate (m).
    gaps
        Occlusions as ``(label, first_frame, n_frames)``; label is a lab label (``RElbowTip``,
        ``Hand:Marker2``, ...) or a model name (``el_tip``).  Defaults lie inside the analysis
        window: RElbowTip frames 44..47 (0.44..0.47 s), RWristPinky frames 58..60 (0.58..0.60 s).
    take_name
        Motive take name written in the CSV header.
    check_physiology
        Raise :class:`~armocap.errors.ConfigError` if the inverse kinematics leaves the
        physiological ranges (elbow flexion 50..130 deg, wrist angles within +-40 deg) or misses
        the rim.
    """

    seed: int = 20240
    rate: float = 100.0
    rest_before: float = 0.2
    move_duration: float = 0.5
    rest_after: float = 0.2
    cycles: int = 1
    turn_angle: float = 90.0
    subject_height: float = 1.76
    shoulder_centre: tuple[float, float, float] = (0.18, 1.05, 0.0)
    trunk_sway_amplitude: float = 0.0
    trunk_sway_frequency: float = 1.0
    trunk_sway_phase: float = 0.0
    trunk_sway_direction: tuple[float, float, float] = (0.0, 0.0, 1.0)
    wheel_centre: tuple[float, float, float] = (0.0, 0.84, -0.46)
    wheel_radius: float = 0.19
    wheel_tilt: float = 25.0
    grip_start_angle: float = -30.0
    grip_back_tilt: float = 10.0
    grip_oblique: float = 30.0
    grip_point: tuple[float, float, float] = (-0.03, -0.08, 0.0)
    comfort_posture: tuple[float, ...] = (25.0, 10.0, 10.0, 85.0, 0.0, 0.0, 0.0)
    ik_position_weight: float = 1000.0
    ik_orientation_weight: float = 10.0
    ik_posture_weights: tuple[float, ...] = (0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1)
    shoulder_cluster_offset: tuple[float, float, float] = (0.005, 0.045, 0.010)
    elbow_centre_offset: tuple[float, float, float] = (0.0, -0.004, -0.004)
    elbow_axis_deviation: float = 6.6
    elbow_axes_angle: float = 88.1
    wrist_centre_offset: tuple[float, float, float] = (-0.001, -0.006, 0.0)
    wrist_axis_deviation: float = 4.0
    sta_shoulder: float = 0.0005
    sta_upper_arm: float = 0.008
    sta_elbow: float = 0.012
    sta_elbow_tip: float = 0.010
    sta_wrist: float = 0.004
    sta_hand: float = 0.0015
    sta_static_fraction: float = 0.5
    sta_normal_fraction: float = 0.1
    sta_individual_fraction: float = 0.1
    noise_sd: float = 0.0003
    gaps: tuple[tuple[str, int, int], ...] = (("RElbowTip", 44, 4), ("RWristPinky", 58, 3))
    take_name: str = "steering_quarter_turn"
    check_physiology: bool = True

    @property
    def n_frames(self) -> int:
        """Number of frames of the trial."""
        return int(round((self.rest_before + self.move_duration + self.rest_after) * self.rate)) + 1

    @property
    def analysis_window(self) -> tuple[float, float]:
        """(first, last) sample time (s) of the movement window that starts at rest.

        For the defaults (0.20, 0.69): the paper's 50 samples.
        """
        first = round(self.rest_before * self.rate)
        n = int(round(self.move_duration * self.rate))
        return first / self.rate, (first + n - 1) / self.rate


@dataclass(frozen=True)
class ArmGeometry:
    """The arm's rigid geometry in the reference pose (lab axes, shoulder at the origin), m.

    Attributes
    ----------
    elbow, wrist
        Joint centres in the reference pose, (3,), relative to the shoulder centre.
    elbow_axes, wrist_axes
        (n_a, n_b) unit vectors of the cardan joints in the reference frame, each (3,).
    markers
        Marker label -> (segment, reference position (3,) relative to the shoulder centre);
        segment 0 = trunk (the shoulder markers; it translates with the shoulder centre and is
        fixed in the lab without trunk sway), 1 = upper arm, 2 = forearm, 3 = hand.
    skin_normals
        Marker label -> outward skin normal (3,) in its segment's reference frame.
    clusters
        Marker label -> cluster name (markers of a cluster slide alike).
    grip
        Grip point in the reference pose (3,), relative to the shoulder centre.
    lengths
        Upper arm, forearm and hand lengths (m), Drillis & Contini's ratios times the height
        (between the TRUE joint centres).
    epicondyle_midpoint, styloid_midpoint
        Midpoints of the epicondyle and of the styloid landmarks in the reference pose (3,),
        relative to the shoulder centre: ``elbow - elbow_centre_offset``, ``wrist -
        wrist_centre_offset``.
    shoulder_cluster_centroid
        Centroid of the Shoulder rigid body's markers (3,), relative to the shoulder centre.
    """

    elbow: np.ndarray
    wrist: np.ndarray
    elbow_axes: tuple[np.ndarray, np.ndarray]
    wrist_axes: tuple[np.ndarray, np.ndarray]
    markers: Mapping[str, tuple[int, np.ndarray]]
    skin_normals: Mapping[str, np.ndarray]
    clusters: Mapping[str, str]
    grip: np.ndarray
    lengths: tuple[float, float, float]
    epicondyle_midpoint: np.ndarray
    styloid_midpoint: np.ndarray
    shoulder_cluster_centroid: np.ndarray


@dataclass(frozen=True)
class SyntheticTrial:
    """A generated trial: what the cameras saw, and the truth.

    Attributes
    ----------
    params
        The parameters it was generated from.
    times
        Sample times (s), shape (n,), ``frame / rate``.
    positions
        Label -> measured positions (m, lab), shape (n, 3), NaN in gaps; includes the rigid bodies'
        positions under their names and their markers as ``<body>:Marker<i>``.
    truth
        The ground truth table written to ``<trial>.truth.tsv`` (see :func:`truth_columns`).
    rigid_bodies
        Rigid body name -> its three marker labels.
    grip
        True grip point (m, lab), shape (n, 3), on the rim circle.
    sta
        Label -> soft-tissue artefact displacement (m, lab), shape (n, 3), before noise.
    """

    params: SynthParams
    times: np.ndarray
    positions: dict[str, np.ndarray]
    truth: pd.DataFrame
    rigid_bodies: dict[str, list[str]]
    grip: np.ndarray
    sta: dict[str, np.ndarray] = field(repr=False)


# --------------------------------------------------------------------------------------------
# Geometry and kinematics
# --------------------------------------------------------------------------------------------


def _unit(v: Sequence[float]) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    return a / np.linalg.norm(a)


def rotation(axis: np.ndarray, angle: complex | float) -> np.ndarray:
    """Rotation matrix (3, 3) about the unit ``axis`` by ``angle`` (rad), Rodrigues' formula.

    Works with a complex ``angle`` (for complex-step derivatives).
    """
    k = np.asarray(axis, dtype=float)
    skew = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * skew + (1.0 - np.cos(angle)) * (skew @ skew)


def elbow_flexion_axis(params: SynthParams) -> np.ndarray:
    """The true elbow flexion axis n_a (3,), upper arm reference frame, unit.

    The epicondyle line (+X) turned by ``beta`` about the long axis (+Y; the lateral end
    backwards, +Z) and then by ``gamma`` about the antero-posterior axis (+Z; the lateral end
    up), with ``beta`` and ``gamma`` such that the angle to +X is ``elbow_axis_deviation`` and the
    angle to the long axis n_b = +Y is ``elbow_axes_angle``:
    ``n_a = (cos b cos g, cos b sin g, sin b)``.
    """
    cos_dev = np.cos(np.deg2rad(params.elbow_axis_deviation))
    cos_axes = np.cos(np.deg2rad(params.elbow_axes_angle))  # = cos b sin g
    if cos_dev**2 + cos_axes**2 > 1.0 + 1e-12:
        raise ConfigError(
            f"an elbow flexion axis {params.elbow_axis_deviation:g} deg from the epicondyle line cannot make "
            f"{params.elbow_axes_angle:g} deg with the forearm's long axis (it needs cos^2 + cos^2 <= 1)",
            trial=params.take_name,
            field="elbow_axes_angle",
        )
    gamma = np.arctan2(cos_axes, cos_dev)
    beta = np.arccos(np.clip(cos_dev / np.cos(gamma), -1.0, 1.0))
    return np.array([np.cos(beta) * np.cos(gamma), np.cos(beta) * np.sin(gamma), np.sin(beta)])


def styloid_direction() -> np.ndarray:
    """Unit vector from the ulnar to the radial styloid landmark in the forearm's reference frame.

    (0, -0.1, -1)/|.|: the radial styloid lies forwards (thumb side, -Z) and a little more distal.
    """
    return _unit((0.0, -0.1, -1.0))


def wrist_flexion_axis(params: SynthParams) -> np.ndarray:
    """The true wrist flexion axis n_a (3,), forearm reference frame, unit.

    The styloid line turned by ``wrist_axis_deviation`` about the hand's dorsal normal n_b = +X
    (so n_a stays perpendicular to n_b); + turns the radial end distally.
    """
    return (
        rotation(np.asarray(_X, dtype=float), -np.deg2rad(params.wrist_axis_deviation)) @ styloid_direction()
    )


def arm_geometry(params: SynthParams) -> ArmGeometry:
    """The arm of a subject of ``params.subject_height`` in the reference pose.

    Segment lengths (between the TRUE joint centres): Drillis & Contini (1966) ratios (Winter
    2009, Fig. 4.1).  The landmarks are offset from the joint centres (``elbow_centre_offset``,
    ``wrist_centre_offset``) and the flexion axes turned away from the landmark lines
    (:func:`elbow_flexion_axis`, :func:`wrist_flexion_axis`); the Shoulder cluster's centroid is
    ``shoulder_cluster_offset`` from the glenohumeral centre.  Marker placement reproduces the
    paper's Table 1 distances: epicondyles 0.090 m apart, styloids 0.100 m apart, olecranon to
    ulnar / radial styloid about 0.26 / 0.28 m (for the default height).

    Parameters
    ----------
    params
        The trial's parameters (``subject_height``, ``grip_point``, the offsets and axis angles).

    Returns
    -------
    ArmGeometry
        Positions relative to the shoulder centre, lab axes, reference pose.
    """
    h = params.subject_height
    l_upper, l_fore = UPPER_ARM_RATIO * h, FOREARM_RATIO * h
    x, y, z = (np.asarray(a) for a in (_X, _Y, _Z))
    elbow = -l_upper * y
    wrist = elbow - l_fore * y
    n_a_elbow, n_b_elbow = elbow_flexion_axis(params), y.copy()
    n_a_wrist, n_b_wrist = wrist_flexion_axis(params), x.copy()
    epicondyles = elbow - np.asarray(params.elbow_centre_offset, dtype=float)
    styloids = wrist - np.asarray(params.wrist_centre_offset, dtype=float)
    styloid_line = styloid_direction()
    shoulder_cluster = np.asarray(params.shoulder_cluster_offset, dtype=float)
    hand_centre = wrist + np.array([0.035, -0.06, 0.0])  # on the back of the hand, raised on a base
    markers: dict[str, tuple[int, np.ndarray]] = {
        # Shoulder rigid body on the acromion: zero-sum shape around the cluster's centroid.
        f"{SHOULDER_BODY}:Marker1": (0, shoulder_cluster + np.array([0.0, 0.06, 0.0])),
        f"{SHOULDER_BODY}:Marker2": (0, shoulder_cluster + np.array([0.03, -0.03, -0.055])),
        f"{SHOULDER_BODY}:Marker3": (0, shoulder_cluster + np.array([-0.03, -0.03, 0.055])),
        UPPER_ARM_LABEL: (1, np.array([0.045, -0.55 * l_upper, -0.01])),
        # Epicondyle landmarks: 0.09 m apart along the lab's X in the reference pose (Table 1).
        "RElbowIn": (1, epicondyles - 0.045 * x),
        "RElbowOut": (1, epicondyles + 0.045 * x),
        # Olecranon: 28 mm posterior, 17 mm proximal of the elbow centre: the measured (artefact included)
        # distances to the styloids come within 3 mm of Table 1, the landmarks' within 4 mm.
        "RElbowTip": (2, elbow + np.array([0.0, 0.017, 0.028])),
        "RWristThumb": (2, styloids + 0.05 * styloid_line),
        "RWristPinky": (2, styloids - 0.05 * styloid_line),
        # Hand rigid body on the back of the hand: zero-sum, asymmetric triangle.
        f"{HAND_BODY}:Marker1": (3, hand_centre + np.array([0.0, 0.03, -0.025])),
        f"{HAND_BODY}:Marker2": (3, hand_centre + np.array([0.0, 0.02, 0.03])),
        f"{HAND_BODY}:Marker3": (3, hand_centre + np.array([0.0, -0.05, -0.005])),
    }
    shoulder_plate = _unit((1.0, 1.0, 0.0))
    normals = (
        {f"{SHOULDER_BODY}:Marker{i}": shoulder_plate for i in (1, 2, 3)}
        | {
            UPPER_ARM_LABEL: x.copy(),
            "RElbowIn": -x,
            "RElbowOut": x.copy(),
            "RElbowTip": z.copy(),  # posterior in the reference pose
            "RWristThumb": styloid_line.copy(),
            "RWristPinky": -styloid_line,
        }
        | {f"{HAND_BODY}:Marker{i}": x.copy() for i in (1, 2, 3)}
    )  # dorsal
    clusters = (
        {f"{SHOULDER_BODY}:Marker{i}": SHOULDER_BODY for i in (1, 2, 3)}
        | {
            UPPER_ARM_LABEL: UPPER_ARM_LABEL,
            "RElbowIn": "epicondyles",
            "RElbowOut": "epicondyles",
            "RElbowTip": "RElbowTip",
            "RWristThumb": "styloids",
            "RWristPinky": "styloids",
        }
        | {f"{HAND_BODY}:Marker{i}": HAND_BODY for i in (1, 2, 3)}
    )
    return ArmGeometry(
        elbow=elbow,
        wrist=wrist,
        elbow_axes=(n_a_elbow, n_b_elbow),
        wrist_axes=(n_a_wrist, n_b_wrist),
        markers=MappingProxyType(markers),
        skin_normals=MappingProxyType(normals),
        clusters=MappingProxyType(clusters),
        grip=wrist + np.asarray(params.grip_point, dtype=float),
        lengths=(l_upper, l_fore, HAND_RATIO * h),
        epicondyle_midpoint=epicondyles,
        styloid_midpoint=styloids,
        shoulder_cluster_centroid=shoulder_cluster,
    )


def segment_rotations(geometry: ArmGeometry, angles: np.ndarray) -> tuple[np.ndarray, ...]:
    """Rotations (3, 3) of the upper arm, forearm and hand from the reference pose.

    Parameters
    ----------
    geometry
        The arm.
    angles
        The seven joint angles (rad), order :data:`ANGLE_NAMES`; may be complex.

    Returns
    -------
    tuple of three (3, 3) arrays
        ``R_upper, R_fore, R_hand`` (lab <- reference).
    """
    x, y, z = (np.asarray(a) for a in (_X, _Y, _Z))
    r_upper = rotation(x, angles[0]) @ rotation(z, angles[1]) @ rotation(y, angles[2])
    r_fore = (
        r_upper @ rotation(geometry.elbow_axes[0], angles[3]) @ rotation(geometry.elbow_axes[1], angles[4])
    )
    r_hand = (
        r_fore @ rotation(geometry.wrist_axes[0], angles[5]) @ rotation(geometry.wrist_axes[1], angles[6])
    )
    return r_upper, r_fore, r_hand


def forward_kinematics(
    geometry: ArmGeometry, shoulder: np.ndarray, angles: np.ndarray
) -> dict[str, np.ndarray]:
    """Joint centres, grip point and every marker for one pose (lab, m).

    Parameters
    ----------
    geometry
        The arm.
    shoulder
        Shoulder centre (3,), m (this frame's, :func:`shoulder_path`); the trunk's markers
        (segment 0) translate with it.
    angles
        The seven joint angles (rad), shape (7,).

    Returns
    -------
    dict
        ``shoulder, elbow, wrist, grip`` and every marker label -> (3,) position; also
        ``R1, R2, R3`` -> the segment rotations (3, 3).
    """
    rotations = segment_rotations(geometry, angles)
    r_upper, r_fore, r_hand = rotations
    elbow = shoulder + r_upper @ geometry.elbow
    wrist = elbow + r_fore @ (geometry.wrist - geometry.elbow)
    origins = (shoulder, shoulder, elbow, wrist)
    refs = (np.zeros(3), np.zeros(3), geometry.elbow, geometry.wrist)
    rots = (np.eye(3), r_upper, r_fore, r_hand)
    out = {
        "shoulder": shoulder,
        "elbow": elbow,
        "wrist": wrist,
        "grip": wrist + r_hand @ (geometry.grip - geometry.wrist),
        "R1": r_upper,
        "R2": r_fore,
        "R3": r_hand,
    }
    for label, (seg, ref) in geometry.markers.items():
        out[label] = origins[seg] + rots[seg] @ (ref - refs[seg])
    return out


def _grip_pose(
    geometry: ArmGeometry, shoulder: np.ndarray, angles: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Grip point (3,) and hand rotation (3, 3) of one pose; complex-safe."""
    r_upper, r_fore, r_hand = segment_rotations(geometry, angles)
    elbow = shoulder + r_upper @ geometry.elbow
    wrist = elbow + r_fore @ (geometry.wrist - geometry.elbow)
    return wrist + r_hand @ (geometry.grip - geometry.wrist), r_hand


# --------------------------------------------------------------------------------------------
# The task: wheel, time law, hand on the rim
# --------------------------------------------------------------------------------------------


def wheel_frame(params: SynthParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The wheel's in-plane axes and normal (lab).

    Returns
    -------
    right, up, normal
        Unit vectors (3,): 3 o'clock direction (+X), 12 o'clock direction (in the tilted plane) and
        the wheel axis towards the driver (backwards and up); right x up = normal.
    """
    tilt = np.deg2rad(params.wheel_tilt)
    normal = np.array([0.0, np.sin(tilt), np.cos(tilt)])
    right = np.asarray(_X, dtype=float)
    return right, np.cross(normal, right), normal


def wheel_angle_law(params: SynthParams) -> np.ndarray:
    """Wheel angle (rad) per frame, shape (n_frames,): rest, minimum-jerk strokes, rest.

    Computed from integer frame numbers so that the strokes' ends are exact (0 and the turn angle).
    """
    frames = np.arange(params.n_frames, dtype=float)
    first = round(params.rest_before * params.rate)
    stroke = params.move_duration * params.rate / params.cycles  # in frames
    u_all = (frames - first) / stroke
    k = np.clip(np.floor(u_all), 0, params.cycles - 1)
    u = np.clip(u_all - k, 0.0, 1.0)
    u = np.where(u_all >= params.cycles, 1.0, u)
    s = u**3 * (10.0 - 15.0 * u + 6.0 * u**2)
    forth = (k % 2) == 0
    return np.deg2rad(params.turn_angle) * np.where(forth, s, 1.0 - s)


def shoulder_path(params: SynthParams, times: np.ndarray) -> np.ndarray:
    """The shoulder joint centre per frame (m, lab), shape (n, 3): fixed, or swaying with the trunk.

    ``s(t) = shoulder_centre + A sin(2 pi f t + phase) u`` with A = ``trunk_sway_amplitude`` (m),
    f = ``trunk_sway_frequency`` (Hz), phase = ``trunk_sway_phase`` (rad) and u the unit vector
    along ``trunk_sway_direction``.  For A = 0 every row is ``shoulder_centre`` itself (no sine
    is evaluated), so the trial is the fixed-shoulder one bit for bit.

    Parameters
    ----------
    params
        The shoulder centre and the sway.
    times
        Sample times (s), shape (n,).

    Returns
    -------
    numpy.ndarray
        Shape (n, 3), m.
    """
    centre = np.asarray(params.shoulder_centre, dtype=float)
    t = np.asarray(times, dtype=float)
    if params.trunk_sway_amplitude == 0.0:
        return np.tile(centre, (t.size, 1))
    direction = _unit(params.trunk_sway_direction)
    phase = 2.0 * np.pi * params.trunk_sway_frequency * t + params.trunk_sway_phase
    return centre + np.multiply.outer(params.trunk_sway_amplitude * np.sin(phase), direction)


def grip_targets(params: SynthParams, wheel_angle: float) -> tuple[np.ndarray, np.ndarray]:
    """Grip point on the rim (3,) and hand orientation (3, 3) at a wheel angle (rad).

    The fist's orientation relative to the rim is set by ``grip_back_tilt`` and ``grip_oblique``;
    it turns with the wheel about the wheel's axis.
    """
    right, up, normal = wheel_frame(params)
    psi = np.deg2rad(params.grip_start_angle) + wheel_angle
    radial = np.cos(psi) * right + np.sin(psi) * up
    tangent = np.cross(normal, radial)
    alpha, gamma = np.deg2rad(params.grip_back_tilt), np.deg2rad(params.grip_oblique)
    dorsal = np.cos(alpha) * radial + np.sin(alpha) * normal
    radial_axis = rotation(dorsal, gamma) @ tangent  # the hand's thumb-side axis
    distal = np.cross(radial_axis, dorsal)
    # Hand frame columns in the lab: +X dorsal, +Y proximal, +Z ulnar (reference pose convention).
    r_hand = np.column_stack([dorsal, -distal, -radial_axis])
    point = np.asarray(params.wheel_centre, dtype=float) + params.wheel_radius * radial
    return point, r_hand


def _complex_step_jacobian(
    fun: Callable[[np.ndarray], np.ndarray], x: np.ndarray, h: float = 1e-30
) -> np.ndarray:
    """Jacobian of a complex-safe vector function by the complex step (exact to round-off)."""
    cols = []
    for i in range(x.size):
        xc = x.astype(complex)
        xc[i] += 1j * h
        cols.append(np.imag(fun(xc)) / h)
    return np.column_stack(cols)


def solve_inverse_kinematics(
    params: SynthParams,
    geometry: ArmGeometry,
    point: np.ndarray,
    r_target: np.ndarray,
    guess: np.ndarray,
    shoulder: np.ndarray | None = None,
) -> np.ndarray:
    """Joint angles (rad, (7,)) that put the hand on the rim with the wanted orientation.

    Weighted least squares of the grip-point error, the hand's rotation error and a small
    deviation from ``comfort_posture``, followed by minimum-norm Newton steps on the grip point
    alone so that it lies on the rim to round-off.

    Parameters
    ----------
    params
        Weights and the comfortable posture.
    geometry
        The arm.
    point
        Target grip point (3,), m.
    r_target
        Target hand rotation (3, 3).
    guess
        Starting angles (7,), rad (e.g. the previous frame's solution; the solution itself does
        not depend on it as long as it lies in the same basin).
    shoulder
        The shoulder centre of this frame (3,), m (a row of :func:`shoulder_path`); ``None``:
        the fixed ``params.shoulder_centre``.

    Returns
    -------
    numpy.ndarray
        Joint angles (7,), rad.
    """
    shoulder = np.asarray(params.shoulder_centre if shoulder is None else shoulder, dtype=float)
    comfort = np.deg2rad(np.asarray(params.comfort_posture, dtype=float))
    w_post = np.asarray(params.ik_posture_weights, dtype=float)

    def residual(q: np.ndarray) -> np.ndarray:
        grip, r_hand = _grip_pose(geometry, shoulder, q)
        return np.concatenate(
            [
                params.ik_position_weight * (grip - point),
                params.ik_orientation_weight * (r_hand - r_target).ravel(),
                w_post * (q - comfort),
            ]
        )

    sol = least_squares(
        residual,
        np.asarray(guess, dtype=float),
        jac="cs",
        method="lm",
        xtol=1e-13,
        ftol=1e-13,
        gtol=1e-13,
        max_nfev=400,
    )
    q = sol.x

    def grip_error(qq: np.ndarray) -> np.ndarray:
        return _grip_pose(geometry, shoulder, qq)[0] - point

    for _ in range(10):
        err = grip_error(q)
        if np.max(np.abs(err)) < 1e-14:
            break
        q = q - np.linalg.pinv(_complex_step_jacobian(grip_error, q)) @ err
    return q


def joint_angle_trajectory(
    params: SynthParams, geometry: ArmGeometry, wheel: np.ndarray, shoulder: np.ndarray | None = None
) -> np.ndarray:
    """Joint angles (rad) per frame, shape (n, 7), by inverse kinematics of the grip task.

    Each frame's grip inverse kinematics (:func:`solve_inverse_kinematics`) is solved with the
    shoulder at that frame's position; frames with equal wheel angles and equal shoulder positions
    give identical poses (without trunk sway the rest frames are exactly still).

    Parameters
    ----------
    params
        The task, weights and posture.
    geometry
        The arm.
    wheel
        Wheel angle per frame (rad), shape (n,).
    shoulder
        Shoulder centre per frame (m, lab), shape (n, 3) (:func:`shoulder_path`), or one (3,)
        for all frames; ``None``: the fixed ``params.shoulder_centre``.

    Returns
    -------
    numpy.ndarray
        Joint angles (rad), shape (n, 7).

    Raises
    ------
    ConfigError
        A grip point beyond the arm's reach, or one the inverse kinematics misses.
    """
    centre = np.asarray(params.shoulder_centre if shoulder is None else shoulder, dtype=float)
    path = np.broadcast_to(centre, (wheel.size, 3))
    sway_hint = " or reduce trunk_sway_amplitude" if params.trunk_sway_amplitude != 0.0 else ""
    remedy = _remedy(params)
    reach = (
        np.linalg.norm(geometry.elbow)
        + np.linalg.norm(geometry.wrist - geometry.elbow)
        + np.linalg.norm(geometry.grip - geometry.wrist)
    )
    solved: dict[tuple[float, ...], np.ndarray] = {}
    guess = np.deg2rad(np.asarray(params.comfort_posture, dtype=float))
    out = np.empty((wheel.size, 7))
    for i, w in enumerate(wheel):
        shoulder_i = path[i]
        key = (float(w), *(float(v) for v in shoulder_i))
        if key not in solved:
            point, r_target = grip_targets(params, key[0])
            distance = np.linalg.norm(point - shoulder_i)
            if distance > reach:
                raise ConfigError(
                    f"the grip point at wheel angle {np.rad2deg(key[0]):.1f} deg (frame {i}) is "
                    f"{distance:.3f} m from the shoulder, beyond the arm's reach of "
                    f"{reach:.3f} m; move the wheel closer{sway_hint}",
                    trial=params.take_name,
                    field="wheel_centre",
                )
            q = solve_inverse_kinematics(params, geometry, point, r_target, guess, shoulder_i)
            miss = np.linalg.norm(_grip_pose(geometry, shoulder_i, q)[0] - point)
            if miss > 1e-9:
                raise ConfigError(
                    f"the inverse kinematics misses the rim by {1e3 * miss:.3g} mm at "
                    f"wheel angle {np.rad2deg(key[0]):.1f} deg (frame {i}); {remedy}",
                    trial=params.take_name,
                    field="wheel_centre",
                )
            solved[key] = guess = q
        out[i] = solved[key]
    return out


def _remedy(params: SynthParams) -> str:
    """What to change when the arm cannot grip the rim physiologically (for error messages)."""
    if params.trunk_sway_amplitude != 0.0:
        return "move the wheel, change the grip or reduce trunk_sway_amplitude"
    return "move the wheel or change the grip"


def _check_physiology(params: SynthParams, angles: np.ndarray, grip: np.ndarray) -> None:
    """Raise ConfigError if the posture leaves the physiological ranges or the hand the rim."""
    deg = np.rad2deg(angles)
    lo, hi = ELBOW_FLEXION_LIMITS_DEG
    problems = []
    if deg[:, 3].min() < lo or deg[:, 3].max() > hi:
        problems.append(
            f"elbow flexion {deg[:, 3].min():.0f}..{deg[:, 3].max():.0f} deg (allowed {lo:.0f}..{hi:.0f})"
        )
    for j, name in ((5, "wrist flexion"), (6, "wrist deviation")):
        if np.abs(deg[:, j]).max() > WRIST_LIMIT_DEG:
            problems.append(
                f"{name} {deg[:, j].min():.0f}..{deg[:, j].max():.0f} deg (allowed +-{WRIST_LIMIT_DEG:.0f})"
            )
    centre = np.asarray(params.wheel_centre, dtype=float)
    _, _, normal = wheel_frame(params)
    rel = grip - centre
    off_plane = np.abs(rel @ normal)
    off_circle = np.abs(np.linalg.norm(rel - np.outer(rel @ normal, normal), axis=1) - params.wheel_radius)
    if max(off_plane.max(), off_circle.max()) > 1e-9:
        problems.append(
            f"the hand misses the rim by {1e3 * max(off_plane.max(), off_circle.max()):.3g} mm "
            f"(the wheel is out of reach)"
        )
    if problems:
        raise ConfigError(
            "the synthetic arm's inverse kinematics is not physiological: "
            + "; ".join(problems)
            + f"; {_remedy(params)}",
            trial=params.take_name,
            field="wheel_centre",
        )


# --------------------------------------------------------------------------------------------
# Artefacts
# --------------------------------------------------------------------------------------------


def _sta_amplitude(params: SynthParams, label: str) -> float:
    if label.startswith(f"{SHOULDER_BODY}:"):
        return params.sta_shoulder
    if label.startswith(f"{HAND_BODY}:"):
        return params.sta_hand
    return {
        UPPER_ARM_LABEL: params.sta_upper_arm,
        "RElbowIn": params.sta_elbow,
        "RElbowOut": params.sta_elbow,
        "RElbowTip": params.sta_elbow_tip,
        "RWristThumb": params.sta_wrist,
        "RWristPinky": params.sta_wrist,
    }[label]


def _skin_tangential(vectors: np.ndarray, normal: np.ndarray, normal_fraction: float) -> np.ndarray:
    """Scale the component of ``vectors`` (..., 3) along the unit skin ``normal`` by ``normal_fraction``."""
    normal_part = np.multiply.outer(vectors @ normal, normal)
    return vectors - normal_part + normal_fraction * normal_part


def soft_tissue_artefacts(
    params: SynthParams,
    geometry: ArmGeometry,
    angles: np.ndarray,
    rotations: Sequence[np.ndarray],
    rng: np.random.Generator,
) -> dict[str, np.ndarray]:
    """Marker sliding over the bone, per marker (lab, m), each of shape (n, 3).

    In the segment's reference frame, rotated with the segment:
    ``d(t) = c + A D^T (theta(t) - theta(0)) / max_t |D^T (theta - theta(0))|``, the sum of a
    constant displacement ``c`` with ``|c| = sta_static_fraction * A`` (present from frame 0, the
    static pose included) and a motion-dependent part whose peak is A.  D (7, 3) = cluster map +
    individual part, c's direction = cluster vector + individual part; the normal-to-skin parts of
    both are scaled by ``sta_normal_fraction``.  Rigid-body markers share one map and one c.

    Parameters
    ----------
    params
        Amplitudes and fractions.
    geometry
        Markers, skin normals, clusters.
    angles
        Joint angles (rad), shape (n, 7).
    rotations
        Per segment 0..3 (lab, upper arm, forearm, hand) an array (n, 3, 3) of rotations.
    rng
        Draws, in a fixed order: one (7, 3) map per cluster (sorted names), then one (7, 3)
        individual map per marker (geometry order), then one (3,) constant direction per cluster
        (sorted names), then one (3,) individual constant direction per marker (geometry order).

    Returns
    -------
    dict
        Marker label -> displacement (n, 3), m, lab frame; ``c`` rotated with the segment at
        frame 0 (the joint angles' excursion is zero there).
    """
    excursion = angles - angles[0]
    names = sorted(set(geometry.clusters.values()))
    cluster_maps = {name: rng.standard_normal((7, 3)) for name in names}
    individual_maps = {label: rng.standard_normal((7, 3)) for label in geometry.markers}
    cluster_static = {name: rng.standard_normal(3) for name in names}
    individual_static = {label: rng.standard_normal(3) for label in geometry.markers}
    out: dict[str, np.ndarray] = {}
    for label, (seg, _) in geometry.markers.items():
        rigid = label.startswith((f"{SHOULDER_BODY}:", f"{HAND_BODY}:"))
        own = 0.0 if rigid else params.sta_individual_fraction
        cluster = geometry.clusters[label]
        normal = geometry.skin_normals[label]
        amplitude = _sta_amplitude(params, label)
        d_map = _skin_tangential(
            cluster_maps[cluster] + own * individual_maps[label], normal, params.sta_normal_fraction
        )
        local = excursion @ d_map
        peak = np.linalg.norm(local, axis=1).max()
        scale = amplitude / peak if peak > 0 else 0.0
        static = _skin_tangential(
            cluster_static[cluster] + own * individual_static[label], normal, params.sta_normal_fraction
        )
        static *= params.sta_static_fraction * amplitude / np.linalg.norm(static)
        out[label] = np.einsum("nij,nj->ni", rotations[seg], static + scale * local)
    return out


def _resolve_gap_label(label: str, positions: Mapping[str, np.ndarray], params: SynthParams) -> str:
    resolved = LAB_LABELS.get(label, label)
    if resolved not in positions:
        raise ConfigError(
            f"gap label '{label}' is not a marker of the synthetic trial; use one of "
            f"{', '.join(positions)} or a model name",
            trial=params.take_name,
            field="gaps",
        )
    return resolved


# --------------------------------------------------------------------------------------------
# Generation and writing
# --------------------------------------------------------------------------------------------


def orientation_columns(body: str) -> list[str]:
    """The 9 truth columns of a body's rotation matrix, row-major: R[i][j] in ``<body>_R<i><j>``."""
    return [f"{body}_R{i}{j}" for i in range(3) for j in range(3)]


def truth_columns() -> list[str]:
    """Columns of the truth table, in order.

    ``t`` (s); ``shoulder_*, elbow_*, wrist_*`` true joint centres (m, lab); ``<marker>_*`` for
    ``el_in, el_out, el_tip, wr_th, wr_pi, hand`` the artefact- and noise-free landmark positions
    (m, lab; not the joint centres); ``<body>_R00 .. <body>_R22`` for the bodies
    :data:`SEGMENT_NAMES` the rotation lab <- segment (row-major, see :func:`orientation_columns`);
    the seven joint angles :data:`ANGLE_NAMES` (rad); ``wheel_angle`` (rad, 0 at the start).
    """
    cols = ["t"]
    for name in ("shoulder", "elbow", "wrist", *LAB_LABELS):
        cols += [f"{name}_{a}" for a in "xyz"]
    for body in SEGMENT_NAMES:
        cols += orientation_columns(body)
    return cols + list(ANGLE_NAMES) + ["wheel_angle"]


def _validate(params: SynthParams) -> None:
    def bad(msg: str, fld: str) -> ConfigError:
        return ConfigError(msg, trial=params.take_name, field=fld)

    if params.rate <= 0:
        raise bad("the rate must be positive (Hz)", "rate")
    if params.move_duration <= 0 or params.rest_before < 0 or params.rest_after < 0:
        raise bad("durations must be non-negative and the movement positive (s)", "move_duration")
    if int(params.cycles) != params.cycles or params.cycles < 1:
        raise bad("cycles (number of quarter-turn strokes) must be a whole number >= 1", "cycles")
    if params.move_duration * params.rate / params.cycles < 2:
        raise bad("each stroke needs at least 2 samples", "move_duration")
    if len(params.comfort_posture) != 7 or len(params.ik_posture_weights) != 7:
        raise bad("comfort_posture and ik_posture_weights need 7 values", "comfort_posture")
    if params.noise_sd < 0:
        raise bad("noise_sd must be >= 0 (m)", "noise_sd")
    for fld, unit in (
        ("trunk_sway_amplitude", "m"),
        ("trunk_sway_frequency", "Hz"),
        ("trunk_sway_phase", "rad"),
    ):
        value = getattr(params, fld)
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not np.isfinite(value):
            raise bad(f"{fld} must be a finite number ({unit}), not {value!r}", fld)
    if params.trunk_sway_amplitude < 0:
        raise bad("trunk_sway_amplitude must be >= 0 (m; 0 = no sway)", "trunk_sway_amplitude")
    if params.trunk_sway_frequency <= 0:
        raise bad("trunk_sway_frequency must be positive (Hz)", "trunk_sway_frequency")
    try:
        direction = np.asarray(params.trunk_sway_direction, dtype=float)
    except (TypeError, ValueError):
        direction = np.full(1, np.nan)
    if direction.shape != (3,) or not np.isfinite(direction).all():
        raise bad("trunk_sway_direction needs 3 finite numbers (lab)", "trunk_sway_direction")
    if not 0.0 < np.linalg.norm(direction) < np.inf:
        raise bad("trunk_sway_direction must not be the zero vector", "trunk_sway_direction")
    for fld in ("shoulder_cluster_offset", "elbow_centre_offset", "wrist_centre_offset"):
        value = np.asarray(getattr(params, fld), dtype=float)
        if value.shape != (3,) or not np.isfinite(value).all():
            raise bad(f"{fld} needs 3 finite numbers (m)", fld)
    if not 0.0 <= params.elbow_axis_deviation < 45.0 or not 45.0 < params.elbow_axes_angle <= 90.0:
        raise bad(
            "elbow_axis_deviation must lie in [0, 45) deg and elbow_axes_angle in (45, 90] deg",
            "elbow_axis_deviation",
        )
    if abs(params.wrist_axis_deviation) >= 45.0:
        raise bad("wrist_axis_deviation must lie within +-45 deg", "wrist_axis_deviation")
    if params.sta_static_fraction < 0:
        raise bad("sta_static_fraction must be >= 0", "sta_static_fraction")
    for g in params.gaps:
        if len(g) != 3 or int(g[2]) < 1 or int(g[1]) < 0 or int(g[1]) + int(g[2]) > params.n_frames:
            raise bad(
                f"gap {g!r} must be (label, first_frame, n_frames >= 1) within the {params.n_frames} frames",
                "gaps",
            )


def generate(params: SynthParams | None = None) -> SyntheticTrial:
    """Generate a synthetic trial: kinematic truth, artefacts, noise and gaps.

    Parameters
    ----------
    params
        Settings; ``None`` gives the shipped trial.

    Returns
    -------
    SyntheticTrial
        Deterministic: equal parameters give equal arrays.

    Raises
    ------
    ConfigError
        Inconsistent parameters, or a wheel placement the arm cannot reach physiologically.
    """
    params = SynthParams() if params is None else params
    _validate(params)
    geometry = arm_geometry(params)
    n = params.n_frames
    times = np.arange(n) / params.rate
    shoulder = shoulder_path(params, times)  # (n, 3): every row is shoulder_centre without sway
    wheel = wheel_angle_law(params)
    angles = joint_angle_trajectory(params, geometry, wheel, shoulder)

    poses = [forward_kinematics(geometry, s, q) for s, q in zip(shoulder, angles)]
    grip = np.array([p["grip"] for p in poses])
    if params.check_physiology:
        _check_physiology(params, angles, grip)
    rotations = [np.broadcast_to(np.eye(3), (n, 3, 3))] + [
        np.array([p[k] for p in poses]) for k in ("R1", "R2", "R3")
    ]
    true_markers = {label: np.array([p[label] for p in poses]) for label in geometry.markers}

    rng = np.random.default_rng(params.seed)
    sta = soft_tissue_artefacts(params, geometry, angles, rotations, rng)
    measured: dict[str, np.ndarray] = {}
    for label in geometry.markers:
        noise = rng.standard_normal((n, 3)) * params.noise_sd
        measured[label] = true_markers[label] + sta[label] + noise

    rigid_bodies = {body: [f"{body}:Marker{i}" for i in (1, 2, 3)] for body in (SHOULDER_BODY, HAND_BODY)}
    for label, first, count in params.gaps:
        lab = _resolve_gap_label(label, {**measured, **dict.fromkeys(rigid_bodies)}, params)
        if lab in measured:
            measured[lab][int(first) : int(first) + int(count)] = np.nan
    positions: dict[str, np.ndarray] = {
        body: np.mean([measured[m] for m in members], axis=0) for body, members in rigid_bodies.items()
    }
    for label, first, count in params.gaps:  # a gap of a rigid body itself
        lab = LAB_LABELS.get(label, label)
        if lab in rigid_bodies:
            positions[lab][int(first) : int(first) + int(count)] = np.nan
    for members in rigid_bodies.values():
        positions.update({m: measured[m] for m in members})
    for label in (UPPER_ARM_LABEL, "RElbowIn", "RElbowOut", "RElbowTip", "RWristThumb", "RWristPinky"):
        positions[label] = measured[label]

    truth_markers = dict(true_markers)
    truth_markers["Hand"] = np.mean([true_markers[m] for m in rigid_bodies[HAND_BODY]], axis=0)
    data: dict[str, np.ndarray] = {"t": times}
    blocks = {
        "shoulder": np.array([p["shoulder"] for p in poses]),
        "elbow": np.array([p["elbow"] for p in poses]),
        "wrist": np.array([p["wrist"] for p in poses]),
    }
    blocks |= {model: truth_markers[lab] for model, lab in LAB_LABELS.items()}
    for name, xyz in blocks.items():
        for j, a in enumerate("xyz"):
            data[f"{name}_{a}"] = xyz[:, j]
    for body, r in zip(SEGMENT_NAMES, rotations[1:]):
        for name, column in zip(orientation_columns(body), r.reshape(n, 9).T):
            data[name] = column
    for j, name in enumerate(ANGLE_NAMES):
        data[name] = angles[:, j]
    data["wheel_angle"] = wheel
    truth = pd.DataFrame(data, columns=truth_columns())
    return SyntheticTrial(
        params=params,
        times=times,
        positions=positions,
        truth=truth,
        rigid_bodies=rigid_bodies,
        grip=grip,
        sta=sta,
    )


def trunk_sway_excursion(params: SynthParams) -> float:
    """Largest distance (m) of the shoulder centre from its position at the analysis window's start.

    Over the frames of :attr:`SynthParams.analysis_window` (:func:`shoulder_path`); 0 without
    trunk sway.  Comparable with the pipeline's ``shoulder_max_motion`` (the model's shoulder is
    fixed in space), which measures the motion from the window's first frame too.
    """
    first = round(params.rest_before * params.rate)
    frames = np.arange(first, first + int(round(params.move_duration * params.rate)))
    path = shoulder_path(params, frames / params.rate)
    return float(np.linalg.norm(path - path[0], axis=1).max())


def sidecar_path(truth_path: str | os.PathLike[str]) -> Path:
    """The JSON sidecar of a truth table: ``x.truth.tsv`` -> ``x.truth.json`` (beside it)."""
    return Path(truth_path).with_suffix(".json")


def _sorted_keys(x: object) -> object:
    if isinstance(x, Mapping):
        return {str(k): _sorted_keys(x[k]) for k in sorted(x, key=str)}
    if isinstance(x, (list, tuple)):
        return [_sorted_keys(v) for v in x]
    return x


def parameter_record(params: SynthParams, truth_name: str | None = None) -> dict[str, object]:
    """Every parameter of the generator with its value, unit and source, plus derived quantities.

    The content of the truth's JSON sidecar (:func:`sidecar_path`); keys sorted at every level.
    The trunk sway's fields (:data:`TRUNK_SWAY_FIELDS`) and its derived excursion are recorded
    only if ``trunk_sway_amplitude`` is non-zero, so that the record of a trial without sway (the
    shipped one) is the same as before the sway existed.

    Parameters
    ----------
    params
        The trial's parameters.
    truth_name
        File name of the truth table, recorded under ``truth`` if given.

    Returns
    -------
    dict
        ``generator, description, parameters`` (name -> value, unit, source), ``derived``,
        ``sources`` and optionally ``truth``.

    Raises
    ------
    KeyError
        If a field of :class:`SynthParams` has no entry in :data:`PARAMETER_SOURCES`.
    """
    fields = [f.name for f in dataclasses.fields(SynthParams)]
    missing = [f for f in fields if f not in PARAMETER_SOURCES]
    if missing:
        raise KeyError(f"parameters without a unit and source: {missing}")
    swaying = params.trunk_sway_amplitude != 0.0
    parameters = {}
    for name in fields:
        if name in TRUNK_SWAY_FIELDS and not swaying:
            continue
        unit, source = PARAMETER_SOURCES[name]
        parameters[name] = {"value": jsonable(getattr(params, name)), "unit": unit, "source": source}
    geometry = arm_geometry(params)
    x = np.asarray(_X, dtype=float)

    def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
        return round(float(np.rad2deg(np.arccos(np.clip(abs(a @ b), -1.0, 1.0)))), 9)

    def mm(v: np.ndarray) -> float:
        return round(1000.0 * float(np.linalg.norm(v)), 9)

    derived = {
        "n_frames": params.n_frames,
        "analysis_window_s": list(params.analysis_window),
        "segment_lengths_m": dict(zip(SEGMENT_NAMES, (round(v, 12) for v in geometry.lengths))),
        "shoulder_cluster_offset_mm": mm(geometry.shoulder_cluster_centroid),
        "elbow_centre_offset_mm": mm(geometry.elbow - geometry.epicondyle_midpoint),
        "wrist_centre_offset_mm": mm(geometry.wrist - geometry.styloid_midpoint),
        "elbow_axis_to_epicondyle_line_deg": angle_deg(geometry.elbow_axes[0], x),
        "elbow_axes_angle_deg": angle_deg(geometry.elbow_axes[0], geometry.elbow_axes[1]),
        "wrist_axis_to_styloid_line_deg": angle_deg(geometry.wrist_axes[0], styloid_direction()),
        "elbow_flexion_axis_upper_arm_frame": [round(float(v), 12) for v in geometry.elbow_axes[0]],
        "wrist_flexion_axis_forearm_frame": [round(float(v), 12) for v in geometry.wrist_axes[0]],
    }
    if swaying:
        derived["trunk_sway_excursion_in_window_m"] = round(trunk_sway_excursion(params), 12)
    record: dict[str, object] = {
        "generator": "armocap.synth.generator (python -m armocap.synth)",
        "description": "Parameters of the synthetic trial and their sources: value, unit, source (a "
        "citation, or 'assumption' with the reason). Lengths in m, angles in deg; the truth table's "
        "angles are rad.",
        "parameters": parameters,
        "derived": derived,
        "sources": sorted(
            {
                WU_2005,
                MESKERS_1998,
                LONDON_1981,
                CHIN_2010,
                NEU_2001,
                RAINBOW_2008,
                LEARDINI_2005,
                DRILLIS_WINTER,
            }
        ),
    }
    if truth_name is not None:
        record["truth"] = truth_name
    return _sorted_keys(record)  # type: ignore[return-value]


def write_sidecar(params: SynthParams, truth_path: str | os.PathLike[str]) -> Path:
    """Write :func:`parameter_record` to the truth's sidecar (atomically); return its path."""
    path = sidecar_path(truth_path)
    write_json_atomic(path, parameter_record(params, Path(truth_path).name))
    return path


def _write_truth(truth: pd.DataFrame, path: Path) -> None:
    """Write the truth table tab-separated, '%.9f', atomically (temporary file, then rename)."""
    with atomic_path(path) as tmp:
        truth.to_csv(tmp, sep="\t", index=False, float_format="%.9f", lineterminator="\n")


def write_trial(
    trial: SyntheticTrial, csv_path: str | os.PathLike[str], truth_path: str | os.PathLike[str]
) -> None:
    """Write the recording (Motive CSV 1.23, millimetres), the truth table and its JSON sidecar.

    Parameters
    ----------
    trial
        From :func:`generate`.
    csv_path
        The Motive CSV export to write.
    truth_path
        The ``<trial>.truth.tsv`` to write; the sidecar ``<trial>.truth.json`` (every parameter's
        value, unit and source, :func:`parameter_record`) is written beside it.
    """
    # The writer solves each rigid body (position, quaternion, marker error) from its markers
    # itself, as Motive does; passing the bodies' own positions too would add duplicate "Marker"
    # columns named like the bodies.  Its solution (Kabsch fit of the centred shape) is the same
    # centroid as ``trial.positions[body]``.
    markers_only = {k: v for k, v in trial.positions.items() if k not in trial.rigid_bodies}
    write_optitrack_csv(
        csv_path,
        trial.times,
        markers_only,
        units="mm",
        rate=trial.params.rate,
        rigid_bodies=trial.rigid_bodies,
        take_name=trial.params.take_name,
        version="1.23",
    )
    _write_truth(trial.truth, Path(truth_path))
    write_sidecar(trial.params, truth_path)


def _parser() -> argparse.ArgumentParser:
    d = SynthParams()
    p = argparse.ArgumentParser(
        prog="python -m armocap.synth",
        description="Write a synthetic OptiTrack Motive CSV of a steering-wheel quarter turn and its "
        "kinematic ground truth (defaults: the shipped trial).",
    )
    p.add_argument("--csv", required=True, type=Path, help="output Motive CSV export")
    p.add_argument("--truth", required=True, type=Path, help="output truth table (.truth.tsv)")
    p.add_argument("--seed", type=int, default=d.seed, help=f"random seed (default {d.seed})")
    p.add_argument("--rate", type=float, default=d.rate, help=f"sampling rate, Hz (default {d.rate:g})")
    p.add_argument("--rest-before", type=float, default=d.rest_before, help="rest before the movement, s")
    p.add_argument(
        "--move-duration",
        type=float,
        default=d.move_duration,
        help=f"duration of the whole movement, s (default {d.move_duration:g})",
    )
    p.add_argument("--rest-after", type=float, default=d.rest_after, help="rest after the movement, s")
    p.add_argument(
        "--cycles",
        type=int,
        default=d.cycles,
        help="number of quarter-turn strokes, alternating in direction (default 1)",
    )
    p.add_argument(
        "--trunk-sway-amplitude",
        type=float,
        default=d.trunk_sway_amplitude,
        help=f"amplitude of the trunk's (shoulder centre's) sinusoidal sway, m (default "
        f"{d.trunk_sway_amplitude:g}: no sway)",
    )
    p.add_argument(
        "--trunk-sway-frequency",
        type=float,
        default=d.trunk_sway_frequency,
        help=f"frequency of the trunk sway, Hz (default {d.trunk_sway_frequency:g})",
    )
    p.add_argument(
        "--trunk-sway-phase",
        type=float,
        default=d.trunk_sway_phase,
        help=f"phase of the trunk sway at t = 0, rad (default {d.trunk_sway_phase:g})",
    )
    p.add_argument(
        "--trunk-sway-direction",
        type=float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        default=list(d.trunk_sway_direction),
        help="direction of the trunk sway in the lab (normalised; default 0 0 1: forwards and backwards)",
    )
    p.add_argument("--noise-sd", type=float, default=d.noise_sd, help="noise per coordinate, m")
    p.add_argument("--no-sta", action="store_true", help="no soft-tissue artefacts")
    p.add_argument("--no-gaps", action="store_true", help="no occlusion gaps")
    p.add_argument("--take-name", default=None, help="take name in the CSV header (default: the CSV's stem)")
    return p


def params_from_args(args: argparse.Namespace) -> SynthParams:
    """SynthParams from parsed command-line arguments."""
    changes: dict[str, object] = {
        "seed": args.seed,
        "rate": args.rate,
        "rest_before": args.rest_before,
        "move_duration": args.move_duration,
        "rest_after": args.rest_after,
        "cycles": args.cycles,
        "trunk_sway_amplitude": args.trunk_sway_amplitude,
        "trunk_sway_frequency": args.trunk_sway_frequency,
        "trunk_sway_phase": args.trunk_sway_phase,
        "trunk_sway_direction": tuple(args.trunk_sway_direction),
        "noise_sd": args.noise_sd,
        "take_name": args.take_name if args.take_name is not None else args.csv.stem,
    }
    if args.no_gaps:
        changes["gaps"] = ()
    if args.no_sta:
        changes |= {
            f.name: 0.0
            for f in dataclasses.fields(SynthParams)
            if f.name.startswith("sta_") and not f.name.endswith("_fraction")
        }
    return dataclasses.replace(SynthParams(), **changes)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``python -m armocap.synth --csv PATH --truth PATH [--seed N ...]``."""
    args = _parser().parse_args(argv)
    params = params_from_args(args)
    trial = generate(params)
    write_trial(trial, args.csv, args.truth)
    t0, t1 = params.analysis_window
    print(
        f"wrote {args.csv} ({params.n_frames} frames at {params.rate:g} Hz), {args.truth} and "
        f"{sidecar_path(args.truth)}; "
        f"analysis window {t0:.2f}..{t1:.2f} s"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
