"""Load similitude: machine rope -> model strand, and the stop on impossible loads."""

import math

import numpy as np
import pytest

from geometry.spec import strand_metallic_area
from ropefem.case import strand_case_spec
from ropefem.fatigue.similitude import similitude
from ropefem.fatigue.spec import check, rope_properties
from ropefem.schema import CaseError, validate


def _case(core=0.005, wire=0.005, rope=None):
    return validate(
        strand_case_spec(),
        {
            "name": "t",
            "strand": {
                "construction": "1x6",
                "core_diameter_m": core,
                "layers": [{"n_wires": 6, "wire_diameter_m": wire, "lay_length_m": 0.12, "direction": "Z"}],
            },
            "placement": {"kind": "straight", "length_m": 0.1},
            "rope": rope or {},
        },
    )


def test_default_rope_en12385_breaking_force_and_feyrer_area():
    # EN 12385-4: F_min = K d^2 R_r / 1000 kN (d in mm, R_r in N/mm^2); K = 0.356 (6x36 IWRC);
    # Feyrer (2015) Table 1.9: metallic area C d^2, C = 0.460.  Tolerance: round-off.
    mbf, area = rope_properties(_case()["rope"])
    # default rope: 2-3/4 in = 69.85 mm
    assert mbf == pytest.approx(0.356 * 69.85**2 * 1960 / 1000 * 1e3, rel=1e-12)  # 3404.4 kN
    assert area == pytest.approx(0.460 * 0.06985**2, rel=1e-12)  # 2244 mm^2


def test_area_ratio_gives_equal_nominal_stress():
    case = _case()
    sim = similitude(case)
    t_rope = np.array([0.0, 1.375e6])
    t_model = sim.model_tension(t_rope)
    a_strand = 7 * math.pi / 4 * 0.005**2
    assert strand_metallic_area(case["strand"]) == pytest.approx(a_strand, rel=1e-12)
    assert t_model[1] / a_strand == pytest.approx(1.375e6 / (0.460 * 0.06985**2), rel=1e-12)
    sim.check(t_rope)  # 613 MPa nominal: passes


def test_seed_direct_load_on_15mm_strand_stops():
    # the seed's 1,375 kN applied unscaled to a 15 mm 1x6 strand (seven 5 mm wires, R_m 1770 MPa:
    # aggregate breaking force 7 pi/4 (5 mm)^2 1770 MPa = 243 kN) is 5.65x the strand's breaking force
    sim = similitude(_case(rope={"load_mapping": "direct"}))
    ratio = 1.375e6 / (7 * math.pi / 4 * 0.005**2 * 1770e6)
    with pytest.raises(CaseError) as err:
        sim.check(np.array([1.375e6]))
    msg = str(err.value)
    assert "breaking force" in msg and f"{ratio:.2f}x" in msg and "\n" not in msg


def test_nominal_yield_stops():
    # nominal 1600 MPa: above yield (1500 MPa) but below the tensile strength (1770 MPa)
    sim = similitude(_case(rope={"metallic_area_m2": 5e-4, "minimum_breaking_force_N": 5e5}))
    with pytest.raises(CaseError, match="above yield"):
        sim.check(np.array([1600e6 * 5e-4]))


def test_check_rejects_area_above_gross_section():
    with pytest.raises(CaseError, match="rope.metallic_area_m2"):
        check(_case(rope={"metallic_area_m2": 0.0045}))
