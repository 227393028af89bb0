"""Sparsity pattern of the 3-D vector P1/P2 operators (``ElasticityPattern``) and what builds it:
the scalar ("node") DOF table of a scikit-fem vector basis, the Morton ordering of the elements
and the lookup of entries in a CSR pattern.

The pattern holds the 3x3-blocked (BSR-like) node graph, its CSR layout, and the element ->
pattern positions that :func:`ropefem.fem.assembly.elasticity_matrix` and ``mass_matrix``
scatter into; it is built once per mesh/basis and reused for every Newton iteration and load
level. DOF ordering: global DOF ``3*k + c`` is component ``c`` of scalar DOF ``k`` (see
:mod:`ropefem.fem.assembly`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from . import _kernels as _k

try:  # scipy's private C++ sparse routines: _lookup falls back to np.searchsorted without them
    from scipy.sparse import _sparsetools
except ImportError:  # pragma: no cover - every scipy this project supports has the module
    _sparsetools = None

__all__ = ["ElasticityPattern", "morton_argsort", "morton_order", "scalar_dofs"]


def _tind(basis) -> np.ndarray:
    """Element indices of a (possibly ``elements=``-restricted) basis."""
    t = getattr(basis, "tind", None)
    return np.arange(basis.mesh.t.shape[1]) if t is None else np.asarray(t)


def scalar_dofs(basis) -> np.ndarray:
    """(nb, nelems) scalar ("node") DOF table: global DOF 3*k+c <-> scalar DOF k, component c."""
    ed = basis.element_dofs
    t = ed[0::3]
    if not (np.array_equal(ed[1::3], t + 1) and np.array_equal(ed[2::3], t + 2) and not np.any(t % 3)):
        raise ValueError("basis DOFs are not interleaved per node (expected skfem ElementVector ordering)")
    return (t // 3).astype(np.int64)


def _lookup(indptr: np.ndarray, indices: np.ndarray, ns: int, r: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Index of the entries (r, c) in a canonical CSR pattern (sorted columns, all present).

    Uses scipy's C++ per-row binary search (``csr_sample_values``, 2.6x faster than a global
    ``np.searchsorted`` on row*n+col keys here); falls back to the latter if that private
    routine is not available."""
    if _sparsetools is not None:
        try:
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
        except (AttributeError, TypeError, ValueError):
            pass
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
