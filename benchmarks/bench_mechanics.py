"""Benchmark of the mechanics core: build, one forward step, a 10 s free simulation.

Run: ``python benchmarks/bench_mechanics.py [--repeats 7]``.  Prints the machine, then the median
(and min, max) wall time of each task over the repeats.  Targets: build of the one-step Functions
and their derivatives < 1 s; one forward step (Newton on eq. 2) < 1 ms.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import casadi as ca
import numpy as np

from armocap.mechanics.dnsm import Mechanics, build_mechanics
from armocap.mechanics.ik import solve_ik
from armocap.mechanics.simulate import forward_step, random_velocity, simulate
from armocap.model.arm import N_DOF, N_Q, ArmModel


def _fixture_model() -> ArmModel:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from conftest import make_arm_model  # the tests' plausible arm, no data file needed

    return make_arm_model()


def timed(fn: Callable[[], object], repeats: int) -> list[float]:
    """Wall times (s) of ``repeats`` calls of ``fn``."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def report(name: str, times: list[float], unit: float, unit_name: str, target: str = "") -> None:
    med = statistics.median(times) / unit
    print(
        f"{name:<48s} median {med:9.3f} {unit_name}  (min {min(times) / unit:.3f}, "
        f"max {max(times) / unit:.3f}, n={len(times)}) {target}"
    )


def build_with_derivatives(model: ArmModel) -> Mechanics:
    """build_mechanics plus the derivative Functions an NLP needs (Jacobians, Hessian of eq. 2)."""
    mech = build_mechanics(model)
    u = ca.SX.sym("u", N_DOF)
    qp, q, qn = (ca.SX.sym(n, N_Q) for n in ("qp", "q", "qn"))
    tp, t = ca.SX.sym("tp", N_DOF), ca.SX.sym("t", N_DOF)
    lam, mu = ca.SX.sym("lam", N_DOF), ca.SX.sym("mu", N_Q)
    x = ca.vertcat(qp, q, qn, tp, t, u)
    r = mech.del_residual(qp, q, qn, tp, t)
    c = qn - mech.reparametrise(u, q, mech.shoulder_point, mech.shoulder_point)
    lagr = ca.dot(lam, r) + ca.dot(mu, c)
    f = ca.Function("derivs", [x, lam, mu], [ca.jacobian(ca.vertcat(r, c), x), ca.hessian(lagr, x)[0]])
    f(np.zeros(x.shape[0]), np.zeros(N_DOF), np.zeros(N_Q))  # force construction
    return mech


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    print(f"platform: {platform.platform()}; python {platform.python_version()}; casadi {ca.__version__}")
    print(f"cpu: {platform.processor() or platform.machine()}; cpu count {os.cpu_count()}")

    model = _fixture_model()
    free = dataclasses.replace(model, gravity=np.zeros(3))
    build_times = timed(lambda: build_mechanics(model), args.repeats)
    report("build one-step Functions (build_mechanics)", build_times, 1e-3, "ms")
    report(
        "build + Jacobian and Hessian of eq. 2 and F_d",
        timed(lambda: build_with_derivatives(model), args.repeats),
        1e-3,
        "ms",
        "(target < 1000 ms)",
    )

    mech = build_mechanics(free)
    v0 = random_velocity(mech, model.q0, np.random.default_rng(0), 1.0)
    warm = simulate(mech, model.q0, np.zeros((200, N_DOF)), v0=v0)
    zero = np.zeros(N_DOF)
    steps = []
    for k in range(1, 200):
        steps += timed(
            lambda k=k: forward_step(mech, warm.q[k - 1], warm.q[k], zero, zero, warm.u[k - 1], k=k), 1
        )
    report("one forward step (Newton on eq. 2, tol 1e-12)", steps, 1e-3, "ms", "(target < 1 ms)")
    print(f"{'':<48s} Newton iterations per step: median {int(np.median(warm.iterations))}")
    report(
        "10 s free simulation (h = 0.01, 1000 steps)",
        timed(lambda: simulate(mech, model.q0, np.zeros((1000, N_DOF)), v0=v0), args.repeats),
        1.0,
        "s",
    )
    # IK of 50 frames of a simulated motion (noise-free markers), from the model pose
    markers = (warm.q[1:51] @ mech.marker_matrix.T).reshape(50, -1, 3)
    report(
        "IK of 50 frames (Levenberg-Marquardt in u)",
        timed(lambda: solve_ik(mech, markers, q_start=model.q0), args.repeats),
        1e-3,
        "ms",
        "(target < 1000 ms)",
    )


if __name__ == "__main__":
    main()
