"""Straight 1x6 strand (Utting & Jones geometry, cases/utting-jones.toml, E = 188 GPa) with
wire-wire contact against Costello's linear theory (G. A. Costello, Theory of Wire Rope,
2nd ed. 1997, ch. 3; independent implementation in ropefem.reference.costello).

Like with like: the faceted mesh has polygonal wire sections, a few % smaller than the round
wires (the mesh's own volume per wire, reported by the geometry stage).  Costello is evaluated
on those section areas (``SimpleStrand(core_area_scale, helical_area_scale)``: areas, and the
bending/torsion inertias of similar sections, scaled; helix radius and Poisson contraction on
the true circles, where the curvature-corrected contact acts).  The strain is taken from the
core's displacement at L/4 and 3L/4 (``axial_strain_mid``).

* Fixed ends (end-plate rotation prevented), P1, ~3 elements per wire diameter, 60 mm:
  F/eps and the core's share within 3 % of Costello, end torque within 5 %.
* Free ends (torque-free end plate).  The rigid end plates hold every wire's end section: no
  unwinding of a wire relative to the plate, no Poisson contraction there.  A model much
  shorter than a lay length is therefore partly restrained against unwinding over its whole
  length, and only a model of about one lay length (115 mm) reproduces the infinite strand
  of Costello's free-end theory: that comparison, within 3 %, is in ``make verify``
  (bench/verify_convergence.py: P2, 2.5 el/diam, 91 k DOFs, several minutes; measured numbers
  in docs/verification.md).  This default test runs the short model (P2, 2.5 el/diam, 20 mm,
  within the time budget) and asserts what the physics of a partly restrained strand implies:
  F/eps, the core share and the plate twist lie between Costello's torque-free and
  rotation-fixed values (3 % allowance for the discretisation), the strand unwinds, the plate
  torque is zero and the section forces add up to the applied force.
"""

import copy
from pathlib import Path

import pytest

from ropefem.case import load_case
from ropefem.fem import solve_case
from ropefem.reference.costello import SimpleStrand

FORCE_N = 40e3
SETUPS = {  # end rotation -> (order, elements per diameter, length m)
    "fixed": (1, 3.0, 0.06),
    "free": (2, 2.5, 0.02),
}
TOL = 0.03


def costello_on_mesh(case, info, results):
    """Costello on the section areas the FE integrates (its volume per wire / the exact helical
    wire's: a few % short on straight-sided tetrahedra, ~1 on the curved P2 geometry)."""
    w = info["wires"]
    vol = [x["fe_volume_m3"] for x in results["wires"]]
    s_core = vol[0] / w[0]["analytic_volume_m3"]
    s_hel = sum(vol[1:]) / sum(x["analytic_volume_m3"] for x in w[1:])
    return SimpleStrand(
        w[0]["diameter_m"] / 2,
        w[1]["diameter_m"] / 2,
        len(w) - 1,
        w[1]["lay_angle_rad"],
        E=case["material"]["youngs_modulus_Pa"],
        nu=case["material"]["poisson_ratio"],
        helix_radius_m=w[1]["helix_radius_m"],
        core_area_scale=s_core,
        helical_area_scale=s_hel,
    )


@pytest.mark.parametrize("end_rotation", ["fixed", "free"])
def test_strand_stiffness_and_core_share(tmp_path, end_rotation):
    from geometry import build_mesh

    order, epd, length = SETUPS[end_rotation]
    case = load_case(Path(__file__).resolve().parents[1] / "cases" / "utting-jones.toml")
    assert case["material"]["youngs_modulus_Pa"] == 188e9
    case = copy.deepcopy(case)
    case["mesh"]["elements_per_diameter"] = epd
    case["placement"]["length_m"] = length
    case["solver"].update(order=order, linear_solver="direct")
    case["load"]["end_rotation"] = end_rotation
    mesh = build_mesh(case, cache_dir=tmp_path, progress=False)
    r = solve_case(case, mesh, axial_force_N=FORCE_N, progress=False).results.to_json()
    first = [h for h in r["newton_history"] if h.get("augmentation", 0) == 0]
    assert r["converged"] and len(first) <= 15 and r["newton_iterations"] <= 30  # penalty solve, then Uzawa
    strand = costello_on_mesh(case, mesh.info, r)
    k_fe = FORCE_N / r["axial_strain_mid"]
    wires = r["wires"]
    total = sum(w["axial_force_N"] for w in wires)
    # section forces add up to the applied force (equilibrium of the cut strand), 1 %
    assert total == pytest.approx(FORCE_N, rel=0.01)
    share = wires[0]["axial_force_N"] / total
    # every helical wire takes the same share (symmetry), 2 %
    hel = [w["axial_force_N"] for w in wires[1:]]
    assert max(hel) - min(hel) < 0.02 * max(hel)
    fixed, free = strand.response(FORCE_N, "fixed"), strand.response(FORCE_N, "free")
    if end_rotation == "fixed":
        assert k_fe == pytest.approx(FORCE_N / fixed.axial_strain, rel=TOL)
        assert share == pytest.approx(fixed.core_share, rel=TOL)
        # end torque beside Costello's M_t (same sign convention: positive about the end1 axis), 5 %
        assert r["end_torque_Nm"] == pytest.approx(fixed.torque_Nm, rel=0.05)
    else:
        assert abs(r["end_torque_Nm"]) < 1e-6
        # partly restrained strand: between Costello's torque-free and rotation-fixed responses
        assert (1 - TOL) * FORCE_N / free.axial_strain < k_fe < (1 + TOL) * FORCE_N / fixed.axial_strain
        assert (1 - TOL) * fixed.core_share < share < (1 + TOL) * free.core_share
        twist = r["end_rotation_rad"] / r["strand_length_m"]
        assert (1 + TOL) * free.twist_rad_per_m < twist < 0  # unwinds, less than the free strand
