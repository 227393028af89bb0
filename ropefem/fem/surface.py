"""Geometry of the contact surfaces (flat boundary triangles of a tet mesh): quadrature rules and
trace shape functions on a facet, outward facet normals, vertex normals and edge sags of the
quadratic surface reconstruction, the closest point on a triangle, the facet -> DOF table.

Used by :mod:`ropefem.fem.contact` (which re-exports every name) to build the gap operators;
the formulas and references are in its module docstring.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "triangle_rule",
    "trace_shape",
    "facet_dof_table",
    "outward_normals",
    "vertex_normals",
    "edge_sags",
    "sag_at",
    "closest_point_on_triangles",
]


def triangle_rule(order: int) -> tuple[np.ndarray, np.ndarray]:
    """Barycentric points (nq, 3) and weights (nq,) summing to 1 on the reference triangle.

    order <= 2: 3-point rule (degree 2); else Strang & Fix / Dunavant 6-point rule (degree 4)
    (D. A. Dunavant 1985, IJNME 21, 1129-1148, Table of rule 4).
    """
    if order <= 2:
        a, b = 2.0 / 3.0, 1.0 / 6.0
        L = np.array([[a, b, b], [b, a, b], [b, b, a]])
        return L, np.full(3, 1.0 / 3.0)
    a1, w1 = 0.445948490915965, 0.223381589678011
    a2, w2 = 0.091576213509771, 0.109951743655322
    pts, wts = [], []
    for a, w in ((a1, w1), (a2, w2)):
        c = 1.0 - 2.0 * a
        pts += [[c, a, a], [a, c, a], [a, a, c]]
        wts += [w, w, w]
    return np.array(pts), np.array(wts)


def trace_shape(lam: np.ndarray, order: int) -> np.ndarray:
    """Triangle trace shape functions at barycentric points lam (n, 3) -> (n, nloc).

    P1: lambda_i.  P2: vertices lambda_i (2 lambda_i - 1), then edges (0,1), (1,2), (0,2): 4 lambda_i lambda_j.
    """
    l0, l1, l2 = lam[:, 0], lam[:, 1], lam[:, 2]
    if order == 1:
        return lam.copy()
    return np.stack(
        [l0 * (2 * l0 - 1), l1 * (2 * l1 - 1), l2 * (2 * l2 - 1), 4 * l0 * l1, 4 * l1 * l2, 4 * l0 * l2], axis=1
    )


def facet_dof_table(basis, facets: np.ndarray) -> np.ndarray:
    """Global DOFs (nf, nloc, 3) of boundary facets on a vector P1/P2 basis.

    Local order: the facet's three vertices (``mesh.facets`` order), then (P2) the edge DOFs of
    edges (v0,v1), (v1,v2), (v0,v2), as :func:`trace_shape` expects.
    """
    mesh = basis.mesh
    facets = np.asarray(facets, dtype=np.int64)
    tri = mesh.facets[:, facets]  # (3, nf)
    vd = basis.nodal_dofs[:, tri].transpose(2, 1, 0)  # (nf, 3 verts, 3 comps)
    if basis.edge_dofs.shape[1] == 0 or basis.edge_dofs.size == 0:
        return vd
    f2e = mesh.f2e[:, facets]  # (3, nf)
    ev = mesh.edges[:, f2e]  # (2, 3, nf)
    # local edge index from the vertex the edge does NOT touch: v2 -> (0,1)=0, v0 -> (1,2)=1, v1 -> (0,2)=2
    slot = np.empty((3, facets.size), dtype=np.int64)
    for k in range(3):
        a, b = ev[0, k], ev[1, k]
        miss0 = (a != tri[0]) & (b != tri[0])
        miss1 = (a != tri[1]) & (b != tri[1])
        slot[k] = np.where(miss0, 1, np.where(miss1, 2, 0))
    ed = np.empty((facets.size, 3, 3), dtype=np.int64)
    rows = np.arange(facets.size)
    for k in range(3):
        ed[rows, slot[k]] = basis.edge_dofs[:, f2e[k]].T
    return np.concatenate([vd, ed], axis=1)


def outward_normals(mesh, facets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit outward normals (nf, 3) and areas (nf,) (m^2) of boundary facets (outward from the
    element on their side)."""
    facets = np.asarray(facets, dtype=np.int64)
    P = mesh.p.T
    tri = mesh.facets[:, facets].T
    x0, x1, x2 = P[tri[:, 0]], P[tri[:, 1]], P[tri[:, 2]]
    n = np.cross(x1 - x0, x2 - x0)
    area2 = np.linalg.norm(n, axis=1)
    n /= area2[:, None]
    t = mesh.f2t[0, facets]
    cen = P[mesh.t[:, t].T].mean(axis=1)
    flip = np.einsum("ij,ij->i", n, cen - x0) > 0
    n[flip] *= -1
    return n, 0.5 * area2


def vertex_normals(mesh, facets: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Unit vertex normals (nnodes, 3) from the given facets (zero elsewhere), with N. Max's
    weights (J. Graphics Tools 4(2), 1999: sum of e1 x e2 / (|e1|^2 |e2|^2) over the corners),
    exact for vertices on a sphere - area weights are only first-order accurate, which would
    spoil the O(h^2) sag correction."""
    P = mesh.p.T
    tri = mesh.facets[:, facets].T
    vn = np.zeros((mesh.p.shape[1], 3))
    for k in range(3):
        v, v1, v2 = tri[:, k], tri[:, (k + 1) % 3], tri[:, (k + 2) % 3]
        e1, e2 = P[v1] - P[v], P[v2] - P[v]
        c = np.cross(e1, e2) / (np.einsum("ij,ij->i", e1, e1) * np.einsum("ij,ij->i", e2, e2))[:, None]
        c *= np.sign(np.einsum("ij,ij->i", c, normals))[:, None]
        for d in range(3):
            vn[:, d] += np.bincount(v, weights=c[:, d], minlength=mesh.p.shape[1])
    nrm = np.linalg.norm(vn, axis=1)
    ok = nrm > 0
    vn[ok] /= nrm[ok, None]
    return vn


def edge_sags(mesh, facets: np.ndarray, vn: np.ndarray) -> np.ndarray:
    """Sag (m) of the edges (0,1), (1,2), (0,2) of each facet, (nf, 3): (n_j - n_i).(x_j - x_i)/8;
    positive where the true surface bulges outward (convex)."""
    P = mesh.p.T
    tri = mesh.facets[:, facets].T
    out = np.empty((len(facets), 3))
    for k, (i, j) in enumerate(((0, 1), (1, 2), (0, 2))):
        a, b = tri[:, i], tri[:, j]
        out[:, k] = np.einsum("ij,ij->i", vn[b] - vn[a], P[b] - P[a]) / 8.0
    return out


def sag_at(lam: np.ndarray, sags: np.ndarray) -> np.ndarray:
    """Sag interpolated at barycentric points: sum_edges 4 lambda_i lambda_j s_ij."""
    return 4 * (
        lam[:, 0] * lam[:, 1] * sags[:, 0] + lam[:, 1] * lam[:, 2] * sags[:, 1] + lam[:, 0] * lam[:, 2] * sags[:, 2]
    )


def closest_point_on_triangles(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Barycentric coordinates (n, 3) of the closest point of triangle (a, b, c) to p, row-wise
    (Ericson 2005, §5.1.5 'ClosestPtPointTriangle', vectorised with region masks)."""
    n = p.shape[0]
    ab, ac, ap = b - a, c - a, p - a
    d1 = np.einsum("ij,ij->i", ab, ap)
    d2 = np.einsum("ij,ij->i", ac, ap)
    bp = p - b
    d3 = np.einsum("ij,ij->i", ab, bp)
    d4 = np.einsum("ij,ij->i", ac, bp)
    cp = p - c
    d5 = np.einsum("ij,ij->i", ab, cp)
    d6 = np.einsum("ij,ij->i", ac, cp)
    vc = d1 * d4 - d3 * d2
    vb = d5 * d2 - d1 * d6
    va = d3 * d6 - d5 * d4
    lam = np.empty((n, 3))
    done = np.zeros(n, dtype=bool)

    def put(mask, l0, l1, l2):
        m = mask & ~done
        lam[m, 0] = l0[m] if np.ndim(l0) else l0
        lam[m, 1] = l1[m] if np.ndim(l1) else l1
        lam[m, 2] = l2[m] if np.ndim(l2) else l2
        done[m] = True

    with np.errstate(divide="ignore", invalid="ignore"):
        put((d1 <= 0) & (d2 <= 0), 1.0, 0.0, 0.0)
        put((d3 >= 0) & (d4 <= d3), 0.0, 1.0, 0.0)
        v = d1 / (d1 - d3)
        put((vc <= 0) & (d1 >= 0) & (d3 <= 0), 1 - v, v, 0.0)
        put((d6 >= 0) & (d5 <= d6), 0.0, 0.0, 1.0)
        w = d2 / (d2 - d6)
        put((vb <= 0) & (d2 >= 0) & (d6 <= 0), 1 - w, 0.0, w)
        w2 = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        put((va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0), 0.0, 1 - w2, w2)
        den = 1.0 / (va + vb + vc)
        vv, ww = vb * den, vc * den
        put(np.ones(n, dtype=bool), 1 - vv - ww, vv, ww)
    return lam


def _mean_edge(mesh, facets: np.ndarray) -> float:
    """Mean edge length (m) of the facets (the h of the penalty eps_N = factor x E / h)."""
    P = mesh.p.T
    tri = mesh.facets[:, facets].T
    e = [np.linalg.norm(P[tri[:, i]] - P[tri[:, j]], axis=1) for i, j in ((0, 1), (1, 2), (0, 2))]
    return float(np.mean(np.concatenate(e)))
