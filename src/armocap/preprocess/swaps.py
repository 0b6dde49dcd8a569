"""The marker-swap checks of the cleaning: the distances and directions between markers on one
rigid segment, whose jumps or turns between two samples are swaps.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from armocap.config import CleaningSettings, MarkerSpec, TrialConfig
from armocap.errors import DataError

SEGMENT_PAIRS: tuple[tuple[str, str, str], ...] = (
    ("el_in", "el_out", "upper arm"),
    ("el_tip", "wr_th", "forearm"),
    ("el_tip", "wr_pi", "forearm"),
    ("wr_th", "wr_pi", "forearm"),
)
"""Pairs of model markers on one rigid segment, checked for marker swaps (with every pair of
shoulder labels)."""


@dataclass(frozen=True)
class SwapEvent:
    """A jump of a within-segment distance or a turn of its direction between two samples."""

    a: str
    b: str
    segment: str
    frame: int
    next_frame: int
    kind: str  # 'jump' or 'turn'
    before: float  # distance (m) or 0 for a turn
    after: float  # distance (m) or the turn (degrees)


def _pair_steps(
    xa: np.ndarray, xb: np.ndarray, frames: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Distance and direction changes of a marker pair between consecutive valid samples.

    Parameters
    ----------
    xa, xb
        Shape (n, 3), m, NaN where missing.
    frames
        Shape (n,), the recording frame of each row.

    Returns
    -------
    first, second
        Frames of each step (consecutive samples where both markers are present; a gap is
        stepped over).
    before, after
        Distances (m) at those frames.
    turn
        Turn of the direction b - a (degrees) over each step; NaN across a gap.
    """
    r = xb - xa
    valid = np.flatnonzero(np.isfinite(r).all(axis=1))
    i, j = valid[:-1], valid[1:]
    d = np.linalg.norm(r[valid], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.einsum("nc,nc->n", r[i], r[j]) / (d[:-1] * d[1:])
        turn = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    turn[(j - i) != 1] = np.nan
    return frames[i], frames[j], d[:-1], d[1:], turn


def check_marker_swaps(
    positions: dict[str, np.ndarray],
    labels: dict[str, str],
    pairs: list[tuple[str, str, str]],
    first_w: int,
    last_w: int,
    settings: CleaningSettings,
) -> tuple[list[SwapEvent], dict[str, dict[str, float]]]:
    """Find marker swaps inside the window: jumps of within-segment distances, reversed pairs.

    Soft-tissue artefacts make the distance between two markers on one segment drift smoothly
    and its direction turn with the segment; two labels that exchange places make the distance
    jump (markers of different segments or at different distances) or the direction reverse
    (the two markers of one pair). The jump is measured relative to the shorter of the two
    distances, so that it does not depend on the length unit (a wrong unit is for
    personalisation to name), and per sample: across a gap of m samples the distance may
    change by m times ``swap_jump``; the turn is measured between adjacent samples only.

    Parameters
    ----------
    positions
        name -> shape (n_frames, 3), m, NaN where missing (the raw recording, before filling).
    labels
        name -> the file's label (for messages).
    pairs
        (a, b, segment) names to check.
    first_w, last_w
        The window's frames (inclusive).
    settings
        ``swap_jump`` (fraction of the distance) and ``swap_turn`` (degrees).

    Returns
    -------
    events
        Steps beyond a threshold, in frame order (empty if ``swap_jump`` is None).
    largest
        ``'<a>-<b>'`` -> ``{'max_distance_jump_m', 'max_relative_jump', 'max_turn_deg'}`` over
        the window (per sample; NaN without two samples).
    """
    frames = np.arange(first_w, last_w + 1)
    events: list[SwapEvent] = []
    largest: dict[str, dict[str, float]] = {}
    for a, b, segment in pairs:
        first, second, before, after, turn = _pair_steps(
            positions[a][first_w : last_w + 1], positions[b][first_w : last_w + 1], frames
        )
        jump = np.abs(after - before) / (second - first)  # per sample, also across a gap
        with np.errstate(invalid="ignore", divide="ignore"):
            relative = jump / np.minimum(before, after)
        largest[f"{a}-{b}"] = {
            "max_distance_jump_m": float(jump.max()) if jump.size else float("nan"),
            "max_relative_jump": float(relative.max()) if jump.size else float("nan"),
            "max_turn_deg": float(np.nanmax(turn)) if np.isfinite(turn).any() else float("nan"),
        }
        if settings.swap_jump is None:
            continue
        with np.errstate(invalid="ignore"):
            jumped = np.flatnonzero(relative > settings.swap_jump)
        for k in jumped:
            events.append(
                SwapEvent(
                    a, b, segment, int(first[k]), int(second[k]), "jump", float(before[k]), float(after[k])
                )
            )
        with np.errstate(invalid="ignore"):
            turned = np.flatnonzero(turn > settings.swap_turn)
        for k in turned:
            events.append(
                SwapEvent(a, b, segment, int(first[k]), int(second[k]), "turn", 0.0, float(turn[k]))
            )
    events.sort(key=lambda e: (e.next_frame, -e.frame, e.kind))  # the shortest step first
    return events, largest


def _swap_error(
    events: list[SwapEvent],
    positions: dict[str, np.ndarray],
    labels: dict[str, str],
    times: np.ndarray,
    settings: CleaningSettings,
    trial: TrialConfig,
) -> DataError:
    """The DataError for the first swap event (with the others listed)."""
    e = events[0]
    # every series that may be named, a carried landmark (no label of the file) by its name alone
    name = {m: f"{m} ('{labels[m]}')" if m in labels else m for m in {*labels, *positions}}
    where = f"frames {e.frame}-{e.next_frame} (t = {times[e.frame]:.3f}-{times[e.next_frame]:.3f} s)"
    if e.kind == "jump":
        steps = e.next_frame - e.frame
        over = f" over {steps} samples" if steps > 1 else ""
        share = abs(e.after - e.before) / steps / min(e.before, e.after)
        what = (
            f"the distance between {name[e.a]} and {name[e.b]}, two markers on the {e.segment}, "
            f"jumps from {1000 * e.before:.1f} mm to {1000 * e.after:.1f} mm{over}, by "
            f"{100 * share:.0f} % of the shorter per sample (more than cleaning.swap_jump = "
            f"{100 * settings.swap_jump:g} %)"
        )  # type: ignore[operator]
    else:
        what = (
            f"the direction from {name[e.a]} to {name[e.b]}, two markers on the {e.segment}, "
            f"turns by {e.after:.1f} degrees in one sample (more than cleaning.swap_turn = "
            f"{settings.swap_turn:g} degrees)"
        )
    moved = sorted(
        (
            (float(np.linalg.norm(x[e.next_frame] - x[e.frame])), m)
            for m, x in positions.items()
            if np.isfinite(x[[e.frame, e.next_frame]]).all()
        ),
        reverse=True,
    )[:2]
    moves = " and ".join(f"{name[m]} {1000 * d:.1f} mm" for d, m in moved)
    others = sorted({(o.frame, o.next_frame) for o in events} - {(e.frame, e.next_frame)})
    more = ""
    if others:
        listed = ", ".join(f"{f}-{g}" for f, g in others[:3])
        more = f"; further swap signs at frames {listed}" + (" ..." if len(others) > 3 else "")
    fields = (
        "shoulder"
        if e.a.startswith("shoulder") and e.b.startswith("shoulder")
        else ", ".join("shoulder" if m.startswith("shoulder") else f"markers.{m}" for m in (e.a, e.b))
    )
    return DataError(
        f"marker swap suspected at {where}: {what}; the largest displacements in that step are "
        f"{moves}{more}. Two labels probably exchanged places (or a sample is damaged): fix the "
        f"labelling in the capture software, choose a window without it, or, if the motion is "
        f"real, raise cleaning.swap_jump / cleaning.swap_turn (swap_jump: null turns the check off)",
        trial=trial.name,
        file=trial.file,
        field=fields,
    )


def segment_pairs(specs: Mapping[str, MarkerSpec], names: list[str]) -> list[tuple[str, str, str]]:
    """Every pair of the markers ``names`` on one body, in order, for the swap check (for the
    paper's six: :data:`SEGMENT_PAIRS`).  Landmarks carried by a cluster are rigid by construction
    and are left out."""
    out = []
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            if specs[a].body == specs[b].body:
                out.append((a, b, str(specs[a].body).replace("_", " ")))
    return out
