"""Straight 1x6 strand (Utting & Jones geometry, cases/utting-jones.toml, E = 188 GPa) with
wire-wire contact against Costello's linear theory (G. A. Costello, Theory of Wire Rope,
2nd ed. 1997, ch. 3; independent implementation in ropefem.reference.costello).

The faceted mesh has a smaller metallic area than the round wires (the mesh's own volume
ratio, reported by the geometry stage); Costello is compared on the same area (scaled by that
ratio), which separates the geometric discretisation error from the mechanics.  The strain is
taken from the core's displacement at L/4 and 3L/4 (``axial_strain_mid``).

* Fixed ends (rotation of the end plate prevented): P1, ~3 elements per wire diameter:
  F/eps and the core's share of the force within 3 % (issue 3).
* Free ends (torque-free end plate): the helical wires bend and twist, which P1 tetrahedra
  over-stiffen (locking: 12 % too stiff at 3 el/diam, 7 % at 4.5 - measured, see
  docs/verification.md), so this runs P2, on a short (30 mm) model at 2.5 el/diam to stay
  within the test budget.  Tolerances 6 % (stiffness), 5 % (core share):
  wider than the issue's 3 % because this short model is stiffer than Costello's infinite
  strand under free ends (+4 to +5.4 % in the P2 convergence study of ``make verify``, growing
  with refinement: an end-plate effect of the 2.6-diameter-long model, not a mesh error; a
  one-lay 115 mm model gives -3.4 %).  The issue's 3 % for free ends is NOT demonstrated by this
  test - see docs/verification.md.
"""
import copy
from pathlib import Path

import pytest

from ropefem.case import load_case
from ropefem.fem import solve_case
from ropefem.reference.costello import SimpleStrand

FORCE_N = 40e3
SETUPS = {  # end rotation -> (order, elements per diameter, length m, tol stiffness, tol share)
    "fixed": (1, 3.0, 0.06, 0.03, 0.03),
    "free": (2, 2.5, 0.03, 0.06, 0.05),
}


def _costello(case, mesh, end_rotation):
    w = mesh.info["wires"]
    s = SimpleStrand(w[0]["diameter_m"] / 2, w[1]["diameter_m"] / 2, len(w) - 1, w[1]["lay_angle_rad"],
                     E=case["material"]["youngs_modulus_Pa"], nu=case["material"]["poisson_ratio"])
    ratio = sum(x["volume_m3"] for x in w) / sum(x["analytic_volume_m3"] for x in w)
    return s.response(FORCE_N, end_rotation), ratio


@pytest.mark.parametrize("end_rotation", ["fixed", "free"])
def test_strand_stiffness_and_core_share(tmp_path, end_rotation):
    from geometry import build_mesh

    order, epd, length, tol_k, tol_share = SETUPS[end_rotation]
    case = load_case(Path(__file__).resolve().parents[1] / "cases" / "utting-jones.toml")
    assert case["material"]["youngs_modulus_Pa"] == 188e9
    case = copy.deepcopy(case)
    case["mesh"]["elements_per_diameter"] = epd
    case["placement"]["length_m"] = length
    case["solver"].update(order=order, linear_solver="direct")
    case["load"]["end_rotation"] = end_rotation
    mesh = build_mesh(case, cache_dir=tmp_path, progress=False)
    r = solve_case(case, mesh, axial_force_N=FORCE_N, progress=False).results
    assert r["converged"] and r["newton_iterations"] <= 15
    ref, area_ratio = _costello(case, mesh, end_rotation)
    k_fe = FORCE_N / r["axial_strain_mid"]
    k_ref = area_ratio * FORCE_N / ref.axial_strain
    assert k_fe == pytest.approx(k_ref, rel=tol_k)
    wires = r["wires"]
    total = sum(w["axial_force_N"] for w in wires)
    # section forces add up to the applied force (equilibrium of the cut strand), 1 %
    assert total == pytest.approx(FORCE_N, rel=0.01)
    assert wires[0]["axial_force_N"] / total == pytest.approx(ref.core_share, rel=tol_share)
    # every helical wire takes the same share (symmetry), 2 %
    hel = [w["axial_force_N"] for w in wires[1:]]
    assert max(hel) - min(hel) < 0.02 * max(hel)
    if end_rotation == "free":
        assert abs(r["end_torque_Nm"]) < 1e-6
        # the strand unwinds (Costello: twist against the lay). The twist RATE is not asserted: the
        # measured rates disagree with Costello by up to 28 % depending on how they are taken
        # (an open question, docs/verification.md)
        assert r["end_rotation_rad"] < 0 and r["twist_mid_rad_per_m"] < 0
    else:
        # end torque beside Costello's M_t (same sign convention: positive about the end1 axis), 15 %
        assert abs(r["end_torque_Nm"]) == pytest.approx(abs(ref.torque_Nm), rel=0.15)
