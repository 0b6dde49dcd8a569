"""Lever study: the DMOCC problems in FATROP's stage form, against the pipeline's IPOPT solves.

Run: ``python benchmarks/bench_fatrop.py [--rates 13] [--max-duration 5] [--state lifted|inverse]
[--objectives feasible,min_torque,min_torque_change] [--no-expand] [--jit] [--compiled]``.  Prints the machine,
then per objective and rate (the shipped trial, N = 49, the config's first initial guess) both
solvers' status, iterations and objective, and the solvers' own time per iteration (wall time
of the solve minus the NLP function evaluations: the linear algebra, line search and
bookkeeping, which is what the solver choice changes); then the same for min_torque_change at
n = 1 on synthetic trials of 2 s and more (N = 199, 499, 999) with the log-log slope of that
time per iteration in N.  Never asserts on time.

FATROP (Vanroye et al. 2023, "FATROP: A Fast Constrained Optimal Control Problem Solver for
Robot Trajectory Optimization and Control", IROS) is an interior-point method whose Newton
steps come from a Riccati recursion over the stages, in time linear in N; it needs the NLP in
stage form: variables x_0, u_0, x_1, u_1, ..., x_N, the dynamics x_{k+1} = f_k(x_k, u_k) and
constraints and costs that each depend on one stage's (x_k, u_k).  The pipeline's problem
(docs/method.md#optimal-control-problems) has the dynamics already, q_{k+1} = F_d(u_{k+1}, q_k),
but eq. 2 couples three nodes and eq. 5 all of them, so the stage state is lifted:

* x_0 = q_0 (fixed by 36 path equalities), u_k = (u_{k+1}, tau_k) for k = 0..N-1;
* x_k = (q_k, q_{k-1}, tau_{k-1}, sigma_k) for k = 1..N (80), sigma_k = sum_{j<k} S_j(q_j)
  the running marker residual sum, with f_k = (F_d(u_{k+1}, q_k), q_k, tau_k, sigma_k + S_k);
* path constraints: at stage 0 eq. 3 with q_1 = F_d(u_1, q_0); at k = 1..N-1 eq. 2 with
  q_{k+1} = F_d(u_{k+1}, q_k) substituted; at N eq. 5, (sigma_N + S_N(q_N)) / epsilon - 1 <= 0;
* costs per stage: h/2 tau_k^T tau_k (min_torque), h/2 ||(tau_k - tau_{k-1}) / h||^2 for
  k >= 1 (min_torque_change), the constant 1 at stage 0 (feasible).

With ``--state inverse`` the state drops q_{k-1}: it is recovered from (q_k, u_k) by inverting
F_d (each body's director frame turned back, R_{k-1} = R^T R_k, with the joint axes taken in the
order F_d takes them, and the centres from the joints), so x_k = (q_k, u_k, tau_{k-1}, sigma_k),
51 numbers, and a Riccati step over a state 36 % smaller; the path constraint eq. 2 then reads
q_{k-1} = F_d^-1(u_k, q_k).

The same problem as the pipeline's (the same solutions), reformulated; by default the NLP is
expanded to one SX graph so that CasADi's derivatives are fast enough to run the grid (its build
time is printed apart); ``--no-expand`` keeps the MX graph of mapped stage Functions and
``--jit`` compiles the NLP's Functions with gcc -O1 when the solver is built; ``--compiled``
compiles the stage blocks alone, each with its Jacobian, its reverse derivative and that one's
Jacobian, as external Functions (:func:`compiled_stage_functions`), which CasADi then calls for
the NLP's derivatives: FATROP fed compiled stage derivatives, the NLP kept as MX.  IPOPT's own time is
its call (``solve_s``) minus its function evaluations, as FATROP's.  Run it as a pipeline job
runs (Snakemake sets ``OMP_NUM_THREADS=1`` and ``OPENBLAS_NUM_THREADS=1`` for a job of one
thread).  Fixed shoulder and no task contact only (the shipped trial).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_ocp as bo
from armocap.mechanics.dnsm import Mechanics, _cayley_sx, _frame, _Geometry, _pack, _phi
from armocap.model.arm import N_DOF, N_Q, ArmModel
from armocap.names import GRID_OBJECTIVES
from armocap.ocp.guess import Guess, included_nodes, initial_guess
from armocap.ocp.problem import Layout, build_problem, weighted_squared_residuals
from armocap.ocp.solver import OCPSettings, SolverSettings, epsilon_for, fit_weights, run_solve
from armocap.ocp.steps import TrialData

NX = {  # the stage state x_k, k >= 1
    "lifted": 2 * N_Q + N_DOF + 1,  # (q_k, q_{k-1}, tau_{k-1}, sigma_k)
    "inverse": N_Q + 2 * N_DOF + 1,  # (q_k, u_k, tau_{k-1}, sigma_k)
}
NU = 2 * N_DOF  # u_k = (u_{k+1}, tau_k)
JIT = False  # --jit: the NLP's Functions and derivatives compiled to C when the solver is built
COMPILED: Path | None = None  # --compiled: the directory of the stage Functions' C libraries
COMPILE_FLAGS = ["-O1", "-fPIC", "-shared"]
EXPAND = True  # --no-expand: the MX graph of mapped stage Functions, differentiated by CasADi as it is


def inverse_reparametrise(model: ArmModel) -> ca.Function:
    """q_prev = F_d^-1(u, q) for the fixed shoulder: the q_prev with F_d(u, q_prev) = q.

    F_d turns the upper arm by R_1 = cay(u[0:3]), the forearm by R_2 = R_1 A B with A = cay(u[3] a),
    B = cay(u[4] b) about the elbow axes a = D_1,prev n_a, b = D_2,prev n_b, and the hand by
    R_3 = R_2 C E likewise about the wrist axes.  Backwards: a = R_1^T D_1 n_a; since B b = b,
    b = A^T R_1^T D_2 n_b; then D_2,prev = R_2^T D_2, and the same for the wrist; the centres
    follow from the shoulder point and the joints' constraints, as in F_d.
    """
    geo = _Geometry.of(model)
    u, q = ca.SX.sym("u", N_DOF), ca.SX.sym("q", N_Q)
    d1, d2, d3 = (_frame(q, b) for b in range(3))
    r1 = _cayley_sx(u[0:3])
    a = ca.mtimes(r1.T, ca.mtimes(d1, geo.na_e))
    ra = _cayley_sx(u[3] * a)
    b = ca.mtimes([ra.T, r1.T, d2, geo.nb_e])
    r2 = ca.mtimes([r1, ra, _cayley_sx(u[4] * b)])
    p1, p2 = ca.mtimes(r1.T, d1), ca.mtimes(r2.T, d2)
    c = ca.mtimes(p2, geo.na_w)
    rc = _cayley_sx(u[5] * c)
    e = ca.mtimes([rc.T, r2.T, d3, geo.nb_w])
    r3 = ca.mtimes([r2, rc, _cayley_sx(u[6] * e)])
    p3 = ca.mtimes(r3.T, d3)
    phi1 = geo.x_s + ca.mtimes(r1.T, _phi(q, 0) - geo.x_s)
    phi2 = phi1 + ca.mtimes(p1, geo.e_1) - ca.mtimes(p2, geo.e_2)
    phi3 = phi2 + ca.mtimes(p2, geo.w_2) - ca.mtimes(p3, geo.w_3)
    return ca.Function("inverse_reparametrise", [u, q], [_pack([phi1, phi2, phi3], [p1, p2, p3])])


@dataclass
class StageForm:
    """One objective's NLP in stage form over N steps, with its FATROP solver."""

    n: int
    objective: str
    nx: list[int]
    nu: list[int]
    ng: list[int]
    solver: ca.Function
    build_s: float
    state: str = "lifted"
    compile_s: float = 0.0  # --compiled: the stage blocks' code generation and compile (in build_s)

    def offsets(self) -> list[tuple[int, int]]:
        """(offset of x_k, offset of u_k) in the decision vector, k = 0..N."""
        out, off = [], 0
        for k in range(self.n + 1):
            out.append((off, off + self.nx[k]))
            off += self.nx[k] + self.nu[k]
        return out

    def pack(self, guess: Guess, sigma: np.ndarray) -> np.ndarray:
        """Decision vector from a pipeline guess and the running sums sigma_1..sigma_N."""
        parts = []
        for k in range(self.n + 1):
            if k == 0:
                parts.append(guess.q[0])
            else:
                second = guess.q[k - 1] if self.state == "lifted" else guess.u[k - 1]
                parts.append(np.concatenate([guess.q[k], second, guess.tau[k - 1], [sigma[k - 1]]]))
            if k < self.n:
                parts.append(np.concatenate([guess.u[k], guess.tau[k]]))
        return np.concatenate(parts)

    def bounds(self, u_bound: float | None, tau_bound: float | None) -> tuple[np.ndarray, np.ndarray]:
        size = sum(self.nx) + sum(self.nu)
        lbx, ubx = np.full(size, -np.inf), np.full(size, np.inf)
        for _, ou in self.offsets()[: self.n]:
            if u_bound is not None:
                lbx[ou : ou + N_DOF], ubx[ou : ou + N_DOF] = -u_bound, u_bound
            if tau_bound is not None:
                lbx[ou + N_DOF : ou + NU], ubx[ou + N_DOF : ou + NU] = -tau_bound, tau_bound
        return lbx, ubx

    def g_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        rows = sum(self.nx[1:]) + sum(self.ng)
        lbg, ubg = np.zeros(rows), np.zeros(rows)
        if self.objective in GRID_OBJECTIVES:
            lbg[-1] = -np.inf
        return lbg, ubg


def compiled_stage_functions(
    functions: list[ca.Function], workdir: Path, name: str
) -> tuple[list[ca.Function], float]:
    """Each SX stage Function as an external Function of one C library that also holds its
    Jacobian (``jac_<f>``), its reverse derivative (``adj1_<f>``) and the Jacobian of that
    (``jac_adj1_<f>``, the multiplier-weighted stage Hessian): CasADi's convention for an
    external Function's derivatives, which it then calls for the NLP's Jacobian and for the
    Hessian of the Lagrangian (a gradient by ``adj1``, its Jacobian by ``jac_adj1``) instead of
    differentiating the horizon itself.  So FATROP, whose CasADi interface takes no ``jac_g`` or
    ``hess_lag``, is fed compiled stage derivatives.  Returns the externals and the seconds of the
    code generation and the compile."""
    t0 = time.perf_counter()
    gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    for f in functions:
        adj = f.reverse(1)
        for g in (f, f.jacobian(), adj, adj.jacobian()):
            gen.add(g)
    gen.generate(str(workdir) + os.sep)
    source, lib = workdir / f"{name}.c", workdir / f"{name}.so"
    subprocess.run(
        [os.environ.get("CC", "gcc"), *COMPILE_FLAGS, str(source), "-o", str(lib), "-lm"], check=True
    )
    return [ca.external(f.name(), str(lib)) for f in functions], time.perf_counter() - t0


def build_stage_form(
    mech: Mechanics, n: int, objective: str, state: str = "lifted", model: ArmModel | None = None
) -> StageForm:
    """The NLP of ``objective`` in FATROP's stage form (module docstring), and its solver.

    ``state``: "lifted" carries q_{k-1} in the state, "inverse" u_k (needs ``model`` for F_d^-1).
    """
    if mech.moving:
        sys.exit("bench_fatrop: the stage form is written for a fixed shoulder (the shipped trial)")
    t0 = time.perf_counter()
    h, m = mech.h, mech.n_markers
    hard = objective in GRID_OBJECTIVES
    q = ca.SX.sym("q", N_Q)
    second = ca.SX.sym("qp", N_Q) if state == "lifted" else ca.SX.sym("up", N_DOF)
    u, tp, t = ca.SX.sym("u", N_DOF), ca.SX.sym("tp", N_DOF), ca.SX.sym("t", N_DOF)
    sig, q0 = ca.SX.sym("sig"), ca.SX.sym("q0", N_Q)
    mb, w, inv_eps = ca.SX.sym("mb", 3 * m), ca.SX.sym("w", m), ca.SX.sym("inv_eps")
    d = ca.mtimes(ca.DM(mech.marker_matrix), q) - mb
    s_k = sum(w[j] * ca.sumsqr(d[3 * j : 3 * j + 3]) for j in range(m))
    s_pt = ca.DM(np.asarray(mech.shoulder_point, dtype=float))
    q_next = mech.reparametrise(u, q, s_pt, s_pt)
    x_k, u_k = ca.vertcat(q, second, tp, sig), ca.vertcat(u, t)
    if state == "lifted":
        qp, carried = second, q
    else:
        assert model is not None, "the inverse state needs the model"
        qp, carried = inverse_reparametrise(model)(second, q), u
    dyn0 = ca.Function("dyn0", [q, u_k, mb, w], [ca.vertcat(q_next, carried, t, s_k)])
    start = mech.start_residual(q, q_next, t, ca.DM.zeros(N_Q)) / h
    path0 = ca.Function("path0", [q, u_k, q0], [ca.vertcat(q - q0, start)])
    dyn = ca.Function("dyn", [x_k, u_k, mb, w], [ca.vertcat(q_next, carried, t, sig + s_k)])
    path = ca.Function("path", [x_k, u_k], [mech.del_residual(qp, q, q_next, tp, t) / h])
    if objective == "min_torque_change":
        cost0, cost = ca.SX(0.0), 0.5 * h * ca.sumsqr((t - tp) / h)
    elif objective == "min_torque":
        cost0 = cost = 0.5 * h * ca.sumsqr(t)
    elif objective == "feasible":
        cost0, cost = ca.SX(1.0), ca.SX(0.0)
    else:
        sys.exit(f"bench_fatrop: objective {objective!r} is not in the grid {GRID_OBJECTIVES}")
    cost0_f = ca.Function("cost0", [q, u_k], [cost0])
    cost_f = ca.Function("cost", [x_k, u_k], [cost])
    eq5 = ca.Function("eq5", [x_k, mb, w, inv_eps], [(sig + s_k) * inv_eps - 1.0])
    compile_s = 0.0
    if COMPILED is not None:  # the stage blocks and their derivatives compiled, the NLP kept as MX
        lib = COMPILED / f"stage_form_{objective}_{state}_{n}"
        lib.mkdir(parents=True, exist_ok=True)
        (dyn0, path0, dyn, path, cost0_f, cost_f, eq5), compile_s = compiled_stage_functions(
            [dyn0, path0, dyn, path, cost0_f, cost_f, eq5], lib, "stage_form"
        )

    nx = [N_Q] + [NX[state]] * n
    nu = [NU] * n + [0]
    ng = [N_Q + N_DOF] + [N_DOF] * (n - 1) + [1 if hard else 0]
    v = ca.MX.sym("v", sum(nx) + sum(nu))
    n_p = N_Q + 4 * m * (n + 1) + 1  # the pipeline's parameters: q_0, mbar, w, 1/epsilon
    p = ca.MX.sym("p", n_p)
    mbar = ca.reshape(p[N_Q : N_Q + 3 * m * (n + 1)], 3 * m, n + 1)
    wts = ca.reshape(p[N_Q + 3 * m * (n + 1) : N_Q + 4 * m * (n + 1)], m, n + 1)
    xs, us, off = [], [], 0
    for k in range(n + 1):
        xs.append(v[off : off + nx[k]])
        off += nx[k]
        us.append(v[off : off + nu[k]])
        off += nu[k]
    x_mid, u_mid = ca.horzcat(*xs[1:n]), ca.horzcat(*us[1:n])
    f_mid = dyn.map(n - 1)(x_mid, u_mid, mbar[:, 1:n], wts[:, 1:n])
    c_mid = path.map(n - 1)(x_mid, u_mid)
    g = [xs[1] - dyn0(xs[0], us[0], mbar[:, 0], wts[:, 0]), path0(xs[0], us[0], p[:N_Q])]
    for k in range(1, n):
        g += [xs[k + 1] - f_mid[:, k - 1], c_mid[:, k - 1]]
    if hard:
        g.append(eq5(xs[n], mbar[:, n], wts[:, n], p[n_p - 1]))
    f = cost0_f(xs[0], us[0]) + ca.sum2(cost_f.map(n - 1)(x_mid, u_mid))
    opts: dict[str, Any] = {
        "structure_detection": "manual",
        "N": n,
        "nx": nx,
        "nu": nu,
        "ng": ng,
        "expand": EXPAND and COMPILED is None,
        "print_time": False,
        "fatrop": {"print_level": 0, "tol": 1e-8},
    }
    if JIT:
        opts.update(jit=True, compiler="shell", jit_options={"flags": ["-O1"], "verbose": False})
    solver = ca.nlpsol("fatrop_dmocc", "fatrop", {"x": v, "p": p, "f": f, "g": ca.vertcat(*g)}, opts)
    return StageForm(n, objective, nx, nu, ng, solver, time.perf_counter() - t0, state, compile_s)


@dataclass
class Outcome:
    status: str
    iterations: int
    objective: float
    wall_s: float
    own_s: float  # the solver's own time: wall minus NLP function evaluations


def fatrop_solve(
    form: StageForm, data: TrialData, guess: Guess, rate: int, epsilon: float, settings: OCPSettings
) -> Outcome:
    mech, n = data.mech, form.n
    nodes = included_nodes(n, rate)
    w = fit_weights(mech, data.mbar, nodes)
    layout = Layout(n, moving=False, n_markers=mech.n_markers)  # the pipeline's parameter packing
    hard = form.objective in GRID_OBJECTIVES
    p = layout.pack_p(data.model.q0, data.mbar, w, epsilon if hard else math.inf)
    residual = weighted_squared_residuals(mech, guess.q, data.mbar, w)  # (N+1, m)
    sigma = np.cumsum(residual.sum(axis=1))[:n]  # sigma_k = sum_{j<k} S_j
    lbx, ubx = form.bounds(settings.u_bound, settings.tau_bound)
    lbg, ubg = form.g_bounds()
    t0 = time.perf_counter()
    sol = form.solver(x0=form.pack(guess, sigma), p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    wall = time.perf_counter() - t0
    stats = form.solver.stats()
    ft = stats.get("fatrop", {})
    evals = sum(float(v) for k, v in ft.items() if k.startswith("eval_") and k.endswith("_time"))
    own = float(ft.get("time_total", wall)) - evals
    return Outcome(
        "success" if stats.get("success") else f"failed ({stats.get('return_status')})",
        int(stats.get("iter_count", -1)),
        float(sol["f"]),
        wall,
        own,
    )


def ipopt_solve(
    data: TrialData, objective: str, guess: Guess, rate: int, epsilon: float, settings: OCPSettings,
    solver: SolverSettings,
) -> Outcome:  # fmt: skip
    problem = build_problem(data.mech, data.n_steps, objective, stages=data.stages)
    with bo.capture_nlpsol() as made:
        r = run_solve(
            data.mech, problem, q0=data.model.q0, mbar=data.mbar, rate=rate, init="linear", guess=guess,
            epsilon=epsilon, settings=settings, solver=solver,
        )  # fmt: skip
    # the solver's call alone (run_solve's solve_s): not the NLP's construction nor the re-checks
    own = r.solve_s - bo.eval_seconds(made[-1])
    return Outcome(r.status, r.iterations, r.objective, r.solve_s, own)


def per_iteration(o: Outcome) -> float:
    return o.own_s / max(o.iterations, 1)


def relative_difference(a: Outcome, b: Outcome) -> float:
    """|f_FATROP - f_IPOPT| / |f_IPOPT|."""
    return abs(b.objective - a.objective) / max(abs(a.objective), 1e-300)


def solve_both(
    form: StageForm, data: TrialData, objective: str, rate: int, residual: np.ndarray, init: str,
    settings: OCPSettings, solver: SolverSettings,
) -> tuple[Outcome, Outcome]:  # fmt: skip
    """IPOPT (the pipeline's solve) and FATROP from the same guess and epsilon."""
    guess = initial_guess(
        data.mech, data.model.q0, data.ik_q, rate, init, u_bound=settings.u_bound, shoulder=data.shoulder
    )
    eps = epsilon_for(residual, included_nodes(data.n_steps, rate), settings)
    a = ipopt_solve(data, objective, guess, rate, eps, settings, solver)
    return a, fatrop_solve(form, data, guess, rate, eps, settings)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--rates", type=int, default=13, help="rates n = 1..RATES of the grid (default 13)")
    parser.add_argument(
        "--max-duration",
        type=float,
        default=5.0,
        help="longest synthetic trial of the scaling (s; 10: N = 999)",
    )
    parser.add_argument(
        "--state",
        choices=tuple(NX),
        default="lifted",
        help="the stage state: lifted (q_k, q_k-1, tau_k-1, sigma_k; 80) or inverse (q_k, u_k, tau_k-1, sigma_k; 51)",
    )
    parser.add_argument(
        "--objectives",
        default=",".join(GRID_OBJECTIVES),
        help="comma-separated subset of the grid's objectives",
    )
    parser.add_argument(
        "--no-expand",
        action="store_true",
        help="keep the MX graph of mapped stage Functions (no SX expansion)",
    )
    parser.add_argument(
        "--jit", action="store_true", help="compile the NLP's Functions (gcc -O1) at build time"
    )
    parser.add_argument(
        "--compiled",
        action="store_true",
        help="the stage Functions and their derivatives compiled (gcc -O1) as external Functions, the NLP kept as MX",
    )
    args = parser.parse_args()
    global EXPAND, JIT, COMPILED
    EXPAND, JIT = not args.no_expand, args.jit
    objectives = [o for o in args.objectives.split(",") if o]
    unknown = sorted(set(objectives) - set(GRID_OBJECTIVES))
    if unknown:
        parser.error(f"--objectives: {unknown} not in the grid {list(GRID_OBJECTIVES)}")
    print(f"platform: {platform.platform()}; cpu count {os.cpu_count()}; CasADi {ca.__version__}")
    print(f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', '(unset)')}; load average {bo.load()}")
    cfg = bo.load_config()
    settings = OCPSettings.from_dict(cfg["ocp"])
    solver = SolverSettings.from_dict(cfg["solver"])
    init = cfg["grid"]["inits"][0]
    work = Path(tempfile.mkdtemp(prefix="bench_fatrop_"))
    if args.compiled:
        COMPILED = work / "compiled"
    data = bo.prepare_trial(cfg, work)
    residual, _ = bo.marker_fit(data, settings, solver)
    n = data.n_steps

    print(f"\ngrid: the shipped trial, N = {n}, guess {init!r}, rates 1..{args.rates}, stage state {args.state} "
          f"({NX[args.state]} numbers)")  # fmt: skip
    if args.state == "inverse":
        check = initial_guess(data.mech, data.model.q0, data.ik_q, 1, init, u_bound=settings.u_bound)
        back = inverse_reparametrise(data.model).map(n)(check.u.T, check.q[1:].T)
        print(
            f"  F_d^-1 on the guess: max |q_k - F_d^-1(u_k+1, q_k+1)| = {np.abs(np.asarray(back).T - check.q[:-1]).max():.1e}"
        )
    print(
        f"  {'objective':<18s} {'n':>2s}  {'IPOPT':<24s} {'FATROP':<24s} {'rel. diff':>9s}  own s/it IPOPT, FATROP"
    )
    summary: dict[str, list[tuple[Outcome, Outcome]]] = {}
    for objective in objectives:
        form = build_stage_form(data.mech, n, objective, args.state, data.model)
        how = ("expanded" if EXPAND and COMPILED is None else "as MX") + (", compiled" if JIT else "")
        if COMPILED is not None:
            how += f", stage blocks and derivatives compiled in {form.compile_s:.1f} s"
        print(f"  ({objective}: stage form built ({how}) in {form.build_s:.1f} s)")
        for rate in range(1, args.rates + 1):
            a, b = solve_both(form, data, objective, rate, residual, init, settings, solver)
            rel = relative_difference(a, b)
            print(
                f"  {objective:<18s} {rate:2d}  {a.status[:10]:<10s} {a.iterations:3d} it {a.objective:9.4g}  "
                f"{b.status[:10]:<10s} {b.iterations:3d} it {b.objective:9.4g}  {rel:9.1e}  "
                f"{per_iteration(a) * 1e3:6.1f} ms, {per_iteration(b) * 1e3:6.1f} ms; wall {a.wall_s:.3f} s, {b.wall_s:.3f} s",
                flush=True,
            )
            summary.setdefault(objective, []).append((a, b))
    print("\nsummary per objective: successes, iterations (sum), median own time per iteration")
    for objective, pairs in summary.items():
        for label, idx in (("IPOPT", 0), ("FATROP", 1)):
            outs = [pair[idx] for pair in pairs]
            ok = sum(o.status == "success" for o in outs)
            its = sum(o.iterations for o in outs)
            med = statistics.median(per_iteration(o) for o in outs)
            wall = statistics.median(o.wall_s for o in outs)
            print(
                f"  {objective:<18s} {label:<6s} {ok:2d}/{len(outs)} success, {its:4d} it, {med * 1e3:6.1f} ms/it, "
                f"median wall {wall:.3f} s"
            )
        same = sum(a.status == b.status == "success" and relative_difference(a, b) <= 1e-6 for a, b in pairs)
        print(f"  {objective:<18s} objectives within 1e-6 relative: {same}/{len(pairs)}")

    print("\nscaling: min_torque_change, n = 1, synthetic trials (own time per iteration)")
    if "min_torque_change" not in summary:
        return
    points = [(n, summary["min_torque_change"][0])]
    duration = 2.0
    while duration <= args.max_duration + 1e-9:
        trial = bo.synthetic_trial(cfg, work, duration, max(1, int(round(duration / 2))))
        res, _ = bo.marker_fit(trial, settings, solver)
        form = build_stage_form(trial.mech, trial.n_steps, "min_torque_change", args.state, trial.model)
        a, b = solve_both(form, trial, "min_torque_change", 1, res, init, settings, solver)
        rel = relative_difference(a, b)
        print(
            f"  N = {trial.n_steps:4d}: IPOPT {a.status[:10]} {a.iterations} it, wall {a.wall_s:.2f} s, own "
            f"{per_iteration(a) * 1e3:.1f} ms/it; FATROP {b.status[:10]} {b.iterations} it, wall {b.wall_s:.2f} s, "
            f"own {per_iteration(b) * 1e3:.1f} ms/it (build {form.build_s:.1f} s); objectives {rel:.1e} apart",
            flush=True,
        )
        points.append((trial.n_steps, (a, b)))
        duration = {2.0: 5.0, 5.0: 10.0}.get(duration, duration * 2)
    if len(points) > 1:
        ns = np.log([pt[0] for pt in points])
        for label, idx in (("IPOPT", 0), ("FATROP", 1)):
            ys = np.log([per_iteration(pt[1][idx]) for pt in points])
            print(f"  log-log slope of the own time per iteration, {label}: {np.polyfit(ns, ys, 1)[0]:.2f}")


if __name__ == "__main__":
    main()
