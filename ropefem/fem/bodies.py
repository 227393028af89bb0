"""The bodies of a strand mesh: which element belongs to which wire (or the sheave), separate
vertices per body, and the material of every element."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
from skfem import MeshTet

from ropefem.schema import CaseError

__all__ = ["body_layout", "separate_bodies", "element_materials"]

_WIRE = re.compile(r"^wire_(\d+)_(\d+)$")


def body_layout(mesh: Any) -> tuple[np.ndarray, list[dict[str, Any]]]:
    """Body id per element and the body list [{id, name, layer, index, kind}] from the
    subdomain names ``wire_<layer>_<index>`` and ``sheave`` (id order: core, layers, sheave)."""
    bodies = []
    for name in mesh.subdomains:
        m = _WIRE.match(name)
        if m:
            bodies.append({"name": name, "layer": int(m.group(1)), "index": int(m.group(2)), "kind": "wire"})
        elif name == "sheave":
            bodies.append({"name": name, "layer": -1, "index": 0, "kind": "sheave"})
    bodies.sort(key=lambda b: (b["kind"] == "sheave", b["layer"], b["index"]))
    body = np.full(mesh.t.shape[1], -1, dtype=np.int64)
    for k, b in enumerate(bodies):
        b["id"] = k
        body[mesh.subdomains[b["name"]]] = k
    if np.any(body < 0):
        raise CaseError(
            "mesh",
            f"{int(np.sum(body < 0))} elements",
            "every element in a wire_* or sheave group",
            "elements outside the bodies",
        )
    return body, bodies


def separate_bodies(mesh: Any, body_elem: np.ndarray) -> tuple[Any, int]:
    """Duplicate vertices shared by elements of different bodies (gmsh merges coincident points,
    e.g. where two wires touch at a vertex), remapping subdomains and boundaries."""
    nv = mesh.p.shape[1]
    key = body_elem[None, :] * nv + mesh.t
    uk, inv = np.unique(key.ravel(), return_inverse=True)
    if uk.size == nv and np.all(uk % nv == np.arange(nv)):
        return mesh, 0
    newt = inv.reshape(mesh.t.shape)
    m2 = MeshTet(np.ascontiguousarray(mesh.p[:, uk % nv]), newt, sort_t=False)
    N = np.int64(uk.size)

    def fkey(tri: np.ndarray) -> np.ndarray:
        s = np.sort(tri, axis=0).astype(np.int64)
        return (s[0] * N + s[1]) * N + s[2]

    allk = fkey(m2.facets)
    order = np.argsort(allk)
    bnd = {}
    for name, fac in (mesh.boundaries or {}).items():
        fac = np.asarray(fac, dtype=np.int64)
        owner = body_elem[mesh.f2t[0, fac]]
        tri = np.searchsorted(uk, owner[None, :] * nv + mesh.facets[:, fac])
        k = fkey(tri)
        pos = np.searchsorted(allk[order], k)
        bnd[name] = np.sort(order[np.clip(pos, 0, order.size - 1)])
    m2 = m2.with_boundaries(bnd).with_subdomains({k: np.asarray(v) for k, v in mesh.subdomains.items()})
    return m2, int(uk.size - nv)


def element_materials(
    material: dict[str, Any], bodies: list[dict[str, Any]], body_elem: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Young's modulus (Pa), Poisson's ratio and density (kg/m^3) per element: the wire steel's,
    or the sheave's for sheave elements."""
    kinds = np.array([b["kind"] == "sheave" for b in bodies])
    sheave = kinds[body_elem]
    E = np.where(sheave, material["sheave_youngs_modulus_Pa"], material["youngs_modulus_Pa"]).astype(float)
    nu = np.where(sheave, material["sheave_poisson_ratio"], material["poisson_ratio"]).astype(float)
    rho = np.full(body_elem.size, material["density_kg_m3"], dtype=float)
    return E, nu, rho
