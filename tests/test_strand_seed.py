"""The seed's straight 15 mm 1x6 strand (cases/1x6.toml) at 85 kN, fixed ends.

The seed (Sec. 5.3.1) quotes ~770 MPa von Mises "along the strand" from Wokem (2015) at 85 kN.
Our reference is Costello's theory (Theory of Wire Rope, 1997, ch. 3; ropefem.reference.costello):
the FE strand-axial force of every wire in the mid-section must agree within 3 % with Costello's
load share on the mesh's own wire sections (each wire's Costello force at the same strain scaled
by its mesh volume / exact volume, then normalised to the applied force).  The strand is
shortened to 0.1 m (still 20 outer-wire diameters) to keep the test fast.
The comparison of the resulting wire stress with the quoted 770 MPa is in docs/verification.md
(a quoted number, not a checkable reference: the seed does not give its wire sizes).
"""

from pathlib import Path

import pytest

from ropefem.case import load_case
from ropefem.fem import solve_case
from ropefem.reference.costello import SimpleStrand


def test_seed_strand_85kN_wire_forces_vs_costello(tmp_path):
    from geometry import build_mesh

    case = load_case(Path(__file__).resolve().parents[1] / "cases" / "1x6.toml")
    case["mesh"]["elements_per_diameter"] = 3.0
    case["solver"]["order"] = 1
    case["solver"]["linear_solver"] = "direct"
    case["load"]["end_rotation"] = "fixed"
    case["placement"]["length_m"] = 0.1
    mesh = build_mesh(case, cache_dir=tmp_path, progress=False)
    r = solve_case(case, mesh, axial_force_N=85e3, progress=False).results.to_json()
    assert r["converged"]
    w = mesh.info["wires"]
    ref = SimpleStrand(
        w[0]["diameter_m"] / 2,
        w[1]["diameter_m"] / 2,
        6,
        w[1]["lay_angle_rad"],
        E=case["material"]["youngs_modulus_Pa"],
        nu=case["material"]["poisson_ratio"],
    ).response(85e3)
    share = [
        (ref.core_force_N if x["layer"] == 0 else (ref.axial_force_N - ref.core_force_N) / 6)
        * x["volume_m3"]
        / x["analytic_volume_m3"]
        for x in w
    ]
    for fe, s_i in zip(r["wires"], share):
        assert fe["axial_force_N"] == pytest.approx(85e3 * s_i / sum(share), rel=0.03), fe["name"]
    # the equivalent stress in the middle of the wires is a result only below yield (flagged otherwise)
    for fe in r["wires"]:
        assert fe["max_von_mises_Pa"] is None or fe["max_von_mises_Pa"] <= case["material"]["yield_strength_Pa"]
