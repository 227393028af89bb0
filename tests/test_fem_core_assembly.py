"""FE core: fast elasticity assembly equals scikit-fem's reference form; rigid-body kernel."""

import numpy as np
import pytest
from skfem import Basis, BilinearForm, ElementTetP1, ElementTetP2, ElementVector, MeshTet
from skfem.helpers import ddot, eye, sym_grad, trace
from skfem.models.elasticity import lame_parameters, linear_elasticity

from ropefem.fem.assembly import ElasticityPattern, body_force_vector, elasticity_matrix, mass_matrix
from ropefem.fem.solvers import rigid_body_modes


def _mesh():
    # a slightly distorted box so that no element is a special (axis-aligned) case
    m = MeshTet.init_tensor(np.linspace(0, 1e-2, 4), np.linspace(0, 2e-2, 4), np.linspace(0, 1e-2, 5))
    p = m.p + 1e-3 * np.sin(7 * m.p[[1, 2, 0]] / 1e-2) * (np.abs(m.p - m.p.mean(1, keepdims=True)) > 0)
    return MeshTet(p, m.t)


@pytest.mark.parametrize("elem", [ElementTetP1(), ElementTetP2()], ids=["P1", "P2"])
def test_matches_skfem_two_materials(elem):
    m = _mesh()
    b = Basis(m, ElementVector(elem))
    ne = m.t.shape[1]
    wire = m.p[0, m.t].mean(0) < 5e-3  # two bodies: "steel" and "aluminium"
    E = np.where(wire, 200e9, 70e9)
    nu = np.where(wire, 0.3, 0.33)
    lam, mu = lame_parameters(E, nu)
    nq = b.X.shape[1]

    @BilinearForm
    def form(u, v, w):  # skfem/models/elasticity.py linear_elasticity with element-wise lam, mu
        T = sym_grad(u)
        return ddot(2 * w.mu * T + w.lam * eye(trace(T), 3), sym_grad(v))

    K_ref = form.assemble(b, lam=np.repeat(lam[:, None], nq, 1), mu=np.repeat(mu[:, None], nq, 1))
    K = elasticity_matrix(b, E, nu)
    assert K.shape == K_ref.shape and ne == E.size
    assert abs(K - K_ref).max() <= 1e-12 * abs(K_ref).max()
    # single material against the library form itself, with a reused pattern, BSR output
    pat = ElasticityPattern.from_basis(b)
    Kb = elasticity_matrix(b, 200e9, 0.3, pattern=pat, fmt="bsr")
    K1 = linear_elasticity(*lame_parameters(200e9, 0.3)).assemble(b)
    assert Kb.blocksize == (3, 3)
    assert abs(Kb.tocsr() - K1).max() <= 1e-12 * abs(K1).max()


@pytest.mark.parametrize("elem", [ElementTetP1(), ElementTetP2()], ids=["P1", "P2"])
def test_rigid_body_modes_in_kernel(elem):
    m = _mesh()
    b = Basis(m, ElementVector(elem))
    K = elasticity_matrix(b, 200e9, 0.3)
    B = rigid_body_modes(b)
    # exact kernel: |K B| is round-off relative to |K| |B|
    assert np.abs(K @ B).max() <= 1e-9 * abs(K).max() * np.abs(B).max()
    # two disconnected bodies (element subsets sharing no vertex): 12 modes, stacked per body
    left = np.nonzero(m.p[0, m.t].max(0) <= 1e-2 / 3 + 1e-12)[0]
    right = np.nonzero(m.p[0, m.t].min(0) >= 2e-2 / 3 - 1e-12)[0]
    bl, br = Basis(m, ElementVector(elem), elements=left), Basis(m, ElementVector(elem), elements=right)
    K2 = elasticity_matrix(bl, 200e9, 0.3) + elasticity_matrix(br, 70e9, 0.3)
    body = (b.doflocs[0, ::3] > 0.5e-2).astype(int)
    B2 = rigid_body_modes(b, body, stacked=True)
    assert B2.shape == (b.N, 12)
    assert np.abs(K2 @ B2).max() <= 1e-9 * abs(K2).max() * np.abs(B2).max()


def test_mass_and_gravity_total():
    # total mass rho V and total weight rho V g: conservation check (box volume 2e-6 m^3 before distortion)
    m = MeshTet.init_tensor(np.linspace(0, 1e-2, 3), np.linspace(0, 2e-2, 4), np.linspace(0, 1e-2, 3))
    b = Basis(m, ElementVector(ElementTetP2()))
    M = mass_matrix(b, 7850.0)
    ones_x = np.zeros(b.N)
    ones_x[0::3] = 1.0
    assert ones_x @ M @ ones_x == pytest.approx(7850.0 * 2e-6, rel=1e-12)
    f = body_force_vector(b, 7850.0)
    assert f[2::3].sum() == pytest.approx(-9.81 * 7850.0 * 2e-6, rel=1e-12)
    assert abs(f[0::3]).sum() == 0.0


@pytest.mark.parametrize("elem", [ElementTetP1(), ElementTetP2()], ids=["P1", "P2"])
def test_node_coordinates_match_skfem_doflocs(elem):
    from ropefem.fem.assembly import node_coordinates

    m = _mesh()
    b = Basis(m, ElementVector(elem))
    assert np.allclose(node_coordinates(b), b.doflocs[:, ::3], rtol=0, atol=1e-15)
    b2 = Basis(m, ElementVector(elem), intorder=1, disable_doflocs=True)
    assert np.allclose(rigid_body_modes(b2), rigid_body_modes(b.doflocs[:, ::3]), rtol=0, atol=1e-12)
