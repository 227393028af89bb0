"""Coulomb friction for the Gauss-point-to-surface penalty contact (regularised stick-slip).

Formulation (small strain, small sliding; the closest-point projection, the master normal n and
its tangent plane are frozen on the reference configuration exactly like the normal gap of
:mod:`ropefem.fem.contact`):

* **Tangential gap** (relative slip of the slave point over the master surface) in the tangent
  plane of the master facet, two directions t1, t2 (orthonormal, t1 x t2 = n):
  g_t = [t1 . (u_s - u_m), t2 . (u_s - u_m)], from the same trace shape functions and DOFs as the
  normal row (``ContactRows.jump_vals / jump_dofs``): g_t = T u.
* **Regularised Coulomb law with a return map** (elastoplastic analogy; Wriggers, *Computational
  Contact Mechanics*, 2nd ed. 2006, sec. 5.2 and 6.3; Simo & Laursen, Computers & Structures 42,
  1992, 97-116; Laursen, *Computational Contact and Impact Mechanics*, 2002, ch. 5): with the slip
  history g_p of the last converged load increment and the tangential penalty eps_T (Pa/m),
  trial traction t* = -eps_T (g_t - g_p); Coulomb cone f = |t*| - mu p_N.
  Stick (f <= 0): t = t*.  Slip (f > 0): t = mu p_N t*/|t*| and g_p <- g_t + t / eps_T.
  Open (p_N = 0): t = 0 and g_p <- g_t (no memory across separation).
  t is the traction on the slave point in the (t1, t2) basis; force on the DOFs T^T (w t).
* **Consistent tangent** of the contact forces F = G^T W [p_N, t1, t2] with G = [B; T1; T2]:
  K_c = G^T C G, per point C = -w d(p_N, t)/d(g_N, g_t):
  stick  d t/d g_t = -eps_T I,
  slip   d t/d g_t = -(mu p_N eps_T / |t*|) (I - s s^T),  d t/d g_N = -mu eps_N s  (s = t*/|t*|),
  normal d p_N/d g_N = -eps_N on the active points.  The slip branch is UNSYMMETRIC (the d t/d g_N
  coupling), so the frictional driver uses a direct sparse LU (SuperLU, which handles
  unsymmetric matrices) for every Newton step - never CG/AMG.
* **Path dependence**: the load is applied in increments (``load_path``); the slip history is
  updated only at converged increments (backward-Euler return map).

Everything is vectorised over the contact points (no Python loops over points).  The driver
:func:`ropefem.fem.frictional.solve_frictional` reuses :class:`ropefem.fem.controls.Controls` (supports, force- or
displacement-controlled modes) and returns a result with the fields of
:class:`ropefem.fem.newton.NewtonResult` plus the friction state.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .contact import ContactOperator, ContactRows

__all__ = [
    "OPEN",
    "STICK",
    "SLIP",
    "tangent_basis",
    "direction_rows",
    "FrictionOperator",
    "build_friction",
    "mu_per_row",
    "return_map",
    "touchdown",
    "friction_jacobian",
    "contact_tangent",
]

OPEN, STICK, SLIP = 0, 1, 2


# --------------------------------------------------------------------------- geometry


def tangent_basis(n: np.ndarray, ref: np.ndarray | Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal tangent directions (t1, t2), each (nr, 3), of unit normals n (nr, 3), with
    t1 x t2 = n.  t1 is the projection of ``ref`` (e.g. the strand axis) on the tangent plane
    where that is well defined (|ref x n| > 0.1), else of the coordinate axis least aligned
    with n.  The Coulomb law is isotropic, so the choice only fixes how tractions are reported."""
    n = np.asarray(n, float)
    n = n / np.linalg.norm(n, axis=1)[:, None]
    a = np.zeros_like(n)
    a[np.arange(n.shape[0]), np.argmin(np.abs(n), axis=1)] = 1.0
    if ref is not None:
        r = np.broadcast_to(np.asarray(ref, float) / np.linalg.norm(ref), n.shape)
        ok = np.linalg.norm(np.cross(r, n), axis=1) > 0.1
        a[ok] = r[ok]
    t1 = a - np.einsum("ij,ij->i", a, n)[:, None] * n
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    return t1, np.cross(n, t1)


def direction_rows(rows: ContactRows, d: np.ndarray, ndof: int) -> sp.csr_matrix:
    """Rows (nr, ndof) of d . (u_s - u_m) at the contact points of ``rows`` (d (nr, 3) unit)."""
    if rows.jump_vals is None or rows.jump_dofs is None:
        raise ValueError(f"contact rows {rows.names} carry no displacement-jump data (built by an old contact.py?)")
    nr, nl = rows.jump_vals.shape
    vals = (rows.jump_vals[:, :, None] * d[:, None, :]).reshape(nr, -1)
    cols = rows.jump_dofs.reshape(nr, -1)
    return sp.csr_matrix((vals.ravel(), (np.repeat(np.arange(nr), nl * 3), cols.ravel())), shape=(nr, ndof))


def mu_per_row(op: ContactOperator, mu_wire_wire: float, mu_wire_sheave: float) -> np.ndarray:
    """Friction coefficient per contact row: ``mu_wire_sheave`` where the master is the sheave
    (deformable groove, rigid groove or any rigid obstacle), else ``mu_wire_wire``."""
    mu_pair = np.array(
        [
            mu_wire_sheave
            if (r.pair[1] < 0 or (r.surfaces and r.surfaces[1] is not None and r.surfaces[1].kind == "sheave"))
            else mu_wire_wire
            for r in op.pairs
        ],
        dtype=float,
    )
    return mu_pair[op.row_pair] if op.nrows else np.zeros(0)


@dataclass
class FrictionOperator:
    """Tangential rows of all contact points, stacked like the ContactOperator rows.

    G = [B; T1; T2] (3 nrows, ndof); ``t1``, ``t2`` (nrows, 3) the tangent directions; ``mu``
    (nrows,); ``eps_t`` (nrows,) tangential penalty (Pa/m)."""

    G: sp.csr_matrix
    t1: np.ndarray
    t2: np.ndarray
    mu: np.ndarray
    eps_t: np.ndarray
    GT: sp.csr_matrix | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self.GT = self.G.T.tocsr()

    @property
    def nrows(self) -> int:
        return int(self.mu.size)

    def tangential_gap(self, u: np.ndarray) -> np.ndarray:
        """(nrows, 2) relative tangential displacement g_t (m) in the (t1, t2) basis."""
        n = self.nrows
        return (self.G[n:] @ u).reshape(2, n).T


def build_friction(
    op: ContactOperator,
    mu: np.ndarray | float,
    *,
    tangential_penalty_factor: float = 1.0,
    ref: Sequence[float] | np.ndarray | None = None,
) -> FrictionOperator:
    """Tangential operator for every row of ``op``.  eps_T = ``tangential_penalty_factor`` x eps_N
    of the pair (eps_N = penalty_factor E / h, so eps_T scales with E / h too)."""
    ndof = op.B.shape[1]
    T1, T2, t1s, t2s = [], [], [], []
    for r in op.pairs:
        t1, t2 = tangent_basis(r.normal, ref)
        T1.append(direction_rows(r, t1, ndof))
        T2.append(direction_rows(r, t2, ndof))
        t1s.append(t1)
        t2s.append(t2)
    if not op.pairs:
        z = np.zeros((0, 3))
        return FrictionOperator(G=sp.csr_matrix((0, ndof)), t1=z, t2=z, mu=np.zeros(0), eps_t=np.zeros(0))
    G = sp.vstack([op.B] + T1 + T2).tocsr()
    mu_r = np.broadcast_to(np.asarray(mu, float), (op.nrows,)).copy()
    return FrictionOperator(
        G=G, t1=np.concatenate(t1s), t2=np.concatenate(t2s), mu=mu_r, eps_t=float(tangential_penalty_factor) * op.eps
    )


# --------------------------------------------------------------------------- constitutive law


def return_map(
    gt: np.ndarray, gp: np.ndarray, pn: np.ndarray, mu: np.ndarray, eps_t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Regularised Coulomb return map at every point.

    gt, gp (nr, 2): tangential gap and slip history (m); pn (nr,) normal pressure (Pa, >= 0);
    mu, eps_t (nr,).  Returns (traction (nr, 2) Pa on the slave, status (nr,) OPEN/STICK/SLIP,
    new slip history (nr, 2) m, |trial traction| (nr,) Pa)."""
    trial = -eps_t[:, None] * (gt - gp)
    nt = np.linalg.norm(trial, axis=1)
    lim = mu * pn
    status = np.where(pn > 0, np.where((nt <= lim) & (lim > 0), STICK, SLIP), OPEN).astype(np.int8)
    scale = np.where(status == STICK, 1.0, np.where(status == SLIP, lim / np.where(nt > 0, nt, 1.0), 0.0))
    t = trial * scale[:, None]
    gp_new = gt + t / eps_t[:, None]
    return t, status, gp_new, nt


def touchdown(
    gt: np.ndarray, gn: np.ndarray, gp_old: np.ndarray, gt_old: np.ndarray, gn_old: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Slip reference of points that close during the increment.

    A point open at the start of the increment (g_N,old > 0) and closed now (g_N < 0) touches
    down at lambda = g_N,old / (g_N,old - g_N) along the (linear) increment path; its slip is
    counted from there: g_p = g_t,old + lambda (g_t - g_t,old).  Otherwise g_p = g_p,old.
    Without this, the approach of two curved surfaces before they touch (g0 sin(theta) along
    the frozen tangent, theta the normal tilt) would be counted as slip.
    Returns (g_p (nr, 2), a (nr,) = d(g_t - g_p)/d g_t factor, c (nr, 2) = d(g_t - g_p)/d g_N)."""
    new = (gn_old > 0) & (gn < 0)
    gp = gp_old.copy()
    a = np.ones(gn.size)
    c = np.zeros_like(gt)
    if np.any(new):
        den = gn_old[new] - gn[new]
        lam = gn_old[new] / den
        dgt = gt[new] - gt_old[new]
        gp[new] = gt_old[new] + lam[:, None] * dgt
        a[new] = 1.0 - lam
        c[new] = -dgt * (gn_old[new] / den**2)[:, None]
    return gp, a, c


def friction_jacobian(
    t: np.ndarray,
    status: np.ndarray,
    nt: np.ndarray,
    pn: np.ndarray,
    mu: np.ndarray,
    eps_t: np.ndarray,
    eps_n: np.ndarray,
    a: np.ndarray | None = None,
    c: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """d t / d g_t (nr, 2, 2) and d t / d g_N (nr, 2) of the return map (consistent tangent).

    ``a``, ``c`` (from :func:`touchdown`): d(g_t - g_p)/d g_t = a I and d(g_t - g_p)/d g_N = c,
    so the trial traction t* = -eps_T (g_t - g_p) has d t*/d g_t = -eps_T a I, d t*/d g_N = -eps_T c."""
    nr = t.shape[0]
    a = np.ones(nr) if a is None else a
    v = np.zeros((nr, 2)) if c is None else -eps_t[:, None] * c  # d t* / d g_N
    I = np.eye(2)[None]
    slip = status == SLIP
    stick = status == STICK
    s = np.zeros((nr, 2))
    tn = np.linalg.norm(t[slip], axis=1)
    s[slip] = t[slip] / np.where(tn > 0, tn, 1.0)[:, None]  # slip direction (0 where mu p_N = 0)
    Dtt = np.zeros((nr, 2, 2))
    Dtt[stick] = -(eps_t * a)[stick, None, None] * I
    k = mu * pn / np.where(nt > 0, nt, 1.0)  # d t / d t* on the slip branch: k (I - s s)
    Pss = I - np.einsum("ri,rj->rij", s[slip], s[slip])
    Dtt[slip] = -(k * eps_t * a)[slip, None, None] * Pss
    Dtn = np.zeros((nr, 2))
    Dtn[stick] = v[stick]
    Dtn[slip] = -(mu[slip] * eps_n[slip])[:, None] * s[slip] + k[slip, None] * np.einsum("rij,rj->ri", Pss, v[slip])
    return Dtt, Dtn


def contact_tangent(
    fr: FrictionOperator, w: np.ndarray, eps_n: np.ndarray, active: np.ndarray, Dtt: np.ndarray, Dtn: np.ndarray
) -> sp.csr_matrix:
    """K_c = G^T C G (N/m), C block-sparse (one 3x3 block per point): the normal penalty on the
    ``active`` points and the friction Jacobian.  Unsymmetric where points slip."""
    n = fr.nrows
    J = np.zeros((n, 3, 3))
    J[:, 0, 0] = -eps_n * active
    J[:, 1:, 0] = Dtn
    J[:, 1:, 1:] = Dtt
    C = -w[:, None, None] * J
    keep = np.any(C != 0, axis=(1, 2))
    r = np.flatnonzero(keep)
    m = r.size
    loc = np.arange(m)[:, None] + m * np.arange(3)[None, :]  # local index of (point, N/t1/t2)
    Cm = sp.csr_matrix(
        (C[keep].ravel(), (np.repeat(loc, 3, axis=1).ravel(), np.tile(loc, (1, 3)).ravel())), shape=(3 * m, 3 * m)
    )
    # only the rows of the contributing points: the pattern follows the contact zone
    Gs = fr.G[np.concatenate([r, r + n, r + 2 * n])]
    return (Gs.T @ Cm @ Gs).tocsr()
