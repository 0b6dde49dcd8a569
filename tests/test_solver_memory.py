"""The allocator setting of the solves (armocap.ocp.solver.keep_freed_memory): glibc keeps the
memory MUMPS frees between factorisations; the arithmetic, and so every answer, is the same
bit for bit. One min. torque change solve of a simulated motion (24 steps, 3 mm noise) in two processes, one with
the setting and one without (ARMOCAP_MALLOC=system): the same solution, to the last bit."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

SOLVE = """
import json, sys
import numpy as np
sys.path.insert(0, {tests!r})
from conftest import make_arm_model
from armocap.mechanics.dnsm import build_mechanics
from armocap.mechanics.ik import solve_ik
from armocap.mechanics.simulate import simulate
from armocap.mechanics.verification import smooth_torque
from armocap.ocp.guess import initial_guess
from armocap.ocp.problem import build_problem
from armocap.ocp.solver import keep_freed_memory, run_solve
from settings_util import ocp_settings, solver_settings

model = make_arm_model()
mech = build_mechanics(model, 0.01)
n = 24
sim = simulate(mech, model.q0, smooth_torque(np.arange(n) * 0.01 + 0.005))
markers = (sim.q @ mech.marker_matrix.T).reshape(n + 1, 6, 3)
markers = markers + np.random.default_rng(11).normal(0.0, 0.003, markers.shape)
ik = solve_ik(mech, markers, q_start=model.q0)
guess = initial_guess(mech, model.q0, ik.q, 1, "linear", u_bound=None)
result = run_solve(mech, build_problem(mech, n, "min_torque_change"), q0=model.q0, mbar=markers, rate=1,
                   init="linear", guess=guess, epsilon=1.5 * float(np.sum((ik.q @ mech.marker_matrix.T
                   - markers.reshape(n + 1, -1)) ** 2)), settings=ocp_settings(u_bound=None),
                   solver=solver_settings())
print(json.dumps({{"kept": keep_freed_memory(), "status": result.status,
                   "x": [float(v).hex() for v in np.ravel(result.q)] + [float(v).hex() for v in np.ravel(result.tau)]}}))
"""


def _solve(env: dict[str, str]) -> dict:
    code = SOLVE.format(tests=str(ROOT / "tests"))
    run = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT, timeout=300
    )
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(run.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(platform.system() != "Linux", reason="glibc's mallopt")
def test_kept_memory_changes_no_bit_of_a_solve() -> None:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    env.pop("ARMOCAP_MALLOC", None)
    kept = _solve(env)
    system = _solve({**env, "ARMOCAP_MALLOC": "system"})
    assert kept["kept"] is True and system["kept"] is False
    assert kept["status"] == system["status"] == "success"
    assert kept["x"] == system["x"]
