"""Penalty contact between deformable bodies (wires, sheave) and against rigid analytic obstacles.

Formulation (small strain, small sliding, frictionless):

* **Gauss-point-to-surface** (one-pass, segment-to-segment style): the penalty is integrated at
  the quadrature points of the *slave* lateral-surface triangles, each projected onto the
  *master* surface (cKDTree candidates on the master facet centroids, then the exact closest
  point on each candidate triangle, Ericson, *Real-Time Collision Detection*, 2005, §5.1.5,
  vectorised).  Node-to-surface is avoided on purpose: on 6-node (P2) triangles a uniform
  pressure has zero corner loads, so nodal penalties are ill-behaved (Wriggers,
  *Computational Contact Mechanics*, 2nd ed. 2006, ch. 9 on segment-to-segment discretisation).
* **Master/slave rule**: of two wires the one with the *higher* body id (outer layer, or the
  higher index within a layer) is the slave; the sheave (last body) is always the master.
* **Gap**: g = g0 + n . (u_s(xi_s) - u_m(xi_m)) with n the outward master normal, both
  displacements interpolated with the field's own trace shape functions (P1 or P2) - the
  current-configuration gap n . ((X_s + u_s) - (X_m + u_m)) linearised for small sliding (the
  projection and n are frozen at the reference configuration; the geometric/curvature part of
  the tangent is therefore absent, which is consistent with this linearisation).
  g = B u + g0 with a sparse B (rows = slave quadrature points).
* **Curvature correction of g0**: the mesh is made of flat triangles whose mid-points lie up to
  h^2 / (8 R) inside the true cylinder (16 um for h = 0.5 mm, R = 2 mm - far more than the elastic
  approach of a wire contact). g0 is therefore measured between the quadratic (P2) surface
  reconstructions: each edge is bulged by its sag s_ij = (n_j - n_i) . (x_j - x_i) / 8 from the
  vertex normals (exact to O(h^4) on a circle), interpolated with 4 lambda_i lambda_j.
* **Initial overlap adjustment**: residual initial penetrations (faceting, CAD tolerances) are
  set to zero gap (stress-free initial contact, as Abaqus' "adjust"); the largest adjustment is
  reported.
* **Penalty**: p = eps_N max(-g, 0) with eps_N = factor x E / h (Pa/m), h the mean edge length
  of the slave facets of the pair.  Force on the DOFs: f_c = -B^T (w eps_N [g<0] g); tangent
  K_c = B^T diag(w eps_N [g<0]) B (exact for the linearised gap).

Rigid analytic obstacles (an option for the sheave): a cylinder (contact from outside), a
torus groove (contact from inside) or a plane, gap from the exact surface.

Friction (:mod:`ropefem.fem.friction`) uses the displacement-jump data each ``ContactRows``
carries (``jump_vals``, ``jump_dofs``: the same trace shape functions and DOFs as the gap row)
to build its tangential rows; the frictionless operator is unchanged.

Modules: this one holds the data (``Surface``, ``ContactRows``, ``ContactOperator``), the pair
search and the row builders; the facet geometry (normals, sags, closest point, quadrature and
trace shape functions) is in :mod:`ropefem.fem.surface`, the rigid obstacles in
:mod:`ropefem.fem.rigid`. Every name is importable from here.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from .assembly import is_curved
from .curved_surface import curved_slave_points, facet_nodes, project_to_quadratic
from .rigid import RigidCylinder, RigidGroove, RigidPlane
from .surface import (
    _mean_edge,
    closest_point_on_triangles,
    edge_sags,
    facet_dof_table,
    outward_normals,
    sag_at,
    trace_shape,
    triangle_rule,
    vertex_normals,
)

__all__ = [
    "Surface",
    "ContactRows",
    "ContactOperator",
    "triangle_rule",
    "trace_shape",
    "facet_dof_table",
    "outward_normals",
    "vertex_normals",
    "edge_sags",
    "sag_at",
    "closest_point_on_triangles",
    "find_pairs",
    "build_pair",
    "build_rigid",
    "assemble_operator",
    "RigidCylinder",
    "RigidGroove",
    "RigidPlane",
]


# --------------------------------------------------------------------------- data


@dataclass
class Surface:
    """A contact surface: boundary facets of one body (a wire's lateral face, a sheave groove)."""

    name: str
    body: int
    facets: np.ndarray
    E_Pa: float
    nu: float
    radius_m: float | None = None  # curvature radius for the Hertz estimate (<0 concave), if known
    kind: str = "wire"  # 'wire' or 'sheave'


@dataclass
class ContactRows:
    """Slave quadrature points of one contact pair (or one surface against a rigid obstacle)."""

    pair: tuple[int, int]  # (slave body, master body); master -1 = rigid obstacle
    names: tuple[str, str]
    B: sp.csr_matrix  # (nrows, ndof) gap operator
    g0: np.ndarray  # (nrows,) initial gap (m), after adjustment
    w: np.ndarray  # (nrows,) quadrature weights (m^2)
    x: np.ndarray  # (nrows, 3) slave point coordinates (m)
    normal: np.ndarray  # (nrows, 3) master normal
    slave_facet: np.ndarray  # (nrows,) mesh facet index of the slave point
    penalty_Pa_per_m: float
    h_m: float
    max_adjusted_overlap_m: float
    surfaces: tuple[Surface, Surface | None] = field(repr=False, default=None)  # type: ignore[assignment]
    # displacement jump u_s(xi_s) - u_m(xi_m) = sum_a jump_vals[r, a] u[jump_dofs[r, a, :]] (3-vector):
    # signed trace shape values (+ slave, - master) and their DOFs (x, y, z). The gap row is
    # B[r] = n . jump; friction (ropefem.fem.friction) builds its tangential rows from the same data.
    jump_vals: np.ndarray | None = field(repr=False, default=None)  # (nrows, nloc_s [+ nloc_m])
    jump_dofs: np.ndarray | None = field(repr=False, default=None)  # (nrows, nloc_s [+ nloc_m], 3)


@dataclass
class ContactOperator:
    """All contact rows stacked: g = B u + g0; pressure p = max(lam - eps g, 0) with the
    multipliers ``lam`` (Pa; zero: plain penalty, p = eps max(-g, 0)).

    With multipliers the operator is the penalty operator of the shifted gap g - lam / eps
    (Powell-Hestenes augmented Lagrangian, e.g. Wriggers 2006 sec. 6.3.3): the same tangent
    B^T diag(w eps) B on the active rows, an extra offset force B^T (w lam); a point is active
    where lam - eps g > 0. :mod:`ropefem.fem.augmented` updates ``lam`` (Uzawa)."""

    B: sp.csr_matrix
    g0: np.ndarray
    w: np.ndarray
    eps: np.ndarray
    row_pair: np.ndarray  # (nrows,) index into ``pairs``
    pairs: list[ContactRows]
    BT: sp.csr_matrix | None = None
    lam: np.ndarray | None = None  # (nrows,) Pa

    def __post_init__(self) -> None:
        if self.BT is None:
            self.BT = self.B.T.tocsr()

    @property
    def nrows(self) -> int:
        return int(self.g0.size)

    @property
    def g0_shifted(self) -> np.ndarray:
        """The initial gap less lam / eps (m): the gap the penalty acts on."""
        return self.g0 if self.lam is None else self.g0 - self.lam / self.eps

    def gap(self, u: np.ndarray) -> np.ndarray:
        """The true gap (m) at the slave points (negative: penetration)."""
        return self.g0 + self.B @ u

    def shifted_gap(self, u: np.ndarray) -> np.ndarray:
        """g - lam / eps (m): negative exactly where the point is active."""
        return self.g0_shifted + self.B @ u

    def with_penalty_scale(self, factor: float) -> ContactOperator:
        """The same rows with every penalty times ``factor`` (shares B and B^T: no new transpose)."""
        out = copy.copy(self)
        out.eps = self.eps * float(factor)
        return out

    def with_multipliers(self, lam: np.ndarray | None) -> ContactOperator:
        """The same rows (sharing B and B^T) with the multipliers ``lam`` (Pa)."""
        out = copy.copy(self)
        out.lam = None if lam is None else np.asarray(lam, dtype=float)
        return out

    def pressure(self, u: np.ndarray) -> np.ndarray:
        """Contact pressure (Pa) at the slave quadrature points."""
        return self.eps * np.maximum(-self.shifted_gap(u), 0.0)

    def stiffness(self, active: np.ndarray) -> sp.csr_matrix:
        """K_c = B_A^T diag(w eps) B_A over the active rows only (N/m): its pattern is that of the
        active contact points, not of every candidate."""
        idx = np.flatnonzero(active)
        BA = self.B[idx]
        return (BA.T @ sp.diags(self.w[idx] * self.eps[idx]) @ BA).tocsr()

    def offset_force(self, active: np.ndarray) -> np.ndarray:
        """-B^T (w eps active (g0 - lam / eps)): the load vector (N) of the initial (shifted) gaps
        on the active set."""
        return -(self.BT @ (self.w * self.eps * active * self.g0_shifted))

    def force(self, u: np.ndarray) -> np.ndarray:
        """Contact force on the DOFs (N): f_c = B^T (w p), the pressure pushing the gap open."""
        return self.BT @ (self.w * self.pressure(u))


# --------------------------------------------------------------------------- pair search


def find_pairs(mesh, surfaces: Sequence[Surface], search_m: float) -> list[tuple[int, int]]:
    """Surface pairs (slave, master) that come within ``search_m`` of each other (KD-tree over the
    vertices of all surfaces). Indices into ``surfaces``; the master/slave rule: the sheave is the
    master, otherwise the higher body id is the slave."""
    pts, owner = [], []
    for k, s in enumerate(surfaces):
        v = np.unique(mesh.facets[:, s.facets])
        pts.append(mesh.p[:, v].T)
        owner.append(np.full(v.size, k))
    P = np.concatenate(pts)
    own = np.concatenate(owner)
    tree = cKDTree(P)
    pp = tree.query_pairs(search_m, output_type="ndarray")
    a, b = own[pp[:, 0]], own[pp[:, 1]]
    sb = np.array([s.body for s in surfaces])
    keep = sb[a] != sb[b]
    if not keep.any():
        return []
    uniq = np.unique(np.sort(np.stack([a[keep], b[keep]], axis=1), axis=1), axis=0)
    out = []
    for i, j in uniq:
        si, sj = surfaces[i], surfaces[j]
        if si.kind == "sheave":
            out.append((int(j), int(i)))
        elif sj.kind == "sheave":
            out.append((int(i), int(j)))
        elif si.body > sj.body:
            out.append((int(i), int(j)))
        else:
            out.append((int(j), int(i)))
    return sorted(out)


# --------------------------------------------------------------------------- contact rows


def _curved_slave_points(mesh, s: Surface, order: int, qorder: int):
    """Slave points, weights and flat normals on the true (quadratic) surface of a MeshTet2: no
    sag correction is needed there."""
    lamq, wq = triangle_rule(qorder)
    n_s, _ = outward_normals(mesh, s.facets)
    X, w, _ = curved_slave_points(facet_nodes(mesh, s.facets), lamq, wq, n_s)
    return X, w, n_s, np.zeros(w.shape), trace_shape(lamq, order), lamq


def _slave_points(mesh, basis, s: Surface, order: int, qorder: int, curvature: bool, vn: np.ndarray):
    if is_curved(mesh):
        return _curved_slave_points(mesh, s, order, qorder)
    lamq, wq = triangle_rule(qorder)
    n_s, A_s = outward_normals(mesh, s.facets)
    P = mesh.p.T
    tri = mesh.facets[:, s.facets].T
    X = np.einsum("qk,fkd->fqd", lamq, P[tri])  # (nf, nq, 3)
    w = A_s[:, None] * wq[None, :]
    sag = np.zeros((len(s.facets), lamq.shape[0]))
    if curvature:
        es = edge_sags(mesh, s.facets, vn)
        for q in range(lamq.shape[0]):
            sag[:, q] = sag_at(np.repeat(lamq[q : q + 1], len(s.facets), axis=0), es)
    N = trace_shape(lamq, order)  # (nq, nloc)
    return X, w, n_s, sag, N, lamq


def build_pair(
    mesh,
    basis,
    slave: Surface,
    master: Surface,
    *,
    search_m: float,
    penalty_factor: float,
    order: int,
    qorder: int = 4,
    curvature: bool = True,
    k_candidates: int = 8,
    vn: np.ndarray | None = None,
    names: tuple[str, str] | None = None,
) -> ContactRows | None:
    """Gap operator rows of slave surface ``slave`` against master surface ``master``."""
    if vn is None:
        allf = np.concatenate([slave.facets, master.facets])
        nrm, ar = outward_normals(mesh, allf)
        vn = vertex_normals(mesh, allf, nrm)
    X, w, n_s, sag_s, N, lamq = _slave_points(mesh, basis, slave, order, qorder, curvature, vn)
    nf, nq = w.shape
    Xq = X.reshape(-1, 3)
    P = mesh.p.T
    mtri = mesh.facets[:, master.facets].T
    mA, mB, mC = P[mtri[:, 0]], P[mtri[:, 1]], P[mtri[:, 2]]
    cen = (mA + mB + mC) / 3.0
    rad = np.max(np.stack([np.linalg.norm(v - cen, axis=1) for v in (mA, mB, mC)]), axis=0)
    tree = cKDTree(cen)
    k = int(min(k_candidates, len(master.facets)))
    dist, cand = tree.query(Xq, k=k, distance_upper_bound=search_m + float(rad.max()))
    if k == 1:
        dist, cand = dist[:, None], cand[:, None]
    near = np.isfinite(dist[:, 0])
    if not near.any():
        return None
    idx = np.nonzero(near)[0]
    cand = cand[idx]
    valid = cand < len(master.facets)
    cc = np.where(valid, cand, 0)
    pr = np.repeat(Xq[idx], k, axis=0)
    lam = closest_point_on_triangles(pr, mA[cc.ravel()], mB[cc.ravel()], mC[cc.ravel()])
    Y = lam[:, :1] * mA[cc.ravel()] + lam[:, 1:2] * mB[cc.ravel()] + lam[:, 2:] * mC[cc.ravel()]
    d = np.linalg.norm(pr - Y, axis=1).reshape(-1, k)
    d[~valid] = np.inf
    best = np.argmin(d, axis=1)
    rows_k = np.arange(idx.size) * k + best
    mf = cc[np.arange(idx.size), best]  # master facet (local index)
    lam_m, Ym, dmin = lam[rows_k], Y[rows_k], d[np.arange(idx.size), best]
    n_m, _ = outward_normals(mesh, master.facets[mf])
    fs = idx // nq  # slave facet (local index)
    qs = idx % nq
    facing = np.einsum("ij,ij->i", n_m, n_s[fs]) < -0.5
    curved = is_curved(mesh)
    if curved:  # the closest point and normal of the quadratic master surface
        lam_m, Ym, n_m, _ = project_to_quadratic(Xq[idx], facet_nodes(mesh, master.facets[mf]), n_m)
        dmin = np.linalg.norm(Xq[idx] - Ym, axis=1)
    g = np.einsum("ij,ij->i", n_m, Xq[idx] - Ym)
    if curvature and not curved:
        es_m = edge_sags(mesh, master.facets[mf], vn)
        g = g - sag_s[fs, qs] - sag_at(lam_m, es_m)
    keep = facing & (dmin < search_m + 1e-3 * search_m) & (g < search_m)
    if not keep.any():
        return None
    fs, qs, mf, lam_m, n_m, g = fs[keep], qs[keep], mf[keep], lam_m[keep], n_m[keep], g[keep]
    nr = fs.size
    adj = float(max(0.0, -g.min()))
    g0 = np.maximum(g, 0.0)
    # gap operator rows: + N_a(lam_s) n at slave DOFs, - N_b(lam_m) n at master DOFs
    sd = facet_dof_table(basis, slave.facets[fs])  # (nr, nloc, 3)
    md = facet_dof_table(basis, master.facets[mf])
    Ns = N[qs]  # (nr, nloc)
    Nm = trace_shape(lam_m, order)
    vals = np.concatenate(
        [(Ns[:, :, None] * n_m[:, None, :]).reshape(nr, -1), (-Nm[:, :, None] * n_m[:, None, :]).reshape(nr, -1)],
        axis=1,
    )
    cols = np.concatenate([sd.reshape(nr, -1), md.reshape(nr, -1)], axis=1)
    rows = np.repeat(np.arange(nr), cols.shape[1])
    B = sp.csr_matrix((vals.ravel(), (rows, cols.ravel())), shape=(nr, basis.N))
    h = _mean_edge(mesh, slave.facets)
    E = min(slave.E_Pa, master.E_Pa)
    return ContactRows(
        pair=(slave.body, master.body),
        names=names or (slave.name, master.name),
        B=B,
        g0=g0,
        w=w[fs, qs],
        x=X[fs, qs],
        normal=n_m,
        slave_facet=slave.facets[fs],
        penalty_Pa_per_m=penalty_factor * E / h,
        h_m=h,
        max_adjusted_overlap_m=adj,
        surfaces=(slave, master),
        jump_vals=np.concatenate([Ns, -Nm], axis=1),
        jump_dofs=np.concatenate([sd, md], axis=1),
    )


# --------------------------------------------------------------------------- rigid obstacles


def build_rigid(
    mesh,
    basis,
    slave: Surface,
    obstacle: Any,
    *,
    search_m: float,
    penalty_factor: float,
    order: int,
    qorder: int = 4,
    curvature: bool = True,
    vn: np.ndarray | None = None,
    name: str = "rigid",
) -> ContactRows | None:
    """Rows of ``slave`` against a rigid analytic obstacle (``gap_normal(x) -> (g, n)``)."""
    if vn is None:
        nrm, ar = outward_normals(mesh, slave.facets)
        vn = vertex_normals(mesh, slave.facets, nrm)
    X, w, n_s, sag_s, N, lamq = _slave_points(mesh, basis, slave, order, qorder, curvature, vn)
    nf, nq = w.shape
    Xq = X.reshape(-1, 3)
    g, n = obstacle.gap_normal(Xq)
    g = g - sag_s.ravel()  # zero on a curved mesh: the points lie on the true surface
    fs = np.repeat(np.arange(nf), nq)
    keep = (g < search_m) & (np.einsum("ij,ij->i", n, n_s[fs]) < -0.5)
    if not keep.any():
        return None
    idx = np.nonzero(keep)[0]
    fs, qs = idx // nq, idx % nq
    n, g = n[idx], g[idx]
    nr = idx.size
    adj = float(max(0.0, -g.min()))
    sd = facet_dof_table(basis, slave.facets[fs])
    vals = (N[qs][:, :, None] * n[:, None, :]).reshape(nr, -1)
    cols = sd.reshape(nr, -1)
    B = sp.csr_matrix((vals.ravel(), (np.repeat(np.arange(nr), cols.shape[1]), cols.ravel())), shape=(nr, basis.N))
    h = _mean_edge(mesh, slave.facets)
    return ContactRows(
        pair=(slave.body, -1),
        names=(slave.name, name),
        B=B,
        g0=np.maximum(g, 0.0),
        w=w[fs, qs],
        x=X[fs, qs],
        normal=n,
        slave_facet=slave.facets[fs],
        penalty_Pa_per_m=penalty_factor * slave.E_Pa / h,
        h_m=h,
        max_adjusted_overlap_m=adj,
        surfaces=(slave, None),
        jump_vals=np.ascontiguousarray(N[qs]),
        jump_dofs=sd,
    )


def assemble_operator(rows: Sequence[ContactRows], ndof: int) -> ContactOperator:
    rows = [r for r in rows if r is not None]
    if not rows:
        return ContactOperator(
            B=sp.csr_matrix((0, ndof)),
            g0=np.zeros(0),
            w=np.zeros(0),
            eps=np.zeros(0),
            row_pair=np.zeros(0, dtype=np.int64),
            pairs=[],
        )
    return ContactOperator(
        B=sp.vstack([r.B for r in rows]).tocsr(),
        g0=np.concatenate([r.g0 for r in rows]),
        w=np.concatenate([r.w for r in rows]),
        eps=np.concatenate([np.full(r.g0.size, r.penalty_Pa_per_m) for r in rows]),
        row_pair=np.concatenate([np.full(r.g0.size, k) for k, r in enumerate(rows)]),
        pairs=list(rows),
    )
