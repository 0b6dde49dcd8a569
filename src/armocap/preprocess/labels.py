"""The cleaning's labels and clock: a model marker's configured label matched to the file's, the
markers' order, and the window's time stamps checked (and regularised) against 1/rate.
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping

import numpy as np

from armocap.config import MarkerSpec, TrialConfig
from armocap.errors import DataError
from armocap.io.common import RATE_TOLERANCE, Recording, ambiguous_label_message, match_label
from armocap.names import MODEL_MARKERS


def _closest(label: str, labels: tuple[str, ...]) -> str:
    close = difflib.get_close_matches(label, labels, n=1, cutoff=0.3)
    return f"; closest match: '{close[0]}'" if close else ""


TIME_REGULAR_TOLERANCE = 1e-9
"""s: time steps of the window that differ from 1/rate by more than this are regularised."""


def _label_entries(trial: TrialConfig) -> list[tuple[str, str]]:
    """(name, label) of every label the motion file must hold: the motion-source markers, the
    shoulder labels and the cluster labels (``cluster:<body>[i]``) of bodies with landmarks."""
    specs = trial.specs
    entries = [(m, sp.label) for m, sp in specs.items() if sp.source == "motion"]
    entries += [(f"shoulder[{i}]", s) for i, s in enumerate(trial.shoulder)]
    for body in _landmark_bodies(trial):
        entries += [(f"cluster:{body}[{i}]", lab) for i, lab in enumerate((trial.clusters or {})[body])]
    return entries


def _landmark_bodies(trial: TrialConfig) -> list[str]:
    """The bodies whose clusters carry landmarks of the static trial, in the markers' order."""
    out: list[str] = []
    for sp in trial.specs.values():
        if sp.source == "static" and sp.body not in out:
            out.append(str(sp.body))
    return out


def _entry_field(name: str) -> str:
    if name.startswith("shoulder"):
        return "shoulder"
    if name.startswith("cluster:"):
        return f"clusters.{name[len('cluster:') :].split('[')[0]}"
    return f"markers.{name}"


def _resolve_labels(
    rec: Recording, trial: TrialConfig, entries: list[tuple[str, str]] | None = None, file: object = None
) -> tuple[dict[str, str], list[str]]:
    """Map each model marker and shoulder label to the file's label (see ``match_label``).

    Returns
    -------
    resolved
        name (model marker or ``shoulder[i]``) -> the file's label.
    notes
        One line per subject or asset prefix through which labels were matched.
    """
    resolved: dict[str, str] = {}
    by_prefix: dict[str, list[str]] = {}
    entries = _label_entries(trial) if entries is None else entries
    for name, label in entries:
        field_name = _entry_field(name)
        context = {"trial": trial.name, "file": trial.file if file is None else file, "field": field_name}
        matches = match_label(label, rec.labels)
        if not matches:
            raise DataError(
                f"label '{label}' is not in the file{_closest(label, rec.labels)}; "
                f"labels present: {', '.join(rec.labels)}",
                **context,
            )
        if len(matches) > 1:
            raise DataError(ambiguous_label_message(label, matches), **context)
        if matches[0] != label:
            by_prefix.setdefault(matches[0][: -len(label)], []).append(label)
        for other, taken in resolved.items():
            shared = (other.startswith("shoulder") and name.startswith("shoulder")) or any(
                n.startswith("cluster:") for n in (other, name)
            )  # a cluster's marker may also be tracked as a model marker (a technical marker)
            if taken == matches[0] and not shared:
                raise DataError(
                    f"label '{label}' names the file's '{taken}', which is already "
                    f"{other}; every model marker needs its own label",
                    **context,
                )
        resolved[name] = matches[0]
    notes = [
        f"labels matched behind the prefix '{prefix}': {', '.join(found)}"
        for prefix, found in by_prefix.items()
    ]
    return resolved, notes


def _window_times(
    times: np.ndarray, first_w: int, last_w: int, rec: Recording, trial: TrialConfig
) -> tuple[np.ndarray, float]:
    """The window's time stamps, checked to step by 1/rate and regularised when rounded.

    Returns
    -------
    t
        Shape (n,), s: the file's times, or ``t_first + k / rate`` where they differ from that
        by more than :data:`TIME_REGULAR_TOLERANCE` (time stamps rounded to few decimals).
    correction
        Largest change made (s), 0 if none.
    """
    t = times[first_w : last_w + 1]
    steps = np.diff(t)
    off = np.flatnonzero(np.abs(steps * rec.rate - 1.0) > RATE_TOLERANCE)
    if off.size:
        k = int(off[0])
        listed = ", ".join(f"{first_w + i}-{first_w + i + 1}" for i in off[:3])
        raise DataError(
            f"the window's time stamps do not step by 1/rate = {1000 / rec.rate:.4g} ms: frames "
            f"{listed} step by {1000 * steps[k]:.4g} ms (t = {t[k]:.6g} then {t[k + 1]:.6g} s), a "
            f"dropped or doubled frame; re-export the recording or choose a window without it",
            trial=trial.name,
            file=trial.file,
            field=str(rec.meta.get("time_field", "t")),
        )
    regular = t[0] + np.arange(t.size) / rec.rate
    correction = float(np.abs(regular - t).max())
    if correction > TIME_REGULAR_TOLERANCE:
        return regular, correction
    return t, 0.0


def marker_order(specs: Mapping[str, MarkerSpec]) -> list[str]:
    """The clean table's marker order: the paper's when the set is the paper's six, else the config's."""
    if set(specs) == set(MODEL_MARKERS):
        return list(MODEL_MARKERS)
    return list(specs)
