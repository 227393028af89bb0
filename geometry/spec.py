"""Case-file tables read by the geometry stage: ``[strand]``, ``[placement]``, ``[mesh]``.

All lengths in metres, angles in radians.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ropefem.schema import Bool, CaseError, Int, Num, Section, Str, Table

#: bump when a code change alters meshes, so cached meshes (and the solutions on them) are not reused
GEOMETRY_VERSION = "2"

LAYER = Section(
    {
        "n_wires": Int(ge=1, le=200, doc="wires in the layer"),
        "wire_diameter_m": Num("m", ge=1e-4, le=0.05, doc="wire diameter"),
        "lay_length_m": Num("m", gt=0.0, le=100.0, doc="lay length (pitch) of the layer's helices"),
        "direction": Str(choices=("S", "Z"), doc="lay direction: Z right-hand helix, S left-hand"),
        "radial_gap_m": Num(
            "m", default=0.0, ge=0.0, le=0.01, doc="extra radial gap to the layer below (0 = resting on it)"
        ),
        "phase_rad": Num(
            "rad", default=0.0, ge=-6.2832, le=6.2832, doc="angle of wire 0 at end 0 (s = 0), from the frame's n axis"
        ),
    },
    doc="one layer of helical wires, listed from the core outwards",
)

STRAND = Section(
    {
        "construction": Str(doc="label, e.g. '1x6' or '1x6x12x18'"),
        "core_diameter_m": Num("m", ge=1e-4, le=0.05, doc="centre (king) wire diameter"),
        "layers": Table(LAYER, min_len=1, max_len=10, doc="helical layers, innermost first"),
        "source": Str(default="", doc="where the construction comes from"),
    },
    doc="the strand construction",
)

PLACEMENT = Section(
    {
        "kind": Str(choices=("straight", "sheave"), doc="straight strand or strand bent over a sheave"),
        "length_m": Num("m", default=None, gt=0.0, le=10.0, doc="straight: strand length"),
        "sheave_pitch_diameter_m": Num(
            "m", default=None, gt=0.0, le=20.0, doc="sheave: pitch diameter D (to the strand centreline)"
        ),
        "groove_radius_m": Num(
            "m", default=None, gt=0.0, le=1.0, doc="sheave: groove radius (default 1.08 x strand radius)"
        ),
        "wrap_angle_rad": Num("rad", default=None, gt=0.0, le=3.1416, doc="sheave: wrap angle"),
        "tangent_length_m": Num(
            "m", default=None, ge=0.0, le=10.0, doc="sheave: straight length on each side of the wrap"
        ),
        "sheave_margin_rad": Num(
            "rad", default=0.1, ge=0.0, le=1.0, doc="sheave: extra sector beyond the wrap on each side"
        ),
        "sheave_bore_diameter_m": Num(
            "m", default=None, gt=0.0, doc="sheave: bore (fixed face) diameter; default D - 4 x strand diameter"
        ),
        "groove_gap_m": Num(
            "m",
            default=0.0,
            ge=0.0,
            le=0.01,
            doc="sheave: gap between the groove bottom and the strand envelope (0 = resting)",
        ),
    },
    doc="where the strand sits",
)

MESH = Section(
    {
        "elements_per_diameter": Num(
            "", default=6.0, ge=1.0, le=60.0, doc="target tetrahedra across the smallest wire diameter"
        ),
        "contact_refinement": Num(
            "", default=1.0, gt=0.05, le=1.0, doc="size factor near contact lines (1 = no refinement)"
        ),
        "sheave_size_factor": Num("", default=4.0, ge=1.0, le=50.0, doc="sheave element size / wire element size"),
        "sheave_groove_size_factor": Num(
            "", default=2.0, ge=0.2, le=50.0, doc="sheave element size on the groove / wire element size"
        ),
        "curvature_elements": Int(
            default=0, ge=0, le=100, doc="gmsh MeshSizeFromCurvature: elements per 2 pi of surface curvature (0 = off)"
        ),
        "points_per_turn": Int(default=24, ge=8, le=200, doc="helix points per lay length for the B-spline paths"),
        "algorithm": Str(default="hxt", choices=("hxt", "delaunay"), doc="gmsh 3-D algorithm"),
        "optimize": Bool(default=True, doc="run gmsh's tetrahedron optimiser"),
    },
    default={},
    doc="mesh settings",
)


def strand_wire_diameters(strand: dict[str, Any]) -> np.ndarray:
    """Wire diameters (m) in FE body order: core, then layer by layer, index ascending."""
    d = [strand["core_diameter_m"]]
    for layer in strand["layers"]:
        d += [layer["wire_diameter_m"]] * layer["n_wires"]
    return np.asarray(d, dtype=float)


def strand_metallic_area(strand: dict[str, Any]) -> float:
    """Sum of the wire cross-sections (m^2), the standard definition of metallic area."""
    return float(np.sum(math.pi / 4 * strand_wire_diameters(strand) ** 2))


def strand_radius(strand: dict[str, Any]) -> float:
    """Outer radius of the strand (m), layers stacked radially."""
    r = strand["core_diameter_m"] / 2
    for layer in strand["layers"]:
        r += layer["radial_gap_m"] + layer["wire_diameter_m"]
    return r


#: P2 DOFs per (wire volume x wire surface)^(1/2) / h^(5/2): fitted to five meshed cases (1x36 sheave at
#: 2.0 and 3.6 el./d, 1x6 sheave 4.5, 1x6 straight 4.5, Utting-Jones 6.0): 27.2-32.9
P2_DOFS_PER_SIZE = 30.6
#: P1 DOFs / P2 DOFs of the same mesh (1x36 sheave at 2.5 el./d: 80,952 / ~432 k)
P1_OVER_P2_DOFS = 0.19


def estimated_dofs(case: dict[str, Any], order: int = 2) -> float:
    """Estimate of the displacement DOFs the mesh of ``case`` will have, before meshing.

    Tetrahedra of size h = smallest wire diameter / ``mesh.elements_per_diameter`` over wires of
    volume V and surface A: the count scales between V/h^3 (interior) and A/h^2 (surface-
    dominated thin wires); their geometric mean with one fitted factor (:data:`P2_DOFS_PER_SIZE`)
    reproduces the five meshed cases within 12 %.  The sheave is not counted separately.
    """
    st, pl, ms = case["strand"], case["placement"], case["mesh"]
    d_min = min([st["core_diameter_m"]] + [ly["wire_diameter_m"] for ly in st["layers"]])
    h = d_min / ms["elements_per_diameter"] * min(1.0, ms["contact_refinement"] ** 0.5)
    if pl["kind"] == "straight":
        length = pl["length_m"] or 0.0
    else:
        length = (pl["wrap_angle_rad"] or 0.0) * (pl["sheave_pitch_diameter_m"] or 0.0) / 2 + 2 * (
            pl["tangent_length_m"] or 0.0
        )
    volume = math.pi * st["core_diameter_m"] ** 2 / 4 * length
    surface = math.pi * st["core_diameter_m"] * length
    r = st["core_diameter_m"] / 2
    for ly in st["layers"]:
        d = ly["wire_diameter_m"]
        stretch = math.hypot(1.0, 2 * math.pi * (r + ly["radial_gap_m"] + d / 2) / ly["lay_length_m"])
        volume += ly["n_wires"] * math.pi * d**2 / 4 * length * stretch
        surface += ly["n_wires"] * math.pi * d * length * stretch
        r += ly["radial_gap_m"] + d
    p2 = P2_DOFS_PER_SIZE * math.sqrt(volume * surface) / h**2.5
    return p2 if order == 2 else P1_OVER_P2_DOFS * p2


def check(case: dict[str, Any]) -> None:
    """Cross-field checks of the geometry tables, including the exact in-layer clearance."""
    from .construction import Construction

    Construction.from_strand(case["strand"], check=True)
    pl = case["placement"]
    if pl["kind"] == "straight":
        if pl["length_m"] is None:
            raise CaseError("placement.length_m", None, "> 0 (m) for a straight strand", "missing key")
        for key in (
            "sheave_pitch_diameter_m",
            "groove_radius_m",
            "wrap_angle_rad",
            "tangent_length_m",
            "sheave_bore_diameter_m",
        ):
            if pl[key] is not None:
                raise CaseError(f"placement.{key}", pl[key], "only with kind = 'sheave'", "not used")
        return
    for key in ("sheave_pitch_diameter_m", "wrap_angle_rad", "tangent_length_m"):
        if pl[key] is None:
            raise CaseError(f"placement.{key}", None, "required for kind = 'sheave'", "missing key")
    if pl["length_m"] is not None:
        raise CaseError("placement.length_m", pl["length_m"], "only with kind = 'straight'", "not used")
    rs = strand_radius(case["strand"])
    d_min = 4 * 2 * rs
    if pl["sheave_pitch_diameter_m"] < d_min:
        raise CaseError(
            "placement.sheave_pitch_diameter_m",
            pl["sheave_pitch_diameter_m"],
            f">= {d_min:g} m (4 strand diameters)",
            "sheave too small for the strand",
        )
    if pl["groove_radius_m"] is not None and pl["groove_radius_m"] < rs:
        raise CaseError(
            "placement.groove_radius_m",
            pl["groove_radius_m"],
            f">= strand radius {rs:g} m",
            "groove narrower than the strand",
        )
    _check_bent_clearance(case)
    bore = pl["sheave_bore_diameter_m"]
    bottom = pl["sheave_pitch_diameter_m"] - 2 * (rs + pl["groove_gap_m"])  # groove-bottom diameter
    if bore is not None and bore > bottom - 2 * rs:
        raise CaseError(
            "placement.sheave_bore_diameter_m",
            bore,
            f"<= {bottom - 2 * rs:g} m (groove-bottom diameter - 2 strand radii)",
            "rim too thin",
        )


def _check_bent_clearance(case: dict[str, Any]) -> None:
    """Bending closes the in-layer gaps on the inside of the bend: reject a layer that overlaps there."""
    from .centreline import Centreline, sampled_layer_clearances
    from .construction import Construction

    cons = Construction.from_strand(case["strand"], check=False)
    pl = case["placement"]
    for c in sampled_layer_clearances(cons, Centreline.from_placement(pl)):
        if c["clearance_m"] < 0:
            i = c["layer"] - 1
            raise CaseError(
                "placement.sheave_pitch_diameter_m",
                pl["sheave_pitch_diameter_m"],
                f"a larger sheave or more side clearance in strand.layers[{i}]",
                f"strand.layers[{i}] wires overlap by {-c['clearance_m'] * 1e3:.4f} mm on the inside of the bend at",
            )
