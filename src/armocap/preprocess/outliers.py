"""Outliers in time: samples of a position series that no physical motion reaches from its
neighbours.

A marker that a camera system mis-reconstructs for one or a few samples (a ghost marker, a
reflection, a cluster label given to the wrong blob) leaves a spike: the acceleration at the
spike is far beyond anything else in the series, and after the spike the marker is back on its
path.  The swap check (:mod:`armocap.preprocess.swaps`) sees such a spike only when the marker is
in a pair on one segment; a single hand marker is in none.  This check looks at every series on
its own.

The acceleration of a valid sample is the central second difference over its nearest valid
neighbours (``2 ((x+ - x) / h+ - (x - x-) / h-) / (h- + h+)``, m/s^2, its norm).  A series' bound
is derived from the series itself and floored by physics::

    bound = max(min_acceleration, factor * q95(|a|))

where ``q95`` is the 95th percentile of the series' accelerations (unmoved by a few spikes:
each spike touches three samples), ``factor`` how far beyond it a sample may go, and
``min_acceleration`` an acceleration that fast human arm motion reaches, below which nothing is
called an outlier.  A sample is removed where an acceleration exceeds the bound and removing it
(rather than one of its neighbours) brings the accelerations around it back within the bound,
and only where what is removed is a spike: at most ``max_run`` consecutive samples off a path
that goes on where it was heading.  A marker that moved to a new place and stayed (a swap of
labels, a marker given to another) is a step, not a spike: it is left for the swap check to
name first (two labels that exchanged places).  This repeats until no acceleration exceeds the
bound but a step's.  Removed samples become gaps, filled or refused like any gap
(``cleaning.max_gap``).  Finally (:func:`check_speeds`) a step in the window is refused: one
faster than ``max_speed``, a cap above any arm's motion, as such, any other whose acceleration
stays beyond the bound as a jump that no spike explains.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from armocap.errors import DataError

if TYPE_CHECKING:
    from armocap.config import OutlierSettings, TrialConfig
    from armocap.preprocess.record import CleaningReport

_log = logging.getLogger(__name__)  # under 'armocap': the step's log (armocap.pipeline.logs)

QUANTILE = 0.95
"""The quantile of a series' accelerations that its bound is a multiple of."""

LOCAL = 3
"""Valid samples on each side of a removal over which its effect is judged."""

SPEED_RATIO = 5.0
"""A step beyond ``max_speed`` is refused only when it is also this many times the series' 95th
percentile step speed: a wrong length unit (every speed 1000 times) is for the personalisation
to name, not a jump."""


@dataclass(frozen=True)
class SeriesCheck:
    """The outlier check of one series: its bound and what was found."""

    bound: float  # m/s^2
    q95: float  # m/s^2, the 95th percentile of its accelerations
    max_acceleration: float  # m/s^2, the largest after the removals
    removed: tuple[int, ...]  # frames removed as outliers
    peaks: tuple[float, ...]  # their accelerations (m/s^2), in the order of removed
    steps: tuple[int, ...] = ()  # frames beyond the bound that no spike explains (a jump that stays)
    step_peaks: tuple[float, ...] = ()  # their accelerations (m/s^2)


def accelerations(x: np.ndarray, idx: np.ndarray, rate: float) -> np.ndarray:
    """Acceleration norms (m/s^2) of the samples ``idx[1:-1]`` over their neighbours in ``idx``.

    Parameters
    ----------
    x
        Shape (n, 3), m.
    idx
        Increasing frame indices of valid samples (at least 3 for any result).
    rate
        Hz.
    """
    if idx.size < 3:
        return np.zeros(0)
    h_before = (idx[1:-1] - idx[:-2]) / rate
    h_after = (idx[2:] - idx[1:-1]) / rate
    v_before = (x[idx[1:-1]] - x[idx[:-2]]) / h_before[:, None]
    v_after = (x[idx[2:]] - x[idx[1:-1]]) / h_after[:, None]
    a = 2.0 * (v_after - v_before) / (h_before + h_after)[:, None]
    return np.linalg.norm(a, axis=1)


def _local_peak(x: np.ndarray, idx: np.ndarray, rate: float, centre: int, ignored: np.ndarray) -> float:
    """The largest acceleration among the valid samples within ``LOCAL`` of position ``centre``
    of ``idx`` (positions into idx), the ``ignored`` frames' left out; 0 where none is defined."""
    lo, hi = max(0, centre - LOCAL - 1), min(idx.size, centre + LOCAL + 2)
    a = accelerations(x, idx[lo:hi], rate)
    a[ignored[idx[lo + 1 : hi - 1]]] = 0.0
    return float(a.max()) if a.size else 0.0


def _is_spike(x: np.ndarray, kept: np.ndarray, run: list[int], rate: float, bound: float) -> bool:
    """Whether the run of frames ``run`` (consecutive) is a spike off the path of the samples
    ``kept`` (valid, the run's frames not among them) rather than a step onto a new one.

    Across a spike the path goes on where it was heading; across a step it does not.  With p and
    q the kept samples around the run, the path's jump is ``|x_q - x_p - v (q - p) / rate|`` (v
    the mean velocity just before p and just after q) and the run's departure the largest
    distance of its samples from the line x_p..x_q: a spike departs further than the path jumps,
    and by more than the bound allows (a departure h between samples one step apart is an
    acceleration of 2 h rate^2).  A run at an end of the series has one side only and counts as
    a spike.
    """
    before = kept[kept < run[0]]
    after = kept[kept > run[-1]]
    if before.size == 0 or after.size == 0:
        return True
    p, q = int(before[-1]), int(after[0])
    s = (np.asarray(run) - p) / (q - p)
    line = x[p] + s[:, None] * (x[q] - x[p])
    departure = float(np.linalg.norm(x[run] - line, axis=1).max())
    velocities = []
    if before.size >= 2:
        velocities.append((x[p] - x[before[-2]]) * rate / (p - before[-2]))
    if after.size >= 2:
        velocities.append((x[after[1]] - x[q]) * rate / (after[1] - q))
    v = np.mean(velocities, axis=0) if velocities else np.zeros(3)
    jump = float(np.linalg.norm(x[q] - x[p] - v * (q - p) / rate))
    return departure > jump and 2.0 * departure * rate**2 > bound


def _run_of(frames: list[int], removed: dict[int, float]) -> list[int]:
    """The consecutive frames around ``frames`` (consecutive) that are removed, with them."""
    lo, hi = frames[0], frames[-1]
    if hi - lo + 1 != len(frames):
        return list(range(lo, hi + 1)) * 2  # not consecutive: never a spike (too long)
    while lo - 1 in removed:
        lo -= 1
    while hi + 1 in removed:
        hi += 1
    return list(range(lo, hi + 1))


def _candidate_runs(worst: int, size: int, max_run: int) -> list[list[int]]:
    """Positions (into the valid samples) of the runs of 1..max_run consecutive samples that hold
    the worst sample or one of its neighbours, shortest first."""
    out: list[list[int]] = []
    for length in range(1, max_run + 1):
        for start in range(worst - length, worst + 2):
            run = list(range(start, start + length))
            if (
                run[0] >= 0
                and run[-1] < size
                and run not in out
                and not (run[-1] < worst - 1 or run[0] > worst + 1)
            ):
                out.append(run)
    return out


def check_series(x: np.ndarray, rate: float, settings: OutlierSettings) -> SeriesCheck:
    """Find the outliers of one series (see the module docstring).

    The worst acceleration beyond the bound is resolved first: of the runs of 1..``max_run``
    consecutive samples that hold the sample or a neighbour and whose removal leaves a spike
    (:func:`_is_spike`) of at most ``max_run`` samples, the shortest whose removal brings the
    accelerations around it within the bound (of equals, the one that leaves them smallest;
    where none does, the one that leaves them smallest).  Where none
    does, the acceleration is a step's and is left for the swap check and the speed cap.

    Parameters
    ----------
    x
        Shape (n, 3), m, a row NaN where missing.  Not changed.
    rate
        Hz.
    settings
        ``factor``, ``min_acceleration`` (m/s^2) and ``max_run`` (samples).
    """
    valid = np.isfinite(x).all(axis=1)
    idx = np.flatnonzero(valid)
    a = accelerations(x, idx, rate)
    q95 = float(np.quantile(a, QUANTILE)) if a.size else 0.0
    bound = max(settings.min_acceleration, settings.factor * q95)
    removed: dict[int, float] = {}
    ignored = np.zeros(len(x), dtype=bool)  # frames whose acceleration is a step's
    step_peaks: dict[int, float] = {}
    current = idx
    for _ in range(2 * idx.size):  # each pass removes or sets aside a sample, or ends
        if current.size < 5:
            break
        a = accelerations(x, current, rate)
        a[ignored[current[1:-1]]] = 0.0
        worst = int(np.argmax(a)) + 1  # position in current
        peak = float(a[worst - 1])
        if peak <= bound:
            break
        best: list[int] = []
        best_key: tuple[bool, int, float] = (True, settings.max_run + 1, np.inf)
        for run_pos in _candidate_runs(worst, current.size, settings.max_run):
            frames = [int(f) for f in current[run_pos]]
            trial = np.delete(current, run_pos)
            run = _run_of(frames, removed)
            if len(run) > settings.max_run or not _is_spike(x, trial, run, rate, bound):
                continue
            after = _local_peak(x, trial, rate, min(run_pos[0], trial.size - 1), ignored)
            key = (after > bound, len(run_pos), after)  # what resolves it, shortest, then smallest
            if key < best_key:
                best, best_key = run_pos, key
        if not best:
            ignored[current[worst]] = True
            step_peaks[int(current[worst])] = peak
            continue
        for f in current[best]:
            removed[int(f)] = peak
        current = np.delete(current, best)
    frames = sorted(removed)
    final = np.setdiff1d(idx, np.asarray(frames, dtype=int))
    a = accelerations(x, final, rate)
    return SeriesCheck(
        bound=bound,
        q95=q95,
        max_acceleration=float(a.max()) if a.size else 0.0,
        removed=tuple(frames),
        peaks=tuple(removed[f] for f in frames),
        steps=tuple(sorted(step_peaks)),
        step_peaks=tuple(step_peaks[f] for f in sorted(step_peaks)),
    )


def _step_speeds(x: np.ndarray, rate: float, first: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The frames of the valid samples of ``x`` (offset by ``first``) and the speed (m/s) of each
    step between consecutive ones (a gap is stepped over: the distance over the gap's time)."""
    idx = first + np.flatnonzero(np.isfinite(x).all(axis=1))
    if idx.size < 2:
        return idx, np.zeros(0)
    return idx, np.linalg.norm(np.diff(x[idx - first], axis=0), axis=1) * rate / np.diff(idx)


def fastest_step(x: np.ndarray, rate: float, first: int, last: int) -> tuple[float, int, int]:
    """The fastest step (m/s) between consecutive valid samples of ``x[first:last + 1]`` (a gap is
    stepped over, its speed the distance over the gap's time) and its two frames; (0, -1, -1)
    without two valid samples."""
    idx, steps = _step_speeds(x[first : last + 1], rate, first)
    if not steps.size:
        return 0.0, -1, -1
    k = int(np.argmax(steps))
    return float(steps[k]), int(idx[k]), int(idx[k + 1])


def remove_outliers(
    raw: dict[str, np.ndarray],
    names: list[str],
    labels: dict[str, str],
    times: np.ndarray,
    rate: float,
    window: tuple[int, int],
    settings: OutlierSettings,
    report: CleaningReport,
) -> None:
    """Remove the outliers of the series ``names`` of ``raw`` in place (NaN rows, gaps for the
    cleaning to fill or refuse) over the whole recording, and record them and each series' check
    (``report.outliers``, ``report.outlier_check``; a warning per outlier in the window)."""
    first_w, last_w = window
    for name in names:
        x = raw[name]
        check = check_series(x, rate, settings)
        label = labels.get(name, name)
        if check.removed:
            x = x.copy()
            x[list(check.removed)] = np.nan
            raw[name] = x
        for frame, peak in zip(check.removed, check.peaks):
            inside = first_w <= frame <= last_w
            report.outliers.append(
                {
                    "marker": name,
                    "label": label,
                    "frame": int(frame),
                    "t": float(times[frame]),
                    "acceleration_m_s2": float(peak),
                    "bound_m_s2": float(check.bound),
                    "in_window": bool(inside),
                }
            )
            if inside:
                _log.warning(
                    "trial %s: %s: %s ('%s') at frame %d (t = %.3f s) is an outlier in time: an "
                    "acceleration of %.0f m/s^2 where the series' bound is %.0f m/s^2 "
                    "(cleaning.outliers); removed, a gap to fill",
                    report.trial,
                    report.file,
                    name,
                    label,
                    frame,
                    times[frame],
                    peak,
                    check.bound,
                )
        speed, _, _ = fastest_step(raw[name], rate, first_w, last_w)
        report.outlier_check[name] = {
            "bound_m_s2": check.bound,
            "q95_m_s2": check.q95,
            "max_acceleration_m_s2": check.max_acceleration,
            "max_speed_window_m_s": speed,
            "n_removed": len(check.removed),
            "steps": [
                {"frame": int(f), "acceleration_m_s2": float(a)}
                for f, a in zip(check.steps, check.step_peaks)
                if first_w <= f <= last_w
            ],
        }


def _q95_speed(x: np.ndarray, rate: float) -> float:
    """The 95th percentile of a series' step speeds (m/s) between consecutive valid samples."""
    _, steps = _step_speeds(x, rate)
    return float(np.quantile(steps, QUANTILE)) if steps.size else 0.0


def check_speeds(
    raw: dict[str, np.ndarray],
    names: list[str],
    labels: dict[str, str],
    times: np.ndarray,
    rate: float,
    window: tuple[int, int],
    settings: OutlierSettings,
    trial: TrialConfig,
    field_of: Callable[[str], str],
    checks: dict[str, dict[str, Any]] | None = None,
) -> None:
    """Refuse a step inside the window faster than ``max_speed`` and :data:`SPEED_RATIO` times the
    series' 95th-percentile speed (after the spikes were removed and the swap check ran): a
    marker that jumped and stayed, which no spike removal explains.  So is a step whose
    acceleration stays beyond the series' bound (``checks``: the report's ``outlier_check``,
    its ``steps`` in the window), however fast.

    Raises
    ------
    DataError
        Naming the series, its label, the frames, the speed, ``cleaning.outliers.max_speed`` and
        the series' field.
    """
    for name in names:
        speed, f0, f1 = fastest_step(raw[name], rate, *window)
        if speed <= settings.max_speed or speed <= SPEED_RATIO * _q95_speed(raw[name], rate):
            steps = (checks or {}).get(name, {}).get("steps") or []
            if steps:
                _refuse_step(
                    raw[name], name, labels, times, rate, steps, checks[name], settings, trial, field_of
                )
            continue
        distance = speed * (f1 - f0) / rate
        raise DataError(
            f"{name} ('{labels.get(name, name)}') moves {1000 * distance:.0f} mm between frames {f0} and "
            f"{f1} (t = {times[f0]:.3f}-{times[f1]:.3f} s): {speed:.1f} m/s, faster than "
            f"cleaning.outliers.max_speed = {settings.max_speed:g} m/s, and it is not a spike of at most "
            f"cleaning.outliers.max_run = {settings.max_run} samples (the marker stays where it jumped "
            f"to): a label given to another marker or a reconstruction error; fix the labelling, choose "
            f"a window without it, or raise cleaning.outliers.max_speed if the motion is real",
            trial=trial.name,
            file=trial.file,
            field=field_of(name),
        )


def _refuse_step(
    x: np.ndarray,
    name: str,
    labels: dict[str, str],
    times: np.ndarray,
    rate: float,
    steps: list[dict[str, Any]],
    check: dict[str, Any],
    settings: OutlierSettings,
    trial: TrialConfig,
    field_of: Callable[[str], str],
) -> None:
    """The error of a step in the window beyond the series' acceleration bound."""
    worst = max(steps, key=lambda s: s["acceleration_m_s2"])
    frame = int(worst["frame"])
    idx = np.flatnonzero(np.isfinite(x).all(axis=1))
    k = int(np.searchsorted(idx, frame))
    lo, hi = idx[max(k - 1, 0)], idx[min(k + 1, idx.size - 1)]
    jumps = [
        (float(np.linalg.norm(x[b] - x[a])), int(a), int(b)) for a, b in ((lo, frame), (frame, hi)) if a != b
    ]
    distance, f0, f1 = max(jumps) if jumps else (0.0, frame, frame)
    raise DataError(
        f"{name} ('{labels.get(name, name)}') jumps {1000 * distance:.0f} mm between frames {f0} and {f1} "
        f"(t = {times[f0]:.3f}-{times[f1]:.3f} s): an acceleration of "
        f"{worst['acceleration_m_s2']:.0f} m/s^2 where the series' bound is {check['bound_m_s2']:.0f} m/s^2 "
        f"(cleaning.outliers), and no spike of at most cleaning.outliers.max_run = {settings.max_run} "
        f"samples explains it (the marker stays off its path longer, or for good): a label given to "
        f"another marker or a reconstruction error; fix the labelling, choose a window without it, "
        f"raise cleaning.outliers.max_run for a longer glitch, or, if the motion is real (an "
        f"impact), raise cleaning.outliers.factor or min_acceleration",
        trial=trial.name,
        file=trial.file,
        field=field_of(name),
    )
