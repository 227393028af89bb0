"""Dirichlet data of a strand model - supports and the rigid-plate modes with a prescribed
amplitude or reaction - and their application to a stiffness matrix."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

__all__ = ["Controls", "constrained_system", "with_dirichlet", "without_fixed"]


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


def constrained_system(K: sp.spmatrix, ctl: Controls) -> tuple[sp.csr_matrix, int, np.ndarray, np.ndarray, float]:
    """K as CSR, its size, the sorted fixed DOFs, the free-DOF mask and the Dirichlet diagonal."""
    K = sp.csr_matrix(K)
    n = K.shape[0]
    fixed = np.unique(np.asarray(ctl.fixed, dtype=np.int64))
    free = np.ones(n, dtype=bool)
    free[fixed] = False
    return K, n, fixed, free, float(np.mean(K.diagonal()))


def with_dirichlet(K: sp.csr_matrix, fixed: np.ndarray, d: float) -> sp.csr_matrix:
    """Zero the rows/columns of ``fixed`` and put ``d`` on their diagonal (keeps the pattern)."""
    K = sp.csr_matrix(K, copy=True)
    n = K.shape[0]
    mask = np.zeros(n, dtype=bool)
    mask[fixed] = True
    rows = np.repeat(np.arange(n), np.diff(K.indptr))
    K.data[mask[rows] | mask[K.indices]] = 0.0
    K.setdiag(np.where(mask, d, K.diagonal()))
    return K


def without_fixed(A: sp.csr_matrix, mask: np.ndarray) -> sp.csr_matrix:
    """``A`` with the rows and columns of the masked DOFs zeroed (no diagonal put back)."""
    A = sp.csr_matrix(A, copy=True)
    rows = np.repeat(np.arange(A.shape[0]), np.diff(A.indptr))
    A.data[mask[rows] | mask[A.indices]] = 0.0
    A.eliminate_zeros()
    return A
