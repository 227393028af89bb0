"""FE core: linear solvers (direct, AMG-CG, p-multigrid) on a bar in uniaxial tension.

Reference: uniaxial tension of a prismatic bar (e.g. Timoshenko & Goodier, Theory of
Elasticity, 1970, sec. 1-5): sigma_zz = F/A, u_z(L) = F L / (E A), lateral strain -nu F/(E A).
With symmetry supports (u_z = 0 on z = 0, u_x = 0 on x = 0, u_y = 0 on y = 0) the exact field is
linear, so P1 and P2 must reproduce it to solver tolerance.
"""

import numpy as np
import pytest
from skfem import Basis, ElementTetP1, ElementTetP2, ElementVector, FacetBasis, LinearForm, MeshTet

from ropefem.fem.assembly import elasticity_matrix
from ropefem.fem.solvers import SolverError, apply_dirichlet, facet_dofs, get_solver, node_dofs, rigid_body_modes

E, NU, F, A_SIDE, L = 200e9, 0.3, 1000.0, 0.01, 0.1


def _bar(elem, nz=16):
    m = MeshTet.init_tensor(np.linspace(0, A_SIDE, 4), np.linspace(0, A_SIDE, 4), np.linspace(0, L, nz + 1))
    m = m.with_boundaries(
        {
            "z0": lambda x: x[2] < 1e-12,
            "z1": lambda x: x[2] > L - 1e-12,
            "x0": lambda x: x[0] < 1e-12,
            "y0": lambda x: x[1] < 1e-12,
        }
    )
    b = Basis(m, ElementVector(elem))
    K = elasticity_matrix(b, E, NU)
    fb = FacetBasis(m, ElementVector(elem), facets="z1")
    f = LinearForm(lambda v, w: F / A_SIDE**2 * v[2]).assemble(fb)
    return m, b, K, f


@pytest.mark.parametrize("elem", [ElementTetP1(), ElementTetP2()], ids=["P1", "P2"])
def test_tension_bar_analytic(elem):
    m, b, K, f = _bar(elem)
    D = np.concatenate([b.get_dofs("z0").all("u^3"), b.get_dofs("x0").all("u^1"), b.get_dofs("y0").all("u^2")])
    Kd, fd = apply_dirichlet(K, f, D)
    x, info = get_solver("amg-cg", B=rigid_body_modes(b), rtol=1e-10).solve(Kd, fd)
    eps = F / (E * A_SIDE**2)
    z1 = b.get_dofs("z1")
    # tolerance 1e-7: the field is exact in the FE space, only the solver tolerance remains
    assert x[z1.all("u^3")] == pytest.approx(eps * L, rel=1e-7)
    xs = b.doflocs[0]
    ux = x[b.get_dofs().all("u^1")]
    assert ux == pytest.approx(-NU * eps * xs[b.get_dofs().all("u^1")], abs=1e-7 * eps * L)
    assert info["iterations"] > 0 and info["residuals"][-1] <= 1e-10


@pytest.mark.parametrize("name", ["amg-cg", "p-multigrid", "auto"])
def test_iterative_agrees_with_direct_clamped(name):
    m, b, K, f = _bar(ElementTetP2(), nz=10)
    D = node_dofs(b.get_dofs("z0").all())  # clamp: all components of the face, edge DOFs included
    Kd, fd = apply_dirichlet(K, f, D)
    B = rigid_body_modes(b)
    xd, _ = get_solver("direct").solve(Kd, fd)
    x, info = get_solver(name, B=B, basis=b, rtol=1e-10).solve(Kd, fd)
    assert np.linalg.norm(x - xd) <= 1e-8 * np.linalg.norm(xd)
    assert abs(xd[D]).max() == 0.0


def test_hierarchy_reuse_and_rebuild():
    m, b, K, f = _bar(ElementTetP1(), nz=30)
    D = node_dofs(b.get_dofs("z0").all())
    Kd, fd = apply_dirichlet(K, f, D)
    s = get_solver("amg-cg", B=rigid_body_modes(b), rtol=1e-9)
    x1, i1 = s.solve(Kd, fd)
    # a slightly changed operator (e.g. a Newton update of a contact term): reuse the hierarchy
    Kd2 = (Kd * 1.01).tocsr()
    x2, i2 = s.solve(Kd2, fd)
    assert not i1["reused_hierarchy"] and i2["reused_hierarchy"]
    assert np.linalg.norm(x2 * 1.01 - x1) <= 1e-7 * np.linalg.norm(x1)
    s.update(Kd2, reuse=False)
    _, i3 = s.solve(Kd2, fd)
    assert not i3["reused_hierarchy"]


@pytest.mark.parametrize("name", ["direct", "amg-cg"])
def test_singular_system_raises(name):
    # no support at all: K is singular (six rigid-body modes) and f has a net force -> no solution
    m, b, K, f = _bar(ElementTetP1(), nz=6)
    with pytest.raises(SolverError) as exc:
        get_solver(name, B=rigid_body_modes(b), maxiter=200).solve(K, f)
    if name == "amg-cg":  # the history comes with the error (CG may break down at its first step)
        assert len(exc.value.residuals) >= 1 and "relative residuals" in str(exc.value)


def test_non_converging_raises_with_history():
    m, b, K, f = _bar(ElementTetP1(), nz=12)
    Kd, fd = apply_dirichlet(K, f, node_dofs(b.get_dofs("z0").all()))
    with pytest.raises(SolverError) as exc:
        get_solver("amg-cg", B=rigid_body_modes(b), maxiter=2, rtol=1e-12, max_coarse=10).solve(Kd, fd)
    r = exc.value.residuals
    assert len(r) == 3 and r[-1] > 1e-12 and "residuals" in str(exc.value)


def test_unknown_solver_names_choices():
    with pytest.raises(ValueError, match="amg-cg"):
        get_solver("gmres")


@pytest.mark.parametrize("elem", [ElementTetP1(), ElementTetP2()], ids=["P1", "P2"])
def test_facet_dofs_equal_skfem_get_dofs(elem):
    m, b, K, f = _bar(elem, nz=4)
    for name in ("z0", "x0"):
        assert np.array_equal(facet_dofs(b, name), np.sort(b.get_dofs(name).all()))
        assert np.array_equal(facet_dofs(b, name), node_dofs(facet_dofs(b, name)))  # whole nodes


def test_direct_symmetric_mode_falls_back_to_pivoting():
    """The direct solver factors SPD systems with diagonal pivots (symmetric ordering); a matrix
    that needs row exchanges (zero diagonal: [[0, 1], [1, 0]] blocks) must still be solved exactly
    through the partial-pivoting fallback, and an SPD one must match numpy's dense solve."""
    import scipy.sparse as sp

    rng = np.random.default_rng(1)
    A = sp.block_diag([sp.csr_matrix([[0.0, 1.0], [1.0, 0.0]])] * 5).tocsr()
    b = rng.standard_normal(10)
    x, info = get_solver("direct").solve(A, b)
    assert np.allclose(A @ x, b, rtol=0, atol=1e-12)
    M = rng.standard_normal((30, 30))
    S = sp.csr_matrix(M @ M.T + 30 * np.eye(30))
    b = rng.standard_normal(30)
    x, _ = get_solver("direct").solve(S, b)
    assert np.allclose(x, np.linalg.solve(S.toarray(), b), rtol=1e-10, atol=1e-12)
