"""Two parallel elastic cylinders pressed together (plane strain), P2 + Gauss-point-to-surface
penalty contact, against Hertz line contact (Hertz 1882; Johnson, Contact Mechanics 1985, ch. 4):
half-width b = sqrt(4 P' R / (pi E*)), peak pressure p0 = 2 P' / (pi b).
Tolerances: b and p0 within 5 %, force balance (contact resultant vs applied plate force) 0.1 %.
"""

import numpy as np
import pytest
from skfem import Basis, ElementTetP2, ElementVector

from ropefem.fem.assembly import elasticity_matrix
from ropefem.fem.contact import Surface, assemble_operator, build_pair
from ropefem.fem.newton import Controls, NewtonOptions, solve_contact
from ropefem.fem.solvers import get_solver
from ropefem.reference.hertz import line_contact
from ropefem.verification.meshes import hertz_boundaries, hertz_cylinders_mesh

R, E, NU, T = 10e-3, 200e9, 0.3, 0.05e-3
B_TARGET = 0.2e-3  # load chosen so that b = 0.2 mm = R / 50 (Hertz: b << R)
GAP = 1e-9


@pytest.fixture(scope="module")
def hertz_solution():
    Es = E / (2 * (1 - NU**2))
    P = np.pi * Es * B_TARGET**2 / (4 * (R / 2))  # line load (N/m) giving b = B_TARGET
    m = hertz_cylinders_mesh(R, T, B_TARGET / 8, 1e-3, 2 * B_TARGET, 0.25, gap_m=GAP)
    bd = hertz_boundaries(m, R, T, GAP)
    basis = Basis(m, ElementVector(ElementTetP2()))
    K = elasticity_matrix(basis, E, NU)
    top = Surface("top", 1, bd["tcurv"], E, NU, R)
    bottom = Surface("bottom", 0, bd["bcurv"], E, NU, R)
    rows = build_pair(m, basis, top, bottom, search_m=0.05e-3, penalty_factor=10.0, order=2)
    op = assemble_operator([rows], basis.N)
    d = lambda f, c=None: basis.get_dofs(f).all() if c is None else basis.get_dofs(f).all(c)
    fixed = np.concatenate([d(bd["bflat"]), d(bd["tflat"]), d(bd["ends"], "u^3"), d(bd["sym"], "u^1")])
    ctl = Controls(fixed=fixed)
    mode = np.zeros(basis.N)
    mode[d(bd["tflat"], "u^2")] = -1.0  # rigid plate pushing the top body down
    F = P * T / 2  # half model (x >= 0)
    ctl.add("press", mode, "force", F)
    res = solve_contact(K, np.zeros(basis.N), op, ctl, get_solver("direct"), NewtonOptions(max_iter=30, rtol=1e-8))
    return dict(P=P, F=F, res=res, op=op, rows=rows, basis=basis, K=K, m=m)


def test_hertz_half_width_and_peak_pressure(hertz_solution):
    s = hertz_solution
    assert s["res"].converged and s["res"].iterations <= 10
    ref = line_contact(s["P"], R, R, E, NU)
    op, rows = s["op"], s["rows"]
    p = op.pressure(s["res"].u)
    w = op.w
    x = rows.x[:, 0]
    # half-width from the second moment of the pressure (elliptical: int p x^2 / int p = b^2 / 4)
    b_fe = np.sqrt(4 * np.sum(p * w * x**2) / np.sum(p * w))
    assert b_fe == pytest.approx(ref.half_width_m, rel=0.05)
    # peak pressure: facet-averaged pressures fitted with p^2 = p0^2 (1 - x^2/b^2)
    uf, inv = np.unique(rows.slave_facet, return_inverse=True)
    pf = np.bincount(inv, weights=p * w) / np.bincount(inv, weights=w)
    xf = np.bincount(inv, weights=x * w) / np.bincount(inv, weights=w)
    sel = pf > 0.2 * pf.max()
    c = np.linalg.lstsq(np.c_[np.ones(sel.sum()), xf[sel] ** 2], pf[sel] ** 2, rcond=None)[0]
    assert np.sqrt(c[0]) == pytest.approx(ref.peak_pressure_Pa, rel=0.05)
    assert pf.max() == pytest.approx(ref.peak_pressure_Pa, rel=0.05)


def test_hertz_force_balance(hertz_solution):
    # the plate force equals the contact resultant on the top body (equilibrium), to 0.1 %
    s = hertz_solution
    fc = s["op"].force(s["res"].u)
    m, basis = s["m"], s["basis"]
    top = m.subdomains["top"]
    nodes = np.unique(m.t[:, top])
    edges = np.unique(m.t2e[:, top])
    ydofs = np.concatenate([basis.nodal_dofs[1, nodes], basis.edge_dofs[1, edges]])
    assert fc[ydofs].sum() == pytest.approx(s["F"], rel=1e-3)
    assert s["res"].reactions["press"] == pytest.approx(s["F"], rel=1e-9)
    # and the normal contact force sum(p dA) is the same within 0.1 % (normals ~ y)
    assert np.sum(s["op"].pressure(s["res"].u) * s["op"].w) == pytest.approx(s["F"], rel=1e-3)
