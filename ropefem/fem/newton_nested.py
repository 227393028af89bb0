"""Nested iteration for P2 contact: the same problem on the P1 subspace first, its active set and
field then start the P2 Newton iteration (:func:`solve_contact_nested`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp

from .contact import ContactOperator
from .controls import Controls
from .newton import NewtonOptions, NewtonResult, WarmStart, solve_contact

__all__ = ["restrict_problem", "solve_contact_nested"]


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
    options: NewtonOptions | None = None,
    *,
    start: WarmStart | None = None,
    progress: Callable[[dict], None] | None = None,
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
    start1 = None
    if start is not None:
        cols = start.columns
        start1 = WarmStart(
            start.active, None if cols is None else [None if c is None else np.asarray(c)[:n1] for c in cols]
        )
    r1 = solve_contact(K1, f1, op1, ctl1, coarse_solver, options, start=start1, progress=progress, stage="P1")
    cols2 = [P @ c for c in r1.columns] if r1.columns and all(c is not None for c in r1.columns) else None
    r2 = solve_contact(K, f, op, ctl, solver, options, start=WarmStart(r1.active, cols2), progress=progress, stage="P2")
    r2.predictor_iterations = r1.iterations
    r2.history = r1.history + r2.history
    r2.linear_info = [dict(i, stage="P1") for i in r1.linear_info] + [dict(i, stage="P2") for i in r2.linear_info]
    r2.timings = {
        "assembly_s": r1.timings["assembly_s"] + r2.timings["assembly_s"],
        "solve_s": r1.timings["solve_s"] + r2.timings["solve_s"],
        "predictor_s": r1.timings["assembly_s"] + r1.timings["solve_s"],
    }
    return r2
