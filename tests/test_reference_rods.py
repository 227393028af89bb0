"""Thin-rod bending references (ropefem.reference.rods)."""
import math

import pytest

from ropefem.reference.rods import bending_stress_helical, bending_stress_straight


def test_straight_wire_equals_beam_formula():
    # Euler-Bernoulli: M = E I / rho, sigma = M (d/2) / I = E d / (2 rho) = E d / D
    E, d, D = 200e9, 3e-3, 0.6
    rho = D / 2
    I = math.pi * d ** 4 / 64
    assert bending_stress_straight(E, d, D) == pytest.approx((E * I / rho) * (d / 2) / I, rel=1e-12)


def test_helical_form_limits():
    E, d, D = 200e9, 3e-3, 0.6
    assert bending_stress_helical(E, d, D, 0.0) == pytest.approx(bending_stress_straight(E, d, D))
    assert bending_stress_helical(E, d, D, math.radians(15)) == pytest.approx(
        E * d / D * math.cos(math.radians(15)) ** 2)
    with pytest.raises(ValueError):
        bending_stress_straight(E, d, 0.0)
