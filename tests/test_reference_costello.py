"""Costello's strand theory (ropefem.reference.costello) against limits it must reproduce."""

import math

import pytest

from ropefem.reference.costello import SimpleStrand, lay_angle_from_lay_length


def _uj(beta_deg=11.8, E=188e9):
    # Utting & Jones (1987) strand: core 3.94 mm, six 3.73 mm wires
    return SimpleStrand(3.94e-3 / 2, 3.73e-3 / 2, 6, math.radians(beta_deg), E=E, nu=0.3)


def test_straight_wires_limit_is_sum_of_EA():
    # beta -> 0: the strand is 7 parallel bars, F/eps = E (A_core + 6 A_wire) exactly (fixed ends)
    s = _uj(beta_deg=1e-4)
    EA = 188e9 * math.pi * ((3.94e-3 / 2) ** 2 + 6 * (3.73e-3 / 2) ** 2)
    assert s.axial_stiffness_N("fixed") == pytest.approx(EA, rel=1e-6)


def test_fixed_end_stiffness_close_to_cos3_rule():
    # the simplified (no Poisson, no bending) rule F/eps = E (A_c + m A_h cos^3 beta)
    # (e.g. Cloutier's layer stiffness as implemented in rte-france/pallas-stranded-cable)
    # must agree within 2 % for a 12 deg lay (Poisson contraction and bending are small terms)
    s = _uj()
    b = math.radians(11.8)
    simple = 188e9 * math.pi * ((3.94e-3 / 2) ** 2 + 6 * (3.73e-3 / 2) ** 2 * math.cos(b) ** 3)
    assert s.axial_stiffness_N("fixed") == pytest.approx(simple, rel=0.02)
    r = s.response(40e3, "fixed")
    # helical wire stress / core stress ~ cos^2 beta (Costello 1997, ch. 3 simplified form)
    assert r.helical_wire_stress_Pa / r.core_stress_Pa == pytest.approx(math.cos(b) ** 2, rel=0.02)
    # equilibrium: core + 6 (T sin a + N cos a) is the applied force (returned F)
    assert r.axial_force_N == pytest.approx(40e3, rel=1e-12)


def test_free_ends_are_torque_free_and_softer():
    s = _uj()
    free, fixed = s.response(40e3, "free"), s.response(40e3, "fixed")
    assert abs(free.torque_Nm) < 1e-9 * abs(fixed.torque_Nm) + 1e-12
    assert free.axial_strain > fixed.axial_strain
    # the strand unwinds under tension (twist opposite to the lay), core takes a larger share
    assert free.twist_rad_per_m < 0
    assert free.core_share > fixed.core_share


def test_line_load_close_to_helix_equilibrium():
    # a helical wire under tension T pressed on the core: X ~ T cos^2(alpha)/r = T sin^2(beta)/r
    # (Love's helix equilibrium with the bending terms neglected)
    s = _uj()
    r = s.response(40e3, "fixed")
    b = math.radians(11.8)
    approx = r.helical_wire_force_N * math.sin(b) ** 2 / s.r2
    assert r.contact_line_load_N_per_m == pytest.approx(approx, rel=0.03)


def test_lay_angle_helper():
    assert lay_angle_from_lay_length(3.835e-3, 0.11534) == pytest.approx(math.radians(11.8), rel=1e-3)
