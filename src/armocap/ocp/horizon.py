"""Windowed horizons: a long window split into overlapping horizons, solved apart, stitched.

NUMERIC only (docs/method.md#windowed-horizons).  ``ocp.horizon`` ``{max_nodes, overlap}`` splits a
trial's window of N + 1 nodes into W windows of L <= ``max_nodes`` nodes each, every two
neighbours sharing at least ``overlap`` nodes; a window within ``max_nodes`` stays one horizon
(:func:`split_windows` then returns the single window 0..N, and the solves are today's).

Window i covers the nodes ``start .. end`` of the trial and keeps ``keep_start .. keep_end - 1``
in the stitched answer: each cut lies in the middle of an overlap, so every kept node is at least
half an overlap away from the ends of the window it comes from, where the window's own start
(its pose held, its momentum free) and its open end bend the answer.  The stitched trajectory
is continuous within each window and jumps at each cut by the two windows' disagreement, which
:func:`cut_report` measures: the joint centres' jump (mm), the torques' jump (N m) and the
residual of eq. 2 across the cut (N m s), computed on the stitched nodes.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from armocap.errors import DataError
from armocap.mechanics.dnsm import Mechanics
from armocap.names import JOINT_NAMES


@dataclass(frozen=True)
class HorizonSettings:
    """``ocp.horizon``: at most ``max_nodes`` nodes per horizon, neighbours sharing ``overlap``
    nodes; ``max_nodes`` None (``ocp.horizon: null``, the default) keeps one horizon."""

    max_nodes: int | None = None
    overlap: int = 0

    @classmethod
    def from_config(cls, value: Mapping[str, Any] | None) -> HorizonSettings:
        """From the validated ``ocp.horizon`` (null, or a mapping with both keys, checked by
        :func:`armocap.config.validate_config`)."""
        if value is None:
            return cls()
        return cls(max_nodes=int(value["max_nodes"]), overlap=int(value["overlap"]))

    @property
    def windowed(self) -> bool:
        return self.max_nodes is not None


@dataclass(frozen=True)
class Window:
    """One horizon of a trial: nodes ``start .. end`` (both included; local node 0 is ``start``),
    of which the stitched answer keeps ``keep_start .. keep_end - 1``."""

    index: int
    start: int
    end: int
    keep_start: int
    keep_end: int

    @property
    def n_steps(self) -> int:
        return self.end - self.start

    def to_dict(self) -> dict[str, int]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Window:
        return cls(*(int(d[k]) for k in ("index", "start", "end", "keep_start", "keep_end")))


def split_windows(n_steps: int, settings: HorizonSettings) -> list[Window]:
    """The windows of a trial of N = ``n_steps`` steps (N + 1 nodes).

    One window 0..N where the nodes fit in ``max_nodes`` (or no ``max_nodes`` is set); else the
    fewest W windows of one length L <= ``max_nodes`` whose neighbours overlap by at least
    ``overlap`` nodes, W = ceil((N + 1 - overlap) / (max_nodes - overlap)), spread evenly from
    node 0 to node N, each cut in the middle of its overlap."""
    nodes = int(n_steps) + 1
    if not settings.windowed or nodes <= settings.max_nodes:  # type: ignore[operator]
        return [Window(0, 0, nodes - 1, 0, nodes)]
    m, o = int(settings.max_nodes), int(settings.overlap)  # type: ignore[arg-type]
    count = -(-(nodes - o) // (m - o))
    length = -(-(nodes + (count - 1) * o) // count)  # <= m
    starts = [(i * (nodes - length)) // (count - 1) for i in range(count)]
    ends = [s + length - 1 for s in starts]
    cuts = [(starts[i + 1] + ends[i] + 1) // 2 for i in range(count - 1)]
    keep = [0, *cuts, nodes]
    return [Window(i, starts[i], ends[i], keep[i], keep[i + 1]) for i in range(count)]


def horizons_record(n_steps: int, settings: HorizonSettings, times: np.ndarray) -> dict[str, Any]:
    """``horizons.json``: the settings, N and the windows, each with its times (s)."""
    windows = split_windows(n_steps, settings)
    t = np.asarray(times, dtype=float)
    return {
        "n_steps": int(n_steps),
        "max_nodes": settings.max_nodes,
        "overlap": settings.overlap,
        "windows": [{**w.to_dict(), "t_start": float(t[w.start]), "t_end": float(t[w.end])} for w in windows],
    }


def read_windows(path: str | Path, *, trial: str) -> list[Window]:
    """The windows of a ``horizons.json`` (written by the rule horizons)."""
    try:
        record = json.loads(Path(path).read_text())
        return [Window.from_dict(w) for w in record["windows"]]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise DataError(f"cannot read the trial's horizons: {exc}", trial=trial, file=str(path)) from exc


def check_windows(windows: Sequence[Window], n_steps: int, *, trial: str, file: str) -> None:
    """The windows must tile the N + 1 nodes of the trial they were split for (a stale
    ``horizons.json`` of another window is a DataError)."""
    kept = [k for w in windows for k in range(w.keep_start, w.keep_end)]
    inside = all(w.start <= w.keep_start < w.keep_end <= w.end + 1 for w in windows)
    if kept != list(range(n_steps + 1)) or not inside:
        raise DataError(
            f"the horizons do not tile this trial's {n_steps + 1} nodes: rerun the rule horizons",
            trial=trial,
            file=file,
            field="windows",
        )


def stitch(windows: Sequence[Window], parts: Sequence[np.ndarray], n_nodes: int) -> np.ndarray:
    """The stitched per-node (or per-step) array from each window's own ``parts[i]`` (local rows
    from the window's node 0): row k from the window that keeps node k.  ``n_nodes``: N + 1 for
    per-node arrays (q), N for per-step ones (tau_k, u_{k+1}: row k belongs with node k)."""
    first = np.asarray(parts[0])
    out = np.empty((n_nodes, *first.shape[1:]), dtype=first.dtype)
    for w, part in zip(windows, parts):
        hi = min(w.keep_end, n_nodes)
        out[w.keep_start : hi] = np.asarray(part)[w.keep_start - w.start : hi - w.start]
    return out


def cut_nodes(windows: Sequence[Window]) -> list[int]:
    """The cut nodes: the first node each window after the first keeps."""
    return [w.keep_start for w in windows[1:]]


def cut_report(
    mech: Mechanics,
    windows: Sequence[Window],
    q_parts: Sequence[np.ndarray],
    tau_parts: Sequence[np.ndarray],
    q: np.ndarray,
    tau: np.ndarray,
    times: np.ndarray,
) -> list[dict[str, Any]]:
    """Per cut c (between windows i and i + 1): the two windows' disagreement at node c (joint
    centres in mm, max over the joints and per joint; torques tau_c in N m) and the stitched
    trajectory's eq. 2 residual at nodes c - 1 and c (N m s, max over both and the 7 components),
    which is ~0 inside any window and measures the jump's dynamic inconsistency at the cut."""
    out = []
    centres = np.asarray(mech.joint_centre_matrix)
    for a, b in itertools.pairwise(windows):
        c = b.keep_start
        qa, qb = np.asarray(q_parts[a.index])[c - a.start], np.asarray(q_parts[b.index])[c - b.start]
        jump = np.linalg.norm(((qa - qb) @ centres.T).reshape(3, 3), axis=1) * 1000.0
        tau_jump = float("nan")
        if c - a.start < len(tau_parts[a.index]) and c - b.start < len(tau_parts[b.index]):
            tau_jump = float(
                np.abs(
                    np.asarray(tau_parts[a.index])[c - a.start] - np.asarray(tau_parts[b.index])[c - b.start]
                ).max()
            )
        eq2 = 0.0  # eq. 2 at nodes c - 1 and c, the two that reach across the cut
        for k in (c - 1, c):
            if 1 <= k <= len(tau) - 1:
                r = mech.del_residual(q[k - 1], q[k], q[k + 1], tau[k - 1], tau[k])
                eq2 = max(eq2, float(np.abs(np.asarray(r)).max()))
        out.append(
            {
                "node": int(c),
                "t": float(times[c]),
                "windows": [a.index, b.index],
                "overlap_nodes": int(a.end - b.start + 1),
                "joint_centre_jump_mm": float(jump.max()),
                "joint_centre_jump_mm_by_joint": dict(zip(JOINT_NAMES, map(float, jump))),
                "torque_jump": tau_jump,
                "eq2_residual": eq2,
            }
        )
    return out
