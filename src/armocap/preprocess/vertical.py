"""Is the configured up axis (``vertical``) the lab's? Checked against the arm's posture.

A wrong ``vertical`` keeps every distance and every joint angle: only gravity changes, and with
it every torque. The markers cannot measure gravity, but a seated or standing subject's posture
and a lab's floor tell where up is:

* **Upside down.** Along the true up axis the shoulder centre lies above the elbow (the
  epicondyles' midpoint) in nearly every frame of an arm task that starts or ends at rest; along
  its opposite, in none. A window in which the shoulder is below the elbow in fewer than
  :data:`MIN_ABOVE` of the frames is refused, naming ``vertical`` (unless a static trial, whose
  own posture check has passed, vouches for the axis: then the arm is held overhead).
* **A horizontal axis.** Calibration squares lie on the floor, so a lab's origin is at floor
  level and a seated or standing subject's shoulder :data:`FLOOR_HEIGHTS` above it. Where another
  axis puts the shoulder at such a height and the configured one does not, and the upper arm
  points more nearly along that other axis (its median direction from the elbow to the
  shoulder), the run warns, naming ``vertical`` and the axis that fits.

Neither is a proof: an athlete's arm (wheelchair racing: the shoulder above the elbow in 32 % of
the frames) or a lab with its origin on a table passes both without a word, which is why the
second check only warns.  ``cleaning.json`` records the figures under ``vertical``.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING, Any

import numpy as np

from armocap.errors import DataError

if TYPE_CHECKING:
    from armocap.config import TrialConfig

_log = logging.getLogger(__name__)

MIN_ABOVE = 0.05
"""The least fraction of the window's frames in which the shoulder must lie above the elbow
along the configured up axis."""

FLOOR_HEIGHTS = (0.6, 2.0)
"""m: the shoulder's height above a floor-level origin for a subject seated, kneeling or standing
(a seated adult's is about 0.9-1.1 m, a standing one's 1.2-1.5 m)."""

MIN_LEAD = 0.2
"""How much larger the upper arm's median component along another axis must be than along the
configured up axis for the warning."""

AXES = ("+x", "-x", "+y", "-y", "+z", "-z")


def _unit(axis: str) -> np.ndarray:
    v = np.zeros(3)
    v["xyz".index(axis[1])] = 1.0 if axis[0] == "+" else -1.0
    return v


def check_vertical(shoulder: np.ndarray, elbow: np.ndarray, trial: TrialConfig) -> dict[str, Any]:
    """The posture's figures along every lab axis (``cleaning.json``'s ``vertical``); refuses an
    upside-down ``vertical`` and warns of a horizontal one (module docstring).

    Parameters
    ----------
    shoulder, elbow
        The shoulder centre and the elbow's landmark midpoint over the window, shape (n, 3), m.
    trial
        Its ``vertical``, ``static``, name and file (for the messages).
    """
    ok = np.isfinite(shoulder).all(axis=1) & np.isfinite(elbow).all(axis=1)
    s, e = shoulder[ok], elbow[ok]
    if not len(s):
        return {
            "axis": trial.vertical,
            "note": "not checked: no frame with the shoulder and both epicondyles",
        }
    arm = s - e
    arm = arm / np.linalg.norm(arm, axis=1, keepdims=True)
    above = {a: float(np.mean(arm @ _unit(a) > 0.0)) for a in AXES}
    component = {a: float(np.median(arm @ _unit(a))) for a in AXES}
    height = {a: float(np.median(s @ _unit(a))) for a in AXES}
    up = trial.vertical
    record: dict[str, Any] = {
        "axis": up,
        "shoulder_above_elbow_fraction": above[up],
        "upper_arm_component": component,
        "shoulder_coordinate_m": height,
        "n_frames": len(s),
    }
    field = f"trials.{trial.name}.vertical"
    if above[up] < MIN_ABOVE:
        if trial.static is not None:  # its posture check passed: an arm held overhead
            record["note"] = "the shoulder below the elbow: the static trial's posture vouches for the axis"
            return record
        best = max(AXES, key=lambda a: above[a] + component[a])
        raise DataError(
            f"along the up axis {up} (vertical) the shoulder centre lies below the elbow in "
            f"{100 * (1 - above[up]):.0f} % of the window's {len(s)} frames (by "
            f"{1000 * float(np.median((e - s) @ _unit(up))):.0f} mm median): a seated or standing "
            f"subject's shoulder is above the elbow, so up is probably {best} (the shoulder above the "
            f"elbow in {100 * above[best]:.0f} % of the frames); with {up}, gravity would pull the arm "
            f"upwards and every torque would be wrong. Set vertical to the lab's up axis; if the arm "
            f"is held above the shoulder for the whole window, add the trial's static trial "
            f"(trials.<trial>.static), whose posture then decides",
            trial=trial.name,
            file=trial.file,
            field=field,
        )
    low, high = FLOOR_HEIGHTS
    floor = [
        a
        for a in AXES
        if a[1] != up[1] and low <= height[a] <= high and component[a] > component[up] + MIN_LEAD
    ]
    if floor and not low <= height[up] <= high:
        other = max(floor, key=lambda a: component[a])
        record["suggested"] = other
        _log.warning(
            "trial %s: %s: vertical %s may be wrong, %s fits the posture better: the shoulder sits "
            "%.2f m along %s from the lab's origin (%.2f m along %s), as a seated or standing "
            "subject's shoulder sits %.1f-%.1f m above a floor-level origin, and the upper arm "
            "points more nearly along %s (median component %.2f against %.2f along %s); check "
            "trials.%s.vertical (gravity points down it, and every torque depends on it)",
            trial.name,
            trial.file,
            up,
            other,
            height[other],
            other,
            height[up],
            up,
            low,
            high,
            other,
            component[other],
            component[up],
            up,
            trial.name,
        )
    return record
