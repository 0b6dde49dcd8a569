"""Windowed horizons (docs/method.md#windowed-horizons): the split, the phase of the included
nodes, the stitch of a known answer, and windowed fits and solves of the shipped trial."""

from __future__ import annotations

import itertools
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from armocap.config import load_config, validate_config
from armocap.errors import ConfigError, DataError
from armocap.names import JOINT_NAMES
from armocap.ocp.guess import included_nodes, initial_guess
from armocap.ocp.horizon import (
    HorizonSettings,
    Window,
    check_windows,
    cut_nodes,
    cut_report,
    horizons_record,
    read_windows,
    split_windows,
    stitch,
)
from armocap.ocp.solver import OCPSettings, SolverSettings
from armocap.ocp.steps import marker_fit_step, solve_step
from armocap.ocp.windowed import (
    WindowPart,
    read_window_part,
    stitch_marker_fit,
    stitch_solve,
    window_data,
    window_outputs,
)
from trial_util import write_shipped_inputs

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "config" / "schema.yaml"
SHORT = HorizonSettings(max_nodes=30, overlap=10)  # two windows over the shipped trial's 50 nodes


# ---------------------------------------------------------------------------------------------
# the split
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("max_nodes", [20, 31, 64, 200])
@pytest.mark.parametrize("overlap", [2, 5, 10])
def test_windows_tile_the_nodes_within_max_nodes_and_overlap_enough(max_nodes, overlap) -> None:
    settings = HorizonSettings(max_nodes, overlap)
    for n_steps in [2, 19, 20, 49, 199, 200, 499, 998, 999]:
        windows = split_windows(n_steps, settings)
        check_windows(windows, n_steps, trial="t", file="f")  # every node kept once, in order
        assert windows[0].start == 0 and windows[-1].end == n_steps
        if n_steps + 1 <= max_nodes:
            assert windows == [Window(0, 0, n_steps, 0, n_steps + 1)]
            continue
        lengths = {w.end - w.start + 1 for w in windows}
        assert len(lengths) == 1 and lengths.pop() <= max_nodes  # one length, within the bound
        for a, b in itertools.pairwise(windows):
            assert a.end - b.start + 1 >= overlap  # neighbours share at least the overlap
            c = b.keep_start  # the cut in the middle of the overlap: half of it on each side
            assert c - b.start >= overlap // 2 and a.end - (c - 1) >= overlap // 2
        # the fewest windows: one fewer of that length could not overlap enough
        count = len(windows)
        assert (count - 1) * max_nodes - (count - 2) * overlap < n_steps + 1


def test_no_horizon_and_a_short_window_keep_one_horizon() -> None:
    assert split_windows(999, HorizonSettings()) == [Window(0, 0, 999, 0, 1000)]
    assert split_windows(49, HorizonSettings(50, 10)) == [Window(0, 0, 49, 0, 50)]
    assert len(split_windows(50, HorizonSettings(50, 10))) == 2


def test_included_nodes_keep_the_trials_phase_in_every_window() -> None:
    for rate in [1, 2, 3, 7, 13]:
        for offset in [0, 1, 5, 12, 25, 170]:
            local = included_nodes(40, rate, offset)
            assert np.array_equal(local + offset, [k for k in range(offset, offset + 41) if k % rate == 0])
        assert np.array_equal(included_nodes(40, rate, 0), included_nodes(40, rate))


def test_a_bad_horizon_is_a_config_error_naming_the_field() -> None:
    from armocap.config import load_yaml

    cfg = load_yaml(ROOT / "config" / "config.yaml")
    cfg.setdefault("ocp", {})["horizon"] = {"max_nodes": 40, "overlap": 30}
    with pytest.raises(ConfigError, match=r"ocp\.horizon\.overlap") as err:
        validate_config(cfg, SCHEMA)
    assert "more than half of max_nodes 40" in str(err.value)
    cfg["ocp"]["horizon"] = {"max_nodes": 10, "overlap": 2}
    with pytest.raises(ConfigError, match=r"ocp\.horizon\.max_nodes"):
        validate_config(cfg, SCHEMA)
    cfg["ocp"]["horizon"] = {"max_nodes": 200}
    with pytest.raises(ConfigError, match="overlap"):
        validate_config(cfg, SCHEMA)
    cfg["ocp"]["horizon"] = {"max_nodes": 26, "overlap": 4}  # the default rates reach n = 13
    with pytest.raises(ConfigError, match=r"ocp\.horizon\.max_nodes") as err:
        validate_config(cfg, SCHEMA)
    assert "largest rate n = 13" in str(err.value) and "at least 28 nodes" in str(err.value)
    cfg["grid"] = {**cfg.get("grid", {}), "rates": [1, 2, 3]}
    assert validate_config(cfg, SCHEMA)["ocp"]["horizon"] == {"max_nodes": 26, "overlap": 4}
    cfg["ocp"]["horizon"] = {"max_nodes": 200, "overlap": 40}
    assert validate_config(cfg, SCHEMA)["ocp"]["horizon"] == {"max_nodes": 200, "overlap": 40}


def test_stale_horizons_are_a_data_error(tmp_path) -> None:
    windows = split_windows(49, SHORT)
    path = tmp_path / "horizons.json"
    path.write_text(json.dumps(horizons_record(49, SHORT, np.arange(50) * 0.01)))
    assert read_windows(path, trial="t") == windows
    with pytest.raises(DataError, match="do not tile this trial's 61 nodes"):
        check_windows(read_windows(path, trial="t"), 60, trial="t", file=str(path))
    path.write_text("{}")
    with pytest.raises(DataError, match="cannot read the trial's horizons"):
        read_windows(path, trial="t")


# ---------------------------------------------------------------------------------------------
# the shipped trial, one horizon and windowed
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def shipped(tmp_path_factory):
    """The shipped trial's data, settings, and its single-horizon marker fit and two solves."""
    from armocap.ocp.steps import load_trial_data

    cfg = load_config(ROOT / "config" / "config.yaml")
    d = write_shipped_inputs(tmp_path_factory.mktemp("horizon"))
    data = load_trial_data(
        d / "model.json", d / "markers_clean.tsv", d / "ik.tsv", "steering", fit_filled=False
    )
    settings = OCPSettings.from_dict(cfg["ocp"])
    solver = SolverSettings.from_dict(cfg["solver"])
    fit_table, fit_stats, fit = marker_fit_step(data, settings=settings, solver=solver, trial="steering")
    solves = {}
    for rate in (1, 3):
        solves[rate] = solve_step(
            data, np.asarray(fit_stats["residual_per_node"]), objective="min_torque_change", init="linear",
            rate=rate, settings=settings, solver=solver, trial="steering",
        )  # fmt: skip
    return {"data": data, "settings": settings, "solver": solver, "fit": (fit_table, fit_stats, fit),
            "solves": solves, "dir": d}  # fmt: skip


def windowed_parts(shipped, kind: str, rate: int = 1, horizon: HorizonSettings = SHORT):
    """Every window's fit (``kind`` marker_fit) or solve through the files, as the rules run them."""
    data, settings, solver = shipped["data"], shipped["settings"], shipped["solver"]
    from armocap.files import write_columns_atomic, write_json_atomic

    parts, fits = [], {}
    for w in split_windows(data.n_steps, horizon):
        wd = window_data(data, w)
        table, stats, result = marker_fit_step(wd, settings=settings, solver=solver, trial="steering")
        fits[w.index] = stats
        if kind != "marker_fit":
            table, stats, result = solve_step(
                wd, np.asarray(stats["residual_per_node"]), objective=kind, init="linear", rate=rate,
                settings=settings, solver=solver, trial="steering",
            )  # fmt: skip
        table, stats = window_outputs(table, stats, result, w, horizon)
        path = shipped["dir"] / f"{kind}_n{rate}_w{w.index}.tsv"
        write_columns_atomic(path, table)
        write_json_atomic(path.with_suffix(".json"), stats)
        stats = json.loads(path.with_suffix(".json").read_text())
        parts.append(read_window_part(path, stats, w, trial="steering"))
    return parts, fits


def joint_centres(table) -> np.ndarray:
    return np.stack(
        [np.column_stack([np.asarray(table[f"{j}_{a}"], dtype=float) for a in "xyz"]) for j in JOINT_NAMES],
        axis=1,
    )


def test_one_horizon_is_the_single_solve_itself(shipped) -> None:
    data = shipped["data"]
    (w,) = split_windows(data.n_steps, HorizonSettings(200, 40))
    assert window_data(data, w) is data  # the same data, so the same NLP and the same numbers


def test_the_stitch_of_a_known_answer_is_that_answer_with_no_jump_at_any_cut(shipped) -> None:
    """A single horizon's answer cut into the windows it would be split into: the stitch gives it
    back bit for bit, and every cut reports no jump and eq. 2 satisfied across it."""
    data = shipped["data"]
    _, _, result = shipped["solves"][1]
    for horizon in (SHORT, HorizonSettings(20, 6), HorizonSettings(24, 12)):
        windows = split_windows(data.n_steps, horizon)
        assert len(windows) >= 2
        q_parts = [result.q[w.start : w.end + 1] for w in windows]
        tau_parts = [result.tau[w.start : w.end] for w in windows]
        q = stitch(windows, q_parts, data.n_steps + 1)
        tau = stitch(windows, tau_parts, data.n_steps)
        assert np.array_equal(q, result.q) and np.array_equal(tau, result.tau)
        cuts = cut_report(data.mech, windows, q_parts, tau_parts, q, tau, data.times)
        assert [c["node"] for c in cuts] == cut_nodes(windows)
        for c in cuts:
            assert c["joint_centre_jump_mm"] == 0.0 and c["torque_jump"] == 0.0
            assert c["eq2_residual"] <= 1e-8  # the solve's own eq. 2, checked to ocp.check_tolerance


def test_a_windowed_marker_fit_is_the_single_fit_within_a_hundredth_of_a_millimetre(shipped) -> None:
    """The marker fit couples the nodes only through the dynamics it obeys: a window's start,
    half an overlap away, moves the kept nodes by less than 0.01 mm on the shipped trial."""
    data, settings, solver = shipped["data"], shipped["settings"], shipped["solver"]
    parts, _ = windowed_parts(shipped, "marker_fit")
    assert [p.stats["start"] for p in parts] == ["rest", "free"]
    table, stats, _ = stitch_marker_fit(
        data, parts, settings=settings, solver=solver, horizon=SHORT, trial="steering"
    )
    single_table, single_stats, _ = shipped["fit"]
    assert stats["status"] == "success" and stats["start"] == "rest"
    diff = np.linalg.norm(joint_centres(table) - joint_centres(single_table), axis=2)
    assert diff.max() < 1e-5  # m
    assert stats["epsilon"] == pytest.approx(single_stats["epsilon"], rel=1e-3)
    assert len(stats["residual_per_node"]) == data.n_steps + 1
    assert stats["max_eq2_residual"] <= settings.check_tolerance  # eq. 2 inside every window
    assert [c["node"] for c in stats["cuts"]] == [25] and stats["horizon"]["n_windows"] == 2


@pytest.mark.parametrize("rate", [1, 3])
def test_a_windowed_solve_is_stitched_checked_and_reports_its_cuts(shipped, rate) -> None:
    data, settings, solver = shipped["data"], shipped["settings"], shipped["solver"]
    fit_parts, _ = windowed_parts(shipped, "marker_fit")
    _, fit_stats, _ = stitch_marker_fit(
        data, fit_parts, settings=settings, solver=solver, horizon=SHORT, trial="steering"
    )
    parts, _ = windowed_parts(shipped, "min_torque_change", rate)
    table, stats, result = stitch_solve(
        data, parts, np.asarray(fit_stats["residual_per_node"]), objective="min_torque_change", init="linear",
        rate=rate, settings=settings, solver=solver, horizon=SHORT, trial="steering",
    )  # fmt: skip
    assert stats["status"] == "success", stats["return_status"]
    assert stats["included_nodes"] == list(range(0, data.n_steps + 1, rate))  # the trial's phase
    # every window kept the trial's included nodes in its own eq. 5
    for p in parts:
        assert all(k % rate == 0 for k in p.stats["trial_included_nodes"])
        assert p.stats["eq5_margin"] >= -1e-6 and p.stats["status"] == "success"
    assert stats["max_g_violation"] <= 1e-12 and stats["max_eq2_residual"] <= settings.check_tolerance
    # the cut: the two windows' own poses at the cut node, as the report says
    (cut,) = stats["cuts"]
    a, b = parts
    c = cut["node"]
    jump = np.linalg.norm(
        ((a.q[c - a.window.start] - b.q[c - b.window.start]) @ data.mech.joint_centre_matrix.T).reshape(3, 3),
        axis=1,
    )
    assert cut["joint_centre_jump_mm"] == pytest.approx(1000 * jump.max(), rel=1e-12)
    assert cut["eq2_residual"] > settings.check_tolerance  # two answers meet: eq. 2 sees it
    # the objective over the stitched torques, and without the change across the cut
    tau = result.tau
    change = np.sum(((tau[1:] - tau[:-1]) / data.mech.h) ** 2, axis=1)
    assert stats["objective"] == pytest.approx(0.5 * data.mech.h * change.sum(), rel=1e-12)
    assert stats["objective_without_cuts"] == pytest.approx(
        0.5 * data.mech.h * (change.sum() - change[c - 1]), rel=1e-12
    )
    assert stats["iterations"] == sum(p.stats["iterations"] for p in parts)
    # the trajectory contract: the stitched nodes, rows from the window that keeps each
    assert np.array_equal(np.asarray(table["q0"]), result.q[:, 0])
    assert np.array_equal(result.q[:c], a.q[:c])
    assert np.array_equal(result.q[c:], b.q[c - b.window.start :])


def test_a_later_window_starts_free_from_its_ik_pose_and_its_own_phase(shipped) -> None:
    data = shipped["data"]
    w = split_windows(data.n_steps, SHORT)[1]
    wd = window_data(data, w)
    assert wd.start == "free" and wd.node_offset == w.start and wd.n_steps == w.end - w.start
    assert np.array_equal(wd.q0, data.ik_q[w.start]) and np.array_equal(
        wd.times, data.times[w.start : w.end + 1]
    )
    guess = initial_guess(wd.mech, wd.q0, wd.ik_q, 3, "linear", u_bound=0.25, node_offset=wd.node_offset)
    assert np.array_equal(guess.q[0], wd.q0)
    # the included nodes are the trial's: node 21 is the window's first multiple of 3
    assert np.array_equal(included_nodes(wd.n_steps, 3, wd.node_offset)[:2], [1, 4])


def test_a_later_windows_start_follows_the_markers_weights(shipped) -> None:
    """With other weights (a lever) the IK is solved again, and a later window's held start pose
    with it: a marker of weight 0 holds no start either. Window 0 keeps the personalised pose."""
    from armocap.ocp.steps import with_weights

    data = shipped["data"]
    first, later = split_windows(data.n_steps, SHORT)
    weights = data.mech.marker_weights.copy()
    weights[data.mech.marker_names.index("el_tip")] = 0.0
    wd = with_weights(window_data(data, later), weights)
    assert np.array_equal(wd.q0, wd.ik_q[0]) and not np.array_equal(wd.q0, data.ik_q[later.start])
    w0 = with_weights(window_data(data, first), weights)
    assert w0.start_pose is None and np.array_equal(w0.q0, data.model.q0)


def test_a_window_file_of_another_window_is_refused(shipped) -> None:
    parts, _ = windowed_parts(shipped, "marker_fit")
    w0, w1 = (p.window for p in parts)
    path = shipped["dir"] / "marker_fit_n1_w0.tsv"
    stats = json.loads(path.with_suffix(".json").read_text())
    with pytest.raises(DataError, match="is of window"):
        read_window_part(path, stats, w1, trial="steering")
    assert isinstance(read_window_part(path, stats, w0, trial="steering"), WindowPart)
    stats = {**stats, "window": replace(w0, end=w0.end + 1).to_dict()}
    with pytest.raises(DataError, match="window"):
        read_window_part(path, stats, w0, trial="steering")
