"""gmsh OCC model of a strand (and its sheave): one volume per wire, flat ends, physical groups.

Runs inside an initialised gmsh context (``gmsh.initialize``).  The model is built in millimetres (``UNIT = 1e3``
model units per metre) because OCC's absolute tolerances (1e-7 model units) are then far
below the micrometre-scale wire gaps; the mesh is scaled back to metres on export.

Recipe (measured in the project's feasibility notes, see ``docs/geometry.md``):
* each wire: a disk normal to the wire tangent swept (``occ.addPipe``, DiscreteTrihedron)
  along a B-spline through points of the wire centreline, extended beyond both ends; the
  extension is cut off by two boxes whose inner faces are the end planes (normal to the strand
  axis), so the end faces are flat;
* touching wires are never fused or fragmented (that would glue them; contact is the solver's
  job), so each wire keeps its own boundary;
* the sheave: the groove section (rectangle minus the groove circle) revolved about the sheave
  axis over the wrap plus a margin on each side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import gmsh
import numpy as np

from ropefem.progress import progress

from .centreline import Centreline, wire_points, wire_tangents
from .construction import Construction, Wire

__all__ = ["UNIT", "SheaveGeometry", "Model", "build_model", "sheave_geometry"]

UNIT = 1e3  # model units (mm) per metre


@dataclass(frozen=True)
class SheaveGeometry:
    """Grooved rim sector (m, rad).  Sheave axis = y through the origin.

    The strand centreline runs at ``pitch_radius_m`` from the axis; the groove circle (radius
    ``groove_radius_m``) is centred at ``groove_centre_radius_m`` so that the groove bottom is
    ``groove_gap_m`` below the strand's envelope (radius ``strand_radius_m``): with the
    default gap 0 the strand rests in the groove bottom.  The rim reaches from the bore up to
    the groove centre (a 180 degree groove, depth = groove radius) and is
    ``2 (groove radius + strand radius)`` wide.
    """

    pitch_radius_m: float
    groove_radius_m: float
    strand_radius_m: float
    groove_gap_m: float
    bore_radius_m: float
    start_rad: float  # sector start angle psi (from +z towards +x)
    angle_rad: float  # sector angle (wrap + 2 margins)

    @property
    def groove_centre_radius_m(self) -> float:
        return self.pitch_radius_m + self.groove_radius_m - self.strand_radius_m - self.groove_gap_m

    @property
    def groove_bottom_radius_m(self) -> float:
        return self.groove_centre_radius_m - self.groove_radius_m

    @property
    def rim_radius_m(self) -> float:
        return self.groove_centre_radius_m

    @property
    def width_m(self) -> float:
        return 2 * (self.groove_radius_m + self.strand_radius_m)


def sheave_geometry(pl: dict[str, Any], cons: Construction) -> SheaveGeometry:
    """Resolve the sheave of a validated ``[placement]`` table (defaults filled)."""
    rs = cons.strand_radius_m
    Rp = pl["sheave_pitch_diameter_m"] / 2
    rg = pl["groove_radius_m"] if pl["groove_radius_m"] is not None else 1.08 * rs
    bore = pl["sheave_bore_diameter_m"] / 2 if pl["sheave_bore_diameter_m"] is not None else Rp - 4 * rs
    th, mg = pl["wrap_angle_rad"], pl["sheave_margin_rad"]
    return SheaveGeometry(Rp, rg, rs, pl.get("groove_gap_m", 0.0) or 0.0, bore, -th / 2 - mg, th + 2 * mg)


@dataclass
class Model:
    """Entity tags of the built model."""

    wire_volumes: dict[int, int] = field(default_factory=dict)  # wire id -> volume tag
    wire_faces: dict[int, dict[str, list[int]]] = field(default_factory=dict)  # id -> end0/end1/lateral
    cad_volumes_m3: dict[int, float] = field(default_factory=dict)
    sheave_volume: int | None = None
    sheave_faces: dict[str, list[int]] = field(default_factory=dict)  # groove / bore
    sheave_cad_volume_m3: float | None = None


def _frame_affine(c: np.ndarray, t: np.ndarray, n: np.ndarray, b: np.ndarray) -> list[float]:
    """Row-major 3x4 affine map taking local (x, y, z) to c + x n + y b + z t (model units)."""
    M = np.column_stack([n, b, t])
    return [*M[0], c[0] * UNIT, *M[1], c[1] * UNIT, *M[2], c[2] * UNIT]


def _end_box(cl: Centreline, which: int, half_width_m: float, depth_m: float) -> int:
    """A box beyond end ``which`` whose inner face is the end plane."""
    occ = gmsh.model.occ
    s = 0.0 if which == 0 else cl.length_m
    c, t, n, b = (a[0] for a in cl.frame(np.array([s])))
    z0 = -depth_m if which == 0 else 0.0
    box = occ.addBox(
        -half_width_m * UNIT,
        -half_width_m * UNIT,
        z0 * UNIT,
        2 * half_width_m * UNIT,
        2 * half_width_m * UNIT,
        depth_m * UNIT,
    )
    occ.affineTransform([(3, box)], _frame_affine(c, t, n, b))
    return box


def _wire_path(cl: Centreline, w: Wire, ext_m: float, pts_per_turn: int) -> tuple[int, np.ndarray, np.ndarray]:
    """B-spline through wire-centreline points on [-ext, L + ext]; returns (wire tag, p0, t0)."""
    occ = gmsh.model.occ
    L = cl.length_m
    ds = L / 8
    if w.lay_length_m is not None:
        ds = min(ds, w.lay_length_m / pts_per_turn)
    if cl.kind == "sheave":
        ds = min(ds, cl.pitch_radius_m * cl.wrap_angle_rad / 16)
    n = max(int(math.ceil((L + 2 * ext_m) / ds)), 4)
    s = np.linspace(-ext_m, L + ext_m, n + 1)
    P = wire_points(cl, w, s) * UNIT
    tags = [occ.addPoint(*p) for p in P]
    spline = occ.addSpline(tags)
    wire = occ.addWire([spline])
    t0 = wire_tangents(cl, w, s[:1])[0]
    return wire, P[0], t0 / np.linalg.norm(t0)


def _classify_wire_faces(vol: int, cl: Centreline, tol_m: float) -> dict[str, list[int]]:
    """Split a trimmed wire's boundary into its two flat end faces and the lateral surface."""
    out: dict[str, list[int]] = {"end0": [], "end1": [], "lateral": []}
    planes = []
    for which, s in ((0, 0.0), (1, cl.length_m)):
        c, t, _, _ = (a[0] for a in cl.frame(np.array([s])))
        planes.append((f"end{which}", c, t))
    for _, f in gmsh.model.getBoundary([(3, vol)], oriented=False, combined=False):
        # sample the face's underlying surface on a parameter grid: an end face lies in its plane
        lo, hi = gmsh.model.getParametrizationBounds(2, f)
        uv = np.array(
            [
                (lo[0] + (hi[0] - lo[0]) * a, lo[1] + (hi[1] - lo[1]) * b)
                for a in (0.1, 0.5, 0.9)
                for b in (0.1, 0.5, 0.9)
            ]
        )
        P = np.array(gmsh.model.getValue(2, f, uv.ravel().tolist())).reshape(-1, 3) / UNIT
        kind = "lateral"
        for name, c, t in planes:
            if np.abs((P - c) @ t).max() < tol_m:
                kind = name
        out[kind].append(f)
    return out


def build_model(
    cons: Construction,
    cl: Centreline,
    sheave: SheaveGeometry | None = None,
    pts_per_turn: int = 24,
    show_progress: bool = True,
) -> Model:
    """Create the OCC solids in the current gmsh model (synchronised on return)."""
    occ = gmsh.model.occ
    model = Model()
    rs = cons.strand_radius_m
    max_tan = max([math.tan(L.lay_angle_rad) for L in cons.layers] + [0.0])
    ext = max(2 * rs * max_tan, 0.5 * rs) + 0.25 * rs  # the pipe's oblique end lies inside this
    box0 = _end_box(cl, 0, 3 * rs, 4 * ext)
    box1 = _end_box(cl, 1, 3 * rs, 4 * ext)
    wires = progress(cons.wires, desc="geometry", unit="wire") if show_progress else cons.wires
    for w in wires:
        path, p0, t0 = _wire_path(cl, w, ext, pts_per_turn)
        disk = occ.addDisk(*p0, w.radius_m * UNIT, w.radius_m * UNIT, zAxis=list(t0))
        pipe = occ.addPipe([(2, disk)], path, "DiscreteTrihedron")
        vols = [t for d, t in pipe if d == 3]
        occ.remove([(2, disk)], recursive=True)
        occ.remove([(1, path)], recursive=True)
        out, _ = occ.cut([(3, v) for v in vols], [(3, box0), (3, box1)], removeObject=True, removeTool=False)
        vols = [t for d, t in out if d == 3]
        if len(vols) != 1:
            raise RuntimeError(f"{w.name}: trimming gave {len(vols)} volumes")
        model.wire_volumes[w.id] = vols[0]
    occ.remove([(3, box0), (3, box1)], recursive=True)
    if sheave is not None:
        model.sheave_volume = _build_sheave(sheave)
    occ.synchronize()
    for wid, v in model.wire_volumes.items():
        model.wire_faces[wid] = _classify_wire_faces(v, cl, tol_m=1e-6 * max(1.0, cl.length_m))
        model.cad_volumes_m3[wid] = occ.getMass(3, v) / UNIT**3
        faces = model.wire_faces[wid]
        if len(faces["end0"]) != 1 or len(faces["end1"]) != 1:
            raise RuntimeError(f"wire {wid}: found {len(faces['end0'])}/{len(faces['end1'])} end faces")
    if sheave is not None:
        assert model.sheave_volume is not None  # built above with the sheave
        model.sheave_faces = _classify_sheave_faces(model.sheave_volume, sheave)
        model.sheave_cad_volume_m3 = occ.getMass(3, model.sheave_volume) / UNIT**3
    return model


def _build_sheave(sg: SheaveGeometry) -> int:
    """Revolve the grooved rim section about the y axis; returns the volume tag."""
    occ = gmsh.model.occ
    U = UNIT
    r0, r1, W = sg.bore_radius_m, sg.rim_radius_m, sg.width_m
    rect = occ.addRectangle(r0 * U, -W / 2 * U, 0.0, (r1 - r0) * U, W * U)
    disk = occ.addDisk(sg.groove_centre_radius_m * U, 0.0, 0.0, sg.groove_radius_m * U, sg.groove_radius_m * U)
    sec, _ = occ.cut([(2, rect)], [(2, disk)])
    # the section lies in z = 0 with x radial, i.e. at psi = pi/2; turn it to the sector start
    occ.rotate(sec, 0, 0, 0, 0, 1, 0, sg.start_rad - math.pi / 2)
    out = occ.revolve(sec, 0, 0, 0, 0, 1, 0, sg.angle_rad)
    vols = [t for d, t in out if d == 3]
    if len(vols) != 1:
        raise RuntimeError(f"sheave: revolve gave {len(vols)} volumes")
    return vols[0]


def _classify_sheave_faces(vol: int, sg: SheaveGeometry) -> dict[str, list[int]]:
    """Groove (toroidal) and bore (inner cylinder) faces, recognised by a point on each face."""
    out: dict[str, list[int]] = {"groove": [], "bore": []}
    tol = 1e-6
    for _, f in gmsh.model.getBoundary([(3, vol)], oriented=False, combined=False):
        lo, hi = gmsh.model.getParametrizationBounds(2, f)
        x, y, z = np.array(gmsh.model.getValue(2, f, [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2])) / UNIT
        rho = math.hypot(x, z)
        if abs(rho - sg.bore_radius_m) < tol:
            out["bore"].append(f)
        elif abs(math.hypot(rho - sg.groove_centre_radius_m, y) - sg.groove_radius_m) < tol:
            out["groove"].append(f)
    if not out["groove"] or not out["bore"]:
        raise RuntimeError(f"sheave: found {len(out['groove'])} groove and {len(out['bore'])} bore faces")
    return out
