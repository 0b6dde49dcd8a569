"""The paper's findings, checked against this run: one row per claim, stated honestly.

Each row: ``claim`` (what the paper says, sections 4.1-4.3), ``paper`` (its words or number, quoted
briefly), ``this_run`` (what the same measure gives here), ``verdict`` (``agree``, ``disagree``,
``partly``, or ``no verdict`` where the run lacks what the claim needs or the claim does not apply
(the text "n/a" would read as a missing value in most table readers)).

Every verdict is decided on successful solves only.  A failure counts only when the solver itself
reported an iteration limit or infeasibility (:data:`COUNTED_FAILURES`), which the same config
gives on any machine; a solve stopped at the wall-time budget, or failing another way, gets no
verdict (:func:`failure_kind`), and the row says how many there were.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import PurePath
from typing import Any

import numpy as np
import pandas as pd

from armocap.io.readers import EXTENSIONS
from armocap.io.tables import residual_marker_names
from armocap.measures import format_rate
from armocap.names import (
    BASELINE,
    BODY_NAMES,
    GRID_OBJECTIVES,
    JOINT_NAMES,
    MARKER_FIT,
    MODEL_MARKERS,
    PAPER_EPSILON,
)

COUNTED_FAILURES: tuple[str, ...] = (
    "Maximum_Iterations_Exceeded",
    "Infeasible_Problem_Detected",
    "Restoration_Failed",
    "Diverging_Iterates",
)
"""Solver return statuses that count as a failure in the findings: the iteration budget
(``max_iter``, IPOPT's and sqpmethod's word for it) and infeasibility or divergence reported by the
solver.  They do not depend on the machine: the same config and data give them anywhere."""

TIME_BUDGET: tuple[str, ...] = ("Maximum_WallTime_Exceeded", "Maximum_CpuTime_Exceeded", "wall-time budget")
"""Marks of a solve stopped by a clock (IPOPT's statuses; armocap's own wall-time check appends
"wall-time budget" to the status).  A faster machine might have finished it: no verdict for it."""

PAPER_MARKER_FIT_TORQUE_RATIO = 1.75
"""Gail et al., section 4.1: the marker fit's torques reach up to 1.75 times the others'."""

PAPER_BEST_MIN_TORQUE_HZ = 12.5
"""Gail et al., section 4.3: minimal torque has the lowest error down to 12.5 Hz."""

LOW_RATE_HZ = 20.0
"""Gail et al., section 4.3: some constant-guess solves fail below 20 Hz."""

RESIDUAL_GROWTH = 1.5
"""Fig. 3 "grows over time": the mean residual of the last third of the nodes is at least 1.5 times
that of the first third (a wobble of a few tens of per cent is noise, not accumulation)."""

DIP = 0.1
"""Fig. 6 "periodic": the error at the included nodes is at least 10 % below that between them."""

MUCH_LESS = 0.5
"""Fig. 6 "much less affected": a dip at most half the smaller dip of the other two objectives."""

ELBOW_MARKERS: tuple[str, ...] = tuple(m for m in MODEL_MARKERS if m.startswith("el_"))
"""The paper's three markers around the elbow (Fig. 3); a trial's own set is checked on those of
them it has."""


def _trial_marker_count(residuals: Mapping[str, pd.DataFrame] | None) -> int:
    """The trial's number of model markers: the ``<marker>_res`` columns of its result tables (the
    marker fit's first), or the paper's six when no table is given."""
    for t in (residuals or {}).values():
        names = residual_marker_names(t)
        if names:
            return len(names)
    return len(MODEL_MARKERS)


KEYS = ["objective", "init", "rate_n"]


def _ok(df: pd.DataFrame) -> pd.DataFrame:
    return df[df["status"] == "success"]


def _verdict(flag: bool | None, partly: bool = False) -> str:
    if flag is None:
        return "no verdict"
    return "agree" if flag else ("partly" if partly else "disagree")


def _all_any(flags: list[bool]) -> str:
    """agree when every flag holds, partly when some do, disagree when none; no verdict without flags."""
    if not flags:
        return "no verdict"
    return _verdict(all(flags), partly=any(flags))


def failure_kind(status: object, return_status: object) -> str:
    """How a solve ended, for the findings: ``success``, ``failed`` (counted), ``budget`` or ``other``.

    ``failed``: the solver reported one of :data:`COUNTED_FAILURES` (machine-independent);
    ``budget``: a clock stopped it (:data:`TIME_BUDGET`), so a faster machine might have solved it;
    ``other``: any other failure (a failed re-check, an exception, a numerical stall), not a
    failure of the kind the paper reports.  ``budget`` and ``other`` get no verdict.
    """
    if status == "success":
        return "success"
    text = (
        ""
        if return_status is None or (isinstance(return_status, float) and np.isnan(return_status))
        else str(return_status)
    )
    if any(mark in text for mark in TIME_BUDGET):
        return "budget"
    if text.split(" ")[0] in COUNTED_FAILURES:
        return "failed"
    return "other"


def _kinds(rows: pd.DataFrame) -> pd.Series:
    ret = rows["return_status"] if "return_status" in rows else pd.Series(np.nan, index=rows.index)
    return pd.Series(
        [failure_kind(s, r) for s, r in zip(rows["status"], ret)], index=rows.index, dtype=object
    )


def _failure_text(rows: pd.DataFrame) -> str:
    """The failures of ``rows`` that get no verdict, with the solver's words for the other kind."""
    kinds = _kinds(rows)
    budget, other = int((kinds == "budget").sum()), int((kinds == "other").sum())
    parts = []
    if budget:
        parts.append(f"{budget} stopped at the wall-time budget")
    if other:
        ret = rows["return_status"] if "return_status" in rows else pd.Series("unknown", index=rows.index)
        words = sorted({str(r).split(" ")[0] for r in ret[kinds == "other"]})
        parts.append(
            f"{other} failed otherwise ({', '.join(words)}: not an iteration limit or infeasibility)"
        )
    return ("; " + " and ".join(parts) + ": no verdict for those") if parts else ""


def _ok_smoothness(
    smoothness: pd.DataFrame | None, errors: pd.DataFrame, marker_fit: Mapping[str, Any]
) -> pd.DataFrame:
    """The smoothness rows of converged solves only (the marker fit's by its stats.json)."""
    if smoothness is None or not len(smoothness) or not set(KEYS) <= set(smoothness.columns):
        return pd.DataFrame(columns=[*KEYS, "status"])
    status = errors[[*KEYS, "status"]].drop_duplicates(KEYS)
    sm = smoothness.merge(status, on=KEYS, how="left")
    sm.loc[sm["objective"] == MARKER_FIT, "status"] = marker_fit.get("status", "missing")
    return _ok(sm)


def _missing_text(
    lin_all: pd.DataFrame,
    objectives: tuple[str, ...],
    hz: Mapping[int, float],
    min_hz: float | None = None,
) -> str:
    """What a row on the reduced-rate linear-guess solves lacks: the rates or objectives the grid
    does not have, or the objectives whose solves all failed there; empty if none of these."""
    reduced = lin_all[lin_all["rate_n"] > 1]
    where = "the reduced rates"
    if min_hz is not None:
        reduced = reduced[[hz.get(int(n), 0.0) >= min_hz - 1e-9 for n in reduced["rate_n"]]]
        where = f"the reduced rates of {min_hz:g} Hz or more"
    if not len(reduced):
        return f"the grid has none of {where} (linear guess)"
    present = set(reduced["objective"])
    absent = [o for o in objectives if o not in present]
    failed = [
        o
        for o in objectives
        if o in present and not (reduced.loc[reduced["objective"] == o, "status"] == "success").any()
    ]
    parts = []
    if absent:
        parts.append(f"the grid has no {', '.join(absent)} solves at {where}")
    if failed:
        parts.append(f"every {', '.join(failed)} solve at {where} failed")
    return "; ".join(parts) + " (linear guess)" if parts else ""


def _rate_text(hz: Mapping[int, float], n: int) -> str:
    return f"{format_rate(hz[n])} Hz" if n in hz else f"n = {n}"


def trial_data_text(entry: Mapping[str, Any]) -> str:
    """What a trial's data are, for the findings (its config entry): ``a synthetic trial`` when it
    has a truth file (the synthetic trials', shipped or of a benchmark set), else the recording's
    format and file, e.g. ``the c3d recording ADL001.c3d``."""
    if entry.get("truth"):
        return "a synthetic trial"
    file = PurePath(str(entry.get("file", "")))
    kind = entry.get("format") or EXTENSIONS.get(file.suffix.lower(), "motion")
    return f"the {kind} recording {file.name}" if file.name else f"a {kind} recording"


def paper_findings(
    errors: pd.DataFrame,
    marker_fit: Mapping[str, Any],
    smoothness: pd.DataFrame | None = None,
    *,
    evolution: pd.DataFrame | None = None,
    residuals: Mapping[str, pd.DataFrame] | None = None,
    low_rate: int | None = None,
    trial_data: str = "this trial's data",
) -> pd.DataFrame:
    """The table "The paper's findings, checked" for one trial.

    Parameters
    ----------
    errors
        The trial's errors.tsv (:func:`armocap.analysis.metrics.grid_metrics`).
    marker_fit
        Its marker fit's stats.json.
    smoothness
        :func:`armocap.plots.paper.torque_smoothness` rows (``objective``, ``init``, ``rate_n``,
        ``dtau_rms_all``, ``tau_peak_*``, ``tau_dev_*``, ...), the marker fit's as objective
        ``marker_fit``; optional.
    evolution
        The trial's error_evolution.tsv (Fig. 6); optional.
    residuals
        Experiment (``marker_fit`` or a grid objective) -> its 100 Hz trajectory table with
        ``<marker>_res`` (m) per node (Fig. 3); optional.  Grid solves count only where errors.tsv
        says the (objective, linear, 1) solve succeeded, the marker fit where its stats do.
    low_rate
        The n of Figs. 6(b) and 7-9 (the paper: 12, 8.33 Hz); default the lowest rate.
    trial_data
        What the trial's data are (:func:`trial_data_text`), beside the paper's real recording.

    Every verdict uses successful solves only; a failure counts only when the solver reported one
    of :data:`COUNTED_FAILURES`; a solve stopped by a clock gets no verdict (:func:`failure_kind`).
    """
    rows: list[dict[str, str]] = []
    grid = errors[errors["objective"] != BASELINE]
    hz = {int(n): float(h) for n, h in zip(errors["rate_n"], errors["rate_hz"])}
    rates = sorted(hz)
    low = int(low_rate) if low_rate is not None else (max(rates) if rates else 1)
    smooth = _ok_smoothness(smoothness, errors, marker_fit)

    def row(claim: str, paper: str, this_run: str, verdict: str) -> None:
        rows.append({"claim": claim, "paper": paper, "this_run": this_run, "verdict": verdict})

    lin_all = grid[grid["init"] == "linear"]
    lin = _ok(lin_all[lin_all["rate_n"] > 1])

    # 1. epsilon
    eps = float(marker_fit.get("epsilon", np.nan))
    s = float(marker_fit.get("marker_residual_sum", np.nan))
    slack = float(marker_fit.get("epsilon_slack", 0.0) or 0.0)
    n_nodes = int(marker_fit.get("n_steps", 49)) + 1
    # the trial's RMS over its own markers (of the weighted residuals, sqrt(w_j) r_kj, when the
    # markers weigh other than 1); the paper's over its six markers and 50 samples
    rms_mm = 1000 * np.sqrt(s / max(1, _trial_marker_count(residuals) * n_nodes))
    paper_rms_mm = 1000 * np.sqrt(PAPER_EPSILON / (len(MODEL_MARKERS) * 50))
    n1 = _ok(grid[grid["rate_n"] == 1])
    used = n1["epsilon"].to_numpy(dtype=float) if "epsilon" in n1 else np.array([])
    if marker_fit.get("status") == "success" and np.isfinite(eps) and np.isfinite(s):
        follows = bool(np.isclose(eps, (1.0 + slack) * s, rtol=1e-9, atol=0.0))
        grid_uses = bool(np.isclose(used, eps, rtol=1e-9, atol=0.0).all())
        row(
            "The marker fit's residual sum gives the bound epsilon of eq. 5",
            f"epsilon = {PAPER_EPSILON} m^2, the marker fit's residual, is the bound of eq. 5 "
            f"(real recording, 50 samples: {paper_rms_mm:.1f} mm RMS)",
            f"residual sum {s:.4g} m^2, epsilon = {eps:.4g} m^2 "
            f"{'=' if follows else '!='} (1 + {slack:g}) x the sum; the {len(used)} converged 100 Hz solves "
            f"{'use' if grid_uses else 'do not all use'} it (different data: {trial_data} with "
            f"{rms_mm:.1f} mm RMS residual)",
            _verdict(follows and grid_uses, partly=follows or grid_uses),
        )
    else:
        row(
            "The marker fit's residual sum gives the bound epsilon of eq. 5",
            f"epsilon = {PAPER_EPSILON} m^2",
            f"the marker fit did not converge ({marker_fit.get('return_status', 'missing')})",
            "no verdict",
        )

    # 2. iteration ratios
    it_mf = marker_fit.get("iterations") if marker_fit.get("status") == "success" else None
    feas = n1[n1["objective"] == "feasible"]["iterations"]
    torq = n1[n1["objective"].isin(["min_torque", "min_torque_change"])]["iterations"]
    if it_mf and len(feas) and len(torq):
        r_f = it_mf / max(1.0, float(feas.mean()))
        r_t = it_mf / max(1.0, float(torq.mean()))
        agree = 10 <= r_f <= 40 and 5 <= r_t <= 20
        row(
            "The marker fit (soft constraints) is by far the least efficient",
            "approximately 20 times more iterations than the feasible solution, 10 times more than "
            "the torque solutions (SQP)",
            f"marker fit {it_mf} iterations: {r_f:.2f}x feasible, {r_t:.2f}x the torque solves (IPOPT; "
            "initialised at the IK poses, which already solve the marker fit up to q0)",
            _verdict(agree),
        )
    else:
        row(
            "The marker fit (soft constraints) is by far the least efficient",
            "approximately 20 / 10 times the iterations",
            "missing or failed solves",
            "no verdict",
        )

    # 3. the marker fit's torques: jerky and larger
    mf_s = smooth[smooth["objective"] == MARKER_FIT]
    mt_s = smooth[
        (smooth["objective"] == "min_torque") & (smooth["init"] == "linear") & (smooth["rate_n"] == 1)
    ]
    joints = [j for j in JOINT_NAMES if f"tau_peak_{j}" in smooth.columns]
    if len(mf_s) and len(mt_s) and joints and "dtau_rms_all" in smooth.columns:
        a, b = mf_s.iloc[0], mt_s.iloc[0]
        jerky = bool(a["dtau_rms_all"] > b["dtau_rms_all"])
        ratios = {j: float(a[f"tau_peak_{j}"] / b[f"tau_peak_{j}"]) for j in joints}
        top = max(ratios, key=ratios.get)
        r = ratios[top]
        larger = r > 1.0
        near = r <= 2 * PAPER_MARKER_FIT_TORQUE_RATIO
        row(
            "The marker fit's torques are jerky and larger than those of the torque-minimising solve",
            f"more jerky, absolute values up to {PAPER_MARKER_FIT_TORQUE_RATIO} times larger (Figs. 7-9)",
            f"RMS torque rate {a['dtau_rms_all']:.3g} vs {b['dtau_rms_all']:.3g} N m/s (min torque, 100 Hz); "
            "peak |tau| ratio "
            + ", ".join(f"{j} {v:.2f}" for j, v in ratios.items())
            + f" (largest {r:.2f}, {top}"
            + ("" if near else f"; more than twice the paper's {PAPER_MARKER_FIT_TORQUE_RATIO}")
            + ")",
            "agree" if jerky and larger and near else ("disagree" if not jerky and not larger else "partly"),
        )
    else:
        row(
            "The marker fit's torques are jerky and larger than those of the torque-minimising solve",
            f"up to {PAPER_MARKER_FIT_TORQUE_RATIO} times larger",
            "missing the converged marker fit or 100 Hz min torque solve, or their torques",
            "no verdict",
        )

    # 4. Fig. 3: residuals dominated by the elbow markers, growing over time
    ok_n1 = set(n1.loc[n1["init"] == "linear", "objective"])
    usable = {
        name: t
        for name, t in (residuals or {}).items()
        if (name == MARKER_FIT and marker_fit.get("status") == "success") or name in ok_n1
    }
    parts, dominated, grows = [], [], []
    moot = False  # a table whose markers cannot tell elbow from other markers
    for name, t in usable.items():
        markers = list(residual_marker_names(t))
        elbow = [m for m in markers if m in ELBOW_MARKERS]  # the paper's elbow markers the trial has
        if markers and (not elbow or len(elbow) == len(markers)):
            moot = True  # no elbow marker, or nothing else: "dominated by the elbow markers" is moot
            continue
        if not markers:
            continue
        res = t[[f"{m}_res" for m in markers]].to_numpy(dtype=float)
        rms = np.sqrt(np.nanmean(res**2, axis=0))
        top = {markers[i] for i in np.argsort(-rms)[: len(elbow)]}
        per_node = np.nanmean(res, axis=1)
        third = max(1, len(per_node) // 3)
        growth = float(np.nanmean(per_node[-third:]) / np.nanmean(per_node[:third]))
        dominated.append(top == set(elbow))
        grows.append(growth >= RESIDUAL_GROWTH)
        parts.append(
            f"{name}: largest RMS {', '.join(sorted(top, key=lambda m: -rms[markers.index(m)]))}, "
            f"last third / first third {growth:.2f}"
        )
    if parts:
        both = [d and g for d, g in zip(dominated, grows)]
        verdict = (
            "agree" if all(both) else ("disagree" if not any(dominated) and not any(grows) else "partly")
        )
    else:
        verdict = "no verdict"
    row(
        "Fig. 3: the residuals are dominated by the elbow markers and grow over time",
        "most dominant errors for the three markers around the elbow, accumulating from the start to "
        "the end of the motion (100 Hz)",
        "; ".join(parts) + f" (grows: ratio >= {RESIDUAL_GROWTH})"
        if parts
        else (
            f"the trial's marker set has none of the paper's elbow markers ({', '.join(ELBOW_MARKERS)}) "
            "or no other marker"
            if moot
            else "missing residuals"
        ),
        verdict,
    )

    # 5. constant initial guess fails below 20 Hz
    const = grid[grid["init"] == "constant"]
    if len(const):
        below = const[const["rate_hz"] < LOW_RATE_HZ - 1e-9]
        kinds = _kinds(below)
        n_fail = int((kinds == "failed").sum())
        unknown = int(kinds.isin(["budget", "other"]).sum())
        row(
            "With a piecewise-constant initial guess some solves fail below 20 Hz",
            "some simulation experiments have failed below 20 Hz when using a piecewise constant "
            "initialisation (Fig. 4)",
            f"{n_fail} of {len(below)} constant-guess solves below 20 Hz failed (iteration limit or "
            f"infeasibility reported by the solver){_failure_text(below)}",
            "agree" if n_fail else ("no verdict" if unknown else "disagree"),
        )
    else:
        row(
            "With a piecewise-constant initial guess some solves fail below 20 Hz",
            "some failed below 20 Hz (Fig. 4)",
            "no constant-guess solves",
            "no verdict",
        )

    # 6. linear converges more often and with smaller errors
    if len(const) and len(lin_all):
        k_lin, k_con = _kinds(lin_all), _kinds(const)
        f_lin, f_con = int((k_lin == "failed").sum()), int((k_con == "failed").sum())
        both = lin_all.merge(const, on=["objective", "rate_n"], suffixes=("_lin", "_con"))
        both = both[
            (both["status_lin"] == "success") & (both["status_con"] == "success") & (both["rate_n"] > 1)
        ]
        smaller = float((both["error_mean_lin"] < both["error_mean_con"]).mean()) if len(both) else np.nan
        feas_both = both[both["objective"] == "feasible"]
        feas_gain = (
            float((feas_both["error_mean_con"] - feas_both["error_mean_lin"]).mean())
            if len(feas_both)
            else np.nan
        )
        more_often = f_lin < f_con  # with no constant-guess failure, "more often" is not shown
        lower = bool(smaller > 0.5)
        row(
            "Linear interpolation converges more often and gives smaller errors, above all for the feasible solution",
            "linear interpolation enables convergence at very low rates and reduces the overall errors, "
            "particularly for the feasible solution (Figs. 4, 5)",
            f"failures (iteration limit, infeasibility) linear {f_lin}/{len(lin_all)}, constant "
            f"{f_con}/{len(const)}{_failure_text(pd.concat([lin_all, const]))}; linear error smaller in "
            f"{100 * smaller:.0f} % of the {len(both)} pairs of converged solves; feasible: constant minus "
            f"linear error {feas_gain:.3g} on average",
            _verdict(more_often and lower, partly=more_often or lower),
        )
    else:
        row(
            "Linear interpolation converges more often and gives smaller errors, above all for the feasible solution",
            "linear interpolation enables convergence and reduces the errors (Figs. 4, 5)",
            "needs solves with both initial guesses",
            "no verdict",
        )

    piv = lin.pivot_table(index="rate_n", columns="objective", values="error_mean")
    # 7. feasible above the physiological ones; 9. min torque most accurate down to 12.5 Hz
    if set(GRID_OBJECTIVES) <= set(piv.columns):
        full = piv.dropna()
        above = full["feasible"] > full[["min_torque", "min_torque_change"]].max(axis=1)
        row(
            "The feasible solution's error is consistently above the physiological ones",
            "the error of the feasible solution is consistently higher than the error of the solutions "
            "including a physiological cost function term (Fig. 5)",
            f"feasible above both at {int(above.sum())} of {len(full)} reduced rates (linear guess, "
            "rates where all three converged)",
            _verdict(bool(above.all()), partly=bool(above.mean() > 0.5)) if len(full) else "no verdict",
        )
    else:
        full = pd.DataFrame()
        row(
            "The feasible solution's error is consistently above the physiological ones",
            "consistently higher (Fig. 5)",
            _missing_text(lin_all, GRID_OBJECTIVES, hz) or "missing successful solves",
            "no verdict",
        )

    # 8. feasible: the last two rates fail
    feas_lin = lin_all[lin_all["objective"] == "feasible"].sort_values("rate_n")
    if len(feas_lin) >= 3:
        last2 = feas_lin.tail(2)
        kinds = _kinds(last2)
        n_fail = int((kinds == "failed").sum())
        unknown = int(kinds.isin(["budget", "other"]).sum())
        verdict = {2: "agree", 1: "partly"}.get(n_fail, "no verdict" if unknown else "disagree")
        row(
            "The feasible solution fails at the two lowest rates (linear guess)",
            "below 20 Hz, errors and standard deviations of the feasible solution increase significantly "
            "and the last two simulations even fail (Fig. 5)",
            f"{n_fail} of the 2 lowest rates ("
            + ", ".join(_rate_text(hz, int(n)) for n in last2["rate_n"])
            + f") failed{_failure_text(last2)}",
            verdict,
        )
    else:
        row(
            "The feasible solution fails at the two lowest rates (linear guess)",
            "the last two fail",
            "fewer than three rates",
            "no verdict",
        )

    # 9. min torque most accurate down to 12.5 Hz
    if len(full):
        upto = full[[hz.get(int(n), 0.0) >= PAPER_BEST_MIN_TORQUE_HZ - 1e-9 for n in full.index]]
        best = upto.idxmin(axis=1) == "min_torque"
        row(
            "Minimal torque is the most accurate down to about 12.5 Hz",
            "minimal torque shows the lowest error until 12.5 Hz, then starts to increase (Fig. 5)",
            f"min torque lowest at {int(best.sum())} of {len(upto)} reduced rates from "
            f"{PAPER_BEST_MIN_TORQUE_HZ:g} Hz up; lowest at: "
            + ", ".join(f"{_rate_text(hz, int(n))} {o}" for n, o in upto.idxmin(axis=1).items()),
            _verdict(bool(best.all()), partly=bool(best.mean() > 0.5)) if len(upto) else "no verdict",
        )
    else:
        row(
            "Minimal torque is the most accurate down to about 12.5 Hz",
            "lowest error until 12.5 Hz",
            _missing_text(lin_all, GRID_OBJECTIVES, hz)
            or "no reduced rate at which all three objectives converged (linear guess)",
            "no verdict",
        )

    # 10. min torque fails at the lowest rate
    mt_lin = lin_all[lin_all["objective"] == "min_torque"].sort_values("rate_n")
    if len(mt_lin) >= 2:
        last = mt_lin.tail(1)
        kind = _kinds(last).iloc[0]
        n = int(last["rate_n"].iloc[0])
        said = last["return_status"].iloc[0] if "return_status" in last else "-"
        row(
            "Minimal torque fails at the lowest rate (linear guess)",
            "fails for the last simulation at 7.69 Hz (Fig. 5)",
            f"min torque at {_rate_text(hz, n)}: {last['status'].iloc[0]} ({said})"
            + (
                ": no verdict for a solve stopped by a clock or failing otherwise"
                if kind in ("budget", "other")
                else ""
            ),
            {"failed": "agree", "success": "disagree"}.get(kind, "no verdict"),
        )
    else:
        row(
            "Minimal torque fails at the lowest rate (linear guess)",
            "fails at 7.69 Hz",
            "fewer than two rates",
            "no verdict",
        )

    # 11. min torque change converges at every rate
    mtc = lin_all[lin_all["objective"] == "min_torque_change"]
    if len(mtc):
        kinds = _kinds(mtc)
        n_ok, n_fail = int((kinds == "success").sum()), int((kinds == "failed").sum())
        mtc_c = const[const["objective"] == "min_torque_change"]
        extra = (
            f"; constant guess {int((mtc_c['status'] == 'success').sum())}/{len(mtc_c)}" if len(mtc_c) else ""
        )
        row(
            "Minimal torque change converges at every rate",
            "minimal torque change successfully converges for all experiments (Fig. 5)",
            f"{n_ok} of {len(mtc)} rates converged (linear guess){_failure_text(mtc)}{extra}",
            "agree" if n_ok == len(mtc) else ("disagree" if n_fail else "no verdict"),
        )
    else:
        row(
            "Minimal torque change converges at every rate",
            "converges for all experiments",
            "no linear-guess solves",
            "no verdict",
        )

    # 12. min torque change: a comparably small error increase at the lowest rates
    ref_candidates = [n for n in piv.index if hz.get(int(n), 0.0) >= PAPER_BEST_MIN_TORQUE_HZ - 1e-9]
    if "min_torque_change" in piv.columns and ref_candidates:
        n_ref = max(ref_candidates)
        e_mtc = piv["min_torque_change"]
        parts, flags = [], []
        for o in ("feasible", "min_torque"):
            if o not in piv.columns:
                continue
            common = [
                n for n in piv.index if n > n_ref and np.isfinite(piv.at[n, o]) and np.isfinite(e_mtc[n])
            ]
            if not common or not np.isfinite(piv.at[n_ref, o]) or not np.isfinite(e_mtc[n_ref]):
                continue
            inc_m = float(e_mtc[common].max() - e_mtc[n_ref])
            inc_o = float(piv.loc[common, o].max() - piv.at[n_ref, o])
            flags.append(inc_m < inc_o)
            parts.append(f"min torque change {inc_m:.3g} vs {o} {inc_o:.3g} (over {len(common)} rates)")
        row(
            "Minimal torque change's error grows only a little at the lowest rates",
            "shows a comparably small error increase even at the lowest measurement frequencies (Fig. 5)",
            f"largest error increase below {_rate_text(hz, int(n_ref))}, over the converged rates of both: "
            + "; ".join(parts)
            if parts
            else "no converged low-rate solves to compare",
            _all_any(flags),
        )
    else:
        row(
            "Minimal torque change's error grows only a little at the lowest rates",
            "comparably small error increase",
            _missing_text(lin_all, ("min_torque_change",), hz)
            if "min_torque_change" not in piv.columns
            else _missing_text(lin_all, (), hz, min_hz=PAPER_BEST_MIN_TORQUE_HZ)
            or f"every solve at the reduced rates of {PAPER_BEST_MIN_TORQUE_HZ:g} Hz or more failed (linear guess)",
            "no verdict",
        )

    # 13. Fig. 6: periodic error, lower at the included measurements
    dips: dict[str, float] = {}
    if evolution is not None and len(evolution) and low > 1:
        ok_keys = set(map(tuple, _ok(grid)[KEYS].astype(object).to_numpy().tolist()))
        for o in GRID_OBJECTIVES:
            if (o, "linear", low) not in ok_keys:
                continue
            g = evolution[
                (evolution["objective"] == o) & (evolution["init"] == "linear") & (evolution["rate_n"] == low)
            ]
            k, e = g["k"].to_numpy(dtype=int), g["error"].to_numpy(dtype=float)
            at, between = (k % low == 0) & (k > 0), k % low != 0
            if at.any() and between.any() and np.nanmean(e[between]) > 0:
                dips[o] = 1.0 - float(np.nanmean(e[at]) / np.nanmean(e[between]))
    if set(GRID_OBJECTIVES) <= set(dips):
        periodic = [dips[o] >= DIP for o in ("feasible", "min_torque")]
        much_less = dips["min_torque_change"] <= MUCH_LESS * min(dips["feasible"], dips["min_torque"])
        verdict = "agree" if all(periodic) and much_less else ("disagree" if not any(periodic) else "partly")
        this_run = (
            f"{_rate_text(hz, low)}, linear guess: error at the included nodes below that between them by "
            + ", ".join(f"{o} {100 * d:.0f} %" for o, d in dips.items())
            + f" (periodic: >= {100 * DIP:.0f} %; much less affected: at most {MUCH_LESS:g} x the others')"
        )
    else:
        verdict, this_run = "no verdict", "missing the converged low-rate solves or their per-node errors"
    row(
        "Fig. 6: the per-node error is periodic with the measurement interval",
        "the error becomes lower around measurement points, most for feasible, clearly for min torque; "
        "min torque change much less affected (Fig. 6(b), 8.33 Hz)",
        this_run,
        verdict,
    )

    # 14. smoothest torques (converged solves)
    sm = smooth[smooth["init"] == "linear"] if "init" in smooth.columns else smooth
    parts, flags = [], []
    if "dtau_rms_all" in sm.columns:
        for n, g in sm[sm["objective"].isin(GRID_OBJECTIVES)].groupby("rate_n"):
            g = g.set_index("objective")
            if "min_torque_change" in g.index and len(g) > 1:
                flags.append(g["dtau_rms_all"].idxmin() == "min_torque_change")
                parts.append(
                    f"{_rate_text(hz, int(n))}: "
                    + ", ".join(f"{o} {v:.3g}" for o, v in g["dtau_rms_all"].items())
                )
    row(
        "The minimal-torque-change torques are the smoothest",
        "with reduced rate feasible and minimal torque show jerky torque changes, minimal torque change "
        "smooth ones (Figs. 7-9)",
        "RMS torque rate (N m/s), converged solves, linear guess: " + "; ".join(parts)
        if parts
        else "missing",
        _all_any(flags),
    )

    # 15. torques change least with the rate
    dev = {}
    if "tau_dev_all" in sm.columns:
        ref_ok = set(sm.loc[sm["rate_n"] == 1, "objective"])
        at_low = sm[(sm["rate_n"] == low) & sm["objective"].isin(ref_ok)].set_index("objective")
        dev = {o: at_low.loc[o] for o in GRID_OBJECTIVES if o in at_low.index}
    if "min_torque_change" in dev and len(dev) > 1 and low > 1:
        m = dev["min_torque_change"]["tau_dev_all"]
        flags = [bool(m < d["tau_dev_all"]) for o, d in dev.items() if o != "min_torque_change"]
        wrist = ", ".join(f"{o} {d.get('tau_dev_wrist', np.nan):.3g}" for o, d in dev.items())
        row(
            "The minimal-torque-change torques change least with the rate",
            "from 100 to 8.33 Hz the feasible and minimal torque torques change more significantly than "
            "minimal torque change's, most visibly at the wrist (Figs. 7-9)",
            f"RMS change of the torques from 100 Hz to {_rate_text(hz, low)} relative to their 100 Hz RMS: "
            + ", ".join(f"{o} {d['tau_dev_all']:.3g}" for o, d in dev.items())
            + f"; wrist: {wrist}",
            _all_any(flags),
        )
    else:
        row(
            "The minimal-torque-change torques change least with the rate",
            "change least from 100 to 8.33 Hz",
            "missing converged solves at 100 Hz and the low rate, or their torques",
            "no verdict",
        )

    # 16. (beyond the paper) physics and a cost against plain interpolation
    row(*_beats_interpolation(errors, lin))
    return pd.DataFrame(rows)


def _beats_interpolation(errors: pd.DataFrame, lin: pd.DataFrame) -> tuple[str, str, str, str]:
    """Min torque change (linear guess) against the ik_spline baseline at each reduced rate.

    Against the truth where errors.tsv has it: the mean of the elbow and wrist centres' errors
    (mm) and, where there are orientation columns, the mean of the three segments' orientation
    errors (deg), both lower to count; else against each method's own 100 Hz result (error_mean).
    """
    claim = "(beyond the paper) Physics and a physiological cost beat plain interpolation of the IK poses"
    paper = (
        "biomechanical simulation can compensate for low measurement update rates (section 4.3; "
        "not compared with interpolation)"
    )
    base = errors[
        (errors["objective"] == BASELINE) & (errors["rate_n"] > 1) & (errors["status"] == "success")
    ]
    base = base.set_index("rate_n")
    mtc = lin[lin["objective"] == "min_torque_change"].set_index("rate_n")
    common = mtc.index.intersection(base.index)
    pos_cols = ["elbow_err_mean_mm", "wrist_err_mean_mm"]
    ori_cols = [f"{b}_ori_mean_deg" for b in BODY_NAMES]
    truth = set(pos_cols) <= set(errors.columns) and bool(errors[pos_cols].notna().any().all())
    has_ori = set(ori_cols) <= set(errors.columns) and bool(errors[ori_cols].notna().any().all())
    if not len(common):
        return claim, paper, "missing converged solves or the baseline", "no verdict"
    if truth:

        def score(t: pd.DataFrame, cols: list[str]) -> pd.Series:
            return t.loc[common, cols].astype(float).mean(axis=1)

        pos = score(mtc, pos_cols) < score(base, pos_cols)
        flags = pos.copy()
        text = (
            "against the truth: min torque change below the spline in joint-centre error at "
            f"{int(pos.sum())}/{len(common)} reduced rates"
        )
        if has_ori:
            ori = score(mtc, ori_cols) < score(base, ori_cols)
            flags = pos & ori
            text += f", in orientation error at {int(ori.sum())}/{len(common)}, in both at {int(flags.sum())}"
        means = []
        for o, t in (("min_torque_change", mtc.loc[common]), (BASELINE, base.loc[common])):
            m = f"{o} {t[pos_cols].astype(float).mean(axis=1).mean():.2f} mm"
            if has_ori:
                m += f", {t[ori_cols].astype(float).mean(axis=1).mean():.2f} deg"
            means.append(m)
        text += " (mean over these rates: " + "; ".join(means) + ")"
    else:
        flags = mtc.loc[common, "error_mean"] < base.loc[common, "error_mean"]
        text = (
            f"min torque change below the spline at {int(flags.sum())}/{len(common)} reduced rates "
            "(error against each method's own 100 Hz result; no truth)"
        )
    return claim, paper, text, _all_any([bool(f) for f in flags])
