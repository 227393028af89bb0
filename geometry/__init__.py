"""Stage 2: parametric helical strands (straight or over a grooved sheave), meshed with gmsh.

Public API (see ``docs/architecture.md``)::

    from geometry import build_mesh, StrandMesh, Construction
"""

from .centreline import Centreline
from .construction import Construction, Layer, Wire, layer_clearance, neighbour_distance


def __getattr__(name: str):  # gmsh is imported only when a mesh is built
    if name in ("build_mesh", "StrandMesh", "mesh_key"):
        from . import mesh

        return getattr(mesh, name)
    raise AttributeError(name)


__all__ = [
    "Construction",
    "Layer",
    "Wire",
    "Centreline",
    "build_mesh",
    "StrandMesh",
    "mesh_key",
    "layer_clearance",
    "neighbour_distance",
]
