"""The NLP's per-stage Functions, interpreted by CasADi's SX virtual machine or compiled to C.

Every derivative the solvers see is a sum of per-stage blocks (:func:`armocap.ocp.problem.build_problem`):
the reparametrisation ``rep``, the start ``start`` (eq. 3) and the discrete Euler-Lagrange
equations ``del`` (eq. 2), each with its value, its Jacobian and the Hessian of lambda^T c, and
the markers' Hessian ``marker_hess``.  They depend on the personalised model and the time step
only, so they are the same for every objective, rate, guess and lever of a trial.

Interpreted, they are most of a solve's function-evaluation time (about 18 ms per IPOPT iteration
at N = 49; docs/benchmarks.md).  :func:`compile_stages` generates their C code with CasADi's
code generator and compiles it once per trial into a shared library; :func:`load_stages` loads
it with ``casadi.external``.  The compiled Functions evaluate the same floating-point operations
in the same order (``-ffp-contract=off`` forbids fused multiply-adds), so a solve gives the same
bytes either way; the test suite checks this bit for bit.
"""

from __future__ import annotations

import hashlib
import json
import os
import shlex
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from armocap.errors import ConfigError, DataError
from armocap.files import write_json_atomic
from armocap.mechanics.dnsm import Mechanics
from armocap.model.arm import N_DOF, N_Q

STAGE_NAMES: tuple[str, ...] = tuple(
    f"{stage}{part}" for stage in ("rep", "start", "del") for part in ("", "_value", "_hess")
) + ("marker_hess",)
"""The per-stage Functions, by name (also their names in the compiled library)."""
FORMAT = 1
"""Version of the stage Functions' definition: a library of another format is rebuilt."""
REQUIRED_FLAGS: tuple[str, ...] = ("-fPIC", "-shared", "-ffp-contract=off")
"""Flags every compile gets: a loadable library, and no fused multiply-add (bitwise results)."""
RECORD = "stages.json"
LIBRARY = "stages.so"


def stage_functions(mech: Mechanics, *, values_only: bool = False) -> dict[str, ca.Function]:
    """Per-stage SX Functions: constraint value, its Jacobian and the Hessian of lam^T c.

    Local variables: ``rep`` z = [q_k, q_{k+1}, u_{k+1}] (79) with c = q_{k+1} - F_d(u_{k+1}, q_k;
    s_k, s_{k+1}), [s_k; s_{k+1}] a parameter (ignored by a fixed shoulder's F_d);
    ``start`` z = [q_1, tau_0] (43) with q_0 (and, moving, p_0) a parameter, c = eq. 3 / h;
    ``del`` z = [q_{k-1}, q_k, q_{k+1}, tau_{k-1}, tau_k] (122), c = eq. 2 / h.
    ``<stage>`` gives (c, dc/dz), ``<stage>_value`` c alone, ``<stage>_hess`` the upper triangle
    of the Hessian of lam^T c; ``marker_hess`` (w) the upper triangle of the Hessian of one
    node's marker residual sum_j w_j ||C_j q - mbar_j||^2 in q, sum_j w_j 2 C_j^T C_j.

    ``values_only``: just the three ``<stage>_value`` Functions, which the NLP's own expression
    of g calls (the solver differentiates that expression once, for its final multipliers; a
    compiled Function has no derivatives), without the costly symbolic derivatives.
    """
    h = mech.h
    out = {}
    q, qn, qp = ca.SX.sym("q", N_Q), ca.SX.sym("qn", N_Q), ca.SX.sym("qp", N_Q)
    u = ca.SX.sym("u", N_DOF)
    tp, t = ca.SX.sym("tp", N_DOF), ca.SX.sym("t", N_DOF)
    q0 = ca.SX.sym("q0", N_Q)
    s, s_next, p0 = ca.SX.sym("s", 3), ca.SX.sym("s_next", 3), ca.SX.sym("p0", N_Q)
    start = (
        (ca.vertcat(qn, t), mech.start_residual(q0, qn, t, p0) / h, [q0, p0])
        if mech.moving
        else (ca.vertcat(qn, t), mech.start_residual(q0, qn, t, ca.DM.zeros(N_Q)) / h, [q0])
    )
    specs = {
        "rep": (ca.vertcat(q, qn, u), qn - mech.reparametrise(u, q, s, s_next), [ca.vertcat(s, s_next)]),
        "start": start,
        "del": (ca.vertcat(qp, q, qn, tp, t), mech.del_residual(qp, q, qn, tp, t) / h, []),
    }
    for name, (z, c, extra) in specs.items():
        out[name + "_value"] = ca.Function(name + "_value", [z, *extra], [c])  # g alone: no Jacobian work
        if values_only:
            continue
        lam = ca.SX.sym("lam", c.shape[0])
        jac = ca.jacobian(c, z)
        hess = ca.triu(ca.hessian(ca.dot(lam, c), z)[0])
        out[name] = ca.Function(name, [z, *extra], [c, jac])
        out[name + "_hess"] = ca.Function(name + "_hess", [z, lam, *extra], [hess])
    if values_only:
        return out
    m = mech.n_markers
    w = ca.SX.sym("w", m)
    c_m = mech.marker_matrix
    blocks = [2.0 * c_m[3 * j : 3 * j + 3].T @ c_m[3 * j : 3 * j + 3] for j in range(m)]
    hm = sum(w[j] * ca.sparsify(ca.DM(blocks[j])) for j in range(m))
    out["marker_hess"] = ca.Function("marker_hess", [w], [ca.triu(hm)])
    return out


def fingerprint(mech: Mechanics) -> str:
    """SHA-256 of what the stage Functions depend on: the model (without the markers' weights,
    which are the NLP's parameters), the time step, the shoulder mode, CasADi's version and
    :data:`FORMAT`.  A library is only loaded for mechanics with its fingerprint."""
    model = mech.model.to_dict()
    model["markers"] = {n: {k: v for k, v in d.items() if k != "weight"} for n, d in model["markers"].items()}
    model.pop("info", None)
    model.pop("sources", None)
    key = {
        "model": model,
        "h": repr(float(mech.h)),
        "moving": bool(mech.moving),
        "casadi": ca.__version__,
        "format": FORMAT,
    }
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()


def find_compiler(compiler: str | None = None) -> str | None:
    """The C compiler: ``compiler`` (a command, with arguments) if it is given, else ``$CC``,
    else ``cc`` or ``gcc`` on the PATH; None if there is none (a given compiler that is not
    found is not replaced by another)."""
    candidates = [compiler] if compiler else [os.environ.get("CC"), "cc", "gcc"]
    for cand in candidates:
        if cand and shlex.split(cand) and shutil.which(shlex.split(cand)[0]):
            return cand
    return None


def _compiler_version(cc: str) -> str:
    try:
        out = subprocess.run([*shlex.split(cc), "--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    return (out.stdout.strip().splitlines() or ["unknown"])[0]


def compile_stages(
    mech: Mechanics,
    directory: str | Path,
    *,
    enabled: bool | str = "auto",
    compiler: str | None = None,
    flags: str = "-Og",
    trial: str = "",
) -> dict[str, Any]:
    """Write ``directory/stages.json`` and, when compiled, ``directory/stages.so``; return the record.

    ``enabled``: ``True`` compiles or raises (a ConfigError naming ``compile.enabled`` if there
    is no compiler, a DataError with the compiler's words if the compile fails); ``"auto"``
    compiles when a compiler is found and falls back to the interpreted Functions otherwise
    (the record says why); ``False`` records the interpreted Functions.  The library is
    written under a temporary name and renamed, and the record last, so that an interrupted
    compile leaves no record that points at a partial library.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    record: dict[str, Any] = {
        "trial": trial,
        "fingerprint": fingerprint(mech),
        "stages": list(STAGE_NAMES),
        "compiled": False,
        "library": None,
        "reason": "",
    }
    lib = directory / LIBRARY
    if enabled is False:
        record["reason"] = "compile.enabled is false"
    else:
        cc = find_compiler(compiler)
        if cc is None:
            missing = (
                f"the C compiler {compiler!r} (compile.compiler)"
                if compiler
                else "a C compiler ($CC, cc, gcc)"
            )
            if enabled is True:
                raise ConfigError(
                    f"compile.enabled is true but {missing} is not found: install one, set "
                    "compile.compiler, or set compile.enabled: auto",
                    trial=trial or None,
                    field="compile.compiler" if compiler else "compile.enabled",
                )
            record["reason"] = f"{missing} not found: the stage Functions are interpreted"
        else:
            record |= _compile(mech, lib, cc, flags, enabled is True, trial)
    if not record["compiled"] and lib.exists():
        lib.unlink()
    write_json_atomic(directory / RECORD, record)
    return record


def _compile(mech: Mechanics, lib: Path, cc: str, flags: str, required: bool, trial: str) -> dict[str, Any]:
    t0 = time.perf_counter()
    funcs = stage_functions(mech)
    argv_flags = [*shlex.split(flags), *REQUIRED_FLAGS]
    with tempfile.TemporaryDirectory(prefix="armocap_stages_", dir=lib.parent) as tmp:
        gen = ca.CodeGenerator("stages.c", {"with_header": False})
        for name in STAGE_NAMES:
            gen.add(funcs[name])
        gen.generate(tmp + os.sep)
        source = Path(tmp) / "stages.c"
        target = Path(tmp) / LIBRARY
        cmd = [*shlex.split(cc), *argv_flags, str(source), "-o", str(target), "-lm"]
        try:
            done = subprocess.run(cmd, capture_output=True, text=True)
        except OSError as exc:
            done = subprocess.CompletedProcess(cmd, 127, "", str(exc))
        if done.returncode != 0:
            words = " | ".join(done.stderr.strip().splitlines()[-5:])
            if required:
                raise DataError(f"the C compile of the stage Functions failed: {words}", trial=trial or None)
            return {"reason": f"the C compile failed ({words[-300:]}): the stage Functions are interpreted"}
        code_sha = hashlib.sha256(source.read_bytes()).hexdigest()
        os.replace(target, lib)
    return {
        "compiled": True,
        "library": LIBRARY,
        "compiler": cc,
        "compiler_version": _compiler_version(cc),
        "flags": argv_flags,
        "source_sha256": code_sha,
        "compile_s": time.perf_counter() - t0,
        "reason": "",
    }


def load_stages(directory: str | Path, mech: Mechanics, *, trial: str = "") -> dict[str, ca.Function] | None:
    """The compiled stage Functions of ``directory`` (:func:`compile_stages`) for ``mech``, or
    None where the record says they are interpreted.  A record of other mechanics (another
    model, step, CasADi version or format) or a missing library is a DataError."""
    directory = Path(directory)
    path = directory / RECORD
    try:
        record = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise DataError(f"cannot read the stage record: {exc}", trial=trial or None, file=str(path)) from exc
    if record.get("fingerprint") != fingerprint(mech):
        raise DataError(
            "the stage Functions were made for other mechanics (model, time step or CasADi "
            "version): rerun the rule stages (snakemake --forcerun stages)",
            trial=trial or None,
            file=str(path),
            field="fingerprint",
        )
    if not record.get("compiled"):
        return None
    lib = directory / str(record["library"])
    if not lib.is_file():
        raise DataError(
            "the compiled stage library is missing: rerun the rule stages",
            trial=trial or None,
            file=str(lib),
        )
    try:
        return {name: ca.external(name, str(lib)) for name in STAGE_NAMES}
    except RuntimeError as exc:
        raise DataError(
            f"cannot load the compiled stages: {exc}", trial=trial or None, file=str(lib)
        ) from exc


def max_difference(a: dict[str, ca.Function], b: dict[str, ca.Function], seed: int = 0) -> float:
    """Largest absolute difference between two sets of stage Functions at random inputs (a check)."""
    rng = np.random.default_rng(seed)
    worst = 0.0
    for name in STAGE_NAMES:
        f, g = a[name], b[name]
        args = [rng.standard_normal(f.sparsity_in(i).shape) for i in range(f.n_in())]
        for x, y in zip(f(*args) if f.n_out() > 1 else [f(*args)], g(*args) if g.n_out() > 1 else [g(*args)]):
            worst = max(worst, float(np.max(np.abs(np.asarray(x) - np.asarray(y)), initial=0.0)))
    return worst
