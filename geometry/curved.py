"""Curved (quadratic-geometry) boundary edges: mid-edge points projected onto the exact surfaces.

A linear tetrahedral mesh whose boundary nodes lie on a wire's tube has flat facets inside the
tube: the meshed volume falls short of ``pi R^2 x length`` by about ``(h / R)^2 / 6``
(the inscribed-polygon deficit).  The same mesh with its boundary edges curved through the
exact surface (an isoparametric P2 geometry, ``skfem.MeshTet2``) has the P2 field's DOF layout
and an ``O(h^4)`` area error.  This module computes, for every edge of a wire's lateral
surface, of the sheave groove and of the bore, the point of the exact surface that the edge's
mid-node should sit on:

* wire tube: the closest point ``p(s*)`` of the wire centreline, then ``p + R (x - p) / |x - p|``
  (edges that also bound an end face are put back into the end plane);
* groove: the circle of radius ``groove_radius`` about the groove centre circle;
* bore: the cylinder of the bore radius about the sheave axis ``y``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .centreline import Centreline, wire_points
from .construction import Construction, Wire

__all__ = ["strand_parameter", "project_to_wire", "curved_edges", "p2_volumes"]


def strand_parameter(cl: Centreline, X: np.ndarray) -> np.ndarray:
    """Arc length ``s`` of the strand centreline point nearest to points ``X`` (n, 3), metres."""
    if cl.kind == "straight":
        return X[:, 2].copy()
    Rp, th, T = cl.pitch_radius_m, cl.wrap_angle_rad, cl.tangent_length_m
    psi = np.arctan2(X[:, 0], X[:, 2])
    s = T + Rp * (psi + th / 2)
    for s_ref, lo in ((T, True), (T + Rp * th, False)):
        c, t, _, _ = (a[0] for a in cl.frame(np.array([s_ref])))
        off = (X - c) @ t
        sel = (off < 0) if lo else (off > 0)
        sel &= (psi < -th / 2) if lo else (psi > th / 2)
        s[sel] = s_ref + off[sel]
    return s


def project_to_wire(cl: Centreline, w: Wire, X: np.ndarray) -> np.ndarray:
    """Closest points of the wire's tube surface (radius R about its centreline) to ``X`` (n, 3)."""
    if len(X) == 0:
        return X.copy()
    s0 = strand_parameter(cl, X)
    # the closest centreline point lies within ~R (1 + 2 tan(alpha)) + r of s0 along the strand
    half = w.radius_m * (1 + 2 * math.tan(w.lay_angle_rad)) + w.helix_radius_m * math.sin(w.lay_angle_rad)
    centre, span = s0, half
    for n in (21, 11, 11, 11, 11, 11):  # nested grids: window shrinks 10 x then 5 x per level
        grid = np.linspace(-1.0, 1.0, n)
        S = centre[:, None] + span * grid[None, :]
        P = wire_points(cl, w, S.ravel()).reshape(len(X), n, 3)
        d2 = ((P - X[:, None, :]) ** 2).sum(axis=2)
        j = d2.argmin(axis=1)
        centre = S[np.arange(len(X)), j]
        span = span * 2.0 / (n - 1)
    p = wire_points(cl, w, centre)
    v = X - p
    return p + w.radius_m * v / np.linalg.norm(v, axis=1)[:, None]


def _edges(tri: np.ndarray) -> np.ndarray:
    e = np.vstack([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [0, 2]]])
    e.sort(axis=1)
    return np.unique(e, axis=0)


def curved_edges(
    cons: Construction, cl: Centreline, sg: Any, X: np.ndarray, tris: dict[str, np.ndarray]
) -> dict[str, np.ndarray]:
    """Curved mid-edge points for the boundary edges of every body.

    ``X``: node coordinates (m); ``tris``: physical surface name -> triangles (node indices).
    Returns arrays for ``mesh_p2.npz``: ``names`` (body names, by body id), ``body`` (body id
    of each edge), ``a``/``b`` (end vertex coordinates), ``mid`` (the curved mid-point).
    """
    names = [w.name for w in cons.wires] + (["sheave"] if sg is not None else [])
    body, A, B, M, IJ = [], [], [], [], []
    for w in cons.wires:
        lat = _edges(tris[f"{w.name}_lateral"])
        ends = np.vstack([_edges(tris[f"{w.name}_end0"]), _edges(tris[f"{w.name}_end1"])])
        mid = 0.5 * (X[lat[:, 0]] + X[lat[:, 1]])
        proj = project_to_wire(cl, w, mid)
        # edges on an end face's rim stay in the end plane
        n = np.int64(len(X))
        rim = np.isin(lat[:, 0].astype(np.int64) * n + lat[:, 1], ends[:, 0].astype(np.int64) * n + ends[:, 1])
        for s_end in (0.0, cl.length_m):
            c, t, _, _ = (a[0] for a in cl.frame(np.array([s_end])))
            on = rim & (np.abs((mid - c) @ t) < 1e-9)
            x = proj[on]
            for _ in range(8):  # alternate projections onto plane and tube -> their intersection
                x = x - ((x - c) @ t)[:, None] * t
                x = project_to_wire(cl, w, x)
            proj[on] = x - ((x - c) @ t)[:, None] * t
        body.append(np.full(len(lat), w.id, dtype=np.int32))
        A.append(X[lat[:, 0]])
        B.append(X[lat[:, 1]])
        M.append(proj)
        IJ.append(lat)
    if sg is not None:
        bid = cons.n_wires
        g = _edges(tris["sheave_groove"])
        mid = 0.5 * (X[g[:, 0]] + X[g[:, 1]])
        rho = np.hypot(mid[:, 0], mid[:, 2])
        dr, dy = rho - sg.groove_centre_radius_m, mid[:, 1]
        k = sg.groove_radius_m / np.hypot(dr, dy)
        rho2 = sg.groove_centre_radius_m + dr * k
        proj = np.column_stack([mid[:, 0] * rho2 / rho, dy * k, mid[:, 2] * rho2 / rho])
        bo = _edges(tris["sheave_bore"])
        midb = 0.5 * (X[bo[:, 0]] + X[bo[:, 1]])
        f = sg.bore_radius_m / np.hypot(midb[:, 0], midb[:, 2])
        projb = np.column_stack([midb[:, 0] * f, midb[:, 1], midb[:, 2] * f])
        for e, p in ((g, proj), (bo, projb)):
            body.append(np.full(len(e), bid, dtype=np.int32))
            A.append(X[e[:, 0]])
            B.append(X[e[:, 1]])
            M.append(p)
            IJ.append(e)
    return {
        "names": np.array(names),
        "body": np.concatenate(body),
        "a": np.vstack(A),
        "b": np.vstack(B),
        "mid": np.vstack(M),
        "_edges": np.vstack(IJ),
    }


#: vertex pairs of the six P2 edge nodes (barycentric numbering)
_EDGES = ((0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3))


def p2_volumes(X: np.ndarray, T: np.ndarray, edges: np.ndarray, mids: np.ndarray) -> tuple[np.ndarray, float, int]:
    """Volumes (m^3) of tets whose edges ``edges`` (k, 2) have curved mid-points ``mids`` (k, 3).

    Isoparametric P2 map; ``det J`` is cubic, so a degree-3 rule integrates the volume exactly.
    Returns (volume per tet, smallest min/max det J ratio over curved tets, inverted count).
    """
    from skfem.quadrature import get_quadrature
    from skfem.refdom import RefTet

    n = np.int64(len(X))
    key = np.sort(edges, axis=1).astype(np.int64)
    key = key[:, 0] * n + key[:, 1]
    order = np.argsort(key)
    a, b, c, d = (X[T[:, k]] for k in range(4))
    vol = np.abs(np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a)) / 6
    mid = np.empty((len(T), 6, 3))
    curved = np.zeros(len(T), bool)
    for e, (i, j) in enumerate(_EDGES):
        lo, hi = np.minimum(T[:, i], T[:, j]), np.maximum(T[:, i], T[:, j])
        k = lo.astype(np.int64) * n + hi
        pos = np.clip(np.searchsorted(key, k, sorter=order), 0, len(order) - 1)
        hit = key[order[pos]] == k
        mid[:, e] = 0.5 * (X[T[:, i]] + X[T[:, j]])
        mid[hit, e] = mids[order[pos[hit]]]
        curved |= hit
    if not curved.any():
        return vol, 1.0, 0
    qp, qw = get_quadrature(RefTet, 3)
    V = np.stack([X[T[curved, k]] for k in range(4)] + [mid[curved, e] for e in range(6)], axis=1)  # (m, 10, 3)
    dets = []
    for q in range(qp.shape[1]):
        x, y, z = qp[:, q]
        L = np.array([1 - x - y - z, x, y, z])
        dL = np.array([[-1.0, -1.0, -1.0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
        G = np.empty((10, 3))
        for k in range(4):
            G[k] = (4 * L[k] - 1) * dL[k]
        for e, (i, j) in enumerate(_EDGES):
            G[4 + e] = 4 * (L[i] * dL[j] + L[j] * dL[i])
        J = np.einsum("mka,kb->mab", V, G)  # dx_a / dxi_b
        dets.append(np.linalg.det(J))
    D = np.stack(dets, axis=1)
    vol[curved] = (np.abs(D) * qw[None, :]).sum(axis=1) if (D > 0).all() or (D < 0).all() else (D * qw).sum(axis=1)
    s = np.sign(np.median(D))
    Ds = D * s
    ratio = float((Ds.min(axis=1) / Ds.max(axis=1)).min())
    return vol, ratio, int((Ds.min(axis=1) <= 0).sum())
