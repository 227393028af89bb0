"""Geometric kernels of the contact module against brute force / exact answers."""

import numpy as np
import pytest
from skfem import Basis, ElementTetP2, ElementVector, MeshTet

from ropefem.fem.contact import (
    Surface,
    closest_point_on_triangles,
    edge_sags,
    facet_dof_table,
    find_pairs,
    outward_normals,
    sag_at,
    trace_shape,
    triangle_rule,
    vertex_normals,
)


def test_closest_point_matches_brute_force():
    rng = np.random.default_rng(1)
    n = 400
    a, b, c = rng.normal(size=(3, n, 3))
    p = rng.normal(size=(n, 3)) * 2
    lam = closest_point_on_triangles(p, a, b, c)
    assert np.all(lam >= -1e-12) and np.allclose(lam.sum(1), 1)
    y = lam[:, :1] * a + lam[:, 1:2] * b + lam[:, 2:] * c
    d = np.linalg.norm(p - y, axis=1)
    # brute force over a dense barycentric grid (the exact answer can only be closer)
    g = np.linspace(0, 1, 81)
    u, v = np.meshgrid(g, g)
    keep = u + v <= 1
    U, V = u[keep], v[keep]
    W = 1 - U - V
    pts = W[None, :, None] * a[:, None] + U[None, :, None] * b[:, None] + V[None, :, None] * c[:, None]
    dbf = np.linalg.norm(pts - p[:, None], axis=2).min(1)
    assert np.all(d <= dbf + 1e-12)
    assert np.all(dbf - d < 0.03 * (np.linalg.norm(b - a, axis=1) + np.linalg.norm(c - a, axis=1)))


def test_quadrature_and_p2_trace_reproduce_quadratic_field():
    # the P2 trace on boundary facets (facet_dof_table + trace_shape) interpolates a quadratic field exactly
    m = MeshTet.init_tensor(np.linspace(0, 1, 3), np.linspace(0, 1, 3), np.linspace(0, 1, 3))
    basis = Basis(m, ElementVector(ElementTetP2()))
    X = basis.doflocs
    f = lambda x: np.stack([x[0] ** 2 + x[1] * x[2], 2 * x[1] - x[0] * x[1], x[2] ** 2 - 1])
    u = np.zeros(basis.N)
    comp = np.arange(basis.N) % 3
    vals = f(X)
    u[:] = vals[comp, np.arange(basis.N)]
    fac = m.boundary_facets()
    lam, w = triangle_rule(4)
    assert w.sum() == pytest.approx(1.0)
    dofs = facet_dof_table(basis, fac)  # (nf, 6, 3)
    N = trace_shape(lam, 2)  # (nq, 6)
    uq = np.einsum("qa,fac->fqc", N, u[dofs])
    P = m.p[:, m.facets[:, fac]]  # (3, 3, nf)
    xq = np.einsum("qk,dkf->fqd", lam, P)
    exact = f(xq.reshape(-1, 3).T).T.reshape(uq.shape)
    assert np.allclose(uq, exact, atol=1e-12)


def test_outward_normals_and_sag_of_a_cylinder():
    from ropefem.verification.meshes import rod_mesh

    r = 1e-3
    m = rod_mesh(r, 4e-3, 0.5e-3)
    bf = m.boundary_facets()
    mid = m.p[:, m.facets[:, bf]].mean(1)
    lat = bf[(mid[0] > 1e-9) & (mid[0] < 4e-3 - 1e-9)]
    n, A = outward_normals(m, lat)
    mid = m.p[:, m.facets[:, lat]].mean(1)
    radial = np.c_[np.zeros(lat.size), mid[1], mid[2]]
    assert np.all(np.einsum("ij,ij->i", n, radial) > 0)  # outward
    vn = vertex_normals(m, lat, n)
    # curvature-corrected facet centres lie on the true cylinder to O(h^4), far closer than the flat ones
    s = edge_sags(m, lat, vn)
    lamc = np.full((lat.size, 3), 1 / 3)
    corr = mid.T + sag_at(lamc, s)[:, None] * n
    err_flat = np.abs(np.hypot(mid[1], mid[2]) - r).max()
    err_corr = np.abs(np.hypot(corr[:, 1], corr[:, 2]) - r).max()
    assert err_corr < 0.2 * err_flat


def test_find_pairs_master_slave_rule():
    from ropefem.verification.meshes import classify_boundary, hertz_cylinders_mesh

    m = hertz_cylinders_mesh(1e-3, 0.1e-3, 0.1e-3, 0.3e-3, 0.2e-3)
    bd = classify_boundary(
        m,
        {
            "b": lambda x, y, z: (y < 0) & (y > -1e-3 + 1e-9) & (x > 1e-9),
            "t": lambda x, y, z: (y > 0) & (y < 1e-3 - 1e-9) & (x > 1e-9),
        },
    )
    s = [Surface("b", 0, bd["b"], 1.0, 0.3), Surface("t", 1, bd["t"], 1.0, 0.3)]
    assert find_pairs(m, s, 0.05e-3) == [(1, 0)]  # higher body id is the slave
    s[0].kind = "sheave"
    assert find_pairs(m, s, 0.05e-3) == [(1, 0)]
    s[0].kind, s[1].kind = "wire", "sheave"
    assert find_pairs(m, s, 0.05e-3) == [(0, 1)]  # the sheave is always the master


def test_rigid_obstacle_gaps_are_exact_distances():
    from ropefem.fem.contact import RigidCylinder, RigidGroove

    cyl = RigidCylinder(center=(0.0, 0.0, 0.0), axis=(0.0, 0.0, 1.0), radius_m=0.3)
    x = np.array([[0.31, 0.0, 5.0], [0.0, -0.2, 1.0]])
    g, n = cyl.gap_normal(x)
    assert np.allclose(g, [0.01, -0.1]) and np.allclose(n, [[1, 0, 0], [0, -1, 0]])
    # torus groove: circle of radius 0.3 about y, groove radius 0.008; a point 0.005 below the
    # groove centre (toward the sheave axis) has 3 mm of room to the groove surface
    gr = RigidGroove(center=(0.0, 0.0, 0.0), axis=(0.0, 1.0, 0.0), pitch_radius_m=0.3, groove_radius_m=0.008)
    g, n = gr.gap_normal(np.array([[0.0, 0.0, 0.295], [0.3, 0.002, 0.0]]))
    assert np.allclose(g, [0.003, 0.006]) and np.allclose(n[0], [0, 0, 1]) and np.allclose(n[1], [0, -1, 0])
