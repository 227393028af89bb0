"""Contact solver benchmark (``make bench``; figures to ``<out>/bench_contact.json``, never a test).

* Hertz two-cylinder problem (P2): time per phase, accuracy of b and p0 vs Hertz.
* A strand case (default ``cases/1x36.toml`` as the FINE model: P2 at ``ROPEFEM_BENCH_EPD``
  = 3.6 elements per wire diameter, ~1.1 M DOFs; ``ROPEFEM_BENCH_CASE`` / ``ROPEFEM_BENCH_EPD`` /
  ``ROPEFEM_BENCH_ORDER`` override, ``ROPEFEM_BENCH_EPD=case`` keeps the case file's mesh): DOFs,
  Newton iterations, time per phase (timings.json of the solve, wall) and CPU seconds, the linear
  solver with its CG iterations per Newton step, peak RSS.  Target: >= 1 M DOFs,
  <= 10 Newton iterations, <= 8 min in total.
Timings are wall-clock on a shared 2-core machine: treat them as upper bounds.
"""

from __future__ import annotations

import os
import resource
import time
from pathlib import Path

import numpy as np

from ropefem.io import write_json

ROOT = Path(__file__).resolve().parents[1]


def _hertz() -> dict:
    from skfem import Basis, ElementTetP2, ElementVector

    from ropefem.fem.assembly import elasticity_matrix
    from ropefem.fem.contact import Surface, assemble_operator, build_pair
    from ropefem.fem.controls import Controls
    from ropefem.fem.newton import NewtonOptions, solve_contact
    from ropefem.fem.solvers import get_solver
    from ropefem.reference.hertz import line_contact
    from ropefem.verification.meshes import hertz_boundaries, hertz_cylinders_mesh

    R, E, nu, T, b_t, gap = 10e-3, 200e9, 0.3, 0.05e-3, 0.2e-3, 1e-9
    P = np.pi * E / (2 * (1 - nu**2)) * b_t**2 / (4 * R / 2)
    t0 = time.perf_counter()
    m = hertz_cylinders_mesh(R, T, b_t / 8, 1e-3, 2 * b_t, 0.25, gap_m=gap)
    bd = hertz_boundaries(m, R, T, gap)
    basis = Basis(m, ElementVector(ElementTetP2()))
    t1 = time.perf_counter()
    K = elasticity_matrix(basis, E, nu)
    t2 = time.perf_counter()
    rows = build_pair(
        m,
        basis,
        Surface("t", 1, bd["tcurv"], E, nu, R),
        Surface("b", 0, bd["bcurv"], E, nu, R),
        search_m=0.05e-3,
        penalty_factor=10.0,
        order=2,
    )
    op = assemble_operator([rows], basis.N)
    t3 = time.perf_counter()
    d = lambda f, c=None: basis.get_dofs(f).all() if c is None else basis.get_dofs(f).all(c)
    ctl = Controls(fixed=np.concatenate([d(bd["bflat"]), d(bd["tflat"]), d(bd["ends"], "u^3"), d(bd["sym"], "u^1")]))
    mode = np.zeros(basis.N)
    mode[d(bd["tflat"], "u^2")] = -1.0
    ctl.add("press", mode, "force", P * T / 2)
    res = solve_contact(K, np.zeros(basis.N), op, ctl, get_solver("direct"), NewtonOptions(max_iter=30, rtol=1e-8))
    t4 = time.perf_counter()
    p = op.pressure(res.u)
    x = rows.x[:, 0]
    b_fe = float(np.sqrt(4 * np.sum(p * op.w * x**2) / np.sum(p * op.w)))
    uf, inv = np.unique(rows.slave_facet, return_inverse=True)
    pf = np.bincount(inv, weights=p * op.w) / np.bincount(inv, weights=op.w)
    ref = line_contact(P, R, R, E, nu)
    return {
        "dofs": int(basis.N),
        "newton_iterations": res.iterations,
        "b_fe_m": b_fe,
        "b_hertz_m": ref.half_width_m,
        "p0_fe_Pa": float(pf.max()),
        "p0_hertz_Pa": ref.peak_pressure_Pa,
        "time_s": {"mesh": t1 - t0, "assembly": t2 - t1, "contact_search": t3 - t2, "newton": t4 - t3},
    }


def _strand(case_path: Path, epd: float | None, out: Path, order: int | None = 2) -> dict:
    from geometry import build_mesh
    from ropefem.case import load_case
    from ropefem.fem import solve_case
    from ropefem.solution_io import write_solution

    case = load_case(case_path)
    if epd:
        case["mesh"]["elements_per_diameter"] = epd
    if order:
        case["solver"]["order"] = order
    if case["load"]["axial_force_N"] is None and case["load"]["axial_displacement_m"] is None:
        case["load"]["axial_force_N"] = 50e3
    t0 = time.perf_counter()
    c0 = time.process_time()
    mesh = build_mesh(case, progress=True)
    t1 = time.perf_counter()
    c1 = time.process_time()
    sol = solve_case(case, mesh, progress=True)
    t2 = time.perf_counter()
    c2 = time.process_time()
    write_solution(sol, out / f"bench_contact_{case['name']}", vtu=False)
    r = sol.results.to_json()
    hist = r.get("newton_history", [])
    return {
        "case": case["name"],
        "dofs": r["dofs"],
        "order": r.get("order"),
        "elements": r.get("elements"),
        "elements_per_diameter": case["mesh"]["elements_per_diameter"],
        "contact_points": r.get("contact", {}).get("points"),
        "newton_iterations": r["newton_iterations"],
        "cg_iterations_per_step": [h.get("cg_iterations") for h in hist],
        "linear_rtol_per_step": [h.get("linear_rtol") for h in hist],
        "active_per_step": [h.get("active") for h in hist],
        "changed_per_step": [h.get("changed") for h in hist],
        "reaction_force_N": r.get("reaction_force_N"),
        "axial_strain": r.get("axial_strain"),
        "mesh_s": t1 - t0,
        "solve_s": t2 - t1,
        "total_s": t2 - t0,
        "mesh_cpu_s": c1 - c0,
        "solve_cpu_s": c2 - c1,
        "timings": sol.timings,
        "machine_note": "wall-clock on a shared 2-core machine unless re-measured idle",
        "peak_rss_GiB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20,
        "targets": {
            "dofs>=1e6": r["dofs"] >= 1e6,
            "newton<=10": r["newton_iterations"] <= 10,
            "total<=480s": (t2 - t0) <= 480,
        },
    }


def run(out_dir: Path) -> dict:
    out = Path(out_dir)
    res = {} if os.environ.get("ROPEFEM_BENCH_SKIP_HERTZ") else {"hertz": _hertz()}
    case = Path(os.environ.get("ROPEFEM_BENCH_CASE", ROOT / "cases" / "1x36.toml"))
    e = os.environ.get("ROPEFEM_BENCH_EPD", "3.6")
    epd = None if e == "case" else float(e)
    o = os.environ.get("ROPEFEM_BENCH_ORDER", "2")
    try:
        res["strand"] = _strand(case, epd, out, None if o == "case" else int(o))
    except Exception as exc:  # a failed bench is a figure too: say why
        res["strand"] = {"case": str(case), "error": f"{type(exc).__name__}: {exc}"}
    write_json(out / "bench_contact.json", res)
    return res
