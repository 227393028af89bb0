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
:func:`solve_frictional` reuses :class:`ropefem.fem.newton.Controls` (supports, force- or
displacement-controlled modes) and returns a result with the fields of
:class:`ropefem.fem.newton.NewtonResult` plus the friction state.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .contact import ContactOperator, ContactRows
from .newton import Controls, _constrained, _dirichlet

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
    "load_path",
    "FrictionResult",
    "solve_frictional",
    "frictional_driver",
    "pair_friction_summary",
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


# --------------------------------------------------------------------------- driver


def load_path(ctl: Controls, steps: int) -> list[tuple[float, dict[str, float]]]:
    """Proportional loading in ``steps`` equal increments: (load factor on f, control values)."""
    return [(k / steps, {nm: k / steps * v for nm, v in zip(ctl.names, ctl.value)}) for k in range(1, steps + 1)]


@dataclass
class FrictionResult:
    """Fields of ``newton.NewtonResult`` plus the friction state at the end of the path."""

    u: np.ndarray
    amplitudes: dict[str, float]
    reactions: dict[str, float]
    active: np.ndarray  # points with p_N > 0
    iterations: int  # Newton iterations over all increments
    converged: bool
    history: list[dict[str, Any]]
    timings: dict[str, float]
    linear_info: list[dict[str, Any]]
    columns: list[np.ndarray] | None = None
    pressure: np.ndarray | None = None  # (nrows,) Pa
    traction: np.ndarray | None = None  # (nrows, 2) Pa in (t1, t2)
    status: np.ndarray | None = None  # (nrows,) OPEN / STICK / SLIP
    slip: np.ndarray | None = None  # (nrows, 2) slip history g_p (m)
    increments: list[dict[str, Any]] = field(default_factory=list)


def solve_frictional(
    K: sp.spmatrix,
    f: np.ndarray,
    op: ContactOperator,
    fr: FrictionOperator,
    ctl: Controls,
    *,
    steps: int = 4,
    path: Sequence[tuple[float, dict[str, float]]] | None = None,
    max_iter: int = 30,
    rtol: float = 1e-6,
    init_active_tol_m: float | None = None,
    progress: Callable[[dict], None] | None = None,
) -> FrictionResult:
    """Frictional penalty contact by full Newton per load increment.

    ``path``: increments (load factor on ``f``, {control name: value}); a name left out takes
    its ``ctl`` value times the factor.  Default: ``load_path(ctl, steps)``.  Each increment is
    converged (relative residual of the free-DOF equilibrium and of the force controls below
    ``rtol``, scale ||K u|| + ||f|| as in ``newton.solve_contact``) before the slip history is
    updated.  Linear solves: SuperLU (the tangent is unsymmetric).  A non-converged increment
    stops the path (``converged = False``; the caller must not report its numbers).
    """
    K, n, fixed, free, d = _constrained(K, ctl)
    if init_active_tol_m is None:
        init_active_tol_m = 0.025 * min((p.h_m for p in op.pairs), default=0.0)
    if path is None:
        path = load_path(ctl, steps)
    nr = op.nrows
    gp = np.zeros((nr, 2))
    gt_old, gn_old = np.zeros((nr, 2)), op.g0.copy()  # state at the start of the increment (u = 0)
    nm = len(ctl.modes)
    fc = [j for j, kd in enumerate(ctl.kind) if kd == "force"]
    dc = [j for j, kd in enumerate(ctl.kind) if kd == "displacement"]
    M = np.stack(ctl.modes) if nm else np.zeros((0, n))
    u = np.zeros(n)
    q = np.zeros(nm)
    hist: list[dict[str, Any]] = []
    incs: list[dict[str, Any]] = []
    lin: list[dict[str, Any]] = []
    t_asm = t_sol = 0.0
    total_it = 0
    converged = True
    first = True
    state: dict[str, Any] = {}

    def evaluate(u_, fk):
        gn = op.gap(u_)
        pn = op.eps * np.maximum(-gn, 0.0)
        gt = fr.tangential_gap(u_)
        gpe, a, c = touchdown(gt, gn, gp, gt_old, gn_old)
        t, st, gpn, nt = return_map(gt, gpe, pn, fr.mu, fr.eps_t)
        F = fr.GT @ (np.concatenate([op.w * pn, op.w * t[:, 0], op.w * t[:, 1]]))
        R = K @ u_ - fk - F
        return dict(gn=gn, pn=pn, gt=gt, t=t, st=st, gp=gpn, nt=nt, R=R, a=a, c=c)

    for k, (fs, vals) in enumerate(path, start=1):
        fk = fs * f
        target = np.array([vals.get(nm_, fs * v) for nm_, v in zip(ctl.names, ctl.value)], dtype=float)
        conv_k = False
        for it in range(1, max_iter + 1):
            t0 = time.perf_counter()
            ev = evaluate(u, fk)
            R = ev["R"]
            Qerr = np.array([M[j] @ R - target[j] for j in fc])
            scale = float(np.linalg.norm(K @ u)) + float(np.linalg.norm(fk)) or 1.0
            rel = float(np.sqrt(np.linalg.norm(R[free]) ** 2 + float(Qerr @ Qerr))) / scale
            at_target = all(abs(q[j] - target[j]) <= 1e-14 * max(1.0, abs(target[j])) for j in dc)
            rec = {
                "increment": k,
                "iteration": it,
                "residual": rel,
                "active": int(np.sum(ev["pn"] > 0)),
                "stick": int(np.sum(ev["st"] == STICK)),
                "slip": int(np.sum(ev["st"] == SLIP)),
                "changed": int(np.sum(ev["st"] != state["st"])) if "st" in state else -1,
                "penetration_max_m": float(max(0.0, -ev["gn"].min())) if nr else 0.0,
            }
            state = ev
            if at_target and rel < rtol and it > 1 or (at_target and rel < 0.01 * rtol):
                conv_k = True
                hist.append(rec | {"converged": True})
                if progress is not None:
                    progress(rec)
                break
            hist.append(rec)
            if progress is not None:
                progress(rec)
            # ---- tangent
            act = ev["pn"] > 0
            st, nt = ev["st"], ev["nt"]
            if first:  # start: points touching within the tolerance are taken active and sticking
                init = (op.g0 <= init_active_tol_m) & ~act
                act = act | init
                st = np.where(init & (fr.mu > 0), STICK, st).astype(np.int8)
                first = False
            Dtt, Dtn = friction_jacobian(ev["t"], st, nt, ev["pn"], fr.mu, fr.eps_t, op.eps, ev["a"], ev["c"])
            Kt = (K + contact_tangent(fr, op.w, op.eps, act, Dtt, Dtn)).tocsr() if nr else K
            KD = _dirichlet(Kt, fixed, d)
            t1 = time.perf_counter()
            try:
                lu = spla.splu(sp.csc_matrix(KD))
            except RuntimeError as exc:
                from .solvers import SolverError

                raise SolverError(f"frictional Newton: SuperLU failed ({exc}); is every body supported?") from exc
            lift = np.zeros(n)
            for j in dc:
                lift += (target[j] - q[j]) * M[j]
            b0 = np.where(free, -(R + Kt @ lift), 0.0)
            y0 = lu.solve(b0) + lift
            ys = [M[j] + lu.solve(np.where(free, -(Kt @ M[j]), 0.0)) for j in fc]
            dq = np.zeros(0)
            if fc:
                KY = [Kt @ y for y in ys]
                A = np.array([[M[i] @ KY[c] for c in range(len(fc))] for i in fc])
                r0 = R + Kt @ y0
                bq = np.array([target[i] - M[i] @ r0 for i in fc])
                dq = np.linalg.solve(A, bq)
                du = y0 + sum(dq[c] * ys[c] for c in range(len(fc)))
            else:
                du = y0
            # backtracking line search on the relative residual: the semi-smooth Newton step can
            # overshoot where many points change between stick, slip and open at once
            r_abs = float(np.sqrt(np.linalg.norm(R[free]) ** 2 + float(Qerr @ Qerr)))
            alpha, best = 1.0, None
            # a step that applies a prescribed-displacement increment is taken in full (the
            # residual does not measure the control it satisfies); the others are line-searched
            for _ls in range(6 if at_target else 0):
                ev_a = evaluate(u + alpha * du, fk)
                Qa = np.array([M[j] @ ev_a["R"] - target[j] for j in fc])
                ra = float(np.sqrt(np.linalg.norm(ev_a["R"][free]) ** 2 + float(Qa @ Qa)))
                if best is None or ra < best[1]:
                    best = (alpha, ra)
                if ra < (1.0 - 1e-4 * alpha) * r_abs:
                    break
                alpha *= 0.5
            else:
                alpha = best[0] if best is not None else 1.0
            rec["step_length"] = alpha
            u = u + alpha * du
            if fc:
                q[fc] += alpha * dq
            for j in dc:
                q[j] += alpha * (target[j] - q[j])
            t2 = time.perf_counter()
            t_asm += t1 - t0
            t_sol += t2 - t1
            lin.append({"solver": "superlu-unsymmetric", "dofs": int(n), "solve_s": t2 - t1})
        total_it += it
        st_ = state["st"]
        incs.append(
            {
                "increment": k,
                "load_factor": fs,
                "iterations": it,
                "converged": conv_k,
                "stick": int(np.sum(st_ == STICK)),
                "slip": int(np.sum(st_ == SLIP)),
                "active": int(np.sum(state["pn"] > 0)),
            }
        )
        if not conv_k:
            converged = False
            break
        gp = state["gp"]  # slip history advances only at converged increments
        gt_old, gn_old = state["gt"], state["gn"]
    R = state["R"] if state else K @ u - f
    Q = np.array([m @ R for m in ctl.modes])
    return FrictionResult(
        u=u,
        amplitudes={nm_: float(v) for nm_, v in zip(ctl.names, q)},
        reactions={nm_: float(v) for nm_, v in zip(ctl.names, Q)},
        active=(state["pn"] > 0) if state else np.zeros(nr, bool),
        iterations=total_it,
        converged=converged,
        history=hist,
        timings={"assembly_s": t_asm, "solve_s": t_sol},
        linear_info=lin,
        columns=None,
        pressure=state.get("pn"),
        traction=state.get("t"),
        status=state.get("st"),
        slip=gp,
        increments=incs,
    )


# --------------------------------------------------------------------------- results


def pair_friction_summary(op: ContactOperator, fr: FrictionOperator, res: FrictionResult) -> list[dict[str, Any]]:
    """Per contact pair: tangential force (sum of w |t|, N), its resultant vector (N), the
    area fraction of the pressed points that stick, mu and eps_T."""
    out = []
    assert res.traction is not None and res.pressure is not None and res.status is not None
    tvec = res.traction[:, :1] * fr.t1 + res.traction[:, 1:] * fr.t2  # (nr, 3) Pa
    tmag = np.linalg.norm(res.traction, axis=1)
    for k, rows in enumerate(op.pairs):
        sel = op.row_pair == k
        w, pn, st = op.w[sel], res.pressure[sel], res.status[sel]
        on = pn > 0
        a_on = float(np.sum(w[on]))
        fn = float(np.sum(w * pn))
        ft = float(np.sum(w * tmag[sel]))
        ratio = tmag[sel][on] / (fr.mu[sel][on] * pn[on]) if np.any(on & (fr.mu[sel] > 0)) else np.zeros(0)
        out.append(
            {
                "mu": float(fr.mu[sel][0]) if sel.any() else None,
                "tangential_penalty_Pa_per_m": float(fr.eps_t[sel][0]) if sel.any() else None,
                "tangential_force_N": ft,
                "tangential_resultant_N": (w[:, None] * tvec[sel]).sum(axis=0).tolist(),
                "tangential_to_normal_ratio": ft / fn if fn > 0 else None,
                "stick_fraction": float(np.sum(w[on & (st == STICK)])) / a_on if a_on > 0 else None,
                "max_traction_to_coulomb_limit": float(ratio.max()) if ratio.size else None,
            }
        )
    return out


def frictional_driver(fr: FrictionOperator, steps: int) -> Callable[..., FrictionResult]:
    """A drop-in for ``newton.solve_contact(K, f, op, ctl, solver, ...)`` that solves with friction
    (``solver`` and the warm-start arguments are ignored: friction is path dependent and uses
    SuperLU)."""

    def drive(
        K, f, op, ctl, solver=None, *, max_iter: int = 30, rtol: float = 1e-6, progress=None, **_ignored: Any
    ) -> FrictionResult:
        return solve_frictional(K, f, op, fr, ctl, steps=steps, max_iter=max_iter, rtol=rtol, progress=progress)

    return drive
