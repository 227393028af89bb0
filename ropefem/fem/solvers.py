"""Linear solvers for the elasticity systems: a small registry with a uniform interface.

``get_solver(name, **opts)`` with ``name`` in ``SOLVERS``:

* ``"direct"``  - SuperLU (``scipy.sparse.linalg.splu``); for small systems (< ~6e4 DOFs).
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
from typing import Any, Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["SolverError", "get_solver", "rigid_body_modes", "apply_dirichlet", "node_dofs",
           "SOLVERS", "DirectSolver", "AMGCGSolver", "PMultigridSolver", "p1_to_p2_prolongation"]


class SolverError(RuntimeError):
    """A linear solve failed (singular, diverging, stagnating or too many iterations)."""

    def __init__(self, message: str, residuals: list[float] | None = None, info: dict | None = None):
        self.residuals = list(residuals or [])
        self.info = dict(info or {})
        tail = ""
        if self.residuals:
            r = self.residuals
            show = r if len(r) <= 8 else r[:4] + ["..."] + r[-3:]
            tail = " | relative residuals: " + ", ".join(x if isinstance(x, str) else f"{x:.3e}" for x in show)
            tail += f" ({len(r) - 1} iterations)"
        super().__init__(message + tail)


# --------------------------------------------------------------------------- helpers

def _node_coords(x) -> np.ndarray:
    """Per-node coordinates (3, nnode) from a skfem vector basis or a (3, nnode) array."""
    if hasattr(x, "doflocs"):
        return np.asarray(x.doflocs)[:, ::3]
    a = np.asarray(x, dtype=float)
    if a.ndim != 2 or a.shape[0] != 3:
        raise ValueError(f"dof coordinates must have shape (3, ndof/3), got {a.shape}")
    return a


def rigid_body_modes(dof_coords, body: np.ndarray | None = None, *, stacked: bool = False) -> np.ndarray:
    """Rigid-body modes of 3-D elasticity, (ndof, 6): translations x, y, z, rotations about x, y, z.

    dof_coords: skfem vector basis (uses ``basis.doflocs``) or node coordinates (3, ndof/3) in m,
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
    size = np.sqrt(np.bincount(bid, weights=(Xc ** 2).sum(0), minlength=nbody) / cnt)
    size[size == 0] = 1.0
    Xc = Xc / size[bid]
    x, y, z = Xc
    one, zero = np.ones(nn), np.zeros(nn)
    # rotation about axis a: u = e_a x (X - c)
    modes = np.array([
        [one, zero, zero], [zero, one, zero], [zero, zero, one],
        [zero, -z, y], [z, zero, -x], [-y, x, zero],
    ])  # (6, 3 comps, nn)
    B = modes.transpose(2, 1, 0).reshape(3 * nn, 6)
    if not stacked or nbody <= 1:
        return B
    out = np.zeros((3 * nn, 6 * nbody))
    rows = np.arange(3 * nn)
    b3 = np.repeat(bid, 3)
    for m in range(6):
        out[rows, 6 * b3 + m] = B[:, m]
    return out


def node_dofs(dofs: np.ndarray) -> np.ndarray:
    """All three component DOFs of every node touched by ``dofs`` (interleaved order)."""
    n = np.unique(np.asarray(dofs, dtype=np.int64) // 3)
    return (3 * n[:, None] + np.arange(3)).ravel()


def apply_dirichlet(K, f: np.ndarray, dofs: np.ndarray, values: np.ndarray | float | None = None,
                    *, diag: float | None = None) -> tuple[sp.csr_matrix, np.ndarray]:
    """Impose u[dofs] = values by zeroing rows/columns and putting ``diag`` on the diagonal.

    ``values``: scalar, one per entry of ``dofs`` or a full-length vector (default 0).

    Returns (K_D, f_D) with K_D SPD, the same sparsity (explicit zeros kept, so the 3x3 block
    pattern is intact) and f_D = f - K[:, D] u_D on free rows, ``diag * u_D`` on fixed rows, so the
    solution of K_D u = f_D has u[dofs] = values exactly. ``diag`` defaults to the mean of the
    diagonal entries (keeps the conditioning). Reactions: ``K @ u - f`` with the ORIGINAL K, f.
    """
    K = sp.csr_matrix(K, copy=True)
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
    fD = np.asarray(f, dtype=float) - K @ uD
    fixed = np.zeros(n, dtype=bool)
    fixed[D] = True
    d = float(np.mean(K.diagonal())) if diag is None else float(diag)
    rows = np.repeat(np.arange(n), np.diff(K.indptr))
    K.data[fixed[rows] | fixed[K.indices]] = 0.0
    K.setdiag(np.where(fixed, d, K.diagonal()))  # diagonal entries exist in an FE pattern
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


def _pcg(A, b, M, x0, rtol: float, maxiter: int, stall_window: int, stall_factor: float,
         div_factor: float) -> tuple[np.ndarray, list[float], str]:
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

    def __init__(self, check_rtol: float = 1e-6, **_ignored: Any):
        self.check_rtol = float(check_rtol)
        self._lu = None
        self._K = None

    def update(self, K, reuse: bool = True) -> None:
        self._lu, self._K = None, None

    def solve(self, K, f, B=None, x0=None) -> tuple[np.ndarray, dict]:
        _check_system(K, f)
        t0 = time.perf_counter()
        if self._K is not K:
            try:
                self._lu = spla.splu(sp.csc_matrix(K))
            except RuntimeError as exc:  # "Factor is exactly singular"
                raise SolverError(f"direct solver: {exc} (is every body supported?)") from exc
            self._K = K
        t1 = time.perf_counter()
        x = self._lu.solve(np.asarray(f, dtype=float))
        t2 = time.perf_counter()
        nb = float(np.linalg.norm(f)) or 1.0
        rel = float(np.linalg.norm(K @ x - f)) / nb if np.all(np.isfinite(x)) else float("inf")
        info = {"solver": self.name, "iterations": 1, "residuals": [1.0, rel], "setup_s": t1 - t0,
                "solve_s": t2 - t1, "reused_hierarchy": False, "dofs": int(K.shape[0])}
        if not rel <= self.check_rtol:
            raise SolverError("direct solver: residual check failed - the matrix is singular or "
                              "ill-conditioned (rigid-body motion not suppressed?)", [1.0, rel], info)
        return x, info


class AMGCGSolver:
    """CG + pyamg smoothed-aggregation V-cycle, 3x3 BSR blocks, rigid-body near-nullspace.

    Options: rtol (1e-8, ||r|| <= rtol ||f||), maxiter (500), max_coarse (1000), blocksize (3),
    coarse_solver ('splu'), strength, smooth, presmoother/postsmoother (pyamg specs),
    reuse (True), rebuild_factor (1.5), stall_window (60), B (default near-nullspace).
    """

    name = "amg-cg"

    def __init__(self, rtol: float = 1e-8, maxiter: int = 500, max_coarse: int = 1000,
                 blocksize: int = 3, coarse_solver: str = "splu", strength: Any = ("symmetric", {"theta": 0.0}),
                 smooth: Any = ("jacobi", {"omega": 4.0 / 3.0, "degree": 1}),
                 presmoother: Any = ("block_gauss_seidel", {"sweep": "symmetric"}),
                 postsmoother: Any = ("block_gauss_seidel", {"sweep": "symmetric"}),
                 improve_candidates: Any = None, reuse: bool = True, rebuild_factor: float = 1.5,
                 stall_window: int = 60, stall_factor: float = 0.9, div_factor: float = 1e6,
                 B: np.ndarray | None = None, **_ignored: Any):
        self.rtol, self.maxiter = float(rtol), int(maxiter)
        self.opts = dict(max_coarse=int(max_coarse), coarse_solver=coarse_solver, strength=strength,
                         smooth=smooth, presmoother=presmoother, postsmoother=postsmoother,
                         improve_candidates=improve_candidates)
        self.blocksize = int(blocksize)
        self.reuse, self.rebuild_factor = bool(reuse), float(rebuild_factor)
        self.stall = (int(stall_window), float(stall_factor), float(div_factor))
        self.B = B
        self.ml = None
        self._base_its: int | None = None
        self._stale = False

    # -- hierarchy
    def setup(self, K, B: np.ndarray | None = None):
        import pyamg

        B = self.B if B is None else B
        bs = self.blocksize if K.shape[0] % max(self.blocksize, 1) == 0 else 1
        A = _as_bsr(K, bs)
        try:
            self.ml = pyamg.smoothed_aggregation_solver(A, B=B, **self.opts)
        except (RuntimeError, np.linalg.LinAlgError) as exc:
            raise SolverError(f"amg-cg: hierarchy setup failed: {exc} (singular matrix? unsupported body?)") from exc
        self._base_its, self._stale = None, False
        return self.ml

    def update(self, K, reuse: bool = True) -> None:
        """Tell the solver K changed; ``reuse=False`` forces a new hierarchy at the next solve."""
        if not reuse:
            self.ml = None

    def solve(self, K, f, B=None, x0=None) -> tuple[np.ndarray, dict]:
        _check_system(K, f)
        f = np.asarray(f, dtype=float)
        t0 = time.perf_counter()
        reused = self.ml is not None and self.reuse and not self._stale and B is None \
            and self.ml.levels[0].A.shape == K.shape
        if not reused:
            self.setup(K, B)
        t1 = time.perf_counter()
        A = self._fine(K, reused)
        x, res, status = self._run(A, f, x0)
        t2 = time.perf_counter()
        setup_s, solve_s = t1 - t0, t2 - t1
        if status != "converged" and reused:  # the old hierarchy no longer fits: rebuild once
            t3 = time.perf_counter()
            self.setup(K, None)
            A = self._fine(K, False)
            t4 = time.perf_counter()
            x, res, status = self._run(A, f, x0)
            setup_s, solve_s, reused = setup_s + t4 - t3, solve_s + time.perf_counter() - t4, False
        its = len(res) - 1
        info = {"solver": self.name, "iterations": its, "residuals": res, "setup_s": setup_s,
                "solve_s": solve_s, "reused_hierarchy": reused, "dofs": int(K.shape[0]),
                "levels": len(self.ml.levels), "operator_complexity": float(self.ml.operator_complexity()),
                "coarse_dofs": int(self.ml.levels[-1].A.shape[0])}
        if status != "converged":
            raise SolverError(f"amg-cg: CG {status} (rtol {self.rtol:g}, maxiter {self.maxiter})", res, info)
        if self._base_its is None:
            self._base_its = its
        elif its > self.rebuild_factor * self._base_its + 2:
            self._stale = True  # rebuild the hierarchy at the next solve
        return x, info

    def _fine(self, K, reused: bool):
        """The operator CG iterates on (the hierarchy's own copy right after a setup)."""
        return _as_bsr(K, self.blocksize) if reused else self.ml.levels[0].A

    def _run(self, A, f, x0):
        M = self.ml.aspreconditioner(cycle="V")
        return _pcg(A, f, M, x0, self.rtol, self.maxiter, *self.stall)


def p1_to_p2_prolongation(basis) -> sp.csr_matrix:
    """Canonical interpolation P (N_P2 x N_P1) of vector P1 fields into vector P2 (interleaved DOFs).

    Vertex DOFs map one to one; an edge DOF is the mean of its two end vertices. Needs a
    ``ElementVector(ElementTetP2())`` basis on a ``MeshTet1``.
    """
    mesh = basis.mesh
    nv = mesh.p.shape[1]
    ndof = basis.N // 3
    ed = np.asarray(basis.edge_dofs)[0] // 3  # scalar index of each edge's DOF
    rows = np.concatenate([np.arange(nv), ed, ed])
    cols = np.concatenate([np.arange(nv), mesh.edges[0], mesh.edges[1]])
    vals = np.concatenate([np.ones(nv), np.full(2 * ed.shape[0], 0.5)])
    Ps = sp.csr_matrix((vals, (rows, cols)), shape=(ndof, nv))
    return sp.kron(Ps, sp.identity(3), format="csr")


class PMultigridSolver(AMGCGSolver):
    """P2 -> P1 two-level preconditioner with SA-AMG on the P1 level, inside CG.

    One cycle: ``nu`` pre-smoothing steps (Chebyshev/Jacobi on the P2 operator), coarse correction
    P (A_1^-1 approx) P^T r with A_1 = P^T K P solved by one SA V-cycle, ``nu`` post-smoothing
    steps. Needs ``basis=`` (the P2 vector basis) at construction or ``P=`` (the prolongation).
    """

    name = "p-multigrid"

    def __init__(self, basis=None, P: sp.spmatrix | None = None, smoother_degree: int = 2, **opts: Any):
        super().__init__(**opts)
        self.P = P if P is not None else (p1_to_p2_prolongation(basis) if basis is not None else None)
        self.degree = int(smoother_degree)
        self.Bc = None

    def setup(self, K, B: np.ndarray | None = None):
        if self.P is None:
            raise SolverError("p-multigrid needs basis= or P= (the P1->P2 interpolation)")
        B = self.B if B is None else B
        P = self.P
        self.A = sp.csr_matrix(K)
        A1 = (P.T @ self.A @ P).tocsr()
        # P2 vertex DOFs are the P1 DOFs: the coarse near-nullspace is B at the vertex rows
        Bc = None
        if B is not None:
            nv3 = P.shape[1]
            Bc = np.asarray(B)[:nv3]
        self.coarse = AMGCGSolver(**{**self.opts, "blocksize": self.blocksize})
        self.coarse.setup(A1, Bc)
        self.ml = self.coarse.ml
        self.dinv = 1.0 / self.A.diagonal()
        # spectral bound of D^-1 A for Chebyshev (a few power iterations)
        rng = np.random.default_rng(0)
        v = rng.standard_normal(self.A.shape[0])
        for _ in range(12):
            v = self.dinv * (self.A @ v)
            v /= np.linalg.norm(v)
        self.lmax = 1.1 * float(v @ (self.dinv * (self.A @ v)))
        self._base_its, self._stale = None, False
        return self.ml

    def _smooth(self, A, x, b):
        # Chebyshev polynomial in D^-1 A over [lmax/30, lmax] (Adams et al., 2003)
        lmax = self.lmax
        lmin = lmax / 30.0
        theta, delta = 0.5 * (lmax + lmin), 0.5 * (lmax - lmin)
        sigma = theta / delta
        rho = 1.0 / sigma
        r = self.dinv * (b - A @ x)
        d = r / theta
        for _ in range(self.degree):
            x = x + d
            r = r - self.dinv * (A @ d)
            rho_new = 1.0 / (2.0 * sigma - rho)
            d = rho_new * rho * d + 2.0 * rho_new / delta * r
            rho = rho_new
        return x

    def _run(self, A, f, x0):
        P = self.P
        PT = P.T.tocsr()
        Mc = self.ml.aspreconditioner(cycle="V")

        def apply(r):
            x = self._smooth(A, np.zeros_like(r), r)
            rc = PT @ (r - A @ x)
            x = x + P @ Mc.matvec(rc)
            return self._smooth(A, x, r)

        M = spla.LinearOperator(A.shape, matvec=apply, dtype=float)
        return _pcg(A, f, M, x0, self.rtol, self.maxiter, *self.stall)

    def _fine(self, K, reused: bool):
        self.A = sp.csr_matrix(K)
        return self.A

    def solve(self, K, f, B=None, x0=None):
        x, info = super().solve(K, f, B=B, x0=x0)
        info["solver"] = self.name
        return x, info


class AutoSolver:
    """``direct`` below ``direct_max_dofs`` DOFs, else ``amg-cg`` (same options)."""

    name = "auto"

    def __init__(self, direct_max_dofs: int = 60000, **opts: Any):
        self.nmax = int(direct_max_dofs)
        self.opts = opts
        self._impl = None

    def update(self, K, reuse: bool = True) -> None:
        if self._impl is not None:
            self._impl.update(K, reuse)

    def solve(self, K, f, B=None, x0=None):
        want = DirectSolver if K.shape[0] <= self.nmax else AMGCGSolver
        if not isinstance(self._impl, want):
            self._impl = want(**self.opts)
        return self._impl.solve(K, f, B=B, x0=x0)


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
