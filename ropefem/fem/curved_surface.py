"""Contact geometry on the isoparametric P2 surface: 6-node boundary triangles whose edge nodes lie
on the true wire, groove and bore surfaces (``skfem.MeshTet2``, see :mod:`geometry.curved`).

x(lambda) = sum_k N_k(lambda) X_k with the P2 trace shape functions N_k of
:func:`ropefem.fem.surface.trace_shape` (the same functions interpolate the displacement, so
geometry and field are isoparametric). On it:

* slave quadrature points and their area weights |dx/dxi1 x dx/dxi2| w_q / 2 (exact surface
  area of the quadratic patch, not the flat triangle's);
* the closest point of a quadratic master triangle to a point: Gauss-Newton on the two local
  coordinates from the flat closest point, clipped to the triangle (a patch curved by
  h^2 / 8R is close to flat, so it converges in a few steps; the iteration count is fixed and the
  final stationarity residual is returned so callers can check it);
* the outward unit normal of the quadratic surface at a point.

On a straight-sided ``MeshTet`` the edge nodes are the edge midpoints, x(lambda) is the flat
triangle and everything here reduces to the flat formulas.
"""

from __future__ import annotations

import numpy as np

from .surface import closest_point_on_triangles, trace_shape

__all__ = [
    "facet_nodes",
    "surface_points",
    "surface_tangents",
    "curved_slave_points",
    "project_to_quadratic",
]

_EDGES = ((0, 1), (1, 2), (0, 2))


def facet_nodes(mesh, facets: np.ndarray) -> np.ndarray:
    """Coordinates (nf, 6, 3) of the 6 geometry nodes of boundary facets: the three vertices in
    ``mesh.facets`` order, then the nodes of edges (v0,v1), (v1,v2), (v0,v2) - the order of
    :func:`ropefem.fem.surface.trace_shape` and ``facet_dof_table``. Edge nodes are the curved
    ones of a ``MeshTet2`` (its ``doflocs``), the midpoints on a ``MeshTet``."""
    facets = np.asarray(facets, dtype=np.int64)
    nv = mesh.nvertices
    P = np.asarray(mesh.doflocs)
    tri = mesh.facets[:, facets].T  # (nf, 3)
    out = np.empty((facets.size, 6, 3))
    out[:, :3] = P[:, tri].transpose(1, 2, 0)
    curved = P.shape[1] > nv
    if curved:
        f2e = mesh.f2e[:, facets]
        ev = mesh.edges[:, f2e]  # (2, 3, nf)
    for k, (i, j) in enumerate(_EDGES):
        if not curved:
            out[:, 3 + k] = 0.5 * (out[:, i] + out[:, j])
            continue
        a, b = tri[:, i], tri[:, j]
        # the facet edge joining local vertices i and j
        e = np.full(facets.size, -1, dtype=np.int64)
        for m in range(3):
            hit = ((ev[0, m] == a) & (ev[1, m] == b)) | ((ev[0, m] == b) & (ev[1, m] == a))
            e[hit] = f2e[m, hit]
        out[:, 3 + k] = P[:, nv + e].T
    return out


def _shape_grads(lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """dN/dxi1 and dN/dxi2 (n, 6) with lambda = (1 - xi1 - xi2, xi1, xi2)."""
    # dN/dlambda_j for each of the 6 functions, then chain rule dlambda/dxi = [-1, 1, 0], [-1, 0, 1]
    d = np.zeros((lam.shape[0], 6, 3))
    for v in range(3):
        d[:, v, v] = 4 * lam[:, v] - 1
    for k, (i, j) in enumerate(_EDGES):
        d[:, 3 + k, i] = 4 * lam[:, j]
        d[:, 3 + k, j] = 4 * lam[:, i]
    return d[:, :, 1] - d[:, :, 0], d[:, :, 2] - d[:, :, 0]


def surface_points(Xf: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Points x(lambda) (n, 3) of quadratic triangles ``Xf`` (n, 6, 3) at barycentric ``lam`` (n, 3)."""
    return np.einsum("nk,nkd->nd", trace_shape(lam, 2), Xf)


def surface_tangents(Xf: np.ndarray, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """dx/dxi1, dx/dxi2 (n, 3) of quadratic triangles at barycentric points."""
    g1, g2 = _shape_grads(lam)
    return np.einsum("nk,nkd->nd", g1, Xf), np.einsum("nk,nkd->nd", g2, Xf)


def curved_slave_points(
    Xf: np.ndarray, lamq: np.ndarray, wq: np.ndarray, outward: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quadrature points (nf, nq, 3), area weights (nf, nq) in m^2 and outward unit normals
    (nf, nq, 3) of quadratic facets ``Xf`` (nf, 6, 3); ``lamq``, ``wq``: a triangle rule with
    weights summing to 1; ``outward`` (nf, 3): the flat facets' outward normals (orientation)."""
    nf, nq = Xf.shape[0], lamq.shape[0]
    XF = np.repeat(Xf, nq, axis=0)
    L = np.tile(lamq, (nf, 1))
    x = surface_points(XF, L)
    t1, t2 = surface_tangents(XF, L)
    c = np.cross(t1, t2)
    J = np.linalg.norm(c, axis=1)
    n = c / J[:, None]
    flip = np.einsum("ij,ij->i", n, np.repeat(outward, nq, axis=0)) < 0
    n[flip] *= -1
    w = 0.5 * J * np.tile(wq, nf)
    return x.reshape(nf, nq, 3), w.reshape(nf, nq), n.reshape(nf, nq, 3)


def project_to_quadratic(
    x: np.ndarray, Xf: np.ndarray, outward: np.ndarray, iters: int = 6
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Closest points of quadratic triangles ``Xf`` (n, 6, 3) to points ``x`` (n, 3).

    Returns barycentric coordinates (n, 3), the points (n, 3), the outward unit normals there
    (n, 3; oriented like ``outward``, the flat facets' normals) and the relative stationarity
    residual |J^T (x - y)| / (|J| |x - y| + tiny) per point (0 at an interior closest point; a
    point clipped to an edge keeps a residual along the edge normal, as it should)."""
    lam = closest_point_on_triangles(x, Xf[:, 0], Xf[:, 1], Xf[:, 2])
    xi = lam[:, 1:].copy()
    for _ in range(iters):
        L = np.c_[1.0 - xi.sum(axis=1), xi]
        y = surface_points(Xf, L)
        t1, t2 = surface_tangents(Xf, L)
        r = x - y
        A = np.stack(
            [
                np.stack([np.einsum("ij,ij->i", t1, t1), np.einsum("ij,ij->i", t1, t2)], axis=1),
                np.stack([np.einsum("ij,ij->i", t1, t2), np.einsum("ij,ij->i", t2, t2)], axis=1),
            ],
            axis=1,
        )
        b = np.stack([np.einsum("ij,ij->i", t1, r), np.einsum("ij,ij->i", t2, r)], axis=1)
        xi = xi + np.linalg.solve(A, b[:, :, None])[:, :, 0]
        xi = _clip_to_triangle(xi)
    L = np.c_[1.0 - xi.sum(axis=1), xi]
    y = surface_points(Xf, L)
    t1, t2 = surface_tangents(Xf, L)
    c = np.cross(t1, t2)
    n = c / np.linalg.norm(c, axis=1)[:, None]
    n[np.einsum("ij,ij->i", n, outward) < 0] *= -1
    r = x - y
    g = np.stack([np.einsum("ij,ij->i", t1, r), np.einsum("ij,ij->i", t2, r)], axis=1)
    scale = np.linalg.norm(np.c_[t1, t2], axis=1) * np.linalg.norm(r, axis=1) + 1e-300
    return L, y, n, np.linalg.norm(g, axis=1) / scale


def _clip_to_triangle(xi: np.ndarray) -> np.ndarray:
    """Local coordinates moved onto the reference triangle xi1, xi2 >= 0, xi1 + xi2 <= 1."""
    xi = np.maximum(xi, 0.0)
    s = xi.sum(axis=1)
    over = s > 1.0
    xi[over] /= s[over, None]
    return xi
