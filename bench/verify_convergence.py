"""``make verify``: mesh-convergence study of the 1x6 strand (cases/utting-jones.toml), P2,
three mesh sizes, fixed and free end rotation, against Costello's theory; plus the load sweep
10-70 kN (Utting & Jones' range) on the middle mesh.  Writes ``verify_convergence.json`` and a
Markdown table ``verify_convergence.md`` (pasted into docs/verification.md).

Environment: ``ROPEFEM_VERIFY_EPD`` = comma-separated elements per wire diameter (default
"2.5,3,3.5": 50-120 k DOFs, what SuperLU handles; about 1-2 h on the shared 2-core machine),
``ROPEFEM_VERIFY_ORDER`` (default 2), ``ROPEFEM_VERIFY_LENGTH`` (strand length in m, default
the case's 60 mm; use 0.115 = one lay for the free-end comparison), ``ROPEFEM_VERIFY_SOLVER``
(default "direct": with contact the AMG path was slower at these sizes); the load sweep runs
with fixed ends at ``ROPEFEM_VERIFY_SWEEP_ORDER`` (default 1: P1 is accurate for fixed ends,
see docs/verification.md) on the middle mesh.
"""
from __future__ import annotations

import copy
import os
import time
from pathlib import Path

from ropefem.io import write_json, write_text

ROOT = Path(__file__).resolve().parents[1]


def _one(case: dict, epd: float, end_rotation: str, force_N: float, cache: Path, order: int | None = None) -> dict:
    from geometry import build_mesh

    from ropefem.fem import solve_case
    from ropefem.reference.costello import SimpleStrand

    c = copy.deepcopy(case)
    c["mesh"]["elements_per_diameter"] = epd
    c["load"]["end_rotation"] = end_rotation
    if order is not None:
        c["solver"]["order"] = order
    mesh = build_mesh(c, cache_dir=cache, progress=False)
    t0 = time.perf_counter()
    sol = solve_case(c, mesh, axial_force_N=force_N, progress=False)
    t = time.perf_counter() - t0
    r = sol.results
    w = mesh.info["wires"]
    ratio = sum(x["volume_m3"] for x in w) / sum(x["analytic_volume_m3"] for x in w)
    ref = SimpleStrand(w[0]["diameter_m"] / 2, w[1]["diameter_m"] / 2, len(w) - 1, w[1]["lay_angle_rad"],
                       E=c["material"]["youngs_modulus_Pa"], nu=c["material"]["poisson_ratio"]).response(force_N, end_rotation)
    total = sum(x["axial_force_N"] for x in r["wires"])
    core_pairs = [p for p in r["contact_pairs"] if p["pair"][1] == 0 and p["contact_force_N"] > 0]
    q = sum(p["line_load_N_per_m"] for p in core_pairs) / max(len(core_pairs), 1)
    return {"elements_per_diameter": epd, "end_rotation": end_rotation, "order": c["solver"]["order"],
            "length_m": c["placement"]["length_m"], "force_N": force_N, "dofs": r["dofs"],
            "newton_iterations": r["newton_iterations"], "solve_s": round(t, 1), "volume_ratio": ratio,
            "strain_mid": r.get("axial_strain_mid"), "strain_end_plate": r["axial_strain"],
            "strain_costello": ref.axial_strain, "strain_costello_mesh_area": ref.axial_strain / ratio,
            "stiffness_fe_N": force_N / r["axial_strain_mid"], "stiffness_costello_mesh_area_N": ratio * force_N / ref.axial_strain,
            "core_share_fe": r["wires"][0]["axial_force_N"] / total, "core_share_costello": ref.core_share,
            "torque_fe_Nm": r["end_torque_Nm"], "torque_costello_Nm": ref.torque_Nm,
            "twist_fe_rad_per_m": r["end_rotation_rad"] / r["strand_length_m"], "twist_costello_rad_per_m": ref.twist_rad_per_m,
            "twist_mid_layer_rad_per_m": r.get("twist_mid_rad_per_m"), "twist_mid_core_rad_per_m": r.get("core_twist_mid_rad_per_m"),
            "core_line_load_fe_N_per_m": q, "core_line_load_costello_N_per_m": ref.contact_line_load_N_per_m,
            "max_von_mises_mid_Pa": [x["max_von_mises_Pa"] for x in r["wires"]], "flags": len(r["flags"])}


def run(out_dir: Path) -> dict:
    from ropefem.case import load_case

    out = Path(out_dir)
    cache = out / "cache"
    case = load_case(ROOT / "cases" / "utting-jones.toml")
    case["solver"]["order"] = int(os.environ.get("ROPEFEM_VERIFY_ORDER", "2"))
    case["solver"]["linear_solver"] = os.environ.get("ROPEFEM_VERIFY_SOLVER", "direct")
    if os.environ.get("ROPEFEM_VERIFY_LENGTH"):
        case["placement"]["length_m"] = float(os.environ["ROPEFEM_VERIFY_LENGTH"])
    sweep_order = int(os.environ.get("ROPEFEM_VERIFY_SWEEP_ORDER", "1"))
    epds = [float(x) for x in os.environ.get("ROPEFEM_VERIFY_EPD", "2.5,3,3.5").split(",")]
    rows = [_one(case, e, er, 40e3, cache) for e in epds for er in ("fixed", "free")]
    sweep = [_one(case, epds[len(epds) // 2], "fixed", f, cache, sweep_order) for f in (10e3, 20e3, 40e3, 60e3, 70e3)]
    res = {"convergence": rows, "load_sweep": sweep}
    write_json(out / "verify_convergence.json", res)
    lines = [f"Strand length {case['placement']['length_m']:g} m, P{case['solver']['order']}, "
             f"{case['solver']['linear_solver']} solver, 40 kN; load sweep P{sweep_order}.", "",
             "| el/diam | ends | DOFs | Newton | F/eps FE (MN) | Costello* (MN) | diff | core share FE | Costello | "
             "torque FE (N m) | Costello | plate rotation / L (rad/m) | Costello |", "|" + "---|" * 13]
    for r in rows:
        lines.append(f"| {r['elements_per_diameter']:g} | {r['end_rotation']} | {r['dofs']} | {r['newton_iterations']} | "
                     f"{r['stiffness_fe_N'] / 1e6:.3f} | {r['stiffness_costello_mesh_area_N'] / 1e6:.3f} | "
                     f"{100 * (r['stiffness_fe_N'] / r['stiffness_costello_mesh_area_N'] - 1):+.1f} % | "
                     f"{r['core_share_fe']:.3f} | {r['core_share_costello']:.3f} | {r['torque_fe_Nm']:.2f} | "
                     f"{r['torque_costello_Nm']:.2f} | {r['twist_fe_rad_per_m']:.3f} | {r['twist_costello_rad_per_m']:.3f} |")
    lines += ["", "\\* Costello on the mesh's metallic area (x mesh volume / exact volume).", "",
              "| F (kN) | eps mid FE (1e-3) | eps Costello (1e-3) | eps Costello, mesh area (1e-3) | torque FE (N m) | Costello |",
              "|---|---|---|---|---|---|"]
    for r in sweep:
        lines.append(f"| {r['force_N'] / 1e3:g} | {1e3 * r['strain_mid']:.3f} | {1e3 * r['strain_costello']:.3f} | "
                     f"{1e3 * r['strain_costello_mesh_area']:.3f} | {r['torque_fe_Nm']:.1f} | {r['torque_costello_Nm']:.1f} |")
    write_text(out / "verify_convergence.md", "\n".join(lines) + "\n")
    return {"rows": len(rows), "table": str(out / "verify_convergence.md")}
