"""Build the load-independent part of a strand solve: bodies, basis, stiffness, gravity load,
contact surfaces and pairs (frictionless rows, and friction rows when asked), the linear solver
and the Newton options. :func:`build_problem` returns a :class:`~ropefem.fem.problem.Problem`
that solves any load on it."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from skfem import Basis, ElementTetP1, ElementTetP2, ElementVector

from geometry.mesh import quadratic_mesh
from ropefem.progress import status

from . import contact
from .assembly import body_force_vector, elasticity_matrix
from .augmented import AugmentedOptions
from .bodies import body_layout, element_materials, separate_bodies
from .contact_solvers import ContactAMGSolver, node_bodies
from .friction import build_friction, mu_per_row
from .newton import NewtonOptions
from .problem import Problem, Solution
from .solvers import get_solver, rigid_body_modes

__all__ = ["build_problem", "solve_case"]

# above this size 'auto' takes the contact-aware AMG (body-by-body aggregation)
_CONTACT_AMG_MIN_DOFS = 60_000


def build_problem(case: dict[str, Any], mesh: Any, progress: bool = False) -> Problem:
    """The solvable FE problem of a validated strand ``case`` on its ``geometry.StrandMesh``.

    Everything here is independent of the load magnitude, so the levels of a load sweep share one
    problem (:meth:`Problem.solve` per level). Gravity, when the case asks for it, is part of the
    load vector built here."""
    say: Callable[..., Any] = status if progress else (lambda *_a, **_k: None)
    T: dict[str, float] = {}
    t0 = time.perf_counter()
    ct, sv, ld, mat = case["contact"], case["solver"], case["load"], case["material"]
    info = mesh.info
    skm = mesh.load_skfem()
    body_elem, bodies = body_layout(skm)
    skm, ndup = separate_bodies(skm, body_elem)
    order = int(sv["order"])
    curved = order == 2 and sv.get("geometry", "curved") == "curved"
    if curved:  # the same tetrahedra with their boundary edges on the true surfaces (isoparametric P2)
        skm = quadratic_mesh(skm, mesh.p2_path)
    basis = Basis(skm, ElementVector(ElementTetP2() if order == 2 else ElementTetP1()), intorder=2)
    E_elem, nu_elem, rho = element_materials(mat, bodies, body_elem)
    T["setup_s"] = time.perf_counter() - t0
    say(f"solve: {len(bodies)} bodies, P{order}, {basis.N} DOFs")

    t = time.perf_counter()
    K = elasticity_matrix(basis, E_elem, nu_elem)
    f = np.zeros(basis.N)
    if ld["gravity"]:
        f += body_force_vector(basis, rho)
    T["assembly_s"] = time.perf_counter() - t

    t = time.perf_counter()
    surfaces = _surfaces(skm, bodies, info, mat)
    all_f = np.concatenate([s.facets for s in surfaces])
    h = contact._mean_edge(skm, all_f)
    search = ct.get("search_distance_m") or 0.5 * h
    vn = contact.vertex_normals(skm, all_f, contact.outward_normals(skm, all_f)[0])
    rigid_sheave = ct.get("sheave", "deformable") == "rigid" and any(b["kind"] == "sheave" for b in bodies)
    if rigid_sheave:  # the wires meet the exact torus groove instead of the sheave body
        surfaces = [s_ for s_ in surfaces if s_.kind != "sheave"]
    pairs = contact.find_pairs(skm, surfaces, search)
    build = dict(
        search_m=search,
        penalty_factor=ct["penalty_factor"],
        order=order,
        curvature=ct.get("curvature_correction", True),
        vn=vn,
    )
    rows = _rigid_groove_rows(skm, basis, surfaces, info, mat, build) if rigid_sheave else []
    for i, j in pairs:
        r = contact.build_pair(skm, basis, surfaces[i], surfaces[j], **build)
        if r is not None:
            rows.append(r)
    op = contact.assemble_operator(rows, basis.N)
    T["contact_search_s"] = time.perf_counter() - t
    say(f"solve: {len(op.pairs)} contact pairs, {op.nrows} contact points, search distance {search * 1e3:.3g} mm")

    fric = None
    if ct.get("friction"):
        # Coulomb friction: tangential rows on the same contact points, mu per pair kind; the load
        # goes on in increments and the linear-solver choice is ignored (unsymmetric tangent: SuperLU)
        fric = build_friction(
            op,
            mu_per_row(op, ct["mu_wire_wire"], ct["mu_wire_sheave"]),
            tangential_penalty_factor=ct.get("tangential_penalty_ratio", 1.0),
            ref=-np.asarray(info["ends"]["end0"]["axis"], float),
        )
        say(f"solve: Coulomb friction, {ct.get('friction_load_steps', 4)} load increments, direct solver")
    solver, newton = _linear_solver(sv, basis, skm, body_elem, op, frictional=fric is not None)
    sheave_dofs = None
    if rigid_sheave:  # the inert sheave body is held entirely
        sheave_id = [b["id"] for b in bodies if b["kind"] == "sheave"][0]
        sheave_dofs = np.unique(basis.element_dofs[:, body_elem == sheave_id])
    return Problem(
        case=case,
        info=info,
        mesh_id=str(getattr(mesh, "msh_path", "")),
        skm=skm,
        bodies=bodies,
        body_elem=body_elem,
        duplicated_vertices=ndup,
        order=order,
        basis=basis,
        E_elem=E_elem,
        nu_elem=nu_elem,
        K=K,
        f=f,
        h=h,
        search_m=search,
        pairs_found=len(pairs),
        op=op,
        friction=fric,
        held_dofs=sheave_dofs,
        solver=solver,
        newton=newton,
        build_timings=T,
        augmented=_augmented_options(ct) if fric is None else None,
    )


def _augmented_options(ct: dict[str, Any]) -> AugmentedOptions | None:
    """Uzawa settings of ``[contact]`` (None: the plain penalty formulation)."""
    if ct.get("formulation", "augmented-lagrangian") != "augmented-lagrangian":
        return None
    return AugmentedOptions(
        max_updates=int(ct.get("max_augmentations", 12)), pressure_rtol=float(ct.get("pressure_rtol", 5e-2))
    )


def _surfaces(skm: Any, bodies: list[dict], info: dict, mat: dict) -> list[contact.Surface]:
    """Contact surfaces: each wire's lateral surface (radius = half its diameter) and the sheave
    groove (concave: radius = minus the groove radius)."""
    wires_info = {w["name"]: w for w in info.get("wires", [])}
    surfaces = []
    for b in bodies:
        if b["kind"] == "wire":
            fac = skm.boundaries.get(f"{b['name']}_lateral")
            d = wires_info.get(b["name"], {}).get("diameter_m")
            if fac is not None and len(fac):
                E_w, nu_w = mat["youngs_modulus_Pa"], mat["poisson_ratio"]
                surfaces.append(
                    contact.Surface(b["name"], b["id"], np.asarray(fac), E_w, nu_w, 0.5 * d if d else None, "wire")
                )
        else:
            fac = skm.boundaries.get("sheave_groove")
            rg = (info.get("placement") or {}).get("groove_radius_m")
            if fac is not None and len(fac):
                surfaces.append(
                    contact.Surface(
                        "sheave_groove",
                        b["id"],
                        np.asarray(fac),
                        mat["sheave_youngs_modulus_Pa"],
                        mat["sheave_poisson_ratio"],
                        -rg if rg else None,
                        "sheave",
                    )
                )
    return surfaces


def _rigid_groove_rows(
    skm: Any, basis: Any, surfaces: list[contact.Surface], info: dict, mat: dict, build: dict[str, Any]
) -> list[contact.ContactRows]:
    """Rows of every wire surface against the exact torus groove of a rigid sheave."""
    pl = info["placement"]
    groove = contact.RigidGroove(
        center=tuple(pl["sheave_center_m"]),
        axis=tuple(pl["sheave_axis"]),
        pitch_radius_m=float(pl.get("groove_centre_radius_m") or pl["pitch_radius_m"]),
        groove_radius_m=float(pl["groove_radius_m"]),
    )
    master = contact.Surface(
        "rigid_groove",
        -1,
        np.zeros(0, dtype=np.int64),
        mat["sheave_youngs_modulus_Pa"],
        mat["sheave_poisson_ratio"],
        -float(pl["groove_radius_m"]),
        "sheave",
    )
    rows = []
    for s_ in surfaces:
        r = contact.build_rigid(skm, basis, s_, groove, name="rigid_groove", **build)
        if r is not None:
            r.surfaces = (s_, master)
            rows.append(r)
    return rows


def _linear_solver(
    sv: dict[str, Any], basis: Any, skm: Any, body_elem: np.ndarray, op: contact.ContactOperator, frictional: bool
) -> tuple[Any, NewtonOptions]:
    """The linear solver for the case's ``solver.linear_solver`` and the Newton options that go
    with it."""
    newton = NewtonOptions(max_iter=sv["max_newton_iterations"], rtol=sv.get("newton_rtol", 1e-6))
    opts: dict[str, Any] = {"rtol": sv["rtol"]}
    name = sv["linear_solver"]
    if name != "direct":
        # global rigid-body modes as near-nullspace (per-body rotation centres were tried: more
        # CG iterations on the small U&J strand)
        opts["B"] = rigid_body_modes(basis)
        if int(sv["order"]) == 2:  # lets 'auto' pick the P2 -> P1 p-multigrid preconditioner
            opts["basis"] = basis
    contact_amg = name == "contact-amg" or (name == "auto" and basis.N > _CONTACT_AMG_MIN_DOFS)
    if op.nrows and not frictional and contact_amg:
        # penalty contact between many bodies: plain SA aggregates straddle the wires and CG
        # stalls; aggregate body by body instead (docs/fem-contact.md "Contact solver at scale").
        # A softer penalty in the first two steps of a cold solve settles the contact zones in
        # fewer steps; convergence is judged at the full penalty (docs/benchmarks.md)
        solver = ContactAMGSolver(node_body=node_bodies(skm.t, body_elem, skm.nvertices), **opts)
        newton = NewtonOptions(
            max_iter=newton.max_iter, rtol=newton.rtol, loose_rtol=1e-4, bordered=True, penalty_path=(0.1, 0.3)
        )
        return solver, newton
    return get_solver(name, **opts), newton


def solve_case(case: dict[str, Any], mesh: Any, axial_force_N: float | None = None, progress: bool = True) -> Solution:
    """Build and solve in one call: ``build_problem(case, mesh).solve(axial_force_N)``."""
    return build_problem(case, mesh, progress).solve(axial_force_N, progress=progress)
