"""The ablation of the grid: what each lever changes in the errors against the paper's own solve.

A *variant* re-solves the grid with one or more levers changed from the trial's own settings (the
paper's, variant ``base``):

contact ``wheel``
    The hand's grip point is constrained to the steering wheel's rim (a circle fitted to the
    hand marker's path, or configured) at every node (docs/method.md#task-contact).
weights ``sta``
    Each marker is weighted by the inverse of its residual variance in the uniform-weight
    full-rate marker fit: one step of iteratively reweighted least squares, the
    maximum-likelihood weights for independent isotropic Gaussian marker errors.
marker set
    Only the named markers enter the fit; the others keep weight 0 and are still scored in the
    held-out residual.

:func:`ablation_table` lines up, rate by rate, the IK + cubic spline baseline, the paper's solve
and every variant, each with its relative change against the paper's solve of the same objective,
initial guess and rate; :func:`ablation_findings` turns the table into one stated finding per
variant and (objective, init), decided on successful solves only.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np
import pandas as pd

from armocap.errors import ConfigError, DataError
from armocap.measures import format_rate
from armocap.names import BASELINE

BASE = "base"
"""The variant name of the trial's own settings: the paper's grid."""

BASELINE_LABEL = "IK + spline"
"""The ``method`` of the IK + cubic spline baseline's rows."""

SUCCESS = "success"
"""The ``status`` of a converged solve; any other status is a failure."""

TRUTH_MEANS: tuple[str, ...] = (
    "elbow_err_mean_mm",
    "wrist_err_mean_mm",
    "upper_arm_ori_mean_deg",
    "forearm_ori_mean_deg",
    "hand_ori_mean_deg",
)
"""The truth's mean errors an ablation table carries, in its column order (those errors.tsv has)."""

JOINT_CENTRE_MEANS: tuple[str, ...] = ("wrist_err_mean_mm", "elbow_err_mean_mm")
"""The primary measures with a truth, in the findings' order: the joint-centre error means (mm)."""

HELDOUT = "heldout_residual_rms_mm"
"""The held-out marker residual (RMS, mm): the primary measure of a trial without a truth."""

MEASURES: Mapping[str, tuple[str, str]] = MappingProxyType(
    {
        "elbow_err_mean_mm": ("elbow", "mm"),
        "wrist_err_mean_mm": ("wrist", "mm"),
        "upper_arm_ori_mean_deg": ("upper-arm orientation", "deg"),
        "forearm_ori_mean_deg": ("forearm orientation", "deg"),
        "hand_ori_mean_deg": ("hand orientation", "deg"),
        HELDOUT: ("held-out residual", "mm"),
    }
)
"""Measure column -> (short name, unit) in the findings' text and the figure's panels."""

CHANGE_SUFFIX = "_change"
"""``<measure>_change``: variant / paper's solve - 1 at the same objective, init and rate."""

LOW_N = 7
"""The low rates: every n-th sample with n >= 7 (<= 14.3 Hz at 100 Hz), where the gaps are long."""

HIGH_N = 4
"""The high rates: n <= 4 (>= 25 Hz at 100 Hz)."""

REFERENCE_N = 12
"""The rate the findings quote (the paper's low rate of Figs. 6(b)-9, 8.33 Hz); the trial's lowest
rate when the grid lacks it."""

THRESHOLD = 0.05
"""A median relative change of at least 5 % (either way) counts as an effect."""

VERDICTS: tuple[str, ...] = ("helps", "hurts", "mixed", "no clear effect", "failed", "no verdict")
"""The findings' verdicts; ``no verdict`` when no low-rate pair of successful solves exists (the
paper's solve failed where the variant converged, or the grid has no low rate)."""

ERRORS_REQUIRED: tuple[str, ...] = (
    "trial",
    "variant",
    "objective",
    "init",
    "rate_n",
    "rate_hz",
    "status",
    "heldout_residual_rms",
)
"""The errors.tsv columns :func:`ablation_table` needs."""

LEVERS: tuple[str, ...] = ("contact", "weights", "marker_set")
"""The lever columns, copied from errors.tsv (from the variant's settings where it lacks them)."""

ROW_KEYS: tuple[str, ...] = ("trial", "method", "variant", "objective", "init")
"""The leading columns of an ablation-table row: what it is."""

RATE_KEYS: tuple[str, ...] = ("rate_n", "rate_hz", "status")
"""The columns after the levers: the rate and the solve's status."""

TABLE_REQUIRED: tuple[str, ...] = (*ROW_KEYS, *RATE_KEYS)
"""The ablation-table columns :func:`ablation_findings` needs (besides the measures)."""

FINDINGS_COLUMNS: tuple[str, ...] = (
    "trial",
    "variant",
    "objective",
    "init",
    "lever",
    "claim",
    "this_run",
    "verdict",
)
"""The columns of :func:`ablation_findings`."""

_TOL = 1e-12


def _require(df: pd.DataFrame, columns: Sequence[str], what: str, trial: str | None = None) -> None:
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise DataError(f"{what} lacks the column(s) {missing}", trial=trial, field=missing[0])


def _objective_label(objective: str) -> str:
    return str(objective).replace("_", " ")


def paper_label(objective: str, init: str) -> str:
    """The ``method`` of the paper's solve: e.g. ``"paper (min torque change, linear)"``."""
    return f"paper ({_objective_label(objective)}, {init})"


def _succeeded(status: pd.Series) -> np.ndarray:
    return (status.astype(str) == SUCCESS).to_numpy()


def _combos(objectives: Sequence[str], inits: Sequence[str]) -> list[tuple[str, str]]:
    return [(str(o), str(i)) for o in objectives if o != BASELINE for i in inits]


def _check_variants(variants: Mapping[str, Mapping[str, str]]) -> None:
    for name, spec in variants.items():
        if name == BASE:
            raise ConfigError(
                f"'{BASE}' names the trial's own settings (the paper's grid), not a variant",
                field=f"variants.{name}",
            )
        if not isinstance(spec, Mapping):
            raise ConfigError(
                f"variant '{name}' must map contact, weights, marker_set and label, got {type(spec).__name__}",
                field=f"variants.{name}",
            )


def present_truth_means(columns: Sequence[str] | pd.Index) -> list[str]:
    """The truth mean columns among ``columns``, in :data:`TRUTH_MEANS` order."""
    have = set(columns)
    return [c for c in TRUTH_MEANS if c in have]


def ablation_table(
    errors: pd.DataFrame,
    variants: Mapping[str, Mapping[str, str]],
    *,
    objectives: Sequence[str],
    inits: Sequence[str],
) -> pd.DataFrame:
    """The grid's errors lined up for the ablation: baseline, the paper's solve and each variant.

    Parameters
    ----------
    errors
        The ``errors.tsv`` table (one row per solve and per baseline rate). Needs
        :data:`ERRORS_REQUIRED`; uses the truth means :data:`TRUTH_MEANS` that it has, and
        ``contact``, ``weights``, ``marker_set`` and ``max_contact_violation`` (m) where present.
    variants
        Variant name -> its settings (``contact``, ``weights``, ``marker_set``) and ``label`` (a
        readable name; default the variant's name), in the order the rows and findings follow.
        A variant without rows in ``errors`` (not planned for this trial) is left out.
    objectives, inits
        The (objective, init) pairs compared: every objective with every init. The baseline
        (``ik_spline``) is always included, once per rate, whatever its init.

    Returns
    -------
    pandas.DataFrame
        Per trial (in order of appearance) and per rate (by ``rate_n``): the baseline row, the
        paper's solve for each (objective, init), then each variant for each (objective, init).
        Columns ``trial``, ``method`` (``"IK + spline"``, ``"paper (<objective>, <init>)"``, the
        variant's label, followed by ``" (<objective>, <init>)"`` when more than one pair is
        compared), ``variant``, ``objective``, ``init``, ``contact``, ``weights``,
        ``marker_set``, ``rate_n``, ``rate_hz``, ``status``, the truth means present (mm, deg),
        ``heldout_residual_rms_mm`` (mm), ``max_contact_violation`` (m) and, for each of those
        measures, ``<measure>_change``: variant / paper's solve - 1 at the same objective, init
        and rate (dimensionless; NaN on the paper's and the baseline's rows and when either solve
        failed).

    Raises
    ------
    DataError
        When a required column is missing or a solve appears twice.
    ConfigError
        When ``variants`` names ``base`` or an entry is not a mapping.
    """
    _require(errors, ERRORS_REQUIRED, "errors table (errors.tsv)")
    _check_variants(variants)
    truth = present_truth_means(errors.columns)
    measures = [*truth, HELDOUT]
    df = errors.copy()
    df["rate_n"] = df["rate_n"].astype(int)
    df[HELDOUT] = 1000.0 * pd.to_numeric(df["heldout_residual_rms"], errors="coerce")
    if "max_contact_violation" not in df.columns:
        df["max_contact_violation"] = np.nan
    for lever in LEVERS:
        if lever not in df.columns:
            df[lever] = df["variant"].map(lambda v, lever=lever: variants.get(v, {}).get(lever, np.nan))
    key = ["trial", "variant", "objective", "init", "rate_n"]
    solves = df[df["objective"] != BASELINE]
    dup = solves.duplicated(key, keep=False)
    if dup.any():
        first = solves[dup].iloc[0]
        raise DataError(
            f"errors table has more than one row for variant '{first['variant']}', "
            f"{first['objective']}/{first['init']} at n = {first['rate_n']}",
            trial=str(first["trial"]),
            field="variant",
        )
    baseline = df[(df["objective"] == BASELINE) & (df["variant"].astype(str) == BASE)]
    bdup = baseline.duplicated(["trial", "rate_n"], keep=False)
    if bdup.any():
        first = baseline[bdup].iloc[0]
        raise DataError(
            f"errors table has more than one {BASELINE} row at n = {first['rate_n']}",
            trial=str(first["trial"]),
            field="rate_n",
        )
    index = {tuple(k): row for k, row in zip(solves[key].itertuples(index=False), solves.to_dict("records"))}
    base_index = {(r["trial"], r["rate_n"]): r for r in baseline.to_dict("records")}
    combos = _combos(objectives, inits)
    several = len(combos) > 1
    entries: list[tuple[str, str, str, str]] = []  # (variant, objective, init, method)
    for o, i in combos:
        entries.append((BASE, o, i, paper_label(o, i)))
    for name, spec in variants.items():
        label = str(spec.get("label", name))
        for o, i in combos:
            entries.append((name, o, i, f"{label} ({_objective_label(o)}, {i})" if several else label))
    out: list[dict[str, object]] = []
    for trial in pd.unique(df["trial"]):
        rates = sorted({int(n) for n in df.loc[df["trial"] == trial, "rate_n"]})
        for n in rates:
            if (trial, n) in base_index:
                out.append(_row(base_index[(trial, n)], BASELINE_LABEL, BASE, measures, None))
            for variant, o, i, method in entries:
                row = index.get((trial, variant, o, i, n))
                if row is None:
                    continue
                ref = index.get((trial, BASE, o, i, n)) if variant != BASE else None
                out.append(_row(row, method, variant, measures, ref, is_variant=variant != BASE))
    columns = [
        *ROW_KEYS,
        *LEVERS,
        *RATE_KEYS,
        *measures,
        "max_contact_violation",
        *(f"{m}{CHANGE_SUFFIX}" for m in measures),
    ]
    table = pd.DataFrame(out, columns=columns)
    table["rate_n"] = table["rate_n"].astype(int)
    return table


def _row(
    row: Mapping[str, Any],
    method: str,
    variant: str,
    measures: Sequence[str],
    ref: Mapping[str, Any] | None,
    *,
    is_variant: bool = False,
) -> dict[str, object]:
    out: dict[str, object] = {
        "trial": row["trial"],
        "method": method,
        "variant": variant,
        "objective": row["objective"],
        "init": row["init"],
        **{lever: row[lever] for lever in LEVERS},
        "rate_n": int(row["rate_n"]),
        "rate_hz": float(row["rate_hz"]),
        "status": row["status"],
        **{m: _float(row[m]) for m in measures},
        "max_contact_violation": _float(row["max_contact_violation"]),
    }
    both = is_variant and ref is not None and row["status"] == SUCCESS and ref["status"] == SUCCESS
    for m in measures:
        change = np.nan
        if both:
            change = _ratio(_float(row[m]), _float(ref[m]))
        out[f"{m}{CHANGE_SUFFIX}"] = change
    return out


def _ratio(value: float, reference: float) -> float:
    """value / reference - 1, NaN unless both are finite and the reference positive."""
    ok = np.isfinite(value) and np.isfinite(reference) and reference > 0
    return value / reference - 1.0 if ok else float("nan")


def _float(x: Any) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return float("nan")


# ----------------------------------------------------------------------------------------------
# findings


def table_measures(table: pd.DataFrame) -> tuple[list[str], list[str]]:
    """The (primary, secondary) measures of an ablation table.

    Primary: the joint-centre error means (:data:`JOINT_CENTRE_MEANS`, wrist first) where the
    trial has a truth, else the held-out residual; secondary: the orientation means present and,
    with a truth, the held-out residual.
    """
    joint = [c for c in JOINT_CENTRE_MEANS if c in table.columns]
    orientation = [c for c in present_truth_means(table.columns) if c not in JOINT_CENTRE_MEANS]
    if joint:
        return joint, [*orientation, *([HELDOUT] if HELDOUT in table.columns else [])]
    return [HELDOUT], orientation


def _pct(x: float) -> str:
    return f"{100.0 * x:+.1f} %" if np.isfinite(x) else "-"


def _value(x: float) -> str:
    return f"{x:.3g}" if np.isfinite(x) else "-"


def _median_changes(rows: pd.DataFrame, measures: Sequence[str]) -> dict[str, float]:
    out = {}
    for m in measures:
        col = f"{m}{CHANGE_SUFFIX}"
        values = rows[col].to_numpy(dtype=float) if col in rows.columns else np.array([])
        values = values[np.isfinite(values)]
        out[m] = float(np.median(values)) if values.size else float("nan")
    return out


def _verdict(medians: Mapping[str, float], primary: Sequence[str]) -> tuple[str, list[str], list[str]]:
    """(verdict, primary measures that fell, that rose), from the low-rate medians."""
    finite = {m: medians[m] for m in primary if np.isfinite(medians[m])}
    if not finite:
        return "no verdict", [], []
    fell = [m for m, v in finite.items() if v <= -THRESHOLD + _TOL]
    rose = [m for m, v in finite.items() if v >= THRESHOLD - _TOL]
    fell.sort(key=lambda m: finite[m])  # the largest fall first (stable: primary order on ties)
    rose.sort(key=lambda m: -finite[m])
    if fell and rose:
        return "mixed", fell, rose
    if fell:
        return "helps", fell, rose
    if rose:
        return "hurts", fell, rose
    return "no clear effect", fell, rose


def _measure_phrase(m: str) -> str:
    name = MEASURES[m][0]
    return f"{name} error" if m != HELDOUT else "held-out marker residual"


def _reference_n(rates: Sequence[int], reference_n: int | None) -> int:
    if reference_n is not None and reference_n in rates:
        return int(reference_n)
    return REFERENCE_N if REFERENCE_N in rates else int(max(rates))


def ablation_findings(
    table: pd.DataFrame,
    *,
    low_n: int = LOW_N,
    high_n: int = HIGH_N,
    reference_n: int | None = None,
) -> pd.DataFrame:
    """One finding per variant and (objective, init) of an :func:`ablation_table`.

    Parameters
    ----------
    table
        An :func:`ablation_table` (one or more trials). Needs :data:`TABLE_REQUIRED` and the
        measures with their ``_change`` columns.
    low_n, high_n
        The low rates are ``rate_n >= low_n`` (default 7: <= 14.3 Hz at 100 Hz), the high rates
        ``rate_n <= high_n`` (default 4).
    reference_n
        The rate the text quotes the values at and compares with IK + spline; default
        :data:`REFERENCE_N` (the paper's 8.33 Hz) when the grid has it, else the lowest rate.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`FINDINGS_COLUMNS`: ``trial``, ``variant``, ``objective``, ``init``,
        ``lever`` (the variant's label), ``claim`` (the finding, in words, with how the variant
        compares with IK + spline at the reference rate), ``this_run`` (the numbers: the measure
        that moved most at the reference rate against the paper's solve, the median relative
        changes at low and at high rates, the comparison with IK + spline, the failed solves) and
        ``verdict`` (:data:`VERDICTS`).

    Notes
    -----
    Decided on successful solves only, on the median over the low rates of the relative changes
    against the paper's solve at the same rate (pairs where either failed are left out). The
    primary measures (:func:`table_measures`: the wrist and elbow joint-centre error means, or
    the held-out residual without a truth) decide: ``helps`` when one falls by at least
    :data:`THRESHOLD` and none rises by as much, ``hurts`` the reverse, ``mixed`` when one falls
    and another rises, ``no clear effect`` otherwise; ``failed`` when the variant has no
    successful low-rate solve; ``no verdict`` when no pair is left to compare.
    """
    _require(table, TABLE_REQUIRED, "ablation table")
    primary, secondary = table_measures(table)
    _require(table, [*primary, *(f"{m}{CHANGE_SUFFIX}" for m in primary)], "ablation table")
    secondary = [m for m in secondary if f"{m}{CHANGE_SUFFIX}" in table.columns]
    rows: list[dict[str, str]] = []
    for trial in pd.unique(table["trial"]):
        t = table[table["trial"] == trial]
        rates = sorted({int(n) for n in t["rate_n"]})
        if not rates:
            continue
        ref_n = _reference_n(rates, reference_n)
        hz = {int(n): float(h) for n, h in zip(t["rate_n"], t["rate_hz"])}
        ref_hz = f"{format_rate(hz[ref_n])} Hz"
        baseline = t[t["objective"] == BASELINE]
        spline = baseline[baseline["rate_n"] == ref_n]
        spline_row = spline.iloc[0] if len(spline) and _succeeded(spline["status"])[0] else None
        solves = t[(t["objective"] != BASELINE)]
        variants = [v for v in pd.unique(solves["variant"]) if v != BASE]
        for variant in variants:
            vrows = solves[solves["variant"] == variant]
            combos = list(dict.fromkeys(zip(vrows["objective"], vrows["init"])))
            for objective, init in combos:
                mine = vrows[(vrows["objective"] == objective) & (vrows["init"] == init)].sort_values(
                    "rate_n", kind="stable"
                )
                base = solves[
                    (solves["variant"] == BASE)
                    & (solves["objective"] == objective)
                    & (solves["init"] == init)
                ]
                rows.append(
                    _finding(
                        trial=str(trial),
                        variant=str(variant),
                        mine=mine,
                        base=base,
                        spline_row=spline_row,
                        primary=primary,
                        secondary=secondary,
                        low_n=low_n,
                        high_n=high_n,
                        ref_n=ref_n,
                        ref_hz=ref_hz,
                    )
                )
    return pd.DataFrame(rows, columns=list(FINDINGS_COLUMNS))


def _finding(
    *,
    trial: str,
    variant: str,
    mine: pd.DataFrame,
    base: pd.DataFrame,
    spline_row: pd.Series | None,
    primary: Sequence[str],
    secondary: Sequence[str],
    low_n: int,
    high_n: int,
    ref_n: int,
    ref_hz: str,
) -> dict[str, str]:
    objective, init = str(mine["objective"].iloc[0]), str(mine["init"].iloc[0])
    lever = _lever_label(str(mine["method"].iloc[0]), objective, init)
    where = f"({_objective_label(objective)}, {init} guess)"
    ok = _succeeded(mine["status"])
    low = mine[(mine["rate_n"] >= low_n) & ok]
    high = mine[(mine["rate_n"] <= high_n) & ok]
    measures = [*primary, *secondary]
    low_med = _median_changes(low, measures)
    high_med = _median_changes(high, measures)
    has_low = bool((mine["rate_n"] >= low_n).any())
    if has_low and low.empty:
        verdict, fell, rose = "failed", [], []
    else:
        verdict, fell, rose = _verdict(low_med, primary)
    parts: list[str] = []
    # the measure that moved most, at the reference rate against the paper's solve
    moved = max(primary, key=lambda m: abs(low_med[m]) if np.isfinite(low_med[m]) else -1.0)
    name, unit = MEASURES[moved]
    at_ref = mine[mine["rate_n"] == ref_n]
    base_ref = base[base["rate_n"] == ref_n]
    b_ok = bool(len(base_ref)) and bool(_succeeded(base_ref["status"])[0])
    b_val = float(base_ref[moved].iloc[0]) if b_ok else float("nan")
    if at_ref.empty:
        parts.append(f"no solve at {ref_hz}")
    elif not _succeeded(at_ref["status"])[0]:
        parts.append(f"{name}: {at_ref['status'].iloc[0]} at {ref_hz} (paper {_value(b_val)} {unit})")
    elif not b_ok:
        v = float(at_ref[moved].iloc[0])
        parts.append(f"{name} {_value(v)} {unit} at {ref_hz} (the paper's solve failed there)")
    else:
        v = float(at_ref[moved].iloc[0])
        parts.append(
            f"{name} {_value(v)} vs {_value(b_val)} {unit} (paper) at {ref_hz} ({_pct(_ratio(v, b_val))})"
        )
    parts.append(_medians_text(f"median over n>={low_n}", low, low_med, measures, primary[0]))
    parts.append(_medians_text(f"high rates n<={high_n}", high, high_med, measures, primary[0]))
    spline_text, spline_claim = _versus_spline(at_ref, spline_row, primary, ref_hz)
    parts.append(spline_text)
    failed = mine[~ok]
    fail_text = f"{len(failed)} of {len(mine)} solves failed"
    if len(failed):
        fail_text += " (n = " + ", ".join(str(int(n)) for n in failed["rate_n"]) + ")"
    base_failed = sorted(
        int(n) for n in base.loc[~_succeeded(base["status"]), "rate_n"] if int(n) in set(mine["rate_n"])
    )
    if base_failed:
        fail_text += (
            "; the paper's solve failed at n = " + ", ".join(map(str, base_failed)) + " (not compared)"
        )
    parts.append(fail_text)
    claim = _claim(lever, verdict, fell, rose, primary, where) + spline_claim
    return {
        "trial": trial,
        "variant": variant,
        "objective": objective,
        "init": init,
        "lever": lever,
        "claim": claim,
        "this_run": "; ".join(parts),
        "verdict": verdict,
    }


def _medians_text(
    what: str, rows: pd.DataFrame, medians: Mapping[str, float], measures: Sequence[str], first: str
) -> str:
    """``"<what>, <k> pairs: wrist -2.0 %, ..."``, or that no pair of successful solves exists."""
    pairs = int(np.isfinite(rows[f"{first}{CHANGE_SUFFIX}"].to_numpy(dtype=float)).sum()) if len(rows) else 0
    if not any(np.isfinite(medians[m]) for m in measures):
        return f"{what}: no pair of successful solves"
    return f"{what}, {pairs} pairs: " + ", ".join(f"{MEASURES[m][0]} {_pct(medians[m])}" for m in measures)


def _lever_label(method: str, objective: str, init: str) -> str:
    """The variant's label: its method without the " (<objective>, <init>)" suffix."""
    suffix = f" ({_objective_label(objective)}, {init})"
    return method[: -len(suffix)] if method.endswith(suffix) else method


def _claim(
    lever: str, verdict: str, fell: Sequence[str], rose: Sequence[str], primary: Sequence[str], where: str
) -> str:
    if verdict == "helps":
        return f"{lever} lowers the {_measure_phrase(fell[0])} at low rates {where}"
    if verdict == "hurts":
        return f"{lever} raises the {_measure_phrase(rose[0])} at low rates {where}"
    if verdict == "mixed":
        return (
            f"{lever} lowers the {_measure_phrase(fell[0])} but raises the "
            f"{_measure_phrase(rose[0])} at low rates {where}"
        )
    if verdict == "failed":
        return f"{lever} fails at every low rate {where}"
    target = "joint-centre errors" if primary[0] != HELDOUT else "held-out marker residual"
    if verdict == "no clear effect":
        return f"{lever} has no clear effect on the {target} at low rates {where}"
    return f"{lever}: no low-rate pair of successful solves to compare with the paper's {where}"


def _versus_spline(
    at_ref: pd.DataFrame, spline_row: pd.Series | None, primary: Sequence[str], ref_hz: str
) -> tuple[str, str]:
    """(this_run text, claim clause) of the variant against IK + spline at the reference rate."""
    if spline_row is None:
        return f"no successful {BASELINE_LABEL} at {ref_hz}", ""
    spline_values = ", ".join(
        f"{MEASURES[m][0]} {_value(float(spline_row[m]))} {MEASURES[m][1]}" for m in primary
    )
    if at_ref.empty or not _succeeded(at_ref["status"])[0]:
        return (
            f"vs {BASELINE_LABEL} at {ref_hz}: no converged solve ({BASELINE_LABEL}: {spline_values})",
            f"; it has no converged solve at {ref_hz} to set against {BASELINE_LABEL}",
        )
    row = at_ref.iloc[0]
    pieces, lower = [], []
    for m in primary:
        v, s = float(row[m]), float(spline_row[m])
        change = _ratio(v, s)
        pieces.append(f"{MEASURES[m][0]} {_value(v)} vs {_value(s)} {MEASURES[m][1]} ({_pct(change)})")
        if np.isfinite(change):
            lower.append((m, change < 0))
    text = f"vs {BASELINE_LABEL} at {ref_hz}: " + ", ".join(pieces)
    if not lower:
        return text, ""
    wins = [m for m, w in lower if w]
    if len(wins) == len(lower):
        return text + " (beats interpolation)", f"; it beats {BASELINE_LABEL} at {ref_hz}"
    if not wins:
        return text + " (does not beat interpolation)", f"; it does not beat {BASELINE_LABEL} at {ref_hz}"
    won = ", ".join(MEASURES[m][0] for m in wins)
    lost = ", ".join(MEASURES[m][0] for m, w in lower if not w)
    return (
        text + f" (beats interpolation on {won} only)",
        f"; it beats {BASELINE_LABEL} at {ref_hz} on the {won}, not the {lost}",
    )
