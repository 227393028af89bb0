"""Active-set (semi-smooth) Newton iteration for penalty contact with load/displacement controls.

For a fixed active set the penalty problem is linear, so one Newton step is one linear solve of
(K + K_c(A)) u = f + f_c0(A) with the Dirichlet data u_D = sum_k q_k m_k (``Controls``): each
*mode* m_k (e.g. a rigid end-plate translation along the strand axis, or its rotation about the
axis) has either a prescribed amplitude q_k or a prescribed generalised reaction
Q_k = m_k . (K_t u - f_t) (an axial force, a zero torque).  By superposition
u = u_0 + sum_{k force-controlled} q_k u_k, u_0 carrying the loads and the prescribed
amplitudes: one solve per force-controlled mode plus one, with the same matrix (the LU factor /
AMG hierarchy is reused), then a small dense system for the force-controlled amplitudes.

The iteration stops when the active set is unchanged AND the relative residual of the
equilibrium equations (free DOFs, relative to the norm of the internal forces K u on all DOFs,
i.e. the reaction scale) with the new active set is below ``rtol``; if the active set stays the
same on two consecutive steps, the residual can only be the linear solver's and is accepted
within 100 x ``rtol``.  Should the active
set cycle, the union of the cycling sets is taken (monotone growth) - reported in the history.
A linear solver failure raises :class:`~ropefem.fem.solvers.SolverError`; a non-converged
iteration returns ``converged = False`` (the driver refuses to report results then).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
import scipy.sparse as sp

from .contact import ContactOperator

__all__ = ["Controls", "NewtonResult", "solve_contact"]


@dataclass
class Controls:
    """Dirichlet data: all constrained DOFs, and modes m_k (ndof,) supported on them.

    ``kind[k]`` is 'displacement' (q_k = value[k], m) or 'force' (Q_k = value[k], N or N m).
    DOFs in ``fixed`` not covered by any mode are held at zero.
    """

    fixed: np.ndarray
    modes: list[np.ndarray] = field(default_factory=list)
    names: list[str] = field(default_factory=list)
    kind: list[str] = field(default_factory=list)
    value: list[float] = field(default_factory=list)

    def add(self, name: str, mode: np.ndarray, kind: str, value: float) -> None:
        if kind not in ("displacement", "force"):
            raise ValueError(f"control kind {kind!r}: choose 'displacement' or 'force'")
        self.modes.append(np.asarray(mode, dtype=float))
        self.names.append(name)
        self.kind.append(kind)
        self.value.append(float(value))


@dataclass
class NewtonResult:
    u: np.ndarray
    amplitudes: dict[str, float]     # q_k (m or rad)
    reactions: dict[str, float]      # Q_k (N or N m)
    active: np.ndarray
    iterations: int
    converged: bool
    history: list[dict[str, Any]]
    timings: dict[str, float]
    linear_info: list[dict[str, Any]]
    columns: list[np.ndarray] | None = None   # superposition columns of the last step (warm start)


def _dirichlet(K: sp.csr_matrix, fixed: np.ndarray, d: float) -> sp.csr_matrix:
    """Zero the rows/columns of ``fixed`` and put ``d`` on their diagonal (keeps the pattern)."""
    K = sp.csr_matrix(K, copy=True)
    n = K.shape[0]
    mask = np.zeros(n, dtype=bool)
    mask[fixed] = True
    rows = np.repeat(np.arange(n), np.diff(K.indptr))
    K.data[mask[rows] | mask[K.indices]] = 0.0
    K.setdiag(np.where(mask, d, K.diagonal()))
    return K


def solve_contact(K: sp.spmatrix, f: np.ndarray, op: ContactOperator, ctl: Controls, solver: Any, *,
                  max_iter: int = 30, rtol: float = 1e-6, init_active_tol_m: float | None = None,
                  init_active: np.ndarray | None = None, init_columns: list[np.ndarray] | None = None,
                  progress: Callable[[dict], None] | None = None) -> NewtonResult:
    """Solve min 1/2 u.K u - f.u + 1/2 sum w eps max(-g, 0)^2 subject to the controls.

    ``init_active_tol_m``: initial active set = rows with g0 <= tol (points touching at the
    start); default 2.5 % of the smallest slave element size of the pairs (measured: 7 / 11 / 13
    Newton iterations on the U&J strand / 1x6-sheave / 1x36 smoke cases, against 7 / 16 / 18 with
    1 % and 15 with 5 %; the converged solution does not depend on it).

    ``init_active`` / ``init_columns`` warm-start the iteration from an earlier solve of the same
    operator at another load (that result's ``active`` and ``columns``): the superposition columns
    depend only on the active set, not on the load magnitude, so a load sweep converges in a few
    iterations instead of restarting from the touching set at every level.
    """
    if init_active_tol_m is None:
        init_active_tol_m = 0.025 * min((p.h_m for p in op.pairs), default=0.0)
    K = sp.csr_matrix(K)
    n = K.shape[0]
    fixed = np.unique(np.asarray(ctl.fixed, dtype=np.int64))
    free = np.ones(n, dtype=bool)
    free[fixed] = False
    d = float(np.mean(K.diagonal()))
    active = op.g0 <= init_active_tol_m
    if init_active is not None and len(init_active) == len(active):
        active = np.asarray(init_active, dtype=bool).copy()
    hist: list[dict[str, Any]] = []
    seen: dict[bytes, int] = {}
    lin_info: list[dict[str, Any]] = []
    t_asm = t_sol = 0.0
    u = np.zeros(n)
    xs_prev: list[np.ndarray | None] = [None] * (1 + sum(k == 'force' for k in ctl.kind))
    if init_columns is not None and len(init_columns) == len(xs_prev) and all(
            c is not None and c.shape == (n,) for c in init_columns):
        xs_prev = [c.copy() for c in init_columns]
    converged = False
    q = np.zeros(len(ctl.modes))
    Q = np.zeros(len(ctl.modes))
    it = 0
    for it in range(1, max_iter + 1):
        t0 = time.perf_counter()
        Kt = (K + op.stiffness(active)).tocsr() if op.nrows else K
        ft = f + (op.offset_force(active) if op.nrows else 0.0)
        KD = _dirichlet(Kt, fixed, d)
        nm = len(ctl.modes)
        fc = [j for j, kd in enumerate(ctl.kind) if kd == "force"]
        # particular solution: loads + every displacement-controlled mode at its value; one more
        # column per force-controlled mode. Each column x = m + y with y = 0 on the fixed DOFs,
        # so the right-hand sides carry only physical forces (a d*m on fixed rows would inflate
        # ||b|| and with it the iterative solver's absolute error).
        q = np.array([v if kd == "displacement" else 0.0 for kd, v in zip(ctl.kind, ctl.value)])
        m0 = sum((q[k] * ctl.modes[k] for k in range(nm) if q[k] != 0.0), np.zeros(n))
        lifts = [m0] + [ctl.modes[j] for j in fc]
        rhs = [np.where(free, ft - Kt @ m0, 0.0)] + [np.where(free, -(Kt @ ctl.modes[j]), 0.0) for j in fc]
        t1 = time.perf_counter()
        xs = []
        for j, b in enumerate(rhs):
            if not np.any(b):
                xs.append(lifts[j].copy())
                continue
            x0 = None if xs_prev[j] is None else xs_prev[j] - lifts[j]
            y, info = solver.solve(KD, b, x0=x0)
            info = {k: v for k, v in info.items() if k != "residuals"} | {"final_residual": info["residuals"][-1]}
            lin_info.append(info)
            xs.append(y + lifts[j])
        xs_prev = xs
        t2 = time.perf_counter()
        if fc:
            R0 = Kt @ xs[0] - ft
            Rk = [Kt @ xs[1 + i] for i in range(len(fc))]
            A = np.array([[ctl.modes[j] @ Rk[i] for i in range(len(fc))] for j in fc])
            bvec = np.array([ctl.value[j] - ctl.modes[j] @ R0 for j in fc])
            q[fc] = np.linalg.solve(A, bvec)
            u = xs[0] + sum(q[j] * xs[1 + i] for i, j in enumerate(fc))
        else:
            u = xs[0]
        Rfin = Kt @ u - ft
        Q = np.array([m @ Rfin for m in ctl.modes])
        t_asm += t1 - t0
        t_sol += t2 - t1
        g = op.gap(u) if op.nrows else np.zeros(0)
        new = g < 0
        changed = int(np.count_nonzero(new != active))
        # equilibrium residual with the new active set on free DOFs
        Kn = (K + op.stiffness(new)) if op.nrows else K
        fn = f + (op.offset_force(new) if op.nrows else 0.0)
        r = (Kn @ u - fn)[free]
        # force scale: internal forces on all DOFs (dominated by the support reactions) + loads
        scale = float(np.linalg.norm(K @ u)) + float(np.linalg.norm(f)) or 1.0
        rel = float(np.linalg.norm(r)) / scale
        rec = {"iteration": it, "active": int(new.sum()), "changed": changed, "residual": rel,
               "penetration_max_m": float(max(0.0, -g.min())) if g.size else 0.0}
        hist.append(rec)
        if progress is not None:
            progress(rec)
        if changed == 0 and rel < rtol:
            converged = True
            active = new
            break
        if changed == 0 and hist[-2:-1] and hist[-2]["changed"] == 0:
            # same active set twice: the next step would repeat the same linear solve; the
            # residual is the linear solver's accuracy - accept it only within 100 x rtol
            converged = rel < 100 * rtol
            rec["stagnated"] = True
            break
        key = np.packbits(new).tobytes()
        if key in seen:  # cycling: grow the active set monotonically
            new = new | active
            rec["cycle_union"] = True
        seen[key] = it
        active = new
    return NewtonResult(u=u, amplitudes={nm_: float(v) for nm_, v in zip(ctl.names, q)},
                        reactions={nm_: float(v) for nm_, v in zip(ctl.names, Q)}, active=active,
                        iterations=it, converged=converged, history=hist,
                        timings={"assembly_s": t_asm, "solve_s": t_sol}, linear_info=lin_info,
                        columns=xs_prev)
