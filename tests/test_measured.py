"""Measured samples only (cleaning.fit_filled), the held-out residual's window, the guess inside
the u bound, and no wall-time budget by default (issue 12, items 3-5)."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from armocap.config import CleaningSettings, TrialConfig, load_config, merged_cleaning, schema_defaults
from armocap.files import write_columns_atomic
from armocap.io.tables import CLEAN_COLUMNS, measured_marker_array
from armocap.measures import heldout_residual_rms
from armocap.mechanics.dnsm import build_mechanics
from armocap.mechanics.ik import solve_ik
from armocap.mechanics.simulate import simulate
from armocap.mechanics.tables import ik_table, reorder_markers, time_step
from armocap.mechanics.verification import smooth_torque
from armocap.model.personalise import personalise
from armocap.names import MODEL_MARKERS
from armocap.ocp import steps
from armocap.ocp.guess import constraint_violation, included_nodes, initial_guess, project_chain, target_poses
from armocap.ocp.problem import build_problem
from armocap.ocp.solver import SolverSettings, run_solve
from armocap.preprocess.cleaning import clean_trial
from conftest import make_arm_model
from settings_util import ocp_settings, solver_settings

ROOT = Path(__file__).resolve().parents[1]

# ---------------------------------------------------------------------------------------------
# (a) the held-out residual: the window and the measured samples
# ---------------------------------------------------------------------------------------------


def test_heldout_residual_counts_measured_samples_in_the_window_only() -> None:
    # 7 nodes x 2 markers; included nodes 0, 3, 6; window_end 4: held-out nodes 1, 2, 4
    residuals = np.array(
        [
            [9.0, 9.0],  # 0 included
            [3.0, 4.0],  # 1
            [np.nan, 1.0],  # 2: marker 0 missing (NaN residual)
            [9.0, 9.0],  # 3 included
            [2.0, 100.0],  # 4: marker 1 gap-filled
            [50.0, 50.0],  # 5 after the window
            [9.0, 9.0],  # 6 included (after the window too)
        ]
    )
    measured = np.ones((7, 2), dtype=bool)
    measured[4, 1] = False  # filled: no measurement
    measured[5, 0] = False
    included = np.array([0, 3, 6])
    got = heldout_residual_rms(residuals, included, window_end=4, measured=measured)
    assert got == np.sqrt((9 + 16 + 1 + 4) / 4)  # samples 3, 4, 1, 2: exact
    # the window reaches node 5: its two samples, one of them unmeasured
    got5 = heldout_residual_rms(residuals, included, window_end=5, measured=measured)
    assert got5 == np.sqrt((9 + 16 + 1 + 4 + 2500) / 5)
    # filled flags change nothing where the residual is already NaN or the node included
    measured2 = measured.copy()
    measured2[2, 0] = measured2[3, 1] = False
    assert heldout_residual_rms(residuals, included, window_end=4, measured=measured2) == got
    # nothing held out (n = 1), or only unmeasured samples held out: NaN
    assert np.isnan(heldout_residual_rms(residuals, np.arange(7), window_end=6, measured=measured))
    only = np.zeros((7, 2), dtype=bool)
    assert np.isnan(heldout_residual_rms(residuals, included, window_end=6, measured=only))
    with pytest.raises(ValueError, match="shape"):
        heldout_residual_rms(residuals, included, window_end=4, measured=measured[:, :1])


# ---------------------------------------------------------------------------------------------
# (b) fit_filled false: the fits see NaN exactly at the filled samples, and stats.json counts them
# ---------------------------------------------------------------------------------------------

H = 0.01
N = 24
FILLED = (slice(7, 10), 2)  # el_tip filled at nodes 7, 8, 9 (node 8 is included at n = 4)


@pytest.fixture(scope="module")
def gappy_trial(tmp_path_factory) -> dict:
    """A simulated trial whose el_tip gap at 7..9 was 'filled' (with values 5 cm off: a fit that
    used them would show it), written as the pipeline's model.json, markers_clean.tsv, ik.tsv."""
    work = tmp_path_factory.mktemp("gappy")
    model = make_arm_model()
    mech = build_mechanics(model, H)
    t = np.arange(N) * H + H / 2
    sim = simulate(mech, model.q0, smooth_torque(t) + np.array([0, 0, 0, 1.0, 0, 0.2, 0]))
    markers = (sim.q @ mech.marker_matrix.T).reshape(N + 1, 6, 3)
    rng = np.random.default_rng(2)
    markers[1:] += rng.normal(0.0, 0.002, markers[1:].shape)
    markers[FILLED] += 0.05
    clean = {"t": np.arange(N + 1) * H}
    for j, m in enumerate(MODEL_MARKERS):
        for a, ax in enumerate("xyz"):
            clean[f"{m}_{ax}"] = markers[:, j, a]
    for ax in "xyz":
        clean[f"shoulder_{ax}"] = np.zeros(N + 1)  # not read by the fits
    for j, m in enumerate(MODEL_MARKERS):
        flag = np.zeros(N + 1)
        if j == FILLED[1]:
            flag[FILLED[0]] = 1
        clean[f"{m}_filled"] = flag
    assert set(clean) == set(CLEAN_COLUMNS)
    paths = {k: work / k for k in ("model.json", "markers_clean.tsv", "ik.tsv")}
    model.to_json(paths["model.json"])
    write_columns_atomic(paths["markers_clean.tsv"], {c: clean[c] for c in CLEAN_COLUMNS})
    # rule ik: the measured markers only
    fit_markers = reorder_markers(measured_marker_array(clean, fit_filled=False), mech.marker_names)
    ik = solve_ik(mech, fit_markers, q_start=model.q0)
    write_columns_atomic(paths["ik.tsv"], dict(ik_table(clean["t"], ik, mech.marker_names)))
    return {"paths": paths, "markers": markers, "ik": ik}


def load(gappy_trial: dict, fit_filled: bool) -> steps.TrialData:
    p = gappy_trial["paths"]
    return steps.load_trial_data(
        p["model.json"], p["markers_clean.tsv"], p["ik.tsv"], "gappy", fit_filled=fit_filled
    )


def test_filled_samples_are_missing_in_the_fits_markers(gappy_trial) -> None:
    data = load(gappy_trial, fit_filled=False)
    expected = np.zeros((N + 1, 6), dtype=bool)
    expected[FILLED] = True
    np.testing.assert_array_equal(np.isnan(data.mbar).any(axis=2), expected)
    np.testing.assert_array_equal(np.isnan(data.mbar).all(axis=2), expected)
    np.testing.assert_array_equal(data.filled, expected)
    kept = load(gappy_trial, fit_filled=True)  # the clean table still holds the filled values
    np.testing.assert_array_equal(kept.mbar, gappy_trial["markers"])
    # IK (rule ik) skipped them: no residual there
    assert np.isnan(gappy_trial["ik"].residuals[7:10, 2]).all()
    assert np.isfinite(np.delete(gappy_trial["ik"].residuals, 2, axis=1)).all()


def test_marker_fit_and_solve_leave_filled_samples_out_and_count_them(gappy_trial, monkeypatch) -> None:
    data = load(gappy_trial, fit_filled=False)
    seen: list[np.ndarray] = []
    real = steps.run_solve

    def spy(*args, **kwargs):
        seen.append(kwargs["mbar"].copy())
        return real(*args, **kwargs)

    monkeypatch.setattr(steps, "run_solve", spy)
    settings, solver = ocp_settings(), solver_settings()
    _, fit_stats, fit = steps.marker_fit_step(data, settings=settings, solver=solver, trial="gappy")
    assert fit.status == "success", fit.return_status
    _, stats, result = steps.solve_step(
        data,
        np.asarray(fit_stats["residual_per_node"]),
        objective="min_torque",
        init="linear",
        rate=4,
        settings=settings,
        solver=solver,
        trial="gappy",
    )
    assert result.status == "success", result.return_status
    expected = np.zeros((N + 1, 6), dtype=bool)
    expected[FILLED] = True
    assert len(seen) == 2
    for mbar in seen:  # the marker fit's and the solve's: NaN exactly at the filled samples
        np.testing.assert_array_equal(np.isnan(mbar).any(axis=2), expected)
    # the marker fit: every node, 6 markers, 3 filled samples left out
    assert fit_stats["n_measured_samples"] == (N + 1) * 6 - 3
    assert fit_stats["n_filled_samples_excluded"] == 3
    assert np.isnan(fit_stats["heldout_residual_rms"])  # n = 1: nothing held out
    # n = 4: nodes 0, 4, ..., 24 (7 nodes); node 8 is one of the filled ones
    assert stats["included_nodes"] == [0, 4, 8, 12, 16, 20, 24]
    assert stats["n_measured_samples"] == 7 * 6 - 1
    assert stats["n_filled_samples_excluded"] == 1
    # the residual per node of the marker fit, and so epsilon, skip the filled samples
    assert np.isfinite(fit_stats["epsilon"]) and fit_stats["residual_per_node"][8] < 1e-3
    # with fit_filled the same samples count (and nothing is excluded)
    kept = load(gappy_trial, fit_filled=True)
    assert kept.sample_counts(included_nodes(N, 4)) == {
        "n_measured_samples": 7 * 6,
        "n_filled_samples_excluded": 0,
    }
    # the held-out residual of stats.json: measured samples, nodes up to the last included one
    for key in ("guess_max_abs_u_unbounded", "guess_bound_excess", "max_abs_u", "heldout_residual_rms"):
        assert key in stats
    assert np.isfinite(stats["heldout_residual_rms"])


# ---------------------------------------------------------------------------------------------
# (c), (d) the constant and the linear guess of the shipped trial against the u bound
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def shipped() -> dict:
    """The shipped trial as the rules clean, personalise and ik make it (schema defaults)."""
    cfg = load_config(ROOT / "config" / "config.yaml")
    entry = cfg["trials"]["steering"]
    cleaning = merged_cleaning(cfg["cleaning"], entry)
    trial = TrialConfig.from_dict("steering", entry, ROOT)
    clean, _ = clean_trial(trial, CleaningSettings.from_dict(cleaning))
    model = personalise(clean, trial)
    mech = build_mechanics(model, time_step(clean["t"]))
    markers = measured_marker_array(clean, fit_filled=cleaning["fit_filled"])
    ik = solve_ik(mech, reorder_markers(markers, mech.marker_names), q_start=model.q0)
    return {"mech": mech, "q0": model.q0, "ik_q": ik.q, "u_bound": cfg["ocp"]["u_bound"]}


def test_constant_guess_at_n12_is_inside_the_u_bound_and_admissible(shipped) -> None:
    mech, bound = shipped["mech"], shipped["u_bound"]
    assert bound == schema_defaults("ocp")["u_bound"] == 0.25
    g = initial_guess(mech, shipped["q0"], shipped["ik_q"], 12, "constant", u_bound=bound)
    assert g.max_abs_u_unbounded > bound  # the unbounded projection leaves the box ...
    assert np.abs(g.u).max() <= bound + 1e-12  # ... the guess does not
    assert constraint_violation(mech, g.q).max() <= 1e-10  # g(q_k) = 0 at every node
    # u and q are one chain: q_k+1 = F_d(u_k+1, q_k)
    chained = np.array(
        [
            np.asarray(mech.reparametrise(g.u[k], g.q[k], mech.shoulder_point, mech.shoulder_point)).ravel()
            for k in range(len(g.u))
        ]
    )
    np.testing.assert_array_equal(chained, g.q[1:])
    np.testing.assert_array_equal(g.tau, 0.0)
    # the guess still reaches every included node's pose once the bound lets it catch up:
    # at the last included node, 48, it is the IK pose again
    assert g.projection_error[48] < 1e-8
    # the stats record the excess over the bound
    extra = steps._guess_stats(g.max_abs_u_unbounded, ocp_settings())
    assert extra["guess_bound_excess"] == pytest.approx(g.max_abs_u_unbounded - bound, abs=0)
    assert steps._guess_stats(0.1, ocp_settings())["guess_bound_excess"] == 0.0
    assert steps._guess_stats(0.4, ocp_settings(u_bound=None))["guess_bound_excess"] is None


@pytest.mark.parametrize("rate", range(1, 8))
def test_linear_guess_within_the_bound_is_the_unbounded_projection_bit_for_bit(shipped, rate) -> None:
    mech, q0, ik_q, bound = shipped["mech"], shipped["q0"], shipped["ik_q"], shipped["u_bound"]
    targets = target_poses(ik_q, included_nodes(ik_q.shape[0] - 1, rate), "linear")
    targets[0] = q0
    q_free, u_free = project_chain(mech, q0, targets, u_bound=None)
    g = initial_guess(mech, q0, ik_q, rate, "linear", u_bound=bound)
    assert g.max_abs_u_unbounded == float(np.abs(u_free).max())
    if rate == 3:
        assert g.max_abs_u_unbounded <= bound  # (d): the case the bound must not touch
    if g.max_abs_u_unbounded <= bound:
        assert g.q.tobytes() == q_free.tobytes() and g.u.tobytes() == u_free.tobytes()
    else:  # (on the shipped trial n = 1, where IK swings while wr_pi's filled samples are out)
        assert np.abs(g.u).max() <= bound + 1e-12


# ---------------------------------------------------------------------------------------------
# (e) no wall-time budget by default
# ---------------------------------------------------------------------------------------------


def test_without_a_wall_time_budget_neither_solver_gets_one(monkeypatch) -> None:
    assert schema_defaults("solver")["max_wall_time"] is None
    mech = build_mechanics(make_arm_model(), H)
    problem = build_problem(mech, 3, "min_torque")
    ipopt = solver_settings()
    assert ipopt.max_wall_time is None
    opts = ipopt.casadi_options(problem)
    assert not any("max_wall_time" in k for k in opts)
    assert opts["ipopt.max_iter"] == ipopt.max_iter
    budget = SolverSettings.from_dict({**schema_defaults("solver"), "max_wall_time": 60})
    assert budget.casadi_options(problem)["ipopt.max_wall_time"] == 60.0  # a user's budget still works

    # sqpmethod: no WallClock callback is armed (the options reaching nlpsol, caught here)
    passed: list[dict] = []

    def capture(name, solver, nlp, opts):
        passed.append(dict(opts))
        raise RuntimeError("captured")

    monkeypatch.setattr(ca, "nlpsol", capture)
    model = make_arm_model()
    q0 = model.q0
    mbar = np.tile((mech.marker_matrix @ q0).reshape(1, 6, 3), (4, 1, 1))
    guess = initial_guess(mech, q0, np.tile(q0, (4, 1)), 1, "linear", u_bound=0.25)
    for solver in (ipopt, solver_settings("sqpmethod")):
        r = run_solve(
            mech, problem, q0=q0, mbar=mbar, rate=1, init="linear", guess=guess, epsilon=1.0,
            settings=ocp_settings(), solver=solver,
        )  # fmt: skip
        assert r.status == "failed" and "captured" in r.return_status
    assert len(passed) == 2
    assert not any("max_wall_time" in k for k in passed[0])
    assert "iteration_callback" not in passed[1]
