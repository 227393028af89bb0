"""Iterative solvers of the elasticity systems: CG preconditioned by smoothed-aggregation AMG
(``AMGCGSolver``, registered as ``"amg-cg"``) and by a P2 -> P1 two-level cycle with AMG on the
P1 level (``PMultigridSolver``, ``"p-multigrid"``), and the Chebyshev smoother of that cycle.

The options and the reuse policy are described in :mod:`ropefem.fem.solvers` (the registry,
which re-exports every name here); ``ropefem.fem.contact_solvers`` builds its body-aware AMG from
the same pieces (``_csr_levels``, ``MatvecChebyshev``, ``_smoother_operator``).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import _kernels as _k
from .krylov import SolverError, _check_system, _operator, _pcg

__all__ = [
    "AMGCGSolver",
    "PMultigridSolver",
    "p1_to_p2_prolongation",
    "lanczos_lmax",
    "MatvecChebyshev",
    "Chebyshev",
]


def _as_bsr(K, blocksize: int):
    if blocksize <= 1:
        return sp.csr_matrix(K)
    if sp.isspmatrix_bsr(K) and K.blocksize == (blocksize, blocksize):
        return K
    return sp.csr_matrix(K).tobsr(blocksize=(blocksize, blocksize))


def _csr_levels(ml, smoother) -> None:
    """Store every level of a pyamg hierarchy as CSR and set point smoothers on them.

    scipy's BSR kernels are slow for 3x3 blocks (a BSR mat-vec measured 3x a CSR one here, and
    pyamg's block Gauss-Seidel on BSR 9x a CSR Gauss-Seidel sweep); aggregation still used the
    3x3 block graph during setup."""
    from pyamg.relaxation.smoothing import change_smoothers  # lazy, as in krylov._pcg: pyamg ~0.45 s to import

    for lvl in ml.levels:
        lvl.A = sp.csr_matrix(lvl.A)
        if hasattr(lvl, "P"):
            lvl.P = sp.csr_matrix(lvl.P)
            lvl.R = sp.csr_matrix(lvl.R)
    if isinstance(smoother, list):  # [presmoother, postsmoother]
        change_smoothers(ml, smoother[0], smoother[1])
    else:
        change_smoothers(ml, smoother, smoother)


class AMGCGSolver:
    """CG + pyamg smoothed-aggregation V-cycle, 3x3 blocks, rigid-body near-nullspace.

    Options: rtol (1e-8: ||r|| <= rtol ||f||), maxiter (500), max_coarse (3000), max_levels (None:
    2 levels - one aggregation step and a sparse LU of the coarse level - up to
    ``two_level_max_dofs`` = 400 000 rows, else up to 10 levels), blocksize (3),
    coarse_solver ('splu'), strength, smooth (pyamg specs; default Jacobi prolongation smoothing
    with Gershgorin 'local' weights - no eigenvalue estimate, setup -45 % here), smoother (symmetric Gauss-Seidel on
    CSR levels), reuse (True), rebuild_factor (1.5), stall_window (60), B (near-nullspace,
    e.g. ``rigid_body_modes(basis)``; rows of Dirichlet DOFs may be zeroed).
    """

    name = "amg-cg"

    def __init__(
        self,
        rtol: float = 1e-8,
        maxiter: int = 500,
        max_coarse: int = 3000,
        max_levels: int | None = None,
        two_level_max_dofs: int = 400_000,
        blocksize: int = 3,
        coarse_solver: str = "splu",
        strength: Any = ("symmetric", {"theta": 0.0}),
        smooth: Any = ("jacobi", {"omega": 4.0 / 3.0, "degree": 1, "weighting": "local"}),
        smoother: Any = ("gauss_seidel", {"sweep": "symmetric"}),
        improve_candidates: Any = None,
        reuse: bool = True,
        rebuild_factor: float = 1.5,
        stall_window: int = 60,
        stall_factor: float = 0.9,
        div_factor: float = 1e6,
        B: np.ndarray | None = None,
        **_ignored: Any,
    ):
        self.rtol, self.maxiter = float(rtol), int(maxiter)
        self.opts = dict(
            max_coarse=int(max_coarse),
            coarse_solver=coarse_solver,
            strength=strength,
            smooth=smooth,
            improve_candidates=improve_candidates,
        )
        self.smoother = smoother
        self.max_levels, self.two_level_max = max_levels, int(two_level_max_dofs)
        self.blocksize = int(blocksize)
        self.reuse, self.rebuild_factor = bool(reuse), float(rebuild_factor)
        self.stall = (int(stall_window), float(stall_factor), float(div_factor))
        self.B = B
        self.ml: Any = None
        self._base_its: int | None = None
        self._stale = False

    def _build_amg(self, K, B):
        import pyamg  # lazy, as in krylov._pcg: pyamg ~0.45 s to import, unused by direct-only runs

        bs = self.blocksize if K.shape[0] % max(self.blocksize, 1) == 0 else 1
        # the second aggregation step (6 candidates per aggregate, dense coarse graph) coarsened
        # ~50x here and doubled the CG iterations (P1 124k DOFs: 31 vs 16; p-multigrid at 483k
        # P2 DOFs: 36 vs 18): stop after one coarsening while the coarse LU stays small
        levels = self.max_levels or (2 if K.shape[0] <= self.two_level_max else 10)
        try:
            ml = pyamg.smoothed_aggregation_solver(_as_bsr(K, bs), B=B, max_levels=levels, **self.opts)
        except (RuntimeError, np.linalg.LinAlgError, ValueError) as exc:
            raise SolverError(
                f"{self.name}: hierarchy setup failed: {exc} (singular matrix? unsupported body?)"
            ) from exc
        _csr_levels(ml, self.smoother)
        return ml

    # -- hierarchy
    def setup(self, K, B: np.ndarray | None = None):
        self.ml = self._build_amg(K, self.B if B is None else B)
        self._base_its, self._stale = None, False
        return self.ml

    def update(self, K, reuse: bool = True) -> None:
        """Tell the solver K changed; ``reuse=False`` forces a new hierarchy at the next solve."""
        if not reuse:
            self.ml = None

    def solve(self, K, f, B=None, x0=None) -> tuple[np.ndarray, dict]:
        _check_system(K, f)
        f = np.asarray(f, dtype=float)
        K = K if getattr(K, "format", None) == "csr" else sp.csr_matrix(K)  # keep identity: reuse checks
        t0, c0 = time.perf_counter(), time.process_time()
        reused = self.ml is not None and self.reuse and not self._stale and B is None and self._shape == K.shape
        if not reused:
            self.setup(K, B)
            self._shape = K.shape
        t1, c1 = time.perf_counter(), time.process_time()
        x, res, status = self._run(K, f, x0, reused)
        t2, c2 = time.perf_counter(), time.process_time()
        setup_s, solve_s, setup_c, solve_c = t1 - t0, t2 - t1, c1 - c0, c2 - c1
        if status != "converged" and reused:  # the old hierarchy no longer fits: rebuild once
            t3, c3 = time.perf_counter(), time.process_time()
            self.setup(K, None)
            t4, c4 = time.perf_counter(), time.process_time()
            x, res, status = self._run(K, f, x0, False)
            setup_s, solve_s, reused = setup_s + t4 - t3, solve_s + time.perf_counter() - t4, False
            setup_c, solve_c = setup_c + c4 - c3, solve_c + time.process_time() - c4
        its = len(res) - 1
        info = {
            "solver": self.name,
            "iterations": its,
            "residuals": res,
            "setup_s": setup_s,
            "solve_s": solve_s,
            "setup_cpu_s": setup_c,
            "solve_cpu_s": solve_c,
            "threads": _k.num_threads() if _k.HAVE_NUMBA else 1,
            "reused_hierarchy": reused,
            "dofs": int(K.shape[0]),
            "levels": [int(lv.A.shape[0]) for lv in self.ml.levels],
            "operator_complexity": float(self.ml.operator_complexity()),
        }
        if status != "converged":
            raise SolverError(f"{self.name}: CG {status} (rtol {self.rtol:g}, maxiter {self.maxiter})", res, info)
        if self._base_its is None:
            self._base_its = its
        elif its > self.rebuild_factor * self._base_its + 2:
            self._stale = True  # rebuild the hierarchy at the next solve
        return x, info

    _shape = None

    def _run(self, K, f, x0, reused: bool):
        M = self.ml.aspreconditioner(cycle="V")
        return _pcg(_operator(K), f, M, x0, self.rtol, self.maxiter, *self.stall)


def p1_to_p2_prolongation(basis, scalar: bool = False) -> sp.csr_matrix:
    """Canonical interpolation P (N_P2 x N_P1) of vector P1 fields into vector P2 (interleaved DOFs).

    Vertex DOFs map one to one; an edge DOF is the mean of its two end vertices. Needs a
    ``ElementVector(ElementTetP2())`` basis on a ``MeshTet1`` (vertex DOFs first, as skfem numbers).
    """
    mesh = basis.mesh
    nv = np.asarray(basis.nodal_dofs).shape[1]  # vertices (MeshTet2.p also holds the edge nodes)
    nd = np.asarray(basis.nodal_dofs)
    if not np.array_equal(nd[0], 3 * np.arange(nv)):
        raise ValueError("p-multigrid: expected vertex DOFs 3*v + c first (skfem ElementVector(ElementTetP2))")
    ndof = basis.N // 3
    ed = np.asarray(basis.edge_dofs)[0] // 3  # scalar index of each edge's DOF
    rows = np.concatenate([np.arange(nv), ed, ed])
    cols = np.concatenate([np.arange(nv), mesh.edges[0], mesh.edges[1]])
    vals = np.concatenate([np.ones(nv), np.full(2 * ed.shape[0], 0.5)])
    Ps = sp.csr_matrix((vals, (rows, cols)), shape=(ndof, nv))
    if scalar:  # the node-level (N_P2/3 x N_P1/3) interpolation
        return Ps
    return sp.kron(Ps, sp.identity(3), format="csr")


def _smoother_operator(A, dtype):
    """Copy of A in ``dtype`` for the smoothing mat-vecs: a threaded 3x3-block (BSR) operator
    when numba is available (40 bytes per block in float32 against 72 in CSR, and both cores),
    else a scipy CSR copy."""
    if isinstance(A, _k.BSR3):
        return A if A.dtype == dtype else A.astype(dtype)
    if _k.HAVE_NUMBA and A.shape[0] % 3 == 0:
        return _k.BSR3.from_csr(sp.csr_matrix(A), dtype)
    return A if A.dtype == dtype else A.astype(dtype)


def lanczos_lmax(matvec, dh: np.ndarray, steps: int, dtype) -> float:
    """Largest Ritz value of D^-1/2 A D^-1/2 after ``steps`` Lanczos steps, A given by its mat-vec
    ``matvec(x)``, ``dh`` = diag(A)^-1/2, vectors kept in ``dtype`` (a lower bound of
    lambda_max(D^-1 A); converges much faster than the power method - which under-estimated it
    by 15 % after 10 steps on a P2 mesh here and made the Chebyshev smoother diverge)."""
    n = dh.size
    v = np.random.default_rng(0).standard_normal(n).astype(dtype)
    v /= np.linalg.norm(v)
    v_old = np.zeros(n, dtype=dtype)
    alpha, beta = [], []
    b = 0.0
    for _ in range(min(steps, n)):
        w = dh * matvec(dh * v) - b * v_old
        a = float(w @ v)
        w -= a * v
        alpha.append(a)
        b = float(np.linalg.norm(w))
        if b < 1e-12 * abs(a):
            break
        beta.append(b)
        v_old, v = v, (w / b).astype(dtype)
    T = np.diag(alpha) + np.diag(beta[: len(alpha) - 1], 1) + np.diag(beta[: len(alpha) - 1], -1)
    return float(np.linalg.eigvalsh(T)[-1])


class MatvecChebyshev:
    """Chebyshev smoother in D^-1 A on [lmax/ratio, lmax] for any mat-vec ``matvec(x)`` with the
    diagonal ``diag`` of A (e.g. Adams, Brezina, Hu & Tuminaro 2003, J. Comput. Phys. 188: 593-610,
    "Parallel multigrid smoothing: polynomial versus Gauss-Seidel"); lmax = 1.1 x the largest
    Ritz value after ``power_its`` Lanczos steps (vectors in ``dtype``).  ``who`` names the solver
    in the error for a non-positive diagonal."""

    def __init__(
        self,
        matvec,
        diag: np.ndarray,
        degree: int = 2,
        ratio: float = 30.0,
        dtype=np.float64,
        power_its: int = 12,
        who: str = "smoother",
    ):
        if np.any(diag <= 0):
            raise SolverError(f"{who}: non-positive diagonal entry (matrix not SPD)")
        self._matvec = matvec
        self.dinv = (1.0 / diag).astype(dtype)
        self.degree, self.dtype = int(degree), dtype
        self.lmax_ritz = lanczos_lmax(self.mv, (1.0 / np.sqrt(diag)).astype(dtype), power_its, dtype)
        self.lmax = 1.1 * self.lmax_ritz  # Ritz values approach lmax from below
        self.lmin = self.lmax / ratio

    def mv(self, x):
        return self._matvec(x)

    def __call__(self, x, b, residual: bool = False):
        """Apply ``degree`` Chebyshev steps to A x = b from x (None = zero initial guess).

        ``residual=True`` also returns b - A x of the result (kept by the recurrence, so it
        costs no extra mat-vec)."""
        mv, dinv = self.mv, self.dinv
        theta, delta = 0.5 * (self.lmax + self.lmin), 0.5 * (self.lmax - self.lmin)
        sigma = theta / delta
        rho = 1.0 / sigma
        res = b.copy() if x is None else b - mv(x)  # unscaled residual b - A x
        d = (dinv * res) / theta
        x = d.copy() if x is None else x + d
        for k in range(self.degree):
            if k == self.degree - 1:
                if residual:
                    res -= mv(d)
                break
            res -= mv(d)
            rho_new = 1.0 / (2.0 * sigma - rho)
            d = (rho_new * rho) * d + (2.0 * rho_new / delta) * (dinv * res)
            rho = rho_new
            x = x + d
        return (x, res) if residual else x


class Chebyshev(MatvecChebyshev):
    """:class:`MatvecChebyshev` on a sparse matrix A.

    ``dtype=float32`` keeps a single-precision copy of A for the smoothing mat-vecs (8 instead of 12
    bytes per stored entry); the outer CG stays in float64, so only the preconditioner is rounded.
    """

    def __init__(self, A, degree: int = 2, ratio: float = 30.0, dtype=np.float64, power_its: int = 12):
        self.A = _smoother_operator(A, dtype)
        super().__init__(None, A.diagonal(), degree, ratio, dtype, power_its, who="p-multigrid")

    def mv(self, x):  # reads self.A at call time: PMultigridSolver swaps in a refreshed copy
        return self.A @ x


class PMultigridSolver(AMGCGSolver):
    """CG preconditioned by a P2 -> P1 two-level cycle with SA-AMG on the P1 level.

    One application to r: x = S(0, r) (Chebyshev, ``smoother_degree`` mat-vecs on the P2 operator),
    x += P M1 P^T (r - K x) with M1 one SA V-cycle for the Galerkin P1 operator A1 = P^T K P (for
    plain elasticity A1 equals the P1 stiffness on the same mesh: P1 is a subspace of P2), then
    x = S(x, r) (symmetric, so CG applies). Needs ``basis=`` (the P2 vector basis) or ``P=``.
    ``precond_dtype`` ('float32' default) is the precision of the smoother's copy of K.

    Compiled path (numba and ``basis=``): A1 = P^T K P by a compiled 3x3-block Galerkin product
    read straight from K's CSR arrays, the smoother on a float32 3x3-block (BSR) copy of K, CG on
    K itself, all mat-vecs threaded by rows (``ROPEFEM_THREADS``; bit-identical for any count).
    (Renumbering the nodes along a Morton curve for the mat-vecs was tried: no measurable gain
    at 0.93 M DOFs - the 480 MB L3 cache holds x - so K keeps the basis's numbering.)
    """

    name = "p-multigrid"

    def __init__(
        self,
        basis=None,
        P: sp.spmatrix | None = None,
        smoother_degree: int = 2,
        precond_dtype: str = "float32",
        smoother_ratio: float = 10.0,
        **opts: Any,
    ):
        super().__init__(**opts)
        self.ratio = float(smoother_ratio)
        self.Ps = p1_to_p2_prolongation(basis, scalar=True) if (P is None and basis is not None) else None
        self.P = (
            P if P is not None else (sp.kron(self.Ps, sp.identity(3), format="csr") if self.Ps is not None else None)
        )
        self.degree = int(smoother_degree)
        self.dtype = np.dtype(precond_dtype).type
        self.smoothP2: Chebyshev | None = None
        self._K_smoothed = None

    def setup(self, K, B: np.ndarray | None = None):
        if self.P is None:
            raise SolverError("p-multigrid needs basis= or P= (the P1->P2 interpolation)")
        B = self.B if B is None else B
        P = self.P
        self.PT = P.T.tocsr()
        if _k.HAVE_NUMBA and self.Ps is not None:
            A1 = _k.galerkin(K, self.Ps)  # compiled 3x3-block P^T K P (BSR)
        else:
            A1 = (self.PT @ K @ P).tocsr()
        Bc = None if B is None else np.asarray(B)[: P.shape[1]]  # P2 vertex rows = P1 DOFs
        self.ml = self._build_amg(A1, Bc)
        self.smoothP2 = Chebyshev(K, self.degree, ratio=self.ratio, dtype=self.dtype)
        self._K_smoothed = K
        self._base_its, self._stale = None, False
        return self.ml

    def _run(self, K, f, x0, reused: bool):
        if reused and K is not self._K_smoothed:  # keep the coarse hierarchy, refresh the fine smoother's copy
            old = self.smoothP2
            self.smoothP2 = Chebyshev.__new__(Chebyshev)
            self.smoothP2.__dict__.update(old.__dict__)
            self.smoothP2.A = None  # free the old copy first
            self.smoothP2.A = _smoother_operator(K, self.dtype)
            self.smoothP2.dinv = (1.0 / K.diagonal()).astype(self.dtype)
        self._K_smoothed = K
        S, P, PT, dt = self.smoothP2, self.P, self.PT, self.dtype
        Mc = self.ml.aspreconditioner(cycle="V")

        def apply(r):
            r = r.astype(dt)
            x, res = S(None, r, residual=True)
            x = x + (P @ Mc.matvec(PT @ res.astype(np.float64))).astype(dt)
            return S(x, r).astype(np.float64)

        M = spla.LinearOperator(K.shape, matvec=apply, dtype=float)
        return _pcg(_operator(K), f, M, x0, self.rtol, self.maxiter, *self.stall)

    def solve(self, K, f, B=None, x0=None):
        x, info = super().solve(K, f, B=B, x0=x0)
        info["solver"] = self.name
        return x, info
