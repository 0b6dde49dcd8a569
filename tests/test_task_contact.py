"""The task contact (issue 15, item 1): the circle a hand point moves on, and the solves that keep
the hand's model point on it.

Tolerances.  The circle fit on exact points recovers the circle to round-off (1e-9 m); with
0.5 mm noise per coordinate on 60 points spanning 90 degrees of a 0.25 m circle the centre and
radius are within 2 mm (a least-squares estimate's error shrinks like the noise over the square
root of the points, amplified by the arc's shortness: about 0.5 mm here, 2 mm bound).  The
synthetic generator's hand turns rigidly with the wheel, so its (artefact- and noise-free) hand
marker moves on a circle about the wheel's axis to the generator's inverse-kinematics tolerance
(1e-8 m).  A contact solve keeps the point on the circle to IPOPT's constraint tolerance
(``constr_viol_tol`` 1e-10 in metres): 1e-9 m at every node.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from armocap.config import CleaningSettings, TrialConfig, load_config
from armocap.errors import DataError
from armocap.io.tables import measured_marker_array
from armocap.mechanics.dnsm import build_mechanics
from armocap.mechanics.ik import solve_ik
from armocap.model.personalise import personalise
from armocap.ocp.guess import projected_guess
from armocap.ocp.problem import build_problem
from armocap.ocp.solver import run_solve
from armocap.preprocess.cleaning import clean_trial
from armocap.preprocess.task import describe, fit_circle, task_record
from settings_util import ocp_settings, solver_settings

ROOT = Path(__file__).resolve().parents[1]


def circle_points(n: int, arc_deg: float, noise: float, seed: int = 0) -> tuple[np.ndarray, tuple]:
    rng = np.random.default_rng(seed)
    centre, axis, radius = np.array([0.1, 0.8, -0.4]), np.array([0.0, 0.42261826, 0.90630779]), 0.25
    e1 = np.array([1.0, 0.0, 0.0])
    e2 = np.cross(axis, e1)
    t = np.radians(np.linspace(-30.0, -30.0 + arc_deg, n))
    x = centre + radius * (np.outer(np.cos(t), e1) + np.outer(np.sin(t), e2))
    return x + rng.normal(0.0, noise, x.shape), (centre, axis, radius)


def test_a_circle_is_recovered_exactly_and_to_the_noise() -> None:
    x, (centre, axis, radius) = circle_points(60, 90.0, 0.0)
    c = fit_circle(x, max_residual=0.005, min_arc_deg=20.0)
    np.testing.assert_allclose(c.centre, centre, atol=1e-9)
    np.testing.assert_allclose(c.axis, axis, atol=1e-9)
    assert c.radius == pytest.approx(radius, abs=1e-9) and c.rms_residual < 1e-9
    assert c.arc_deg == pytest.approx(90.0, abs=1e-6)
    x, _ = circle_points(60, 90.0, 0.0005)
    c = fit_circle(x, max_residual=0.005, min_arc_deg=20.0)
    assert np.linalg.norm(c.centre - centre) < 0.002 and abs(c.radius - radius) < 0.002
    assert 0.0005 < c.rms_residual < 0.0012  # the noise, about sqrt(3) x 0.5 mm less the fitted dof


def test_an_ill_posed_circle_is_refused_with_the_reason() -> None:
    line = np.outer(np.linspace(0, 0.2, 30), [1.0, 0.2, 0.1])
    with pytest.raises(DataError, match="straight line"):
        fit_circle(line, max_residual=0.005, min_arc_deg=20.0)
    short, _ = circle_points(30, 8.0, 0.0)
    with pytest.raises(DataError, match=r"arc of 8\.0 degrees"):
        fit_circle(short, max_residual=0.005, min_arc_deg=20.0)
    noisy, _ = circle_points(60, 90.0, 0.01)
    with pytest.raises(DataError, match="not a circle"):
        fit_circle(noisy, max_residual=0.005, min_arc_deg=20.0)


def test_the_synthetic_hand_moves_on_a_circle_about_the_wheel_axis() -> None:
    truth = pd.read_csv(ROOT / "data" / "raw" / "steering_quarter_turn.truth.tsv", sep="\t")
    hand = truth[["hand_x", "hand_y", "hand_z"]].to_numpy()[20:70]  # the movement window
    c = fit_circle(hand, max_residual=0.005, min_arc_deg=20.0)
    assert c.rms_residual < 1e-7 and c.arc_deg == pytest.approx(90.0, abs=0.1)  # the quarter turn
    np.testing.assert_allclose(c.axis, [0.0, 0.42261826, 0.90630779], atol=1e-5)  # the wheel tilt, 25 deg


@pytest.fixture(scope="module")
def shipped():
    cfg = load_config(ROOT / "config" / "config.yaml")
    trial = TrialConfig.from_dict("steering", cfg["trials"]["steering"], ROOT)
    clean, _ = clean_trial(trial, CleaningSettings.from_dict(cfg["cleaning"]))
    model = personalise(clean, trial)
    mech = build_mechanics(model, 0.01)
    mbar = measured_marker_array(clean, fit_filled=False)
    ik = solve_ik(mech, mbar, q_start=model.q0)
    return mech, model, mbar, ik


@pytest.mark.parametrize(
    ("objective", "start"),
    [("marker_fit", "rest"), ("min_torque_change", "rest"), ("min_torque_change", "free")],
)
def test_a_contact_solve_keeps_the_hand_point_on_the_circle(shipped, objective, start) -> None:
    mech, model, mbar, ik = shipped
    circle = fit_circle(mbar[:, mech.marker_names.index("hand")], max_residual=0.005, min_arc_deg=20.0)
    settings, solver = ocp_settings(), solver_settings()
    problem = build_problem(mech, len(mbar) - 1, objective, contact="hand", start=start)
    assert problem.layout.n_g(objective) == build_problem(mech, len(mbar) - 1, objective).layout.n_g(
        objective
    ) + 2 * (len(mbar) - 1)
    guess = projected_guess(mech, model.q0, np.vstack([model.q0, ik.q[1:]]), u_bound=settings.u_bound)
    result = run_solve(
        mech, problem, q0=model.q0, mbar=mbar, rate=1, init="ik", guess=guess,
        epsilon=0.03 if objective != "marker_fit" else np.inf, settings=settings, solver=solver,
        circle=circle,
    )  # fmt: skip
    assert result.status == "success", result.return_status
    assert result.max_contact_violation < 1e-9
    point = (result.q[1:] @ mech.marker_matrix.T).reshape(len(mbar) - 1, -1, 3)[
        :, mech.marker_names.index("hand")
    ]
    assert circle.distances(point).max() < 1e-9
    assert result.max_del_residual < 1e-8  # eq. 2 still holds: the torques absorb the contact's force
    # a free start (docs/method.md#at-rest-start) leaves the start's momentum to the solve (0.10 N m s)
    assert result.start == start and (result.max_eq3_residual > 0.01 if start == "free" else True)


def test_the_task_config_and_the_task_record() -> None:
    from armocap.config import SCHEMA_PATH, load_yaml, validate_config
    from armocap.errors import ConfigError

    cfg = load_yaml(ROOT / "config" / "config.yaml")
    cfg["trials"]["steering"]["task"] = {"contact": "wheel"}
    done = validate_config(cfg, SCHEMA_PATH)
    trial = TrialConfig.from_dict("steering", done["trials"]["steering"], ROOT)
    assert trial.task is not None and trial.task.marker == "hand" and trial.task.wheel is None
    clean, report = clean_trial(trial, CleaningSettings.from_dict(done["cleaning"]))
    assert "task" not in report.to_dict()  # the wheel is fitted after the arm, into task.json
    task = task_record(trial, clean)
    assert task["marker"] == "hand" and task["circle"]["arc_deg"] > 85.0
    assert task["circle"]["rms_residual_m"] < 0.001  # the hand marker's artefact and noise
    bad = load_yaml(ROOT / "config" / "config.yaml")
    bad["trials"]["steering"]["task"] = {"contact": "wheel", "marker": "wr_th"}
    with pytest.raises(ConfigError) as err:
        validate_config(bad, SCHEMA_PATH)
    assert err.value.field == "trials.steering.task.marker"
    shipped = validate_config(load_yaml(ROOT / "config" / "config.yaml"), SCHEMA_PATH)
    task = TrialConfig.from_dict("steering", shipped["trials"]["steering"], ROOT).task
    assert task is not None and task.contact == "none" and task.wheel is None  # wheel: fit
    none = load_yaml(ROOT / "config" / "config.yaml")
    del none["trials"]["steering"]["task"]
    none = validate_config(none, SCHEMA_PATH)
    assert TrialConfig.from_dict("steering", none["trials"]["steering"], ROOT).task is None


def test_the_contact_rows_keep_licq_and_eq_2_solvable_for_the_torques(shipped) -> None:
    """LICQ at the contact marker fit's solution (docs/method.md#task-contact): the Jacobian of
    every equality row (reparametrisation, eq. 2 and eq. 3, two contact rows per node) has full
    row rank, its smallest singular value 100 times above the numerical rank tolerance; the
    reason is structural, each node's contact rows moving with its own increment u_k through a
    2 x 7 block of rank 2 (smallest singular value above 0.1 m); and the torque columns alone give
    eq. 2's and eq. 3's rows full rank (B^T), so the contact leaves every torque determined."""
    from armocap.ocp.solver import fit_weights

    mech, model, mbar, ik = shipped
    n = len(mbar) - 1
    circle = fit_circle(mbar[:, mech.marker_names.index("hand")], max_residual=0.005, min_arc_deg=20.0)
    settings, solver = ocp_settings(), solver_settings()
    problem = build_problem(mech, n, "marker_fit", contact="hand")
    guess = projected_guess(mech, model.q0, np.vstack([model.q0, ik.q[1:]]), u_bound=settings.u_bound)
    result = run_solve(
        mech, problem, q0=model.q0, mbar=mbar, rate=1, init="ik", guess=guess, epsilon=np.inf,
        settings=settings, solver=solver, circle=circle,
    )  # fmt: skip
    assert result.status == "success"
    lay = problem.layout
    x = lay.pack_x(result.u, result.tau, result.q[1:])
    w = fit_weights(mech, mbar, np.arange(n + 1))
    p = lay.pack_p(model.q0, mbar, w, np.inf, circle=(circle.centre, circle.axis, circle.radius))
    jac = np.asarray(problem.jac_g(x, p)[1].full())
    assert jac.shape[0] == (36 + 7) * n + 2 * n
    sv = np.linalg.svd(jac, compute_uv=False)
    tolerance = sv.max() * max(jac.shape) * np.finfo(float).eps  # numpy's matrix_rank tolerance
    assert sv.min() > 100 * tolerance  # full row rank: LICQ holds
    hand = mech.marker_names.index("hand")
    rows = np.asarray(mech.marker_matrix)[3 * hand : 3 * hand + 3]
    zero = np.zeros(3)
    for k in range(1, n + 1):  # d(contact rows at k) / d u_k, by central differences

        def point(u, k=k):
            return rows @ np.asarray(mech.reparametrise(u, result.q[k - 1], zero, zero)).ravel()

        du = 1e-6 * np.eye(7)
        dp = np.column_stack([(point(result.u[k - 1] + e) - point(result.u[k - 1] - e)) / 2e-6 for e in du])
        radial = point(result.u[k - 1]) - circle.centre
        radial -= (radial @ circle.axis) * circle.axis
        block = np.vstack([circle.axis, radial / np.linalg.norm(radial)]) @ dp
        assert np.linalg.svd(block, compute_uv=False)[-1] > 0.1, k
    dyn = jac[: (36 + 7) * n][:, lay.tau_index().ravel()]
    assert np.linalg.matrix_rank(dyn) == 7 * n  # eq. 2 and eq. 3 alone fix every torque


def test_a_circle_fitted_in_the_wrong_unit_says_so() -> None:
    points, _ = circle_points(40, 90.0, 0.0003)
    with pytest.raises(
        DataError, match=r"is no hand wheel's: are the positions in the unit the file declares"
    ):
        fit_circle(1000.0 * points, max_residual=0.005, min_arc_deg=20.0)


def test_a_configured_wheel_far_from_the_markers_path_is_refused(shipped) -> None:
    from armocap.preprocess.task import task_record

    cfg = load_config(ROOT / "config" / "config.yaml")
    rim = {"centre": [0.0, 0.84, -0.46], "axis": [0.0, 0.42, 0.91], "radius": 0.19}  # the rim itself
    entry = {**cfg["trials"]["steering"], "task": {**cfg["trials"]["steering"]["task"], "wheel": rim}}
    trial = TrialConfig.from_dict("steering", entry, ROOT)
    clean, _ = clean_trial(trial, CleaningSettings.from_dict(cfg["cleaning"]))
    with pytest.raises(DataError, match="not the rim's") as err:
        task_record(trial, clean)  # the hand marker sits on the back of the hand, 6 cm off the rim
    assert err.value.field == "trials.steering.task.wheel"
    fitted = task_record(TrialConfig.from_dict("steering", cfg["trials"]["steering"], ROOT), clean)
    c = fitted["circle"]
    own = {"centre": c["centre_m"], "axis": c["axis"], "radius": c["radius_m"]}
    entry["task"]["wheel"] = own
    record = task_record(TrialConfig.from_dict("steering", entry, ROOT), clean)
    assert record["source"] == "config (task.wheel)"
    assert record["circle"]["rms_residual_m"] == pytest.approx(c["rms_residual_m"], rel=1e-9)


def _hand_on_circle(turn: float, n: int = 60, arc_deg: float = 90.0) -> dict[str, np.ndarray]:
    """A clean table's hand and wrist markers: the hand point on circle_points' circle, the wrist
    70 mm from it in the circle's plane, its direction turning ``turn`` times the arc."""
    x, (_, axis, _) = circle_points(n, arc_deg, 0.0)
    e1 = np.array([1.0, 0.0, 0.0])
    e2 = np.cross(axis, e1)
    t = np.radians(np.linspace(-30.0, -30.0 + arc_deg, n))
    phi = np.radians(200.0) + turn * (t - t[0])
    wrist = x - 0.07 * (np.outer(np.cos(phi), e1) + np.outer(np.sin(phi), e2))
    cols: dict[str, np.ndarray] = {}
    for name, pos in (("hand", x), ("wr_th", wrist + 0.02 * axis), ("wr_pi", wrist - 0.02 * axis)):
        cols.update({f"{name}_{ax}": pos[:, i] for i, ax in enumerate("xyz")})
    return cols


@pytest.mark.parametrize("turn", [1.0, 0.8, 1.3])
def test_a_hand_that_turns_with_its_circle_is_a_wheel(turn: float) -> None:
    """The hand-turn ratio is the slope of the wrist-to-hand direction against the hand's angle
    about the centre, exact (1e-9) for a path with no noise."""
    cfg = load_config(ROOT / "config" / "config.yaml")
    entry = {**cfg["trials"]["steering"], "task": {**cfg["trials"]["steering"]["task"], "contact": "wheel"}}
    trial = TrialConfig.from_dict("steering", entry, ROOT)
    record = task_record(trial, _hand_on_circle(turn))
    assert record["hand_turn"]["ratio"] == pytest.approx(turn, abs=1e-9)
    assert record["hand_turn"]["range"] == [0.5, 1.5]


@pytest.mark.parametrize("turn", [0.0, -0.24, 0.3, 2.0])
def test_a_path_that_only_looks_like_an_arc_is_refused_naming_task(turn: float) -> None:
    """A hand that moves along an arc without turning with it (a reach, a drink: the UE ADL
    drinking reach turns -0.24) has no wheel: refused naming trials.<trial>.task, the numbers and
    the key that widens the range; with task.hand_turn null it passes, unchecked."""
    cfg = load_config(ROOT / "config" / "config.yaml")
    entry = {**cfg["trials"]["steering"], "task": {**cfg["trials"]["steering"]["task"], "contact": "wheel"}}
    trial = TrialConfig.from_dict("steering", entry, ROOT)
    with pytest.raises(DataError) as err:
        task_record(trial, _hand_on_circle(turn))
    assert err.value.field == "trials.steering.task" and err.value.trial == "steering"
    message = str(err.value)
    assert f"it turns {turn:.2f} degrees about the circle's axis per degree along it" in message
    assert "outside task.hand_turn [0.5, 1.5]" in message and "this trial has no wheel" in message
    entry["task"]["hand_turn"] = None
    record = task_record(TrialConfig.from_dict("steering", entry, ROOT), _hand_on_circle(turn))
    assert record["hand_turn"]["ratio"] is None and "null" in record["hand_turn"]["note"]


def test_the_shipped_wheel_turns_the_hand_with_it() -> None:
    cfg = load_config(ROOT / "config" / "config.yaml")
    trial = TrialConfig.from_dict("steering", cfg["trials"]["steering"], ROOT)
    clean, _ = clean_trial(trial, CleaningSettings.from_dict(cfg["cleaning"]))
    record = task_record(trial, clean)
    assert 0.95 < record["hand_turn"]["ratio"] < 1.05  # 1.017: the wrist flexes a little
    assert "the hand turns 1.02 degrees about the axis per degree" in describe(record)


def test_a_backwards_hand_turn_range_is_a_config_error() -> None:
    from armocap.config import SCHEMA_PATH, load_yaml, validate_config
    from armocap.errors import ConfigError

    cfg = load_yaml(ROOT / "config" / "config.yaml")
    cfg["trials"]["steering"]["task"] = {"contact": "wheel", "hand_turn": [1.5, 0.5]}
    with pytest.raises(ConfigError, match=r"task.hand_turn \[1.5, 0.5\] is no range") as err:
        validate_config(cfg, SCHEMA_PATH)
    assert err.value.field == "trials.steering.task.hand_turn"


def test_the_ue_adl_drinking_reach_has_no_wheel() -> None:
    """Issue 29's case: the UE ADL drinking reach (ADL001, window 0.6-1.4 s) lies 2.4 mm RMS from
    a circle of 55.8 mm radius over 138 degrees, which the circle fit alone accepts; its hand
    does not turn with that circle, and the task is refused naming trials.<trial>.task."""
    from workflow_util import ue_adl_drinking

    trial, done = ue_adl_drinking(task={"contact": "wheel"})
    clean, _ = clean_trial(trial, CleaningSettings.from_dict(done["cleaning"]))
    with pytest.raises(DataError) as err:
        task_record(trial, clean)
    assert err.value.field == "trials.ue_adl_drinking.task"
    message = str(err.value)
    assert "radius 55.8 mm, arc 138 degrees, 2.4 mm RMS" in message
    assert "it turns -0.24 degrees about the circle's axis per degree along it" in message
