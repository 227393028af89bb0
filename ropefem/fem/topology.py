"""Mesh topology helpers shared by the assembly and the solvers (no scikit-fem tables built)."""

from __future__ import annotations

import numpy as np

__all__ = ["facet_edges"]


def facet_edges(m, f: np.ndarray) -> np.ndarray:
    """Edge indices of the sides of the boundary facets ``f`` of a tet mesh, found in the sorted
    edge list instead of building scikit-fem's ``f2e`` table for all facets (1 s at 0.2 M tets)."""
    ed = m.edges  # (2, nedges), sorted by (min vertex, max vertex) in scikit-fem 12
    nv = np.int64(m.p.shape[1])
    key = ed[0].astype(np.int64) * nv + ed[1]
    if not (np.all(ed[0] < ed[1]) and np.all(key[1:] > key[:-1])):  # not the layout relied on
        return np.asarray(m.f2e)[:, f].ravel()
    ft = m.facets[:, f]
    a = np.sort(np.stack([ft[[0, 0, 1]], ft[[1, 2, 2]]]), axis=0).reshape(2, -1).astype(np.int64)
    q = a[0] * nv + a[1]
    i = np.searchsorted(key, q)
    if not np.array_equal(key[np.minimum(i, key.size - 1)], q):
        raise ValueError("facet side not found among the mesh edges")
    return i
