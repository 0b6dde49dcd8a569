"""The animation of the motion (armocap.plots.animation) and its rule."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from armocap.errors import DataError
from armocap.model.arm import ArmModel
from armocap.names import JOINT_NAMES, MODEL_MARKERS
from armocap.plots.animation import clip_polyline, count_frames, make_animation, vertical_view
from workflow_util import edit_config, scratch_project, snakemake

N_NODES = 7
RATE = 3
T0 = 0.2


def _pose_table(model: ArmModel, shift_mm: float, *, markers: bool = True) -> pd.DataFrame:
    """N_NODES poses: q0 translated along x by k * shift_mm, with joint centres (and markers)."""
    rows = []
    for k in range(N_NODES):
        q = model.q0.copy()
        for b in range(3):
            q[12 * b] += k * shift_mm / 1000.0
        row = {"t": T0 + 0.01 * k, **{f"q{i}": q[i] for i in range(36)}}
        for j, p in model.joint_centres(q).items():
            row.update({f"{j}_{a}": v for a, v in zip("xyz", p)})
        if markers:
            m = (model.marker_matrix(MODEL_MARKERS) @ q).reshape(-1, 3)
            row.update({f"{n}_{a}": v for n, p in zip(MODEL_MARKERS, m) for a, v in zip("xyz", p)})
        rows.append(row)
    return pd.DataFrame(rows)


@pytest.fixture
def files(arm_model: ArmModel, tmp_path: Path) -> dict[str, Path]:
    """Small result files of one trial, as the pipeline writes them."""
    out = {name: tmp_path / f"{name}.tsv" for name in ("full", "low", "baseline", "clean", "truth")}
    out["model"] = tmp_path / "model.json"
    arm_model.to_json(out["model"])
    _pose_table(arm_model, 5.0).to_csv(out["full"], sep="\t", index=False)
    _pose_table(arm_model, 5.5).to_csv(out["low"], sep="\t", index=False)
    base = [_pose_table(arm_model, s, markers=False).assign(rate_n=n) for n, s in ((1, 5.0), (RATE, 6.0))]
    pd.concat(base).to_csv(out["baseline"], sep="\t", index=False)
    measured = _pose_table(arm_model, 5.2)
    measured = measured[["t", *(f"{m}_{a}" for m in MODEL_MARKERS for a in "xyz")]]
    # the clean markers hold every frame of the window: one before and one after the nodes
    pad = measured.iloc[[0, -1]].assign(t=[T0 - 0.01, T0 + 0.01 * N_NODES])
    pd.concat([measured, pad]).sort_values("t").to_csv(out["clean"], sep="\t", index=False)
    truth = _pose_table(arm_model, 5.1)
    truth[["t", *(f"{j}_{a}" for j in JOINT_NAMES for a in "xyz"), "hand_x", "hand_y", "hand_z"]].to_csv(
        out["truth"], sep="\t", index=False
    )
    return out


def _make(files: dict[str, Path], out: Path, truth: bool = True) -> int:
    return make_animation(
        full_path=files["full"],
        low_path=files["low"],
        baseline_path=files["baseline"],
        clean_path=files["clean"],
        model_path=files["model"],
        truth_path=files["truth"] if truth else None,
        rate=RATE,
        out=out,
        trial="tiny",
    )


def test_gif_has_one_frame_per_node(files: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "figures" / "animation.gif"
    assert _make(files, out) == N_NODES
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames == N_NODES
    assert count_frames(out) == N_NODES


def test_html_player_has_one_frame_per_node_and_is_reproducible(
    files: dict[str, Path], tmp_path: Path
) -> None:
    first, second = tmp_path / "a" / "animation.html", tmp_path / "b" / "animation.html"
    assert _make(files, first, truth=False) == N_NODES
    _make(files, second, truth=False)
    text = first.read_text()
    assert text.startswith("<!DOCTYPE html>") and text.rstrip().endswith("</html>")
    assert count_frames(first) == N_NODES
    assert "data:image/jpeg;base64," in text and "_anim_imgarmocap_tiny" in text
    assert first.read_bytes() == second.read_bytes()  # no random element ids
    assert not list(first.parent.glob(".*"))  # no temporary file left


def test_a_missing_column_names_the_file_and_the_column(files: dict[str, Path], tmp_path: Path) -> None:
    pd.read_csv(files["low"], sep="\t").drop(columns=["wrist_y"]).to_csv(files["low"], sep="\t", index=False)
    out = tmp_path / "animation.gif"
    with pytest.raises(DataError) as err:
        _make(files, out)
    assert err.value.field == "wrist_y" and err.value.file == str(files["low"])
    assert str(files["low"]) in str(err.value) and "wrist_y" in str(err.value)
    assert not out.exists()


def test_a_baseline_without_markers_needs_q(files: dict[str, Path], tmp_path: Path) -> None:
    pd.read_csv(files["baseline"], sep="\t").drop(columns=["q17"]).to_csv(
        files["baseline"], sep="\t", index=False
    )
    with pytest.raises(DataError, match="q17") as err:
        _make(files, tmp_path / "animation.gif")
    assert err.value.file == str(files["baseline"])


def test_a_baseline_without_the_rate_is_an_error(files: dict[str, Path], tmp_path: Path) -> None:
    base = pd.read_csv(files["baseline"], sep="\t")
    base[base["rate_n"] == 1].to_csv(files["baseline"], sep="\t", index=False)
    with pytest.raises(DataError, match="rate_n = 3") as err:
        _make(files, tmp_path / "animation.gif")
    assert err.value.field == "rate_n"


def test_measured_markers_must_cover_the_nodes(files: dict[str, Path], tmp_path: Path) -> None:
    clean = pd.read_csv(files["clean"], sep="\t")
    clean.iloc[:4].to_csv(files["clean"], sep="\t", index=False)
    with pytest.raises(DataError) as err:
        _make(files, tmp_path / "animation.gif")
    assert err.value.field == "t" and err.value.file == str(files["clean"])


def test_unknown_format_is_an_error(files: dict[str, Path], tmp_path: Path) -> None:
    with pytest.raises(DataError, match="unknown animation format"):
        _make(files, tmp_path / "animation.mp4")


@pytest.mark.parametrize(
    ("gravity", "up"),
    [
        ((0.0, -9.81, 0.0), (0.0, 1.0, 0.0)),
        ((0.0, 0.0, -9.81), (0.0, 0.0, 1.0)),
        ((9.81, 0.0, 0.0), (-1.0, 0, 0)),
    ],
)
def test_vertical_view_puts_up_on_the_plot_z_with_a_proper_rotation(gravity, up) -> None:
    rotation, labels = vertical_view(gravity)
    assert np.allclose(rotation @ np.asarray(up), (0.0, 0.0, 1.0))
    assert np.allclose(rotation @ rotation.T, np.eye(3)) and np.isclose(np.linalg.det(rotation), 1.0)
    assert all(label.endswith("(m)") for label in labels)


def test_vertical_view_needs_gravity_along_an_axis() -> None:
    for g in ((0.0, 0.0, 0.0), (1.0, -9.81, 0.0)):
        with pytest.raises(DataError) as err:
            vertical_view(g, file="model.json")
        assert err.value.field == "gravity" and err.value.file == "model.json"


def test_clip_polyline_keeps_the_part_inside_the_box() -> None:
    lo, hi = np.full(3, -1.0), np.full(3, 1.0)
    points = np.array([[-3.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [5.0, 5.0, 5.0], [6.0, 6.0, 6.0]])
    out = clip_polyline(points, lo, hi)
    assert out.shape == (12, 3)
    assert np.allclose(out[0:2], [[-1.0, 0, 0], [0, 0, 0]])  # entered at the box's face
    assert np.allclose(out[3:5], [[0, 0, 0], [0.5, 0.5, 0]])  # wholly inside: unchanged
    assert np.allclose(out[6:8], [[0.5, 0.5, 0.0], [1.0, 1.0, 2.5 / 4.5]])  # left at a face
    assert np.all(np.isnan(out[9:12]))  # wholly outside: nothing
    assert np.all(np.isnan(out[2::3]))  # a break after each segment


@pytest.mark.slow
def test_the_workflow_plans_the_animation_only_with_its_solve(tmp_path: Path) -> None:
    project = scratch_project(tmp_path / "p")
    plan = snakemake(project, "-n", "--quiet", "rules")
    assert plan.returncode == 0, (plan.stdout + plan.stderr)[-3000:]
    assert "\nanimation " in plan.stdout, plan.stdout
    # the ablation (min torque change) must be part of the grid: it goes with it
    edit_config(project, lambda c: c.setdefault("grid", {}).update(objectives=["feasible"], ablation=None))
    plan = snakemake(project, "-n", "--quiet", "rules")
    assert plan.returncode == 0, (plan.stdout + plan.stderr)[-3000:]
    assert "animation" not in plan.stdout, plan.stdout
