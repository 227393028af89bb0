"""VTU output of FE solutions (meshio, written atomically through ``ropefem.io.atomic_path``).

P2 fields are written on the LINEAR tet mesh with their vertex values (the P2 vertex DOFs are
nodal values); mid-edge values are not shown. Vertices are duplicated per body, so fields
projected per body (stress, von Mises) show their jumps between wires in ParaView, and the
bodies can be separated with a Threshold on ``wire_id``.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ropefem.fem.post import nodal_projection_per_body, principal, stresses, vertex_displacement, von_mises
from ropefem.io import atomic_path

__all__ = ["write_vtu", "solution_vtu", "contact_vtu", "VOIGT"]

#: order of the 6 stress components written as "stress" (ParaView's symmetric-tensor order)
VOIGT = ("xx", "yy", "zz", "xy", "yz", "xz")
_VIDX = ((0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2))


def write_vtu(
    path: str | Path,
    points: np.ndarray,
    cells: np.ndarray,
    point_data: Mapping[str, Any] | None = None,
    cell_data: Mapping[str, Any] | None = None,
    cell_type: str = "tetra",
) -> Path:
    """Write an unstructured grid (points (n, 3), cells (m, k)) atomically; arrays as float64/int32."""
    import meshio

    pd = {k: np.ascontiguousarray(v) for k, v in (point_data or {}).items()}
    cd = {k: [np.ascontiguousarray(v)] for k, v in (cell_data or {}).items()}
    for k, v in pd.items():
        if v.shape[0] != points.shape[0]:
            raise ValueError(f"point data {k!r} has {v.shape[0]} rows, mesh has {points.shape[0]} points")
    for k, vs in cd.items():
        if vs[0].shape[0] != cells.shape[0]:
            raise ValueError(f"cell data {k!r} has {vs[0].shape[0]} rows, mesh has {cells.shape[0]} cells")
    m = meshio.Mesh(
        np.asarray(points, dtype=float), [(cell_type, np.asarray(cells, dtype=np.int64))], point_data=pd, cell_data=cd
    )
    path = Path(path)
    with atomic_path(path) as tmp:
        meshio.write(tmp, m, file_format="vtu", binary=True, compression="zlib")
    return path


def solution_vtu(
    path: str | Path,
    basis,
    u: np.ndarray,
    body_elem: np.ndarray,
    E_elem: Any,
    nu_elem: Any,
    *,
    cell_data: Mapping[str, Any] | None = None,
    point_data: Mapping[str, Any] | None = None,
    sigma: np.ndarray | None = None,
    intorder: int = 2,
) -> Path:
    """Write displacement (m), stress (6 comps, ``VOIGT`` order, Pa), von_mises (Pa),
    max_principal (Pa) on the per-body duplicated linear mesh.

    Stress components are projected to vertices body by body (lumped L2), then von Mises and
    the principal stress are formed from the projected tensor. ``cell_data`` (one value per
    basis element, e.g. ``wire_id``, ``layer_id``) and extra ``point_data`` given per ORIGINAL
    mesh vertex (nverts, ...) are added; ``body_elem`` is always written as ``body_id``.
    """
    sig = stresses(basis, u, E_elem, nu_elem, intorder) if sigma is None else sigma
    six = np.stack([sig[..., i, j] for i, j in _VIDX], axis=-1)
    nf = nodal_projection_per_body(basis, six, body_elem, intorder)
    S = nf.values
    T = np.empty((S.shape[0], 3, 3))
    for k, (i, j) in enumerate(_VIDX):
        T[:, i, j] = T[:, j, i] = S[:, k]
    pd = {
        "displacement": vertex_displacement(basis, u)[nf.vertex],
        "stress": S,
        "von_mises": von_mises(T),
        "max_principal": principal(T)[:, 0],
    }
    for name, v in (point_data or {}).items():
        pd[name] = np.asarray(v)[nf.vertex]
    cd = {"body_id": np.asarray(body_elem, dtype=np.int32)}
    for name, v in (cell_data or {}).items():
        cd[name] = np.asarray(v)
    return write_vtu(path, nf.points, nf.cells, pd, cd)


def contact_vtu(path: str | Path, mesh: Any, op: Any, u: np.ndarray) -> None:
    """The slave contact facets as triangles with the facet-averaged contact pressure (Pa), gap (m)
    and pair index of ``op`` (a ``contact.ContactOperator``) at the displacement ``u``."""
    p = op.pressure(u)
    g = op.gap(u)
    fac = np.concatenate([r.slave_facet for r in op.pairs])
    uf, inv = np.unique(fac, return_inverse=True)
    wsum = np.bincount(inv, weights=op.w)
    pf = np.bincount(inv, weights=op.w * p) / wsum
    gf = np.bincount(inv, weights=op.w * g) / wsum
    pair = np.bincount(inv, weights=op.row_pair.astype(float)) / np.bincount(inv)
    verts = mesh.facets[:, uf]
    uv, vinv = np.unique(verts.ravel(), return_inverse=True)
    write_vtu(
        path,
        mesh.p[:, uv].T,
        vinv.reshape(3, -1).T,
        cell_data={"contact_pressure": pf, "gap": gf, "pair": np.rint(pair).astype(np.int32)},
        cell_type="triangle",
    )
