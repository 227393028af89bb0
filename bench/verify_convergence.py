"""``make verify``: the 1x6 strand (cases/utting-jones.toml, E = 188 GPa, 40 kN) against
Costello's linear theory (ropefem.reference.costello), written to ``verify_convergence.json``
and the Markdown tables ``verify_convergence.md`` (pasted into docs/verification.md).

Three parts, each on meshes built from the case with only the keys named here changed:

1. Mesh convergence, fixed ends: P2 at three sizes (``ROPEFEM_VERIFY_EPD``, elements per wire
   diameter, default "2.5,3,3.5") on a ``ROPEFEM_VERIFY_LENGTH`` strand (default 0.03 m; with
   the end rotation fixed the wires only stretch and the end zones are short).  F/eps, core
   share and end torque; the observed convergence order and a Richardson extrapolation of F/eps.
2. Free ends (torque-free end plate) on one lay length (``ROPEFEM_VERIFY_FREE_EPD``, default
   "2.5"; ``ROPEFEM_VERIFY_FREE_LENGTH``, default the case's lay length 0.11534 m), judged; and,
   shown but not judged, on shorter strands (``ROPEFEM_VERIFY_FREE_SHORT``, default
   "0.02,0.03,0.06" m) at the first free size: shorter models are held by the rigid end plates
   against unwinding over a large part of their length (end effect).
3. Load sweep 10-70 kN (Utting & Jones' range), fixed ends, ``ROPEFEM_VERIFY_SWEEP_ORDER``
   (default 1: P1 is accurate when the wires only stretch) at the middle size, short strand.

Costello is evaluated like with like: on the section areas of the FE mesh (polygonal wire
sections, from the mesh's volumes; ``SimpleStrand(core_area_scale, helical_area_scale)``) with
the true helix radius - and also on the exact round wires.  Pass/fail: F/eps and core share
within 3 % of Costello on the mesh's sections, end torque (fixed) or plate twist
(free) within 5 %; the verdicts are in the JSON (``pass``) and the table.

Solver ``ROPEFEM_VERIFY_SOLVER`` (default "direct", SuperLU: with contact the iterative path
was slower at these sizes).  Wall and CPU seconds per solve and the peak RSS are recorded
(shared machine: wall times are upper bounds).
"""

from __future__ import annotations

import copy
import math
import os
import resource
import time
from pathlib import Path

from scipy.optimize import brentq

from geometry import build_mesh
from ropefem.case import load_case
from ropefem.fem import build_problem, solve_case
from ropefem.io import write_json, write_text
from ropefem.reference.costello import SimpleStrand

ROOT = Path(__file__).resolve().parents[1]
FORCE_N = 40e3
TOL = {"stiffness": 0.03, "core_share": 0.03, "torque": 0.05, "twist": 0.05}


def costello_for_mesh(case: dict, info: dict, exact: bool = False):
    """Costello's strand on the FE mesh's section areas (or the exact round wires)."""
    w = info["wires"]
    s_core = w[0]["volume_m3"] / w[0]["analytic_volume_m3"]
    s_hel = sum(x["volume_m3"] for x in w[1:]) / sum(x["analytic_volume_m3"] for x in w[1:])
    R1, R2 = w[0]["diameter_m"] / 2, w[1]["diameter_m"] / 2
    return SimpleStrand(
        R1,
        R2,
        len(w) - 1,
        w[1]["lay_angle_rad"],
        E=case["material"]["youngs_modulus_Pa"],
        nu=case["material"]["poisson_ratio"],
        helix_radius_m=w[1]["helix_radius_m"],
        core_area_scale=1.0 if exact else s_core,
        helical_area_scale=1.0 if exact else s_hel,
    )


def _one(
    case: dict,
    epd: float,
    end_rotation: str,
    force_N: float,
    cache: Path,
    *,
    length_m: float,
    order: int | None = None,
    sweep: dict | None = None,
) -> dict:
    c = copy.deepcopy(case)
    c["mesh"]["elements_per_diameter"] = epd
    c["load"]["end_rotation"] = end_rotation
    c["placement"]["length_m"] = length_m
    if order is not None:
        c["solver"]["order"] = order
    mesh = build_mesh(c, cache_dir=cache, progress=False)
    t0, c0 = time.perf_counter(), time.process_time()
    if sweep is not None:  # one problem for the whole load sweep, each level started from the last
        sweep.setdefault("problem", build_problem(c, mesh))
        sol = sweep["problem"].solve(force_N, start=sweep.get("start"))
        sweep["start"] = sol.start
    else:
        sol = solve_case(c, mesh, axial_force_N=force_N, progress=False)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    r = sol.results.to_json()
    ref = costello_for_mesh(c, mesh.info).response(force_N, end_rotation)
    ref_exact = costello_for_mesh(c, mesh.info, exact=True).response(force_N, end_rotation)
    total = sum(x["axial_force_N"] for x in r["wires"])
    k_fe = force_N / r["axial_strain_mid"]
    share = r["wires"][0]["axial_force_N"] / total
    twist = r["end_rotation_rad"] / r["strand_length_m"]
    row = {
        "elements_per_diameter": epd,
        "end_rotation": end_rotation,
        "order": c["solver"]["order"],
        "length_m": length_m,
        "force_N": force_N,
        "dofs": r["dofs"],
        "elements": r["elements"],
        "newton_iterations": r["newton_iterations"],
        "solve_wall_s": round(wall, 1),
        "solve_cpu_s": round(cpu, 1),
        "peak_rss_MiB": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024),
        "area_scale_core": mesh.info["wires"][0]["volume_m3"] / mesh.info["wires"][0]["analytic_volume_m3"],
        "strain_mid": r["axial_strain_mid"],
        "strain_end_plate": r["axial_strain"],
        "strain_costello": ref.axial_strain,
        "strain_costello_exact": ref_exact.axial_strain,
        "stiffness_fe_N": k_fe,
        "stiffness_costello_N": force_N / ref.axial_strain,
        "stiffness_costello_exact_N": force_N / ref_exact.axial_strain,
        "section_force_sum_N": total,
        "core_share_fe": share,
        "core_share_costello": ref.core_share,
        "core_share_costello_exact": ref_exact.core_share,
        "torque_fe_Nm": r["end_torque_Nm"],
        "torque_costello_Nm": ref.torque_Nm,
        "twist_fe_rad_per_m": twist,
        "twist_costello_rad_per_m": ref.twist_rad_per_m,
        "twist_costello_exact_rad_per_m": ref_exact.twist_rad_per_m,
        "twist_mid_layer_rad_per_m": r.get("twist_mid_rad_per_m"),
        "twist_mid_core_rad_per_m": r.get("core_twist_mid_rad_per_m"),
        "flags": len(r["flags"]),
    }
    row["err_stiffness"] = k_fe / row["stiffness_costello_N"] - 1
    row["err_core_share"] = share / ref.core_share - 1
    if end_rotation == "fixed":
        row["err_torque"] = r["end_torque_Nm"] / ref.torque_Nm - 1
        third = abs(row["err_torque"]) <= TOL["torque"]
    else:
        row["err_twist"] = twist / ref.twist_rad_per_m - 1
        third = abs(row["err_twist"]) <= TOL["twist"]
    row["pass"] = bool(
        abs(row["err_stiffness"]) <= TOL["stiffness"]
        and abs(row["err_core_share"]) <= TOL["core_share"]
        and third
        and abs(total / force_N - 1) <= 0.01
    )
    print(
        f"   {end_rotation} P{row['order']} {epd:g} el/diam L={length_m:g} m: {row['dofs']} DOFs, "
        f"F/eps {k_fe / 1e6:.3f} MN ({100 * row['err_stiffness']:+.2f} %), {wall:.0f} s",
        flush=True,
    )
    return row


def observed_order(h: list[float], f: list[float]) -> dict:
    """Observed order p and extrapolated f0 of f(h) = f0 + C h^p from three sizes (any ratios).

    Solves (f3 - f2)/(f2 - f1) = (h3^p - h2^p)/(h2^p - h1^p) for p (h1 < h2 < h3)
    (Roache 1998, *Verification and Validation in Computational Science and Engineering*,
    generalised Richardson extrapolation).  Returns None entries when the three values are
    not monotone (no asymptotic range).
    """
    (h1, f1), (h2, f2), (h3, f3) = sorted(zip(h, f))
    ratio = (f3 - f2) / (f2 - f1) if f2 != f1 else math.nan
    if not ratio > 0:
        return {"p": None, "f0": None, "monotone": False}
    g = lambda p: (h3**p - h2**p) / (h2**p - h1**p) - ratio
    try:
        p = brentq(g, 0.05, 12.0)
    except ValueError:
        return {"p": None, "f0": None, "monotone": True}
    f0 = f1 - (f2 - f1) / ((h2 / h1) ** p - 1)
    return {"p": p, "f0": f0, "monotone": True}


def _pct(x: float | None) -> str:
    return "—" if x is None else f"{100 * x:+.2f} %"


def run(out_dir: Path) -> dict:
    out = Path(out_dir)
    cache = out / "cache"
    case = load_case(ROOT / "cases" / "utting-jones.toml")
    case["solver"]["order"] = int(os.environ.get("ROPEFEM_VERIFY_ORDER", "2"))
    case["solver"]["linear_solver"] = os.environ.get("ROPEFEM_VERIFY_SOLVER", "direct")
    L = float(os.environ.get("ROPEFEM_VERIFY_LENGTH", "0.03"))
    lay = float(case["strand"]["layers"][0]["lay_length_m"])
    L_free = float(os.environ.get("ROPEFEM_VERIFY_FREE_LENGTH", str(lay)))
    sweep_order = int(os.environ.get("ROPEFEM_VERIFY_SWEEP_ORDER", "1"))
    epds = [float(x) for x in os.environ.get("ROPEFEM_VERIFY_EPD", "2.5,3,3.5").split(",")]
    free_epds = [float(x) for x in os.environ.get("ROPEFEM_VERIFY_FREE_EPD", "2.5").split(",")]
    res = _solve_all(case, cache, L, L_free, sweep_order, epds, free_epds)
    write_json(out / "verify_convergence.json", res)
    lines = (
        _convergence_table(res, case["solver"]["order"], L)
        + _free_table(res)
        + _sweep_table(res, sweep_order, epds[len(epds) // 2], L)
        + [
            "",
            f"Total {res['total_wall_s']:.0f} s wall, {res['total_cpu_s']:.0f} s CPU (shared 2-core machine). "
            f"Verdict (F/eps and core share within 3 %, torque/twist within 5 %, fixed and one-lay free): "
            f"{'PASS' if res['pass'] else 'FAIL'}.",
        ]
    )
    write_text(out / "verify_convergence.md", "\n".join(lines) + "\n")
    return {"pass": res["pass"], "table": str(out / "verify_convergence.md"), "wall_s_solves": res["total_wall_s"]}


def _solve_all(case: dict, cache: Path, L, L_free, sweep_order, epds, free_epds) -> dict:
    """Every solve of the three parts, the observed orders and the verdict (verify_convergence.json)."""
    t_all, c_all = time.perf_counter(), time.process_time()
    free = [_one(case, e, "free", FORCE_N, cache, length_m=L_free) for e in free_epds]
    conv = [_one(case, e, "fixed", FORCE_N, cache, length_m=L) for e in epds]
    d = case["strand"]["layers"][0]["wire_diameter_m"]
    hs = [d / r["elements_per_diameter"] for r in conv]
    order = (
        {
            q: observed_order(hs, [r[q] for r in conv])
            for q in ("stiffness_fe_N", "err_stiffness", "core_share_fe", "torque_fe_Nm")
        }
        if len(conv) == 3
        else {}
    )
    shorter = [float(x) for x in os.environ.get("ROPEFEM_VERIFY_FREE_SHORT", "0.02,0.03,0.06").split(",") if x]
    free_short = [_one(case, min(free_epds), "free", FORCE_N, cache, length_m=x) for x in shorter]
    shared: dict = {}
    sweep = [
        _one(case, epds[len(epds) // 2], "fixed", f, cache, length_m=L, order=sweep_order, sweep=shared)
        for f in (10e3, 20e3, 40e3, 60e3, 70e3)
    ]
    return {
        "convergence_fixed": conv,
        "observed_order": order,
        "free_one_lay": free,
        "free_short": free_short,
        "load_sweep": sweep,
        "tolerances": TOL,
        "total_wall_s": round(time.perf_counter() - t_all, 1),
        "total_cpu_s": round(time.process_time() - c_all, 1),
        "pass": all(r["pass"] for r in conv + free),
    }


def _convergence_table(res: dict, order_p: int, L: float) -> list[str]:
    """Markdown: the fixed-end mesh convergence, then the observed orders."""
    conv, order = res["convergence_fixed"], res["observed_order"]
    lines = [
        "Utting & Jones strand, 40 kN, direct solver. Costello* = on the mesh's section areas "
        "(true helix radius); Costello = exact round wires.",
        "",
        f"**Fixed ends, P{order_p}, {L:g} m strand:**",
        "",
        "| el/diam | DOFs | Newton | solve wall / CPU (s) | F/eps FE (MN) | Costello* | diff | Costello exact | "
        "core share FE | Costello* | diff | torque FE (N m) | Costello* | diff |",
        "|" + "---|" * 14,
    ]
    for r in conv:
        lines.append(
            f"| {r['elements_per_diameter']:g} | {r['dofs']} | {r['newton_iterations']} | "
            f"{r['solve_wall_s']:.0f} / {r['solve_cpu_s']:.0f} | {r['stiffness_fe_N'] / 1e6:.3f} | "
            f"{r['stiffness_costello_N'] / 1e6:.3f} | {_pct(r['err_stiffness'])} | "
            f"{r['stiffness_costello_exact_N'] / 1e6:.3f} | {r['core_share_fe']:.4f} | "
            f"{r['core_share_costello']:.4f} | {_pct(r['err_core_share'])} | {r['torque_fe_Nm']:.2f} | "
            f"{r['torque_costello_Nm']:.2f} | {_pct(r['err_torque'])} |"
        )
    if order:
        lines += ["", _observed_order_line(order, conv[0]["stiffness_costello_exact_N"])]
    return lines


def _observed_order_line(order: dict, k_ex: float) -> str:
    """The observed orders of F/eps, its error vs Costello*, core share and torque, in words."""
    o = order["stiffness_fe_N"]
    oe = order["err_stiffness"]
    return (
        "Observed order (h = d / el-per-diam, generalised Richardson): "
        + (
            f"F/eps p = {o['p']:.2f}, extrapolated F/eps = {o['f0'] / 1e6:.3f} MN "
            f"({_pct(o['f0'] / k_ex - 1)} vs Costello on exact wires)"
            if o["p"]
            else "F/eps not monotone"
        )
        + "; "
        + (
            f"F/eps error vs Costello*: p = {oe['p']:.2f}, extrapolated {_pct(oe['f0'])}"
            if oe["p"]
            else "F/eps error vs Costello* not monotone (no asymptotic range)"
        )
        + "; "
        + ", ".join(
            f"{k} p = {order[k]['p']:.2f}" if order[k]["p"] else f"{k}: not monotone"
            for k in ("core_share_fe", "torque_fe_Nm")
        )
        + "."
    )


def _free_table(res: dict) -> list[str]:
    """Markdown: free ends, one lay length (judged) and the shorter strands (shown)."""
    lines = [
        "",
        "**Free ends (torque-free end plate):**",
        "",
        "| el/diam | length (m) | DOFs | Newton | solve wall / CPU (s) | F/eps FE (MN) | Costello* | diff | "
        "core share FE | Costello* | diff | plate twist / L (rad/m) | Costello* | diff | pass |",
        "|" + "---|" * 15,
    ]
    for r in res["free_one_lay"] + res["free_short"]:
        lines.append(
            f"| {r['elements_per_diameter']:g} | {r['length_m']:g} | {r['dofs']} | {r['newton_iterations']} | "
            f"{r['solve_wall_s']:.0f} / {r['solve_cpu_s']:.0f} | {r['stiffness_fe_N'] / 1e6:.3f} | "
            f"{r['stiffness_costello_N'] / 1e6:.3f} | {_pct(r['err_stiffness'])} | {r['core_share_fe']:.4f} | "
            f"{r['core_share_costello']:.4f} | {_pct(r['err_core_share'])} | {r['twist_fe_rad_per_m']:.3f} | "
            f"{r['twist_costello_rad_per_m']:.3f} | {_pct(r['err_twist'])} | {'yes' if r['pass'] else 'no'} |"
        )
    return lines


def _sweep_table(res: dict, sweep_order: int, epd: float, L: float) -> list[str]:
    """Markdown: the load sweep, fixed ends."""
    lines = [
        "",
        f"**Load sweep, fixed ends, P{sweep_order}, {epd:g} el/diam, {L:g} m:**",
        "",
        "| F (kN) | eps mid FE (1e-3) | Costello* (1e-3) | Costello exact (1e-3) | torque FE (N m) "
        "| Costello* | Newton |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in res["load_sweep"]:
        lines.append(
            f"| {r['force_N'] / 1e3:g} | {1e3 * r['strain_mid']:.4f} | {1e3 * r['strain_costello']:.4f} | "
            f"{1e3 * r['strain_costello_exact']:.4f} | {r['torque_fe_Nm']:.2f} | {r['torque_costello_Nm']:.2f} | "
            f"{r['newton_iterations']} |"
        )
    return lines
