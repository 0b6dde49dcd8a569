"""The cleaning's record: the gaps found and what was done with them, and the report of a trial's cleaning
(``cleaning.json`` and its lines in the step's log).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Gap:
    """A run of missing samples of one marker (frame indices into the recording, inclusive)."""

    marker: str
    label: str
    first_frame: int
    last_frame: int
    t_first: float
    t_last: float
    action: str  # 'filled (cubic)', 'filled (linear)', 'left open', 'outside window'

    @property
    def n_frames(self) -> int:
        return self.last_frame - self.first_frame + 1


@dataclass
class CleaningReport:
    """What cleaning did, for the log and the report (JSON-able via :meth:`to_dict`)."""

    trial: str
    file: str
    format: str
    source_units: str
    rate: float
    n_frames_recording: int
    window: tuple[float, float]
    window_frames: tuple[int, int]
    gaps: list[Gap] = field(default_factory=list)
    lowpass: str = "off"
    shoulder_spread_m: float = float("nan")
    labels: dict[str, str] = field(default_factory=dict)
    swap_check: dict[str, dict[str, float]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    shoulder: dict[str, Any] | None = None  # the shoulder's object form: mode, centre, a sphere fit
    clusters: dict[str, Any] | None = None  # landmarks carried by technical clusters (static trial)
    outliers: list[dict[str, Any]] = field(default_factory=list)  # samples removed (outliers in time)
    outlier_check: dict[str, dict[str, float]] = field(default_factory=dict)  # per series: bound, peaks
    vertical: dict[str, Any] = field(default_factory=dict)  # the up axis against the posture

    def to_dict(self) -> dict[str, Any]:
        return {
            "trial": self.trial,
            "file": self.file,
            "format": self.format,
            "source_units": self.source_units,
            "rate_hz": self.rate,
            "n_frames_recording": self.n_frames_recording,
            "window_s": list(self.window),
            "window_frames": list(self.window_frames),
            "n_frames_window": self.window_frames[1] - self.window_frames[0] + 1,
            "gaps": [
                {
                    "marker": g.marker,
                    "label": g.label,
                    "first_frame": g.first_frame,
                    "last_frame": g.last_frame,
                    "n_frames": g.n_frames,
                    "t_first": g.t_first,
                    "t_last": g.t_last,
                    "action": g.action,
                }
                for g in self.gaps
            ],
            "lowpass": self.lowpass,
            "shoulder_spread_m": self.shoulder_spread_m,
            "labels": dict(self.labels),
            "swap_check": {pair: dict(v) for pair, v in self.swap_check.items()},
            "notes": list(self.notes),
            "outliers": [dict(o) for o in self.outliers],
            "outlier_check": {name: dict(v) for name, v in self.outlier_check.items()},
            "vertical": dict(self.vertical),
            # only for the object form of shoulder: the list form's summary is the paper pipeline's
            **({} if self.shoulder is None else {"shoulder": dict(self.shoulder)}),
            **({} if self.clusters is None else {"clusters": dict(self.clusters)}),
        }

    def lines(self) -> list[str]:
        """Human-readable log lines."""
        out = [
            f"trial {self.trial}: {self.file} ({self.format}, {self.source_units} -> m, {self.rate:g} Hz, "
            f"{self.n_frames_recording} frames)",
            f"window {self.window[0]:g}-{self.window[1]:g} s = frames {self.window_frames[0]}-{self.window_frames[1]} "
            f"({self.window_frames[1] - self.window_frames[0] + 1} samples)",
        ]
        if not self.gaps:
            out.append("no gaps")
        for g in self.gaps:
            out.append(
                f"gap {g.marker} ({g.label}): frames {g.first_frame}-{g.last_frame} "
                f"({g.n_frames} samples, {g.t_first:.3f}-{g.t_last:.3f} s): {g.action}"
            )
        if self.swap_check:
            jump_pair, jump = max(
                ((p, v["max_relative_jump"]) for p, v in self.swap_check.items()),
                key=lambda item: np.nan_to_num(item[1], nan=-1.0),
            )
            turn_pair, turn = max(
                ((p, v["max_turn_deg"]) for p, v in self.swap_check.items()),
                key=lambda item: np.nan_to_num(item[1], nan=-1.0),
            )
            out.append(
                f"swap check: largest within-segment distance jump {100 * jump:.2f} % "
                f"({jump_pair}), largest turn {turn:.1f} degrees ({turn_pair}) per sample"
            )
        for o in self.outliers:
            out.append(
                f"outlier {o['marker']} ({o['label']}): frame {o['frame']} (t = {o['t']:.3f} s), "
                f"acceleration {o['acceleration_m_s2']:.0f} m/s^2 against the series' bound "
                f"{o['bound_m_s2']:.0f} m/s^2: removed, a gap"
                + ("" if o["in_window"] else " (outside the window)")
            )
        if self.outlier_check:
            name, ratio = max(
                ((n, v["max_acceleration_m_s2"] / v["bound_m_s2"]) for n, v in self.outlier_check.items()),
                key=lambda item: item[1],
            )
            fast, speed = max(
                ((n, v["max_speed_window_m_s"]) for n, v in self.outlier_check.items()),
                key=lambda item: item[1],
            )
            out.append(
                f"outlier check: {len(self.outliers)} sample(s) removed; then the largest acceleration "
                f"is {100 * ratio:.0f} % of its series' bound ({name}), the fastest step "
                f"{speed:.2f} m/s ({fast})"
            )
        v = self.vertical
        if "shoulder_above_elbow_fraction" in v:
            out.append(
                f"vertical {v['axis']}: the shoulder above the elbow in "
                f"{100 * v['shoulder_above_elbow_fraction']:.0f} % of the window's frames"
                + (f"; {v['suggested']} fits the posture better (a warning)" if "suggested" in v else "")
            )
        out.append(f"low-pass: {self.lowpass}")
        if self.shoulder is not None:
            out.append(f"shoulder: mode {self.shoulder['mode']}, centre {self.shoulder['source']}")
            fit = self.shoulder.get("sphere_fit")
            if fit is not None:
                line = (
                    f"sphere fit: radius {1000 * fit['radius_m']:.1f} mm, RMS residual "
                    f"{1000 * fit['rms_residual_m']:.2f} mm (max {1000 * fit['max_residual_m']:.2f} mm), "
                    f"{fit['n_frames']} frames, spread {fit['spread_deg']:.1f} degrees"
                )
                if "cluster_rms_max_m" in fit:
                    line += (
                        f", cluster fit RMS at most {1000 * fit['cluster_rms_max_m']:.2f} mm, "
                        f"{fit['n_frames_no_pose']} frames without a cluster pose"
                    )
                out.append(line)
        for body, c in (self.clusters or {}).items():
            if body == "static":
                continue
            st, mo = c["static"], c["motion"]
            out.append(
                f"cluster {body} ({', '.join(c['labels'])}): static trial rigidity RMS at most "
                f"{1000 * st['static_rms_max_m']:.2f} mm; motion trial fit RMS median "
                f"{1000 * (mo.get('rms_median_m') or float('nan')):.2f} mm, max "
                f"{1000 * (mo.get('rms_max_m') or float('nan')):.2f} mm"
            )
            for name, lm in st["landmarks"].items():
                out.append(
                    f"landmark {name}: reconstructed in the static trial with RMS "
                    f"{1000 * lm['residual_rms_m']:.2f} mm (max {1000 * lm['residual_max_m']:.2f} mm) "
                    f"over {lm['n_frames']} frames"
                )
        out.append(
            f"shoulder centre spread over the window (max distance from its mean): {1000 * self.shoulder_spread_m:.2f} mm"
        )
        out += [f"note: {n}" for n in self.notes]
        return out
