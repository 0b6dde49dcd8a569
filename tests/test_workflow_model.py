"""End-to-end: inverse kinematics and the mechanics checks through Snakemake on a scratch copy."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from armocap.mechanics.dnsm import build_mechanics
from armocap.model.arm import N_Q, ArmModel
from armocap.names import MODEL_MARKERS
from workflow_util import scratch_project, snakemake

pytestmark = pytest.mark.slow

TARGETS = ("results/steering/ik.tsv", "results/steering/checks/mechanics.json")
Q_COLUMNS = [f"q{i}" for i in range(N_Q)]


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    project = scratch_project(tmp_path_factory.mktemp("armocap"))
    run = snakemake(project, "-j2", *TARGETS)
    assert run.returncode == 0, run.stderr[-3000:]
    return project


@pytest.fixture(scope="module")
def ik(project) -> pd.DataFrame:
    return pd.read_csv(project / "results/steering/ik.tsv", sep="\t")


@pytest.fixture(scope="module")
def model(project) -> ArmModel:
    return ArmModel.from_json(project / "results/steering/model.json")


@pytest.fixture(scope="module")
def clean(project) -> pd.DataFrame:
    return pd.read_csv(project / "results/steering/markers_clean.tsv", sep="\t")


def test_ik_table_has_the_contract_columns_and_one_row_per_frame(ik, clean) -> None:
    assert list(ik.columns) == [
        "t",
        *Q_COLUMNS,
        *(f"{m}_res" for m in MODEL_MARKERS),
        "converged",
        "iterations",
    ]
    assert len(ik) == 50
    np.testing.assert_array_equal(ik["t"].to_numpy(), clean["t"].to_numpy())  # the recording's clock


def test_ik_fits_every_marker_and_converges(ik) -> None:
    # The shipped trial's markers slide on the skin by a few mm (soft-tissue artefacts, Table 1)
    # plus noise; a pose that missed a marker by 2 cm on average would be a wrong fit.
    for m in MODEL_MARKERS:
        rms = np.sqrt(np.nanmean(ik[f"{m}_res"].to_numpy() ** 2))
        assert rms < 0.020, (m, rms)
    assert ik["converged"].eq(1).all()


def test_every_ik_pose_is_admissible(ik, model) -> None:
    mech = build_mechanics(model, 0.01)
    q = ik[Q_COLUMNS].to_numpy()
    g = np.asarray(mech.constraints.map(len(q))(q.T, np.tile(mech.shoulder_point[:, None], (1, len(q)))))
    assert np.abs(g).max() < 1e-12  # F_d keeps g = 0; the table stores round-trip digits


def test_model_reproduces_frame_zero(ik, model, clean) -> None:
    # the model's markers were placed at frame 0's positions, so at q0 they coincide
    measured = np.stack(
        [clean.loc[0, [f"{m}_{a}" for a in "xyz"]].to_numpy(dtype=float) for m in MODEL_MARKERS]
    )
    at_q0 = (model.marker_matrix(MODEL_MARKERS) @ model.q0).reshape(-1, 3)
    np.testing.assert_allclose(at_q0, measured, rtol=0, atol=1e-9)
    # ... and the IK, started at q0, stays there: frame 0's residuals vanish
    res0 = ik.loc[0, [f"{m}_res" for m in MODEL_MARKERS]].to_numpy(dtype=float)
    assert np.all(res0 < 1e-6), res0


def test_mechanics_checks_meet_the_tolerances(project) -> None:
    s = json.loads((project / "results/steering/checks/mechanics.json").read_text())
    assert s["angular_momentum_drift_free"] < 1e-10  # round-off, about 2e-11 after 1000 steps
    assert s["max_constraint_violation"] < 1e-12  # round-off, about 1e-14
    assert s["observed_order"] == pytest.approx(2.0, abs=0.15)
    assert s["max_del_residual"] < 1e-10  # Newton tolerance 1e-13 plus round-off
    assert s["seed"] == 0 and s["h"] == 0.01 and s["gravity_h"] == 0.005
    assert s["study_h"] == pytest.approx([0.01 / 2**i for i in range(5)])
    assert {"python", "casadi", "numpy"} <= set(s["versions"])


def test_checks_tables_and_figures_exist(project) -> None:
    checks = project / "results/steering/checks"
    series = pd.read_csv(checks / "energy_momentum.tsv", sep="\t")
    assert list(series["case"].unique()) == ["no_gravity", "gravity"]
    assert (series["case"] == "no_gravity").sum() == 1000 and (series["case"] == "gravity").sum() == 2000
    free = pd.read_csv(checks / "free_motion.tsv", sep="\t")
    assert list(free.columns) == ["t", *Q_COLUMNS] and len(free) == 1001
    assert list(pd.read_csv(checks / "convergence.tsv", sep="\t").columns) == ["h", "steps", "error"]
    summary = pd.read_csv(checks / "model_summary.tsv", sep="\t")
    assert list(summary["body"]) == ["upper_arm", "forearm", "hand"]
    for name in ("energy", "momentum", "constraints", "convergence"):
        for ext in ("png", "svg"):
            assert (checks / f"{name}.{ext}").stat().st_size > 1000, (name, ext)


def test_second_run_does_nothing(project) -> None:
    again = snakemake(project, "-j2", *TARGETS)
    assert again.returncode == 0 and "Nothing to be done" in again.stdout + again.stderr
