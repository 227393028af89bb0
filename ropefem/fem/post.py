"""Post-processing of elastic displacement fields: stresses, invariants, per-body nodal fields,
per-wire section forces and stress maxima.

All functions take plain arrays and skfem bases (``ElementVector(ElementTetP1|P2)`` on an affine
``MeshTet``, interleaved DOFs ``3*k + c``, see ``ropefem.fem.assembly``). Units: m, N, Pa.

Stress at quadrature points: sigma = lam tr(eps) I + 2 mu eps, eps = sym(grad u) (Hooke's law).
Arrays of quadrature-point values have shape ``(nelems, nq, ...)`` in ``basis.tind`` order at the
points of ``quadrature(basis, intorder)`` (default order 2: exact for the mass-weighted integrals
of the linear P2 stress used below).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from skfem.quadrature import get_quadrature

from ropefem.fem.assembly import (
    _affine,
    _check_basis,
    _elem_arrays,
    _tind,
    curved_geometry,
    is_curved,
    lame,
    ref_shape,
    scalar_dofs,
)

__all__ = [
    "Quadrature",
    "quadrature",
    "displacement_gradient",
    "stresses",
    "von_mises",
    "principal",
    "NodalField",
    "nodal_projection_per_body",
    "axial_force",
    "section_force",
    "vertex_stresses",
    "max_location",
    "wire_results",
    "vertex_displacement",
]

_CHUNK = 20000


@dataclass
class Quadrature:
    """Quadrature of a basis' elements: reference points X (3, nq), global points x (ne, nq, 3),
    volume weights dV (ne, nq) in m^3 (sum = element volume), barycentric lambda (nq, 4)."""

    X: np.ndarray
    x: np.ndarray
    dV: np.ndarray
    bary: np.ndarray


def quadrature(basis, intorder: int = 2) -> Quadrature:
    """Quadrature points and volume weights of order ``intorder`` on every basis element (on a
    curved ``MeshTet2`` from the isoparametric P2 map: the volume the FE integrates)."""
    _check_basis(basis, curved_ok=True)
    tind = _tind(basis)
    X, W = get_quadrature(basis.mesh.refdom, intorder)
    bary = np.vstack([1.0 - X.sum(0), X]).T  # (nq, 4): P1 hat functions in mesh.t vertex order
    if is_curved(basis.mesh):
        x = np.empty((tind.size, X.shape[1], 3))
        dV = np.empty((tind.size, X.shape[1]))
        for sl, _, det, xq in curved_geometry(basis, X):
            x[sl], dV[sl] = xq, np.abs(det) * W[None, :]
        return Quadrature(X, x, dV, bary)
    _, detJ = _affine(basis.mesh, tind)
    pts = basis.mesh.p[:, basis.mesh.t[:, tind]]  # (3, 4, ne)
    x = np.einsum("qv,cve->eqc", bary, pts)
    return Quadrature(X, x, detJ[:, None] * W[None, :], bary)


def displacement_gradient(basis, u: np.ndarray, X: np.ndarray) -> np.ndarray:
    """grad u (ne, nq, 3, 3), [i, j] = d u_i / d x_j, at reference points X (3, nq)."""
    _check_basis(basis, curved_ok=True)
    u = np.asarray(u, dtype=float)
    if u.shape != (basis.N,):
        raise ValueError(f"displacement must have shape ({basis.N},), got {u.shape}")
    _, dphi = ref_shape(basis, X)
    T = scalar_dofs(basis).T  # (ne, nb)
    tind = _tind(basis)
    U = u.reshape(-1, 3)
    out = np.empty((tind.shape[0], X.shape[1], 3, 3))
    if is_curved(basis.mesh):
        for sl, invJ, _, _ in curved_geometry(basis, X):
            G = np.einsum("qak,eqkj->eqaj", dphi, invJ, optimize=True)
            out[sl] = np.einsum("eai,eqaj->eqij", U[T[sl]], G, optimize=True)
        return out
    for s in range(0, tind.shape[0], _CHUNK):
        sl = slice(s, min(s + _CHUNK, tind.shape[0]))
        invJ, _ = _affine(basis.mesh, tind[sl])
        G = np.einsum("qak,ekj->eqaj", dphi, invJ, optimize=True)
        out[sl] = np.einsum("eai,eqaj->eqij", U[T[sl]], G, optimize=True)
    return out


def stresses(basis, u: np.ndarray, E_elem: Any, nu_elem: Any, intorder: int = 2) -> np.ndarray:
    """Cauchy stress (ne, nq, 3, 3) in Pa at the points of ``quadrature(basis, intorder)``.

    E_elem (Pa), nu_elem: scalars or one value per basis element.
    """

    X, _ = get_quadrature(basis.mesh.refdom, intorder)
    H = displacement_gradient(basis, u, X)
    ne = H.shape[0]
    lam, mu = lame(_elem_arrays(E_elem, ne, "E_elem"), _elem_arrays(nu_elem, ne, "nu_elem"))
    eps = 0.5 * (H + H.swapaxes(-1, -2))
    tr = np.trace(eps, axis1=-2, axis2=-1)
    sig = 2.0 * mu[:, None, None, None] * eps
    sig += (lam[:, None] * tr)[..., None, None] * np.eye(3)
    return sig


def von_mises(sigma: np.ndarray) -> np.ndarray:
    """von Mises equivalent stress sqrt(3/2 s:s), s = deviator, of (..., 3, 3) tensors (Pa)."""
    s = np.asarray(sigma, dtype=float)
    d = s - np.trace(s, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) / 3.0
    return np.sqrt(1.5 * np.einsum("...ij,...ij->...", d, d))


def principal(sigma: np.ndarray) -> np.ndarray:
    """Principal stresses (..., 3), descending (sigma_1 >= sigma_2 >= sigma_3), of symmetric tensors."""
    s = np.asarray(sigma, dtype=float)
    return np.linalg.eigvalsh(0.5 * (s + s.swapaxes(-1, -2)))[..., ::-1]


def vertex_displacement(basis, u: np.ndarray) -> np.ndarray:
    """Displacement (nverts, 3) at mesh vertices (the vertex DOFs of P1/P2, m)."""
    nd = np.asarray(basis.nodal_dofs)
    return np.asarray(u)[nd[:3]].T


@dataclass
class NodalField:
    """Vertex values with vertices duplicated per body (no smoothing across bodies).

    points (nn, 3) m; cells (ne, 4) indices into points (element order of the basis);
    vertex (nn,) original mesh vertex of each point; body (nn,) body id; values (nn, ...)."""

    points: np.ndarray
    cells: np.ndarray
    vertex: np.ndarray
    body: np.ndarray
    values: np.ndarray


def body_nodes(mesh, tind: np.ndarray, body_elem: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-body duplicated vertices: (cells (ne,4), vertex (nn,), body (nn,))."""
    t = mesh.t[:, tind]  # (4, ne)
    nv = mesh.p.shape[1]
    body_elem = np.asarray(body_elem, dtype=np.int64)
    key = body_elem[None, :] * nv + t
    uk, inv = np.unique(key.ravel(), return_inverse=True)
    return inv.reshape(4, -1).T, uk % nv, uk // nv


def nodal_projection_per_body(basis, values: np.ndarray, body_elem: np.ndarray, intorder: int = 2) -> NodalField:
    """Lumped L2 projection of quadrature-point values onto P1 vertex fields, body by body.

    values: (ne, nq, ...) at ``quadrature(basis, intorder)``; body_elem: (ne,) body id per
    element. Nodal value at vertex a of body b = sum_e int phi_a v dV / sum_e int phi_a dV over the
    elements of body b only (row-sum lumped mass); vertices shared by two bodies (e.g. a contact
    patch meshed conformingly) get one value per body, so jumps between wires survive.
    Exact for fields that are constant on each body.
    """
    q = quadrature(basis, intorder)
    v = np.asarray(values, dtype=float)
    if v.shape[:2] != q.dV.shape:
        raise ValueError(f"values must have shape {q.dV.shape} + (...), got {v.shape}")
    tail = v.shape[2:]
    cells, vert, body = body_nodes(basis.mesh, _tind(basis), body_elem)
    w = q.dV[:, :, None] * q.bary[None, :, :]  # (ne, nq, 4)
    num = np.einsum("eqa,eq...->ea...", w, v).reshape(cells.size, -1)
    den = w.sum(1).ravel()
    idx = cells.ravel()
    nn = vert.shape[0]
    m = np.bincount(idx, weights=den, minlength=nn)
    out = np.stack([np.bincount(idx, weights=num[:, k], minlength=nn) for k in range(num.shape[1])], -1) / m[:, None]
    return NodalField(basis.mesh.p[:, vert].T, cells, vert, body, out.reshape((nn,) + tail))


def _station(
    x: np.ndarray, axis: Sequence[float] | np.ndarray, origin: Sequence[float] | np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    n = np.asarray(axis, dtype=float)
    n = n / np.linalg.norm(n)
    return (x - np.asarray(origin, dtype=float)) @ n, n


def axial_force(
    q: Quadrature,
    sigma: np.ndarray,
    axis: Sequence[float] | np.ndarray,
    origin: Sequence[float] | np.ndarray,
    station_m: float,
    half_width_m: float,
    elements: np.ndarray | None = None,
) -> float:
    """Section force (N) along ``axis`` through the plane s = station_m normal to ``axis``.

    F(s) = int_A(s) n.sigma.n dA. Evaluated as the window average
    F ~= int w(s) n.sigma.n dV = int w(s) F(s) ds with the hat window
    w(s) = max(0, 1 - |s - s0| / h) / h (h = ``half_width_m``, int w ds = 1): for a prismatic bar
    or a wire whose section force is constant along the window this is the section force, and
    the smooth window avoids the element-cutting error of a sharp slab. s = (x - origin).axis.
    ``elements``: boolean mask or indices of the elements (one wire) to integrate over.
    """
    s, n = _station(q.x, axis, origin)
    w = np.maximum(0.0, 1.0 - np.abs(s - station_m) / half_width_m) / half_width_m
    snn = np.einsum("i,eqij,j->eq", n, sigma, n)
    integrand = w * snn * q.dV
    if elements is not None:
        integrand = integrand[elements]
    return float(integrand.sum())


def vertex_stresses(basis, u: np.ndarray, E_elem: Any, nu_elem: Any) -> np.ndarray:
    """Cauchy stress (ne, 4, 3, 3) at the 4 vertices of every element, Pa (element-wise limit:
    linear inside an element for P2, constant for P1)."""
    Xv = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])  # mesh.t vertex order
    H = displacement_gradient(basis, u, Xv)
    ne = H.shape[0]
    lam, mu = lame(_elem_arrays(E_elem, ne, "E_elem"), _elem_arrays(nu_elem, ne, "nu_elem"))
    eps = 0.5 * (H + H.swapaxes(-1, -2))
    tr = np.trace(eps, axis1=-2, axis2=-1)
    return 2.0 * mu[:, None, None, None] * eps + (lam[:, None] * tr)[..., None, None] * np.eye(3)


def section_force(
    basis,
    sigma_v: np.ndarray,
    axis: Sequence[float],
    origin: Sequence[float],
    station_m: float,
    elements: np.ndarray | None = None,
) -> tuple[float, float]:
    """Exact section force (N) and cut area (m^2) of the plane s = station_m normal to ``axis``.

    F = int_{plane cut} n.sigma.n dA over the elements (mask or indices) cut by the plane, with
    sigma_v the element-vertex stresses (``vertex_stresses``): the plane cuts a tet in a triangle
    or a quadrilateral (split in two triangles); n.sigma.n is linear there (P2) so each triangle
    contributes area x mean of its corner values - exact for P1 and P2 fields.
    """
    mesh = basis.mesh
    tind = _tind(basis)
    n = np.asarray(axis, dtype=float)
    n = n / np.linalg.norm(n)
    sel = np.arange(tind.shape[0]) if elements is None else np.asarray(elements)
    if sel.dtype == bool:
        sel = np.nonzero(sel)[0]
    t = mesh.t[:, tind[sel]].T  # (m, 4)
    d = (mesh.p.T - np.asarray(origin, dtype=float)) @ n - station_m
    dv = d[t]
    pos = dv > 0
    npos = pos.sum(1)
    cut = (npos > 0) & (npos < 4)
    if not cut.any():
        return 0.0, 0.0
    t, dv, pos, npos, sel = t[cut], dv[cut], pos[cut], npos[cut], sel[cut]
    snn = np.einsum("i,evij,j->ev", n, sigma_v[sel], n)  # (m, 4)
    X = mesh.p.T[t]  # (m, 4, 3)
    # order the vertices: the lone vertex first (npos 1 or 3), or the two positive ones first (npos 2)
    key = np.where((npos == 3)[:, None], ~pos, pos)
    order = np.argsort(~key, axis=1, kind="stable")
    r = np.arange(t.shape[0])[:, None]
    dv, snn, X = dv[r, order], snn[r, order], X[r, order]

    def edge(i, j, rows):
        w = dv[rows, i] / (dv[rows, i] - dv[rows, j])
        return (X[rows, i] + w[:, None] * (X[rows, j] - X[rows, i]), snn[rows, i] + w * (snn[rows, j] - snn[rows, i]))

    def tri(p0, p1, p2):
        (a, fa), (b, fb), (c, fc) = p0, p1, p2
        A = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
        return A, A * (fa + fb + fc) / 3.0

    F = area = 0.0
    r1 = np.nonzero(npos != 2)[0]  # triangle: lone vertex 0 with 1, 2, 3
    if r1.size:
        A, I = tri(edge(0, 1, r1), edge(0, 2, r1), edge(0, 3, r1))
        F, area = F + I.sum(), area + A.sum()
    r2 = np.nonzero(npos == 2)[0]  # quadrilateral (0-2, 0-3, 1-3, 1-2), vertices 0, 1 positive
    if r2.size:
        q = [edge(0, 2, r2), edge(0, 3, r2), edge(1, 3, r2), edge(1, 2, r2)]
        A1, I1 = tri(q[0], q[1], q[2])
        A2, I2 = tri(q[0], q[2], q[3])
        F, area = F + I1.sum() + I2.sum(), area + A1.sum() + A2.sum()
    return float(F), float(area)


def max_location(values: np.ndarray, x: np.ndarray, keep: np.ndarray | None = None) -> tuple[float, np.ndarray]:
    """Maximum of quadrature-point ``values`` (ne, nq) and its location x (ne, nq, 3) over ``keep``."""
    v = np.where(keep, values, -np.inf) if keep is not None else values
    i = int(np.argmax(v))
    e, k = np.unravel_index(i, v.shape)
    if not np.isfinite(v[e, k]):
        return float("nan"), np.full(3, np.nan)
    return float(v[e, k]), x[e, k].copy()


def wire_results(
    basis,
    u: np.ndarray,
    body_elem: np.ndarray,
    E_elem: Any,
    nu_elem: Any,
    axis: Sequence[float],
    origin: Sequence[float],
    *,
    station_m: float | None = None,
    half_width_m: float | None = None,
    end_band_m: float = 0.0,
    bodies: Sequence[int] | None = None,
    sigma: np.ndarray | None = None,
    intorder: int = 2,
    method: str = "section",
) -> list[dict]:
    """Per body: axial section force, max von Mises and max principal stress with locations.

    axis/origin: strand axis (unit vector) and a point on it (e.g. the centre of end0); s is the
    axial coordinate. station_m: where the section force is taken (default the mid-length of the
    body's s-range). method: ``"section"`` (exact plane cut, ``section_force``) or ``"window"``
    (hat-window average, ``axial_force``, half-width ``half_width_m``, default 1/10 of the s-range).
    end_band_m: stress maxima ignore quadrature points within this distance of either end of
    the body's s-range (Saint-Venant end effects of clamps and load introduction).
    Returns ``[{"id", "axial_force_N", "max_von_mises_Pa", "max_von_mises_location_m",
    "max_principal_Pa", "max_principal_location_m", "location_m"}]`` (location_m = von Mises).
    """
    if method not in ("section", "window"):
        raise ValueError(f"method={method!r}: choose 'section' or 'window'")
    q = quadrature(basis, intorder)
    sig = stresses(basis, u, E_elem, nu_elem, intorder) if sigma is None else sigma
    sig_v = vertex_stresses(basis, u, E_elem, nu_elem) if method == "section" else None
    vm = von_mises(sig)
    p1 = principal(sig)[..., 0]
    s, _ = _station(q.x, axis, origin)
    body_elem = np.asarray(body_elem)
    ids = np.unique(body_elem) if bodies is None else np.asarray(bodies)
    out = []
    for b in ids:  # loop over bodies (<= 38), vectorised inside
        emask = body_elem == b
        if not emask.any():
            raise ValueError(f"body {b} has no elements")
        sb = s[emask]
        lo, hi = float(sb.min()), float(sb.max())
        st = 0.5 * (lo + hi) if station_m is None else float(station_m)
        hw = 0.1 * (hi - lo) if half_width_m is None else float(half_width_m)
        if method == "section":
            assert sig_v is not None  # method == 'section'
            F, _ = section_force(basis, sig_v, axis, origin, st, emask)
        else:
            F = axial_force(q, sig, axis, origin, st, hw, emask)
        keep = emask[:, None] & (s >= lo + end_band_m) & (s <= hi - end_band_m)
        vmax, vloc = max_location(vm, q.x, keep)
        pmax, ploc = max_location(p1, q.x, keep)
        out.append(
            {
                "id": int(b),
                "axial_force_N": F,
                "max_von_mises_Pa": vmax,
                "max_von_mises_location_m": vloc.tolist(),
                "location_m": vloc.tolist(),
                "max_principal_Pa": pmax,
                "max_principal_location_m": ploc.tolist(),
                "station_m": st,
                "window_half_width_m": hw,
            }
        )
    return out
