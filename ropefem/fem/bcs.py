"""Supports and loads of a strand model as :class:`~ropefem.fem.newton.Controls`.

* end0 (all ``wire_*_end0`` faces): clamped - ALL DOFs of the faces (for P2 the vertex AND edge
  DOFs: ``basis.get_dofs(facets).all()``; fixing only vertex DOFs leaves the mid-edge nodes free
  and produces spurious stress peaks).
* sheave bore (``sheave_bore``): clamped the same way.
* end1 (all ``wire_*_end1`` faces): tied to a rigid end plate.  The plate translates along the
  strand axis at end1 (mode 'axial', amplitude U in m, generalised reaction = axial force in N)
  and may rotate about that axis (mode 'twist', amplitude theta in rad, reaction = torque in
  N m); transverse plate motion is zero.  Axial force or displacement prescribed on 'axial';
  end rotation 'fixed' -> theta = 0 (the reaction is the end torque), 'free' -> torque = 0
  (Utting & Jones' two end conditions).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ropefem.schema import CaseError

from .controls import Controls
from .spec import require_load

__all__ = ["facets_named", "face_dofs", "strand_controls"]


def facets_named(mesh, suffix: str) -> np.ndarray:
    """Union of the boundary facets of all groups whose name ends with ``suffix``."""
    parts = [np.asarray(v, dtype=np.int64) for k, v in (mesh.boundaries or {}).items() if k.endswith(suffix)]
    return np.unique(np.concatenate(parts)) if parts else np.zeros(0, dtype=np.int64)


def face_dofs(basis, facets: np.ndarray) -> np.ndarray:
    """All DOFs (every component, vertex and edge DOFs) on the given facets."""
    if facets.size == 0:
        return np.zeros(0, dtype=np.int64)
    return np.asarray(basis.get_dofs(facets).all(), dtype=np.int64)


def strand_controls(
    basis, info: dict[str, Any], load: dict[str, Any], axial_force_N: float | None
) -> tuple[Controls, dict]:
    """Controls for the strand: end0 and sheave bore clamped, end1 on a rigid plate."""
    mesh = basis.mesh
    f0, f1 = facets_named(mesh, "_end0"), facets_named(mesh, "_end1")
    if f0.size == 0 or f1.size == 0:
        raise CaseError("mesh", "no *_end0 / *_end1 faces", "a strand mesh with end faces", "invalid mesh")
    d0 = face_dofs(basis, f0)
    d1 = face_dofs(basis, f1)
    bore = facets_named(mesh, "sheave_bore")
    db = face_dofs(basis, bore)
    fixed = np.unique(np.concatenate([d0, d1, db]))
    e1 = info["ends"]["end1"]
    a = np.asarray(e1["axis"], dtype=float)
    a /= np.linalg.norm(a)
    c = np.asarray(e1["point_m"], dtype=float)
    X = np.asarray(basis.doflocs)  # (3, N) coordinates of every DOF
    comp = np.arange(basis.N) % 3  # interleaved DOF order 3k + c
    axial = np.zeros(basis.N)
    axial[d1] = a[comp[d1]]
    rot = np.cross(a[None, :], (X[:, d1].T - c[None, :]))  # a x (x - c)
    twist = np.zeros(basis.N)
    twist[d1] = rot[np.arange(d1.size), comp[d1]]
    ctl = Controls(fixed=fixed)
    F = axial_force_N if axial_force_N is not None else load.get("axial_force_N")
    disp = load.get("axial_displacement_m")
    if F is not None:
        ctl.add("axial", axial, "force", float(F))
    elif disp is not None:
        ctl.add("axial", axial, "displacement", float(disp))
    else:
        require_load(load)
    if load.get("end_rotation", "fixed") == "free":
        ctl.add("twist", twist, "force", 0.0)
    else:
        ctl.add("twist", twist, "displacement", 0.0)
    meta = {
        "end0_dofs": int(d0.size),
        "end1_dofs": int(d1.size),
        "bore_dofs": int(db.size),
        "end1_axis": a.tolist(),
        "end1_point_m": c.tolist(),
    }
    return ctl, meta
