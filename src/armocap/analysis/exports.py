"""A trial's results exported for OpenSim and spreadsheets (docs/pipeline.md#exports).

One result (the IK, the marker fit, a baseline rate or a solve) becomes up to four files in
``results/<trial>/export/``: ``<name>.mot`` (every joint angle, deg), ``<name>.sto`` (the joint
torques about the angles' axes, N m; results with torques only), ``<name>.trc`` (the model's
markers, mm) and ``<name>.csv`` (the result's angle table), ``<name>`` the source with ``/``
replaced by ``-`` (``min_torque_change-linear-n1``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from armocap.analysis.angles import ANGLE_NAMES
from armocap.io.opensim import OPENSIM_COORDINATES, write_csv, write_mot, write_sto, write_trc
from armocap.model.arm import N_Q, ArmModel, body_point

FORMATS = ("mot", "sto", "trc", "csv")


def export_name(source: str) -> str:
    """A source's file stem: ``/`` becomes ``-``."""
    return source.replace("/", "-")


def model_markers(model: ArmModel, q: np.ndarray) -> dict[str, np.ndarray]:
    """The model's marker positions (m) of every pose of ``q`` (T, 36), in the model's order."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    return {
        name: np.array([body_point(row, site.body, site.local) for row in q])
        for name, site in model.markers.items()
    }


def export_result(
    out_dir: str | Path,
    source: str,
    angles: pd.DataFrame,
    trajectory: pd.DataFrame,
    model: ArmModel,
    formats: Sequence[str],
) -> list[Path]:
    """Write ``source``'s files of ``formats`` to ``out_dir``; returns the paths written.

    ``angles`` is the result's rows of ``angles.tsv``; ``trajectory`` its table (``t``, ``q0..q35``).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = export_name(source)
    t = angles["t"].to_numpy(dtype=float)
    written: list[Path] = []
    if "mot" in formats:
        cols = {k: np.radians(angles[f"{k}_deg"].to_numpy(dtype=float)) for k in ANGLE_NAMES}
        write_mot(out / f"{stem}.mot", t, cols)
        written.append(out / f"{stem}.mot")
    torques = angles[[f"{k}_Nm" for k in ANGLE_NAMES]]
    if "sto" in formats and torques.notna().any().any():
        rows = torques.notna().all(axis=1).to_numpy()  # a trajectory's last row has no torques
        cols = {k: angles.loc[rows, f"{k}_Nm"].to_numpy(dtype=float) for k in ANGLE_NAMES}
        names = {k: f"{OPENSIM_COORDINATES.get(k, k)}_moment" for k in ANGLE_NAMES}
        write_sto(out / f"{stem}.sto", t[rows], cols, names=names)
        written.append(out / f"{stem}.sto")
    if "trc" in formats:
        q = trajectory[[f"q{i}" for i in range(N_Q)]].to_numpy(dtype=float)
        tt = trajectory["t"].to_numpy(dtype=float)
        # the result's rate (Hz), to 9 significant digits: 1 / 0.01 s is 100, not 99.99999999999991
        rate = float(f"{1.0 / np.median(np.diff(tt)):.9g}") if len(tt) > 1 else 1.0
        write_trc(out / f"{stem}.trc", tt, model_markers(model, q), units="mm", rate=rate)
        written.append(out / f"{stem}.trc")
    if "csv" in formats:
        write_csv(out / f"{stem}.csv", angles.reset_index(drop=True))
        written.append(out / f"{stem}.csv")
    return written
