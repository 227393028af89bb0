"""What every linear solver of the FE stage shares: the failure type ``SolverError``, the system
check, and the preconditioned CG with stagnation and divergence stops plus its threaded operator.

It sits below :mod:`ropefem.fem.solvers` (the registry, which re-exports these names),
:mod:`ropefem.fem.multigrid` (AMG-CG, p-multigrid) and :mod:`ropefem.fem.contact_solvers`, so that
both the registry and the iterative solvers can use it without importing each other.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import _kernels as _k

__all__ = ["SolverError"]


class SolverError(RuntimeError):
    """A linear solve failed (singular, diverging, stagnating or too many iterations)."""

    def __init__(self, message: str, residuals: list[float] | None = None, info: dict | None = None):
        self.residuals = list(residuals or [])
        self.info = dict(info or {})
        tail = ""
        if self.residuals:
            r = self.residuals
            show: list[Any] = r if len(r) <= 8 else [*r[:4], "...", *r[-3:]]
            tail = " | relative residuals: " + ", ".join(x if isinstance(x, str) else f"{x:.3e}" for x in show)
            tail += f" ({len(r) - 1} iterations)"
        super().__init__(message + tail)


def _check_system(K, f) -> None:
    if K.shape[0] != K.shape[1] or K.shape[0] != np.shape(f)[0]:
        raise ValueError(f"matrix {K.shape} and right-hand side {np.shape(f)} do not match")
    if not np.all(np.isfinite(f)):
        raise SolverError("right-hand side contains NaN/inf")


class _Stop(Exception):
    pass


def _pcg(
    A, b, M, x0, rtol: float, maxiter: int, stall_window: int, stall_factor: float, div_factor: float
) -> tuple[np.ndarray | None, list[float], str]:
    """Preconditioned CG (pyamg's) with relative residual history and stagnation/divergence stops.

    Returns (x, relative residuals, status) with status 'converged', 'maxiter', 'stagnated',
    'diverged' or 'breakdown'.
    """
    # imported here, not at the top: pyamg costs ~0.45 s to import and a run that only ever
    # uses the direct solver (every system below ``direct_max_dofs``) never loads it
    from pyamg.krylov import cg

    nb = float(np.linalg.norm(b))
    if nb == 0.0:
        return np.zeros_like(b), [0.0], "converged"
    res: list[float] = []
    state = {"status": "converged"}

    def cb(_x):
        r = res[-1]
        if not np.isfinite(r) or r > div_factor * res[0]:
            state["status"] = "diverged"
            raise _Stop
        k = len(res) - 1
        if k >= stall_window and r > stall_factor * min(res[: k - stall_window + 1]):
            state["status"] = "stagnated"
            raise _Stop

    try:
        with warnings.catch_warnings(record=True) as caught:  # pyamg warns on an indefinite preconditioner
            warnings.simplefilter("always")
            x, flag = cg(A, b, x0=x0, tol=rtol, maxiter=maxiter, M=M, callback=cb, residuals=res)
    except _Stop:
        return None, [r / nb for r in res], state["status"]
    rel = [r / nb for r in res]
    if flag > 0:
        return x, rel, "maxiter"
    if flag < 0 or not np.all(np.isfinite(x)):
        why = "; ".join(str(w.message).strip() for w in caught) or "non-finite iterate"
        return x, rel, f"breakdown ({why}: singular or indefinite system?)"
    # pyamg's CG tracks a recursive residual: confirm with the true one
    rt = float(np.linalg.norm(b - A @ x)) / nb
    if rt > 10 * rtol:
        rel.append(rt)
        return x, rel, "stagnated"
    return x, rel, "converged"


def _operator(K):
    """K as the CG operator: threaded row-split CSR mat-vec (numba) on K's own arrays, else K."""
    if _k.HAVE_NUMBA and sp.isspmatrix_csr(K):
        op = _k.CSRThreaded(K)
        return spla.LinearOperator(K.shape, matvec=op.matvec, dtype=K.dtype)
    return K
