"""The motion as a stick figure: one animation frame per node, solutions side by side in 3-D.

Each frame draws the three segments as a stick figure, shoulder centre -> elbow centre -> wrist
centre -> hand point (the model marker ``hand``, else the hand body's first marker; without one the
stick ends at the wrist), with the model's markers (any set), for

* the 100 Hz solution (every measurement enters eq. 5; the same objective, or the marker fit),
* the same objective at one low rate (every n-th measurement enters eq. 5),
* the baseline without optimal control at that rate (IK poses at the included nodes, cubic spline),
* the truth, where the trial has one (the true joint centres of a synthetic recording),

together with the measured markers, drawn bold at the nodes that enter eq. 5 at the low rate and
faint at the nodes left out.  The lab's vertical axis (the one gravity points along) is drawn
upwards, with equal scales on all three axes.  A second panel follows the first solution's wrist
centre (mm from it), where the solutions' differences of a few millimetres show.

:func:`make_animation` reads the result files and writes the animation: an ``.html`` file (a
self-contained JavaScript player, matplotlib's HTMLWriter, with the frames embedded as JPEG:
Snakemake's report shows a ``text/html`` result in place, in a frame, but offers an
``image/gif`` only as a download) or a ``.gif`` (PillowWriter, for viewing elsewhere).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.animation import HTMLWriter, PillowWriter
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from armocap.analysis.metrics import read_truth
from armocap.errors import DataError
from armocap.files import atomic_path
from armocap.measures import format_rate, reduced_rate
from armocap.model.arm import ArmModel
from armocap.names import BASELINE, JOINT_NAMES, MODEL_MARKERS
from armocap.ocp.guess import included_nodes
from armocap.plots.paper import LABELS
from armocap.plots.style import apply_style

ANIMATION_FPS = 10
"""Frames per second of the player: 10 nodes of a 100 Hz recording per second, 10 x slow motion."""

ANIMATION_DPI = 80
"""Resolution of the frames (dots per inch of the figure size)."""

FIGSIZE = (9.0, 5.2)
"""Figure size (inches): 720 x 416 pixels at :data:`ANIMATION_DPI`."""

STRIP_HEIGHT = 0.85
"""Height (inches) of the strip under the panels that holds the legend and a note."""

JPEG_QUALITY = 88
"""Quality of the HTML player's JPEG frames (PNG frames would make the file twice as large)."""

CLOSE_UP_MM = 60.0
"""Half the edge of the close-up around the wrist centre (mm)."""

TIME_TOLERANCE = 1e-6
"""s: two tables' nodes are the same node when their times agree to this."""

HAND_POINT = "hand"
"""The model marker that ends the stick figure (the hand segment's point), where the model has it
(:func:`hand_point`)."""

HAND_BODY = 2
"""The hand's body index (0 upper arm, 1 forearm, 2 hand)."""

_COUNT_WORDS = (
    "one",
    "two",
    "three",
    "four",
    "five",
    "six",
    "seven",
    "eight",
    "nine",
    "ten",
    "eleven",
    "twelve",
)

_XYZ = ("x", "y", "z")


def _cols(name: str) -> list[str]:
    return [f"{name}_{a}" for a in _XYZ]


JOINT_COLUMNS: tuple[str, ...] = tuple(c for j in JOINT_NAMES for c in _cols(j))
"""Joint-centre columns of every table drawn: ``shoulder_x`` .. ``wrist_z`` (m)."""

MARKER_COLUMNS: tuple[str, ...] = tuple(c for m in MODEL_MARKERS for c in _cols(m))
"""The paper's six markers' columns: ``el_in_x`` .. ``hand_z`` (m); a model's own set:
:func:`marker_columns`."""


def marker_columns(names: Sequence[str]) -> tuple[str, ...]:
    """The columns ``<m>_x, <m>_y, <m>_z`` of the markers ``names``, in order."""
    return tuple(c for m in names for c in _cols(m))


def hand_point(model: ArmModel | None, names: Sequence[str]) -> str | None:
    """The marker that ends the stick figure: :data:`HAND_POINT` where ``names`` has it, else the
    first of ``names`` on the hand body (by the ``model``; None without a model), else None."""
    if HAND_POINT in names:
        return HAND_POINT
    if model is None:
        return None
    return next((n for n in names if n in model.markers and model.markers[n].body == HAND_BODY), None)


Q_COLUMNS: tuple[str, ...] = tuple(f"q{i}" for i in range(36))
"""Configuration columns ``q0`` .. ``q35``."""


@dataclass(frozen=True)
class Motion:
    """One solution's stick figure over the nodes.

    Attributes
    ----------
    label
        Legend text.
    sticks
        Shoulder, elbow and wrist centres and the hand point per node (world, m), shape (N, 4, 3);
        NaN where unknown (the truth's hand point when the truth file has no hand marker, a
        model without a marker on the hand).
    markers
        The model markers per node (world, m), shape (N, m, 3), or None (not drawn).
    colour
        A matplotlib colour.
    linestyle
        A matplotlib line style of the stick.
    linewidth
        Its width (points).
    """

    label: str
    sticks: np.ndarray
    markers: np.ndarray | None
    colour: str | tuple[float, float, float]
    linestyle: str = "-"
    linewidth: float = 2.0


def _require(table: pd.DataFrame, columns: Sequence[str], file: str | Path | None, trial: str | None) -> None:
    missing = [c for c in columns if c not in table.columns]
    if missing:
        shown = missing if len(missing) <= 6 else [*missing[:6], "..."]
        raise DataError(
            f"lacks the column(s) {shown} that the animation draws",
            trial=trial,
            file=file,
            field=missing[0],
        )


def _count(n: int) -> str:
    """The note's words for n markers, e.g. 'six model markers' (numbers up to twelve spelt out)."""
    word = _COUNT_WORDS[n - 1] if 1 <= n <= len(_COUNT_WORDS) else str(n)
    return f"{word} model marker" + ("" if n == 1 else "s")


def _points(table: pd.DataFrame, names: Sequence[str]) -> np.ndarray:
    """Points ``<name>_x..z`` of ``table`` per row, shape (N, len(names), 3)."""
    cols = [c for n in names for c in _cols(n)]
    return table[cols].to_numpy(dtype=float).reshape(len(table), len(names), 3)


def stick_points(
    table: pd.DataFrame,
    *,
    model: ArmModel | None = None,
    names: Sequence[str] | None = None,
    file: str | Path | None = None,
    trial: str | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The stick figure and the model markers of one result table.

    Parameters
    ----------
    table
        One row per node: joint centres ``shoulder_x`` .. ``wrist_z`` (m) and either the simulated
        markers ``<marker>_x..z`` (m; a trajectory table) or, with ``model``, the configuration
        ``q0`` .. ``q35`` (the baseline table, which holds no markers).
    model
        The personalised model; its marker sites place the markers from ``q`` when the table
        has no marker columns, and tell which marker is on the hand.
    names
        The markers to draw, in order; default the model's (``model.marker_names``), without a
        model the paper's six.
    file, trial
        Named in the error when a column is missing.

    Returns
    -------
    sticks : numpy.ndarray
        Shoulder, elbow, wrist centres and the hand point (m), shape (N, 4, 3); the hand point is
        NaN when no marker is on the hand (:func:`hand_point`).
    markers : numpy.ndarray
        The markers ``names`` in that order (m), shape (N, m, 3).

    Raises
    ------
    DataError
        When a needed column is missing (naming the file and the first missing column).
    """
    _require(table, JOINT_COLUMNS, file, trial)
    names = tuple(MODEL_MARKERS if model is None else model.marker_names) if names is None else tuple(names)
    columns = marker_columns(names)
    if all(c in table.columns for c in columns) or model is None:
        _require(table, columns, file, trial)
        markers = _points(table, names)
    else:
        _require(table, Q_COLUMNS, file, trial)
        q = table[list(Q_COLUMNS)].to_numpy(dtype=float)
        c = model.marker_matrix(names)
        markers = (q @ c.T).reshape(len(table), len(names), 3)
    tip = hand_point(model, names)
    if tip is None:
        hand = np.full((len(table), 1, 3), np.nan)
    else:
        hand = markers[:, names.index(tip) : names.index(tip) + 1]
    sticks = np.concatenate([_points(table, JOINT_NAMES), hand], axis=1)
    return sticks, markers


def vertical_view(
    gravity: Sequence[float], *, file: str | Path | None = None
) -> tuple[np.ndarray, tuple[str, ...]]:
    """The rotation from lab to plot coordinates that puts "up" (against gravity) on the plot's z.

    Parameters
    ----------
    gravity
        Gravity in the lab frame (m/s^2), shape (3,); it must point along one lab axis.
    file
        Named in the error (the model file).

    Returns
    -------
    rotation : numpy.ndarray
        Shape (3, 3), a proper rotation (a signed permutation): ``plot = rotation @ lab``.
    labels : tuple of str
        The plot axes' labels in lab terms, e.g. ``("z (m)", "x (m)", "y (m)")`` for Y up.

    Raises
    ------
    DataError
        When gravity is zero or not along a lab axis (field ``gravity``).
    """
    g = np.asarray(gravity, dtype=float)
    if g.shape != (3,) or not np.all(np.isfinite(g)) or not np.any(g):
        raise DataError(f"gravity {g.tolist()} gives no vertical axis", file=file, field="gravity")
    v = int(np.argmax(np.abs(g)))
    if np.abs(np.delete(g, v)).max() > 1e-9 * abs(g[v]):
        raise DataError(f"gravity {g.tolist()} does not point along a lab axis", file=file, field="gravity")
    up = -float(np.sign(g[v]))
    h1, h2 = (v + 1) % 3, (v + 2) % 3  # (h1, h2, v) is a cyclic, hence proper, permutation
    rotation = np.zeros((3, 3))
    rotation[0, h1] = 1.0
    rotation[1, h2] = up  # flipping two axes keeps the rotation proper
    rotation[2, v] = up
    sign = "" if up > 0 else "-"
    labels = (f"{_XYZ[h1]} (m)", f"{sign}{_XYZ[h2]} (m)", f"{sign}{_XYZ[v]} (m)")
    return rotation, labels


@dataclass
class Frames:
    """A figure and how to draw each of its frames; :func:`save_animation` writes them.

    Attributes
    ----------
    figure
        The matplotlib figure, redrawn in place for each frame.
    draw
        ``draw(k)`` updates the figure to frame ``k`` (node k).
    n_frames
        The number of frames (nodes).
    """

    figure: plt.Figure
    draw: Callable[[int], None]
    n_frames: int


def clip_polyline(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The parts of a polyline inside the box [lo, hi] (3-D axes do not clip their lines).

    Parameters
    ----------
    points
        The polyline's vertices, shape (P, 3); a vertex with a NaN ends the line there.
    lo, hi
        The box's corners, shape (3,).

    Returns
    -------
    numpy.ndarray
        Shape (3 (P - 1), 3): each segment clipped to the box (Liang-Barsky) followed by a NaN
        row, which breaks a matplotlib line; an all-NaN pair for a segment outside the box.
    """
    out = np.full((3 * (len(points) - 1), 3), np.nan)
    for i in range(len(points) - 1):
        a, b = points[i], points[i + 1]
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            continue
        d = b - a
        t0, t1 = 0.0, 1.0
        for p, q in zip(np.concatenate([-d, d]), np.concatenate([a - lo, hi - a])):
            if p == 0.0:
                if q < 0.0:
                    t0, t1 = 1.0, 0.0
                continue
            r = q / p
            if p < 0.0:
                t0 = max(t0, r)
            else:
                t1 = min(t1, r)
        if t0 <= t1:
            out[3 * i] = a + t0 * d
            out[3 * i + 1] = a + t1 * d
    return out


def _inside(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``points`` (M, 3) with the rows outside the box [lo, hi] set to NaN."""
    out = np.array(points, dtype=float)
    out[~np.all((out >= lo) & (out <= hi), axis=1)] = np.nan
    return out


def _axes_3d(fig: plt.Figure, rect: tuple[float, float, float, float], lims, labels, title: str):
    ax = fig.add_axes(rect, projection="3d")
    ax.set_box_aspect((1.0, 1.0, 1.0), zoom=1.08)
    for i, (set_lim, set_label) in enumerate(
        ((ax.set_xlim, ax.set_xlabel), (ax.set_ylim, ax.set_ylabel), (ax.set_zlim, ax.set_zlabel))
    ):
        set_lim(*lims[i])
        set_label(labels[i], labelpad=-4, fontsize=8)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(5))
    ax.tick_params(labelsize=6.5, pad=-1)
    ax.view_init(elev=18.0, azim=-60.0)
    ax.set_title(title, fontsize=9, pad=0)
    return ax


def _static_strip(handles: Sequence[Line2D], note: str) -> np.ndarray:
    """The legend and a note drawn once as an RGBA image, shape (rows, columns, 4), uint8.

    Its size is the frames' width by :data:`STRIP_HEIGHT` at :data:`ANIMATION_DPI`, so that it
    is pasted pixel for pixel.
    """
    strip = plt.figure(figsize=(FIGSIZE[0], STRIP_HEIGHT), dpi=ANIMATION_DPI)
    try:
        strip.legend(
            handles=handles,
            loc="lower center",
            ncol=3,
            fontsize=7.5,
            frameon=False,
            bbox_to_anchor=(0.5, 0.0),
        )
        strip.text(0.5, 0.86, note, fontsize=7, color="0.3", ha="center", va="center")
        strip.canvas.draw()
        return np.asarray(strip.canvas.buffer_rgba()).copy()
    finally:
        plt.close(strip)


def animate_motion(
    motions: Sequence[Motion],
    measured: np.ndarray,
    times: np.ndarray,
    included: np.ndarray,
    *,
    gravity: Sequence[float],
    title: str,
    included_label: str,
    close_up: float = CLOSE_UP_MM,
) -> Frames:
    """The animation: one frame per node, each solution's stick figure and the measured markers.

    Two panels: the whole arm on fixed axes (m), and a close-up that follows the first motion's
    wrist centre (mm from it, +-``close_up``), where the solutions' differences show.

    Parameters
    ----------
    motions
        The solutions to draw, each over the same N nodes (drawn in this order, legend likewise);
        the first one is the close-up's centre.
    measured
        The measured markers (m), shape (N, m, 3); NaN where a marker was not measured.
    times
        Node times (s, the recording's clock), shape (N,); the frame title shows them.
    included
        Node indices (into 0..N-1) that enter eq. 5 at the low rate: the measured markers are
        drawn bold there and the title says so.
    gravity
        Gravity in the lab frame (m/s^2), shape (3,): its axis is drawn vertical, up against it.
    title
        The first part of every frame's title (the trial).
    included_label
        Legend text of the bold measured markers, e.g. ``"measured, enters eq. 5 at 8.33 Hz"``.
    close_up
        Half the close-up's edge (mm).

    Returns
    -------
    Frames
        The figure and its N frames; write them with :func:`save_animation`.
    """
    n = len(times)
    if not motions:
        raise DataError("no motion to draw", field="motions")
    for m in motions:
        if m.sticks.shape != (n, 4, 3) or (
            m.markers is not None and m.markers.shape != (n, *measured.shape[1:])
        ):
            raise DataError(f"'{m.label}' has {m.sticks.shape[0]} nodes, expected {n}", field="t")
    rotation, axis_labels = vertical_view(gravity)

    def view(p: np.ndarray) -> np.ndarray:
        return np.asarray(p, dtype=float) @ rotation.T

    sticks = [view(m.sticks) for m in motions]
    markers = [None if m.markers is None else view(m.markers) for m in motions]
    seen = view(measured)
    is_included = np.zeros(n, dtype=bool)
    is_included[np.asarray(included, dtype=int)] = True
    wrist = sticks[0][:, JOINT_NAMES.index("wrist")]  # (N, 3), the close-up's centre

    every = np.concatenate([s.reshape(-1, 3) for s in sticks] + [seen.reshape(-1, 3)])
    every = every[np.all(np.isfinite(every), axis=1)]
    lo, hi = every.min(axis=0), every.max(axis=0)
    centre, half = (lo + hi) / 2, max(float((hi - lo).max()) / 2 * 1.05, 0.05)
    box = (np.full(3, -close_up), np.full(3, close_up))

    apply_style()
    fig = plt.figure(figsize=FIGSIZE, dpi=ANIMATION_DPI)
    heading = fig.suptitle("", fontsize=10, y=0.985)
    whole = _axes_3d(
        fig,
        (0.0, 0.19, 0.48, 0.74),
        [(c - half, c + half) for c in centre],
        axis_labels,
        "the arm (lab axes, m)",
    )
    close = _axes_3d(
        fig,
        (0.5, 0.19, 0.48, 0.74),
        [(-close_up, close_up)] * 3,
        [label.replace("(m)", "(mm)") for label in axis_labels],
        f"close-up: mm from the {motions[0].label.split(',')[0]} wrist centre",
    )

    def artists(ax, scale: float) -> tuple[list, list, Line2D, Line2D]:
        lines, dots = [], []
        for m in motions:
            lines.append(
                ax.plot([], [], [], color=m.colour, ls=m.linestyle, lw=m.linewidth, marker="o", ms=3.5)[0]
            )
            dots.append(
                None if m.markers is None else ax.plot([], [], [], color=m.colour, ls="", marker="o", ms=3)[0]
            )
        seen_in = ax.plot([], [], [], color="black", ls="", marker="x", ms=6 * scale, mew=1.6)[0]
        seen_out = ax.plot([], [], [], color="0.55", ls="", marker="x", ms=5 * scale, mew=0.9)[0]
        return lines, dots, seen_in, seen_out

    panels = [(artists(whole, 1.0), None), (artists(close, 1.3), box)]

    handles = [
        Line2D([], [], color=m.colour, ls=m.linestyle, lw=m.linewidth, marker="o", ms=3.5, label=m.label)
        for m in motions
    ]
    handles += [
        Line2D([], [], color="black", ls="", marker="x", ms=6, mew=1.6, label=included_label),
        Line2D(
            [], [], color="0.55", ls="", marker="x", ms=5, mew=0.9, label="measured, left out at that rate"
        ),
    ]
    # The legend and the note are the same in every frame but cost half a frame's drawing as text:
    # drawn once into an image strip at the frames' resolution, which each frame only pastes.
    strip = _static_strip(
        handles, f"stick: shoulder, elbow, wrist centre, hand point; dots: the {_count(measured.shape[1])}"
    )
    strip_ax = fig.add_axes((0.0, 0.0, 1.0, STRIP_HEIGHT / FIGSIZE[1]))
    strip_ax.imshow(strip, interpolation="none", aspect="auto")
    strip_ax.set_axis_off()

    def put(line: Line2D, p: np.ndarray) -> None:
        line.set_data_3d(p[:, 0], p[:, 1], p[:, 2])

    empty = np.empty((0, 3))

    def draw(k: int) -> None:
        for (lines, dots, seen_in, seen_out), clip in panels:
            if clip is None:
                shift, scale = np.zeros(3), 1.0
            else:
                shift, scale = wrist[k], 1000.0
            for s, mk, line, dot in zip(sticks, markers, lines, dots):
                p = (s[k] - shift) * scale
                put(line, p if clip is None else clip_polyline(p, *clip))
                if dot is not None and mk is not None:
                    q = (mk[k] - shift) * scale
                    put(dot, q if clip is None else _inside(q, *clip))
            q = (seen[k] - shift) * scale
            on, off = (seen_in, seen_out) if is_included[k] else (seen_out, seen_in)
            put(on, q if clip is None else _inside(q, *clip))
            put(off, empty)
        mark = ": the measured markers enter eq. 5" if is_included[k] else ""
        heading.set_text(f"{title}, t = {times[k]:.2f} s, node {k} of 0..{n - 1}{mark}")

    return Frames(fig, draw, n)


def save_animation(
    frames: Frames,
    path: str | Path,
    *,
    fps: int = ANIMATION_FPS,
    dpi: int = ANIMATION_DPI,
    page_id: str = "armocap",
) -> None:
    """Write the frames atomically, by the suffix of ``path``: ``.html`` or ``.gif``; closes the figure.

    ``.html`` is matplotlib's JavaScript player (HTMLWriter, the frames embedded as JPEG of
    quality :data:`JPEG_QUALITY`) in a complete HTML page; its element ids are ``page_id``
    instead of a random one, so that the same frames give the same file.  ``.gif`` is written by
    Pillow (PillowWriter).  Each frame is drawn once (``Animation.save`` would draw it twice).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    try:
        if suffix == ".gif":
            writer, kwargs = PillowWriter(fps=fps), {}
        elif suffix in (".html", ".htm"):
            writer = HTMLWriter(fps=fps, embed_frames=True, default_mode="loop", embed_limit=50)
            writer.frame_format = "jpeg"
            kwargs = {"pil_kwargs": {"quality": JPEG_QUALITY}}
        else:
            raise DataError(f"unknown animation format '{suffix}': use .html or .gif", file=path)
        with atomic_path(path, suffix=".html" if suffix == ".htm" else suffix) as tmp:
            with writer.saving(frames.figure, tmp, dpi):
                for k in range(frames.n_frames):
                    frames.draw(k)
                    writer.grab_frame(**kwargs)
            if suffix != ".gif":
                body = tmp.read_text()
                for uid in set(re.findall(r"_anim_img([0-9a-f]{32})", body)):
                    body = body.replace(uid, re.sub(r"\W", "_", page_id))
                tmp.write_text(
                    '<!DOCTYPE html>\n<html>\n<head>\n<meta charset="utf-8">\n'
                    f"<title>{page_id}</title>\n</head>\n<body>\n{body}\n</body>\n</html>\n"
                )
    finally:
        plt.close(frames.figure)


def _read(path: str | Path, trial: str | None) -> pd.DataFrame:
    try:
        return pd.read_csv(path, sep="\t")
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise DataError(f"cannot read the table: {exc}", trial=trial, file=path) from exc


def _at_times(table: pd.DataFrame, times: np.ndarray, file: str | Path, trial: str | None) -> pd.DataFrame:
    """The rows of ``table`` at ``times`` (s, to :data:`TIME_TOLERANCE`); a missing time is a DataError."""
    _require(table, ["t"], file, trial)
    t = table["t"].to_numpy(dtype=float)
    idx = np.clip(np.searchsorted(t, times - TIME_TOLERANCE), 0, max(len(t) - 1, 0))
    if len(t) == 0 or np.abs(t[idx] - times).max() > TIME_TOLERANCE:
        raise DataError(
            "its clock does not hold every node of the solution's window", trial=trial, file=file, field="t"
        )
    return table.iloc[idx].reset_index(drop=True)


def make_animation(
    *,
    full_path: str | Path,
    low_path: str | Path,
    baseline_path: str | Path,
    clean_path: str | Path,
    model_path: str | Path,
    rate: int,
    out: str | Path,
    trial: str,
    truth_path: str | Path | None = None,
    full_experiment: str = "min_torque_change",
    low_experiment: str = "min_torque_change",
) -> int:
    """Read the result files of one trial and write its animation (see the module docstring).

    Parameters
    ----------
    full_path
        Trajectory table of the 100 Hz solution (``t``, joint centres, ``<marker>_x..z``; m).
    low_path
        Trajectory table of the same objective at the low rate (same columns, same nodes).
    baseline_path
        ``baseline/ik_spline.tsv``: per ``rate_n`` the nodes' ``t``, ``q0`` .. ``q35`` and joint
        centres; the rows of ``rate_n == rate`` are drawn, the markers placed by the model.
    clean_path
        ``markers_clean.tsv``: ``t`` and the measured ``<marker>_x..z`` (m) at every frame.
    model_path
        ``model.json``: ``gravity`` gives the vertical axis, the marker sites the baseline's markers.
    rate
        The low rate n (every n-th measurement enters eq. 5).
    out
        The animation file, ``.html`` or ``.gif``.
    trial
        Shown in the titles and named in errors.
    truth_path
        The trial's truth file (``t``, true ``shoulder_x`` .. ``wrist_z`` and ``<marker>_x..z``, m),
        read at the solution's times; None: no truth drawn.
    full_experiment, low_experiment
        What ``full_path`` and ``low_path`` hold: an objective of the grid or ``marker_fit``
        (named in the legend).

    Returns
    -------
    int
        The number of frames written (one per node).

    Raises
    ------
    DataError
        A missing file or column (naming the file and the column), a baseline without the rate,
        or tables whose nodes do not match.
    """
    model = ArmModel.from_json(model_path)
    vertical_view(model.gravity, file=model_path)  # a gravity with no vertical axis names the file
    full = _read(full_path, trial)
    _require(full, ["t"], full_path, trial)
    times = full["t"].to_numpy(dtype=float)
    n = len(times)
    if n == 0:
        raise DataError("has no nodes", trial=trial, file=full_path, field="t")
    low = _at_times(_read(low_path, trial), times, low_path, trial)
    base_all = _read(baseline_path, trial)
    _require(base_all, ["rate_n"], baseline_path, trial)
    base = base_all[base_all["rate_n"] == rate]
    if base.empty:
        raise DataError(f"holds no rows of rate_n = {rate}", trial=trial, file=baseline_path, field="rate_n")
    base = _at_times(base, times, baseline_path, trial)
    clean = _at_times(_read(clean_path, trial), times, clean_path, trial)
    names = model.marker_names
    _require(clean, marker_columns(names), clean_path, trial)

    full_label = LABELS.get(full_experiment, full_experiment)
    low_label = LABELS.get(low_experiment, low_experiment)
    rate_hz = f"{format_rate(reduced_rate(times, rate))} Hz"
    full_hz = f"{format_rate(reduced_rate(times, 1))} Hz"
    motions = [
        Motion(
            f"{full_hz}, {full_label}",
            *stick_points(full, model=model, file=full_path, trial=trial),
            colour="C0",
            linewidth=3.6,
        ),
        Motion(
            f"{rate_hz}, {low_label}",
            *stick_points(low, model=model, file=low_path, trial=trial),
            colour="C1",
        ),
        Motion(
            f"{rate_hz}, {LABELS[BASELINE]}",
            *stick_points(base, model=model, file=baseline_path, trial=trial),
            colour="C2",
            linestyle="--",
        ),
    ]
    if truth_path is not None:
        truth = read_truth(truth_path, times, trial)
        tip_name = hand_point(model, names)
        hand = _cols(tip_name) if tip_name is not None else []
        tip = (
            truth[hand].to_numpy(dtype=float)[:, None, :]
            if hand and set(hand) <= set(truth.columns)
            else None
        )
        sticks = _points(truth, JOINT_NAMES)
        sticks = np.concatenate([sticks, tip if tip is not None else np.full((n, 1, 3), np.nan)], axis=1)
        motions.append(Motion("truth (joint centres)", sticks, None, colour="black", linestyle=":"))

    frames = animate_motion(
        motions,
        _points(clean, names),
        times,
        included_nodes(n - 1, rate),
        gravity=model.gravity,
        title=trial,
        included_label=f"measured, enters eq. 5 at {rate_hz}",
    )
    save_animation(frames, out, page_id=f"armocap_{trial}")
    return n


def count_frames(path: str | Path) -> int:
    """Frames in an animation written by :func:`save_animation` (``.gif`` or ``.html``)."""
    path = Path(path)
    if path.suffix.lower() == ".gif":
        from PIL import Image

        with Image.open(path) as im:
            return int(im.n_frames)
    return len(re.findall(r"^\s*frames\[\d+\] = \"data:image/", path.read_text(), flags=re.M))


__all__ = [
    "Frames",
    "Motion",
    "animate_motion",
    "clip_polyline",
    "count_frames",
    "hand_point",
    "make_animation",
    "marker_columns",
    "save_animation",
    "stick_points",
    "vertical_view",
]
