"""Fast isotropic linear-elastic stiffness assembly for scikit-fem vector bases on affine tets.

``elasticity_matrix(basis, E, nu)`` returns exactly the matrix of
``skfem.asm(skfem.models.elasticity.linear_elasticity(lam, mu), basis)`` (to round-off), with
per-element Young's modulus and Poisson's ratio, but

* element kernels are vectorised over chunks of elements (batched matmul, float64),
* quadrature is the lowest exact order for affine tets (1 point for P1, 4 points for P2:
  the integrand grad(phi_a) . grad(phi_b) has polynomial degree 2(p-1)),
* the result is accumulated straight into a precomputed 3x3-block (BSR) pattern with
  ``np.bincount`` - no COO triplet array and no duplicate summation. The pattern and the
  element->pattern positions (``ElasticityPattern``) are built once per mesh/basis and are
  reused for every Newton iteration and load level.

DOF ordering (verified against skfem 12): ``ElementVector`` interleaves components, so global
DOF ``3*k + c`` is component ``c`` (x, y, z) of scalar DOF ``k`` (vertex DOFs first, then edge
DOFs for P2), and local DOF ``3*a + c`` is component ``c`` of local scalar function ``a``.
Every 3x3 block therefore couples the three components of two "nodes" - the matrix is a
natural BSR matrix with blocksize 3 (what pyamg wants for elasticity).

Units: E in Pa, coordinates in m -> K in N/m.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from . import _kernels as _k
from .topology import facet_edges

__all__ = [
    "ElasticityPattern",
    "elasticity_matrix",
    "morton_argsort",
    "facet_load_vector",
    "dof_only_basis",
    "prepare_topology",
    "lame",
    "element_gradients",
    "mass_matrix",
    "body_force_vector",
    "scalar_dofs",
    "node_coordinates",
]

#: elements per kernel chunk (~1.2 kB of temporaries per P2 element)
DEFAULT_CHUNK = 200000


def lame(E: Any, nu: Any) -> tuple[np.ndarray, np.ndarray]:
    """Lame parameters (Pa) from Young's modulus E (Pa) and Poisson's ratio nu."""
    E = np.asarray(E, dtype=float)
    nu = np.asarray(nu, dtype=float)
    return E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), E / (2.0 * (1.0 + nu))


def _tind(basis) -> np.ndarray:
    """Element indices of a (possibly ``elements=``-restricted) basis."""
    t = getattr(basis, "tind", None)
    return np.arange(basis.mesh.t.shape[1]) if t is None else np.asarray(t)


def _is_curved(mesh) -> bool:
    """True for scikit-fem's quadratic-geometry tet mesh (MeshTet2, a subclass of MeshTet1)."""
    from skfem import MeshTet2

    return isinstance(mesh, MeshTet2)


def _check_basis(basis, curved_ok: bool = False) -> None:
    from skfem import ElementTetP2, ElementVector, MeshTet1

    if not isinstance(basis.mesh, MeshTet1):
        raise TypeError(f"needs a tetrahedral MeshTet (or MeshTet2), got {type(basis.mesh).__name__}")
    if not isinstance(basis.elem, ElementVector) or basis.elem.dim != 3:
        raise TypeError("needs an ElementVector(scalar element) basis in 3-D")
    if _is_curved(basis.mesh):
        if not curved_ok:
            raise TypeError("this function supports straight-sided (MeshTet) elements only, got a curved MeshTet2")
        if not isinstance(basis.elem.elem, ElementTetP2):
            raise TypeError("on a curved MeshTet2 only the isoparametric ElementVector(ElementTetP2()) is supported")


def scalar_dofs(basis) -> np.ndarray:
    """(nb, nelems) scalar ("node") DOF table: global DOF 3*k+c <-> scalar DOF k, component c."""
    ed = basis.element_dofs
    t = ed[0::3]
    if not (np.array_equal(ed[1::3], t + 1) and np.array_equal(ed[2::3], t + 2) and not np.any(t % 3)):
        raise ValueError("basis DOFs are not interleaved per node (expected skfem ElementVector ordering)")
    return (t // 3).astype(np.int64)


def node_coordinates(basis) -> np.ndarray:
    """Coordinates (3, N/3) of the scalar DOFs ("nodes") of a P1/P2 vector basis: vertices, and
    edge midpoints for P2 (m). Works with ``Basis(..., disable_doflocs=True)``."""
    mesh = basis.mesh
    if _is_curved(mesh):  # MeshTet2: vertices and curved edge nodes, in the P2 node order (tested)
        if basis.N // 3 != mesh.doflocs.shape[1]:
            raise ValueError("node_coordinates on a MeshTet2 supports the isoparametric P2 basis only")
        return np.asarray(mesh.doflocs, dtype=float)
    X = np.empty((3, basis.N // 3))
    X[:, np.asarray(basis.nodal_dofs)[0] // 3] = mesh.p
    ed = np.asarray(basis.edge_dofs)
    if ed.size:
        X[:, ed[0] // 3] = 0.5 * (mesh.p[:, mesh.edges[0]] + mesh.p[:, mesh.edges[1]])
    if np.asarray(basis.facet_dofs).size or np.asarray(basis.interior_dofs).size:
        raise ValueError("node_coordinates supports P1/P2 (vertex and edge DOFs) only")
    return X


def _ref_grads(scalar_elem, intorder: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Reference-element values (nq, nb), gradients (nq, nb, 3), points (3, nq), weights (nq)."""
    from skfem.quadrature import get_quadrature

    X, W = get_quadrature(scalar_elem.refdom, intorder)
    nb = scalar_elem.doflocs.shape[0]
    phi = np.empty((X.shape[1], nb))
    dphi = np.empty((X.shape[1], nb, 3))
    for a in range(nb):  # nb <= 10 reference functions, not a loop over elements
        p, d = scalar_elem.lbasis(X, a)
        phi[:, a] = p
        dphi[:, a, :] = np.asarray(d).T
    return phi, dphi, X, W


def _affine(mesh, elems: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse Jacobians (C, 3, 3) and |det J| (C,) of affine tets ``elems`` (x = p0 + J X)."""
    p = mesh.p
    t = mesh.t[:, elems]
    p0 = p[:, t[0]]
    J = np.stack([p[:, t[1]] - p0, p[:, t[2]] - p0, p[:, t[3]] - p0], axis=-1)  # (3, C, 3): J[i, e, k]
    J = np.moveaxis(J, 0, 1)  # (C, 3, 3)
    c0, c1, c2 = J[:, :, 0], J[:, :, 1], J[:, :, 2]
    r0 = np.cross(c1, c2)
    r1 = np.cross(c2, c0)
    r2 = np.cross(c0, c1)
    det = np.einsum("ei,ei->e", c0, r0)
    invJ = np.stack([r0, r1, r2], axis=1) / det[:, None, None]  # rows of inv(J)
    return invJ, np.abs(det)


def element_gradients(mesh, elems: np.ndarray, dphi_ref: np.ndarray) -> np.ndarray:
    """Physical gradients (C, nq, nb, 3) of the reference functions on affine tets ``elems``."""
    invJ, _ = _affine(mesh, elems)
    # d phi / d x_j = sum_k d phi / d X_k * invJ[k, j]
    return np.einsum("qak,ekj->eqaj", dphi_ref, invJ, optimize=True)


def _lookup(indptr: np.ndarray, indices: np.ndarray, ns: int, r: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Index of the entries (r, c) in a canonical CSR pattern (sorted columns, all present).

    Uses scipy's C++ per-row binary search (``csr_sample_values``, 2.6x faster than a global
    ``np.searchsorted`` on row*n+col keys here); falls back to the latter if that private
    routine is not available."""
    try:
        from scipy.sparse import _sparsetools

        data = np.arange(indices.shape[0], dtype=np.float64)  # exact for < 2^53 entries
        out = np.empty(r.size, dtype=np.float64)
        it = indices.dtype
        _sparsetools.csr_sample_values(
            ns,
            ns,
            indptr,
            indices,
            data,
            r.size,
            np.ascontiguousarray(r, dtype=it).ravel(),
            np.ascontiguousarray(c, dtype=it).ravel(),
            out,
        )
        return out.astype(np.intp).reshape(r.shape)
    except (ImportError, AttributeError, TypeError, ValueError):
        rows = np.repeat(np.arange(ns, dtype=np.int64), np.diff(indptr))
        keys = rows * ns + indices
        return np.searchsorted(keys, r.astype(np.int64) * ns + c)


def morton_argsort(X: np.ndarray) -> np.ndarray:
    """Order of the points X (3, n) along a Morton (Z-order) curve of their bounding box."""
    X = np.asarray(X, dtype=float)
    lo, span = X.min(axis=1, keepdims=True), np.ptp(X, axis=1, keepdims=True)
    q = ((X - lo) / np.where(span > 0, span, 1.0) * 1023.0).astype(np.int64)

    def spread(v):  # insert two zero bits between the 10 bits of v
        v = (v | (v << 16)) & 0x30000FF
        v = (v | (v << 8)) & 0x300F00F
        v = (v | (v << 4)) & 0x30C30C3
        return (v | (v << 2)) & 0x9249249

    return np.argsort(spread(q[0]) | (spread(q[1]) << 1) | (spread(q[2]) << 2), kind="stable")


def morton_order(mesh, elems: np.ndarray) -> np.ndarray:
    """Element processing order along a Morton curve of the element centroids.

    Elements sharing nodes are then processed close together, so the scatter into the matrix
    and the node-graph build hit the caches (gmsh's element order is not local: the scatter
    took 3x longer at 0.93 M DOFs in gmsh order)."""
    return morton_argsort(mesh.p[:, mesh.t[:, elems]].mean(axis=1))


@dataclass
class ElasticityPattern:
    """Sparsity pattern of a 3-D vector P1/P2 operator and what is needed to scatter into it.

    Built once per basis and reused for every matrix on it (Newton iterations, load levels).
    Scalar ("node") graph: ``indptr``/``indices`` (sorted columns). ``csr_indptr``/``csr_indices``
    describe the 3x3-blocked vector matrix in CSR (rows 3r..3r+2 of node r share node r's
    block columns; all 9 entries of a block are stored), so component (i, j) of the k-th
    block of node row r sits at ``9 indptr[r] + 3 n_r i + 3 k + j`` in the CSR data array.

    Compiled path (numba, ``fast=True``): ``order`` (elements in Morton order), ``T`` (ne, nb)
    int32 element nodes and ``tv`` (ne, 4) element vertices in that order, ``p`` (nv, 3).
    numpy fallback: ``pos[e, a*nb + b]`` (index of block (T[a, e], T[b, e]) in the node graph),
    ``tpos`` (index of the transposed block), ``csr_row3``/``rowlen`` (CSR slot of each block).
    """

    n_scalar: int
    indptr: np.ndarray
    indices: np.ndarray
    csr_indptr: np.ndarray
    csr_indices: np.ndarray
    tind: np.ndarray
    fast: bool = False
    order: np.ndarray | None = None
    T: np.ndarray | None = None
    tv: np.ndarray | None = None
    p: np.ndarray | None = None
    pos: np.ndarray | None = None
    tpos: np.ndarray | None = None
    csr_row3: np.ndarray | None = None
    rowlen: np.ndarray | None = None

    @property
    def nnzb(self) -> int:
        return int(self.indices.shape[0])

    @property
    def n_elements(self) -> int:
        return int(self.tind.shape[0])

    @classmethod
    def from_basis(cls, basis, fast: bool | None = None) -> ElasticityPattern:
        """Pattern of ``basis``; ``fast`` (default: numba available) picks the compiled path."""
        if fast is None:
            fast = _k.HAVE_NUMBA
        if fast and not _k.HAVE_NUMBA:
            raise RuntimeError("the compiled assembly path needs numba (pip install numba)")
        if not fast:
            return cls._from_basis_numpy(basis)
        tind = _tind(basis)
        ns = basis.N // 3
        order = morton_order(basis.mesh, tind)
        T = np.ascontiguousarray(scalar_dofs(basis).T[order], dtype=np.int32)  # (ne, nb)
        indptr, indices = _k.node_graph(T, ns)
        idx_dtype = np.int32 if 9 * indices.shape[0] < 2**31 else np.int64
        ci, cj = _k.block_csr_layout(indptr, indices, idx_dtype)
        tv = np.ascontiguousarray(basis.mesh.t[:, tind[order]].T, dtype=np.int32)
        p = np.ascontiguousarray(basis.mesh.p.T, dtype=np.float64)
        return cls(ns, indptr, indices, ci, cj, tind, fast=True, order=order, T=T, tv=tv, p=p)

    @classmethod
    def _from_basis_numpy(cls, basis) -> ElasticityPattern:
        T = scalar_dofs(basis).astype(np.int32)  # (nb, ne)
        nb, ne = T.shape
        ns = basis.N // 3
        # node-node graph E E^T, E = node x element incidence: scipy's sparse product (C++)
        # instead of a COO of all element pairs + duplicate summation
        inc = sp.csr_matrix(
            (np.ones(nb * ne, dtype=np.int8), (T.ravel(), np.tile(np.arange(ne, dtype=np.int32), nb))), shape=(ns, ne)
        )
        G = (inc @ inc.T).tocsr()
        del inc
        G.sort_indices()
        nnzb = G.indices.shape[0]
        # transposed-block map from a CSR transpose of the index array (O(nnz) counting sort)
        Gi = sp.csr_matrix((np.arange(nnzb, dtype=np.float64), G.indices, G.indptr), shape=(ns, ns))
        Gt = Gi.T.tocsr()
        Gt.sort_indices()
        tpos = Gt.data.astype(np.intp)
        del Gi, Gt
        # element positions: search only the a <= b pairs, mirror the rest through tpos
        au, bu = np.triu_indices(nb)
        posU = _lookup(G.indptr, G.indices, ns, T[au].T, T[bu].T)
        pos = np.empty((ne, nb, nb), dtype=np.intp)
        pos[:, au, bu] = posU
        pos[:, bu, au] = tpos[posU]
        del posU
        indptr = G.indptr.astype(np.intp)
        indices = G.indices.astype(np.intp)
        del G
        rowlen = np.diff(indptr)
        rows = np.repeat(np.arange(ns, dtype=np.intp), rowlen)
        # CSR layout of the blocked vector matrix
        row3 = 2 * indptr[rows] + np.arange(nnzb, dtype=np.intp)  # = 3 indptr[r] + k: slot of block p in row 3r
        rl = rowlen[rows]
        del rows
        csr_indptr = np.empty(3 * ns + 1, dtype=np.int64)
        csr_indptr[0] = 0
        csr_indptr[1:] = np.cumsum(np.repeat(3 * rowlen, 3))
        idx_dtype = np.int32 if 9 * nnzb < 2**31 else np.int64
        ci = np.empty((3 * nnzb, 3), dtype=idx_dtype)
        cols3 = (3 * indices[:, None] + np.arange(3)).astype(idx_dtype)
        for i in range(3):
            ci[row3 + i * rl] = cols3
        return cls(
            ns,
            indptr,
            indices,
            csr_indptr.astype(idx_dtype),
            ci.reshape(-1),
            _tind(basis),
            fast=False,
            pos=pos.reshape(ne, nb * nb),
            tpos=tpos,
            csr_row3=row3,
            rowlen=rl,
        )

    def csr(self, data: np.ndarray) -> sp.csr_matrix:
        """CSR matrix from its data array in this pattern's layout (shares the index arrays)."""
        n = 3 * self.n_scalar
        K = sp.csr_matrix((data, self.csr_indices, self.csr_indptr), shape=(n, n), copy=False)
        K.has_sorted_indices = True
        K.has_canonical_format = True
        return K

    def to_bsr(self, data: np.ndarray) -> sp.bsr_matrix:
        """BSR matrix from block data (nnzb, 3, 3)."""
        n = 3 * self.n_scalar
        return sp.bsr_matrix((data, self.indices, self.indptr), shape=(n, n))

    def to_matrix(self, comp: np.ndarray, fmt: str = "csr"):
        """Matrix from block data ``comp[i, p, j]`` = component (i, j) of block p, shape (3, nnzb, 3)."""
        n = 3 * self.n_scalar
        if fmt == "bsr":
            return self.to_bsr(np.ascontiguousarray(comp.transpose(1, 0, 2)))
        if fmt != "csr":
            raise ValueError(f"fmt={fmt!r}: choose 'csr' or 'bsr'")
        # CSR row 3r+i holds, block by block, the triples comp[i, p, 0:3]: scatter 24-byte rows
        data = np.empty((3 * self.nnzb, 3))
        assert self.csr_row3 is not None and self.rowlen is not None
        for i in range(3):
            data[self.csr_row3 + i * self.rowlen] = comp[i]
        K = sp.csr_matrix((data.reshape(-1), self.csr_indices, self.csr_indptr), shape=(n, n))
        K.has_sorted_indices = True
        K.has_canonical_format = True
        return K


def _elem_arrays(v, ne: int, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.ndim == 0:
        a = np.full(ne, float(a))
    if a.shape != (ne,):
        raise ValueError(f"{name} must be a scalar or have one value per basis element ({ne}), got {a.shape}")
    return a


def elasticity_matrix(
    basis,
    E_elem,
    nu_elem,
    *,
    pattern: ElasticityPattern | None = None,
    fmt: str = "csr",
    chunk: int = DEFAULT_CHUNK,
    intorder: int | None = None,
):
    """Isotropic linear-elastic stiffness matrix (N/m) on a skfem ``ElementVector`` basis.

    Parameters
    ----------
    basis: ``skfem.Basis(MeshTet1, ElementVector(ElementTetP1() | ElementTetP2()))``; the
        ``elements=`` subset form is allowed (the matrix keeps the full global size). Only
        ``mesh``, ``element_dofs``, ``tind`` and ``N`` are used, so a basis built with
        ``intorder=1`` (less memory) gives the same matrix.
    E_elem, nu_elem: Young's modulus (Pa) and Poisson's ratio, scalars or one value per basis
        element (``basis.tind`` order), e.g. wires vs sheave.
    pattern: reuse a precomputed ``ElasticityPattern.from_basis(basis)`` (recommended when
        assembling repeatedly: it is most of the one-off cost).
    fmt: ``"csr"`` (default, the interface type) or ``"bsr"`` (3x3 blocks).
    chunk: elements per kernel chunk (memory ~ 1.2 kB per P2 element per chunk).
    intorder: quadrature order; default 2(p-1) (exact on affine tets).

    Equals ``asm(linear_elasticity(*lame_parameters(E, nu)), basis)`` to ~1e-15 relative (the
    stored pattern also holds the structural zeros of the 3x3 blocks).

    Kernel: with G[e,q,a,i] = d phi_a / d x_i and w = quadrature weight x |det J|,
    S_ij[e,a,b] = sum_q w G[.,a,i] G[.,b,j]; K_ii = (lam+mu) S_ii + mu (S_00+S_11+S_22),
    K_ij = lam S_ij + mu S_ij^T (i != j); only the components (i <= j) are accumulated, the
    others follow from the symmetry of K (block (c, r) = block (r, c)^T).
    """
    _check_basis(basis, curved_ok=True)
    curved = _is_curved(basis.mesh)
    if curved and not _k.HAVE_NUMBA:
        raise RuntimeError("elasticity_matrix on a curved MeshTet2 needs numba (pip install numba)")
    pat = pattern if pattern is not None else ElasticityPattern.from_basis(basis)
    tind = _tind(basis)
    ne = tind.shape[0]
    if pat.n_elements != ne or pat.n_scalar != basis.N // 3 or not np.array_equal(pat.tind, tind):
        raise ValueError("pattern was built for another basis")
    lam, mu = lame(_elem_arrays(E_elem, ne, "E_elem"), _elem_arrays(nu_elem, ne, "nu_elem"))
    selem = basis.elem.elem
    p = int(selem.maxdeg)
    # affine tets: order 2(p-1) is exact; curved P2 tets: the integrand is rational, order 4
    # (scikit-fem's default for P2, 11 points)
    _, dphi, _, W = _ref_grads(selem, intorder if intorder is not None else (4 if curved else max(2 * (p - 1), 1)))
    nq, nb = dphi.shape[:2]
    if curved:
        if not pat.fast:
            raise ValueError("curved MeshTet2 needs the compiled pattern (ElasticityPattern.from_basis(fast=True))")
        o = pat.order
        X = np.ascontiguousarray(node_coordinates(basis).T)
        data = _k.elasticity_data(
            pat.p,
            pat.tv,
            pat.T,
            np.ascontiguousarray(dphi),
            np.ascontiguousarray(W),
            np.ascontiguousarray(lam[o]),
            np.ascontiguousarray(mu[o]),
            pat.indptr,
            pat.indices,
            X=X,
        )
        return _finish(pat, data, fmt)
    if pat.fast:
        # compiled: element matrices (4-point rule for P2, both halves from the a <= b pairs)
        # summed straight into the CSR data array, threads split by rows (deterministic)
        o = pat.order
        data = _k.elasticity_data(
            pat.p,
            pat.tv,
            pat.T,
            np.ascontiguousarray(dphi),
            np.ascontiguousarray(W),
            np.ascontiguousarray(lam[o]),
            np.ascontiguousarray(mu[o]),
            pat.indptr,
            pat.indices,
        )
        return _finish(pat, data, fmt)
    # reference tensor M[k, l, a, b] = sum_q w_q dphi_a/dX_k dphi_b/dX_l (exact for affine tets)
    M = np.einsum("q,qak,qbl->klab", W, dphi, dphi).reshape(9, nb * nb)
    comp = np.zeros((3, pat.nnzb, 3))  # comp[i, p, j]: component (i, j) of block p
    for s in range(0, ne, chunk):
        sl = slice(s, min(s + chunk, ne))
        invJ, detJ = _affine(basis.mesh, tind[sl])
        Jt = invJ.transpose(0, 2, 1)  # Jt[e, i, k] = invJ[e, k, i]
        Jd = Jt * detJ[:, None, None]
        # C_ij[e, (k, l)] = |J| invJ[k, i] invJ[l, j]  ->  S_ij = C_ij @ M  (one BLAS GEMM per component)
        Cc = {(i, j): (Jd[:, i, :, None] * Jt[:, j, None, :]).reshape(-1, 9) for i in range(3) for j in range(3)}
        l_, m_ = lam[sl, None], mu[sl, None]
        assert pat.pos is not None
        idx = pat.pos[sl].ravel()
        for i in range(3):
            k, l = [c for c in range(3) if c != i]
            A = (l_ + 2 * m_) * Cc[(i, i)] + m_ * (Cc[(k, k)] + Cc[(l, l)])  # K_ii = (lam+2mu) S_ii + mu (S_kk + S_ll)
            comp[i, :, i] += np.bincount(idx, weights=(A @ M).ravel(), minlength=pat.nnzb)
        for i, j in ((0, 1), (0, 2), (1, 2)):
            A = l_ * Cc[(i, j)] + m_ * Cc[(j, i)]  # K_ij = lam S_ij + mu S_ji
            comp[i, :, j] += np.bincount(idx, weights=(A @ M).ravel(), minlength=pat.nnzb)
        del Cc, idx, A
    for i, j in ((0, 1), (0, 2), (1, 2)):  # symmetry: component (j, i) of block (r, c) = (i, j) of (c, r)
        comp[j, :, i] = comp[i, pat.tpos, j]
    return pat.to_matrix(comp, fmt)


def _finish(pat: ElasticityPattern, data: np.ndarray, fmt: str):
    K = pat.csr(data)
    if fmt == "csr":
        return K
    if fmt == "bsr":
        B = _k.BSR3.from_csr(K)
        n = K.shape[0]
        return sp.bsr_matrix((B.blocks, B.indices, B.indptr), shape=(n, n))
    raise ValueError(f"fmt={fmt!r}: choose 'csr' or 'bsr'")


def mass_matrix(basis, density_elem, *, pattern: ElasticityPattern | None = None, fmt: str = "csr"):
    """Consistent mass matrix (kg) rho * u . v on the vector basis (block-diagonal 3x3 blocks)."""
    _check_basis(basis)
    pat = pattern if pattern is not None else ElasticityPattern.from_basis(basis)
    tind = _tind(basis)
    ne = tind.shape[0]
    rho = _elem_arrays(density_elem, ne, "density_elem")
    selem = basis.elem.elem
    phi, _, _, W = _ref_grads(selem, 2 * int(selem.maxdeg))
    _, detJ = _affine(basis.mesh, tind)
    Mref = np.einsum("q,qa,qb->ab", W, phi, phi)
    if pat.fast:
        o = pat.order
        w = (rho * detJ)[o]
        nb = Mref.shape[0]
        data = np.zeros(9 * pat.nnzb)
        starts = _k.row_partition(pat.indptr, _k.num_threads())
        ch = 8192
        for s0 in range(0, ne, ch):  # element blocks rho |J| Mref[a, b] I3, chunked
            s1 = min(s0 + ch, ne)
            Ke = np.zeros((s1 - s0, nb, nb, 3, 3))
            for i in range(3):
                Ke[:, :, :, i, i] = w[s0:s1, None, None] * Mref
            _k._scatter_chunk(pat.T, s0, s1, Ke, pat.indptr, pat.indices, starts, data)
        return _finish(pat, data, fmt)
    Me = (rho * detJ)[:, None] * Mref.ravel()[None, :]
    assert pat.pos is not None
    m = np.bincount(pat.pos.ravel(), weights=Me.ravel(), minlength=pat.nnzb)
    comp = np.zeros((3, pat.nnzb, 3))
    for i in range(3):
        comp[i, :, i] = m
    return pat.to_matrix(comp, fmt)


def body_force_vector(basis, density_elem, g_m_s2=(0.0, 0.0, -9.81)) -> np.ndarray:
    """Load vector (N) of the body force rho * g (gravity), ``g_m_s2`` in m/s^2."""
    _check_basis(basis)
    tind = _tind(basis)
    ne = tind.shape[0]
    rho = _elem_arrays(density_elem, ne, "density_elem")
    selem = basis.elem.elem
    phi, _, _, W = _ref_grads(selem, int(selem.maxdeg))
    _, detJ = _affine(basis.mesh, tind)
    fe = (rho * detJ)[:, None] * (W @ phi)[None, :]  # (ne, nb): int rho phi_a dV
    T = scalar_dofs(basis)
    f = np.zeros(basis.N)
    g = np.asarray(g_m_s2, dtype=float)
    for c in range(3):
        f[c::3] = np.bincount(T.T.ravel(), weights=(fe * g[c]).ravel(), minlength=basis.N // 3)
    return f


def facet_load_vector(basis, facets, traction_Pa) -> np.ndarray:
    """Load vector (N) of a uniform traction vector ``traction_Pa`` (3,) on boundary facets
    (indices, or a ``mesh.boundaries`` name) of a P1/P2 vector basis on a linear tet mesh.

    Exact on flat triangles: int phi dA = A/3 for the P1 vertex functions; for P2 the vertex
    functions lambda_i (2 lambda_i - 1) integrate to 0 and the edge functions 4 lambda_i lambda_j
    to A/3 (int lambda_i^2 dA = A/6, int lambda_i lambda_j dA = A/12). Equals scikit-fem's
    ``LinearForm(t . v).assemble(FacetBasis(...))`` without building a facet basis."""
    _check_basis(basis)
    m = basis.mesh
    f = np.asarray(m.boundaries[facets] if isinstance(facets, str) else facets, dtype=np.int64)
    t = np.asarray(traction_Pa, dtype=float).reshape(3)
    ft = m.facets[:, f]
    P = m.p
    area = 0.5 * np.linalg.norm(np.cross((P[:, ft[1]] - P[:, ft[0]]).T, (P[:, ft[2]] - P[:, ft[0]]).T), axis=1)
    out = np.zeros(basis.N)
    deg = int(basis.elem.elem.maxdeg)
    if deg == 1:
        where, w = ft.ravel(), np.tile(area / 3.0, 3)
        dofs = np.asarray(basis.nodal_dofs)
    elif deg == 2:
        where, w = facet_edges(m, f), np.tile(area / 3.0, 3)
        dofs = np.asarray(basis.edge_dofs)
    else:
        raise ValueError("facet_load_vector supports P1 and P2 bases")
    s = np.bincount(where, weights=w, minlength=dofs.shape[1])
    for c in range(3):
        out[dofs[c]] += t[c] * s
    return out


def dof_only_basis(mesh, elem, elements=None):
    """scikit-fem ``Basis`` that carries only the DOF map: no quadrature points and no DOF
    locations - all that ``elasticity_matrix``, ``ElasticityPattern``, ``facet_dofs``,
    ``facet_load_vector`` and the solvers need (skips evaluating the 30 P2 vector basis
    functions at every element: about a third of building the basis at 0.9 M DOFs).

    Do not assemble scikit-fem forms on it (no quadrature points: they would be zero)."""
    from skfem import Basis

    prepare_topology(mesh)
    kw = {} if elements is None else {"elements": elements}
    return Basis(mesh, elem, quadrature=(np.zeros((mesh.dim(), 0)), np.zeros(0)), disable_doflocs=True, **kw)


def _build_entities(t: np.ndarray, indices) -> tuple[np.ndarray, np.ndarray] | None:
    """scikit-fem's ``Mesh.build_entities(t, indices)`` (sorted unique entities and the element
    -> entity map), identical output, via one int64 key per entity and a 1-D ``np.unique``
    instead of ``np.unique(axis=1)`` (a lexicographic sort of structured rows: 5-10x slower)."""
    ix = np.hstack([t[i] for i in indices])
    s = np.sort(ix, axis=0)
    nv = int(t.max()) + 1 if t.size else 1
    k = s.shape[0]
    if float(nv) ** k >= 2.0**62:
        return None
    key = s[0].astype(np.int64)
    for r in range(1, k):
        key = key * nv + s[r]
    _, first, inv = np.unique(key, return_index=True, return_inverse=True)
    return np.ascontiguousarray(s[:, first]), inv.reshape(len(indices), t.shape[1])


def prepare_topology(mesh) -> None:
    """Build a linear tet mesh's edge and facet tables (``mesh.edges``/``t2e``,
    ``mesh.facets``/``t2f``) with :func:`_build_entities` if scikit-fem has not built them yet:
    the same arrays (tested), 1-2 s less at 0.2 M tets. A P2 basis needs the edges, boundary
    conditions the facets."""
    from skfem import MeshTet1

    if not isinstance(mesh, MeshTet1):
        return
    refdom = mesh.elem.refdom
    for attr, tattr, idx in (("_edges", "_t2e", refdom.edges), ("_facets", "_t2f", refdom.facets)):
        if not hasattr(mesh, attr):
            r = _build_entities(mesh.t, idx)
            if r is not None:
                setattr(mesh, attr, r[0])
                setattr(mesh, tattr, r[1])
