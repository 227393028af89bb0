"""Costello's strand on a model's section areas (SimpleStrand core_area_scale /
helical_area_scale, ropefem.reference.costello) against limits it must reproduce."""

import math

import pytest

from ropefem.reference.costello import SimpleStrand

R1, R2, E = 3.94e-3 / 2, 3.73e-3 / 2, 188e9


def test_unit_scales_are_the_round_wires():
    a = SimpleStrand(R1, R2, 6, math.radians(11.8), E=E)
    b = SimpleStrand(R1, R2, 6, math.radians(11.8), E=E, core_area_scale=1.0, helical_area_scale=1.0)
    for er in ("fixed", "free"):
        assert a.axial_stiffness_N(er) == b.axial_stiffness_N(er)


def test_parallel_wire_limit_uses_the_scaled_areas():
    # beta -> 0: 7 parallel bars, F/eps = E (s1 A1 + 6 s2 A2) exactly (fixed ends)
    s1, s2 = 0.93, 0.91
    s = SimpleStrand(R1, R2, 6, 1e-6, E=E, core_area_scale=s1, helical_area_scale=s2)
    assert s.axial_stiffness_N("fixed") == pytest.approx(E * math.pi * (s1 * R1**2 + 6 * s2 * R2**2), rel=1e-6)


def test_fixed_ends_scale_with_the_area():
    # fixed ends: the wires mainly stretch, so F/eps scales like the area (bending terms ~ s^2
    # are small at 11.8 deg): within 0.3 % for a uniform scale of 0.92
    s = 0.92
    a = SimpleStrand(R1, R2, 6, math.radians(11.8), E=E)
    b = SimpleStrand(R1, R2, 6, math.radians(11.8), E=E, core_area_scale=s, helical_area_scale=s)
    assert b.axial_stiffness_N("fixed") == pytest.approx(s * a.axial_stiffness_N("fixed"), rel=3e-3)
    # and the core share does not depend on a uniform scale of the areas beyond that
    assert b.response(1.0, "fixed").core_share == pytest.approx(a.response(1.0, "fixed").core_share, rel=3e-3)
