"""Iterative solver for elasticity with penalty contact between many bodies: body-aware AMG.

Why plain smoothed aggregation fails here.  The strength-of-connection graph of K + K_c
(K_c = penalty contact stiffness, ~10 E h per contact point, as stiff as the elements) links
neighbouring wires, so aggregates straddle two bodies.  On such an aggregate the near-nullspace
(six rigid-body modes) forces both wires to move as ONE rigid piece, but the low-energy motions
of a strand are the wires sliding and bending against each other (frictionless contact resists
only the normal gap): the coarse space cannot represent them and CG stalls.  Measured on the
coarse 1x36 model (P1, 80 952 DOFs, 323 pairs): 143 CG iterations with standard SA against 15
without contact.

The fix: aggregate each body on its own (strength entries between different bodies are
dropped before aggregation), keep the rigid-body modes as near-nullspace, and let the contact
coupling reach the coarse level through the Galerkin product P^T (K + K_c) P.  Same 80 952-DOF
system: 15 CG iterations, i.e. what plain elasticity needs.  This is the classical remedy for
multi-body problems (aggregation that respects the sub-domain / body structure, e.g. Adams 2004,
"Algebraic multigrid methods for constrained linear systems with applications to contact
problems in solid mechanics", Numer. Linear Algebra Appl. 11: 141-153; Wiesner et al. 2021,
"Algebraic multigrid methods for saddle point systems arising from mortar contact
formulations", IJNME 122: 3749-3779).

For P2 fields the same aggregation sits under FE-core's P2 -> P1 two-level cycle: a Chebyshev
smoother on the P2 operator, the Galerkin P1 operator A1 = P^T K_t P, and the body-aware SA
on A1 (``solvers.PMultigridSolver`` with a different coarse hierarchy).

Reuse across Newton steps (the active set, hence K_t, changes every step): the aggregates and
the tentative prolongator depend only on the mesh graph and are built once; for a new matrix
the policy ``refresh`` decides what is redone:

* ``"coarse"`` (default): the Galerkin operators (P1 level, SA coarse level and its sparse LU)
  and the fine smoother, keeping the smoothed prolongator - the preconditioner is then exact for
  the new operator's coarse space at a fraction of a full setup;
* ``"stale"``: nothing (CG on the new K_t with the old SPD preconditioner still converges to
  the new solution, only more slowly), rebuilt when the iteration count passes
  ``rebuild_factor`` x the count after the last setup;
* ``"full"``: a complete setup.

The solution is always that of the operator passed to ``solve`` (CG with the true K_t); the
reuse only changes the iteration count.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import solvers as _sv
from .solvers import MatvecChebyshev, SolverError, _check_system, _csr_levels, _pcg, p1_to_p2_prolongation

__all__ = ["ContactAMGSolver", "SumMatrix", "body_aggregates", "node_bodies"]


class SumMatrix:
    """``base + low`` as an operator without forming the sum: the elastic matrix (built once,
    ~80 entries per row for P2) plus the contact stiffness of the current active set (nonzero
    only on the DOFs of the active contact points). Forming K + K_c, its Dirichlet copy, its
    float32 copy and P^T (K + K_c) P anew at every Newton step cost as much as the CG
    iterations of a loose step on the P2 1x36 model; with the split only the small part changes."""

    format = "sum"

    def __init__(self, base: sp.spmatrix, low: sp.spmatrix):
        if base.shape != low.shape:
            raise ValueError(f"SumMatrix: shapes {base.shape} and {low.shape} differ")
        self.base, self.low = base, low
        self.shape, self.dtype = base.shape, base.dtype
        self._sum = None

    def __matmul__(self, x):
        return self.base @ x + self.low @ x

    dot = __matmul__

    def diagonal(self) -> np.ndarray:
        return self.base.diagonal() + self.low.diagonal()

    def astype(self, dtype) -> SumMatrix:
        return SumMatrix(self.base.astype(dtype), self.low.astype(dtype))

    def tocsr(self) -> sp.csr_matrix:
        """The summed CSR matrix (formed once, for solvers that need the entries)."""
        if self._sum is None:
            self._sum = (self.base + self.low).tocsr()
        return self._sum

    def tocsc(self) -> sp.csc_matrix:
        return self.tocsr().tocsc()


def _fast(A, dtype):
    """A fast mat-vec operator for a CSR matrix: FE-core's threaded kernels when available
    (``solvers._smoother_operator`` / ``solvers._operator``), else the scipy matrix itself."""
    if dtype == np.float64:
        f = getattr(_sv, "_operator", None)
        return f(A) if f is not None and sp.issparse(A) else A
    f = getattr(_sv, "_smoother_operator", None)
    if f is not None and sp.issparse(A):
        return f(A, dtype)
    return A if A.dtype == dtype else A.astype(dtype)


def _as_op_input(K):
    if isinstance(K, SumMatrix):
        return K
    return K if getattr(K, "format", None) == "csr" else sp.csr_matrix(K)


def node_bodies(element_nodes: np.ndarray, body_elem: np.ndarray, n_nodes: int) -> np.ndarray:
    """Body id of every mesh vertex (n_nodes,) from the element connectivity (4, nelem) and the
    body id of each element; vertices must not be shared between bodies (``separate_bodies``)."""
    nb = np.full(n_nodes, -1, dtype=np.int64)
    nb[np.asarray(element_nodes)] = np.asarray(body_elem)[None, :]
    return nb


def body_aggregates(
    A: sp.spmatrix, node_body: np.ndarray, theta: float = 0.0, blocksize: int = 3, radius: int = 1
) -> sp.csr_matrix:
    """Smoothed-aggregation aggregates (n_nodes x n_aggregates) that never cross a body boundary.

    Symmetric strength of connection of the 3x3-block graph of ``A`` (pyamg, ``theta``), with
    every entry between nodes of different bodies removed, then pyamg's standard aggregation.
    Nodes without a strong neighbour (Dirichlet rows) stay unaggregated (zero rows: the
    smoother handles them)."""
    import pyamg

    Ab = sp.csr_matrix(A).tobsr(blocksize=(blocksize, blocksize))
    C = pyamg.strength.symmetric_strength_of_connection(Ab, theta=theta).tocoo()
    nb = np.asarray(node_body)
    if nb.shape != (C.shape[0],):
        raise ValueError(f"node_body must have one entry per node ({C.shape[0]}), got {nb.shape}")
    keep = nb[C.row] == nb[C.col]
    C = sp.csr_matrix((C.data[keep], (C.row[keep], C.col[keep])), shape=C.shape)
    for _ in range(int(radius) - 1):  # distance-r graph: larger aggregates, smaller coarse level
        C = sp.csr_matrix(abs(C) @ abs(C))
    AggOp, _ = pyamg.aggregation.standard_aggregation(C)
    return sp.csr_matrix(AggOp)


class ContactAMGSolver:
    """CG preconditioned by body-aware smoothed aggregation (P1) or P2 -> P1 p-multigrid over it.

    Parameters: ``node_body`` (body id per P1 node = mesh vertex, required), ``B`` (near-nullspace
    on the P1 DOFs or the full P2 DOFs, e.g. ``rigid_body_modes(basis)``), ``P`` or ``basis`` for
    P2 (the P1 -> P2 interpolation; without them the matrix is treated as P1), rtol (1e-8),
    maxiter (500), theta (0: strength threshold), refresh ('coarse' | 'stale' | 'full'),
    rebuild_factor (1.5), max_coarse (3000), two-level (one aggregation step + sparse LU)
    up to ``two_level_max_dofs`` P1 rows, smoother_degree (2: Chebyshev on P2), precond_dtype
    ('float32': the P2 smoother's copy of K), smoother (P1 level: symmetric Gauss-Seidel),
    aggregate_radius (None: distance-1 aggregates up to 120 k P1 rows, distance-2 above - keeps
    the coarse LU small), keep_coarse_lu (False: re-factor the coarse level at each refresh),
    max_levels (None: 2 up to ``two_level_max_dofs``).

    ``solve(K, f, B=None, x0=None) -> (x, info)`` as in :mod:`ropefem.fem.solvers` (``K`` a CSR
    matrix or a :class:`SumMatrix`); ``solve_bordered`` adds force-controlled amplitudes as extra
    unknowns. ``info`` adds ``refresh`` ('setup', 'coarse', 'reuse', 'stale').  A diverging or
    stagnating CG raises ``SolverError`` with the residual history.
    """

    name = "contact-amg"
    accepts_sum = True  # solve() takes a SumMatrix (newton.solve_contact then never forms K + K_c)

    def __init__(
        self,
        node_body: np.ndarray | None = None,
        B: np.ndarray | None = None,
        P: sp.spmatrix | None = None,
        basis: Any = None,
        rtol: float = 1e-8,
        maxiter: int = 500,
        theta: float = 0.0,
        refresh: str = "coarse",
        rebuild_factor: float = 1.5,
        max_coarse: int = 3000,
        two_level_max_dofs: int = 600_000,
        smoother_degree: int = 2,
        precond_dtype: str = "float32",
        smoother: Any = ("gauss_seidel", {"sweep": "symmetric"}),
        smooth: Any = ("jacobi", {"omega": 4.0 / 3.0, "degree": 1, "weighting": "local"}),
        stall_window: int = 60,
        stall_factor: float = 0.9,
        div_factor: float = 1e6,
        max_levels: int | None = None,
        keep_coarse_lu: bool = False,
        aggregate_radius: int | None = None,
        **_ignored: Any,
    ):
        if refresh not in ("coarse", "stale", "full"):
            raise ValueError(f"refresh {refresh!r}: choose 'coarse', 'stale' or 'full'")
        if node_body is None:
            raise ValueError("contact-amg needs node_body= (body id per mesh vertex)")
        self.node_body = np.asarray(node_body)
        self.B = B
        if (
            P is None
            and basis is not None
            and getattr(getattr(basis, "elem", None), "elem", None) is not None
            and int(basis.elem.elem.maxdeg) == 2
        ):
            P = p1_to_p2_prolongation(basis)
        self.P: Any = None if P is None else sp.csr_matrix(P)
        self.PT: Any = None if self.P is None else self.P.T.tocsr()
        self.rtol, self.maxiter, self.theta = float(rtol), int(maxiter), float(theta)
        self.refresh, self.rebuild_factor = refresh, float(rebuild_factor)
        self.max_coarse, self.two_level_max = int(max_coarse), int(two_level_max_dofs)
        self.degree, self.dtype = int(smoother_degree), np.dtype(precond_dtype).type
        self.smoother, self.smooth = smoother, smooth
        self.stall = (int(stall_window), float(stall_factor), float(div_factor))
        # NB every new matrix refreshes the operators, loose solves too: a preconditioner kept
        # from another active set took 160-420 CG iterations instead of 9-15 on the coarse 1x36
        # model (the penalty rows dominate the changed entries)
        self.max_levels = max_levels
        self.keep_coarse_lu = bool(keep_coarse_lu)
        self.agg_radius = aggregate_radius
        self.agg: sp.csr_matrix | None = None
        self._base_p1 = None  # (elastic base matrix, its P^T K P) for SumMatrix operators
        self._fast_cache: dict = {}  # fast mat-vec copies of the elastic base matrix
        self.ml: Any = None
        self.cheb: MatvecChebyshev | None = None
        self._K = None  # matrix the preconditioner was last built / refreshed for
        self._base_its: dict[float, int] = {}
        self._stale = False
        self.stats = {"setups": 0, "refreshes": 0, "setup_s": 0.0, "refresh_s": 0.0}

    # ------------------------------------------------------------------ hierarchy
    def _p1(self, K):
        """The P1-level operator (CSR). For a SumMatrix the elastic part's Galerkin product is
        computed once per base matrix and only the contact part is projected at each call."""
        if self.P is None:
            return K.tocsr() if isinstance(K, SumMatrix) else K
        if isinstance(K, SumMatrix):
            if self._base_p1 is None or self._base_p1[0] is not K.base:
                self._base_p1 = (K.base, (self.PT @ K.base @ self.P).tocsr())
            return (self._base_p1[1] + self.PT @ K.low @ self.P).tocsr()
        return (self.PT @ K @ self.P).tocsr()

    def _cached_fast(self, A, dtype):
        key = (id(A), np.dtype(dtype).str)
        hit = self._fast_cache.get(key)
        if hit is None or hit[0] is not A:
            hit = (A, _fast(A, dtype))
            self._fast_cache = {k: v for k, v in self._fast_cache.items() if v[0] is A} | {key: hit}
        return hit[1]

    def _cg_operator(self, K):
        """The CG operator: fast elastic mat-vec (+ the contact part of a SumMatrix)."""
        if isinstance(K, SumMatrix):
            base, low = self._cached_fast(K.base, np.float64), K.low
            return spla.LinearOperator(K.shape, matvec=lambda x: base @ x + low @ x, dtype=float)
        fast = _fast(K, np.float64)
        return fast if not sp.issparse(fast) else K

    def _smoother(self, K) -> MatvecChebyshev:
        """Chebyshev smoother on the P2 operator; for a SumMatrix the float32 copy of the elastic
        part is made once and only the small contact part is converted per Newton step."""
        dt = self.dtype
        if isinstance(K, SumMatrix):
            base, low = self._cached_fast(K.base, dt), K.low.astype(dt)
            diag = K.base.diagonal() + K.low.diagonal()
            return MatvecChebyshev(lambda x: base @ x + low @ x, diag, self.degree, dtype=dt, who=self.name)
        A = _fast(K, dt)
        return MatvecChebyshev(lambda x: A @ x, K.diagonal(), self.degree, dtype=dt, who=self.name)

    def _near_null(self):
        if self.B is None:
            return None
        B = np.asarray(self.B)
        n1 = 3 * self.node_body.size
        return B[:n1] if B.shape[0] != n1 else B

    def setup(self, K) -> None:
        import pyamg

        A1 = self._p1(K)
        if self.agg is None:
            # distance-2 aggregates above 120 k P1 rows: at 1.1 M P2 DOFs (187 k P1 rows) distance-1
            # aggregates gave a 25 506-row coarse level whose splu took 21 s at every Newton step;
            # distance-2: 4 902 rows, CG 12 / 31 iterations (rtol 1e-4 / 1e-8) instead of 8 / 17,
            # 12 / 22.5 CPU s per solve instead of 32 / 35
            r = self.agg_radius or (2 if A1.shape[0] > 120_000 else 1)
            self.agg = body_aggregates(A1, self.node_body, self.theta, radius=r)
        levels = self.max_levels or (2 if A1.shape[0] <= self.two_level_max else 10)
        try:
            ml = pyamg.smoothed_aggregation_solver(
                A1.tobsr(blocksize=(3, 3)),
                B=self._near_null(),
                max_levels=levels,
                max_coarse=self.max_coarse,
                coarse_solver="splu",
                aggregate=[("predefined", {"AggOp": self.agg})] + ["standard"] * 8,
                strength=("symmetric", {"theta": self.theta}),
                smooth=self.smooth,
                improve_candidates=None,
            )
        except (RuntimeError, np.linalg.LinAlgError, ValueError) as exc:
            raise SolverError(f"{self.name}: hierarchy setup failed: {exc} (is every body supported?)") from exc
        _csr_levels(ml, self.smoother)
        self.ml = ml
        self.cheb = self._smoother(K) if self.P is not None else None
        self._K, self._base_its, self._stale = K, {}, False

    def _refresh_coarse(self, K) -> None:
        """New operator, same prolongators: redo the Galerkin products, the coarse LU and the
        fine smoother (its spectral bound too: the contact rows change it)."""
        from pyamg.multilevel import coarse_grid_solver
        from pyamg.relaxation.smoothing import change_smoothers

        ml = self.ml
        A = self._p1(K)
        for lvl in ml.levels:
            lvl.A = A
            if hasattr(lvl, "P"):
                A = (lvl.R @ A @ lvl.P).tocsr()
        if not self.keep_coarse_lu:
            ml.coarse_solver = coarse_grid_solver("splu")
        # else: the sparse LU of the coarse operator from the last setup stays (an SPD solve of
        # a nearby matrix: the cycle stays a fixed SPD preconditioner). At 1.1 M P2 DOFs the
        # coarse level has 25 506 rows and ~146 entries a row; splu took 21 s and 69 M factor
        # entries - refactoring it at every Newton step cost more than all CG iterations.
        change_smoothers(ml, self.smoother, self.smoother)
        if self.P is not None:
            self.cheb = self._smoother(K)
        self._K = K

    # ------------------------------------------------------------------ solve
    def _precond(self):
        Mc = self.ml.aspreconditioner(cycle="V")
        if self.P is None:
            return Mc
        S, P, PT, dt = self.cheb, self.P, self.PT, self.dtype

        def apply(r):
            r = r.astype(dt)
            x, res = S(None, r, residual=True)
            x = x + (P @ Mc.matvec(PT @ res.astype(np.float64))).astype(dt)
            return S(x, r).astype(np.float64)

        n = P.shape[0]
        return spla.LinearOperator((n, n), matvec=apply, dtype=float)

    def _prepare(self, K) -> str:
        """Bring the preconditioner up to date for ``K``; returns what was done."""
        if self.ml is None or self._stale or (self.refresh == "full" and K is not self._K):
            self.setup(K)
            self.stats["setups"] += 1
            return "setup"
        if K is not self._K and self.refresh == "coarse":
            self._refresh_coarse(K)
            self.stats["refreshes"] += 1
            return "coarse"
        return "reuse" if K is self._K else "stale"

    def _finish(self, how: str, its: int) -> None:
        """Rebuild rule: a solve needing more than ``rebuild_factor`` x the iterations of the first
        solve at the same tolerance after the last setup marks the hierarchy stale."""
        if "setup" in how:
            self._base_its = {}
        base = self._base_its.setdefault(self.rtol, its)
        if its > self.rebuild_factor * base + 2:
            self._stale = True  # rebuild the hierarchy at the next solve

    def _cg(self, A, b, M_of, x0, K, how: str, t0: float):
        """CG with one fresh-setup retry when a reused preconditioner fails."""
        t1 = time.perf_counter()
        if A is K:
            A = self._cg_operator(K)
        x, res, status = _pcg(A, b, M_of(), x0, self.rtol, self.maxiter, *self.stall)
        t2 = time.perf_counter()
        if status != "converged" and how != "setup":
            self.setup(K)
            self.stats["setups"] += 1
            t1b = time.perf_counter()
            x, res, status = _pcg(A, b, M_of(), x0, self.rtol, self.maxiter, *self.stall)
            how, t1, t2 = how + "+setup", t1 + (t1b - t2), time.perf_counter()
        its = len(res) - 1
        self.stats["setup_s" if "setup" in how else "refresh_s"] += t1 - t0
        self.stats["cg_iterations"] = self.stats.get("cg_iterations", 0) + its
        info = {
            "solver": self.name,
            "iterations": its,
            "residuals": res,
            "setup_s": t1 - t0,
            "solve_s": t2 - t1,
            "reused_hierarchy": how != "setup",
            "refresh": how,
            "dofs": int(K.shape[0]),
            "rtol": self.rtol,
            "levels": [int(lv.A.shape[0]) for lv in self.ml.levels],
        }
        if status != "converged":
            raise SolverError(f"{self.name}: CG {status} (rtol {self.rtol:g}, maxiter {self.maxiter})", res, info)
        self._finish(how, its)
        return x, info

    def solve(self, K, f, B=None, x0=None) -> tuple[np.ndarray, dict]:
        _check_system(K, f)
        f = np.asarray(f, dtype=float)
        K = _as_op_input(K)
        t0 = time.perf_counter()
        how = self._prepare(K)
        return self._cg(K, f, self._precond, x0, K, how, t0)

    def solve_bordered(
        self,
        K,
        C: np.ndarray,
        S: np.ndarray,
        b: np.ndarray,
        bq: np.ndarray,
        x0: np.ndarray | None = None,
        q0: np.ndarray | None = None,
    ):
        """Solve [[K, C], [C^T, S]] [y; q] = [b; bq] in ONE preconditioned CG.

        The force-controlled amplitudes q (end-plate translation / rotation) are extra unknowns
        beside the DOFs, instead of one extra solve per amplitude (superposition): the bordered
        matrix is the stiffness in the coordinates (y, q) of u = y + sum q_k m_k + lift, hence SPD.
        Preconditioner: the symmetric block elimination with the AMG cycle M in place of K^-1,
        W = M C, sigma = S - C^T W (the approximate Schur complement: the strand's own axial /
        torsional stiffness), z_q = sigma^-1 (r_q - W^T r_y), z_y = M r_y - W z_q - exact when M is,
        SPD whenever M is and sigma > 0 (else block diagonal with S). On the 265 k-DOF P2 1x36 a
        block-diagonal (M, S^-1) preconditioner needed 21-34 iterations at rtol 1e-4 against 9+7 for
        the two superposition columns: S (the end plate's own element layer) is far stiffer than
        the strand, and that one direction converged slowly.
        Returns (y, q, info)."""
        K = _as_op_input(K)
        C = np.asarray(C, dtype=float).reshape(K.shape[0], -1)
        S = np.atleast_2d(np.asarray(S, dtype=float))
        n, k = C.shape
        rhs = np.concatenate([np.asarray(b, float), np.atleast_1d(np.asarray(bq, float))])
        _check_system(K, rhs[:n])

        Kop = self._cg_operator(K)

        def mv(z):
            z = np.ravel(z)
            return np.concatenate([Kop @ z[:n] + C @ z[n:], C.T @ z[:n] + S @ z[n:]])

        A = spla.LinearOperator((n + k, n + k), matvec=mv, dtype=float)

        def M_of():
            M0 = self._precond()
            W = np.stack([M0 @ C[:, i] for i in range(k)], axis=1)
            sigma = S - C.T @ W
            sigma = 0.5 * (sigma + sigma.T)
            if np.any(np.linalg.eigvalsh(sigma) <= 1e-8 * np.abs(np.diag(S)).max()):
                W, sigma = np.zeros_like(W), S  # fall back to block diagonal
            sinv = np.linalg.inv(sigma)

            def ap(z):
                z = np.ravel(z)
                zq = sinv @ (z[n:] - W.T @ z[:n])
                return np.concatenate([M0 @ z[:n] - W @ zq, zq])

            return spla.LinearOperator((n + k, n + k), matvec=ap, dtype=float)

        z0 = None
        if x0 is not None:
            z0 = np.concatenate([np.asarray(x0, float), np.zeros(k) if q0 is None else np.asarray(q0, float)])
        t0 = time.perf_counter()
        how = self._prepare(K)
        z, info = self._cg(A, rhs, M_of, z0, K, how, t0)
        info["bordered"] = k
        return z[:n], z[n:], info
