"""The levers beyond the paper's grid: which variants of each trial's solves to run, and where.

A *variant* is one setting of the three levers the paper names as future work
(docs/method.md#levers):

- ``contact``: ``none`` or ``wheel`` (the hand's grip point held on the wheel's rim);
- ``weights``: ``uniform`` (the configured marker weights, 1 by default: the paper), ``sta``
  (weights from the markers' residual variance) or ``custom`` (the map ``ocp.weights``);
- ``marker_set``: which of the trial's markers enter the fits (``all``, or a named subset).

Each trial has a *base* variant, its own settings: ``trials.<t>.task.contact``, ``ocp.weights``
and all its markers.  The base grid lives where it always has
(``results/<t>/marker_fit/``, ``results/<t>/solves/<objective>/<init>/n<rate>/``); every other
variant has its own marker fit (so its own epsilon) and grid under
``results/<t>/variants/<variant>/``, named by the levers that differ from the base, for example
``contact-wheel``, ``weights-sta``, ``markers-distal`` or ``contact-wheel+weights-sta+markers-distal``.

The variants come from two places in ``grid``: the lever axes ``grid.contact``, ``grid.weights``
and ``grid.marker_sets`` cross the whole grid (each with the base value added), and
``grid.ablation`` runs each of its lever values alone, and the first of each together, at its
own objectives x inits and every rate.  A trial without a wheel skips the contact lever; an
ablation marker set naming a marker the trial does not have is skipped for that trial (the grid's
own marker sets must fit every trial: :func:`armocap.config.validate_config` checks them).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from armocap.config import has_wheel
from armocap.errors import ConfigError
from armocap.keys import BASE
from armocap.ocp.levers import ALL_MARKERS, Levers

__all__ = ["BASE", "TrialPlan", "base_levers", "plan", "plan_trial"]


@dataclass(frozen=True)
class TrialPlan:
    """A trial's variants and the solves of each.

    Attributes
    ----------
    base
        The trial's own levers.
    variants
        Variant name -> levers, the base excluded, in a stable order.
    solves
        Variant name -> its (objective, init, rate) solves; the base's is the paper's grid.
    ablation
        The ablation's variant names (a subset of ``variants``), in their order: each lever
        alone, then all together.
    skipped
        Why a lever value was not planned for this trial (no wheel, markers missing).
    """

    base: Levers
    variants: dict[str, Levers]
    solves: dict[str, list[tuple[str, str, int]]]
    ablation: list[str]
    skipped: list[str]

    def levers(self, variant: str) -> Levers:
        """The levers of ``variant`` (``base`` included)."""
        return self.base if variant == BASE else self.variants[variant]

    def label(self, variant: str) -> str:
        """A reader's label of ``variant``: what it changes against the base."""
        return self.levers(variant).label(self.base)


def base_levers(trial: Mapping[str, Any], ocp: Mapping[str, Any]) -> Levers:
    """A validated trial entry's own levers (with the validated ``ocp`` section)."""
    weights = ocp["weights"]
    return Levers(
        contact=str(trial["task"]["contact"]),
        weights="custom" if isinstance(weights, Mapping) else str(weights),
    )


def _marker_set(name: str, markers: Any, trial_markers: Sequence[str]) -> Levers | None:
    """The levers' marker part for set ``name`` (None if the trial lacks one of its markers)."""
    if markers == ALL_MARKERS or set(markers) == set(trial_markers):
        return Levers(marker_set=ALL_MARKERS)
    if not set(markers) <= set(trial_markers):
        return None
    return Levers(marker_set=str(name), markers=tuple(m for m in trial_markers if m in set(markers)))


def _with(
    base: Levers, *, contact: str | None = None, weights: str | None = None, ms: Levers | None = None
) -> Levers:
    return Levers(
        contact=base.contact if contact is None else contact,
        weights=base.weights if weights is None else weights,
        marker_set=base.marker_set if ms is None else ms.marker_set,
        markers=base.markers if ms is None else ms.markers,
    )


def plan_trial(name: str, trial: Mapping[str, Any], config: Mapping[str, Any]) -> TrialPlan:
    """The variants of one trial (validated entry) under the validated ``config``."""
    grid = config["grid"]
    base = base_levers(trial, config["ocp"])
    markers = list(trial["markers"])
    wheel = has_wheel(trial)
    skipped: list[str] = []
    paper = [(o, i, int(n)) for o in grid["objectives"] for i in grid["inits"] for n in grid["rates"]]
    variants: dict[str, Levers] = {}
    solves: dict[str, list[tuple[str, str, int]]] = {BASE: paper}

    def add(levers: Levers, keys: Iterable[tuple[str, str, int]]) -> str:
        vname = levers.name(base)
        if vname != BASE:
            variants.setdefault(vname, levers)
        have = solves.setdefault(vname, [])
        have += [k for k in keys if k not in have]
        return vname

    def contacts(values: Iterable[str]) -> list[str]:
        out = []
        for c in values:
            if c == "wheel" and not wheel:
                skipped.append(f"contact wheel: trial '{name}' has no wheel (trials.{name}.task.wheel)")
            else:
                out.append(c)
        return out

    def sets(defs: Mapping[str, Any]) -> list[Levers]:
        out = []
        for set_name, set_markers in defs.items():
            ms = _marker_set(set_name, set_markers, markers)
            if ms is None:  # only the ablation's sets get here (validate_config checks the grid's)
                missing = sorted(set(set_markers) - set(markers))
                skipped.append(f"marker set {set_name}: trial '{name}' has no {', '.join(missing)}")
            else:
                out.append(ms)
        return out

    # the lever axes, crossed with the whole grid (the base value of each always in)
    axis_c = list(dict.fromkeys([base.contact, *contacts(grid.get("contact") or [])]))
    axis_w = list(dict.fromkeys([base.weights, *(grid.get("weights") or [])]))
    axis_m = [Levers()] + [m for m in sets(grid.get("marker_sets") or {}) if m != Levers()]
    for c, w, ms in itertools.product(axis_c, axis_w, axis_m):
        add(_with(base, contact=c, weights=w, ms=ms), paper)

    ablation: list[str] = []
    ab = grid.get("ablation") if trial["ablation"] else None  # trials.<t>.ablation false: none
    if ab:
        # a subset of the paper's grid (validate_config): the base has these solves already
        keys = [(o, i, int(n)) for o in ab["objectives"] for i in ab["inits"] for n in grid["rates"]]
        alone = (
            [_with(base, contact=c) for c in contacts(ab.get("contact") or []) if c != base.contact]
            + [_with(base, weights=w) for w in ab.get("weights") or [] if w != base.weights]
            + [_with(base, ms=ms) for ms in sets(ab.get("marker_sets") or {}) if ms != Levers()]
        )
        for levers in alone:
            vname = add(levers, keys)
            if vname not in ablation:
                ablation.append(vname)
        if ab["together"]:
            first_c = next((v.contact for v in alone if v.contact != base.contact), None)
            first_w = next((v.weights for v in alone if v.weights != base.weights), None)
            first_m = next((v for v in alone if v.markers != base.markers), None)
            together = _with(
                base,
                contact=first_c,
                weights=first_w,
                ms=None
                if first_m is None
                else Levers(marker_set=first_m.marker_set, markers=first_m.markers),
            )
            if sum(x is not None for x in (first_c, first_w, first_m)) >= 2:
                vname = add(together, keys)
                if vname not in ablation:
                    ablation.append(vname)
    return TrialPlan(base=base, variants=variants, solves=solves, ablation=ablation, skipped=skipped)


def plan(config: Mapping[str, Any]) -> dict[str, TrialPlan]:
    """Every trial's plan (a validated config).  A lever value that no trial can take (the wheel
    where no trial has one, an ablation marker set whose markers no trial has) is a ConfigError:
    nothing of it would run, and nothing would say so."""
    plans = {name: plan_trial(name, trial, config) for name, trial in sorted(config["trials"].items())}
    ab = config["grid"].get("ablation") or {}
    wanted = (
        [("contact", "wheel", "contact wheel", "task.wheel")]
        if "wheel" in (list(config["grid"].get("contact") or []) + list(ab.get("contact") or []))
        else []
    )
    wanted += [
        ("marker_set", m, f"marker set {m}", "markers")
        for m in (ab.get("marker_sets") or {})
        if m != ALL_MARKERS
    ]
    for lever, value, what, field in wanted:
        taken = any(getattr(p.levers(v), lever) == value for p in plans.values() for v in (BASE, *p.variants))
        if not taken:
            where = (
                "grid.ablation.marker_sets"
                if lever == "marker_set"
                else "grid.contact / grid.ablation.contact"
            )
            raise ConfigError(
                f"{what}: no trial can take it ({'; '.join(s for p in plans.values() for s in p.skipped)}); "
                f"give a trial its {field}, or drop it from {where}",
                field=where,
            )
    return plans
