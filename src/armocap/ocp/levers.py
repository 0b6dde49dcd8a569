"""The levers of a solve beyond the paper: the task contact, the marker weights, the marker set.

:class:`Levers` names one setting (docs/method.md#levers); :func:`lever_weights` turns its
weighting and marker set into the weight of each model marker, and :func:`with_weights` gives the
trial's data with those weights (the mechanics rebuilt, the IK poses that seed every guess solved
again with the same weights, so that a marker left out of the fits is left out of the guesses
too).

Data-driven weights (``sta``): each marker j gets ``w_j = c / sigma_j^2``, with ``sigma_j^2`` its
residual variance per coordinate in a marker fit with uniform weights (the same contact and
marker set), ``sigma_j^2 = mean_k ||C_j q_k - mbar_kj||^2 / 3`` over its measured samples, and
``c`` such that the weights of the markers in the fit average 1.  These are the maximum-likelihood
weights of a least-squares fit whose errors are independent, isotropic and Gaussian with one
variance per marker (Aitken's generalised least squares; here one step of iteratively reweighted
least squares).  Soft-tissue artefacts differ by marker and segment (Leardini et al. 2005,
Gait Posture 21:212) and are mostly what the residual of a rigid-segment fit holds, so the
residual variance is the measure of each marker's artefact that covers every marker; the
variance of a distance to a rigid partner (the statistics stage's ``sta_distances.tsv``) needs a
partner on the same segment, which the paper's hand marker has not, and it sees only the
artefact along the pair.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from armocap.errors import DataError

ALL_MARKERS = "all"
"""The marker set name of all of a trial's markers."""

CONTACTS = ("none", "wheel")
WEIGHTINGS = ("uniform", "sta", "custom")


@dataclass(frozen=True)
class Levers:
    """One setting of the levers.

    Attributes
    ----------
    contact
        ``none`` or ``wheel`` (the hand's grip point on the rim at every node).
    weights
        ``uniform`` (the configured marker weights), ``sta`` (from the residual variance) or
        ``custom`` (``ocp.weights``' map).
    marker_set
        ``all`` or the name of a subset.
    markers
        The subset's markers, in the trial's order; None for all.
    """

    contact: str = "none"
    weights: str = "uniform"
    marker_set: str = ALL_MARKERS
    markers: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if self.contact not in CONTACTS:
            raise ValueError(f"contact must be one of {CONTACTS}, got {self.contact!r}")
        if self.weights not in WEIGHTINGS:
            raise ValueError(f"weights must be one of {WEIGHTINGS}, got {self.weights!r}")

    @property
    def is_paper(self) -> bool:
        """Whether these are the paper's levers (no contact, uniform weights, every marker)."""
        return self == Levers()

    def to_dict(self) -> dict[str, Any]:
        """A plain dict (a rule's params, a stats.json field)."""
        d = asdict(self)
        d["markers"] = None if self.markers is None else list(self.markers)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None) -> Levers:
        """From :meth:`to_dict`'s form; None gives the paper's levers."""
        if d is None:
            return cls()
        markers = d.get("markers")
        return cls(
            contact=str(d["contact"]),
            weights=str(d["weights"]),
            marker_set=str(d["marker_set"]),
            markers=None if markers is None else tuple(map(str, markers)),
        )

    def name(self, base: Levers) -> str:
        """The variant's directory name: the levers that differ from ``base``, or ``base``."""
        parts = []
        if self.contact != base.contact:
            parts.append(f"contact-{self.contact}")
        if self.weights != base.weights:
            parts.append(f"weights-{self.weights}")
        if self.markers != base.markers:
            parts.append(f"markers-{self.marker_set}")
        return "+".join(parts) or "base"

    def label(self, base: Levers) -> str:
        """A reader's label: what the variant changes against ``base``."""
        parts = []
        if self.contact != base.contact:
            parts.append("wheel contact" if self.contact == "wheel" else "no contact")
        if self.weights != base.weights:
            parts.append(f"{self.weights} weights")
        if self.markers != base.markers:
            parts.append(
                f"markers {self.marker_set}"
                + ("" if self.markers is None else f" ({', '.join(self.markers)})")
            )
        return " + ".join(parts) or "base"


def set_mask(names: Sequence[str], levers: Levers, *, trial: str = "") -> np.ndarray:
    """(m,) bool: the model markers in the levers' marker set (all of them for ``all``)."""
    if levers.markers is None:
        return np.ones(len(names), dtype=bool)
    missing = [m for m in levers.markers if m not in names]
    if missing:
        raise DataError(
            f"marker set {levers.marker_set} names {', '.join(missing)}, not model markers "
            f"({', '.join(names)})",
            trial=trial or None,
            field=f"grid.marker_sets.{levers.marker_set}",
        )
    return np.array([n in levers.markers for n in names], dtype=bool)


def sta_weights(
    residuals: np.ndarray, mask: np.ndarray, *, names: Sequence[str] | None = None, trial: str = ""
) -> tuple[np.ndarray, np.ndarray]:
    """The ``sta`` weights (module docstring) and each marker's residual SD per coordinate (m).

    ``residuals`` (N+1, m): a uniform-weight marker fit's residual norms, NaN where a marker is
    not measured; ``mask`` (m,): the markers in the fit (in the marker set, of configured weight
    > 0).  Markers outside it get weight 0 and SD NaN.  A marker of the set without a measured
    sample, or with a zero residual, is a DataError naming it (``names``).
    """
    r = np.asarray(residuals, dtype=float)
    mask = np.asarray(mask, dtype=bool)
    sd = np.full(r.shape[1], np.nan)
    for j in np.flatnonzero(mask):
        rj = r[:, j][np.isfinite(r[:, j])]
        if rj.size == 0 or not np.any(rj > 0):
            name = names[j] if names is not None else str(j)
            raise DataError(
                f"marker {name} has no measured sample with a residual in the uniform marker "
                "fit, so its residual variance (the sta weight) is undefined",
                trial=trial or None,
                field="ocp.weights",
            )
        sd[j] = float(np.sqrt(np.mean(rj**2) / 3.0))
    inv = np.where(mask, 1.0 / np.where(mask, sd, 1.0) ** 2, 0.0)
    return inv * (mask.sum() / inv.sum()), sd


def lever_weights(
    names: Sequence[str],
    model_weights: np.ndarray,
    levers: Levers,
    *,
    custom: Mapping[str, float] | None = None,
    sta: np.ndarray | None = None,
    trial: str = "",
) -> np.ndarray:
    """Each model marker's weight under ``levers``: the weighting (``uniform``: the model's;
    ``custom``: ``custom`` for the markers it names, the model's for the rest; ``sta``: ``sta``
    for the markers of model weight > 0), then 0 outside the marker set."""
    w = np.asarray(model_weights, dtype=float).copy()
    if levers.weights == "custom":
        if custom is None:
            raise DataError("custom weights need ocp.weights' map", trial=trial or None, field="ocp.weights")
        unknown = [m for m in custom if m not in names]
        if unknown:
            raise DataError(
                f"ocp.weights names {', '.join(unknown)}, not model markers",
                trial=trial or None,
                field="ocp.weights",
            )
        w = np.array([float(custom.get(n, wn)) for n, wn in zip(names, w)])
    elif levers.weights == "sta":
        if sta is None:
            raise DataError("sta weights need the uniform marker fit's weights", trial=trial or None)
        w = np.where(w > 0, np.asarray(sta, dtype=float), 0.0)  # a marker configured 0 stays out
    mask = set_mask(names, levers, trial=trial)
    w[~mask] = 0.0
    if not np.any(w > 0):
        raise DataError(
            "every marker has weight 0 under these levers", trial=trial or None, field="ocp.weights"
        )
    return w
