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

The pieces live in three modules: this one (the registry, ``DirectSolver``, ``AutoSolver``, the
rigid-body modes and the DOF / Dirichlet helpers), :mod:`ropefem.fem.multigrid` (AMG-CG,
p-multigrid, the Chebyshev smoother) and :mod:`ropefem.fem.krylov` (``SolverError``, the
preconditioned CG); every name is importable from here.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import _kernels as _k
from .assembly import node_coordinates
from .krylov import SolverError, _check_system

# re-exported (``x as x``): contact_solvers, tests and bench import these from here, and
# contact_solvers looks up ``solvers._operator`` / ``solvers._smoother_operator`` by name
from .krylov import _operator as _operator
from .krylov import _pcg as _pcg
from .multigrid import AMGCGSolver, PMultigridSolver, p1_to_p2_prolongation
from .multigrid import Chebyshev as Chebyshev
from .multigrid import MatvecChebyshev as MatvecChebyshev
from .multigrid import _csr_levels as _csr_levels
from .multigrid import _smoother_operator as _smoother_operator
from .multigrid import lanczos_lmax as lanczos_lmax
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


# --------------------------------------------------------------------------- helpers


def _node_coords(x) -> np.ndarray:
    """Per-node coordinates (3, nnode) from a skfem vector basis or a (3, nnode) array."""
    if hasattr(x, "mesh") and hasattr(x, "nodal_dofs"):  # a skfem vector basis (doflocs may be disabled)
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
