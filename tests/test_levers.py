"""The levers beyond the paper (docs/method.md#levers): the variants a config plans, the marker
weights each lever gives, and what the fits do with them.

Tolerances.  The weights are closed-form (1e-12).  An IK or a marker fit that leaves a marker out
(weight 0) cannot depend on that marker's data at all: the same poses to round-off (1e-12 rad-ish
in the director components) whatever is written there.  The circle of a synthetic trial whose
hand moves exactly on it (its truth: 1e-8 m from the circle) is recovered from the noisy markers
(0.5 mm per coordinate, the hand's soft-tissue artefact off) to the noise level: centre 1 mm,
radius 0.5 mm, axis 0.5 degrees.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from armocap.analysis.metrics import base_rows, with_levers
from armocap.config import CleaningSettings, TrialConfig, load_config, load_yaml, validate_config
from armocap.errors import ConfigError, DataError
from armocap.ocp.levers import Levers, lever_weights, set_mask, sta_weights
from armocap.pipeline.variants import BASE, plan
from trial_util import write_shipped_inputs

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "config" / "schema.yaml"


def shipped_config() -> dict:
    return load_yaml(ROOT / "config" / "config.yaml")


# ---------------------------------------------------------------------------------------------
# Planning: which variants, where, and what is skipped
# ---------------------------------------------------------------------------------------------


def test_the_default_config_plans_the_paper_grid_and_the_ablation() -> None:
    p = plan(validate_config(shipped_config(), SCHEMA))["steering"]
    assert p.base == Levers()  # the paper's levers: the grid at the unchanged paths
    assert p.ablation == [
        "contact-wheel",
        "weights-sta",
        "markers-no_tip",
        "contact-wheel+weights-sta+markers-no_tip",
    ]
    assert len(p.solves[BASE]) == 78
    for name in p.ablation:
        assert p.solves[name] == [("min_torque_change", "linear", n) for n in range(1, 14)]
    together = p.levers("contact-wheel+weights-sta+markers-no_tip")
    assert together == Levers("wheel", "sta", "no_tip", ("el_in", "el_out", "wr_th", "wr_pi", "hand"))
    assert Levers.from_dict(together.to_dict()) == together
    assert p.label("weights-sta") == "sta weights" and p.skipped == []


def test_the_lever_axes_cross_the_whole_grid() -> None:
    cfg = shipped_config()
    cfg["grid"] = {
        "objectives": ["feasible"],
        "inits": ["linear"],
        "rates": [1, 4],
        "contact": ["none", "wheel"],
        "marker_sets": {"all": "all", "elbow_less": ["el_in", "el_out", "wr_th", "wr_pi", "hand"]},
    }
    p = plan(validate_config(cfg, SCHEMA))["steering"]
    assert sorted(p.solves) == sorted(
        [BASE, "contact-wheel", "markers-elbow_less", "contact-wheel+markers-elbow_less"]
    )
    assert all(keys == [("feasible", "linear", 1), ("feasible", "linear", 4)] for keys in p.solves.values())
    assert p.ablation == []


def test_a_trial_without_a_wheel_or_the_markers_skips_those_levers() -> None:
    cfg = shipped_config()
    other = copy.deepcopy(cfg["trials"]["steering"])
    del other["task"]  # no wheel
    del other["markers"]["el_tip"]  # no olecranon marker
    cfg["trials"]["five"] = other
    cfg["grid"]["ablation"]["marker_sets"] = {"with_tip": ["el_tip", "wr_th", "wr_pi", "hand"]}
    plans = plan(validate_config(cfg, SCHEMA))
    assert plans["steering"].ablation == [
        "contact-wheel",
        "weights-sta",
        "markers-with_tip",
        "contact-wheel+weights-sta+markers-with_tip",
    ]
    assert plans["five"].ablation == ["weights-sta"]  # nothing else to do, alone or together
    assert any("no wheel" in why for why in plans["five"].skipped)
    assert any("has no el_tip" in why for why in plans["five"].skipped)
    del cfg["trials"]["steering"]
    with pytest.raises(ConfigError, match="contact wheel: no trial can take it"):
        plan(validate_config(copy.deepcopy(cfg), SCHEMA))
    cfg["grid"]["ablation"]["contact"] = ["none"]
    with pytest.raises(ConfigError, match="marker set with_tip: no trial can take it") as err:
        plan(validate_config(cfg, SCHEMA))
    assert err.value.field == "grid.ablation.marker_sets"


@pytest.mark.parametrize(
    ("edit", "field", "words"),
    [
        (lambda g: g["ablation"].update(objectives=["min_torque"]) or g.update(objectives=["feasible"]),
         "grid.ablation.objectives", "not in grid.objectives"),
        (lambda g: g.update(marker_sets={"all": ["el_in", "hand"]}), "grid.marker_sets.all", "means all"),
        (lambda g: g["ablation"].update(marker_sets={"a": ["hand", "el_in"], "b": ["el_in", "hand"]}),
         "grid.ablation.marker_sets.b", "hold the same markers"),
    ],
)  # fmt: skip
def test_ablation_and_marker_set_mistakes_are_config_errors(edit, field, words) -> None:
    cfg = shipped_config()
    edit(cfg["grid"])
    with pytest.raises(ConfigError, match=words) as err:
        validate_config(cfg, SCHEMA, file="config/config.yaml")
    assert err.value.field == field


def test_a_trial_whose_own_contact_is_the_wheel_has_it_in_its_base() -> None:
    cfg = shipped_config()
    cfg["trials"]["steering"]["task"] = {"contact": "wheel"}
    p = plan(validate_config(cfg, SCHEMA))["steering"]
    assert p.base.contact == "wheel"
    assert "contact-wheel" not in p.variants  # the lever's value is the base's
    assert "weights-sta+markers-no_tip" in p.variants  # together: the levers that differ


@pytest.mark.parametrize(
    ("section", "value", "field"),
    [
        ("ocp", {"weights": {"el_nope": 2.0}}, "ocp.weights.el_nope"),
        ("grid", {"marker_sets": {"few": ["el_in", "wr_nope"]}}, "grid.marker_sets.few"),
    ],
)
def test_a_lever_naming_an_unknown_marker_is_a_config_error(section, value, field) -> None:
    cfg = shipped_config()
    cfg.setdefault(section, {}).update(value)
    with pytest.raises(ConfigError) as err:
        validate_config(cfg, SCHEMA, file="config/config.yaml")
    assert err.value.field == field
    assert err.value.trial == "steering" and "not a model marker" in str(err.value)


def test_lever_config_values_are_checked() -> None:
    for bad, field in [
        ({"ocp": {"weights": "inverse"}}, "ocp.weights"),
        ({"grid": {"weights": ["sta", "sta"]}}, "grid.weights"),
        ({"grid": {"contact": ["rim"]}}, "grid.contact.0"),
        ({"grid": {"marker_sets": {"bad name": ["el_in"]}}}, "grid.marker_sets"),
    ]:
        cfg = shipped_config()
        for section, value in bad.items():
            cfg.setdefault(section, {}).update(value)
        with pytest.raises(ConfigError) as err:
            validate_config(copy.deepcopy(cfg), SCHEMA, file="config/config.yaml")
        assert err.value.field == field, str(err.value)


# ---------------------------------------------------------------------------------------------
# Weights
# ---------------------------------------------------------------------------------------------


def test_sta_weights_are_the_inverse_residual_variances_averaging_one() -> None:
    rng = np.random.default_rng(3)
    sd = np.array([0.002, 0.004, 0.001, 0.003])
    # residual norms of isotropic Gaussian errors: |e| with e ~ N(0, sd^2 I_3)
    residuals = np.linalg.norm(rng.standard_normal((4000, 4, 3)) * sd[None, :, None], axis=2)
    residuals[::7, 1] = np.nan  # missing samples are left out
    mask = np.array([True, True, True, False])
    w, est = sta_weights(residuals, mask)
    np.testing.assert_allclose(est[:3], sd[:3], rtol=0.03)  # the per-coordinate SD
    assert np.isnan(est[3]) and w[3] == 0.0
    assert w[:3].mean() == pytest.approx(1.0, abs=1e-12)
    inv = 1.0 / est[:3] ** 2
    np.testing.assert_allclose(w[:3], inv / inv.mean(), rtol=1e-12)
    with pytest.raises(DataError, match="undefined"):
        sta_weights(np.full((5, 4), np.nan), mask)


def test_lever_weights_apply_the_weighting_then_the_marker_set() -> None:
    names = ["el_in", "el_out", "el_tip", "hand"]
    model = np.array([1.0, 1.0, 2.0, 1.0])
    assert lever_weights(names, model, Levers()).tolist() == model.tolist()
    custom = lever_weights(names, model, Levers(weights="custom"), custom={"hand": 3.0})
    assert custom.tolist() == [1.0, 1.0, 2.0, 3.0]
    no_tip = Levers(marker_set="no_tip", markers=("el_in", "el_out", "hand"))
    assert set_mask(names, no_tip).tolist() == [True, True, False, True]
    assert lever_weights(names, model, no_tip).tolist() == [1.0, 1.0, 0.0, 1.0]
    sta = np.array([0.5, 0.25, 2.0, 1.25])
    assert lever_weights(names, model, Levers(weights="sta"), sta=sta).tolist() == sta.tolist()
    configured_out = np.array([1.0, 0.0, 1.0, 1.0])  # el_out configured with weight 0: stays out
    assert lever_weights(names, configured_out, Levers(weights="sta"), sta=sta).tolist() == [0.5, 0, 2, 1.25]
    with pytest.raises(DataError, match="not model markers"):
        lever_weights(names, model, Levers(weights="custom"), custom={"wrist": 1.0})
    with pytest.raises(DataError, match="weight 0"):
        lever_weights(names, np.zeros(4), Levers())


# ---------------------------------------------------------------------------------------------
# errors.tsv's lever columns
# ---------------------------------------------------------------------------------------------


def test_errors_rows_carry_their_variant_and_the_figures_read_the_base() -> None:
    rows = pd.DataFrame({"objective": ["min_torque_change", "ik_spline"], "rate_n": [1, 1]})
    base = with_levers(rows, BASE, Levers().to_dict(), [{"status": "success"}, None])
    wheel = with_levers(
        rows.iloc[:1], "contact-wheel", Levers("wheel").to_dict(), [{"max_contact_violation": 1e-12}]
    )
    table = pd.concat([base, wheel], ignore_index=True)
    assert list(table.columns[-5:]) == [
        "variant",
        "contact",
        "weights",
        "marker_set",
        "max_contact_violation",
    ]
    assert table["contact"].tolist() == ["none", "none", "wheel"]
    assert np.isnan(table["max_contact_violation"][0]) and table["max_contact_violation"][2] == 1e-12
    pd.testing.assert_frame_equal(base_rows(table), base)
    assert base_rows(rows) is rows  # a table from before the levers is all base


# ---------------------------------------------------------------------------------------------
# The fits under the levers (the shipped trial)
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def shipped_data(tmp_path_factory):
    from armocap.ocp.steps import load_trial_data

    d = write_shipped_inputs(tmp_path_factory.mktemp("levers"), task=True)
    return lambda **kw: load_trial_data(
        d / "model.json", d / "markers_clean.tsv", d / "ik.tsv", "steering", fit_filled=False,
        task_path=d / "task.json", **kw,
    )  # fmt: skip


def test_a_marker_left_out_changes_nothing_whatever_it_measures(shipped_data) -> None:
    from dataclasses import replace

    from armocap.ocp.steps import with_weights

    data = shipped_data()
    names = list(data.mech.marker_names)
    tip = names.index("el_tip")
    w = data.mech.marker_weights.copy()
    w[tip] = 0.0
    left_out = with_weights(data, w)
    corrupted = data.mbar.copy()
    corrupted[:, tip] += 0.05  # 5 cm off: were it used, every pose would move
    other = with_weights(replace(data, mbar=corrupted), w)
    np.testing.assert_allclose(left_out.ik_q, other.ik_q, atol=1e-12)
    assert np.abs(left_out.ik_q - data.ik_q).max() > 1e-4  # the IK poses were solved again
    assert left_out.mech.marker_weights[tip] == 0.0 and with_weights(data, data.mech.marker_weights) is data


def test_the_sta_marker_fit_records_its_uniform_fit_and_weights(shipped_data) -> None:
    from armocap.ocp.steps import marker_fit_step, marker_fit_weights
    from settings_util import ocp_settings, solver_settings

    data = shipped_data(contact=True)
    levers = Levers(contact="wheel", weights="sta")
    _, stats, _ = marker_fit_step(
        data, settings=ocp_settings(), solver=solver_settings(), trial="steering", levers=levers
    )
    assert stats["status"] == "success" and stats["sta_fit"]["status"] == "success"
    assert stats["levers"] == levers.to_dict() and stats["max_contact_violation"] < 1e-9
    assert stats["contact_start_distance"] < 0.5e-3  # node 0, the first frame: within the fit's residual
    w = marker_fit_weights(stats, data.mech.marker_names, trial="steering", file="stats.json")
    assert w.mean() == pytest.approx(1.0, abs=1e-12)
    sd = np.array([stats["sta_fit"]["residual_sd_mm"][n] for n in data.mech.marker_names])
    inv = 1.0 / sd**2
    np.testing.assert_allclose(w, inv / inv.mean(), rtol=1e-9)
    # eq. 5's epsilon is the weighted fit's own residual sum, (1 + slack) x
    assert stats["epsilon"] == pytest.approx((1 + stats["epsilon_slack"]) * sum(stats["residual_per_node"]))
    assert marker_fit_weights({}, data.mech.marker_names, trial="steering", file="x") is None
    with pytest.raises(DataError, match="rerun the marker fit") as err:  # a fit of other levers
        marker_fit_weights(stats, data.mech.marker_names, trial="steering", file="x", levers=Levers("wheel"))
    assert err.value.field == "levers"


def test_a_contact_needs_the_wheel_in_the_task_file(shipped_data, tmp_path) -> None:
    from armocap.ocp.steps import load_trial_data

    data = shipped_data(contact=True)
    assert data.contact_marker == "hand" and shipped_data().contact is None
    src = Path(data.source).parent
    (tmp_path / "task.json").write_text('{"task": null}')
    with pytest.raises(DataError, match="has no circle"):
        load_trial_data(
            src / "model.json", src / "markers_clean.tsv", src / "ik.tsv", "steering", fit_filled=False,
            task_path=tmp_path / "task.json", contact=True,
        )  # fmt: skip


@pytest.mark.parametrize("seed", [1, 2])
def test_a_hand_on_a_known_circle_is_recovered_to_the_noise(tmp_path, seed) -> None:
    from armocap.preprocess.cleaning import clean_trial
    from armocap.preprocess.task import Circle, fit_circle, task_record
    from armocap.synth import SynthParams, generate, write_trial

    noise = 0.0005
    write_trial(
        generate(SynthParams(sta_hand=0.0, noise_sd=noise, seed=seed)), tmp_path / "t.csv", tmp_path / "t.tsv"
    )
    truth = pd.read_csv(tmp_path / "t.tsv", sep="\t")[["hand_x", "hand_y", "hand_z"]].to_numpy()[20:70]
    exact = fit_circle(truth, max_residual=0.005, min_arc_deg=20.0)
    assert exact.rms_residual < 1e-7  # the truth's hand moves exactly on its circle
    cfg = load_config(ROOT / "config" / "config.yaml")
    trial = TrialConfig.from_dict(
        "steering", {**cfg["trials"]["steering"], "file": str(tmp_path / "t.csv")}, ROOT
    )
    clean, _ = clean_trial(trial, CleaningSettings.from_dict(cfg["cleaning"]))
    c = Circle.from_dict(task_record(trial, clean)["circle"])
    assert np.linalg.norm(c.centre - exact.centre) < 2 * noise
    assert abs(c.radius - exact.radius) < noise
    assert np.degrees(np.arccos(min(1.0, abs(float(c.axis @ exact.axis))))) < 0.5
    assert 0.3 * noise < c.rms_residual < 2 * noise  # the fit's residual is the noise
