"""Marker sets as labs use them: everything downstream of markers_clean.tsv and model.json works for
any set of markers (names, number, order, weights), and the paper's six keep their results.

The sets are the shipped trial's six markers (cleaned and personalised by the library), without
``el_tip`` (five) and with one more marker on the forearm, of weight 0.5 (seven).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from armocap.config import CleaningSettings, TrialConfig, load_config, merged_cleaning
from armocap.errors import DataError
from armocap.files import write_columns_atomic
from armocap.io.tables import (
    CLEAN_COLUMNS,
    clean_columns,
    clean_marker_names,
    filled_mask,
    marker_array,
    measured_marker_array,
    read_clean,
    read_clean_columns,
    residual_marker_names,
)
from armocap.mechanics.dnsm import build_mechanics
from armocap.mechanics.ik import solve_ik
from armocap.mechanics.tables import ik_table, reorder_markers, residual_rms, time_step
from armocap.model.arm import ArmModel, MarkerSite, point_matrix
from armocap.model.personalise import personalise
from armocap.names import MODEL_MARKERS
from armocap.ocp import steps
from armocap.ocp.guess import included_nodes
from armocap.ocp.problem import Layout, build_problem, marker_residual_norms
from armocap.ocp.solver import fit_weights, measurement_weights
from armocap.plots.animation import hand_point, stick_points
from armocap.preprocess.cleaning import clean_trial
from settings_util import ocp_settings, solver_settings

ROOT = Path(__file__).resolve().parents[1]
EXTRA = "fa_mid"
"""The seven-marker set's extra marker: a point on the forearm, between the elbow tip and the
styloids, placed after ``wr_pi``."""
EXTRA_WEIGHT = 0.5
NOISE = 0.001
"""m, the extra marker's measurement noise (per coordinate, standard deviation)."""


# ---------------------------------------------------------------------------------------------
# the sets
# ---------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class MarkerSet:
    """One trial's two contracts: the clean table (its columns in order) and the model."""

    clean: pd.DataFrame
    model: ArmModel

    @property
    def names(self) -> tuple[str, ...]:
        return self.model.marker_names


@pytest.fixture(scope="module")
def six() -> MarkerSet:
    """The shipped trial as the rules clean and personalise it (the paper's six markers)."""
    cfg = load_config(ROOT / "config" / "config.yaml")
    entry = cfg["trials"]["steering"]
    trial = TrialConfig.from_dict("steering", entry, ROOT)
    clean, _ = clean_trial(trial, CleaningSettings.from_dict(merged_cleaning(cfg["cleaning"], entry)))
    return MarkerSet(clean, personalise(clean, trial))


@pytest.fixture(scope="module")
def fit_filled() -> bool:
    cfg = load_config(ROOT / "config" / "config.yaml")
    return bool(merged_cleaning(cfg["cleaning"], cfg["trials"]["steering"])["fit_filled"])


def without(base: MarkerSet, marker: str) -> MarkerSet:
    """``base`` without ``marker``: its columns dropped, its site removed."""
    clean = base.clean.drop(columns=[*(f"{marker}_{a}" for a in "xyz"), f"{marker}_filled"])
    sites = {n: s for n, s in base.model.markers.items() if n != marker}
    return MarkerSet(clean, dataclasses.replace(base.model, markers=sites))


def with_extra(base: MarkerSet, weight: float, after: str = "wr_pi", seed: int = 11) -> MarkerSet:
    """``base`` with :data:`EXTRA` on the forearm after ``after``: measured where the IK poses of
    ``base`` put that point, plus noise; both contracts list it in the same place."""
    model = base.model
    local = 0.5 * (model.markers["el_tip"].local + model.markers["wr_th"].local) + np.array(
        [0.012, -0.008, 0.0]
    )
    mech = build_mechanics(model, time_step(base.clean["t"]))
    ik = solve_ik(mech, marker_array(base.clean, mech.marker_names), q_start=model.q0)
    rng = np.random.default_rng(seed)
    world = ik.q @ point_matrix(1, local).T + rng.normal(0.0, NOISE, (len(ik.q), 3))
    names = list(base.names)
    names.insert(names.index(after) + 1, EXTRA)
    columns = {c: base.clean[c].to_numpy() for c in base.clean.columns}
    columns |= {f"{EXTRA}_{a}": world[:, i] for i, a in enumerate("xyz")}
    columns[f"{EXTRA}_filled"] = np.zeros(len(world))
    clean = pd.DataFrame({c: columns[c] for c in clean_columns(names)})
    site = MarkerSite(body=1, local=local, weight=weight)
    sites = {n: model.markers[n] if n != EXTRA else site for n in names}
    return MarkerSet(clean, dataclasses.replace(model, markers=sites))


@pytest.fixture(scope="module")
def five(six) -> MarkerSet:
    return without(six, "el_tip")


@pytest.fixture(scope="module")
def seven(six) -> MarkerSet:
    return with_extra(six, EXTRA_WEIGHT)


def write_trial(ms: MarkerSet, work: Path, fit_filled: bool) -> dict[str, Path]:
    """The three files the solves read, as the rules write them (rule ik's flow for ik.tsv)."""
    work.mkdir(parents=True, exist_ok=True)
    paths = {k: work / k for k in ("model.json", "markers_clean.tsv", "ik.tsv")}
    ms.model.to_json(paths["model.json"])
    write_columns_atomic(paths["markers_clean.tsv"], {c: ms.clean[c].to_numpy() for c in ms.clean.columns})
    mech = build_mechanics(ms.model, time_step(ms.clean["t"]))
    markers = measured_marker_array(ms.clean, fit_filled=fit_filled, names=mech.marker_names)
    ik = solve_ik(mech, markers, q_start=ms.model.q0)
    write_columns_atomic(paths["ik.tsv"], dict(ik_table(ms.clean["t"], ik, mech.marker_names)))
    return paths


def load(paths: dict[str, Path], fit_filled: bool) -> steps.TrialData:
    return steps.load_trial_data(
        paths["model.json"], paths["markers_clean.tsv"], paths["ik.tsv"], "steering", fit_filled=fit_filled
    )


def hand_sum(data: steps.TrialData, q: np.ndarray, nodes: np.ndarray) -> float:
    """S = sum_k sum_j w_j ||C_j q_k - mbar_kj||^2 over the included, measured samples, by hand."""
    c = data.model.marker_matrix()
    total = 0.0
    for k in nodes:
        for j, name in enumerate(data.model.marker_names):
            target = data.mbar[k, j]
            if np.all(np.isfinite(target)):
                d = c[3 * j : 3 * j + 3] @ q[k] - target
                total += data.model.markers[name].weight * float(d @ d)
    return total


# ---------------------------------------------------------------------------------------------
# the two contracts
# ---------------------------------------------------------------------------------------------


def test_the_clean_table_names_its_markers_by_its_filled_columns(six, five, seven, tmp_path) -> None:
    assert clean_columns(MODEL_MARKERS) == CLEAN_COLUMNS
    assert tuple(six.clean.columns) == CLEAN_COLUMNS
    assert clean_marker_names(six.clean) == MODEL_MARKERS
    assert clean_marker_names(five.clean) == ("el_in", "el_out", "wr_th", "wr_pi", "hand")
    assert clean_marker_names(list(seven.clean.columns)) == seven.names
    assert seven.names == ("el_in", "el_out", "el_tip", "wr_th", "wr_pi", EXTRA, "hand")
    assert marker_array(seven.clean).shape == (len(seven.clean), 7, 3)
    assert filled_mask(five.clean).shape == (len(five.clean), 5)
    # the table's own order, or any order asked by name
    picked = marker_array(seven.clean, ["hand", EXTRA])
    np.testing.assert_array_equal(picked[:, 1], seven.clean[[f"{EXTRA}_{a}" for a in "xyz"]].to_numpy())
    np.testing.assert_array_equal(
        reorder_markers(marker_array(seven.clean), ["hand", EXTRA], from_names=seven.names), picked
    )
    with pytest.raises(DataError, match="el_tip") as err:
        marker_array(five.clean, MODEL_MARKERS)
    assert err.value.field == "el_tip_x"
    # a table whose x/y/z columns do not match its _filled columns: a DataError naming the column
    path = tmp_path / "markers_clean.tsv"
    five.clean.drop(columns=["wr_th_y"]).to_csv(path, sep="\t", index=False)
    for reader in (read_clean, read_clean_columns):
        with pytest.raises(DataError, match="wr_th_y") as err:
            reader(str(path))
        assert err.value.field == "wr_th_y" and err.value.file == str(path)
    five.clean.drop(columns=[c for c in five.clean.columns if c.endswith("_filled")]).to_csv(
        path, sep="\t", index=False
    )
    with pytest.raises(DataError, match="_filled"):
        read_clean(str(path))


def test_model_json_writes_a_weight_only_when_it_is_not_one(six, seven, tmp_path) -> None:
    d = six.model.to_dict()
    assert all(set(m) == {"body", "local"} for m in d["markers"].values())  # the paper's record
    np.testing.assert_array_equal(six.model.marker_weights, np.ones(6))
    d7 = seven.model.to_dict()
    assert list(d7["markers"]) == list(seven.names)
    assert d7["markers"][EXTRA]["weight"] == EXTRA_WEIGHT
    assert all("weight" not in m for n, m in d7["markers"].items() if n != EXTRA)
    seven.model.to_json(tmp_path / "model.json")
    back = ArmModel.from_json(tmp_path / "model.json")
    assert back.marker_names == seven.names
    np.testing.assert_array_equal(back.marker_weights, [1, 1, 1, 1, 1, EXTRA_WEIGHT, 1])
    assert back.to_dict() == d7
    d7["markers"]["hand"]["weight"] = -1.0
    (tmp_path / "bad.json").write_text(json.dumps(d7))
    with pytest.raises(DataError, match=">= 0") as err:
        ArmModel.from_json(tmp_path / "bad.json")
    assert err.value.field == "markers.hand.weight"


def test_the_problem_layout_and_the_weights_follow_the_marker_count(seven) -> None:
    mech = build_mechanics(seven.model, 0.01)
    lay = build_problem(mech, 4, "min_torque").layout
    assert lay.n_markers == 7 and lay.n_p == 36 + (3 * 7 + 7) * 5 + 1
    assert Layout(4).n_markers == 6 and Layout(4).n_p == 36 + 24 * 5 + 1  # the paper's default
    mbar = np.zeros((5, 7, 3))
    mbar[2, 1] = np.nan
    w = fit_weights(mech, mbar, np.array([0, 2, 4]))
    expected = np.zeros((5, 7))
    expected[[0, 2, 4]] = [1, 1, 1, 1, 1, EXTRA_WEIGHT, 1]
    expected[2, 1] = 0.0
    np.testing.assert_array_equal(w, expected)
    np.testing.assert_array_equal(measurement_weights(mbar, np.array([0, 2, 4])), expected > 0)
    p = lay.pack_p(seven.model.q0, mbar, w, 1.0)
    assert p.size == lay.n_p and p[lay.n_p - 1] == 1.0
    with pytest.raises(ValueError, match="shape"):
        lay.pack_p(seven.model.q0, mbar[:, :6], w[:, :6], 1.0)


# ---------------------------------------------------------------------------------------------
# IK, the marker fit and the grid's solves on five and seven markers
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module", params=["five", "seven"])
def solved(request, tmp_path_factory, fit_filled) -> dict:
    """IK, the marker fit and min_torque_change (linear) at n = 1 and 4, through the steps."""
    ms: MarkerSet = request.getfixturevalue(request.param)
    paths = write_trial(ms, tmp_path_factory.mktemp(request.param), fit_filled)
    data = load(paths, fit_filled)
    settings, solver = ocp_settings(), solver_settings()
    fit_table, fit_stats, fit = steps.marker_fit_step(
        data, settings=settings, solver=solver, trial="steering"
    )
    grid = {}
    for rate in (1, 4):
        grid[rate] = steps.solve_step(
            data,
            np.asarray(fit_stats["residual_per_node"]),
            objective="min_torque_change",
            init="linear",
            rate=rate,
            settings=settings,
            solver=solver,
            trial="steering",
        )
    return {"set": ms, "paths": paths, "data": data, "fit": (fit_table, fit_stats, fit), "grid": grid}


def test_ik_table_lists_the_sets_markers(solved) -> None:
    ms: MarkerSet = solved["set"]
    ik = pd.read_csv(solved["paths"]["ik.tsv"], sep="\t")
    assert residual_marker_names(ik) == ms.names
    assert len(ik) == len(ms.clean)
    rms = residual_rms(ik)
    assert tuple(rms["marker"]) == ms.names and (rms["rms_m"] < 0.02).all()


def test_solves_of_any_set_succeed_with_the_sets_columns(solved) -> None:
    ms: MarkerSet = solved["set"]
    data: steps.TrialData = solved["data"]
    m, n1 = len(ms.names), len(ms.clean)
    assert data.mbar.shape == (n1, m, 3) and data.filled.shape == (n1, m)
    np.testing.assert_array_equal(data.mech.marker_weights, ms.model.marker_weights)
    fit_table, fit_stats, fit = solved["fit"]
    results = [("marker_fit", fit_table, fit_stats, fit)]
    results += [(f"n{r}", *solved["grid"][r]) for r in (1, 4)]
    for name, table, stats, result in results:
        assert result.status == "success", (name, result.return_status)  # the re-check passed
        assert stats["max_constraint_violation"] <= ocp_settings().check_tolerance
        assert residual_marker_names(table) == ms.names, name
        assert [c for c in table if c.endswith("_res")] == [f"{x}_res" for x in ms.names]
        assert all(f"{x}_{a}" in table for x in ms.names for a in "xyz")
        assert not any(f"{x}_res" in table for x in set(MODEL_MARKERS) - set(ms.names))
        res = marker_residual_norms(data.mech, result.q, data.mbar)
        assert res.shape == (n1, m)
        np.testing.assert_array_equal(np.column_stack([table[f"{x}_res"] for x in ms.names]), res)
        nodes = result.included_nodes
        assert stats["n_measured_samples"] == int(np.isfinite(data.mbar[nodes]).all(axis=2).sum())
        if name != "marker_fit":
            assert result.marker_residual_sum <= result.epsilon * (1 + 1e-6)  # eq. 5
    # the fit's residual per node is the weighted S per node, so epsilon is (1 + delta) S
    assert sum(fit_stats["residual_per_node"]) == pytest.approx(fit.marker_residual_sum, rel=1e-12)


def test_eq5_and_the_marker_fit_use_the_weighted_residual_sum(solved) -> None:
    """S = sum_k sum_j w_j ||C_j q_k - mbar_kj||^2, in the re-check and inside the NLP."""
    data: steps.TrialData = solved["data"]
    _, _, fit = solved["fit"]
    s = hand_sum(data, fit.q, fit.included_nodes)
    assert fit.marker_residual_sum == pytest.approx(s, rel=1e-12)
    assert fit.objective == pytest.approx(s, rel=1e-12)  # the NLP's own objective: S
    for rate in (1, 4):
        _, stats, r = solved["grid"][rate]
        s = hand_sum(data, r.q, included_nodes(data.n_steps, rate))
        assert r.marker_residual_sum == pytest.approx(s, rel=1e-12)
        assert stats["eq5_margin"] == pytest.approx(1.0 - s / r.epsilon, rel=1e-9, abs=1e-12)


# ---------------------------------------------------------------------------------------------
# a weight of 0 leaves a marker out; the table's order is not the model's
# ---------------------------------------------------------------------------------------------


def test_a_weight_of_zero_removes_the_marker_from_the_fits(six, tmp_path, fit_filled) -> None:
    zero = with_extra(six, 0.0, after="hand")
    runs = {}
    for name, ms in (("six", six), ("zero", zero)):
        data = load(write_trial(ms, tmp_path / name, fit_filled), fit_filled)
        settings, solver = ocp_settings(), solver_settings()
        _, fit_stats, fit = steps.marker_fit_step(data, settings=settings, solver=solver, trial="steering")
        _, stats, solve = steps.solve_step(
            data,
            np.asarray(fit_stats["residual_per_node"]),
            objective="min_torque_change",
            init="linear",
            rate=4,
            settings=settings,
            solver=solver,
            trial="steering",
        )
        runs[name] = (data, fit_stats, fit, stats, solve)
    d6, s6, fit6, st6, sol6 = runs["six"]
    d0, s0, fit0, st0, sol0 = runs["zero"]
    assert fit0.status == sol0.status == "success"
    # the same IK, epsilon and counts: the extra marker's samples do not enter
    np.testing.assert_allclose(d0.ik_q, d6.ik_q, rtol=0, atol=1e-9)
    assert s0["epsilon"] == pytest.approx(s6["epsilon"], rel=1e-6)
    assert s0["n_measured_samples"] == s6["n_measured_samples"]
    assert st0["n_measured_samples"] == st6["n_measured_samples"]
    # the same solutions, to solver tolerance, on the joint centres (m)
    for a, b in ((fit0, fit6), (sol0, sol6)):
        jc = d6.model.joint_centre_matrix()
        assert np.abs(a.q @ jc.T - b.q @ jc.T).max() < 1e-6
    # the extra marker's residual is reported, free (its noise and more)
    res = marker_residual_norms(d0.mech, fit0.q, d0.mbar)[:, -1]
    assert np.isfinite(res).all() and res.mean() > 0.5 * NOISE


def test_the_table_may_list_the_markers_in_another_order(five, tmp_path, fit_filled) -> None:
    shuffled = list(reversed(five.names))
    table = pd.DataFrame({c: five.clean[c] for c in clean_columns(shuffled)})
    ordered = load(write_trial(five, tmp_path / "ordered", fit_filled), fit_filled)
    paths = write_trial(dataclasses.replace(five, clean=table), tmp_path / "shuffled", fit_filled)
    data = load(paths, fit_filled)
    np.testing.assert_array_equal(data.mbar, ordered.mbar)  # the model's order, by name
    np.testing.assert_array_equal(data.filled, ordered.filled)
    np.testing.assert_array_equal(data.ik_q, ordered.ik_q)
    model = dataclasses.replace(
        five.model, markers={**five.model.markers, "el_tip": MarkerSite(1, np.zeros(3))}
    )
    model.to_json(paths["model.json"])
    with pytest.raises(DataError, match="el_tip") as err:
        load(paths, fit_filled)
    assert err.value.file == str(paths["markers_clean.tsv"]) and err.value.field == "el_tip_x"


# ---------------------------------------------------------------------------------------------
# the figures' marker handling
# ---------------------------------------------------------------------------------------------


def test_the_stick_figure_ends_at_the_hand_bodys_first_marker(six, seven) -> None:
    assert hand_point(six.model, six.names) == "hand"
    renamed = {("palm" if n == "hand" else n): s for n, s in seven.model.markers.items()}
    model = dataclasses.replace(seven.model, markers=renamed)
    assert hand_point(model, model.marker_names) == "palm"
    no_hand = dataclasses.replace(
        six.model, markers={n: s for n, s in six.model.markers.items() if n != "hand"}
    )
    assert hand_point(no_hand, no_hand.marker_names) is None
    q = np.tile(six.model.q0, (3, 1))
    table = pd.DataFrame(q, columns=[f"q{i}" for i in range(36)])
    for j, p in six.model.joint_centres(six.model.q0).items():
        for a, v in zip("xyz", p):
            table[f"{j}_{a}"] = v
    sticks, markers = stick_points(table, model=model)
    assert markers.shape == (3, 7, 3) and sticks.shape == (3, 4, 3)
    np.testing.assert_allclose(sticks[:, 3], markers[:, model.marker_names.index("palm")])
    sticks, markers = stick_points(table, model=no_hand)
    assert markers.shape == (3, 5, 3) and np.isnan(sticks[:, 3]).all()


def test_fig3_draws_the_markers_each_table_has(seven) -> None:
    import matplotlib.pyplot as plt

    from armocap.plots.paper import plot_marker_residuals

    t = 0.2 + 0.01 * np.arange(20)
    tables = {
        name: pd.DataFrame(
            {"t": t, **{f"{m}_res": np.full(20, 1e-3 * (j + 1)) for j, m in enumerate(seven.names)}}
        )
        for name in ("marker_fit", "min_torque")
    }
    fig = plot_marker_residuals(tables)
    try:
        assert [x.get_text() for leg in fig.legends for x in leg.get_texts()] == list(seven.names)
        assert [line.get_label() for line in fig.axes[0].get_lines()] == list(seven.names)
    finally:
        plt.close(fig)
    with pytest.raises(DataError, match="_res"):
        plot_marker_residuals({"marker_fit": pd.DataFrame({"t": t})})


def test_the_findings_use_the_trials_markers_and_the_papers_six_for_the_paper() -> None:
    from armocap.analysis.findings import paper_findings
    from test_findings import MARKER_FIT_STATS, errors_table

    def table(markers, elbow_mm, other_mm):
        ramp = np.linspace(1.0, 5.0, 50)
        cols = {f"{m}_res": 1e-3 * (elbow_mm if m.startswith("el_") else other_mm) * ramp for m in markers}
        return pd.DataFrame({"t": 0.2 + 0.01 * np.arange(50), **cols})

    five = ("el_in", "el_out", "wr_th", "wr_pi", "hand")
    got = paper_findings(errors_table(), MARKER_FIT_STATS, residuals={"marker_fit": table(five, 6.0, 2.0)})
    eps, fig3 = got.iloc[0], got[got["claim"].str.startswith("Fig. 3")].iloc[0]
    s, nodes = MARKER_FIT_STATS["marker_residual_sum"], MARKER_FIT_STATS["n_steps"] + 1
    assert f"{1000 * np.sqrt(s / (5 * nodes)):.1f} mm RMS residual" in eps["this_run"]  # the trial's five
    assert f"{1000 * np.sqrt(0.0218 / (6 * 50)):.1f} mm RMS" in eps["paper"]  # the paper's six
    assert fig3["verdict"] == "agree" and "el_in" in fig3["this_run"] and "el_tip" not in fig3["this_run"]
    lab = ("LELB", "MELB", "RSTY", "USTY", "MCP2")  # a lab's names: none of the paper's elbow markers
    got = paper_findings(errors_table(), MARKER_FIT_STATS, residuals={"marker_fit": table(lab, 6.0, 2.0)})
    fig3 = got[got["claim"].str.startswith("Fig. 3")].iloc[0]
    assert fig3["verdict"] == "no verdict" and "elbow markers" in fig3["this_run"]


def test_metrics_and_the_animation_take_the_sets_markers(solved, tmp_path) -> None:
    from armocap.analysis.metrics import baseline_table, grid_metrics
    from armocap.plots.animation import count_frames, make_animation

    ms: MarkerSet = solved["set"]
    data: steps.TrialData = solved["data"]
    solves = {
        ("min_torque_change", "linear", r): (pd.DataFrame(table), stats)
        for r, (table, stats, _) in solved["grid"].items()
    }
    base = baseline_table(data.mech, data.model.q0, data.ik_q, data.times, data.mbar, [1, 4])
    assert residual_marker_names(base) == ms.names
    markers = residual_marker_names(solves[("min_torque_change", "linear", 1)][0])  # as rule metrics
    errors, _ = grid_metrics(
        "steering",
        solves,
        base,
        markers=markers,
        rates=[1, 4],
        filled=filled_mask(read_clean_columns(str(solved["paths"]["markers_clean.tsv"])), markers),
    )
    assert (errors["status"] == "success").all()
    assert np.isfinite(errors.loc[errors["rate_n"] == 4, "heldout_residual_rms"]).all()
    # the animation draws the model's markers (ten nodes, for speed)
    keep = 10
    files = {}
    for name, table in (
        ("full", solves[("min_torque_change", "linear", 1)][0]),
        ("low", solves[("min_torque_change", "linear", 4)][0]),
        ("baseline", base.groupby("rate_n").head(keep)),
        ("clean", ms.clean),
    ):
        files[name] = tmp_path / f"{name}.tsv"
        (table if name in ("baseline", "clean") else table.head(keep)).to_csv(
            files[name], sep="\t", index=False
        )
    out = tmp_path / "animation.html"
    n = make_animation(
        full_path=files["full"],
        low_path=files["low"],
        baseline_path=files["baseline"],
        clean_path=files["clean"],
        model_path=solved["paths"]["model.json"],
        rate=4,
        out=out,
        trial="steering",
    )
    assert n == keep and count_frames(out) == keep
