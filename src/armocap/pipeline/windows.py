"""A trial's ``window: auto`` found in its recording (docs/method.md#movement-onset).

Every rule that reads a trial (clean, task, calibrate, personalise) resolves the window the same
way, so the same config and data give the same window everywhere; the clean rule writes the
detector's record to ``cleaning.json`` under ``window_auto``.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from armocap.config import MarkerSpec
from armocap.errors import ConfigError
from armocap.io.readers import read_recording
from armocap.preprocess.onset import DEFAULT_SMOOTH_HZ, DEFAULT_THRESHOLD, movement_window


def auto_settings(window: Any) -> dict[str, Any] | None:
    """The detector's settings of a trial's ``window`` entry; None for a [start, end] window."""
    if isinstance(window, list | tuple):
        return None
    if window == "auto":
        return {}
    if isinstance(window, Mapping) and "auto" in window:
        return dict(window["auto"] or {})
    raise ConfigError(
        f"window must be [start, end], auto or {{auto: {{...}}}}, got {window!r}", field="window"
    )


def resolved_entry(
    name: str, entry: Mapping[str, Any], root: str | Path = "."
) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """The trial's config entry with ``window`` as [start, end] (s from the first sample), and the
    detector's record when the window was ``auto`` (else None)."""
    settings = auto_settings(entry["window"])
    out = copy.deepcopy(dict(entry))
    if settings is None:
        return out, None
    path = Path(entry["file"])
    path = path if path.is_absolute() else Path(root) / path
    recording = read_recording(path, entry.get("format"), trial=name)
    if settings.get("marker"):
        label, field = settings["marker"], "window.auto.marker"
    else:
        hand = entry["markers"].get("hand")
        if hand is None:
            raise ConfigError(
                "window auto needs a marker: the trial has no hand marker; name one in window.auto.marker",
                trial=name,
                field="window.auto.marker",
            )
        label, field = MarkerSpec.of("hand", hand).label, "markers.hand"
    resolved = recording.resolve_label(label, field=field)
    positions = recording.positions([resolved])[:, 0, :]
    _, _, record = movement_window(
        recording.times(),
        positions,
        threshold=settings.get("threshold", DEFAULT_THRESHOLD),
        smooth=settings.get("smooth", DEFAULT_SMOOTH_HZ),
        span=settings.get("span", "whole"),
        marker=resolved,
        trial=name,
        file=str(path),
        field="window.auto",
    )
    out["window"] = [float(x) for x in record["window_s"]]
    return out, record
