"""Small gmsh meshes of the verification problems (the contact, friction and solver studies of
``make verify`` and their tests).

* :func:`hertz_cylinders_mesh`: two quarter-cylinders touching along a generatrix, extruded by
  one element layer (plane strain with u_z = 0 on both faces), refined at the contact line.
* :func:`rod_mesh`: a straight round bar along x.
All lengths in m.  ``General.NumThreads = 1`` for reproducible meshes.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

__all__ = [
    "hertz_cylinders_mesh",
    "hertz_boundaries",
    "rod_mesh",
    "classify_boundary",
    "extruded_pair",
    "curved_cylinders_mesh",
]


def _gmsh():
    import gmsh

    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.option.setNumber("General.NumThreads", 1)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    return gmsh


def _load(gmsh):
    import skfem

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "m.msh"
        gmsh.write(str(p))
        gmsh.finalize()
        return skfem.MeshTet.load(str(p))


def hertz_cylinders_mesh(
    R_m: float,
    thickness_m: float,
    h_fine_m: float,
    h_coarse_m: float,
    fine_radius_m: float,
    growth: float = 0.25,
    gap_m: float = 1e-9,
):
    """Bodies 'bottom' (centre (0, -R)) and 'top' (centre (0, R + gap)), x >= 0 halves (symmetry
    x = 0), touching at the origin line along z; flat faces y = -R and y = R + gap; z in
    [0, thickness]. Element size h_fine within ``fine_radius_m`` of the contact line, then
    growing by ``growth`` per unit distance up to h_coarse. The tiny ``gap_m`` keeps gmsh from
    sharing the nodes of the touching line between the bodies."""
    gmsh = _gmsh()
    occ = gmsh.model.occ
    R = R_m
    d1 = occ.addDisk(0, -R, 0, R, R)
    r1 = occ.addRectangle(0, -R, 0, R, R)
    b, _ = occ.intersect([(2, d1)], [(2, r1)])
    d2 = occ.addDisk(0, R + gap_m, 0, R, R)
    r2 = occ.addRectangle(0, gap_m, 0, R, R)
    t, _ = occ.intersect([(2, d2)], [(2, r2)])
    size = f"Min({h_coarse_m:.9f}, {h_fine_m:.9f} + {growth:.9f}*Max(0, Sqrt(x*x+y*y) - {fine_radius_m:.9f}))"
    return extruded_pair(gmsh, b, t, thickness_m, size)


def extruded_pair(gmsh, bottom, top, thickness_m: float, size_expr: str):
    """Extrude two planar faces by ``thickness_m`` in one element layer, mesh them with the element
    size ``size_expr`` (a gmsh MathEval of x, y) and return the skfem mesh with the volumes
    'bottom' and 'top'."""
    occ = gmsh.model.occ
    occ.synchronize()
    e1 = occ.extrude(bottom, 0, 0, thickness_m, numElements=[1])
    e2 = occ.extrude(top, 0, 0, thickness_m, numElements=[1])
    occ.synchronize()
    f = gmsh.model.mesh.field.add("MathEval")
    gmsh.model.mesh.field.setString(f, "F", size_expr)
    gmsh.model.mesh.field.setAsBackgroundMesh(f)
    gmsh.model.addPhysicalGroup(3, [x[1] for x in e1 if x[0] == 3], name="bottom")
    gmsh.model.addPhysicalGroup(3, [x[1] for x in e2 if x[0] == 3], name="top")
    gmsh.model.mesh.generate(3)
    return _load(gmsh)


def rod_mesh(radius_m: float, length_m: float, h_m: float, name: str = "rod"):
    """Straight round bar along +x from x = 0 to length_m, centre line y = z = 0."""
    gmsh = _gmsh()
    occ = gmsh.model.occ
    v = occ.addCylinder(0, 0, 0, length_m, 0, 0, radius_m)
    occ.synchronize()
    gmsh.option.setNumber("Mesh.MeshSizeMax", h_m)
    gmsh.option.setNumber("Mesh.MeshSizeMin", 0.5 * h_m)
    gmsh.model.addPhysicalGroup(3, [v], name=name)
    gmsh.model.mesh.generate(3)
    return _load(gmsh)


def classify_boundary(mesh, tests: dict) -> dict[str, np.ndarray]:
    """Boundary facets by predicates on the facet midpoints: {name: f(x, y, z) -> bool mask}.
    Facets are assigned to the first matching name; unmatched ones go to 'other'."""
    bf = mesh.boundary_facets()
    mid = mesh.p[:, mesh.facets[:, bf]].mean(axis=1)
    left = np.ones(bf.size, dtype=bool)
    out = {}
    for name, fn in tests.items():
        m = fn(*mid) & left
        out[name] = bf[m]
        left &= ~m
    out["other"] = bf[left]
    return out


def hertz_boundaries(
    mesh, R_m: float, thickness_m: float, gap_m: float, symmetry_plane: bool = True
) -> dict[str, np.ndarray]:
    """Boundary facets of the two-cylinder meshes (:func:`hertz_cylinders_mesh`, and the full
    cylinders of ``friction_cases``): 'ends' (z = 0 and z = thickness), 'sym' (x = 0; only with
    ``symmetry_plane``), 'bflat' (y = -R), 'tflat' (y = R + gap), then the curved surfaces
    'bcurv' (y < 0) and 'tcurv' (y > 0)."""
    tol, R, T = 1e-9, R_m, thickness_m
    tests = {"ends": lambda x, y, z: (abs(z) < tol) | (abs(z - T) < tol)}
    if symmetry_plane:
        tests["sym"] = lambda x, y, z: abs(x) < tol
    tests |= {
        "bflat": lambda x, y, z: abs(y + R) < tol,
        "tflat": lambda x, y, z: abs(y - R - gap_m) < tol,
        "bcurv": lambda x, y, z: y < 0,
        "tcurv": lambda x, y, z: y > 0,
    }
    return classify_boundary(mesh, tests)


def curved_cylinders_mesh(mesh, R_m: float, gap_m: float = 1e-9):
    """The isoparametric ``MeshTet2`` of a two-cylinder mesh (:func:`hertz_cylinders_mesh`, or the
    full cylinders of ``friction_cases``): the edge nodes of the curved boundary facets moved
    radially onto the circles of radius ``R_m`` about (0, -R) (bottom body) and (0, R + gap)
    (top body), in the x-y plane; every other edge node stays at its midpoint."""
    from skfem import MeshTet2

    m2 = MeshTet2.from_mesh(mesh)
    doflocs = m2.doflocs.copy()
    nv = mesh.nvertices
    bf = mesh.boundary_facets()
    mid = mesh.p[:, mesh.facets[:, bf]].mean(axis=1)
    for cy, on in ((-R_m, mid[1] < 0), (R_m + gap_m, mid[1] > 0)):
        fac = bf[on]
        # keep the facets on the circle (not the flat, end or symmetry faces)
        x, y = mesh.p[0, mesh.facets[:, fac]], mesh.p[1, mesh.facets[:, fac]] - cy
        on_circle = np.all(np.abs(np.hypot(x, y) - R_m) < 1e-9 * R_m + 1e-12, axis=0)
        edges = np.unique(mesh.f2e[:, fac[on_circle]])
        c = doflocs[:, nv + edges]
        r = np.hypot(c[0], c[1] - cy)
        doflocs[0, nv + edges] = c[0] * R_m / r
        doflocs[1, nv + edges] = cy + (c[1] - cy) * R_m / r
    return MeshTet2(doflocs, mesh.t, _boundaries=mesh._boundaries, _subdomains=mesh._subdomains)
