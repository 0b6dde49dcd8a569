"""Property (issue 29): a broken set-up of the shipped trial is refused or warned of, naming its
field; never accepted in silence.

Hypothesis draws the kinds of breakage an adversarial probe found accepted: a glitch of one to
three samples of any marker or shoulder label (0.1-3 m, any direction, anywhere in the
recording), a jump that stays, one label written twice in the shoulder's list, a wrong up axis,
a subject height far from the one the markers give, a C3D whose header rate disagrees with
POINT:RATE. Each example runs the real cleaning (and the personalisation, for the height) on
the shipped recording or a copy the project's writers made of it, and asserts:

* refused: an :class:`~armocap.errors.ArmocapError` whose field names the broken key (the
  marker's ``markers.<name>`` or ``shoulder``, ``trials.steering.vertical``,
  ``subject.height``, ``trials.steering.shoulder``), or
* warned: a WARNING of the ``armocap`` logger naming it (and, for a glitch, every glitched
  sample in ``cleaning.json``'s outliers, removed from the clean table's measurements).

The library functions write nothing: the rules write their outputs only after them, atomically
(``armocap.files``), which tests/test_workflow_data.py checks through Snakemake for one case of
each kind. Deterministic (``derandomize=True``).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import c3d_util as u
from armocap.config import SCHEMA_PATH, load_yaml, validate_config
from armocap.errors import ArmocapError, ConfigError
from armocap.io.readers import read_recording
from armocap.io.writers import write_c3d, write_optitrack_csv
from armocap.model.personalise import personalise
from armocap.preprocess.cleaning import clean_trial
from test_cleaning import SHIPPED, shipped_positions, shipped_settings, shipped_trial

ROOT = Path(__file__).resolve().parents[1]
PROPERTY = settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
MODEL_LABELS = {
    "RElbowIn": "el_in",
    "RElbowOut": "el_out",
    "RElbowTip": "el_tip",
    "RWristThumb": "wr_th",
    "RWristPinky": "wr_pi",
    "Hand": "hand",
}
SHOULDER_LABELS = ("Shoulder:Marker1", "Shoulder:Marker2", "Shoulder:Marker3")


@pytest.fixture(scope="module")
def shipped() -> tuple[np.ndarray, dict[str, np.ndarray]]:
    return shipped_positions()


def _warnings(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]


def _field_names(field: str | None, marker: str) -> bool:
    """Whether an error's field names the marker (a swap's field names both of its pair)."""
    key = "shoulder" if marker == "shoulder" else f"markers.{marker}"
    return field is not None and key in field


direction = st.tuples(*(st.floats(-1.0, 1.0) for _ in range(3))).filter(lambda v: np.linalg.norm(v) > 0.2)


@PROPERTY
@given(
    label=st.sampled_from([*MODEL_LABELS, *SHOULDER_LABELS]),
    first=st.integers(0, 99),
    length=st.integers(1, 3),
    size=st.floats(0.1, 3.0),
    towards=direction,
)
def test_a_glitch_is_a_named_gap_or_a_named_refusal(
    shipped, tmp_path_factory, caplog, label, first, length, size, towards
) -> None:
    t, positions = shipped
    # the samples present (a glitch of a missing sample is no glitch: the shipped trial has gaps)
    frames = [f for f in range(first, min(first + length, len(t))) if np.isfinite(positions[label][f]).all()]
    assume(frames)
    offset = size * np.asarray(towards) / np.linalg.norm(towards)
    broken = {k: v.copy() for k, v in positions.items()}
    broken[label][frames] += offset
    path = tmp_path_factory.mktemp("glitch") / "glitched.csv"
    write_optitrack_csv(path, t, broken, units="mm", rate=100.0)
    marker = MODEL_LABELS.get(label, "shoulder")
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="armocap"):
        try:
            clean, report = clean_trial(shipped_trial(path), shipped_settings())
        except ArmocapError as exc:
            assert _field_names(exc.field, marker), (label, frames, size, str(exc))
            return
    found = {o["frame"] for o in report.outliers if o["label"] == label}
    assert set(frames) <= found, (label, frames, size, report.outliers)
    window = report.window_frames
    inside = [f for f in frames if window[0] <= f <= window[1]]
    if inside:
        assert any(f"'{label}') at frame {inside[0]}" in w for w in _warnings(caplog)), _warnings(caplog)
        if marker != "shoulder":
            rows = [f - window[0] for f in inside]
            assert clean[f"{marker}_filled"].to_numpy()[rows].all()


@PROPERTY
@given(
    label=st.sampled_from(list(MODEL_LABELS)),
    first=st.integers(25, 65),
    size=st.floats(0.15, 3.0),
    towards=direction,
)
def test_a_jump_that_stays_is_refused_naming_the_marker(
    shipped, tmp_path_factory, label, first, size, towards
) -> None:
    t, positions = shipped
    broken = {k: v.copy() for k, v in positions.items()}
    broken[label][first:] += size * np.asarray(towards) / np.linalg.norm(towards)
    path = tmp_path_factory.mktemp("jump") / "jumped.csv"
    write_optitrack_csv(path, t, broken, units="mm", rate=100.0)
    with pytest.raises(ArmocapError) as err:
        clean_trial(shipped_trial(path), shipped_settings())
    assert _field_names(err.value.field, MODEL_LABELS[label]), str(err.value)


@PROPERTY
@given(i=st.integers(0, 2), j=st.integers(0, 3))
def test_a_shoulder_label_written_twice_is_refused_naming_both_places(i, j) -> None:
    cfg = load_yaml(ROOT / "config" / "config.yaml")
    labels = list(cfg["trials"]["steering"]["shoulder"])
    labels.insert(j, labels[i])
    cfg["trials"]["steering"]["shoulder"] = labels
    with pytest.raises(ConfigError) as err:
        validate_config(cfg, SCHEMA_PATH)
    first, second = sorted({j, i + (1 if j <= i else 0)})
    assert "shoulder" in (err.value.field or "")
    assert f"written twice in shoulder, as items {first} and {second}" in str(err.value), str(err.value)


@PROPERTY
@given(vertical=st.sampled_from(["-y", "+z", "-z", "+x", "-x"]))
def test_a_wrong_up_axis_is_refused_or_warned_of(caplog, vertical) -> None:
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="armocap"):
        try:
            _, report = clean_trial(shipped_trial(vertical=vertical), shipped_settings())
        except ArmocapError as exc:
            assert exc.field == "trials.steering.vertical", str(exc)
            return
    assert report.vertical["suggested"] == "+y"
    assert any("check trials.steering.vertical" in w for w in _warnings(caplog))


@pytest.fixture(scope="module")
def shipped_clean():
    return clean_trial(shipped_trial(), shipped_settings())[0]


@PROPERTY
@given(height=st.floats(0.5, 2.5))
def test_a_height_the_markers_contradict_is_refused_or_warned_of(shipped_clean, caplog, height) -> None:
    """The shipped subject is 1.76 m; an upper arm or forearm more than 15 % off its ratio to
    the given height is warned of, more than 45 % refused, both naming subject.height."""
    trial = shipped_trial(subject={"height": height, "mass": 75.0})
    ratio = height / 1.76
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="armocap"):
        try:
            personalise(shipped_clean, trial)
        except ArmocapError as exc:
            assert "subject.height" in (exc.field or ""), str(exc)
            return
    if not 0.87 <= ratio <= 1.15:  # beyond the 15 % that the arm of 1.76 m allows on either side
        assert any("check subject.height" in w for w in _warnings(caplog)), (height, _warnings(caplog))


@pytest.fixture(scope="module")
def shipped_c3d(tmp_path_factory) -> bytes:
    rec = read_recording(SHIPPED)
    path = tmp_path_factory.mktemp("c3d") / "shipped.c3d"
    write_c3d(path, rec.times(), {lab: rec.positions([lab])[:, 0] for lab in rec.labels}, rate=rec.rate)
    return path.read_bytes()


@PROPERTY
@given(header_rate=st.floats(10.0, 1000.0).filter(lambda r: abs(r - 100.0) > 0.01))
def test_a_header_rate_that_disagrees_is_a_warning_with_both_numbers(
    shipped_c3d, tmp_path_factory, header_rate
):
    path = tmp_path_factory.mktemp("rate") / "rate.c3d"
    path.write_bytes(u.header_words(shipped_c3d, rate=header_rate))
    rec = read_recording(path)
    assert rec.rate == 100.0  # POINT:RATE, as the format prescribes
    (warning,) = rec.meta["warnings"]
    stored = float(np.float32(header_rate))
    assert warning.startswith(f"the header's rate {stored:g} Hz disagrees with POINT:RATE 100 Hz"), warning
