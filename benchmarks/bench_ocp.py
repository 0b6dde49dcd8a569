"""Benchmark of the optimal control problems: NLP build, solves, marker fit and scaling in N.

Run: ``python benchmarks/bench_ocp.py [--repeats 5] [--quick] [--interpreted] [--max-duration 10] [--adaptive]``.
Prints the machine, then the median (min, max) wall time and CPU time of each task over the
repeats, never asserting on time.

* the shipped trial (N = 49, config/config.yaml), its inputs made in a temporary directory by the
  library functions (clean_trial, personalise, build_mechanics, solve_ik, compile_stages ->
  markers_clean.tsv, model.json, ik.tsv, stages/ -> load_trial_data):
  (a) building one NLP (build_problem + casadi.nlpsol) per objective (target < 2 s);
  (b) a solve of each hard-constraint objective at n = 1 with the linear guess (target < 1 s);
  (c) the marker fit (marker_fit_step; target < 5 s);
  with the IPOPT iteration counts and their ratios next to the paper's (the paper's marker fit
  took about 20 times the iterations of the feasible solve and about 10 times those of the
  torque solves);
* scaling: synthetic trials made by ``python -m armocap.synth`` with movement windows of 2, 5 and
  10 s (N = 199, 499 and 999 steps at 100 Hz) next to the shipped one (N = 49): build and solve
  of min_torque_change (n = 1, linear guess), time per N, the peak memory of the build and
  solves, and the log-log slope (goal: 1, linear); then, from one more solve with IPOPT's
  journal written to a file, the KKT factorisations per iteration, the inertia corrections
  among them, MUMPS's factor storage per node and the time per factorisation; with
  ``--adaptive`` the same solves under IPOPT's adaptive barrier beside them (iterations, time,
  the objective's relative difference).

The stage Functions are compiled (compile.flags of the config) unless ``--interpreted``; the
compile's time is printed (it is the rule stages' time, once per trial).  Wall time on a
shared machine includes other processes' load; the CPU time of this process is printed next to
it (and the load average before each section).  The whole script takes about 10 minutes on a
2-core machine (``--max-duration 5``: about 3; ``--quick``: fewer repeats).
"""

from __future__ import annotations

import argparse
import contextlib
import multiprocessing
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from armocap import config as armocap_config
from armocap.config import CleaningSettings, TrialConfig, merged_cleaning
from armocap.files import write_tsv_atomic
from armocap.io.tables import measured_marker_array, shoulder_path
from armocap.mechanics.dnsm import build_mechanics
from armocap.mechanics.ik import solve_ik
from armocap.mechanics.tables import ik_table, time_step
from armocap.model.personalise import personalise
from armocap.names import GRID_OBJECTIVES, OBJECTIVES
from armocap.ocp.guess import included_nodes, initial_guess
from armocap.ocp.horizon import HorizonSettings, cut_nodes, split_windows
from armocap.ocp.problem import Problem, build_problem
from armocap.ocp.solver import OCPSettings, SolveResult, SolverSettings, epsilon_for, run_solve
from armocap.ocp.stages import compile_stages
from armocap.ocp.steps import TrialData, load_trial_data, marker_fit_step, solve_step, trial_mechanics
from armocap.ocp.windowed import stitch_marker_fit, stitch_solve, window_data, window_outputs, window_part
from armocap.preprocess.cleaning import clean_trial

ROOT = Path(__file__).resolve().parents[1]
TRIAL = "steering"
PAPER_RATIO_FEASIBLE = 20.0  # marker fit iterations / feasible solve iterations (Gail et al.)
PAPER_RATIO_TORQUE = 10.0  # marker fit iterations / torque solves' iterations


# ---------------------------------------------------------------------------------------------
# inputs
# ---------------------------------------------------------------------------------------------


def load_config() -> dict[str, Any]:
    """config/config.yaml, validated (defaults filled in)."""
    return armocap_config.load_config(ROOT / "config" / "config.yaml", ROOT / "config" / "schema.yaml")


COMPILED = True  # --interpreted sets False: the stage Functions in CasADi's SX virtual machine
COMPILE_SECONDS: dict[str, float] = {}  # a trial's clean-marker file -> seconds of its compile_stages


def prepare_trial(
    cfg: Mapping[str, Any], workdir: Path, *, overrides: Mapping[str, Any] | None = None, name: str = TRIAL
) -> TrialData:
    """The pipeline's inputs of one trial made in ``workdir`` and read back as TrialData.

    The config's ``trials.steering`` entry, with ``overrides`` (e.g. another file and window),
    goes through clean_trial, personalise, build_mechanics and solve_ik exactly as the rules
    clean, personalise and ik do; the tables are written and read with load_trial_data.
    """
    entry = {**cfg["trials"][TRIAL], **dict(overrides or {})}
    trial = TrialConfig.from_dict(name, entry, ROOT)
    cleaning = merged_cleaning(cfg["cleaning"], entry)
    clean, report = clean_trial(trial, CleaningSettings.from_dict(cleaning))
    model = personalise(clean, trial, shoulder_record=report.to_dict().get("shoulder"))
    mech = build_mechanics(model, time_step(clean["t"]))
    # the model's markers in its order, as rule ik takes them (any marker set)
    measured = measured_marker_array(clean, fit_filled=cleaning["fit_filled"], names=mech.marker_names)
    shoulder = shoulder_path(clean) if mech.moving else None
    ik = solve_ik(mech, measured, q_start=model.q0, shoulder=shoulder)
    workdir.mkdir(parents=True, exist_ok=True)
    paths = {k: workdir / f"{name}_{k}" for k in ("markers_clean.tsv", "model.json", "ik.tsv")}
    write_tsv_atomic(paths["markers_clean.tsv"], clean)
    model.to_json(paths["model.json"])
    write_tsv_atomic(paths["ik.tsv"], ik_table(clean["t"], ik, mech.marker_names))
    stages = workdir / f"{name}_stages"
    t0 = time.perf_counter()
    compile_stages(
        trial_mechanics(
            paths["model.json"], paths["markers_clean.tsv"], name
        ),  # the mechanics the rules build
        stages,
        enabled=COMPILED or False,
        flags=cfg["compile"]["flags"],
        trial=name,
    )
    COMPILE_SECONDS[str(paths["markers_clean.tsv"])] = time.perf_counter() - t0
    return load_trial_data(
        paths["model.json"],
        paths["markers_clean.tsv"],
        paths["ik.tsv"],
        name,
        fit_filled=cleaning["fit_filled"],
        stages_dir=stages,
    )


def synthetic_trial(cfg: Mapping[str, Any], workdir: Path, duration: float, cycles: int) -> TrialData:
    """A longer synthetic trial from the synth CLI; window [0.20, 0.20 + duration - 0.01] s."""
    stem = f"synth_{duration:g}s"
    csv, truth = workdir / f"{stem}.csv", workdir / f"{stem}.truth.tsv"
    subprocess.run(
        [sys.executable, "-m", "armocap.synth", "--csv", str(csv), "--truth", str(truth),
         "--move-duration", f"{duration:g}", "--cycles", str(cycles)],
        check=True, stdout=subprocess.DEVNULL,
    )  # fmt: skip
    window = [0.20, round(0.20 + duration - 0.01, 6)]
    return prepare_trial(
        cfg, workdir, overrides={"file": str(csv), "truth": str(truth), "window": window}, name=stem
    )


# ---------------------------------------------------------------------------------------------
# timing helpers
# ---------------------------------------------------------------------------------------------


@dataclass
class Times:
    wall: list[float]
    cpu: list[float]


def timed(fn: Callable[[], object], repeats: int) -> tuple[Times, list[object]]:
    """Wall and CPU times (s) of ``repeats`` calls of ``fn``, and its return values."""
    t = Times([], [])
    out = []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        out.append(fn())
        t.wall.append(time.perf_counter() - w0)
        t.cpu.append(time.process_time() - c0)
    return t, out


def fmt(values: list[float], unit: float = 1.0, name: str = "s") -> str:
    med = statistics.median(values) / unit
    return f"median {med:7.3f} {name} (min {min(values) / unit:.3f}, max {max(values) / unit:.3f}, n={len(values)})"


def report(label: str, t: Times, target: str = "") -> None:
    print(f"  {label:<44s} wall {fmt(t.wall)}  cpu {statistics.median(t.cpu):.3f} s {target}")


def reset_peak_memory() -> None:
    """Reset this process's peak resident memory (Linux: /proc/self/clear_refs, 5); else a no-op."""
    with contextlib.suppress(OSError):
        Path("/proc/self/clear_refs").write_text("5")


def peak_memory_mb() -> float:
    """Peak resident memory of this process since the last reset (MB; VmHWM), NaN if unknown."""
    with contextlib.suppress(OSError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) / 1024.0
    return float("nan")


def load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


@contextlib.contextmanager
def capture_nlpsol() -> Iterator[list[ca.Function]]:
    """Record every solver that casadi.nlpsol makes (to read its per-call statistics)."""
    made: list[ca.Function] = []
    original = ca.nlpsol

    def wrapped(*args: Any, **kwargs: Any) -> ca.Function:
        solver = original(*args, **kwargs)
        made.append(solver)
        return solver

    ca.nlpsol = wrapped
    try:
        yield made
    finally:
        ca.nlpsol = original


def eval_seconds(solver: ca.Function) -> float:
    """Wall time of the solver's NLP function evaluations (f, g, gradients, Jacobian, Hessian)."""
    stats = solver.stats()
    return float(sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_")))


def build_nlp(data: TrialData, objective: str, solver: SolverSettings) -> tuple[Problem, ca.Function]:
    """build_problem + the nlpsol construction (what one job spends before solving)."""
    problem = build_problem(
        data.mech, data.n_steps, objective, lift_residual_sum=solver.lift_residual_sum, stages=data.stages
    )
    nlp = ca.nlpsol("dmocc", solver.name, problem.nlp, solver.casadi_options(problem))
    return problem, nlp


def solve_once(
    data: TrialData, problem: Problem, residual_per_node: np.ndarray, *, rate: int, init: str,
    settings: OCPSettings, solver: SolverSettings, guess: Any = None,
) -> SolveResult:  # fmt: skip
    """run_solve of ``problem`` at rate n with the ``init`` guess and the configured epsilon rule."""
    if guess is None:
        guess = initial_guess(
            data.mech, data.model.q0, data.ik_q, rate, init, u_bound=settings.u_bound, shoulder=data.shoulder
        )
    nodes = included_nodes(data.n_steps, rate)
    eps = epsilon_for(residual_per_node, nodes, settings)
    return run_solve(
        data.mech, problem, q0=data.model.q0, mbar=data.mbar, rate=rate, init=init, guess=guess,
        epsilon=eps, settings=settings, solver=solver, shoulder=data.shoulder,
    )  # fmt: skip


def marker_fit(
    data: TrialData, settings: OCPSettings, solver: SolverSettings
) -> tuple[np.ndarray, SolveResult]:
    _, stats, result = marker_fit_step(data, settings=settings, solver=solver, trial=TRIAL)
    return np.asarray(stats["residual_per_node"], dtype=float), result


def factorisations(
    data: TrialData, problem: Problem, residual_per_node: np.ndarray, guess: Any, *,
    settings: OCPSettings, solver: SolverSettings, workdir: Path, extra: Mapping[str, Any] | None = None,
) -> dict[str, Any]:  # fmt: skip
    """One more solve with IPOPT's journal at level 6 written to a file (not timed), read for the
    linear algebra's counts: the KKT factorisations (IPOPT's trial factorisations summed over the
    iterations, the inertia corrections among them) and MUMPS's factor storage (INFO(9),
    doubles). ``extra``: IPOPT options over the config's (``mu_strategy``)."""
    import re

    journal = workdir / f"ipopt_{data.n_steps}_{len(list(workdir.glob('ipopt_*')))}.txt"
    options = {**solver.options, **dict(extra or {}), "output_file": str(journal), "file_print_level": 6}
    result = solve_once(data, problem, residual_per_node, rate=1, init="linear", settings=settings,
                        solver=replace(solver, options=options), guess=guess)  # fmt: skip
    text = journal.read_text()
    trials = [int(k) for k in re.findall(r"Number of trial factorizations performed: (\d+)", text)]
    storage = re.findall(r"INFO\(9\)\) = (\d+)", text)
    journal.unlink()
    return {
        "result": result,
        "factorisations": sum(trials),
        "inertia": sum(k - 1 for k in trials),
        "corrected_iterations": sum(k > 1 for k in trials),
        "factor_doubles": int(storage[-1]) if storage else 0,
    }


_JOB: dict[str, Any] = {}
"""What the forked window jobs of :func:`windowed_run` read: the trial, its windows, the settings."""


def _window_job(index: int) -> tuple[dict[str, Any], dict[str, Any], float]:
    """One window's marker fit (``_JOB['fits']`` unset) or min. torque change solve at n = 1, as
    the rules marker_fit_window and solve_window run it: (table, stats, seconds of the job)."""
    t0 = time.perf_counter()
    w = _JOB["windows"][index]
    wd = window_data(_JOB["data"], w)
    if "fits" not in _JOB:
        table, stats, result = marker_fit_step(
            wd, settings=_JOB["settings"], solver=_JOB["solver"], trial=TRIAL
        )
    else:
        residual = np.asarray(_JOB["fits"][index]["residual_per_node"])
        table, stats, result = solve_step(
            wd, residual, objective="min_torque_change", init="linear", rate=1,
            settings=_JOB["settings"], solver=_JOB["solver"], trial=TRIAL,
        )  # fmt: skip
    table, stats = window_outputs(table, stats, result, w, _JOB["horizon"])
    return table, stats, time.perf_counter() - t0


def windowed_run(
    d: TrialData, horizon: HorizonSettings, settings: OCPSettings, solver: SolverSettings, workers: int
) -> dict[str, Any]:
    """The windowed marker fit and min. torque change (n = 1) of ``d``: each window a forked
    process on ``workers`` cores (as Snakemake runs the window jobs), then the stitch."""
    windows = split_windows(d.n_steps, horizon)
    _JOB.clear()
    _JOB.update(data=d, windows=windows, settings=settings, solver=solver, horizon=horizon)
    ctx = multiprocessing.get_context("fork")
    out: dict[str, Any] = {"windows": len(windows)}
    for kind in ("fit", "solve"):
        t0 = time.perf_counter()
        with ctx.Pool(workers) as pool:
            jobs = pool.map(_window_job, range(len(windows)), chunksize=1)
        wall = time.perf_counter() - t0
        parts = [window_part(t, s, w, trial=TRIAL) for (t, s, _), w in zip(jobs, windows)]
        t0 = time.perf_counter()
        if kind == "fit":
            _, stats, result = stitch_marker_fit(
                d, parts, settings=settings, solver=solver, horizon=horizon, trial=TRIAL
            )
            _JOB["fits"] = [s for _, s, _ in jobs]
            fit_stats = stats
        else:
            _, stats, result = stitch_solve(
                d, parts, np.asarray(fit_stats["residual_per_node"]), objective="min_torque_change",
                init="linear", rate=1, settings=settings, solver=solver, horizon=horizon, trial=TRIAL,
            )  # fmt: skip
        out[kind] = {
            "wall": wall + time.perf_counter() - t0, "jobs": [j for _, _, j in jobs], "stats": stats,
            "result": result, "iters": [p.stats["iterations"] for p in parts],
        }  # fmt: skip
    out["cuts"] = cut_nodes(windows)
    return out


def centre_difference_mm(mech: Any, q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """(N+1,) the largest joint-centre distance (mm) of two trajectories per node."""
    d = ((q_a - q_b) @ np.asarray(mech.joint_centre_matrix).T).reshape(len(q_a), 3, 3)
    return 1000.0 * np.linalg.norm(d, axis=2).max(axis=1)


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else float("nan")


def status_note(results: list[SolveResult]) -> str:
    bad = [r.return_status for r in results if r.status != "success"]
    return "" if not bad else f"  [{len(bad)} failed: {bad[0]}]"


# ---------------------------------------------------------------------------------------------
# main
# ---------------------------------------------------------------------------------------------


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--repeats", type=int, default=None, help="runs per median (default 5, --quick 2)")
    parser.add_argument(
        "--quick", action="store_true", help="fewer repeats (2; 1 for the N = 499 scaling solve)"
    )
    parser.add_argument(
        "--solver",
        choices=("ipopt", "sqpmethod"),
        default=None,
        help="override solver.name (its options stay the config's)",
    )
    parser.add_argument(
        "--no-scaling", action="store_true", help="skip the scaling section (N = 199, 499, 999)"
    )
    parser.add_argument(
        "--max-duration",
        type=float,
        default=10.0,
        help="longest synthetic movement of the scaling section (s; 10: N = 999)",
    )
    parser.add_argument(
        "--interpreted", action="store_true", help="the stage Functions interpreted (compile.enabled: false)"
    )
    parser.add_argument(
        "--horizon",
        default="200,40",
        help="the scaling solves again windowed, MAX_NODES,OVERLAP (ocp.horizon), on --workers cores; none: skip",
    )
    parser.add_argument("--workers", type=int, default=2, help="parallel window jobs of the windowed solves")
    parser.add_argument(
        "--adaptive",
        action="store_true",
        help="the scaling solves again with IPOPT's adaptive barrier (mu_strategy adaptive), side by side",
    )
    args = parser.parse_args()
    global COMPILED
    COMPILED = not args.interpreted
    repeats = args.repeats or (2 if args.quick else 5)
    wall_start = time.perf_counter()

    print(f"platform: {platform.platform()}")
    print(
        f"cpu: {platform.processor() or platform.machine()}; cpu count {os.cpu_count()}; "
        f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', '(unset)')}"
    )
    print(f"python {platform.python_version()}; casadi {ca.__version__}; numpy {np.__version__}")
    print(f"load average at start: {load()}; repeats: {repeats}")

    cfg = load_config()
    settings = OCPSettings.from_dict(cfg["ocp"])
    solver = SolverSettings.from_dict({**cfg["solver"], **({"name": args.solver} if args.solver else {})})
    print(f"settings: {settings}")
    print(
        f"solver: {solver.name}, options {dict(solver.options)}, max_iter {solver.max_iter}, "
        f"max_wall_time {'none' if solver.max_wall_time is None else f'{solver.max_wall_time:g} s'}"
    )

    with tempfile.TemporaryDirectory(prefix="bench_ocp_") as tmp:
        work = Path(tmp)
        t0 = time.perf_counter()
        data = prepare_trial(cfg, work)
        print(
            f"\nshipped trial: N = {data.n_steps} steps, h = {data.mech.h:g} s "
            f"(inputs made in {time.perf_counter() - t0:.2f} s: clean, personalise, mechanics, IK, stages)"
        )
        print(
            f"stage Functions: {'compiled' if data.stages else 'interpreted'}"
            + (
                f" (compile_stages {COMPILE_SECONDS[data.source]:.1f} s, flags {cfg['compile']['flags']})"
                if data.stages
                else ""
            )
        )

        # (a) build
        print(f"\n(a) build one NLP: build_problem + nlpsol (target < 2 s)   [load {load()}]")
        for obj in OBJECTIVES:
            t, _ = timed(lambda obj=obj: build_nlp(data, obj, solver), repeats)
            report(obj, t, "(target < 2 s)")

        # (c) marker fit
        print(
            f"\n(c) marker fit, paper 3.2.1 (marker_fit_step: build + IK-pose guess + solve)   [load {load()}]"
        )
        t, fits = timed(lambda: marker_fit(data, settings, solver), repeats)
        residual_per_node, fit = fits[-1]
        report("marker_fit_step, whole step", t, "(target < 5 s)")
        fit_solve = [r.solve_s for _, r in fits]  # type: ignore[misc]
        print(f"  {'marker fit, ' + solver.name + ' solve only':<44s} wall {fmt(fit_solve)}")
        print(
            f"  status {fit.status}, {fit.iterations} iterations, residual sum {fit.marker_residual_sum:.5g} m^2"
            f"{status_note([r for _, r in fits])}"
        )  # type: ignore[misc]

        # (b) solves at n = 1
        print(
            f"\n(b) solves at n = 1, linear guess, epsilon rule {settings.epsilon_rule}, "
            f"delta {settings.epsilon_slack:g} (target < 1 s)   [load {load()}]"
        )
        iters: dict[str, int] = {"marker_fit": fit.iterations}
        guess = initial_guess(data.mech, data.model.q0, data.ik_q, 1, "linear", u_bound=settings.u_bound)
        for obj in GRID_OBJECTIVES:
            problem = build_problem(
                data.mech, data.n_steps, obj, lift_residual_sum=solver.lift_residual_sum, stages=data.stages
            )
            st, results = timed(
                lambda problem=problem: solve_once(data, problem, residual_per_node, rate=1, init="linear",
                                                   settings=settings, solver=solver, guess=guess),
                repeats,
            )  # fmt: skip
            res: list[SolveResult] = results  # type: ignore[assignment]
            print(
                f"  {obj + ' (' + solver.name + ' solve)':<44s} wall {fmt([r.solve_s for r in res])}  "
                f"cpu {statistics.median(st.cpu):.3f} s (whole run_solve) (target < 1 s)"
            )
            last = res[-1]
            print(f"  {'':<44s} {last.status}, {last.iterations} iterations, eq.5 margin "
                  f"{100 * last.eq5_margin:.3f} %, nlpsol construction {statistics.median(r.build_s for r in res):.3f} s"
                  f"{status_note(res)}")  # fmt: skip
            iters[obj] = last.iterations

        print(f"\n  {solver.name} iterations and ratios (marker fit / other), ours vs the paper's:")
        print("  " + ", ".join(f"{k} {v}" for k, v in iters.items()))
        mf = iters["marker_fit"]
        for obj, paper in (("feasible", PAPER_RATIO_FEASIBLE), ("min_torque", PAPER_RATIO_TORQUE),
                           ("min_torque_change", PAPER_RATIO_TORQUE)):  # fmt: skip
            ratio = mf / iters[obj] if iters[obj] > 0 else float("nan")
            print(f"    marker_fit / {obj:<18s} ours {ratio:6.2f}   paper ~{paper:g}")
        print(
            "  (our marker fit starts from the per-frame IK poses, which are its minimiser up to the"
            " coupling through u; the paper's SQP started elsewhere)"
        )
        cold_guess = initial_guess(
            data.mech, data.model.q0, data.ik_q, data.n_steps, "constant", u_bound=settings.u_bound
        )
        cold = run_solve(
            data.mech, build_problem(data.mech, data.n_steps, "marker_fit", stages=data.stages), q0=data.model.q0, mbar=data.mbar,
            rate=1, init="held q0", guess=cold_guess, epsilon=np.inf, settings=settings, solver=solver,
        )  # fmt: skip
        print(
            f"  marker fit from a cold start (frame 0's pose held to node N-1): {cold.status}, "
            f"{cold.iterations} iterations, solve {cold.solve_s:.2f} s, residual sum {cold.marker_residual_sum:.5g} m^2;"
            f" ratios {cold.iterations / iters['feasible']:.1f} (feasible), {cold.iterations / iters['min_torque']:.1f}"
            f" (min_torque), {cold.iterations / iters['min_torque_change']:.1f} (min_torque_change)"
        )

        if args.no_scaling:
            print(f"\nwhole benchmark: {time.perf_counter() - wall_start:.0f} s")
            return
        # scaling
        print(f"\nscaling: min_torque_change, n = 1, linear guess   [load {load()}]")
        trials: list[TrialData] = [data]
        for duration, cycles in ((2.0, 4), (5.0, 10), (10.0, 20)):
            if duration > args.max_duration:
                continue
            t0 = time.perf_counter()
            trials.append(synthetic_trial(cfg, work, duration, cycles))
            print(
                f"  synthetic trial --move-duration {duration:g} --cycles {cycles}: N = {trials[-1].n_steps} "
                f"(made in {time.perf_counter() - t0:.1f} s)"
            )
        rows = []
        for d in trials:
            reps = repeats if not (args.quick and d.n_steps > 400) else 1
            res_per_node, fit_d = marker_fit(d, settings, solver)
            reset_peak_memory()
            bt, _ = timed(lambda d=d: build_nlp(d, "min_torque_change", solver), reps)
            problem = build_problem(
                d.mech,
                d.n_steps,
                "min_torque_change",
                lift_residual_sum=solver.lift_residual_sum,
                stages=d.stages,
            )
            guess_d = initial_guess(d.mech, d.model.q0, d.ik_q, 1, "linear", u_bound=settings.u_bound)
            with capture_nlpsol() as made:
                st, results = timed(
                    lambda d=d, problem=problem, r=res_per_node, g=guess_d: solve_once(
                        d, problem, r, rate=1, init="linear", settings=settings, solver=solver, guess=g),
                    reps,
                )  # fmt: skip
                res = results  # type: ignore[assignment]
                evals = [eval_seconds(s) for s in made]
            solve = [r.solve_s for r in res]
            it = int(statistics.median(r.iterations for r in res))
            counts = (
                factorisations(
                    d, problem, res_per_node, guess_d, settings=settings, solver=solver, workdir=work
                )
                if solver.name == "ipopt"
                else {}
            )
            adaptive: dict[str, Any] = {}
            if solver.name == "ipopt" and args.adaptive:
                _, adaptive_runs = timed(
                    lambda d=d, problem=problem, r=res_per_node, g=guess_d: solve_once(
                        d, problem, r, rate=1, init="linear", settings=settings, guess=g,
                        solver=replace(solver, options={**solver.options, "mu_strategy": "adaptive"})),
                    reps,
                )  # fmt: skip
                a = adaptive_runs[-1]
                adaptive = {
                    "solve": statistics.median(r.solve_s for r in adaptive_runs), "iters": a.iterations,
                    "status": a.status, "rel": abs(a.objective - res[-1].objective) / abs(res[-1].objective),
                    "counts": factorisations(d, problem, res_per_node, guess_d, settings=settings, solver=solver,
                                             workdir=work, extra={"mu_strategy": "adaptive"}),
                }  # fmt: skip
            rows.append({
                "N": d.n_steps, "build": statistics.median(bt.wall), "solve": statistics.median(solve),
                "build_cpu": statistics.median(bt.cpu), "solve_cpu": statistics.median(st.cpu),
                "iters": it, "evals": statistics.median(evals), "fit_s": fit_d.solve_s, "fit_it": fit_d.iterations,
                "note": status_note(res), "peak_mb": peak_memory_mb(), "compile": COMPILE_SECONDS.get(d.source, float("nan")),
                "counts": counts, "adaptive": adaptive, "data": d, "single": res[-1],
            })  # fmt: skip
        print(
            f"\n  {'N':>4s} {'build s':>8s} {'ms/N':>6s} {'solve s':>8s} {'ms/N':>6s} {'iters':>5s} "
            f"{'s/iter':>7s} {'ms/(iter N)':>11s} {'evals s':>8s} {'IPOPT-internal s':>16s} {'marker fit s (iters)':>21s}"
            f" {'cpu: build s':>12s} {'solve s':>8s} {'peak MB':>8s} {'compile s':>9s}"
        )
        for r in rows:
            n = r["N"]
            print(
                f"  {n:4d} {r['build']:8.3f} {1e3 * r['build'] / n:6.2f} {r['solve']:8.3f} {1e3 * r['solve'] / n:6.2f} "
                f"{r['iters']:5d} {r['solve'] / r['iters']:7.3f} {1e3 * r['solve'] / (r['iters'] * n):11.3f} "
                f"{r['evals']:8.3f} {r['solve'] - r['evals']:16.3f} {r['fit_s']:14.3f} ({r['fit_it']:4d}) {r['build_cpu']:12.3f} {r['solve_cpu']:8.3f} {r['peak_mb']:8.0f} {r['compile']:9.1f}{r['note']}"
            )
        if any(r["counts"] for r in rows):
            print(
                "\n  the KKT factorisations (IPOPT's trial factorisations; an inertia correction is a"
                " factorisation more),\n  MUMPS's factor storage, and the IPOPT-internal time per"
                " factorisation:"
            )
            print(
                f"  {'N':>4s} {'iters':>5s} {'factorisations':>14s} {'per iter':>8s} {'inertia corr.':>13s} "
                f"{'in iters':>8s} {'factor doubles':>14s} {'per node':>8s} {'ms/factorisation':>16s} {'per node':>8s}"
            )
            for r in rows:
                c, n = r["counts"], r["N"]
                per = 1e3 * (r["solve"] - r["evals"]) / max(c["factorisations"], 1)
                print(
                    f"  {n:4d} {r['iters']:5d} {c['factorisations']:14d} {c['factorisations'] / r['iters']:8.2f} "
                    f"{c['inertia']:13d} {c['corrected_iterations']:8d} {c['factor_doubles']:14d} "
                    f"{c['factor_doubles'] / n:8.0f} {per:16.2f} {per / n:8.4f}"
                )
        if any(r["adaptive"] for r in rows):
            print("\n  the same solves with IPOPT's adaptive barrier (solver.ipopt.mu_strategy: adaptive):")
            print(
                f"  {'N':>4s} {'monotone: iters':>15s} {'solve s':>8s} {'adaptive: iters':>15s} {'solve s':>8s} "
                f"{'factorisations':>14s} {'rel. objective difference':>26s}"
            )
            for r in rows:
                a = r["adaptive"]
                print(
                    f"  {r['N']:4d} {r['iters']:15d} {r['solve']:8.3f} {a['iters']:15d} {a['solve']:8.3f} "
                    f"{a['counts']['factorisations']:14d} {a['rel']:26.2e}"
                    + ("" if a["status"] == "success" else f"  [{a['status']}]")
                )
        if args.horizon != "none":
            max_nodes, overlap = (int(v) for v in args.horizon.split(","))
            horizon = HorizonSettings(max_nodes, overlap)
            print(
                f"\n  windowed horizons (ocp.horizon max_nodes {max_nodes}, overlap {overlap}): the windows' "
                f"marker fits, then their solves, as {args.workers} parallel jobs, then the stitch; against"
                f" one horizon's answer above   [load {load()}]"
            )
            print(
                f"  {'N':>4s} {'windows':>7s} {'fit wall s':>10s} {'solve wall s':>12s} {'window jobs s':>20s} "
                f"{'iters':>12s} {'one horizon s':>13s} {'speed-up':>8s} {'away: RMS mm':>12s} {'max':>6s} "
                f"{'at cuts: RMS':>12s} {'max':>6s} {'cut jump mm':>11s} {'objective':>10s}"
            )
            for r in rows:
                d = r["data"]
                runs = repeats if d.n_steps < 400 else min(repeats, 3)
                win = [windowed_run(d, horizon, settings, solver, args.workers) for _ in range(runs)]
                last = win[-1]
                diff = centre_difference_mm(d.mech, last["solve"]["result"].q, r["single"].q)
                near = np.zeros(d.n_steps + 1, dtype=bool)
                for c in last["cuts"]:
                    near[max(0, c - 5) : c + 5] = True
                st = last["solve"]["stats"]
                solve_wall = statistics.median(w["solve"]["wall"] for w in win)
                r["windowed"] = solve_wall
                jobs = last["solve"]["jobs"]
                rel = st["objective_without_cuts"] / r["single"].objective - 1.0
                print(
                    f"  {d.n_steps:4d} {last['windows']:7d} {statistics.median(w['fit']['wall'] for w in win):10.3f} "
                    f"{solve_wall:12.3f} {min(jobs):9.2f}..{max(jobs):<9.2f} "
                    f"{min(last['solve']['iters']):5d}..{max(last['solve']['iters']):<5d} {r['solve'] + r['build']:13.3f} "
                    f"{(r['solve'] + r['build']) / solve_wall:8.2f} {rms(diff[~near]):12.3f} {diff[~near].max(initial=0):6.2f} "
                    f"{rms(diff[near]):12.3f} {diff[near].max(initial=0):6.2f} {st['max_cut_joint_centre_jump_mm']:11.3f} "
                    f"{100 * rel:+9.2f}%"
                    + ("" if st["status"] == "success" else f"  [{st['status']}: {st['return_status'][:60]}]")
                )
            print(
                "  (wall: the parallel window jobs and the stitch, medians of"
                f" {repeats} runs ({min(repeats, 3)} at N > 400); one horizon: build + solve of the table above;"
                " away / at cuts: the joint centres' largest distance per node from one horizon's answer, at the nodes"
                " more than / within 5 of a cut; cut jump: the two windows' disagreement at a cut;"
                " objective: the windows' min. torque change without the change across the cuts, against one horizon's)"
            )
            logw = np.log([r["N"] for r in rows])
            fit = float(np.polyfit(logw, np.log([r["windowed"] for r in rows]), 1)[0])
            print(f"  log-log slope of the windowed solve's wall time in N: {fit:.2f}")
        logn = np.log([r["N"] for r in rows])

        def slope(key: Callable[[dict[str, Any]], float]) -> float:
            return float(np.polyfit(logn, np.log([key(r) for r in rows]), 1)[0])

        print("\n  log-log slope d log t / d log N (1 = linear):")
        print(
            f"    build {slope(lambda r: r['build']):.2f}; solve {slope(lambda r: r['solve']):.2f}; "
            f"solve per iteration {slope(lambda r: r['solve'] / r['iters']):.2f}; "
            f"function evaluations {slope(lambda r: r['evals']):.2f}; "
            f"IPOPT-internal (linear algebra) {slope(lambda r: max(r['solve'] - r['evals'], 1e-9)):.2f}"
        )
        print(
            f"    cpu time: build {slope(lambda r: r['build_cpu']):.2f}; solve (whole run_solve) "
            f"{slope(lambda r: r['solve_cpu']):.2f}; per iteration {slope(lambda r: r['solve_cpu'] / r['iters']):.2f}"
        )

    print(f"\ntotal wall time {time.perf_counter() - wall_start:.1f} s; load average at end: {load()}")


if __name__ == "__main__":
    main()
