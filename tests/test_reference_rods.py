"""Thin-rod bending references (ropefem.reference.rods)."""

import math

import pytest

from ropefem.reference.rods import bending_stress_helical, bending_stress_straight


def test_straight_wire_equals_beam_formula():
    # Euler-Bernoulli: M = E I / rho, sigma = M (d/2) / I = E d / (2 rho) = E d / D
    E, d, D = 200e9, 3e-3, 0.6
    rho = D / 2
    I = math.pi * d**4 / 64
    assert bending_stress_straight(E, d, D) == pytest.approx((E * I / rho) * (d / 2) / I, rel=1e-12)


def test_helical_form_limits():
    E, d, D = 200e9, 3e-3, 0.6
    assert bending_stress_helical(E, d, D, 0.0) == pytest.approx(bending_stress_straight(E, d, D))
    assert bending_stress_helical(E, d, D, math.radians(15)) == pytest.approx(
        E * d / D * math.cos(math.radians(15)) ** 2
    )
    with pytest.raises(ValueError):
        bending_stress_straight(E, d, 0.0)


def test_cos2_is_the_curvature_of_a_helix_on_the_bend():
    # independent check of the cos^2(beta) factor: a curve on a cylinder of radius R crossing its
    # circumference at the angle beta is the helix (R cos t, R sin t, R t tan beta); its curvature,
    # by finite differences of the parametrised curve, is cos^2(beta) / R (Euler's theorem)
    import numpy as np

    R, beta = 0.3, math.radians(30)
    t = np.linspace(-0.05, 0.05, 2001)
    X = np.stack([R * np.cos(t), R * np.sin(t), R * t * math.tan(beta)], axis=1)
    d1 = np.gradient(X, t, axis=0)
    d2 = np.gradient(d1, t, axis=0)
    k = np.linalg.norm(np.cross(d1, d2), axis=1) / np.linalg.norm(d1, axis=1) ** 3
    assert k[1000] == pytest.approx(math.cos(beta) ** 2 / R, rel=1e-6)
    E, d = 200e9, 3e-3
    assert bending_stress_helical(E, d, 2 * R, beta) == pytest.approx(E * (d / 2) * k[1000], rel=1e-6)
