"""Elastica reference (ropefem.reference.elastica) against beam theory and a shooting solution."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ropefem.reference.elastica import SERIES_ALPHA, cantilever_tip, elastica_tip, load_for_tip_rotation


def _shooting(alpha: float) -> tuple[float, float, float]:
    """Tip rotation, deflection and horizontal displacement (per L) of the clamped-free elastica
    EI theta'' = -P cos(theta) (s per L: theta'' = -alpha cos theta), theta(0) = 0, theta'(1) = 0,
    by shooting on the root curvature theta'(0) in (0, alpha] (= alpha x_tip / L) with an
    explicit Runge-Kutta integration of (theta, theta', x, y)."""

    def rhs(_s, z):
        return [z[1], -alpha * math.cos(z[0]), math.cos(z[0]), math.sin(z[0])]

    def end(k0):
        return solve_ivp(rhs, (0.0, 1.0), [0.0, k0, 0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]

    k0 = brentq(lambda k: end(k)[1], 1e-9 * alpha, alpha, xtol=1e-15, rtol=1e-14)
    th, _, x, y = end(k0)
    return th, y, 1.0 - x


@pytest.mark.parametrize("alpha", [0.3, 1.0, 2.0, 3.0, 5.0, 10.0])
def test_closed_form_matches_shooting(alpha):
    """Tolerance 1e-8 relative (ODE integrated to rtol 1e-12): the elliptic-integral tip rotation,
    deflection and horizontal displacement equal a direct numerical solution of the elastica."""
    t = elastica_tip(alpha)
    th, y, dx = _shooting(alpha)
    assert t.rotation_rad == pytest.approx(th, rel=1e-8)
    assert t.deflection == pytest.approx(y, rel=1e-8)
    assert t.horizontal_displacement == pytest.approx(dx, rel=1e-8)


def test_small_load_is_beam_theory():
    """Tolerance 1e-6 relative at alpha = 1e-3 (the next terms are O(alpha^2) = 1e-6 relative):
    delta = P L^3 / (3 E I), theta_0 = P L^2 / (2 E I), horizontal displacement O(alpha^2);
    also in metres through ``cantilever_tip``, and the sign of P mirrors the deflection."""
    for alpha in (1e-3, 1e-5):
        t = elastica_tip(alpha)
        assert t.deflection == pytest.approx(alpha / 3.0, rel=1e-6)
        assert t.rotation_rad == pytest.approx(alpha / 2.0, rel=1e-6)
        assert 0.0 < t.horizontal_displacement < alpha**2
    E, I, L, P = 200e9, math.pi * 0.002**4 / 4, 0.5, -0.005  # round bar, r = 2 mm: alpha = 5e-4
    c = cantilever_tip(P, L, E * I)
    assert c.deflection == pytest.approx(P * L**3 / (3 * E * I), rel=1e-6)
    assert c.rotation_rad < 0 and c.horizontal_displacement > 0
    # large load: far below the linear value (the beam turns towards the load direction)
    assert elastica_tip(3.0).deflection < 0.7 * 3.0 / 3.0


def test_series_and_closed_form_agree_at_the_switch():
    """Tolerance 1e-8 relative: just above the switch (closed form) and the series just below
    it describe the same curve (continuity of all three tip quantities at alpha = SERIES_ALPHA)."""
    lo, hi = elastica_tip(SERIES_ALPHA * (1 - 1e-12)), elastica_tip(SERIES_ALPHA * (1 + 1e-12))
    for f in ("rotation_rad", "deflection", "horizontal_displacement"):
        assert getattr(lo, f) == pytest.approx(getattr(hi, f), rel=1e-8), f
    th, y, dx = _shooting(2 * SERIES_ALPHA)
    t = elastica_tip(2 * SERIES_ALPHA)
    assert (t.rotation_rad, t.deflection) == pytest.approx((th, y), rel=1e-8)
    assert t.horizontal_displacement == pytest.approx(dx, rel=1e-6)  # 1 - x: the ODE's own cancellation


def test_inverse_and_monotone():
    """Tolerance 1e-10 relative: load_for_tip_rotation inverts the tip rotation; the rotation,
    deflection and shortening grow with the load; bad input is refused."""
    for deg in (5.0, 45.0, 60.0, 85.0):
        a = load_for_tip_rotation(math.radians(deg))
        assert elastica_tip(a).rotation_rad == pytest.approx(math.radians(deg), rel=1e-10)
    ts = [elastica_tip(a) for a in np.linspace(0.05, 20, 40)]
    for f in ("rotation_rad", "deflection", "horizontal_displacement"):
        assert np.all(np.diff([getattr(t, f) for t in ts]) > 0), f
    with pytest.raises(ValueError):
        elastica_tip(-1.0)
    with pytest.raises(ValueError):
        load_for_tip_rotation(math.pi / 2)
