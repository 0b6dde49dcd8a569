"""Names used across armocap, and the paper's reference figures: each defined once.

Everything else (the rules' wildcard constraints, the config schema's enums, the tables'
columns, the figures' legends) takes its names from here; a test checks that the schema's
enums are these names.
"""

MODEL_MARKERS: tuple[str, ...] = ("el_in", "el_out", "el_tip", "wr_th", "wr_pi", "hand")
"""The six modelled markers of the paper (Fig. 2), in this order everywhere."""

BODY_NAMES: tuple[str, str, str] = ("upper_arm", "forearm", "hand")
"""The three rigid bodies (segments), in the order of q."""

JOINT_NAMES: tuple[str, str, str] = ("shoulder", "elbow", "wrist")
"""The three joints, each the proximal joint of the body of the same index."""

SHOULDER_MODES: tuple[str, ...] = ("fixed", "moving")
"""The shoulder's base: fixed in space (the paper) or a prescribed centre s(t) from the data."""

SHOULDER_CENTRES: tuple[str, ...] = ("centroid", "sphere_fit")
"""Where the shoulder centre is: the centroid of labels, or the functional centre of a cluster."""

MARKER_FIT = "marker_fit"
"""Gail et al., section 3.2.1: the marker fit, solved once at the full rate; it gives epsilon."""

GRID_OBJECTIVES: tuple[str, ...] = ("feasible", "min_torque", "min_torque_change")
"""The objectives of the grid (Gail et al., sections 3.2.2-3.2.4), each with eq. 5 as a hard
constraint."""

OBJECTIVES: tuple[str, ...] = (MARKER_FIT, *GRID_OBJECTIVES)
"""Every optimal control problem armocap builds."""

INITS: tuple[str, ...] = ("constant", "linear")
"""The initial-guess strategies: IK poses at the included nodes held, or interpolated."""

BASELINE = "ik_spline"
"""The grid's baseline without optimal control: IK poses at the included nodes, cubic spline."""

EPSILON_RULES: tuple[str, ...] = ("included_residual", "proportional")
"""How epsilon shrinks at reduced rates (docs/method.md#epsilon)."""

SOLVERS: tuple[str, ...] = ("ipopt", "sqpmethod")
"""The NLP solvers armocap can use."""

PAPER_EPSILON = 0.0218
"""m^2, the marker fit's residual sum in Gail et al., section 4.1 (its epsilon of eq. 5)."""

PAPER_TABLE1: dict[tuple[str, str], tuple[float, float]] = {
    ("el_in", "el_out"): (0.09, 3.4e-05),
    ("el_tip", "wr_pi"): (0.26, 5.12e-04),
    ("el_tip", "wr_th"): (0.28, 5.73e-04),
    ("wr_pi", "wr_th"): (0.10, 5.58e-04),
}
"""Gail et al., Table 1: mean and standard deviation (m) of the pairwise marker distances."""
