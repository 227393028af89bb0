"""Hertz reference module (ropefem.reference.hertz) against independent closed forms."""

import math

import numpy as np
import pytest

from ropefem.reference.hertz import crossed_cylinders, effective_modulus, line_contact


def test_line_contact_force_balance_and_half_width():
    # the Hertz pressure must integrate to the line load (equilibrium), and b, p0 obey
    # b = sqrt(4 P R/(pi E*)), p0 = 2P/(pi b) (Hertz 1882; Johnson 1985, ch. 4)
    E, nu, R1, R2, P = 200e9, 0.3, 2e-3, 3e-3, 5e4
    lc = line_contact(P, R1, R2, E, nu)
    x = np.linspace(-lc.half_width_m, lc.half_width_m, 200001)
    assert np.trapezoid(lc.pressure(x), x) == pytest.approx(P, rel=1e-4)
    R = 1 / (1 / R1 + 1 / R2)
    Es = effective_modulus(E, nu, E, nu)
    assert Es == pytest.approx(E / (2 * (1 - nu**2)), rel=1e-12)
    assert lc.half_width_m == pytest.approx(math.sqrt(4 * P * R / (math.pi * Es)), rel=1e-12)


def test_line_contact_subsurface_maximum():
    # max von Mises under a line contact: p0 / (1.164 + 2.975 nu - 2.906 nu^2) at depth
    # z/b = 0.223 + 2.321 nu - 2.397 nu^2 (curve fit of I. Green 2005, "Poisson ratio effects and
    # critical values in spherical and cylindrical Hertzian contacts", Appl. Mech. Eng. 10(3), fit
    # accuracy ~1 %); max shear tau_1 = 0.300 p0 (Johnson 1985, ch. 4).
    for nu in (0.25, 0.3, 0.35):
        lc = line_contact(1e5, 2e-3, 2e-3, 200e9, nu)
        assert lc.max_von_mises_Pa / lc.peak_pressure_Pa == pytest.approx(
            1 / (1.164 + 2.975 * nu - 2.906 * nu**2), rel=0.01
        )
        assert lc.depth_max_von_mises_m / lc.half_width_m == pytest.approx(0.223 + 2.321 * nu - 2.397 * nu**2, rel=0.02)
    lc = line_contact(1e5, 2e-3, 2e-3, 200e9, 0.3)
    assert lc.max_shear_Pa / lc.peak_pressure_Pa == pytest.approx(0.300, abs=0.002)


def test_crossed_cylinders_at_right_angle_equal_sphere_on_flat():
    # two equal cylinders crossed at 90 deg = sphere of radius R on a flat (Johnson 1985, ch. 4):
    # a = (3 P R / (4 E*))^(1/3), p0 = 3 P / (2 pi a^2)
    E, nu, R, P = 200e9, 0.3, 2e-3, 100.0
    pc = crossed_cylinders(P, R, R, math.pi / 2, E, nu)
    Es = effective_modulus(E, nu, E, nu)
    a = (3 * P * R / (4 * Es)) ** (1 / 3)
    assert pc.semi_axes_m[0] == pytest.approx(a, rel=1e-6)
    assert pc.semi_axes_m[1] == pytest.approx(a, rel=1e-6)
    assert pc.peak_pressure_Pa == pytest.approx(3 * P / (2 * math.pi * a * a), rel=1e-6)


def test_concave_groove_radius_and_nonconforming_check():
    # a wire in a groove: 1/R = 1/r - 1/R_g; a groove tighter than the wire is refused
    lc = line_contact(1e4, 2e-3, -2.16e-3, 200e9, 0.3)
    R = 1 / (1 / 2e-3 - 1 / 2.16e-3)
    Es = effective_modulus(200e9, 0.3, 200e9, 0.3)
    assert lc.half_width_m == pytest.approx(math.sqrt(4 * 1e4 * R / (math.pi * Es)), rel=1e-12)
    with pytest.raises(ValueError):
        line_contact(1e4, 2e-3, -1.9e-3, 200e9, 0.3)
