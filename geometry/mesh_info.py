"""The content of ``mesh.json``: the keys docs/geometry.md lists, plus the docs/architecture.md extras.

Per wire and per layer the nominal geometry next to what the mesh holds (volumes of the linear
mesh, the CAD model and the curved P2 geometry against the analytic helix), the placement with
the sheave's derived dimensions, element sizes and quality.
"""

from __future__ import annotations

import math
from typing import Any

from .centreline import Centreline, sampled_interlayer_clearances, sampled_layer_clearances, wire_arc_length
from .construction import Construction

__all__ = ["mesh_info"]


def mesh_info(case, cons: Construction, cl: Centreline, sg, model, data, sizes, key) -> dict[str, Any]:
    """``mesh.json`` of a mesh just built (``data`` from the gmsh extraction, P2 volumes added)."""
    layers = _layer_entries(cons, cl)
    wires = _wire_entries(cons, cl, model, data)
    gaps = [x["clearance_m"] for x in layers if x["clearance_m"] is not None]
    info: dict[str, Any] = {
        "hash": key,
        "case": case.get("name", ""),
        "construction": cons.label,
        "source": cons.source,
        "units": "SI (m, m^3, rad)",
        "n_wires": cons.n_wires,
        "n_bodies": cons.n_wires + (1 if sg is not None else 0),
        "strand_length_m": cl.length_m,
        "strand_diameter_m": 2 * cons.strand_radius_m,
        "wires": wires,
        "layers": layers,
        "min_clearance_m": min(gaps) if gaps else None,
        "min_interlayer_clearance_m": min(x["interlayer_clearance_m"] for x in layers) if layers else None,
        "ends": {"end0": cl.end(0), "end1": cl.end(1)},
        "placement": _placement_entry(case, cl, sg),
        "mesh": dict(case["mesh"]),
        "element_size_m": sizes,
        "n_nodes": data["n_nodes"],
        "n_elements": int(len(data["T"])),
        "quality": {
            "measure": "minSICN",
            "min_sicn": float(data["sicn"].min()),
            "mean_sicn": float(data["sicn"].mean()),
        },
        "max_volume_rel_error": max(abs(w["volume_rel_error"]) for w in wires),
        "max_cad_volume_rel_error": max(abs(w["cad_volume_rel_error"]) for w in wires),
        "quadratic_geometry": {
            "file": "mesh_p2.npz",
            "max_volume_rel_error": max(abs(w["volume_p2_rel_error"]) for w in wires),
            "min_jacobian_ratio": data["p2"]["min_jacobian_ratio"],
            "n_inverted": data["p2"]["n_inverted"],
        },
    }
    if sg is not None:
        info["sheave"] = _sheave_entry(cons, model, data)
    return info


def _wire_entries(cons: Construction, cl: Centreline, model, data) -> list[dict[str, Any]]:
    """Per wire: its helix, and the meshed, CAD and P2 volumes against the analytic one."""
    wires = []
    for w in cons.wires:
        arc = wire_arc_length(cl, w)
        analytic = math.pi * w.radius_m**2 * arc
        vol = data["volumes"][w.id]
        n_el = int((data["wire_id"] == w.id).sum())
        wires.append(
            {
                "id": w.id,
                "name": w.name,
                "layer": w.layer,
                "index": w.index,
                "direction": w.direction,
                "diameter_m": w.diameter_m,
                "lay_length_m": w.lay_length_m,
                "lay_angle_rad": w.lay_angle_rad,
                "helix_radius_m": w.helix_radius_m,
                "phase_rad": w.phase_rad,
                "length_m": arc,
                "volume_m3": vol,
                "analytic_volume_m3": analytic,
                "cad_volume_m3": model.cad_volumes_m3[w.id],
                "volume_rel_error": vol / analytic - 1.0,
                "volume_p2_m3": data["p2"]["volumes"][w.name],
                "volume_p2_rel_error": data["p2"]["volumes"][w.name] / analytic - 1.0,
                "cad_volume_rel_error": model.cad_volumes_m3[w.id] / analytic - 1.0,
                "n_elements": n_el,
            }
        )
    return wires


def _layer_entries(cons: Construction, cl: Centreline) -> list[dict[str, Any]]:
    """Per layer: its lay, and the clearances within it (straight and sampled along the placement)
    and to the layer below."""
    sampled = {c["layer"]: c for c in sampled_layer_clearances(cons, cl)}
    radial = {c["layer"]: c for c in sampled_interlayer_clearances(cons, cl)}
    layers = []
    for L in cons.layers:
        layers.append(
            {
                "layer": L.number,
                "n_wires": L.n_wires,
                "wire_diameter_m": L.wire_diameter_m,
                "lay_length_m": L.lay_length_m,
                "direction": L.direction,
                "helix_radius_m": L.helix_radius_m,
                "lay_angle_rad": L.lay_angle_rad,
                "clearance_straight_m": L.clearance_m if L.n_wires > 1 else None,
                "clearance_m": sampled[L.number]["clearance_m"] if L.number in sampled else None,
                "interlayer_clearance_m": radial[L.number]["clearance_m"],
            }
        )
    return layers


def _placement_entry(case, cl: Centreline, sg) -> dict[str, Any]:
    """The case's ``[placement]``, over a sheave with the groove, rim and sector it implies."""
    placement = dict(case["placement"])
    if sg is not None:
        placement.update(
            {
                "groove_radius_m": sg.groove_radius_m,
                "sheave_bore_diameter_m": 2 * sg.bore_radius_m,
                "pitch_radius_m": sg.pitch_radius_m,
                "sheave_center_m": [0.0, 0.0, 0.0],
                "sheave_axis": [0.0, 1.0, 0.0],
                "groove_centre_radius_m": sg.groove_centre_radius_m,
                "groove_bottom_radius_m": sg.groove_bottom_radius_m,
                "rim_radius_m": sg.rim_radius_m,
                "rim_width_m": sg.width_m,
                "sector_start_rad": sg.start_rad,
                "sector_angle_rad": sg.angle_rad,
                "arc_start_m": cl.arc_start_m,
                "arc_end_m": cl.arc_end_m,
            }
        )
    return placement


def _sheave_entry(cons: Construction, model, data) -> dict[str, Any]:
    """The sheave body (the last one): its elements and meshed, CAD and P2 volumes."""
    n_sh = int((data["wire_id"] == cons.n_wires).sum())
    return {
        "id": cons.n_wires,
        "name": "sheave",
        "layer": -1,
        "n_elements": n_sh,
        "volume_m3": data["volumes"][cons.n_wires],
        "cad_volume_m3": model.sheave_cad_volume_m3,
        "volume_p2_m3": data["p2"]["volumes"]["sheave"],
    }
