"""Every row of "The paper's findings, checked", driven both ways on constructed tables.

For each claim a table that makes the verdict "agree" and one that makes it "disagree" (and
"partly" / "no verdict" where the rule has them), so that a verdict in findings.tsv means what
the row says.  The tables have the shapes of errors.tsv, torque_smoothness.tsv,
error_evolution.tsv and trajectory.tsv (13 rates, 100 Hz).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
import pandas as pd

from armocap.analysis.findings import COUNTED_FAILURES, failure_kind, paper_findings
from armocap.names import BASELINE, BODY_NAMES, GRID_OBJECTIVES, JOINT_NAMES, MARKER_FIT, MODEL_MARKERS

RATES = tuple(range(1, 14))
VERDICTS = {"agree", "disagree", "partly", "no verdict"}
SCALE = {"feasible": 3.0, "min_torque": 1.0, "min_torque_change": 1.5, BASELINE: 2.0}

CLAIMS = {  # short name -> the start of the row's claim
    "epsilon": "The marker fit's residual sum gives the bound epsilon",
    "efficiency": "The marker fit (soft constraints) is by far the least efficient",
    "mf_torques": "The marker fit's torques are jerky and larger",
    "fig3": "Fig. 3: the residuals are dominated by the elbow markers",
    "constant_fails": "With a piecewise-constant initial guess some solves fail below 20 Hz",
    "linear_better": "Linear interpolation converges more often",
    "feasible_above": "The feasible solution's error is consistently above",
    "feasible_fails": "The feasible solution fails at the two lowest rates",
    "min_torque_best": "Minimal torque is the most accurate down to about 12.5 Hz",
    "min_torque_fails": "Minimal torque fails at the lowest rate",
    "mtc_converges": "Minimal torque change converges at every rate",
    "mtc_grows": "Minimal torque change's error grows only a little",
    "fig6": "Fig. 6: the per-node error is periodic",
    "smoothest": "The minimal-torque-change torques are the smoothest",
    "changes_least": "The minimal-torque-change torques change least with the rate",
    "beats_spline": "(beyond the paper) Physics and a physiological cost beat plain interpolation",
}

ITER_LIMIT = "Maximum_Iterations_Exceeded"
WALL_TIME = "Maximum_WallTime_Exceeded"

# ----------------------------------------------------------------------------------------------
# constructed tables


def default_error(objective: str, init: str, n: int) -> float:
    """Errors growing with n, ordered feasible > baseline > min torque change > min torque."""
    return SCALE[objective] * 1e-3 * (n - 1) * (1.5 if init == "constant" else 1.0)


def errors_table(
    error: Callable[[str, str, int], float] = default_error,
    failures: Mapping[tuple[str, str, int], str] | None = None,
    truth: Callable[[str, str, int], Mapping[str, float]] | None = None,
) -> pd.DataFrame:
    """errors.tsv: 3 objectives x 2 inits x 13 rates and the baseline; ``failures``: key -> return_status."""
    failures = failures or {}
    rows = []
    series = [(o, i) for o in GRID_OBJECTIVES for i in ("constant", "linear")] + [(BASELINE, "none")]
    for objective, init in series:
        for n in RATES:
            status = failures.get((objective, init, n))
            row = {
                "trial": "S",
                "objective": objective,
                "init": init,
                "rate_n": n,
                "rate_hz": 100.0 / n,
                "status": "failed" if status else "success",
                "iterations": 0 if objective == BASELINE else 10 if objective == "feasible" else 20,
                "error_mean": np.nan if status else error(objective, init, n),
                "error_std": np.nan,
                "epsilon": 0.0105 if n == 1 and objective != BASELINE else np.nan,
                "return_status": status or ("Solve_Succeeded" if objective != BASELINE else np.nan),
            }
            if truth is not None:
                row.update({c: np.nan if status else v for c, v in truth(objective, init, n).items()})
            rows.append(row)
    return pd.DataFrame(rows)


MARKER_FIT_STATS = {
    "status": "success",
    "return_status": "Solve_Succeeded",
    "iterations": 200,
    "marker_residual_sum": 0.01,
    "epsilon": 0.0105,
    "epsilon_slack": 0.05,
    "n_steps": 49,
}


def smoothness_table(
    dtau: Callable[[str, int], float] = lambda o, n: {"feasible": 900.0, "min_torque": 40.0}.get(o, 30.0),
    dev: Callable[[str, int], float] = lambda o, n: (
        0.0 if n == 1 else {"min_torque_change": 0.05}.get(o, 0.5)
    ),
    marker_fit: Mapping[str, float] | None = None,
) -> pd.DataFrame:
    """torque_smoothness.tsv rows of the linear-guess solves (and the marker fit's, if given)."""
    rows = []
    for o in GRID_OBJECTIVES:
        for n in RATES:
            row = {"objective": o, "init": "linear", "rate_n": n, "dtau_rms_all": dtau(o, n)}
            row |= {f"tau_peak_{j}": 10.0 for j in JOINT_NAMES}
            row |= {"tau_dev_all": dev(o, n), "tau_dev_wrist": dev(o, n)}
            rows.append(row)
    if marker_fit is not None:
        rows.append({"objective": MARKER_FIT, "init": "ik", "rate_n": 1, **marker_fit})
    return pd.DataFrame(rows)


def jerky_marker_fit(peak_ratio: float, dtau: float) -> dict[str, float]:
    return {"dtau_rms_all": dtau, **{f"tau_peak_{j}": 10.0 * peak_ratio for j in JOINT_NAMES}}


def residual_table(elbow_mm: float, other_mm: float, growth: float) -> pd.DataFrame:
    """A 100 Hz trajectory's ``<marker>_res`` (m): the elbow markers at ``elbow_mm``, the rest at
    ``other_mm``, all growing linearly by the factor ``growth`` from the first node to the last."""
    s = np.linspace(0.0, 1.0, 50)
    ramp = 1.0 + (growth - 1.0) * s
    cols = {"t": 0.2 + 0.01 * np.arange(50)}
    for m in MODEL_MARKERS:
        cols[f"{m}_res"] = 1e-3 * (elbow_mm if m.startswith("el_") else other_mm) * ramp
    return pd.DataFrame(cols)


def evolution_table(dips: Mapping[str, float], n: int = 12) -> pd.DataFrame:
    """error_evolution.tsv at rate n, linear guess: error 1 between measurements, 1 - dip at them."""
    rows = []
    for o, dip in dips.items():
        for k in range(40):
            e = 0.0 if k == 0 else (1.0 - dip if k % n == 0 else 1.0)
            rows.append(
                {"objective": o, "init": "linear", "rate_n": n, "rate_hz": 100.0 / n, "k": k, "error": e}
            )
    return pd.DataFrame(rows)


def findings(
    errors: pd.DataFrame | None = None, marker_fit: Mapping | None = None, **kw
) -> dict[str, pd.Series]:
    table = paper_findings(errors_table() if errors is None else errors, marker_fit or MARKER_FIT_STATS, **kw)
    assert set(table.columns) == {"claim", "paper", "this_run", "verdict"}
    assert set(table["verdict"]) <= VERDICTS
    out = {}
    for key, start in CLAIMS.items():
        match = table[table["claim"].str.startswith(start, na=False)]
        assert len(match) == 1, (key, list(table["claim"]))
        out[key] = match.iloc[0]
    return out


def verdict(key: str, **kw) -> str:
    return findings(**kw)[key]["verdict"]


# ----------------------------------------------------------------------------------------------
# the table as a whole


def test_every_row_is_there_even_without_optional_inputs() -> None:
    table = paper_findings(errors_table(), MARKER_FIT_STATS)
    assert len(table) == len(CLAIMS)
    rows = findings()
    for key in ("mf_torques", "fig3", "fig6", "smoothest", "changes_least"):
        assert rows[key]["verdict"] == "no verdict", key
    assert all(str(r["paper"]).strip() and str(r["this_run"]).strip() for r in rows.values())


def test_failure_kinds() -> None:
    assert failure_kind("success", "Solve_Succeeded") == "success"
    for status in COUNTED_FAILURES:
        assert failure_kind("failed", status) == "failed"
    assert failure_kind("failed", WALL_TIME) == "budget"
    assert failure_kind("failed", "Solve_Succeeded (over the wall-time budget of 60 s)") == "budget"
    assert failure_kind(
        "failed", "Maximum_Iterations_Exceeded (stopped at the wall-time budget of 60 s)"
    ) == ("budget")
    assert (
        failure_kind("failed", "Solve_Succeeded (failed the re-check of constraints, eq. 2 or eq. 5)")
        == "other"
    )
    assert failure_kind("failed", np.nan) == "other"


# ----------------------------------------------------------------------------------------------
# section 4.1


def test_epsilon() -> None:
    assert verdict("epsilon") == "agree"
    wrong = {**MARKER_FIT_STATS, "epsilon": 0.02}
    errors = errors_table()
    errors.loc[errors["rate_n"] == 1, "epsilon"] = 0.03
    assert verdict("epsilon", errors=errors, marker_fit=wrong) == "disagree"
    assert verdict("epsilon", errors=errors) == "partly"  # the fit gives it, the grid used another
    assert verdict("epsilon", marker_fit={**MARKER_FIT_STATS, "status": "failed"}) == "no verdict"


def test_marker_fit_efficiency() -> None:
    assert verdict("efficiency") == "agree"  # 200 iterations: 20x feasible's 10, 10x the torque solves' 20
    assert verdict("efficiency", marker_fit={**MARKER_FIT_STATS, "iterations": 7}) == "disagree"
    failed_fit = {**MARKER_FIT_STATS, "status": "failed"}
    assert verdict("efficiency", marker_fit=failed_fit) == "no verdict"
    errors = errors_table(
        failures={(o, i, 1): ITER_LIMIT for o in GRID_OBJECTIVES for i in ("constant", "linear")}
    )
    assert verdict("efficiency", errors=errors) == "no verdict"


def test_marker_fit_torques() -> None:
    agree = smoothness_table(marker_fit=jerky_marker_fit(1.7, dtau=400.0))
    assert verdict("mf_torques", smoothness=agree) == "agree"
    disagree = smoothness_table(marker_fit=jerky_marker_fit(0.8, dtau=20.0))
    assert verdict("mf_torques", smoothness=disagree) == "disagree"
    far = smoothness_table(marker_fit=jerky_marker_fit(10.0, dtau=400.0))  # far above 1.75
    assert verdict("mf_torques", smoothness=far) == "partly"
    failed = {**MARKER_FIT_STATS, "status": "failed", "iterations": 1000}
    assert verdict("mf_torques", smoothness=agree, marker_fit=failed) == "no verdict"


def test_fig3_residuals() -> None:
    experiments = (MARKER_FIT, *GRID_OBJECTIVES)
    agree = {e: residual_table(elbow_mm=6.0, other_mm=2.0, growth=5.0) for e in experiments}
    assert verdict("fig3", residuals=agree) == "agree"
    disagree = {e: residual_table(elbow_mm=2.0, other_mm=6.0, growth=1.0) for e in experiments}
    assert verdict("fig3", residuals=disagree) == "disagree"
    flat = {e: residual_table(elbow_mm=6.0, other_mm=2.0, growth=1.1) for e in experiments}
    assert verdict("fig3", residuals=flat) == "partly"  # elbow-dominated, but no growth
    # failed solves do not count: only the failed ones disagree
    mixed = {**agree, "feasible": disagree["feasible"]}
    errors = errors_table(failures={("feasible", "linear", 1): ITER_LIMIT})
    assert verdict("fig3", residuals=mixed, errors=errors) == "agree"
    assert verdict("fig3", residuals={}) == "no verdict"


# ----------------------------------------------------------------------------------------------
# section 4.3: convergence


def test_constant_guess_fails_below_20_hz() -> None:
    assert verdict(
        "constant_fails", errors=errors_table(failures={("feasible", "constant", 9): ITER_LIMIT})
    ) == ("agree")
    assert verdict("constant_fails") == "disagree"
    at_20 = errors_table(failures={("feasible", "constant", 5): ITER_LIMIT})  # 20 Hz is not below 20 Hz
    assert verdict("constant_fails", errors=at_20) == "disagree"
    clock = errors_table(failures={("min_torque", "constant", 12): WALL_TIME})
    row = findings(errors=clock)["constant_fails"]
    assert row["verdict"] == "no verdict" and "wall-time budget" in row["this_run"]
    acceptable = errors_table(failures={("feasible", "constant", 9): "Solved_To_Acceptable_Level"})
    row = findings(errors=acceptable)["constant_fails"]  # a failure, but not of the paper's kind
    assert row["verdict"] == "no verdict" and "Solved_To_Acceptable_Level" in row["this_run"]


def test_linear_guess_converges_more_often_with_smaller_errors() -> None:
    agree = errors_table(failures={("feasible", "constant", 13): "Infeasible_Problem_Detected"})
    assert verdict("linear_better", errors=agree) == "agree"

    def worse_linear(o: str, i: str, n: int) -> float:
        return default_error(o, "constant" if i == "linear" else "linear", n)

    disagree = errors_table(worse_linear, failures={("feasible", "linear", 13): ITER_LIMIT})
    assert verdict("linear_better", errors=disagree) == "disagree"
    assert verdict("linear_better") == "partly"  # smaller errors, but no constant-guess failure to beat


def test_feasible_fails_at_the_two_lowest_rates() -> None:
    both = {("feasible", "linear", 12): ITER_LIMIT, ("feasible", "linear", 13): "Restoration_Failed"}
    assert verdict("feasible_fails", errors=errors_table(failures=both)) == "agree"
    assert verdict(
        "feasible_fails", errors=errors_table(failures={("feasible", "linear", 13): ITER_LIMIT})
    ) == ("partly")
    assert verdict("feasible_fails") == "disagree"
    clock = {("feasible", "linear", 12): WALL_TIME, ("feasible", "linear", 13): WALL_TIME}
    assert verdict("feasible_fails", errors=errors_table(failures=clock)) == "no verdict"


def test_min_torque_fails_at_the_lowest_rate() -> None:
    fails = errors_table(failures={("min_torque", "linear", 13): "Infeasible_Problem_Detected"})
    assert verdict("min_torque_fails", errors=fails) == "agree"
    assert verdict("min_torque_fails") == "disagree"
    clock = errors_table(failures={("min_torque", "linear", 13): WALL_TIME})
    assert verdict("min_torque_fails", errors=clock) == "no verdict"


def test_min_torque_change_converges_at_every_rate() -> None:
    assert verdict("mtc_converges") == "agree"
    fails = errors_table(failures={("min_torque_change", "linear", 7): ITER_LIMIT})
    assert verdict("mtc_converges", errors=fails) == "disagree"
    clock = errors_table(failures={("min_torque_change", "linear", 7): WALL_TIME})
    assert verdict("mtc_converges", errors=clock) == "no verdict"


# ----------------------------------------------------------------------------------------------
# section 4.3: errors (Figs. 5, 6)


def test_feasible_error_above_the_physiological_ones() -> None:
    assert verdict("feasible_above") == "agree"
    lowest = errors_table(lambda o, i, n: (0.5 if o == "feasible" else 1.0) * 1e-3 * (n - 1))
    assert verdict("feasible_above", errors=lowest) == "disagree"


def test_min_torque_most_accurate_down_to_12_5_hz() -> None:
    assert verdict("min_torque_best") == "agree"
    mtc_best = errors_table(lambda o, i, n: (0.5 if o == "min_torque_change" else 1.0) * 1e-3 * (n - 1))
    assert verdict("min_torque_best", errors=mtc_best) == "disagree"


def test_min_torque_change_error_grows_little_at_the_lowest_rates() -> None:
    def flat_mtc(o: str, i: str, n: int) -> float:
        return 1e-3 * min(n, 8) if o == "min_torque_change" else default_error(o, i, n)

    assert verdict("mtc_grows", errors=errors_table(flat_mtc)) == "agree"

    def steep_mtc(o: str, i: str, n: int) -> float:
        return 1e-3 * (n - 1) * (10.0 if o == "min_torque_change" and n > 8 else SCALE[o])

    assert verdict("mtc_grows", errors=errors_table(steep_mtc)) == "disagree"
    assert verdict("mtc_grows") == "partly"  # grows more than min torque's, less than feasible's
    no_low = {("min_torque_change", "linear", n): ITER_LIMIT for n in range(9, 14)}
    assert verdict("mtc_grows", errors=errors_table(failures=no_low)) == "no verdict"


def test_fig6_periodic_error() -> None:
    agree = evolution_table({"feasible": 0.6, "min_torque": 0.4, "min_torque_change": 0.05})
    assert verdict("fig6", evolution=agree, low_rate=12) == "agree"
    disagree = evolution_table({"feasible": 0.0, "min_torque": 0.02, "min_torque_change": 0.0})
    assert verdict("fig6", evolution=disagree, low_rate=12) == "disagree"
    all_dip = evolution_table({o: 0.9 for o in GRID_OBJECTIVES})  # min torque change not less affected
    assert verdict("fig6", evolution=all_dip, low_rate=12) == "partly"
    failed = errors_table(failures={("min_torque", "linear", 12): ITER_LIMIT})
    assert verdict("fig6", evolution=agree, low_rate=12, errors=failed) == "no verdict"
    assert verdict("fig6", evolution=agree, low_rate=3) == "no verdict"  # no per-node errors at n = 3


# ----------------------------------------------------------------------------------------------
# section 4.3: torques (Figs. 7-9)


def test_min_torque_change_torques_are_the_smoothest() -> None:
    assert verdict("smoothest", smoothness=smoothness_table()) == "agree"
    rough = smoothness_table(dtau=lambda o, n: 50.0 if o == "min_torque_change" else 40.0)
    assert verdict("smoothest", smoothness=rough) == "disagree"
    # converged solves only: a failed min torque solve smoother than min torque change does not count
    low_only = smoothness_table(
        dtau=lambda o, n: {"feasible": 900.0, "min_torque": 20.0 if n == 12 else 40.0}.get(o, 30.0)
    )
    assert verdict("smoothest", smoothness=low_only) == "partly"
    failed = errors_table(failures={("min_torque", "linear", 12): ITER_LIMIT})
    assert verdict("smoothest", smoothness=low_only, errors=failed) == "agree"


def test_min_torque_change_torques_change_least_with_the_rate() -> None:
    row = findings(smoothness=smoothness_table(), low_rate=12)["changes_least"]
    assert row["verdict"] == "agree" and "8.33 Hz" in row["this_run"]
    moves = smoothness_table(dev=lambda o, n: 0.0 if n == 1 else {"min_torque_change": 0.9}.get(o, 0.5))
    assert verdict("changes_least", smoothness=moves, low_rate=12) == "disagree"
    between = smoothness_table(
        dev=lambda o, n: 0.0 if n == 1 else {"min_torque_change": 0.3, "feasible": 0.1}.get(o, 0.5)
    )
    assert verdict("changes_least", smoothness=between, low_rate=12) == "partly"
    failed_ref = errors_table(failures={("min_torque_change", "linear", 1): ITER_LIMIT})
    assert (
        verdict("changes_least", smoothness=smoothness_table(), errors=failed_ref, low_rate=12)
        == "no verdict"
    )


# ----------------------------------------------------------------------------------------------
# beyond the paper


def truth_errors(mtc_mm: float, mtc_deg: float) -> Callable[[str, str, int], dict[str, float]]:
    def values(o: str, i: str, n: int) -> dict[str, float]:
        mm, deg = (mtc_mm, mtc_deg) if o == "min_torque_change" else (2.0, 3.0)
        out = {"elbow_err_mean_mm": mm, "wrist_err_mean_mm": mm}
        return out | {f"{b}_ori_mean_deg": deg for b in BODY_NAMES}

    return values


def test_physics_beats_interpolation_against_the_truth() -> None:
    assert verdict("beats_spline", errors=errors_table(truth=truth_errors(1.0, 1.0))) == "agree"
    assert verdict("beats_spline", errors=errors_table(truth=truth_errors(3.0, 5.0))) == "disagree"
    row = findings(errors=errors_table(truth=truth_errors(1.0, 5.0)))["beats_spline"]
    assert row["verdict"] == "disagree" and "orientation" in row["this_run"]  # closer centres, worse rotation

    def old_truth(o: str, i: str, n: int) -> dict[str, float]:  # no orientation columns
        return {k: v for k, v in truth_errors(1.0, 5.0)(o, i, n).items() if k.endswith("_mm")}

    assert verdict("beats_spline", errors=errors_table(truth=old_truth)) == "agree"


def test_physics_beats_interpolation_without_truth() -> None:
    row = findings()["beats_spline"]  # min torque change 1.5e-3 (n-1) below the spline's 2e-3 (n-1)
    assert row["verdict"] == "agree" and "own 100 Hz" in row["this_run"]
    worse = errors_table(lambda o, i, n: (3.0 if o == "min_torque_change" else 1.0) * 1e-3 * (n - 1))
    assert verdict("beats_spline", errors=worse) == "disagree"
    gone = errors_table(failures={("min_torque_change", "linear", n): ITER_LIMIT for n in RATES[1:]})
    assert verdict("beats_spline", errors=gone) == "no verdict"


# ----------------------------------------------------------------------------------------------
# what a row says about the data and about what it lacks


def test_the_epsilon_row_names_the_trials_data() -> None:
    from armocap.analysis.findings import trial_data_text

    synthetic = trial_data_text({"file": "data/raw/s.csv", "truth": "data/raw/s.truth.tsv"})
    real = trial_data_text({"file": "/data/ADL001/drinking.c3d", "format": None, "truth": None})
    assert synthetic == "a synthetic trial"
    assert real == "the c3d recording drinking.c3d"
    assert trial_data_text({"file": "x.data", "format": "trc"}) == "the trc recording x.data"
    row = findings(trial_data=real)["epsilon"]["this_run"]
    assert "different data: the c3d recording drinking.c3d with" in row and "synthetic" not in row


def test_a_reduced_grid_says_which_objectives_or_rates_it_lacks() -> None:
    only_mtc = errors_table()
    only_mtc = only_mtc[only_mtc["objective"].isin(["min_torque_change", BASELINE])]
    rows = findings(errors=only_mtc)
    for key in ("feasible_above", "min_torque_best"):
        text = rows[key]["this_run"]
        assert rows[key]["verdict"] == "no verdict"
        assert "missing successful solves" not in text and "failed" not in text, text
        assert "the grid has no feasible, min_torque solves at the reduced rates" in text, text
    # the grid without rates of 12.5 Hz or more beyond 100 Hz
    slow = errors_table()
    slow = slow[(slow["rate_n"] == 1) | (slow["rate_n"] > 8)]
    text = findings(errors=slow)["mtc_grows"]["this_run"]
    assert text == "the grid has none of the reduced rates of 12.5 Hz or more (linear guess)", text


def test_a_row_says_which_solves_failed_when_an_objective_never_converged() -> None:
    failures = {("feasible", "linear", n): "Maximum_Iterations_Exceeded" for n in RATES if n > 1}
    rows = findings(errors=errors_table(failures=failures))
    text = rows["feasible_above"]["this_run"]
    assert text == "every feasible solve at the reduced rates failed (linear guess)", text
    assert "not in the grid" not in text and "has no" not in text
