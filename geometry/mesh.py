"""Mesh a strand case with gmsh: tetrahedra per wire (and sheave), quality, cache, export.

``build_mesh(case)`` -> :class:`StrandMesh` (see ``docs/architecture.md``).  A mesh is cached
under ``<cache root>/meshes/<hash>/`` by a content hash of the ``[strand]``, ``[placement]`` and
``[mesh]`` tables, so asking again for the same geometry and settings reuses it.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import struct
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from ropefem.cache import cache_root, check_entry, checked_cache, content_hash, seal, staged
from ropefem.fsops import file_lock
from ropefem.io import atomic_path, write_json
from ropefem.progress import status

from .centreline import Centreline, wire_points
from .construction import Construction
from .curved import curved_edges, p2_volumes
from .mesh_info import mesh_info
from .spec import GEOMETRY_VERSION

__all__ = ["StrandMesh", "build_mesh", "mesh_key", "GEOMETRY_VERSION", "ALGORITHMS"]


#: ``[mesh].algorithm`` -> gmsh ``Mesh.Algorithm3D``
ALGORITHMS = {"hxt": 10, "delaunay": 1}


@dataclass
class StrandMesh:
    """A cached strand mesh: ``msh_path`` (MSH 4.1, linear tets, metres) and ``info`` (= mesh.json)."""

    msh_path: Path
    info: dict[str, Any]

    @property
    def vtu_path(self) -> Path:
        return self.msh_path.with_name("mesh.vtu")

    @property
    def p2_path(self) -> Path:
        """Curved mid-edge nodes (gmsh second order, on the CAD surfaces) for :meth:`load_skfem`."""
        return self.msh_path.with_name("mesh_p2.npz")

    def load_skfem(self, order: int = 1):
        """The mesh as ``skfem.MeshTet`` with ``subdomains`` and ``boundaries`` by group name.

        ``order=2`` gives an isoparametric ``skfem.MeshTet2`` on the same tetrahedra whose
        boundary edges are curved onto the exact wire, groove and bore surfaces (mid-edge
        points from :mod:`geometry.curved`): the same P2 DOFs, but wire volumes (cross-section
        areas) close to analytic instead of the linear mesh's inscribed-polygon deficit
        (``info["wires"][i]["volume_p2_m3"]``).
        """
        from skfem import MeshTet

        m = MeshTet.load(str(self.msh_path))
        if order == 1:
            return m
        if order != 2:
            raise ValueError(f"order must be 1 or 2, got {order!r}")
        return quadratic_mesh(m, self.p2_path)

    def write(self, out_dir: str | os.PathLike) -> None:
        """Write ``mesh.msh``, ``mesh.vtu`` (cell data wire_id, layer_id) and ``mesh.json``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        for src, name in ((self.msh_path, "mesh.msh"), (self.vtu_path, "mesh.vtu"), (self.p2_path, "mesh_p2.npz")):
            with atomic_path(out / name) as tmp:
                shutil.copyfile(src, tmp)
        write_json(out / "mesh.json", self.info)


def mesh_key(case: dict[str, Any]) -> str:
    """Content hash of everything that determines the mesh."""
    payload = {k: case[k] for k in ("strand", "placement", "mesh")}
    payload["geometry_version"] = GEOMETRY_VERSION
    return content_hash("mesh", payload)


def build_mesh(case: dict[str, Any], cache_dir: Path | None = None, progress: bool = True) -> StrandMesh:
    """Build (or reuse from the cache) the mesh of a validated strand case.

    ``cache_dir`` replaces :func:`ropefem.cache.cache_root`; meshes live in
    ``<cache_dir>/meshes/<hash>/``.
    """
    root = checked_cache(cache_dir) if cache_dir is not None else cache_root()
    key = mesh_key(case)
    final = root / "meshes" / key
    problem = check_entry(final, _FILES)
    if problem is None:
        if progress:
            status(f"mesh: reusing cached mesh {final}")
        return StrandMesh(final / "mesh.msh", json.loads((final / "mesh.json").read_text()))
    if problem != "missing" and progress:
        status(f"mesh: cached mesh {final.name} not used ({problem}); meshing again")
    with file_lock(root / "locks" / f"geometry-{key}.lock"):
        if check_entry(final, _FILES) is None:  # another process built it while we waited
            return StrandMesh(final / "mesh.msh", json.loads((final / "mesh.json").read_text()))
        with staged(final) as tmp:
            _mesh_into(case, tmp, key, progress)
            seal(tmp)
    # ``info`` is exactly mesh.json (plain JSON types), whether built now or reused
    return StrandMesh(final / "mesh.msh", json.loads((final / "mesh.json").read_text()))


#: the files of a cached mesh
_FILES = ("mesh.json", "mesh.msh", "mesh.vtu", "mesh_p2.npz")


def _sizes(cons: Construction, mesh: dict[str, Any]) -> dict[str, float]:
    h = cons.min_wire_diameter_m / mesh["elements_per_diameter"]
    return {
        "wire_m": h,
        "contact_m": h * mesh["contact_refinement"],
        "groove_m": h * mesh["sheave_groove_size_factor"],
        "sheave_m": h * mesh["sheave_size_factor"],
    }


def _mesh_into(case: dict[str, Any], out: Path, key: str, show: bool) -> dict[str, Any]:
    # gmsh (and .build, which imports it) only when a mesh is built: see geometry/__init__.py
    import gmsh

    from .build import UNIT, build_model, sheave_geometry

    t_start = time.perf_counter()
    phases: dict[str, float] = {}

    t0 = [t_start]  # the previous lap's end

    def lap(name: str) -> None:
        now = time.perf_counter()
        phases[name] = round(now - t0[0], 2)
        t0[0] = now

    cons = Construction.from_strand(case["strand"])
    pl, ms = case["placement"], case["mesh"]
    cl = Centreline.from_placement(pl)
    sg = sheave_geometry(pl, cons) if pl["kind"] == "sheave" else None
    sizes = _sizes(cons, ms)
    if show:
        status(f"mesh: {cons.n_wires} wires{' + sheave' if sg else ''}, element size {sizes['wire_m'] * 1e3:.3g} mm")
    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)  # HXT with threads is not deterministic
        gmsh.model.add(key)
        model = build_model(cons, cl, sg, pts_per_turn=ms["points_per_turn"], show_progress=show)
        _set_sizes(model, cons, cl, sg, sizes, ms)
        _groups(model, cons)
        lap("geometry")
        gmsh.option.setNumber("Mesh.Algorithm3D", ALGORITHMS[ms["algorithm"]])
        gmsh.option.setNumber("Mesh.Optimize", 1 if ms["optimize"] else 0)
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        gmsh.option.setNumber("Mesh.Binary", 1)
        if show:
            status("mesh: generating tetrahedra")
        gmsh.model.mesh.generate(3)
        lap("tetrahedra")
        helpers = getattr(model, "helper_points", None)
        if helpers:  # size-field helpers: drop them and their nodes
            gmsh.model.removeEntities([(0, t) for t in helpers])
        data = _extract(model, cons)
        gmsh.option.setNumber("Mesh.ScalingFactor", 1.0 / UNIT)
        with atomic_path(out / "mesh.msh") as tmp:
            gmsh.write(str(tmp))
    finally:
        gmsh.finalize()
    lap("extract_write_msh")
    curved = curved_edges(cons, cl, sg, data["X"], data["tris"])
    with atomic_path(out / "mesh_p2.npz") as tmp:
        with open(tmp, "wb") as fh:
            arrays: dict[str, Any] = {k: v for k, v in curved.items() if not k.startswith("_")}
            np.savez_compressed(fh, **arrays)
    n_file = _msh_node_count(out / "mesh.msh")
    if n_file != data["n_nodes"]:  # gmsh saves only the physical groups' nodes (Mesh.SaveAll = 0)
        raise RuntimeError(f"mesh.msh holds {n_file} nodes, the tetrahedra use {data['n_nodes']}")
    lap("curved_edges")
    _write_vtu(out / "mesh.vtu", data)
    lap("write_vtu")
    vol_el, ratio, n_inv = p2_volumes(data["X"], data["T"], curved["_edges"], curved["mid"])
    data["p2"] = {"volumes": {}, "min_jacobian_ratio": ratio, "n_inverted": n_inv}
    names = [w.name for w in cons.wires] + (["sheave"] if sg is not None else [])
    for bid, name in enumerate(names):
        data["p2"]["volumes"][name] = float(vol_el[data["wire_id"] == bid].sum())
    lap("p2_volumes")
    info = mesh_info(case, cons, cl, sg, model, data, sizes, key)
    lap("clearances_info")
    info["time_s"] = round(time.perf_counter() - t_start, 2)
    info["time_phases_s"] = phases
    write_json(out / "mesh.json", info)
    if show:
        status(
            f"mesh: {info['n_elements']} tets, {info['n_nodes']} nodes, min SICN {info['quality']['min_sicn']:.3f}"
            f", {info['time_s']:.1f} s"
        )
    return info


def _set_sizes(model, cons, cl, sg, sizes, ms) -> None:
    """Background field: wire size inside wires (finer near contact lines), graded sheave."""
    import gmsh

    from .build import UNIT

    F = gmsh.model.mesh.field
    fields = []
    wires = list(model.wire_volumes.values())
    f = F.add("Constant")
    F.setNumber(f, "VIn", sizes["wire_m"] * UNIT)
    F.setNumber(f, "VOut", 1e22)
    F.setNumbers(f, "VolumesList", wires)
    F.setNumber(f, "IncludeBoundary", 1)
    fields.append(f)
    if ms["contact_refinement"] < 1.0:
        fields.append(_contact_field(model, cons, cl, sg, sizes))
    if sg is not None:
        d = F.add("Distance")
        F.setNumbers(d, "SurfacesList", model.sheave_faces["groove"])
        F.setNumber(d, "Sampling", 200)
        th = F.add("Threshold")
        F.setNumber(th, "InField", d)
        F.setNumber(th, "SizeMin", sizes["groove_m"] * UNIT)
        F.setNumber(th, "SizeMax", sizes["sheave_m"] * UNIT)
        F.setNumber(th, "DistMin", 0.0)
        F.setNumber(th, "DistMax", 2 * sg.strand_radius_m * UNIT)
        r = F.add("Restrict")
        F.setNumber(r, "InField", th)
        F.setNumbers(r, "VolumesList", [model.sheave_volume])
        F.setNumber(r, "IncludeBoundary", 1)
        fields.append(r)
    m = F.add("Min")
    F.setNumbers(m, "FieldsList", fields)
    F.setAsBackgroundMesh(m)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", ms["curvature_elements"])
    gmsh.option.setNumber("Mesh.MeshSizeMax", max(sizes.values()) * UNIT)
    gmsh.option.setNumber("Mesh.MeshSizeMin", min(sizes.values()) * UNIT / 4)


def _contact_field(model, cons, cl, sg, sizes) -> int:
    """Finer size near the nominal contact lines, restricted to the wires.

    Contact lines: where each helical wire rests on the layer below (the wire's innermost
    line, at helix radius ``r - R``) and, over a sheave, the groove bottom line of the strand.
    They are sampled as free model points for a Distance field; the points (and their mesh
    nodes) are removed again after meshing.
    """
    import gmsh

    from .build import UNIT

    F = gmsh.model.mesh.field
    pts = []
    L = cl.length_m
    for w in cons.wires:
        if w.layer == 0:
            continue
        inner = type(w)(
            w.id,
            w.layer,
            w.index,
            w.diameter_m,
            w.helix_radius_m - w.radius_m,
            w.lay_length_m,
            w.direction,
            w.phase_rad,
        )
        n = int(math.ceil(L / (sizes["contact_m"] / 2))) + 1
        pts.append(wire_points(cl, inner, np.linspace(0, L, n)))
    if sg is not None:
        n = int(math.ceil(L / (sizes["contact_m"] / 2))) + 1
        s = np.linspace(0, L, n)
        c, t, nn, b = cl.frame(s)
        pts.append(c + cons.strand_radius_m * nn)
    P = np.vstack(pts) * UNIT
    tags = [gmsh.model.occ.addPoint(*p) for p in P]
    gmsh.model.occ.synchronize()
    d = F.add("Distance")
    F.setNumbers(d, "PointsList", tags)
    th = F.add("Threshold")
    F.setNumber(th, "InField", d)
    F.setNumber(th, "SizeMin", sizes["contact_m"] * UNIT)
    F.setNumber(th, "SizeMax", sizes["wire_m"] * UNIT)
    F.setNumber(th, "DistMin", sizes["contact_m"] * UNIT)
    F.setNumber(th, "DistMax", 3 * sizes["wire_m"] * UNIT)
    r = F.add("Restrict")
    F.setNumber(r, "InField", th)
    F.setNumbers(r, "VolumesList", list(model.wire_volumes.values()))
    F.setNumber(r, "IncludeBoundary", 1)
    model.helper_points = tags
    return r


def _groups(model, cons: Construction) -> None:
    """Physical groups named per docs/architecture.md; tags = body id + 1 (volumes) so order is fixed."""
    import gmsh

    tag = 1
    for w in cons.wires:
        gmsh.model.addPhysicalGroup(3, [model.wire_volumes[w.id]], tag, name=w.name)
        tag += 1
    if model.sheave_volume is not None:
        gmsh.model.addPhysicalGroup(3, [model.sheave_volume], tag, name="sheave")
        tag += 1
    for w in cons.wires:
        for part in ("end0", "end1", "lateral"):
            gmsh.model.addPhysicalGroup(2, model.wire_faces[w.id][part], tag, name=f"{w.name}_{part}")
            tag += 1
    if model.sheave_volume is not None:
        for part in ("groove", "bore"):
            gmsh.model.addPhysicalGroup(2, model.sheave_faces[part], tag, name=f"sheave_{part}")
            tag += 1


def _extract(model, cons: Construction) -> dict[str, Any]:
    """Nodes (m), tets per body, per-body meshed volume and SICN quality, from the gmsh model."""
    import gmsh

    from .build import UNIT

    tags, coords, _ = gmsh.model.mesh.getNodes()
    X = coords.reshape(-1, 3) / UNIT
    lookup = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
    lookup[tags.astype(np.int64)] = np.arange(len(tags))
    bodies = [(w.id, w.layer, model.wire_volumes[w.id]) for w in cons.wires]
    if model.sheave_volume is not None:  # the sheave is the last body
        bodies.append((cons.n_wires, -1, model.sheave_volume))
    tets, wire_id, layer_id, vols, elem_tags = [], [], [], {}, []
    for bid, layer, vol in bodies:
        types, etags, enodes = gmsh.model.mesh.getElements(3, vol)
        T = np.concatenate([lookup[n.astype(np.int64)].reshape(-1, 4) for t, n in zip(types, enodes) if t == 4])
        tets.append(T)
        wire_id.append(np.full(len(T), bid, dtype=np.int32))
        layer_id.append(np.full(len(T), layer, dtype=np.int32))
        a, b, c, d = (X[T[:, k]] for k in range(4))
        vols[bid] = float(np.abs(np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a)).sum() / 6)
        elem_tags.append(np.concatenate([e for t, e in zip(types, etags) if t == 4]))
    T = np.vstack(tets)
    q = np.asarray(gmsh.model.mesh.getElementQualities(np.concatenate(elem_tags).tolist(), "minSICN"))
    used = np.zeros(len(X), bool)
    used[T.ravel()] = True
    tris: dict[str, np.ndarray] = {}
    for dim, ptag in gmsh.model.getPhysicalGroups(2):
        parts = []
        for ent in gmsh.model.getEntitiesForPhysicalGroup(dim, ptag):
            types, _, enodes = gmsh.model.mesh.getElements(2, ent)
            parts += [lookup[n.astype(np.int64)].reshape(-1, 3) for t, n in zip(types, enodes) if t == 2]
        tris[gmsh.model.getPhysicalName(dim, ptag)] = np.vstack(parts) if parts else np.zeros((0, 3), np.int64)
    used_tri = np.zeros(len(X), bool)
    for tri in tris.values():
        used_tri[tri.ravel()] = True
    return {
        "X": X,
        "T": T,
        "wire_id": np.concatenate(wire_id),
        "layer_id": np.concatenate(layer_id),
        "volumes": vols,
        "sicn": q,
        "n_nodes": int(used.sum()),
        "n_all_nodes": len(X),
        "tris": tris,
        "orphan_surface_nodes": int((used_tri & ~used).sum()),
    }


def quadratic_mesh(m, p2_path: Path):
    """``skfem.MeshTet2`` from the linear ``MeshTet`` ``m`` and the curved mid-edge nodes."""
    from skfem import MeshTet2

    data = np.load(p2_path)
    names = [str(n) for n in data["names"]]
    m2 = MeshTet2.from_mesh(m)
    doflocs = m2.doflocs.copy()
    nv = m.nvertices
    ekey = m.edges[0].astype(np.int64) * nv + m.edges[1]
    order = np.argsort(ekey)
    for bid, name in enumerate(names):
        sel = data["body"] == bid
        if not sel.any():
            continue
        verts = np.unique(m.t[:, m.subdomains[name]])
        tree = cKDTree(m.p[:, verts].T)
        da, ja = tree.query(data["a"][sel])
        db, jb = tree.query(data["b"][sel])
        if max(da.max(), db.max()) > 1e-12:
            raise ValueError(f"{p2_path}: curved edges of {name} do not match the mesh")
        va, vb = verts[ja], verts[jb]
        key = np.minimum(va, vb).astype(np.int64) * nv + np.maximum(va, vb)
        pos = np.searchsorted(ekey, key, sorter=order)
        e = order[np.clip(pos, 0, len(order) - 1)]
        if not (ekey[e] == key).all():
            raise ValueError(f"{p2_path}: an edge of {name} is not in the mesh")
        doflocs[:, nv + e] = data["mid"][sel].T
    return MeshTet2(doflocs, m.t, _boundaries=m._boundaries, _subdomains=m._subdomains)


def _msh_node_count(path: Path) -> int:
    """Number of nodes declared in a binary MSH 4.1 file's $Nodes header (cheap, no full read)."""
    with open(path, "rb") as fh:
        head = fh.read(1 << 16)
        while b"$Nodes\n" not in head:
            more = fh.read(1 << 20)
            if not more:
                return -1
            head += more
        i = head.index(b"$Nodes\n") + len(b"$Nodes\n")
        fmt = head[head.index(b"$MeshFormat\n") + 12 :].split(b"\n", 1)[0].split()
        size_t = int(fmt[2])
        if len(head) < i + 4 * size_t:
            head += fh.read(4 * size_t)
    code = {4: "I", 8: "Q"}[size_t]
    return int(struct.unpack(f"<4{code}", head[i : i + 4 * size_t])[1])


def _write_vtu(path: Path, data: dict[str, Any]) -> None:
    import meshio

    T = data["T"]
    used = np.unique(T.ravel())
    new = np.full(len(data["X"]), -1, dtype=np.int64)
    new[used] = np.arange(len(used))
    mesh = meshio.Mesh(
        data["X"][used], [("tetra", new[T])], cell_data={"wire_id": [data["wire_id"]], "layer_id": [data["layer_id"]]}
    )
    with atomic_path(path) as tmp:
        meshio.write(tmp, mesh, file_format="vtu")
