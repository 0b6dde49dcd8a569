"""Result tables of the model stage: the contracts of ``ik.tsv`` and of ``checks/*.tsv``.

Pure table assembly from solver results (:class:`~armocap.mechanics.ik.IKResult`,
:class:`~armocap.mechanics.verification.ChecksResult`) and the model; no solving, no file I/O.

Column contracts
----------------
ik.tsv
    One row per clean frame: ``t`` (s, the recording's clock), ``q0`` .. ``q35``,
    ``<marker>_res`` (m, distance model marker - measured marker, empty where the marker is
    missing) for each model marker in the model's order (the paper's six, or the trial's own
    set), ``converged`` (0/1), ``iterations``.
energy_momentum.tsv
    One row per step of each verification run: ``case`` (``no_gravity`` / ``gravity``), ``t`` (s,
    the step's midpoint), ``T``, ``V``, ``E`` (J), ``rel_energy_error`` ((E - E_0) / |E_0|),
    ``L_x``, ``L_y``, ``L_z`` (N m s, about the shoulder point), ``rel_momentum_drift``
    (|L - L_0| / |L_0|), ``constraint_violation`` (max |g|), ``del_residual`` (N m s),
    ``newton_iterations``.
model_summary.tsv
    One row per body: ``body``, ``mass_kg``, ``J1_kgm2``, ``J2_kgm2``, ``J3_kgm2``, ``length_m``,
    ``com_distance_m`` (centre of mass from the proximal joint centre), ``joint`` (the proximal
    joint) and its centre at the initial pose ``joint_x``, ``joint_y``, ``joint_z`` (m, world).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from armocap.errors import DataError
from armocap.io.tables import residual_marker_names
from armocap.mechanics.ik import IKResult
from armocap.mechanics.verification import ChecksResult
from armocap.model.arm import N_Q, ArmModel
from armocap.names import BODY_NAMES, JOINT_NAMES, MODEL_MARKERS

__all__ = [
    "CASES",
    "energy_momentum_table",
    "ik_table",
    "model_summary_table",
    "reorder_markers",
    "residual_rms",
    "time_step",
]

CASES: tuple[str, str] = ("no_gravity", "gravity")
"""The ``case`` labels of the verification runs (a) and (b)."""


def time_step(t: Sequence[float], *, rtol: float = 1e-6) -> float:
    """The uniform sampling interval (s) of a time column; DataError if it is not uniform."""
    dt = np.diff(np.asarray(t, dtype=float))
    if dt.size == 0 or not np.all(dt > 0):
        raise DataError("the time column must increase and hold at least two samples", field="t")
    h = float(np.mean(dt))
    if np.max(np.abs(dt - h)) > rtol * h + 1e-9:
        raise DataError(
            f"the time column is not uniformly sampled (steps {dt.min():.6g}-{dt.max():.6g} s)", field="t"
        )
    return h


def reorder_markers(
    markers: np.ndarray, names: Sequence[str], from_names: Sequence[str] = MODEL_MARKERS
) -> np.ndarray:
    """Marker positions re-ordered (and picked) by name.

    Parameters
    ----------
    markers
        Marker positions (m), shape (n, len(from_names), 3), markers in ``from_names`` order.
    names
        The markers wanted, in this order (e.g. the model's ``marker_names``).
    from_names
        The markers of ``markers``, in its order: the clean table's
        (:func:`armocap.io.tables.clean_marker_names`); default the paper's six.

    Returns
    -------
    numpy.ndarray
        Shape (n, len(names), 3).

    Raises
    ------
    DataError
        When ``names`` holds a marker that ``from_names`` does not, or the shapes disagree.
    """
    markers = np.asarray(markers)
    from_names = list(from_names)
    if markers.ndim != 3 or markers.shape[1:] != (len(from_names), 3):
        raise DataError(
            f"marker array of shape {markers.shape} does not hold the {len(from_names)} markers {from_names}",
            field="markers",
        )
    unknown = [n for n in names if n not in from_names]
    if unknown:
        raise DataError(
            f"the model has markers {unknown} that the clean table does not hold", field="markers"
        )
    return markers[:, [from_names.index(n) for n in names], :]


def ik_table(t: Sequence[float], result: IKResult, marker_names: Sequence[str]) -> pd.DataFrame:
    """The ``ik.tsv`` table (see the module docstring) from an IK result.

    ``marker_names`` gives the order of ``result.residuals``' columns (the model's markers); the
    table lists them in that order.
    """
    t = np.asarray(t, dtype=float)
    if result.q.shape != (t.size, N_Q):
        raise DataError(f"IK poses have shape {result.q.shape}, expected ({t.size}, {N_Q})")
    names = list(marker_names)
    if result.residuals.shape != (t.size, len(names)):
        raise DataError(
            f"IK residuals have shape {result.residuals.shape}, expected ({t.size}, {len(names)}) "
            f"for the markers {names}"
        )
    table = pd.DataFrame(result.q, columns=[f"q{i}" for i in range(N_Q)])
    table.insert(0, "t", t)
    for j, m in enumerate(names):
        table[f"{m}_res"] = result.residuals[:, j]
    table["converged"] = result.converged.astype(int)
    table["iterations"] = result.iterations.astype(int)
    return table


def residual_rms(table: pd.DataFrame) -> pd.DataFrame:
    """Per model marker of ``table`` (its ``<marker>_res`` columns, in order): RMS residual (m) over
    the frames where it was measured, and their number."""
    rows = []
    for m in residual_marker_names(table):
        r = table[f"{m}_res"].dropna().to_numpy(dtype=float)
        rows.append(
            {"marker": m, "rms_m": float(np.sqrt(np.mean(r**2))) if r.size else np.nan, "n_frames": r.size}
        )
    return pd.DataFrame(rows)


def _with_relative_errors(series: pd.DataFrame, case: str) -> pd.DataFrame:
    e = series["E"].to_numpy(dtype=float)
    ang = series[["L_x", "L_y", "L_z"]].to_numpy(dtype=float)
    out = series.copy()
    out.insert(0, "case", case)
    out.insert(out.columns.get_loc("E") + 1, "rel_energy_error", (e - e[0]) / abs(e[0]))
    drift = np.linalg.norm(ang - ang[0], axis=1) / np.linalg.norm(ang[0])
    out.insert(out.columns.get_loc("L_z") + 1, "rel_momentum_drift", drift)
    return out


def energy_momentum_table(checks: ChecksResult) -> pd.DataFrame:
    """The ``energy_momentum.tsv`` table: the per-step series of runs (a) and (b), stacked."""
    return pd.concat(
        [_with_relative_errors(s, c) for s, c in zip((checks.free_series, checks.gravity_series), CASES)],
        ignore_index=True,
    )


def model_summary_table(model: ArmModel) -> pd.DataFrame:
    """The ``model_summary.tsv`` table: mass, inertia, length and joint centres per body."""
    q0 = model.q0
    centres = model.joint_centres(q0)
    rows = []
    for b, (body, joint) in enumerate(zip(model.bodies, JOINT_NAMES)):
        phi = q0[12 * b : 12 * b + 3]
        c = centres[joint]
        rows.append(
            {
                "body": BODY_NAMES[b],
                "mass_kg": body.mass,
                "J1_kgm2": body.inertia[0],
                "J2_kgm2": body.inertia[1],
                "J3_kgm2": body.inertia[2],
                "length_m": float(body.dimensions.get("length", np.nan)),
                "com_distance_m": float(np.linalg.norm(phi - c)),
                "joint": joint,
                "joint_x": c[0],
                "joint_y": c[1],
                "joint_z": c[2],
            }
        )
    return pd.DataFrame(rows)
