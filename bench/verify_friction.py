"""Coulomb friction studies (``python -m bench.verify --only friction``), written to
``<out>/friction.json``:

* Cattaneo-Mindlin stick zone of two identical cylinders (Johnson 1985 sec. 7.2) at the seed's
  mu = 0.12 and 0.25, two mesh sizes (b/8, b/12): c / c_ref, the stick-zone centre offset / b
  (the frozen-normal bias, which scales with (b/R) / mu), the Q balance, Newton iterations.
* The coarse 1x6 strand (Utting & Jones geometry, 30 mm, fixed ends, 20 kN) frictionless vs
  mu = 0.12 (P1 and P2): strains, core force, torque, Newton iterations, CPU and wall time.
Timings are CPU (process) and wall seconds on whatever machine runs it (say whether it was shared).
"""

from __future__ import annotations

import copy
import tempfile
import time
from pathlib import Path

from ropefem.io import write_json
from ropefem.verification.cases import TINY_1X6_TOML

# the tests' tiny strand, at the default order (P2) unless a run overrides it
STRAND = TINY_1X6_TOML.replace('name = "tiny-1x6"', 'name = "verify-1x6-friction"').replace("order = 1\n", "")


def _cattaneo() -> list[dict]:
    from ropefem.verification.friction_cases import cattaneo_cylinders

    rows = []
    for mu in (0.12, 0.25):
        for epb in (8.0, 12.0):
            s = cattaneo_cylinders(mu, ratio=0.5, elements_per_b=epb)
            rows.append(
                {
                    "mu": mu,
                    "elements_per_b": epb,
                    "dofs": s["dofs"],
                    "converged": s["res"].converged,
                    "newton_iterations": [i["iterations"] for i in s["res"].increments],
                    "b_fe_m": s["b_fe"],
                    "c_fe_m": s["c_fe"],
                    "c_ref_m": s["c_ref"],
                    "c_over_c_ref": s["c_fe"] / s["c_ref"],
                    "stick_centre_over_b": (s["stick_centre_m"] or 0.0) / s["b_fe"],
                    "Q_fe_over_Q": s["Q_fe"] / s["Q"],
                    "cpu_s": s["cpu_s"],
                    "wall_s": s["wall_s"],
                }
            )
    return rows


def _strand(order: int) -> dict:
    from geometry import build_mesh
    from ropefem.case import load_case
    from ropefem.fem import solve_case

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "c.toml"
        p.write_text(STRAND + f"order = {order}\n")
        c0 = load_case(p)
        c1 = copy.deepcopy(c0)
        c1["contact"]["friction"] = True
        mesh = build_mesh(c0, cache_dir=Path(d) / "cache", progress=False)
        out = {}
        for name, c in (("frictionless", c0), ("friction_mu_0.12", c1)):
            t, cp = time.perf_counter(), time.process_time()
            r = solve_case(c, mesh, progress=False).results.to_json()
            out[name] = {
                "dofs": r["dofs"],
                "newton_iterations": r["newton_iterations"],
                "axial_strain": r["axial_strain"],
                "axial_strain_mid": r["axial_strain_mid"],
                "end_torque_Nm": r["end_torque_Nm"],
                "core_axial_force_N": r["wires"][0]["axial_force_N"],
                "stick_fraction_core_pairs": [
                    p_.get("stick_fraction") for p_ in r["contact_pairs"] if p_["contact_force_N"] > 0
                ],
                "cpu_s": time.process_time() - cp,
                "wall_s": time.perf_counter() - t,
            }
        a, b = out["frictionless"], out["friction_mu_0.12"]
        out["relative_change"] = {
            k: b[k] / a[k] - 1 for k in ("axial_strain", "axial_strain_mid", "end_torque_Nm", "core_axial_force_N")
        }
        return out


def run(out_dir: Path) -> dict:
    res = {"cattaneo": _cattaneo(), "strand_P1": _strand(1), "strand_P2": _strand(2)}
    write_json(Path(out_dir) / "friction.json", res)
    return {
        "cattaneo_c_over_c_ref": [r["c_over_c_ref"] for r in res["cattaneo"]],
        "strand_P1_strain_change": res["strand_P1"]["relative_change"]["axial_strain"],
        "strand_P2_strain_change": res["strand_P2"]["relative_change"]["axial_strain"],
    }
