"""Case-file tables read by the FE stage: ``[material]``, ``[load]``, ``[contact]``, ``[solver]``."""

from __future__ import annotations

import os
from typing import Any

from geometry.spec import estimated_dofs
from ropefem.schema import Bool, CaseError, Int, Num, Section, Str

MATERIAL = Section(
    {
        "youngs_modulus_Pa": Num("Pa", default=200e9, gt=1e9, le=1e12, doc="wire Young's modulus"),
        "poisson_ratio": Num("", default=0.3, ge=0.0, lt=0.5, doc="wire Poisson's ratio"),
        "yield_strength_Pa": Num("Pa", default=1.5e9, gt=0.0, le=5e9, doc="wire 0.2 % proof stress"),
        "tensile_strength_Pa": Num("Pa", default=1.77e9, gt=0.0, le=5e9, doc="wire tensile strength (grade)"),
        "density_kg_m3": Num("kg/m^3", default=7850.0, gt=0.0, le=30000.0, doc="wire density"),
        "sheave_youngs_modulus_Pa": Num("Pa", default=200e9, gt=1e9, le=1e12, doc="sheave Young's modulus"),
        "sheave_poisson_ratio": Num("", default=0.3, ge=0.0, lt=0.5, doc="sheave Poisson's ratio"),
    },
    default={},
    doc="linear elastic materials",
)

LOAD = Section(
    {
        "axial_force_N": Num("N", default=None, ge=0.0, le=1e8, doc="axial tension on the loaded end"),
        "axial_displacement_m": Num(
            "m", default=None, ge=0.0, le=0.1, doc="prescribed axial end displacement (instead of force)"
        ),
        "end_rotation": Str(default="fixed", choices=("fixed", "free"), doc="loaded end: rotation fixed or free"),
        "gravity": Bool(default=False, doc="include self weight"),
    },
    default={},
    doc="loads and supports",
)

CONTACT = Section(
    {
        "friction": Bool(
            default=False,
            doc="Coulomb friction (regularised stick-slip, incremental load, direct solver); false = frictionless",
        ),
        "mu_wire_wire": Num("", default=0.12, ge=0.0, le=1.0, doc="wire-wire friction coefficient (seed value)"),
        "mu_wire_sheave": Num("", default=0.25, ge=0.0, le=1.0, doc="wire-sheave friction coefficient (seed value)"),
        "friction_load_steps": Int(
            default=4, ge=1, le=100, doc="load increments of a frictional solve (friction is path dependent)"
        ),
        "tangential_penalty_ratio": Num(
            "", default=1.0, gt=0.0, le=100.0, doc="friction: tangential penalty = ratio x normal penalty"
        ),
        "penalty_factor": Num("", default=10.0, gt=0.0, le=1e4, doc="penalty stiffness = factor x E / h"),
        "search_distance_m": Num(
            "m",
            default=None,
            gt=0.0,
            le=0.01,
            doc="contact search distance (default half the mean surface element size)",
        ),
        "sheave": Str(
            default="deformable",
            choices=("deformable", "rigid"),
            doc="sheave model: deformable body clamped at its bore, or a rigid analytic (torus) groove",
        ),
        "curvature_correction": Bool(
            default=True,
            doc="linear geometry only: measure initial gaps between quadratic surface reconstructions (facet sag)",
        ),
        "formulation": Str(
            default="augmented-lagrangian",
            choices=("augmented-lagrangian", "penalty"),
            doc="augmented-lagrangian: Uzawa updates until the penetration vanishes (pressures independent "
            "of the penalty); penalty: one penalty solve (penetration p / eps remains)",
        ),
        "pressure_rtol": Num(
            "", default=5e-2, gt=0.0, lt=1.0, doc="augmented Lagrangian: stop at this RMS pressure change (relative)"
        ),
        "max_augmentations": Int(default=12, ge=1, le=100, doc="augmented Lagrangian: most Uzawa updates"),
    },
    default={},
    doc="contact (Gauss-point-to-surface penalty; frictionless unless friction = true)",
)

SOLVER = Section(
    {
        "order": Int(default=2, ge=1, le=2, doc="displacement order: 2 = P2 (default), 1 = P1"),
        "geometry": Str(
            default="curved",
            choices=("curved", "linear"),
            doc="curved: isoparametric P2 elements on the true wire, groove and bore surfaces (P2 only); "
            "linear: straight-sided tetrahedra (inscribed polygons, a few % less wire section)",
        ),
        "linear_solver": Str(
            default="auto",
            choices=("auto", "direct", "amg-cg", "p-multigrid", "contact-amg"),
            doc="linear solver: auto = direct up to 60 k DOFs; above, contact-amg (body-aware AMG-CG) "
            "with contact, else p-multigrid (P2) or amg-cg (P1)",
        ),
        "rtol": Num("", default=1e-8, gt=0.0, lt=1.0, doc="linear solver relative tolerance"),
        "max_newton_iterations": Int(default=30, ge=1, le=500, doc="contact Newton iteration limit"),
        "newton_rtol": Num("", default=1e-6, gt=0.0, lt=1.0, doc="contact Newton relative residual tolerance"),
    },
    default={},
    doc="solver settings",
)


#: peak memory of a whole run per DOF on the iterative (AMG) path: make case-1x36, 1,137,102 P2 DOFs,
#: 6.50 GB peak (docs/benchmarks.md, "Load sweep") = 5.7 kB/DOF, rounded up
BYTES_PER_DOF = 6000.0


def machine_memory_bytes() -> float:
    """Memory of this machine (``/proc/meminfo`` MemTotal), or ``$ROPEFEM_MEMORY_BYTES``."""
    env = os.environ.get("ROPEFEM_MEMORY_BYTES")
    if env:
        return float(env)
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemTotal:"):
                    return float(line.split()[1]) * 1024.0
    except (OSError, ValueError, IndexError):
        pass
    return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))


def require_load(load: dict[str, Any], axial_force_N: float | None = None, also: str = "") -> None:
    """:class:`CaseError` unless a force (``axial_force_N`` or ``load.axial_force_N``) or an end
    displacement is given; ``also`` names another way to give it (e.g. a CLI option)."""

    if axial_force_N is None and load.get("axial_force_N") is None and load.get("axial_displacement_m") is None:
        allowed = "a force (N), load.axial_displacement_m" + (f" or {also}" if also else "")
        raise CaseError("load.axial_force_N", None, allowed, "missing load")


def check_size(case: dict[str, Any]) -> None:
    """Refuse, before any work, a model whose estimated memory exceeds the machine's."""

    dofs = estimated_dofs(case, case["solver"]["order"])
    need, have = BYTES_PER_DOF * dofs, machine_memory_bytes()
    if need > have:
        raise CaseError(
            "mesh.elements_per_diameter",
            case["mesh"]["elements_per_diameter"],
            f"a mesh whose estimated memory fits this machine ({have / 2**30:.1f} GiB)",
            f"model too large: about {dofs / 1e6:.2g} M DOFs, {need / 2**30:.1f} GiB estimated, for",
        )


def check(case: dict[str, Any]) -> None:
    """Cross-field checks of the FE tables."""

    ld, ct, mat = case["load"], case["contact"], case["material"]
    if ld["axial_force_N"] is not None and ld["axial_displacement_m"] is not None:
        raise CaseError(
            "load.axial_displacement_m",
            ld["axial_displacement_m"],
            "only one of load.axial_force_N / load.axial_displacement_m",
            "conflicting loads",
        )
    if ct["friction"] and case["solver"]["linear_solver"] not in ("direct", "auto"):
        # the frictional tangent is unsymmetric (slip branch): CG does not apply
        raise CaseError(
            "solver.linear_solver",
            case["solver"]["linear_solver"],
            "'direct' or 'auto' with contact.friction = true (SuperLU; the frictional tangent is unsymmetric)",
            "solver not usable with friction",
        )
    if mat["yield_strength_Pa"] > mat["tensile_strength_Pa"]:
        raise CaseError(
            "material.yield_strength_Pa",
            mat["yield_strength_Pa"],
            f"<= material.tensile_strength_Pa ({mat['tensile_strength_Pa']:g} Pa)",
            "yield above tensile strength",
        )
    check_size(case)
