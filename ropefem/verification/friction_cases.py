"""Small verification problems for Coulomb friction (used by tests/test_contact_friction.py and
bench/verify_friction.py).  All lengths in m, forces in N, stresses in Pa.

* :func:`block_on_plane`: an elastic cube on a rigid plane, its top face on a rigid plate that
  is pressed down (mode 'press') and dragged along x (mode 'drag').
* :func:`cattaneo_cylinders`: two identical half-cylinders (plane strain, one element layer)
  pressed together by P and then sheared by Q < mu P (Cattaneo 1938; Mindlin 1949; Johnson,
  Contact Mechanics 1985, sec. 7.2), with the stick-zone half-width and the traction profile.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from skfem import Basis, ElementTetP1, ElementVector, MeshTet

from ropefem.fem.assembly import elasticity_matrix
from ropefem.fem.contact import RigidPlane, Surface, assemble_operator, build_pair, build_rigid
from ropefem.fem.friction import STICK, build_friction
from ropefem.fem.frictional import solve_frictional
from ropefem.fem.newton import Controls, NewtonOptions

from .meshes import _gmsh, classify_boundary, extruded_pair, hertz_boundaries

__all__ = ["block_on_plane", "block_controls", "cylinders_mesh", "cattaneo_cylinders"]


def block_on_plane(
    nu: float, *, edge_m: float = 1e-3, n: int = 4, E_Pa: float = 200e9, penalty_factor: float = 10.0
) -> dict[str, Any]:
    """Cube [0, edge]^3 (P1, n^3 hexes split into tets) on the rigid plane z = 0."""
    x = np.linspace(0, edge_m, n + 1)
    m = MeshTet.init_tensor(x, x, x)
    bd = classify_boundary(
        m, {"bot": lambda x, y, z: z < 1e-9 * edge_m, "top": lambda x, y, z: z > edge_m * (1 - 1e-9)}
    )
    basis = Basis(m, ElementVector(ElementTetP1()))
    K = elasticity_matrix(basis, E_Pa, nu)
    rows = build_rigid(
        m,
        basis,
        Surface("block", 0, bd["bot"], E_Pa, nu, None, "wire"),
        RigidPlane((0, 0, 0), (0, 0, 1)),
        search_m=0.1 * edge_m,
        penalty_factor=penalty_factor,
        order=1,
        curvature=False,
    )
    assert rows is not None  # the block touches the plane
    op = assemble_operator([rows], basis.N)
    d = lambda f, c=None: basis.get_dofs(f).all() if c is None else basis.get_dofs(f).all(c)
    mz, mx = np.zeros(basis.N), np.zeros(basis.N)
    mz[d(bd["top"], "u^3")] = -1.0
    mx[d(bd["top"], "u^1")] = 1.0
    return dict(basis=basis, K=K, op=op, top=d(bd["top"]), bot=d(bd["bot"]), mz=mz, mx=mx, edge_m=edge_m)


def block_controls(b: dict[str, Any], drag_kind: str, fixed: np.ndarray | None = None) -> Controls:
    """Top plate: 'press' (force, N) and 'drag' (``drag_kind``); values come from the load path."""
    ctl = Controls(fixed=b["top"] if fixed is None else fixed)
    ctl.add("press", b["mz"], "force", 0.0)
    ctl.add("drag", b["mx"], drag_kind, 0.0)
    return ctl


def cylinders_mesh(R_m: float, thickness_m: float, h_fine_m: float, fine_radius_m: float, gap_m: float = 1e-9):
    """Bodies 'bottom' (centre (0, -R)) and 'top' (centre (0, R + gap)), full width x in [-R, R],
    touching along the z axis; one element layer in z; h_fine within ``fine_radius_m`` of the
    contact line, growing by 0.25 per unit distance up to R / 4."""
    gmsh = _gmsh()
    occ = gmsh.model.occ
    R = R_m
    d1, r1 = occ.addDisk(0, -R, 0, R, R), occ.addRectangle(-R, -R, 0, 2 * R, R)
    bot, _ = occ.intersect([(2, d1)], [(2, r1)])
    d2, r2 = occ.addDisk(0, R + gap_m, 0, R, R), occ.addRectangle(-R, gap_m, 0, 2 * R, R)
    top, _ = occ.intersect([(2, d2)], [(2, r2)])
    size = f"Min({R / 4:.9f}, {h_fine_m:.9f} + 0.25*Max(0, Sqrt(x*x+y*y) - {fine_radius_m:.9f}))"
    return extruded_pair(gmsh, bot, top, thickness_m, size)


def cattaneo_cylinders(
    mu: float,
    *,
    ratio: float = 0.5,
    R_m: float = 4e-3,
    b_m: float = 0.2e-3,
    elements_per_b: float = 8.0,
    thickness_m: float = 0.05e-3,
    E_Pa: float = 200e9,
    nu: float = 0.3,
    tangential_penalty_ratio: float = 1.0,
) -> dict[str, Any]:
    """Press two identical cylinders (P1, plane strain) with the Hertz load giving half-width
    ``b_m``, then shear them by Q = ratio mu P (top plate, force control).  Returns the
    solution and the measured b (second moment of the pressure), stick half-width c (half the
    extent of the sticking points), the stick-zone centre offset, the Q balance, and the
    Cattaneo reference c = b sqrt(1 - ratio) (Johnson 1985, sec. 7.2)."""
    t0, c0 = time.perf_counter(), time.process_time()
    R, T = R_m, thickness_m
    gap = 1e-9
    m = cylinders_mesh(R, T, b_m / elements_per_b, 1.5 * b_m, gap)
    bd = hertz_boundaries(m, R, T, gap, symmetry_plane=False)
    basis = Basis(m, ElementVector(ElementTetP1()))
    K = elasticity_matrix(basis, E_Pa, nu)
    rows = build_pair(
        m,
        basis,
        Surface("top", 1, bd["tcurv"], E_Pa, nu, R),
        Surface("bottom", 0, bd["bcurv"], E_Pa, nu, R),
        search_m=0.25 * b_m,
        penalty_factor=10.0,
        order=1,
    )
    assert rows is not None  # the cylinders touch
    op = assemble_operator([rows], basis.N)
    d = lambda f, c=None: basis.get_dofs(f).all() if c is None else basis.get_dofs(f).all(c)
    ctl = Controls(fixed=np.concatenate([d(bd["bflat"]), d(bd["tflat"]), d(bd["ends"], "u^3")]))
    my, mx = np.zeros(basis.N), np.zeros(basis.N)
    my[d(bd["tflat"], "u^2")] = -1.0
    mx[d(bd["tflat"], "u^1")] = 1.0
    Es = E_Pa / (2 * (1 - nu**2))
    P = np.pi * Es * b_m**2 / (4 * (R / 2)) * T  # Hertz: b^2 = 4 P' R_eff / (pi E*), R_eff = R / 2
    Q = ratio * mu * P
    ctl.add("press", my, "force", P)
    ctl.add("shear", mx, "force", Q)
    fr = build_friction(op, mu, tangential_penalty_factor=tangential_penalty_ratio)
    res = solve_frictional(
        K,
        np.zeros(basis.N),
        op,
        fr,
        ctl,
        options=NewtonOptions(rtol=1e-8),
        path=[(1.0, {"press": P, "shear": 0.0}), (1.0, {"press": P, "shear": Q})],
    )
    assert res.pressure is not None and res.traction is not None and res.status is not None
    p, w, x = res.pressure, op.w, rows.x[:, 0]
    on = p > 0
    b_fe = float(np.sqrt(4 * np.sum(p * w * x**2) / np.sum(p * w)))
    tx = res.traction[:, 0] * fr.t1[:, 0] + res.traction[:, 1] * fr.t2[:, 0]
    xs = x[on & (res.status == STICK)]
    c_fe = float(0.5 * (xs.max() - xs.min())) if xs.size else 0.0
    return dict(
        res=res,
        op=op,
        fr=fr,
        rows=rows,
        P=P,
        Q=Q,
        ratio=ratio,
        mu=mu,
        x=x,
        tx=tx,
        b_fe=b_fe,
        c_fe=c_fe,
        c_ref=b_fe * float(np.sqrt(1 - ratio)),
        stick_centre_m=float(0.5 * (xs.max() + xs.min())) if xs.size else None,
        Q_fe=float(-np.sum(tx * w)),
        dofs=int(basis.N),
        h_fine_m=b_m / elements_per_b,
        cpu_s=time.process_time() - c0,
        wall_s=time.perf_counter() - t0,
    )
