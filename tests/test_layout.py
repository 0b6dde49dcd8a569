"""The NLP's layout (armocap.ocp.problem.Layout): its blocks tile x, p and g, the index methods
follow them, the problem's rows are where it says, and nothing else slices the vectors."""

from __future__ import annotations

import ast
import itertools
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from armocap.model.arm import N_DOF, N_Q
from armocap.names import GRID_OBJECTIVES, OBJECTIVES
from armocap.ocp.problem import Layout, build_problem, constraint_bounds

ROOT = Path(__file__).resolve().parents[1]
X_BLOCKS = ("u", "tau", "q", "sigma", "pi")
P_BLOCKS = ("q0", "mbar", "w", "inv_eps", "shoulder", "p0", "circle")
G_BLOCKS = ("stages", "chain", "contact", "eq5")


def layouts():
    for n, lifted, moving, m, contact, free in itertools.product(
        (2, 5), (False, True), (False, True), (3, 6), (False, True), (False, True)
    ):
        yield Layout(n, n if lifted else 0, moving, m, contact, free)


def tiles(slices: list[slice], total: int) -> bool:
    covered = [k for s in slices for k in range(s.start, s.stop)]
    return covered == list(range(total))


def test_the_blocks_tile_every_vector_in_order() -> None:
    for lay in layouts():
        assert tiles([lay.x_slice(b) for b in X_BLOCKS], lay.n_x)
        assert tiles([lay.p_slice(b) for b in P_BLOCKS], lay.n_p)
        for objective in OBJECTIVES:
            assert tiles([lay.g_slice(b, objective) for b in G_BLOCKS], lay.n_g(objective))
        n = lay.n
        sizes = {b: lay.x_slice(b).stop - lay.x_slice(b).start for b in X_BLOCKS}
        assert sizes == {
            "u": N_DOF * n,
            "tau": N_DOF * n,
            "q": N_Q * n,
            "sigma": lay.n_sigma,
            "pi": lay.n_start,
        }
        # the index methods are the blocks' indices
        assert np.array_equal(lay.u_index().ravel(), np.arange(lay.x_slice("u").start, lay.x_slice("u").stop))
        assert np.array_equal(lay.q_index().ravel(), np.arange(lay.x_slice("q").start, lay.x_slice("q").stop))
        assert np.array_equal(lay.start_index(), np.arange(lay.x_slice("pi").start, lay.n_x))
        assert (
            lay.circle_offset == lay.p_slice("circle").start
            and lay.inv_eps_index == lay.p_slice("inv_eps").start
        )
        assert lay.contact_rows().size == (2 * n if lay.contact else 0)
        assert np.array_equal(lay.start_rows(), N_Q + np.arange(N_DOF))
        for objective in GRID_OBJECTIVES:
            assert lay.eq5_row(objective) == lay.n_g(objective) - 1
        with pytest.raises(ValueError, match=r"no eq\. 5 row"):
            lay.eq5_row("marker_fit")
    with pytest.raises(ValueError, match="x has no block 'v'"):
        Layout(3).x_slice("v")


def test_pack_and_unpack_put_every_piece_in_its_block() -> None:
    rng = np.random.default_rng(0)
    for lay in layouts():
        n, m = lay.n, lay.n_markers
        u, tau, q = rng.normal(size=(n, N_DOF)), rng.normal(size=(n, N_DOF)), rng.normal(size=(n, N_Q))
        sigma = rng.normal(size=lay.n_sigma) if lay.n_sigma else None
        pi = rng.normal(size=lay.n_start) if lay.n_start else None
        x = lay.pack_x(u, tau, q, sigma, pi)
        assert np.array_equal(x[lay.x_slice("u")], u.ravel()) and np.array_equal(
            x[lay.x_slice("q")], q.ravel()
        )
        assert all(np.array_equal(a, b) for a, b in zip(lay.unpack_x(x), (u, tau, q)))
        if pi is not None:
            assert np.array_equal(lay.unpack_start(x), pi)
        q0, mbar, w = rng.normal(size=N_Q), rng.normal(size=(n + 1, m, 3)), rng.random((n + 1, m))
        s, p0 = rng.normal(size=(n + 1, 3)), rng.normal(size=N_Q)
        circle = (rng.normal(size=3), rng.normal(size=3), 0.2)
        p = lay.pack_p(
            q0,
            mbar,
            w,
            0.5,
            s if lay.moving else None,
            p0 if lay.moving else None,
            circle if lay.contact else None,
        )
        assert p.size == lay.n_p
        assert np.array_equal(p[lay.p_slice("q0")], q0) and np.array_equal(p[lay.p_slice("w")], w.ravel())
        assert np.array_equal(p[lay.p_slice("mbar")], mbar.ravel()) and p[lay.inv_eps_index] == 2.0
        if lay.moving:
            assert np.array_equal(p[lay.p_slice("shoulder")], s.ravel()) and np.array_equal(
                p[lay.p_slice("p0")], p0
            )
        if lay.contact:
            assert p[lay.p_slice("circle")][-1] == 0.2


@pytest.mark.parametrize("objective", ["min_torque", "marker_fit"])
def test_the_problems_rows_are_where_the_layout_says(arm_model, objective) -> None:
    """g at a point: the stage rows, eq. 5's and the contact's are the quantities they name."""
    from armocap.mechanics.dnsm import build_mechanics

    mech = build_mechanics(arm_model, 0.01)
    n = 4
    hand = mech.marker_names[-1]
    problem = build_problem(mech, n, objective, contact=hand, start="free")
    lay = problem.layout
    rng = np.random.default_rng(1)
    q0 = np.asarray(arm_model.q0)
    u = 0.01 * rng.normal(size=(n, N_DOF))
    q = [q0]
    for k in range(n):
        q.append(
            np.asarray(mech.reparametrise(u[k], q[-1], mech.shoulder_point, mech.shoulder_point)).ravel()
        )
    q = np.array(q)
    tau = rng.normal(size=(n, N_DOF))
    x = lay.pack_x(u, tau, q[1:], None, np.zeros(N_DOF))
    mbar = (q @ mech.marker_matrix.T).reshape(n + 1, -1, 3) + 0.001
    w = np.ones((n + 1, mech.n_markers))
    centre, axis, radius = np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.3
    p = lay.pack_p(q0, mbar, w, 0.01, circle=(centre, axis, radius))
    g = np.asarray(ca.Function("g", [problem.nlp["x"], problem.nlp["p"]], [problem.nlp["g"]])(x, p)).ravel()
    stages = g[lay.g_slice("stages", objective)].reshape(n, N_Q + N_DOF)
    assert np.abs(stages[:, :N_Q]).max() < 1e-12  # the reparametrisation holds at this x
    eq2 = np.asarray(mech.del_residual(q[0], q[1], q[2], tau[0], tau[1])).ravel() / mech.h
    assert np.allclose(stages[1, N_Q:], eq2, rtol=1e-10, atol=1e-12)
    j = mech.marker_names.index(hand)
    point = q[1:] @ mech.marker_matrix[3 * j : 3 * j + 3].T
    contact = g[lay.g_slice("contact", objective)].reshape(n, 2)
    assert np.allclose(contact[:, 0], point[:, 2], atol=1e-14)
    assert np.allclose(contact[:, 1], (np.sum(point**2, axis=1) - radius**2) / (2 * radius), atol=1e-14)
    if objective in GRID_OBJECTIVES:
        s_sum = 3 * (n + 1) * mech.n_markers * 1e-6
        assert g[lay.eq5_row(objective)] == pytest.approx(s_sum / 0.01 - 1.0, rel=1e-9)
        lbg, _ = constraint_bounds(problem)
        assert (
            lbg[lay.eq5_row(objective)] == -np.inf
            and np.isfinite(np.delete(lbg, lay.eq5_row(objective))).all()
        )


FORBIDDEN = {"N_DOF", "N_Q", "n", "n_g", "m", "off"}
"""Names that would spell a block's position out by hand inside a subscript of x, p or lam_g."""


def test_nothing_but_the_layout_slices_the_nlps_vectors() -> None:
    """In the modules that build and solve the NLPs, every subscript of x, p, lam_g, lbg or ubg
    goes through the layout: no position written out from N, the 36 or the 7."""
    offenders = []
    for path in sorted((ROOT / "src" / "armocap" / "ocp").glob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name):
                if node.value.id not in {"x", "p", "lam_g", "lbg", "ubg"}:
                    continue
                names = {n.id for n in ast.walk(node.slice) if isinstance(n, ast.Name)}
                negative = any(
                    isinstance(n, ast.UnaryOp) and isinstance(n.op, ast.USub) for n in ast.walk(node.slice)
                )
                if names & FORBIDDEN or negative:
                    offenders.append(f"{path.name}:{node.lineno}: {ast.unparse(node)}")
    assert offenders == []
