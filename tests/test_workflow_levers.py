"""End-to-end: the levers' ablation through the real rules (docs/method.md#levers).

The shipped config's ablation (the wheel contact, sta weights, the marker set without el_tip, and
all three together) on a reduced grid: min torque change with the linear guess at n = 1, 4 and
12. Every variant has its own marker fit and solves under results/steering/variants/<variant>/;
errors.tsv has one row per solve with the lever columns; the ablation's table, findings and figure
are made and in the report; the base's files are the same bytes as a run without the ablation.
"""

from __future__ import annotations

import json

import pandas as pd
import pytest

from workflow_util import edit_config, scratch_project, snakemake

pytestmark = pytest.mark.slow
RATES = [1, 4, 12]
VARIANTS = ["contact-wheel", "weights-sta", "markers-no_tip", "contact-wheel+weights-sta+markers-no_tip"]


def reduce(ablation: bool):
    def edit(config: dict) -> None:
        config["grid"] = {
            "objectives": ["min_torque_change"],
            "inits": ["linear"],
            "rates": RATES,
            **({"ablation": config["grid"]["ablation"]} if ablation else {}),
        }
        config["mechanics_checks"] = {"seed": 0, "duration": 1.0, "h": 0.01}

    return edit


def run(tmp_path_factory, name: str, ablation: bool):
    project = scratch_project(tmp_path_factory.mktemp(name))
    edit_config(project, reduce(ablation))
    done = snakemake(project, "-j2")
    assert done.returncode == 0, (done.stdout + done.stderr)[-4000:]
    return project


@pytest.fixture(scope="module")
def levers(tmp_path_factory):
    return run(tmp_path_factory, "levers", ablation=True)


def test_every_variant_has_its_marker_fit_and_solves(levers) -> None:
    res = levers / "results" / "steering"
    for variant in VARIANTS:
        fit = json.loads((res / "variants" / variant / "marker_fit" / "stats.json").read_text())
        assert fit["status"] == "success" and fit["levers"]["contact"] in ("none", "wheel")
        for n in RATES:
            stats = json.loads(
                (
                    res
                    / "variants"
                    / variant
                    / "solves"
                    / "min_torque_change"
                    / "linear"
                    / f"n{n}"
                    / "stats.json"
                ).read_text()
            )
            assert stats["status"] == "success", (variant, n, stats["return_status"])
            assert stats["marker_weights"] == fit["marker_weights"]  # the solve uses its fit's weights
            if "wheel" in variant:
                assert stats["max_contact_violation"] < 1e-9
            if "no_tip" in variant:
                assert stats["marker_weights"]["el_tip"] == 0.0
    sta = json.loads((res / "variants" / "weights-sta" / "marker_fit" / "stats.json").read_text())
    assert sta["sta_fit"]["status"] == "success"
    assert sum(sta["marker_weights"].values()) == pytest.approx(6.0)  # mean 1 over six markers


def test_errors_has_one_row_per_solve_with_the_levers_and_the_ablation_is_reported(levers) -> None:
    res = levers / "results" / "steering"
    errors = pd.read_csv(res / "metrics" / "errors.tsv", sep="\t")
    assert len(errors) == len(RATES) * (1 + len(VARIANTS)) + len(RATES)  # + the ik_spline baseline
    assert list(errors.columns[-5:]) == [
        "variant",
        "contact",
        "weights",
        "marker_set",
        "max_contact_violation",
    ]
    assert errors["variant"].tolist()[: 2 * len(RATES)] == ["base"] * 2 * len(RATES)
    assert not errors.duplicated(["variant", "objective", "init", "rate_n"]).any()
    wheel = errors[errors["contact"] == "wheel"]
    assert len(wheel) == 2 * len(RATES) and (wheel["max_contact_violation"] < 1e-9).all()
    table = pd.read_csv(res / "ablation" / "ablation.tsv", sep="\t")
    assert set(table["variant"]) == {"base", *VARIANTS} and set(table["rate_n"]) == set(RATES)
    findings = pd.read_csv(res / "ablation" / "findings.tsv", sep="\t")
    assert findings["variant"].tolist() == VARIANTS
    assert set(findings["verdict"]) <= {"helps", "hurts", "mixed", "no clear effect", "failed", "no verdict"}
    assert (res / "figures" / "ablation.png").stat().st_size > 10_000
    report = (levers / "results" / "report.html").read_text(errors="replace")
    assert "Beyond the paper" in report and "ablation" in report


def test_the_base_is_the_same_bytes_without_the_ablation(levers, tmp_path_factory) -> None:
    plain = run(tmp_path_factory, "plain", ablation=False)
    a, b = levers / "results" / "steering", plain / "results" / "steering"
    assert not (b / "variants").exists() and not (b / "ablation").exists()
    files = ["marker_fit/trajectory.tsv", "metrics/error_evolution.tsv", "findings.tsv"]
    files += [f"solves/min_torque_change/linear/n{n}/trajectory.tsv" for n in RATES]
    for f in files:
        assert (a / f).read_bytes() == (b / f).read_bytes(), f
    for f in ["fig5_errors_linear", "joint_centre_errors"]:
        assert (a / "figures" / f"{f}.png").read_bytes() == (b / "figures" / f"{f}.png").read_bytes(), f
    base = pd.read_csv(a / "metrics" / "errors.tsv", sep="\t", dtype=str, keep_default_na=False)
    alone = pd.read_csv(b / "metrics" / "errors.tsv", sep="\t", dtype=str, keep_default_na=False)
    pd.testing.assert_frame_equal(base[base["variant"] == "base"].reset_index(drop=True), alone)
