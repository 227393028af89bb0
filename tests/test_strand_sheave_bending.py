"""A wire pressed onto a sheave (rigid analytic cylinder, penalty contact, P2): in the wrapped
span the wire takes the sheave's curvature, so its bending stress is the thin-rod value.

* Straight wire along the bend (beta = 0): sigma_b = E delta / D (Reuleaux; Feyrer, Wire Ropes
  2nd ed. 2015, ch. 3), D = 2 (rho + r) the diameter of the wire's centreline bend.
* Wire crossing the bend at the lay angle beta (beta = 30 deg): the wire lies on the cylinder
  along a helix, a geodesic of the cylinder, so it needs no lateral bending; its curvature is
  the cylinder's normal curvature in its direction, cos^2(beta) / (rho + r) (Euler's theorem,
  principal curvatures 1/(rho + r) and 0), and sigma_b = E delta cos^2(beta) / D - the
  cos^2(beta) form of ``ropefem.reference.rods.bending_stress_helical``.  This is the local
  geometry of a helical wire of a strand where it lies on the sheave (intrados) or on the
  outside of the bend: over a span short against the lay length it is a straight wire
  crossing the bend at the lay angle, free to slip (frictionless).  It does NOT test the
  variation of the bending stress around the strand (angle of the wire to the bending plane)
  nor the restraint of a wire by the core and its neighbours (see docs/verification.md §6).
  beta = 30 deg makes cos^2(beta) = 0.75 distinguishable, at the 5 % tolerance, from the
  straight-wire value 1 and from cos(beta) = 0.87.
Tolerance 5 %.

Set-up (small rotations, end slope < 0.1 rad): wire of radius r along x, ends pushed down by
delta (uniform u_y on each end face - pinned, free to rotate), sheave cylinder of radius rho,
axis (-sin beta, 0, cos beta), touching the wire at mid-length.  Beam theory with the
centreline bend radius Rc = (rho + r) / cos^2(beta) along the wire: contact over |x - L/2| < c
with constant moment E I / Rc; delta = [c^2/2 + c a + a^2/3] / Rc, a = L/2 - c (c = 20 mm).
"""

import math

import numpy as np
import pytest
from skfem import Basis, ElementTetP2, ElementVector

from ropefem.fem.assembly import elasticity_matrix
from ropefem.fem.contact import RigidCylinder, Surface, assemble_operator, build_rigid
from ropefem.fem.newton import Controls, NewtonOptions, solve_contact
from ropefem.fem.post import quadrature, stresses
from ropefem.fem.solvers import get_solver
from ropefem.reference.rods import bending_stress_helical, bending_stress_straight
from ropefem.verification.meshes import classify_boundary, rod_mesh

E, NU = 200e9, 0.3
r, L, rho = 2e-3, 60e-3, 298e-3
c = 20e-3
a = L / 2 - c


@pytest.fixture(scope="module")
def wire():
    m = rod_mesh(r, L, 1.0e-3)
    tol = 1e-9
    bd = classify_boundary(m, {"end0": lambda x, y, z: abs(x) < tol, "end1": lambda x, y, z: abs(x - L) < tol})
    basis = Basis(m, ElementVector(ElementTetP2()))
    return m, bd, basis, elasticity_matrix(basis, E, NU)


@pytest.mark.parametrize("beta_deg", [0.0, 30.0])
def test_wire_over_sheave_bending_stress(wire, beta_deg):
    m, bd, basis, K = wire
    beta = math.radians(beta_deg)
    Rc = (rho + r) / math.cos(beta) ** 2  # centreline bend radius along the wire
    delta = (c**2 / 2 + c * a + a**2 / 3) / Rc
    lateral = bd["other"]
    sheave = RigidCylinder(center=(L / 2, -(rho + r), 0.0), axis=(-math.sin(beta), 0.0, math.cos(beta)), radius_m=rho)
    rows = build_rigid(
        m, basis, Surface("wire", 0, lateral, E, NU, r), sheave, search_m=3 * delta, penalty_factor=10.0, order=2
    )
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
    ctl.add("push", mode, "displacement", delta)
    res = solve_contact(K, np.zeros(basis.N), op, ctl, get_solver("direct"), NewtonOptions(max_iter=40, rtol=1e-8))
    assert res.converged
    q = quadrature(basis, 2)
    sig = stresses(basis, res.u, E, NU, 2)
    X = q.x.reshape(-1, 3)
    sxx = sig[..., 0, 0].ravel()
    span = np.abs(X[:, 0] - L / 2) < c / 2
    # bending stress: slope of sigma_xx across the section times r (least squares in y, z)
    A = np.c_[np.ones(span.sum()), X[span, 1], X[span, 2]]
    coef = np.linalg.lstsq(A, sxx[span], rcond=None)[0]
    sigma_b = coef[1] * r  # tension on the top fibre (away from the sheave), compression below
    if beta_deg == 0.0:
        ref = bending_stress_straight(E, 2 * r, 2 * (rho + r))
    else:
        ref = bending_stress_helical(E, 2 * r, 2 * (rho + r), beta)
        # the FE must tell cos^2(beta) from the straight-wire value and from cos(beta)
        assert abs(sigma_b / bending_stress_straight(E, 2 * r, 2 * (rho + r)) - 1) > 0.15
    assert sigma_b == pytest.approx(ref, rel=0.05)
    # no lateral bending: the helix is a geodesic of the cylinder (slope in z small against the bending), 5 %
    assert abs(coef[2] * r) < 0.05 * abs(sigma_b)
    # the contact force pair balances the end reactions (equilibrium), 0.1 %
    assert np.sum(op.pressure(res.u) * op.w * rows.normal[:, 1]) == pytest.approx(res.reactions["push"], rel=1e-3)
