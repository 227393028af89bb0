"""A straight wire pressed onto a sheave (rigid analytic cylinder, penalty contact, P2):
in the wrapped span the wire takes the sheave's curvature, so its bending stress is the
thin-rod value sigma_b = E delta / D (Reuleaux; Feyrer, Wire Ropes 2nd ed. 2015, ch. 3),
D = 2 (rho + r) the diameter of the wire's centreline bend.  Tolerance 5 % (issue 3).

Set-up (small rotations, end slope < 0.1 rad): wire of radius r along x, ends pushed down by
delta (uniform u_y on each end face - pinned, free to rotate), sheave cylinder of radius rho
touching the wire at mid-length.  Beam theory: contact over |x - L/2| < c with constant moment
E I / (rho + r); delta = [c^2/2 + c a + a^2/3] / (rho + r), a = L/2 - c (c = 20 mm here).
"""
import numpy as np
import pytest
from skfem import Basis, ElementTetP2, ElementVector

from ropefem.fem.assembly import elasticity_matrix
from ropefem.fem.contact import RigidCylinder, Surface, assemble_operator, build_rigid
from ropefem.fem.newton import Controls, solve_contact
from ropefem.fem.post import quadrature, stresses
from ropefem.fem.solvers import get_solver
from ropefem.fem.testing import classify_boundary, rod_mesh
from ropefem.reference.rods import bending_stress_straight

E, NU = 200e9, 0.3
r, L, rho = 2e-3, 60e-3, 298e-3
Rc = rho + r
c = 20e-3
a = L / 2 - c
DELTA = (c ** 2 / 2 + c * a + a ** 2 / 3) / Rc


def test_wire_over_sheave_bending_stress():
    m = rod_mesh(r, L, 1.0e-3)
    tol = 1e-9
    bd = classify_boundary(m, {"end0": lambda x, y, z: abs(x) < tol, "end1": lambda x, y, z: abs(x - L) < tol})
    lateral = bd["other"]
    basis = Basis(m, ElementVector(ElementTetP2()))
    K = elasticity_matrix(basis, E, NU)
    sheave = RigidCylinder(center=(L / 2, -Rc, 0.0), axis=(0.0, 0.0, 1.0), radius_m=rho)
    rows = build_rigid(m, basis, Surface("wire", 0, lateral, E, NU, r), sheave, search_m=3 * DELTA,
                       penalty_factor=10.0, order=2)
    op = assemble_operator([rows], basis.N)
    ends = np.concatenate([bd["end0"], bd["end1"]])
    uy = basis.get_dofs(ends).all("u^2")
    uz = basis.get_dofs(ends).all("u^3")
    # one u_x DOF (the end0 vertex nearest the axis) removes the axial rigid motion only
    v0 = np.unique(m.facets[:, bd["end0"]])
    k = v0[np.argmin(np.linalg.norm(m.p[1:, v0], axis=0))]
    ux = np.array([basis.nodal_dofs[0, k]])
    ctl = Controls(fixed=np.concatenate([uy, uz, ux]))
    mode = np.zeros(basis.N)
    mode[uy] = -1.0
    ctl.add("push", mode, "displacement", DELTA)
    res = solve_contact(K, np.zeros(basis.N), op, ctl, get_solver("direct"), max_iter=40, rtol=1e-8)
    assert res.converged
    q = quadrature(basis, 2)
    sig = stresses(basis, res.u, E, NU, 2)
    X = q.x.reshape(-1, 3)
    sxx = sig[..., 0, 0].ravel()
    span = np.abs(X[:, 0] - L / 2) < c / 2
    # bending stress: slope of sigma_xx across the section times r (least squares in y, z)
    A = np.c_[np.ones(span.sum()), X[span, 1], X[span, 2]]
    coef = np.linalg.lstsq(A, sxx[span], rcond=None)[0]
    sigma_b = coef[1] * r           # tension on the top fibre (away from the sheave), compression below
    ref = bending_stress_straight(E, 2 * r, 2 * Rc)
    assert sigma_b == pytest.approx(ref, rel=0.05)
    # the contact force pair balances the end reactions (equilibrium), 0.1 %
    assert np.sum(op.pressure(res.u) * op.w * rows.normal[:, 1]) == pytest.approx(res.reactions["push"], rel=1e-3)
