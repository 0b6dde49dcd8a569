"""Benchmark: does a moving shoulder slow a solve against a fixed one of the same N?

Run: ``python benchmarks/bench_moving_shoulder.py [--repeats 3]``.  The shipped trial (N = 49)
and a 2 s synthetic trial (N = 199) are prepared three times through the library functions the
rules call (bench_ocp.prepare_trial):

* ``fixed``: the shoulder fixed (the paper);
* ``moving, s const``: the same data with a moving shoulder whose path is the fixed point at
  every node, so the NLP has the same numbers: the cost of the formulation alone;
* ``moving``: ``shoulder: {labels: ..., mode: moving}``, the labels' centroid prescribed frame by
  frame (it moves by its noise, about 1 mm): a slightly different problem, whose iterations and
  pivoting in MUMPS may differ.

For each, the marker fit and the three grid objectives at n = 1 with the linear guess are built
and solved, the cases interleaved, ``--repeats`` times; the script prints the medians of the
build and solve times, the IPOPT iterations, and the ratios of the median solve times to the
fixed one's (goal: at most 1.10).  It never asserts on time.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import platform
import statistics
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from armocap.config import SCHEMA_PATH, validate_config
from armocap.mechanics.dnsm import build_mechanics
from armocap.names import GRID_OBJECTIVES
from armocap.ocp.problem import build_problem
from armocap.ocp.solver import OCPSettings, SolverSettings
from armocap.ocp.steps import TrialData, marker_fit_step
from bench_ocp import load, load_config, prepare_trial, solve_once, synthetic_trial


def _moving(entry: dict) -> dict:
    """The trial's shoulder in its object form with mode moving, the schema's defaults filled in."""
    trial = copy.deepcopy(entry)
    trial["shoulder"] = {"labels": list(entry["shoulder"]), "mode": "moving"}
    done = validate_config({"trials": {"bench": trial}}, SCHEMA_PATH)
    return {"shoulder": done["trials"]["bench"]["shoulder"]}


def _constant_path(data: TrialData) -> TrialData:
    """``data`` with a moving shoulder whose path is its fixed point at every node."""
    model = dataclasses.replace(data.model, shoulder_mode="moving", shoulder_source="constant (benchmark)")
    path = np.tile(data.model.shoulder_point, (data.n_steps + 1, 1))
    return dataclasses.replace(data, model=model, mech=build_mechanics(model, data.mech.h), shoulder=path)


def _time_case(data, objective, residual, settings, solver) -> tuple[float, float, int, str]:
    """(build s, solve s, iterations, status) of one solve of ``objective`` at n = 1, linear."""
    t0 = time.perf_counter()
    if objective == "marker_fit":
        _, _, result = marker_fit_step(data, settings=settings, solver=solver, trial="bench")
        return result.build_s, result.solve_s, result.iterations, result.status
    problem = build_problem(data.mech, data.n_steps, objective, lift_residual_sum=solver.lift_residual_sum)
    build = time.perf_counter() - t0
    result = solve_once(data, problem, residual, rate=1, init="linear", settings=settings, solver=solver)
    return build + result.build_s, result.solve_s, result.iterations, result.status


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    cfg = load_config()
    settings = OCPSettings.from_dict(cfg["ocp"])
    solver = SolverSettings.from_dict(cfg["solver"])
    print(f"machine: {platform.machine()}, {platform.processor() or 'cpu'}, Python {platform.python_version()}, "
          f"CasADi {ca.__version__}; load {load()}")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        entry = cfg["trials"]["steering"]
        cases = {
            49: (
                prepare_trial(cfg, work / "f49"),
                prepare_trial(cfg, work / "m49", overrides=_moving(entry)),
            ),
        }
        long_fixed = synthetic_trial(cfg, work / "f199", 2.0, 4)
        csv = work / "f199" / "synth_2s.csv"
        long_moving = prepare_trial(
            cfg, work / "m199",
            overrides={"file": str(csv), "window": [0.20, 2.19], **_moving(entry)}, name="synth_2s_moving",
        )  # fmt: skip
        cases[long_fixed.n_steps] = (long_fixed, long_moving)
        for n, (fixed, moving) in cases.items():
            assert fixed.n_steps == moving.n_steps == n and moving.mech.moving and not fixed.mech.moving
            trials = {"fixed": fixed, "moving, s const": _constant_path(fixed), "moving": moving}
            print(f"\nN = {n}: median over {args.repeats} runs, the cases interleaved")
            residual = {}
            for label, data in trials.items():
                _, stats, _ = marker_fit_step(data, settings=settings, solver=solver, trial="bench")
                residual[label] = stats["residual_per_node"]
            for objective in ("marker_fit", *GRID_OBJECTIVES):
                runs: dict[str, list[tuple[float, float, int, str]]] = {k: [] for k in trials}
                for _ in range(args.repeats):
                    for label, data in trials.items():
                        runs[label].append(_time_case(data, objective, residual[label], settings, solver))
                parts = []
                base = statistics.median(r[1] for r in runs["fixed"])
                for label, v in runs.items():
                    build, solve = statistics.median(r[0] for r in v), statistics.median(r[1] for r in v)
                    state = "/".join(sorted({r[3] for r in v}))
                    ratio = "" if label == "fixed" else f", x{solve / base:.3f}"
                    parts.append(f"{label}: {build:.3f} + {solve:.3f} s ({v[0][2]} it, {state}{ratio})")
                print(f"  {objective:<18s} " + " | ".join(parts))


if __name__ == "__main__":
    main()
