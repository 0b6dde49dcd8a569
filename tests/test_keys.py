"""SolveKey (armocap.keys): one spelling of a solve's directory and wildcards, read back."""

from __future__ import annotations

import re

import pytest

from armocap.keys import BASE, SolveKey
from armocap.pipeline.variants import BASE as VARIANTS_BASE
from armocap.plots.plan import solve_keys
from workflow_util import ROOT


def keys():
    for variant in (BASE, "contact-wheel+weights-sta"):
        for window in (None, 0, 12):
            yield SolveKey("min_torque_change", "linear", 13, variant, window)


def test_a_key_spells_its_path_and_reads_it_back() -> None:
    assert (
        SolveKey("feasible", "constant", 3).path("steering") == "results/steering/solves/feasible/constant/n3"
    )
    assert (
        SolveKey("min_torque", "linear", 1, "markers-no_tip", 2).path("t", "stats.json")
        == "results/t/variants/markers-no_tip/solves/min_torque/linear/n1/windows/w2/stats.json"
    )
    for key in keys():
        for name in (None, "trajectory.tsv"):
            assert SolveKey.from_path(key.path("steering", name)) == key
        assert SolveKey.from_wildcards(key.wildcards()) == key
    assert BASE == VARIANTS_BASE


def test_the_wildcards_are_the_rules_own() -> None:
    """Every wildcard a key gives is one of the solve rules' outputs' (workflow/rules/ocp.smk)."""
    text = (ROOT / "workflow" / "rules" / "common.smk").read_text()
    assert 'SolveKey("{objective}", "{init}", "{rate}", variant, window)' in text
    for key in keys():
        pattern = SolveKey("{objective}", "{init}", "{rate}", key.variant if key.variant == BASE else "{variant}",
                           None if key.window is None else "{window}").path("{trial}")  # fmt: skip
        names = set(re.findall(r"{(\w+)}", pattern)) - {"trial"}
        assert names == set(key.wildcards())
        assert pattern.format(trial="t", **key.wildcards()) == key.path("t")


def test_the_figures_read_their_solves_by_key() -> None:
    paths = [SolveKey("feasible", "linear", n).path("t", "trajectory.tsv") for n in (1, 12)]
    assert solve_keys(paths) == {("feasible", "linear", 1): paths[0], ("feasible", "linear", 12): paths[1]}


@pytest.mark.parametrize(
    "bad", ["results/t/marker_fit/trajectory.tsv", "results/t/solves/feasible/linear/x3/a.tsv"]
)
def test_a_path_of_no_solve_is_refused(bad) -> None:
    with pytest.raises(ValueError, match="not a solve's path"):
        SolveKey.from_path(bad)
