"""Compiled stage Functions (armocap.ocp.stages): the same bits as the interpreter, and their errors."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from armocap.errors import ConfigError, DataError
from armocap.mechanics.dnsm import build_mechanics
from armocap.mechanics.ik import solve_ik
from armocap.mechanics.simulate import simulate
from armocap.mechanics.verification import smooth_torque
from armocap.ocp.guess import initial_guess
from armocap.ocp.problem import build_problem
from armocap.ocp.solver import run_solve
from armocap.ocp.stages import (
    RECORD,
    STAGE_NAMES,
    compile_stages,
    find_compiler,
    fingerprint,
    load_stages,
    max_difference,
    stage_functions,
)
from conftest import make_arm_model
from settings_util import ocp_settings, solver_settings

H = 0.01
N = 12


def _need_compiler() -> None:
    if find_compiler() is None:
        if os.environ.get("CI"):
            pytest.fail("CI has no C compiler: the compiled stages cannot be tested")
        pytest.skip("no C compiler on this machine")


@pytest.fixture(scope="module")
def compiled(tmp_path_factory):
    """A test arm's mechanics and its compiled stage Functions (-O0: the quickest compile)."""
    _need_compiler()
    mech = build_mechanics(make_arm_model(), H)
    out = tmp_path_factory.mktemp("stages") / "stages"
    record = compile_stages(mech, out, enabled=True, flags="-O0", trial="test")
    return mech, out, record, load_stages(out, mech, trial="test")


def test_compiled_stages_equal_the_interpreter_bit_for_bit(compiled) -> None:
    mech, _, record, stages = compiled
    assert record["compiled"] and "-ffp-contract=off" in record["flags"]
    assert sorted(stages) == sorted(STAGE_NAMES)
    interpreted = stage_functions(mech)
    for seed in range(3):  # random inputs of every stage Function, every output
        assert max_difference(stages, interpreted, seed=seed) == 0.0


def test_a_solve_gives_the_same_bytes_compiled_or_interpreted(compiled) -> None:
    mech, _, _, stages = compiled
    model = make_arm_model()
    t = np.arange(N) * H + H / 2
    sim = simulate(mech, model.q0, smooth_torque(t))
    mbar = (sim.q @ mech.marker_matrix.T).reshape(N + 1, 6, 3)
    mbar = mbar + np.random.default_rng(3).normal(0.0, 0.002, mbar.shape)
    mbar[0] = (sim.q[0] @ mech.marker_matrix.T).reshape(6, 3)
    ik = solve_ik(mech, mbar, q_start=model.q0)
    guess = initial_guess(mech, model.q0, ik.q, 1, "linear", u_bound=None)
    results = []
    for st in (None, stages):
        problem = build_problem(mech, N, "min_torque_change", stages=st)
        result = run_solve(
            mech, problem, q0=model.q0, mbar=mbar, rate=1, init="linear", guess=guess,
            epsilon=0.05, settings=ocp_settings(u_bound=None), solver=solver_settings(),
        )  # fmt: skip
        results.append(result)
    a, b = results
    assert a.status == b.status == "success"
    assert a.iterations == b.iterations
    assert a.q.tobytes() == b.q.tobytes() and a.tau.tobytes() == b.tau.tobytes()
    assert a.objective == b.objective


def test_a_record_of_other_mechanics_is_refused(compiled, tmp_path) -> None:
    mech, out, _, _ = compiled
    other = build_mechanics(make_arm_model(), 2 * H)  # another time step
    assert fingerprint(other) != fingerprint(mech)
    with pytest.raises(DataError) as err:
        load_stages(out, other, trial="test")
    assert err.value.field == "fingerprint" and "forcerun stages" in str(err.value)


def test_a_missing_library_or_record_is_named(compiled, tmp_path) -> None:
    mech, _, record, _ = compiled
    copy = tmp_path / "stages"
    copy.mkdir()
    (copy / RECORD).write_text(json.dumps(record))  # the record without its library
    with pytest.raises(DataError) as err:
        load_stages(copy, mech, trial="test")
    assert "library is missing" in str(err.value) and err.value.file.endswith("stages.so")
    with pytest.raises(DataError) as err:
        load_stages(tmp_path / "nowhere", mech, trial="test")
    assert err.value.file.endswith(RECORD)


def test_the_weights_do_not_change_the_fingerprint() -> None:
    from dataclasses import replace

    model = make_arm_model()
    mech = build_mechanics(model, H)
    markers = {n: replace(s, weight=0.5) for n, s in model.markers.items()}
    assert fingerprint(build_mechanics(replace(model, markers=markers), H)) == fingerprint(mech)


def test_interpreted_by_choice_or_for_want_of_a_compiler(tmp_path) -> None:
    mech = build_mechanics(make_arm_model(), H)
    off = compile_stages(mech, tmp_path / "off", enabled=False)
    assert not off["compiled"] and "false" in off["reason"]
    assert load_stages(tmp_path / "off", mech) is None
    assert not (tmp_path / "off" / "stages.so").exists()
    with pytest.raises(ConfigError) as err:  # a configured compiler is never swapped for another
        compile_stages(mech, tmp_path / "none", enabled=True, compiler="/nonexistent/cc")
    assert err.value.field == "compile.compiler" and "/nonexistent/cc" in str(err.value)
    auto = compile_stages(mech, tmp_path / "auto", enabled="auto", compiler="/nonexistent/cc")
    assert not auto["compiled"] and "not found" in auto["reason"]


def test_a_failing_compile_falls_back_under_auto_and_stops_when_required(tmp_path) -> None:
    mech = build_mechanics(make_arm_model(), H)
    # `false` is a compiler that always fails
    auto = compile_stages(mech, tmp_path / "auto", enabled="auto", compiler="false")
    assert not auto["compiled"] and "compile failed" in auto["reason"]
    assert load_stages(tmp_path / "auto", mech) is None
    with pytest.raises(DataError) as err:
        compile_stages(mech, tmp_path / "req", enabled=True, compiler="false", trial="t1")
    assert "compile of the stage Functions failed" in str(err.value) and err.value.trial == "t1"
    assert not (tmp_path / "req" / RECORD).exists()
