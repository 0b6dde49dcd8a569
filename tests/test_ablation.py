"""The ablation table, its findings and its figure, on errors tables the tests build (no pipeline run).

The tables have the shape of errors.tsv (13 rates at 100 Hz, the ik_spline baseline, the
variant columns); each variant scales the paper's solve's errors by a known factor at the low
rates, so that the verdict it must get is known.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from armocap.analysis.ablation import (
    BASELINE_LABEL,
    FINDINGS_COLUMNS,
    ablation_findings,
    ablation_table,
)
from armocap.errors import ConfigError, DataError
from armocap.names import BASELINE
from armocap.plots.ablation import plot_ablation
from armocap.plots.paper import FAILED_LABEL

TRIAL = "steering"
RATES = tuple(range(1, 14))
OBJ, INIT = "min_torque_change", "linear"
PAPER = "paper (min torque change, linear)"
ORIENTATION = ("upper_arm", "forearm", "hand")

# a factor per (measure, rate_n) applied to the paper's solve; measures: wrist, elbow, ori, heldout
Factor = Callable[[str, int], float]

VARIANTS: dict[str, dict[str, str]] = {
    "contact-wheel": {
        "contact": "wheel",
        "weights": "uniform",
        "marker_set": "all",
        "label": "wheel contact",
    },
    "weights-sta": {"contact": "none", "weights": "sta", "marker_set": "all", "label": "STA weights"},
    "markers-distal": {
        "contact": "none",
        "weights": "uniform",
        "marker_set": "distal",
        "label": "distal markers",
    },
}


def scale(low: Mapping[str, float] | None = None, high: float = 1.0) -> Factor:
    """Factors ``low[measure]`` at n >= 7 (1 for measures not named), ``high`` at n <= 6."""
    low = dict(low or {})
    return lambda measure, n: low.get(measure, 1.0) if n >= 7 else high


def row(variant: str, objective: str, init: str, n: int, factor: Factor, status: str, truth: bool) -> dict:
    spec = VARIANTS.get(variant, {"contact": "none", "weights": "uniform", "marker_set": "all"})
    grow = 1.0 + 0.1 * (n - 1)
    base = {BASELINE: 1.3}.get(objective, 1.0)  # the spline is worse than the paper's solve
    out = {
        "trial": TRIAL,
        "objective": objective,
        "init": init,
        "rate_n": n,
        "rate_hz": 100.0 / n,
        "status": status,
        "iterations": 10,
        "error_mean": 0.01 * (n - 1),
        "error_std": 0.005 * (n - 1),
        "heldout_residual_rms": np.nan if n == 1 else 0.006 * grow * base * factor("heldout", n),
    }
    if truth:
        out["elbow_err_mean_mm"] = 4.5 * grow * base * factor("elbow", n)
        out["elbow_err_max_mm"] = 1.5 * out["elbow_err_mean_mm"]
        out["wrist_err_mean_mm"] = 7.8 * grow * base * factor("wrist", n)
        out["wrist_err_max_mm"] = 1.5 * out["wrist_err_mean_mm"]
        for body in ORIENTATION:
            out[f"{body}_ori_mean_deg"] = 2.0 * grow * base * factor("ori", n)
            out[f"{body}_ori_max_deg"] = 3.0 * out[f"{body}_ori_mean_deg"]
    out.update(
        {
            "eq5_margin": 0.03,
            "torque_zigzag_ratio": 0.2,
            "max_constraint_violation": 1e-12,
            "epsilon": 0.02,
            "return_status": "Solve_Succeeded" if status == "success" else "Maximum_Iterations_Exceeded",
            "k_max": 39,
            "variant": variant,
            "contact": spec["contact"],
            "weights": spec["weights"],
            "marker_set": spec["marker_set"],
            "max_contact_violation": 1e-9 if spec["contact"] == "wheel" else np.nan,
        }
    )
    return out


def errors_table(
    variants: Mapping[str, Factor] | None = None,
    *,
    failed: Mapping[str, tuple[int, ...]] | None = None,
    truth: bool = True,
    inits: tuple[str, ...] = (INIT,),
) -> pd.DataFrame:
    """errors.tsv: the grid (feasible, min torque, min torque change) x ``inits``, the baseline, the variants.

    ``variants``: name -> its factor on the paper's min-torque-change solve; ``failed``: variant
    (or ``"base"``) -> the rate_n of its failed solves (their values are scaled by 10, the paper's
    by 0.1, so that using them would turn a verdict "helps" into "hurts").
    """
    failed = dict(failed or {})
    one = scale()
    rows = [row("base", BASELINE, "none", n, one, "success", truth) for n in RATES]
    for objective in ("feasible", "min_torque", OBJ):
        for init in inits:
            for n in RATES:
                bad = n in failed.get("base", ()) and objective == OBJ
                factor = (lambda m, n: 0.1) if bad else one
                rows.append(row("base", objective, init, n, factor, "failed" if bad else "success", truth))
    for name, factor in (variants or {}).items():
        for init in inits:
            for n in RATES:
                bad = n in failed.get(name, ())
                f = (lambda m, n, f=factor: 10.0 * f(m, n)) if bad else factor
                rows.append(row(name, OBJ, init, n, f, "max_iter" if bad else "success", truth))
    return pd.DataFrame(rows)


def table_of(errors: pd.DataFrame, names: tuple[str, ...] | None = None, inits=(INIT,)) -> pd.DataFrame:
    chosen = {k: VARIANTS[k] for k in (names or tuple(VARIANTS))}
    return ablation_table(errors, chosen, objectives=[OBJ], inits=list(inits))


def finding(findings: pd.DataFrame, variant: str, init: str = INIT) -> pd.Series:
    rows = findings[(findings["variant"] == variant) & (findings["init"] == init)]
    assert len(rows) == 1, findings
    return rows.iloc[0]


# ----------------------------------------------------------------------------------------------
# the table


def test_table_rows_follow_rate_then_baseline_paper_variants() -> None:
    errors = errors_table({"contact-wheel": scale({"wrist": 0.8}), "weights-sta": scale()})
    table = table_of(errors)
    assert len(table) == len(RATES) * 4
    assert table["rate_n"].tolist() == [n for n in RATES for _ in range(4)]
    first = table[table["rate_n"] == 12]
    assert first["method"].tolist() == [BASELINE_LABEL, PAPER, "wheel contact", "STA weights"]
    assert first["variant"].tolist() == ["base", "base", "contact-wheel", "weights-sta"]
    assert first["objective"].tolist() == [BASELINE, OBJ, OBJ, OBJ]
    assert first["contact"].tolist() == ["none", "none", "wheel", "none"]
    assert first["weights"].tolist() == ["uniform", "uniform", "uniform", "sta"]
    assert first["rate_hz"].iloc[0] == pytest.approx(100.0 / 12)


def test_table_columns_with_a_truth() -> None:
    table = table_of(errors_table({"contact-wheel": scale()}))
    measures = [
        "elbow_err_mean_mm",
        "wrist_err_mean_mm",
        "upper_arm_ori_mean_deg",
        "forearm_ori_mean_deg",
        "hand_ori_mean_deg",
        "heldout_residual_rms_mm",
    ]
    assert table.columns.tolist() == [
        "trial",
        "method",
        "variant",
        "objective",
        "init",
        "contact",
        "weights",
        "marker_set",
        "rate_n",
        "rate_hz",
        "status",
        *measures,
        "max_contact_violation",
        *(f"{m}_change" for m in measures),
    ]


def test_table_changes_are_against_the_paper_at_the_same_rate() -> None:
    errors = errors_table({"contact-wheel": scale({"wrist": 0.8, "heldout": 1.1})})
    table = table_of(errors, ("contact-wheel",))
    wheel = table[table["variant"] == "contact-wheel"].set_index("rate_n")
    assert wheel.loc[12, "wrist_err_mean_mm_change"] == pytest.approx(-0.2)
    assert wheel.loc[12, "elbow_err_mean_mm_change"] == pytest.approx(0.0)
    assert wheel.loc[12, "heldout_residual_rms_mm_change"] == pytest.approx(0.1)
    assert wheel.loc[2, "wrist_err_mean_mm_change"] == pytest.approx(0.0)
    assert np.isnan(wheel.loc[1, "heldout_residual_rms_mm_change"])  # no held-out samples at n = 1
    paper = table[table["variant"] == "base"]
    assert paper.filter(like="_change").isna().all().all()  # the paper's and the baseline's rows
    ref = errors[(errors["variant"] == "base") & (errors["objective"] == OBJ) & (errors["rate_n"] == 12)]
    got = table[(table["method"] == PAPER) & (table["rate_n"] == 12)]
    assert got["heldout_residual_rms_mm"].iloc[0] == pytest.approx(1000 * ref["heldout_residual_rms"].iloc[0])


def test_a_failed_solve_has_no_change() -> None:
    errors = errors_table(
        {"contact-wheel": scale({"wrist": 0.8})}, failed={"contact-wheel": (9,), "base": (10,)}
    )
    table = table_of(errors, ("contact-wheel",))
    wheel = table[table["variant"] == "contact-wheel"].set_index("rate_n")
    assert wheel.loc[9, "status"] == "max_iter"
    assert np.isnan(wheel.loc[9, "wrist_err_mean_mm_change"])  # the variant failed
    assert np.isnan(wheel.loc[10, "wrist_err_mean_mm_change"])  # the paper's solve failed
    assert wheel.loc[11, "wrist_err_mean_mm_change"] == pytest.approx(-0.2)


def test_a_variant_not_in_the_errors_is_absent() -> None:
    errors = errors_table({"weights-sta": scale()})  # a trial without a wheel: no contact variant
    table = table_of(errors)
    assert set(table["variant"]) == {"base", "weights-sta"}
    findings = ablation_findings(table)
    assert findings["variant"].tolist() == ["weights-sta"]


def test_variants_follow_the_mapping_order_and_the_table_is_deterministic() -> None:
    errors = errors_table({"weights-sta": scale(), "contact-wheel": scale()})
    table = table_of(errors, ("contact-wheel", "weights-sta"))
    at = table[table["rate_n"] == 5]
    assert at["variant"].tolist() == ["base", "base", "contact-wheel", "weights-sta"]
    shuffled = errors.sample(frac=1.0, random_state=3)
    pd.testing.assert_frame_equal(table_of(shuffled, ("contact-wheel", "weights-sta")), table)


def test_several_objective_init_pairs_get_distinct_methods() -> None:
    errors = errors_table({"contact-wheel": scale()}, inits=("constant", "linear"))
    table = table_of(errors, ("contact-wheel",), inits=("linear", "constant"))
    at = table[table["rate_n"] == 3]
    assert at["method"].tolist() == [
        BASELINE_LABEL,
        PAPER,
        "paper (min torque change, constant)",
        "wheel contact (min torque change, linear)",
        "wheel contact (min torque change, constant)",
    ]
    findings = ablation_findings(table)
    assert findings["init"].tolist() == ["linear", "constant"]
    assert set(findings["lever"]) == {"wheel contact"}


def test_missing_columns_and_bad_variants_are_clear_errors() -> None:
    errors = errors_table({"contact-wheel": scale()})
    with pytest.raises(DataError, match="variant") as info:
        table_of(errors.drop(columns="variant"))
    assert info.value.field == "variant"
    with pytest.raises(DataError) as info:
        ablation_findings(table_of(errors).drop(columns="status"))
    assert info.value.field == "status"
    with pytest.raises(ConfigError):
        ablation_table(errors, {"base": {"label": "paper"}}, objectives=[OBJ], inits=[INIT])
    twice = pd.concat([errors, errors[errors["variant"] == "contact-wheel"].head(1)])
    with pytest.raises(DataError, match="more than one row"):
        table_of(twice)


# ----------------------------------------------------------------------------------------------
# the findings


def findings_of(variants: Mapping[str, Factor], **kw) -> pd.DataFrame:
    errors = errors_table(variants, **kw)
    return ablation_findings(table_of(errors, tuple(variants)))


def test_findings_columns() -> None:
    findings = findings_of({"contact-wheel": scale({"wrist": 0.8})})
    assert findings.columns.tolist() == list(FINDINGS_COLUMNS)
    assert findings.columns.tolist()[:2] == ["trial", "variant"]
    assert {"lever", "claim", "this_run", "verdict"} <= set(findings.columns)
    assert findings["trial"].tolist() == [TRIAL]


def test_a_lever_that_lowers_the_wrist_error_helps() -> None:
    r = finding(findings_of({"contact-wheel": scale({"wrist": 0.8})}), "contact-wheel")
    assert r["verdict"] == "helps"
    assert r["lever"] == "wheel contact"
    assert "wheel contact lowers the wrist error at low rates" in r["claim"]
    assert "-20.0 %" in r["this_run"] and "8.33 Hz" in r["this_run"]
    assert "median over n>=7, 7 pairs: wrist -20.0 %" in r["this_run"] and "high rates n<=4" in r["this_run"]
    assert "0 of 13 solves failed" in r["this_run"]


def test_a_lever_that_raises_the_wrist_error_hurts() -> None:
    r = finding(findings_of({"markers-distal": scale({"wrist": 1.2})}), "markers-distal")
    assert r["verdict"] == "hurts"
    assert "raises the wrist error" in r["claim"]
    assert "+20.0 %" in r["this_run"]


def test_tiny_differences_have_no_clear_effect() -> None:
    r = finding(findings_of({"weights-sta": scale({"wrist": 0.99, "elbow": 1.02})}), "weights-sta")
    assert r["verdict"] == "no clear effect"
    assert "has no clear effect on the joint-centre errors" in r["claim"]


def test_one_measure_down_another_up_is_mixed() -> None:
    r = finding(findings_of({"contact-wheel": scale({"wrist": 0.8, "elbow": 1.1})}), "contact-wheel")
    assert r["verdict"] == "mixed"
    assert "lowers the wrist error but raises the elbow error" in r["claim"]


def test_the_high_rates_do_not_decide() -> None:
    r = finding(findings_of({"contact-wheel": scale(high=0.5)}), "contact-wheel")
    assert r["verdict"] == "no clear effect"
    assert "high rates n<=4, 4 pairs: wrist -50.0 %" in r["this_run"]


def test_failed_solves_are_counted_and_not_evidence() -> None:
    # the failed rows carry 10x errors: used as evidence, they would turn "helps" into "hurts"
    failed = {"contact-wheel": (8, 9, 10, 11)}
    r = finding(findings_of({"contact-wheel": scale({"wrist": 0.8})}, failed=failed), "contact-wheel")
    assert r["verdict"] == "helps"
    assert "4 of 13 solves failed (n = 8, 9, 10, 11)" in r["this_run"]
    assert "n>=7, 3 pairs:" in r["this_run"]  # n = 7, 12, 13


def test_a_failed_paper_solve_is_not_evidence_either() -> None:
    # the paper's failed rows carry 0.1x errors: used, they would make the variant look worse
    failed = {"base": (8, 9, 10, 12)}
    r = finding(findings_of({"contact-wheel": scale({"wrist": 0.8})}, failed=failed), "contact-wheel")
    assert r["verdict"] == "helps"
    assert "the paper's solve failed at n = 8, 9, 10, 12 (not compared)" in r["this_run"]
    assert "n>=7, 3 pairs:" in r["this_run"]  # n = 7, 11, 13
    assert "at 8.33 Hz (the paper's solve failed there)" in r["this_run"]


def test_a_variant_failing_at_every_low_rate_reads_failed() -> None:
    findings = findings_of({"contact-wheel": scale({"wrist": 0.8})}, failed={"contact-wheel": RATES[6:]})
    r = finding(findings, "contact-wheel")
    assert r["verdict"] == "failed"
    assert "fails at every low rate" in r["claim"]
    assert "7 of 13 solves failed" in r["this_run"]


def test_the_comparison_with_ik_spline_is_stated() -> None:
    better = finding(findings_of({"contact-wheel": scale({"wrist": 0.8})}), "contact-wheel")
    assert "beats IK + spline at 8.33 Hz" in better["claim"]
    assert "vs IK + spline at 8.33 Hz: wrist" in better["this_run"]
    worse = finding(findings_of({"markers-distal": scale({"wrist": 1.6, "elbow": 1.6})}), "markers-distal")
    assert "does not beat IK + spline at 8.33 Hz" in worse["claim"]
    part = finding(findings_of({"weights-sta": scale({"wrist": 1.6})}), "weights-sta")
    assert "beats IK + spline at 8.33 Hz on the elbow, not the wrist" in part["claim"]


def test_without_a_truth_the_held_out_residual_decides() -> None:
    errors = errors_table({"contact-wheel": scale({"heldout": 0.8}), "weights-sta": scale()}, truth=False)
    table = table_of(errors, ("contact-wheel", "weights-sta"))
    assert not any("err_mean" in c or "ori_mean" in c for c in table.columns)
    assert "heldout_residual_rms_mm_change" in table.columns
    findings = ablation_findings(table)
    wheel, sta = finding(findings, "contact-wheel"), finding(findings, "weights-sta")
    assert wheel["verdict"] == "helps"
    assert "lowers the held-out marker residual" in wheel["claim"]
    assert "held-out residual -20.0 %" in wheel["this_run"]
    assert sta["verdict"] == "no clear effect"
    assert "held-out marker residual" in sta["claim"]


def test_findings_are_deterministic() -> None:
    variants = {"contact-wheel": scale({"wrist": 0.8}), "weights-sta": scale({"elbow": 1.3})}
    pd.testing.assert_frame_equal(findings_of(variants), findings_of(variants))


# ----------------------------------------------------------------------------------------------
# the figure


def method_lines(ax, methods) -> list[str]:
    return [line.get_label() for line in ax.get_lines() if line.get_label() in methods]


@pytest.mark.parametrize("truth", [True, False])
def test_the_figure_has_one_line_per_method_per_panel(truth) -> None:
    errors = errors_table(
        {"contact-wheel": scale({"wrist": 0.8}), "weights-sta": scale()},
        failed={"contact-wheel": (9,)},
        truth=truth,
    )
    table = table_of(errors, ("contact-wheel", "weights-sta"))
    fig = plot_ablation(table, trial=TRIAL)
    try:
        methods = list(dict.fromkeys(table["method"]))
        panels = [ax for ax in fig.axes if ax.get_visible()]
        assert len(panels) == (4 if truth else 1)  # elbow, wrist, forearm, hand; or the held-out residual
        for ax in panels:
            assert sorted(method_lines(ax, methods)) == sorted(methods)
            assert any(line.get_gid() == FAILED_LABEL for line in ax.get_lines())
        wheel = next(line for line in panels[0].get_lines() if line.get_label() == "wheel contact")
        y = np.asarray(wheel.get_ydata(), dtype=float)
        assert np.isnan(y[RATES.index(9)])  # the failed solve is not connected
        legend = [t.get_text() for t in fig.legends[0].get_texts()]
        assert legend == [*methods, FAILED_LABEL]
        assert TRIAL in fig.get_suptitle()
    finally:
        plt.close(fig)


def test_the_figure_needs_the_trial() -> None:
    table = table_of(errors_table({"contact-wheel": scale()}), ("contact-wheel",))
    with pytest.raises(DataError) as info:
        plot_ablation(table, trial="other")
    assert info.value.trial == "other"
