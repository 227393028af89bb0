"""Body-aware AMG-CG for penalty contact (ropefem.fem.contact_solvers) and the Newton options it
uses (bordered force control, loose early solves, P1 -> P2 nesting).

Reference: the same discrete contact problem solved with SuperLU (an independent direct
solver) - the iterative path must reach the same displacement field, the same active set and
the same reactions.  Tolerances: ||u - u_ref|| / ||u_ref|| <= 1e-6 (CG rtol 1e-10, Newton rtol
1e-8), reactions 1e-6 relative.  Problem: three parallel round bars stacked along y, each clamped
at x = 0; an end plate on the top bar's free end pushes it down with a prescribed force, so the
load goes top -> middle -> bottom through two frictionless line contacts.
"""

import numpy as np
import pytest
import scipy.sparse as sp
from skfem import Basis, ElementTetP1, ElementTetP2, ElementVector, MeshTet

from ropefem.fem.assembly import elasticity_matrix
from ropefem.fem.contact import Surface, assemble_operator, build_pair
from ropefem.fem.contact_solvers import ContactAMGSolver, body_aggregates, node_bodies
from ropefem.fem.controls import Controls
from ropefem.fem.newton import NewtonOptions, WarmStart, solve_contact
from ropefem.fem.newton_nested import restrict_problem, solve_contact_nested
from ropefem.fem.solvers import get_solver, p1_to_p2_prolongation, rigid_body_modes
from ropefem.verification.meshes import rod_mesh

R, L, H, E, NU, GAP = 1e-3, 8e-3, 0.65e-3, 200e9, 0.3, 1e-7
FORCE_N = 200.0


@pytest.fixture(scope="module")
def bars():
    m0 = rod_mesh(R, L, H)
    nv = m0.p.shape[1]
    p = np.concatenate([m0.p + np.array([[0.0], [k * (2 * R + GAP)], [0.0]]) for k in range(3)], axis=1)
    t = np.concatenate([m0.t + k * nv for k in range(3)], axis=1)
    m = MeshTet(p, t)
    body_elem = np.repeat(np.arange(3), m0.t.shape[1])
    bf = m.boundary_facets()
    mid = m.p[:, m.facets[:, bf]].mean(axis=1)
    fb = body_elem[m.f2t[0, bf]]
    lateral = (mid[0] > 1e-9) & (mid[0] < L - 1e-9)
    return dict(m=m, body_elem=body_elem, bf=bf, mid=mid, fb=fb, lateral=lateral)


def _problem(bars, order: int):
    m, bf, mid, fb, lat = bars["m"], bars["bf"], bars["mid"], bars["fb"], bars["lateral"]
    basis = Basis(m, ElementVector(ElementTetP2() if order == 2 else ElementTetP1()))
    K = elasticity_matrix(basis, E, NU)
    surf = [Surface(f"bar{k}", k, bf[lat & (fb == k)], E, NU, R) for k in range(3)]
    rows = [
        build_pair(m, basis, surf[k + 1], surf[k], search_m=0.5 * H, penalty_factor=10.0, order=order) for k in range(2)
    ]
    op = assemble_operator([r for r in rows if r is not None], basis.N)
    clamp = basis.get_dofs(bf[mid[0] < 1e-9]).all()
    tip = basis.get_dofs(bf[(mid[0] > L - 1e-9) & (fb == 2)]).all("u^2")
    ctl = Controls(fixed=np.concatenate([clamp, tip]))
    mode = np.zeros(basis.N)
    mode[tip] = -1.0
    ctl.add("push", mode, "force", FORCE_N)
    return basis, K, op, ctl


@pytest.fixture(scope="module")
def solved(bars):
    """Problem and SuperLU reference per order (shared: assembly and LU dominate the test time)."""
    out = {}
    for order in (1, 2):
        basis, K, op, ctl = _problem(bars, order)
        ref = solve_contact(K, np.zeros(basis.N), op, ctl, get_solver("direct"), NewtonOptions(rtol=1e-8))
        out[order] = (basis, K, op, ctl, ref)
    return out


def _check_same(res, ref):
    assert res.converged and ref.converged
    assert np.array_equal(res.active, ref.active)
    assert np.linalg.norm(res.u - ref.u) <= 1e-6 * np.linalg.norm(ref.u)
    assert res.reactions["push"] == pytest.approx(ref.reactions["push"], rel=1e-6)
    assert res.amplitudes["push"] == pytest.approx(ref.amplitudes["push"], rel=1e-6)


def test_aggregates_stay_inside_bodies(bars, solved):
    basis, K, op, ctl, _ = solved[1]
    nb = node_bodies(bars["m"].t, bars["body_elem"], bars["m"].p.shape[1])
    Kt = K + op.stiffness(op.g0 <= 0.5 * H)  # contact couples the bars
    agg = body_aggregates(Kt, nb).tocsc()
    owners = [np.unique(nb[agg.indices[agg.indptr[j] : agg.indptr[j + 1]]]) for j in range(agg.shape[1])]
    assert all(o.size == 1 for o in owners)
    assert {int(o[0]) for o in owners} == {0, 1, 2}


@pytest.mark.parametrize("order", [1, 2])
def test_contact_amg_matches_superlu(bars, solved, order):
    basis, K, op, ctl, ref = solved[order]
    f = np.zeros(basis.N)
    nb = node_bodies(bars["m"].t, bars["body_elem"], bars["m"].p.shape[1])
    solver = ContactAMGSolver(node_body=nb, B=rigid_body_modes(basis), basis=basis, rtol=1e-10)
    res = solve_contact(K, f, op, ctl, solver, NewtonOptions(rtol=1e-8, loose_rtol=1e-4, bordered=True))
    _check_same(res, ref)
    # force balance: the plate force reaches the clamps (sum of y reactions at x = 0 = -F)
    assert res.reactions["push"] == pytest.approx(FORCE_N, rel=1e-8)
    assert any(r.get("linear_rtol") == 1e-4 for r in res.history)  # loose steps were taken
    assert all(i.get("bordered") == 1 for i in res.linear_info)  # one CG per Newton step
    assert ref.active.sum() > 0 and res.history[-1]["changed"] == 0


def test_restriction_is_the_p1_problem_and_nesting_gives_the_p2_answer(bars, solved):
    basis2, K2, op2, ctl2, ref = solved[2]
    basis1, K1_direct, op1_direct, _, _ = solved[1]
    P = p1_to_p2_prolongation(basis2)
    K1, f1, op1, ctl1 = restrict_problem(K2, np.zeros(basis2.N), op2, ctl2, P)
    # P1 is a subspace of P2: P^T K2 P equals the P1 stiffness assembled on the same mesh
    d = (K1 - K1_direct).tocoo()
    assert abs(d).max() <= 1e-9 * abs(K1_direct).max()
    # and the restricted gap rows B2 P equal the rows built with P1 trace shape functions
    assert np.allclose(op1.g0, op1_direct.g0, rtol=0, atol=1e-12)
    assert sp.linalg.norm(op1.B - op1_direct.B) <= 1e-9 * sp.linalg.norm(op1_direct.B)
    nb = node_bodies(bars["m"].t, bars["body_elem"], bars["m"].p.shape[1])
    B = rigid_body_modes(basis2)
    s2 = ContactAMGSolver(node_body=nb, B=B, P=P, rtol=1e-10)
    s1 = ContactAMGSolver(node_body=nb, B=B[: P.shape[1]], rtol=1e-10)
    res = solve_contact_nested(K2, np.zeros(basis2.N), op2, ctl2, s2, P, s1, NewtonOptions(rtol=1e-8, loose_rtol=1e-4))
    _check_same(res, ref)
    assert res.predictor_iterations >= 1 and any(h.get("stage") == "P1" for h in res.history)


def test_newton_bar_is_silent_in_quiet_mode(capsys, monkeypatch):
    from ropefem.progress import NewtonBar

    monkeypatch.setenv("ROPEFEM_QUIET", "1")
    bar = NewtonBar(5)
    bar({"iteration": 1, "active": 3, "changed": 3, "residual": 0.5, "cg_iterations": [7]})
    bar.close()
    assert capsys.readouterr().err == ""
    monkeypatch.setenv("ROPEFEM_QUIET", "0")
    bar = NewtonBar(5)  # stderr is not a terminal under pytest: one line per step
    bar({"iteration": 2, "active": 3, "changed": 0, "residual": 1e-9, "cg_iterations": [7], "linear_rtol": 1e-8})
    bar.close()
    err = capsys.readouterr().err
    assert "newton 2: active 3 (changed 0)" in err and "CG 7" in err


def test_warm_start_from_another_load_level(bars, solved):
    """Load sweep: the bordered solve warm-started from the converged state at F reaches the direct
    answer at 1.5 F (columns = [u] in bordered mode)."""
    basis, K, op, ctl, _ = solved[1]
    nb = node_bodies(bars["m"].t, bars["body_elem"], bars["m"].p.shape[1])
    solver = ContactAMGSolver(node_body=nb, B=rigid_body_modes(basis), rtol=1e-10)
    f = np.zeros(basis.N)
    first = solve_contact(K, f, op, ctl, solver, NewtonOptions(rtol=1e-8, loose_rtol=1e-4))
    assert len(first.columns) == 1
    ctl2 = Controls(fixed=ctl.fixed, modes=ctl.modes, names=ctl.names, kind=ctl.kind, value=[1.5 * FORCE_N])
    ref = solve_contact(K, f, op, ctl2, get_solver("direct"), NewtonOptions(rtol=1e-8))
    res = solve_contact(
        K, f, op, ctl2, solver, NewtonOptions(rtol=1e-8, loose_rtol=1e-4), start=WarmStart(first.active, first.columns)
    )
    _check_same(res, ref)
    assert res.reactions["push"] == pytest.approx(1.5 * FORCE_N, rel=1e-8)


@pytest.mark.parametrize("order", [1, 2])
def test_penalty_path_gives_the_same_answer(bars, solved, order):
    """Softened first steps (penalty x 0.1, x 0.3) end at the full-penalty solution: the same
    active set, field and reactions as the SuperLU reference (tolerances of ``_check_same``); the
    softened steps are recorded with their penalty and never end the iteration."""
    basis, K, op, ctl, ref = solved[order]
    eps = op.eps.copy()
    seen = []
    res = solve_contact(
        K,
        np.zeros(basis.N),
        op,
        ctl,
        get_solver("direct"),
        NewtonOptions(rtol=1e-8, penalty_path=(0.1, 0.3)),
        progress=lambda rec: seen.append(rec.get("penalty_scale", 1.0)),
    )
    _check_same(res, ref)
    assert np.array_equal(op.eps, eps)  # the caller's operator is untouched
    assert seen[:2] == [0.1, 0.3] and res.iterations >= 3 and set(seen[2:]) == {1.0}
    # a warm start ignores the path: same steps as without it
    a = solve_contact(
        K, np.zeros(basis.N), op, ctl, get_solver("direct"), NewtonOptions(rtol=1e-8), start=WarmStart(ref.active)
    )
    b = solve_contact(
        K,
        np.zeros(basis.N),
        op,
        ctl,
        get_solver("direct"),
        NewtonOptions(rtol=1e-8, penalty_path=(0.1, 0.3)),
        start=WarmStart(ref.active),
    )
    assert a.iterations == b.iterations and np.array_equal(a.u, b.u)


@pytest.mark.parametrize("order", [1, 2])
def test_first_contact_rule_gives_the_same_answer(bars, solved, order):
    """From an empty start set every pair is in first contact: the rule holds points back in the
    first step and the iteration still ends at the SuperLU reference (tolerances of
    ``_check_same``), as it does with the rule switched off."""
    basis, K, op, ctl, ref = solved[order]
    f = np.zeros(basis.N)
    on = solve_contact(K, f, op, ctl, get_solver("direct"), NewtonOptions(rtol=1e-8, init_active_tol_m=-1.0))
    off = solve_contact(
        K,
        f,
        op,
        ctl,
        get_solver("direct"),
        NewtonOptions(rtol=1e-8, init_active_tol_m=-1.0, first_contact_fraction=None),
    )
    _check_same(on, ref)
    _check_same(off, ref)
    assert on.history[0].get("first_contact_held", 0) > 0
    assert all("first_contact_held" not in h for h in off.history)
