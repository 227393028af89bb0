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

import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from .contact import ContactOperator

__all__ = ["Controls", "NewtonResult", "solve_contact", "solve_contact_nested", "restrict_problem", "next_active_set"]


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
    amplitudes: dict[str, float]  # q_k (m or rad)
    reactions: dict[str, float]  # Q_k (N or N m)
    active: np.ndarray
    iterations: int
    converged: bool
    history: list[dict[str, Any]]
    timings: dict[str, float]
    linear_info: list[dict[str, Any]]
    columns: list[np.ndarray | None] | None = None  # superposition columns of the last step (warm start)
    predictor_iterations: int = 0  # Newton steps of the P1 predictor (solve_contact_nested)


def _constrained(K: sp.spmatrix, ctl: Controls) -> tuple[sp.csr_matrix, int, np.ndarray, np.ndarray, float]:
    """K as CSR, its size, the sorted fixed DOFs, the free-DOF mask and the Dirichlet diagonal."""
    K = sp.csr_matrix(K)
    n = K.shape[0]
    fixed = np.unique(np.asarray(ctl.fixed, dtype=np.int64))
    free = np.ones(n, dtype=bool)
    free[fixed] = False
    return K, n, fixed, free, float(np.mean(K.diagonal()))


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


def _zero_fixed(A: sp.csr_matrix, mask: np.ndarray) -> sp.csr_matrix:
    """``A`` with the rows and columns of the masked DOFs zeroed (no diagonal put back)."""
    A = sp.csr_matrix(A, copy=True)
    rows = np.repeat(np.arange(A.shape[0]), np.diff(A.indptr))
    A.data[mask[rows] | mask[A.indices]] = 0.0
    A.eliminate_zeros()
    return A


def next_active_set(
    g: np.ndarray, touched: np.ndarray, row_pair: np.ndarray, n_pairs: int, first_contact_fraction: float | None = 0.5
) -> tuple[np.ndarray, int]:
    """The active set of the next Newton step from the gaps ``g`` (m) of the current iterate, and
    how many penetrating points it holds back.

    ``touched``: the points that have been active in this solve so far (the start set and every
    step's set). Every penetrating point (g < 0) is active, except on a pair none of whose points
    has been active yet (first contact): there only the points whose penetration is at least
    ``first_contact_fraction`` x the pair's deepest are taken (``None``: plain g < 0). A pair that
    was in contact and opened again is not in first contact: it closes by plain g < 0 (measured:
    counting such pairs as new cost the middle level of the 1x36 sweep one step, 10 instead of 9).

    Why: such a pair was solved as if its bodies passed through each other, so -g is the rigid
    overlap of the two surfaces, and the overlap region is not the contact patch. For two
    paraboloids pressed to the approach delta the overlap is delta - r^2 / (2 R), and Hertz gives
    delta = a^2 / R for the contact radius a (Johnson 1985, *Contact Mechanics*, ch. 4): the patch
    is exactly where the overlap is at least delta / 2 - half the area of the overlap. Taking
    the whole overlap closed 1,894 outer-layer in-layer points of the 1.14 M-DOF 1x36 in its first
    step, of which 89 stay closed, and releasing them took the iteration 8 more steps; with the
    Hertz fraction it closes 798 and the cold solve takes 9 steps instead of 11
    (docs/fem-contact.md, "First contact"). The converged set is the plain one: the deepest point
    of a penetrating pair is always taken, so a step that changes nothing has no penetration
    outside the active set.
    """
    new = g < 0
    if first_contact_fraction is None or not new.any():
        return new, 0
    touching = np.bincount(row_pair[touched], minlength=n_pairs) > 0
    fresh = new & ~touching[row_pair]
    if not fresh.any():  # the usual case after the first steps: nothing to thin
        return new, 0
    deepest = np.zeros(n_pairs)
    np.minimum.at(deepest, row_pair[fresh], g[fresh])
    hold = fresh & (g > first_contact_fraction * deepest[row_pair])
    return new & ~hold, int(np.count_nonzero(hold))


def solve_contact(
    K: sp.spmatrix,
    f: np.ndarray,
    op: ContactOperator,
    ctl: Controls,
    solver: Any,
    *,
    max_iter: int = 30,
    rtol: float = 1e-6,
    init_active_tol_m: float | None = None,
    init_active: np.ndarray | None = None,
    init_columns: Sequence[np.ndarray | None] | None = None,
    progress: Callable[[dict], None] | None = None,
    loose_rtol: float | None = None,
    loose_changed: float = 0.0,
    stage: str | None = None,
    bordered: bool = True,
    penalty_path: Sequence[float] = (),
    first_contact_fraction: float | None = 0.5,
) -> NewtonResult:
    """Solve min 1/2 u.K u - f.u + 1/2 sum w eps max(-g, 0)^2 subject to the controls.

    ``init_active_tol_m``: initial active set = rows with g0 <= tol (points touching at the
    start); default 2.5 % of the smallest slave element size of the pairs (measured: 7 / 11 / 13
    Newton iterations on the U&J strand / 1x6-sheave / 1x36 smoke cases, against 7 / 16 / 18 with
    1 % and 15 with 5 %; the converged solution does not depend on it).

    ``init_active`` / ``init_columns`` warm-start the iteration from an earlier solve of the same
    operator at another load (that result's ``active`` and ``columns``): the superposition columns
    depend only on the active set, not on the load magnitude, so a load sweep converges in a few
    iterations instead of restarting from the touching set at every level.

    ``loose_rtol`` (iterative solvers with an ``rtol`` attribute only): while the active set is
    still moving - the previous step changed more than 2 points and more than ``loose_changed`` x
    the active count (default 0) - the linear solves stop at this looser relative residual: they only
    have to predict the next active set (a CG solve to 1e-4 costs about a third of one to 1e-8).
    A loose solve that needs no iteration at all (the start already meets 1e-4), or whose solution
    leaves the active set unchanged, is continued at the solver's own tolerance in the same step
    (same matrix, same active set: one Newton step, solved in two CG phases; this saves the
    extra step that only confirmed the set at full accuracy); convergence is only judged after
    full-accuracy solves (on the true residual), so the converged answer is the same.

    ``bordered`` (solvers with ``solve_bordered``, i.e. ``contact_solvers.ContactAMGSolver``):
    the force-controlled amplitudes become extra unknowns of ONE CG solve per step instead of one
    superposition column each; ``columns`` is then ``[u]`` (the last iterate, for warm starts).

    ``penalty_path`` (cold starts only: ignored with ``init_active``): penalty multipliers for the
    first steps, e.g. (0.1, 0.3): step k solves with ``penalty_path[k-1]`` x the penalty, later
    steps with the penalty itself. A softer penalty lets the oversized touching set open and the
    zones settle in fewer steps; convergence is only judged at the full penalty, so the answer is
    the same (measured on the 1.14 M-DOF 1x36: 11 steps instead of 13, docs/benchmarks.md).

    ``first_contact_fraction``: a pair none of whose points has been active in this solve takes,
    when it starts to penetrate, only the points whose penetration is at least this fraction of
    its deepest (the Hertz patch of the rigid overlap, :func:`next_active_set`; ``None``: every
    penetrating point). The converged answer is the same; the held-back count is recorded as
    ``rec["first_contact_held"]``.

    ``progress(rec)`` is called after every step with the history record (iteration, active,
    changed, residual, penetration_max_m, linear_rtol, cg_iterations, stage).
    """
    if init_active_tol_m is None:
        init_active_tol_m = 0.025 * min((p.h_m for p in op.pairs), default=0.0)
    K, n, fixed, free, d = _constrained(K, ctl)
    op_full = op
    active = op.g0 <= init_active_tol_m
    if init_active is not None and len(init_active) == len(active):
        active = np.asarray(init_active, dtype=bool).copy()
        penalty_path = ()
    touched = active.copy()  # points active at any step so far (first-contact rule)
    hist: list[dict[str, Any]] = []
    seen: dict[bytes, int] = {}
    lin_info: list[dict[str, Any]] = []
    t_asm = t_sol = 0.0
    u = np.zeros(n)
    nm = len(ctl.modes)
    fc = [j for j, kd in enumerate(ctl.kind) if kd == "force"]
    border = bool(bordered and fc and hasattr(solver, "solve_bordered"))
    xs_prev: list[np.ndarray | None] = [None] * (1 if border else 1 + len(fc))
    if (
        init_columns is not None
        and len(init_columns) == len(xs_prev)
        and all(c is not None and c.shape == (n,) for c in init_columns)
    ):
        xs_prev = [c.copy() for c in init_columns if c is not None]
    q_prev = None
    if border and xs_prev[0] is not None:  # amplitudes of the warm-start field (least squares on the supports)
        Mm = np.stack([np.asarray(m)[fixed] for m in ctl.modes], axis=1)
        q_prev = np.linalg.lstsq(Mm, xs_prev[0][fixed], rcond=None)[0][fc]
    converged = False
    q = np.zeros(nm)
    Q = np.zeros(nm)
    # solvers that take K_D + K_c as a split operator (contact_solvers.SumMatrix): the elastic
    # matrix gets its Dirichlet rows once and K + K_c is never formed
    split = bool(getattr(solver, "accepts_sum", False)) and op.nrows > 0
    if split:
        from .contact_solvers import SumMatrix

        KDe = _dirichlet(K, fixed, d)
        fixed_mask = ~free
    tight = getattr(solver, "rtol", None)
    loose = loose_rtol if (loose_rtol is not None and tight is not None and loose_rtol > tight) else None
    # force scale of the residual test: internal forces on all DOFs (dominated by the support
    # reactions) + loads, see below
    fnorm = float(np.linalg.norm(f))
    it = 0
    try:
        for it in range(1, max_iter + 1):
            eta = tight
            if loose is not None:
                moving = not hist or hist[-1]["changed"] > max(2.0, loose_changed * hist[-1]["active"])
                eta = loose if moving else tight
                solver.rtol = eta
            t0 = time.perf_counter()
            soft = it <= len(penalty_path)
            op = op_full.with_penalty_scale(penalty_path[it - 1]) if soft else op_full
            ft = f + (op.offset_force(active) if op.nrows else 0.0)
            if split:
                Kc = op.stiffness(active)
                Kt = SumMatrix(K, Kc)
                KD = SumMatrix(KDe, _zero_fixed(Kc, fixed_mask))
            else:
                Kt = (K + op.stiffness(active)).tocsr() if op.nrows else K
                KD = _dirichlet(Kt, fixed, d)
            # particular solution: loads + every displacement-controlled mode at its value; one more
            # column per force-controlled mode. Each column x = m + y with y = 0 on the fixed DOFs,
            # so the right-hand sides carry only physical forces (a d*m on fixed rows would inflate
            # ||b|| and with it the iterative solver's absolute error).
            q = np.array([v if kd == "displacement" else 0.0 for kd, v in zip(ctl.kind, ctl.value)])
            m0 = sum((q[k] * ctl.modes[k] for k in range(nm) if q[k] != 0.0), np.zeros(n))
            lifts = [m0] + [ctl.modes[j] for j in fc]
            rhs = [np.where(free, ft - Kt @ m0, 0.0)] + [np.where(free, -(Kt @ ctl.modes[j]), 0.0) for j in fc]
            cg_its: list[int] = []
            # one Newton step = one linear system (this active set); it is solved loosely while
            # the set moves, and when a loose solution leaves the set unchanged the same system
            # is solved on to full accuracy here (from that solution) instead of in another step
            if border:  # the bordered system's extra rows and columns (fixed within the step)
                C = np.stack([-rhs[1 + i] for i in range(len(fc))], axis=1)
                KtM = [Kt @ ctl.modes[j] for j in fc]
                S = np.array([[ctl.modes[i] @ KtM[jj] for jj in range(len(fc))] for i in fc])
                R0 = Kt @ m0 - ft
                bq = np.array([ctl.value[j] - ctl.modes[j] @ R0 for j in fc])
            for _tighten in range(2):
                t1 = time.perf_counter()
                if border:
                    y0 = None
                    if xs_prev[0] is not None and q_prev is not None:
                        y0 = xs_prev[0] - m0 - sum(q_prev[i] * ctl.modes[j] for i, j in enumerate(fc))
                        y0[fixed] = 0.0
                    y, qf, info = solver.solve_bordered(KD, C, S, rhs[0], bq, x0=y0, q0=q_prev)
                    if eta != tight and info.get("iterations", 1) == 0:  # already loose-accurate: go tight now
                        eta = solver.rtol = tight
                        y, qf, info = solver.solve_bordered(KD, C, S, rhs[0], bq, x0=y, q0=qf)
                    info = {k: v for k, v in info.items() if k != "residuals"} | {
                        "final_residual": info["residuals"][-1]
                    }
                    lin_info.append(info)
                    cg_its.append(int(info.get("iterations", 1)))
                    q[fc] = qf
                    q_prev = np.asarray(qf, dtype=float).copy()
                    u = m0 + y + sum(q[j] * ctl.modes[j] for j in fc)
                    xs_prev = [u]
                    t2 = time.perf_counter()
                else:
                    xs = []
                    for j, b in enumerate(rhs):
                        if not np.any(b):
                            xs.append(lifts[j].copy())
                            continue
                        x0 = None if xs_prev[j] is None else xs_prev[j] - lifts[j]
                        y, info = solver.solve(KD, b, x0=x0)
                        info = {k: v for k, v in info.items() if k != "residuals"} | {
                            "final_residual": info["residuals"][-1]
                        }
                        lin_info.append(info)
                        cg_its.append(int(info.get("iterations", 1)))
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
                if _tighten == 0:
                    t_asm += t1 - t0
                t_sol += t2 - t1
                g = op.gap(u) if op.nrows else np.zeros(0)
                new, held = next_active_set(g, touched, op.row_pair, len(op.pairs), first_contact_fraction)
                changed = int(np.count_nonzero(new != active))
                # equilibrium residual with the new active set on free DOFs
                Ku = K @ u
                if op.nrows:  # (K + K_c(new)) u - f - f_c0(new) without forming the summed matrix
                    r = (Ku + op.stiffness(new) @ u - f - op.offset_force(new))[free]
                else:
                    r = (Ku - f)[free]
                scale = float(np.linalg.norm(Ku)) + fnorm or 1.0
                rel = float(np.linalg.norm(r)) / scale
                if not (changed == 0 and eta is not None and eta != tight):
                    break
                eta = solver.rtol = tight
            rec: dict[str, Any] = {
                "iteration": it,
                "active": int(new.sum()),
                "changed": changed,
                "residual": rel,
                "penetration_max_m": float(max(0.0, -g.min())) if g.size else 0.0,
            }
            if eta is not None:
                rec["linear_rtol"] = eta
            if soft:
                rec["penalty_scale"] = float(penalty_path[it - 1])
            if held:
                rec["first_contact_held"] = held
            if cg_its:
                rec["cg_iterations"] = cg_its
            if stage:
                rec["stage"] = stage
            hist.append(rec)
            if progress is not None:
                progress(rec)
            touched |= new
            if soft:  # no convergence, stagnation or cycle test on a softened penalty
                active = new
                continue
            if changed == 0 and rel < rtol:
                converged = True
                active = new
                break
            if changed == 0 and (eta == tight or eta is None):
                # the active set reproduced itself after a full-accuracy solve: the next step would
                # repeat the same linear solve, so the residual is the linear solver's accuracy -
                # accept it only within 100 x rtol
                converged = rel < 100 * rtol
                rec["stagnated"] = True
                break
            key = np.packbits(new).tobytes()
            if key in seen:  # cycling: grow the active set monotonically
                new = new | active
                rec["cycle_union"] = True
            seen[key] = it
            active = new
    finally:
        if tight is not None:
            solver.rtol = tight
    return NewtonResult(
        u=u,
        amplitudes={nm_: float(v) for nm_, v in zip(ctl.names, q)},
        reactions={nm_: float(v) for nm_, v in zip(ctl.names, Q)},
        active=active,
        iterations=it,
        converged=converged,
        history=hist,
        timings={"assembly_s": t_asm, "solve_s": t_sol},
        linear_info=lin_info,
        columns=xs_prev,
    )


# --------------------------------------------------------------------------- nested (P1 -> P2)


def restrict_problem(
    K: sp.spmatrix, f: np.ndarray, op: ContactOperator, ctl: Controls, P: sp.spmatrix
) -> tuple[sp.csr_matrix, np.ndarray, ContactOperator, Controls]:
    """The same contact problem on the P1 subspace u = P u1 of a P2 field.

    ``P`` (N_P2 x N_P1): canonical P1 -> P2 interpolation with the P1 DOFs equal to the first
    N_P1 P2 DOFs (skfem numbers vertex DOFs first, ``solvers.p1_to_p2_prolongation``). Then
    K1 = P^T K P is exactly the P1 stiffness on the same mesh, f1 = P^T f, the gap rows
    B1 = B P at the same contact points with the same g0, weights and penalties, and the supports
    and modes are the P2 ones on the vertex DOFs (rigid plate modes are linear in x: exact).
    """
    P = sp.csr_matrix(P)
    n1 = P.shape[1]
    if not np.allclose(P[:n1].diagonal(), 1.0):
        raise ValueError("restrict_problem: P must map the P1 DOFs onto the first P2 DOFs")
    PT = P.T.tocsr()
    K1 = (PT @ sp.csr_matrix(K) @ P).tocsr()
    op1 = dataclasses.replace(op, B=(op.B @ P).tocsr(), BT=None) if op.nrows else op
    fixed = np.asarray(ctl.fixed, dtype=np.int64)
    ctl1 = Controls(
        fixed=fixed[fixed < n1],
        modes=[np.asarray(m)[:n1].copy() for m in ctl.modes],
        names=list(ctl.names),
        kind=list(ctl.kind),
        value=list(ctl.value),
    )
    return K1, PT @ f, op1, ctl1


def solve_contact_nested(
    K: sp.spmatrix,
    f: np.ndarray,
    op: ContactOperator,
    ctl: Controls,
    solver: Any,
    P: sp.spmatrix,
    coarse_solver: Any,
    *,
    init_active: np.ndarray | None = None,
    init_columns: list[np.ndarray] | None = None,
    max_iter: int = 30,
    progress: Callable[[dict], None] | None = None,
    **kw: Any,
) -> NewtonResult:
    """P2 contact solve started from the converged P1 solve on the same mesh (nested iteration).

    Most Newton steps of the P2 problem only move the active set from the touching points to
    the final contact lines; the P1 problem (``restrict_problem``, ~8x fewer DOFs and ~10x fewer
    matrix entries) finds almost the same set at a fraction of the cost. Its active set and its
    superposition columns (interpolated, u = P u1) then start the P2 iteration, which only has to
    correct the points where the quadratic field differs. The answer is the P2 one: the P2
    iteration runs to its own convergence test. ``coarse_solver`` solves the P1 systems
    (e.g. a ``ContactAMGSolver`` without ``P``); other arguments as :func:`solve_contact`.
    A non-converged P1 stage is not an error: the P2 iteration then starts from where it stopped.
    """
    P = sp.csr_matrix(P)
    n1 = P.shape[1]
    K1, f1, op1, ctl1 = restrict_problem(K, f, op, ctl, P)
    cols1 = None if init_columns is None else [None if c is None else np.asarray(c)[:n1] for c in init_columns]
    r1 = solve_contact(
        K1,
        f1,
        op1,
        ctl1,
        coarse_solver,
        init_active=init_active,
        init_columns=cols1,
        max_iter=max_iter,
        progress=progress,
        stage="P1",
        **kw,
    )
    cols2 = [P @ c for c in r1.columns] if r1.columns and all(c is not None for c in r1.columns) else None
    r2 = solve_contact(
        K,
        f,
        op,
        ctl,
        solver,
        init_active=r1.active,
        init_columns=cols2,
        max_iter=max_iter,
        progress=progress,
        stage="P2",
        **kw,
    )
    r2.predictor_iterations = r1.iterations
    r2.history = r1.history + r2.history
    r2.linear_info = [dict(i, stage="P1") for i in r1.linear_info] + [dict(i, stage="P2") for i in r2.linear_info]
    r2.timings = {
        "assembly_s": r1.timings["assembly_s"] + r2.timings["assembly_s"],
        "solve_s": r1.timings["solve_s"] + r2.timings["solve_s"],
        "predictor_s": r1.timings["assembly_s"] + r1.timings["solve_s"],
    }
    return r2
