"""Linear solvers for the elasticity systems: a small registry with a uniform interface.

``get_solver(name, **opts)`` with ``name`` in ``SOLVERS``:

* ``"direct"``  - SuperLU (``scipy.sparse.linalg.splu``); for small systems (< ~6e4 DOFs). The
  matrices are symmetric positive definite, so it factors with a symmetric ordering and
  diagonal pivots (``symmetric=True``, 1.6x faster than partial pivoting at 23 k DOFs) and falls
  back to partial pivoting when that fails or the residual check does not pass.
* ``"amg-cg"``  - CG preconditioned by one pyamg smoothed-aggregation V-cycle (3x3 BSR blocks,
  the six rigid-body modes as near-nullspace ``B``, ``coarse_solver='splu'``: pyamg's default
  ``'pinv'`` coarse solver was measured 20x slower here). The hierarchy is kept and reused as
  the preconditioner for later matrices (Newton iterations, load levels) until the CG
  iteration count grows past ``rebuild_factor`` x the count right after the last setup.
* ``"p-multigrid"`` - for P2 fields: a two-level P2 -> P1 cycle (P1 operator = P^T K P with the
  canonical P1-into-P2 interpolation P) with smoothed aggregation on the P1 level.
* ``"auto"``    - ``direct`` below ``direct_max_dofs`` (default 60 000), else ``amg-cg``.

``Solver.solve(K, f, B=None, x0=None) -> (x, info)``; ``info`` has ``solver``, ``iterations``,
``residuals`` (relative residual history ||r_k|| / ||f||), ``setup_s``, ``solve_s``,
``reused_hierarchy``. A solve that diverges, stagnates, hits ``maxiter`` or meets a singular
matrix raises ``SolverError`` (with ``.residuals``) - it never returns a number.

Dirichlet conditions: ``apply_dirichlet(K, f, dofs, values)`` zeroes the rows and columns of
the fixed DOFs and puts a diagonal back (SPD, same sparsity and 3x3 block pattern, so BSR and
AMG aggregation stay intact even where only some components of a node are fixed);
``skfem.condense`` instead removes DOFs, which breaks the 3x3 blocks of partially fixed nodes.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import _kernels as _k
from .topology import facet_edges

__all__ = [
    "SolverError",
    "get_solver",
    "rigid_body_modes",
    "apply_dirichlet",
    "node_dofs",
    "facet_dofs",
    "SOLVERS",
    "DirectSolver",
    "AMGCGSolver",
    "PMultigridSolver",
    "p1_to_p2_prolongation",
]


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


# --------------------------------------------------------------------------- helpers


def _node_coords(x) -> np.ndarray:
    """Per-node coordinates (3, nnode) from a skfem vector basis or a (3, nnode) array."""
    if hasattr(x, "mesh") and hasattr(x, "nodal_dofs"):  # a skfem vector basis (doflocs may be disabled)
        from ropefem.fem.assembly import node_coordinates

        return node_coordinates(x)
    a = np.asarray(x, dtype=float)
    if a.ndim != 2 or a.shape[0] != 3:
        raise ValueError(f"dof coordinates must have shape (3, ndof/3), got {a.shape}")
    return a


def rigid_body_modes(dof_coords, body: np.ndarray | None = None, *, stacked: bool = False) -> np.ndarray:
    """Rigid-body modes of 3-D elasticity, (ndof, 6): translations x, y, z, rotations about x, y, z.

    dof_coords: skfem P1/P2 vector basis (vertices / edge midpoints) or node coordinates (3, ndof/3) in m,
        for the interleaved DOF order ``3*k + c``.
    body: optional body id per node (ndof/3,) (or per DOF, (ndof,)). Rotations are then taken
        about each body's own centroid (better conditioned, and exact per-body kernels).
    stacked: False -> (ndof, 6): every body's modes share the six columns (what AMG wants: a
        near-nullspace with 6 vectors per aggregate). True -> (ndof, 6*nbodies): column block
        ``6*b:6*b+6`` is body b's modes, zero elsewhere - the exact kernel of a stiffness
        matrix of disconnected bodies (used to test K @ B = 0, or to project out free modes).
    Rotation columns are scaled by 1/(body size) so all columns have comparable norms.
    """
    X = _node_coords(dof_coords)
    nn = X.shape[1]
    if body is None:
        bid = np.zeros(nn, dtype=np.int64)
    else:
        bid = np.asarray(body)
        if bid.shape == (3 * nn,):
            bid = bid[0::3]
        if bid.shape != (nn,):
            raise ValueError(f"body ids must have shape ({nn},) per node or ({3 * nn},) per DOF, got {bid.shape}")
        _, bid = np.unique(bid, return_inverse=True)
    nbody = int(bid.max()) + 1 if nn else 0
    cnt = np.bincount(bid, minlength=nbody).astype(float)
    cen = np.stack([np.bincount(bid, weights=X[c], minlength=nbody) for c in range(3)]) / cnt
    Xc = X - cen[:, bid]
    size = np.sqrt(np.bincount(bid, weights=(Xc**2).sum(0), minlength=nbody) / cnt)
    size[size == 0] = 1.0
    Xc = Xc / size[bid]
    x, y, z = Xc
    one, zero = np.ones(nn), np.zeros(nn)
    # rotation about axis a: u = e_a x (X - c)
    modes = np.array(
        [
            [one, zero, zero],
            [zero, one, zero],
            [zero, zero, one],
            [zero, -z, y],
            [z, zero, -x],
            [-y, x, zero],
        ]
    )  # (6, 3 comps, nn)
    B = modes.transpose(2, 1, 0).reshape(3 * nn, 6)
    if not stacked or nbody <= 1:
        return B
    out = np.zeros((3 * nn, 6 * nbody))
    rows = np.arange(3 * nn)
    b3 = np.repeat(bid, 3)
    for m in range(6):
        out[rows, 6 * b3 + m] = B[:, m]
    return out


def facet_dofs(basis, facets) -> np.ndarray:
    """Every DOF on the given boundary facets (indices, or a ``mesh.boundaries`` name): vertex AND
    edge DOFs of P2, all components - what a clamp must fix. Equals
    ``basis.get_dofs(facets).all()`` (sorted) but works with ``disable_doflocs=True`` bases."""
    m = basis.mesh
    f = np.asarray(m.boundaries[facets] if isinstance(facets, str) else facets)
    ft = m.facets[:, f]
    parts = [np.asarray(basis.nodal_dofs)[:, np.unique(ft)].ravel()]
    ed = np.asarray(basis.edge_dofs)
    if ed.size:
        parts.append(ed[:, np.unique(facet_edges(m, f))].ravel())
    return np.unique(np.concatenate(parts))


def node_dofs(dofs: np.ndarray) -> np.ndarray:
    """All three component DOFs of every node touched by ``dofs`` (interleaved order)."""
    n = np.unique(np.asarray(dofs, dtype=np.int64) // 3)
    return (3 * n[:, None] + np.arange(3)).ravel()


def apply_dirichlet(
    K,
    f: np.ndarray,
    dofs: np.ndarray,
    values: np.ndarray | float | None = None,
    *,
    diag: float | None = None,
    copy: bool = True,
) -> tuple[sp.csr_matrix, np.ndarray]:
    """Impose u[dofs] = values by zeroing rows/columns and putting ``diag`` on the diagonal.

    ``values``: scalar, one per entry of ``dofs`` or a full-length vector (default 0).

    Returns (K_D, f_D) with K_D SPD, the same sparsity (explicit zeros kept, so the 3x3 block
    pattern is intact) and f_D = f - K[:, D] u_D on free rows, ``diag * u_D`` on fixed rows, so the
    solution of K_D u = f_D has u[dofs] = values exactly. ``diag`` defaults to the mean of the
    diagonal entries (keeps the conditioning). Reactions: ``K @ u - f`` with the ORIGINAL K, f.
    """
    K = sp.csr_matrix(K, copy=copy)  # copy=False modifies a CSR K in place (saves memory)
    n = K.shape[0]
    dofs = np.asarray(dofs, dtype=np.int64).ravel()
    D = np.unique(dofs)
    uD = np.zeros(n)
    if values is not None:
        v = np.asarray(values, dtype=float)
        if v.ndim == 0 or v.shape == dofs.shape:
            uD[dofs] = v  # values aligned with ``dofs`` (or one value for all)
        elif v.shape == (n,):
            uD[D] = v[D]  # a full-length vector
        else:
            raise ValueError(f"values must be a scalar, one per dof ({dofs.shape}) or full length ({n})")
    fD = np.array(f, dtype=float) if not uD.any() else np.asarray(f, dtype=float) - K @ uD
    fixed = np.zeros(n, dtype=bool)
    fixed[D] = True
    diagonal = K.diagonal()
    d = float(np.mean(diagonal)) if diag is None else float(diag)
    if not (_k.HAVE_NUMBA and K.has_canonical_format and _k.dirichlet_zero(K, fixed, d)):
        K.data[np.repeat(fixed, np.diff(K.indptr)) | fixed[K.indices]] = 0.0
        K.setdiag(np.where(fixed, d, diagonal))  # diagonal entries exist in an FE pattern
    fD[D] = d * uD[D]
    return K, fD


def _as_bsr(K, blocksize: int):
    if blocksize <= 1:
        return sp.csr_matrix(K)
    if sp.isspmatrix_bsr(K) and K.blocksize == (blocksize, blocksize):
        return K
    return sp.csr_matrix(K).tobsr(blocksize=(blocksize, blocksize))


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


# --------------------------------------------------------------------------- solvers


class DirectSolver:
    """Sparse LU (SuperLU). Keeps the factorisation for repeated solves with the same K."""

    name = "direct"

    def __init__(self, check_rtol: float = 1e-6, symmetric: bool = True, **_ignored: Any):
        self.check_rtol = float(check_rtol)
        self.symmetric = bool(symmetric)
        self._lu: Any = None
        self._K = None

    def _factor(self, K, symmetric: bool):
        # K + K_c is symmetric positive definite: a symmetric ordering (minimum degree on K + K^T)
        # with diagonal pivots factors it in 0.63 s instead of 1.03 s (COLAMD, partial pivoting)
        # at 22,770 DOFs, with 20 % less fill (8.8 M against 10.9 M entries); an ill-conditioned
        # or indefinite matrix falls back to partial pivoting (see solve)
        if symmetric:
            return spla.splu(K, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
        return spla.splu(K)

    def update(self, K, reuse: bool = True) -> None:
        self._lu, self._K = None, None

    def solve(self, K, f, B=None, x0=None) -> tuple[np.ndarray, dict]:
        _check_system(K, f)
        t0 = time.perf_counter()
        nb = float(np.linalg.norm(f)) or 1.0
        pivoting = not self.symmetric
        while True:
            if self._K is not K:
                try:
                    self._lu = self._factor(sp.csc_matrix(K), not pivoting)
                except RuntimeError as exc:  # "Factor is exactly singular"
                    if not pivoting:
                        pivoting = True
                        continue
                    raise SolverError(f"direct solver: {exc} (is every body supported?)") from exc
                self._K = K
            t1 = time.perf_counter()
            x = self._lu.solve(np.asarray(f, dtype=float))
            t2 = time.perf_counter()
            rel = float(np.linalg.norm(K @ x - f)) / nb if np.all(np.isfinite(x)) else float("inf")
            if rel <= self.check_rtol or pivoting:
                break
            pivoting, self._K = True, None  # diagonal pivots were not enough: partial pivoting
        info = {
            "solver": self.name,
            "iterations": 1,
            "residuals": [1.0, rel],
            "setup_s": t1 - t0,
            "solve_s": t2 - t1,
            "reused_hierarchy": False,
            "dofs": int(K.shape[0]),
        }
        if not rel <= self.check_rtol:
            raise SolverError(
                "direct solver: residual check failed - the matrix is singular or "
                "ill-conditioned (rigid-body motion not suppressed?)",
                [1.0, rel],
                info,
            )
        return x, info


def _csr_levels(ml, smoother) -> None:
    """Store every level of a pyamg hierarchy as CSR and set point smoothers on them.

    scipy's BSR kernels are slow for 3x3 blocks (a BSR mat-vec measured 3x a CSR one here, and
    pyamg's block Gauss-Seidel on BSR 9x a CSR Gauss-Seidel sweep); aggregation still used the
    3x3 block graph during setup."""
    from pyamg.relaxation.smoothing import change_smoothers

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
        import pyamg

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


def _operator(K):
    """K as the CG operator: threaded row-split CSR mat-vec (numba) on K's own arrays, else K."""
    if _k.HAVE_NUMBA and sp.isspmatrix_csr(K):
        op = _k.CSRThreaded(K)
        return spla.LinearOperator(K.shape, matvec=op.matvec, dtype=K.dtype)
    return K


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


class AutoSolver:
    """``direct`` up to ``direct_max_dofs`` DOFs (default 60 000); above, ``p-multigrid`` when a
    P2 ``basis=`` is given, else ``amg-cg`` (same options)."""

    name = "auto"

    def __init__(self, direct_max_dofs: int = 60000, **opts: Any):
        self.nmax = int(direct_max_dofs)
        self.opts = opts
        self._impl = None

    def update(self, K, reuse: bool = True) -> None:
        if self._impl is not None:
            self._impl.update(K, reuse)

    def _choice(self, n: int):
        if n <= self.nmax:
            return DirectSolver
        b = self.opts.get("basis")
        if self.opts.get("P") is not None or (
            b is not None and getattr(b.elem, "elem", None) is not None and int(b.elem.elem.maxdeg) == 2
        ):
            return PMultigridSolver
        return AMGCGSolver

    def solve(self, K, f, B=None, x0=None):
        want = self._choice(K.shape[0])
        if not isinstance(self._impl, want):
            self._impl = want(**self.opts)
        x, info = self._impl.solve(K, f, B=B, x0=x0)
        return x, info


SOLVERS: dict[str, Callable[..., Any]] = {
    "direct": DirectSolver,
    "amg-cg": AMGCGSolver,
    "p-multigrid": PMultigridSolver,
    "auto": AutoSolver,
}


def get_solver(name: str, **opts: Any):
    """Solver by name (``SOLVERS``); ``opts`` go to its constructor (e.g. rtol, B, basis)."""
    try:
        cls = SOLVERS[name]
    except KeyError:
        raise ValueError(f"unknown linear solver {name!r}; choose one of {sorted(SOLVERS)}") from None
    return cls(**opts)
