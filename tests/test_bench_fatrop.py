"""The FATROP lever study's stage form (benchmarks/bench_fatrop.py): its inverse reparametrisation.

``--state inverse`` drops q_{k-1} from FATROP's stage state and recovers it as F_d^-1(u_k, q_k).
That is only the pipeline's problem if F_d^-1 inverts F_d exactly on admissible poses, so this
checks F_d^-1(u, F_d(u, q)) = q and F_d(u, F_d^-1(u, q)) = q to 1e-12 (a few hundred round-off
units for coordinates of order 1), for five random admissible poses and ten u each, with u up to
0.5 per component (rotations of up to 28 degrees per step, far beyond a 100 Hz step).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from armocap.mechanics.dnsm import build_mechanics
from armocap.mechanics.simulate import random_admissible_configuration
from armocap.model.arm import N_DOF
from conftest import make_arm_model

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import bench_fatrop  # a script beside the tests, not a package


def test_inverse_reparametrisation_undoes_the_step_exactly() -> None:
    model = make_arm_model()
    mech = build_mechanics(model, h=0.01)
    inverse = bench_fatrop.inverse_reparametrise(model)
    xs = mech.shoulder_point
    worst_back = worst_forward = 0.0
    for seed in range(5):
        rng = np.random.default_rng(seed)
        q = random_admissible_configuration(mech, rng, 0.5)
        for _ in range(10):
            u = rng.uniform(-0.5, 0.5, N_DOF)
            q_next = np.asarray(mech.reparametrise(u, q, xs, xs), dtype=float).ravel()
            assert np.abs(q_next - q).max() > 1e-3  # the step moved the arm
            back = np.asarray(inverse(u, q_next), dtype=float).ravel()
            forward = np.asarray(
                mech.reparametrise(u, np.asarray(inverse(u, q)), xs, xs), dtype=float
            ).ravel()
            worst_back = max(worst_back, float(np.abs(back - q).max()))
            worst_forward = max(worst_forward, float(np.abs(forward - q).max()))
    assert worst_back < 1e-12
    assert worst_forward < 1e-12
