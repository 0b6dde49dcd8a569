"""A trial's joint angles, rates and torques from every result (docs/method.md#joint-angles).

The ``angles`` rule reads the trial's IK, marker fit, baseline and solves and writes one tidy
table per trial (``results/<trial>/angles.tsv``, a ``source`` column naming the result) and one
beside each solve's trajectory.  This module chooses the thorax (trunk markers when the trial names
them, else the lab's frame from ``vertical`` and ``forward``) and says which in ``angles.json``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from armocap.analysis.angles import (
    ANGLE_NAMES,
    SEQUENCES,
    Thorax,
    angle_table,
    axis_vector,
    thorax_from_acromions,
    thorax_from_lab,
    thorax_from_labels,
)
from armocap.errors import ConfigError, DataError
from armocap.io.common import Recording
from armocap.model.arm import N_DOF, N_Q, ArmModel, body_point

AXES = ("+x", "-x", "+y", "-y", "+z", "-z")


def estimated_forward(model: ArmModel, q: np.ndarray, vertical: str) -> tuple[str, dict[str, Any]]:
    """The horizontal lab axis nearest the mean direction from the shoulder to the wrist centre.

    The arm works in front of the body in the tasks this project meets (steering, reaching,
    drinking); a trial where it does not must name ``forward``.  Returns the axis and a record
    (the mean direction and its angle to the chosen axis).
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    wrist = np.array([body_point(row, 1, model.wrist.parent_point) for row in q])
    shoulder = np.array([body_point(row, 0, model.shoulder_child) for row in q])
    d = np.nanmean(wrist - shoulder, axis=0)
    up = axis_vector(vertical)
    h = d - (d @ up) * up
    candidates = [a for a in AXES if abs(axis_vector(a) @ up) < 0.5]
    scores = [float(axis_vector(a) @ h) for a in candidates]
    best = candidates[int(np.argmax(scores))]
    norm = float(np.linalg.norm(h))
    angle = float(np.degrees(np.arccos(np.clip(max(scores) / norm, -1.0, 1.0)))) if norm > 0 else 90.0
    return best, {
        "estimated": True,
        "mean_shoulder_to_wrist_m": [float(x) for x in d],
        "angle_to_axis_deg": angle,
    }


def _centroid(recording: Recording, labels: str | Sequence[str], field: str) -> np.ndarray:
    names = [labels] if isinstance(labels, str) else list(labels)
    resolved = [recording.resolve_label(name, field=field) for name in names]
    return (
        np.nanmean(recording.positions(resolved), axis=1)
        if len(resolved) > 1
        else recording.positions(resolved)[:, 0]
    )


def frames_at(recording: Recording, t: np.ndarray) -> np.ndarray:
    """The recording's frame index nearest each time of ``t`` (s, the recording's clock)."""
    times = recording.times()
    idx = np.clip(np.searchsorted(times, t), 1, len(times) - 1)
    left = times[idx - 1]
    return np.where(np.abs(t - left) <= np.abs(times[idx] - t), idx - 1, idx)


def trial_thorax(
    trial: Mapping[str, Any],
    t: np.ndarray,
    recording: Recording | None,
    forward: str,
) -> Thorax:
    """The thorax at times ``t`` for a trial's config entry (``thorax``, ``vertical``)."""
    spec = trial.get("thorax")
    if not spec:
        return thorax_from_lab(trial["vertical"], forward)
    if recording is None:
        raise ConfigError("the thorax's markers need the trial's recording", field="thorax")
    frames = frames_at(recording, np.asarray(t, dtype=float))
    if "IJ" in spec:
        keys = ("IJ", "C7", "PX", "T8")
        labels = [recording.resolve_label(spec[k], field=f"thorax.{k}") for k in keys]
        markers = recording.positions(labels)[frames]
        thorax = thorax_from_labels(markers, labels, names=dict(zip(keys, labels, strict=True)))
    else:
        right = _centroid(recording, spec["right"], "thorax.right")[frames]
        left = _centroid(recording, spec["left"], "thorax.left")[frames]
        sternum = (
            _centroid(recording, spec["sternum"], "thorax.sternum")[frames] if spec.get("sternum") else None
        )
        thorax = thorax_from_acromions(right, left, trial["vertical"], sternum)
    bad = ~np.isfinite(thorax.rotation).all(axis=(1, 2))
    if bad.any():
        first = float(np.asarray(t)[bad][0])
        raise DataError(
            f"the thorax's markers are missing at {int(bad.sum())} of {len(bad)} result times "
            f"(first at t = {first:.3f} s); the joint angles need them in every frame",
            field="thorax",
        )
    return thorax


def result_q(table: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``t``, ``q`` (T, 36) and, when the table has them, the torques (T, 7) of a result table."""
    q = table[[f"q{i}" for i in range(N_Q)]].to_numpy(dtype=float)
    tau_cols = [f"tau{i}" for i in range(N_DOF)]
    tau = table[tau_cols].to_numpy(dtype=float) if set(tau_cols) <= set(table.columns) else None
    return table["t"].to_numpy(dtype=float), q, tau


def result_angles(
    model: ArmModel,
    table: pd.DataFrame,
    source: str,
    trial: Mapping[str, Any],
    recording: Recording | None,
    forward: str,
) -> pd.DataFrame:
    """The angle table of one result (IK, a marker fit, a baseline rate or a solve)."""
    t, q, tau = result_q(table)
    thorax = trial_thorax(trial, t, recording, forward)
    return angle_table(model, t, q, tau, thorax=thorax, side=trial.get("side") or "right", source=source)


def angles_record(
    trial_name: str, trial: Mapping[str, Any], thorax: Thorax, forward: str, forward_record: Mapping[str, Any]
) -> dict[str, Any]:
    """``angles.json``: which thorax, side and sequences the trial's angle tables use."""
    return {
        "trial": trial_name,
        "definitions": "docs/method.md#joint-angles",
        "side": trial.get("side") or "right",
        "thorax": thorax.source,
        "vertical": trial["vertical"],
        "forward": forward,
        "forward_source": dict(forward_record) if forward_record else {"estimated": False},
        "sequences": dict(SEQUENCES),
        "angles": list(ANGLE_NAMES),
        "units": {"_deg": "deg", "_dps": "deg/s", "_Nm": "N m"},
    }
