"""Large-deflection cantilever under a tip point load (the elastica), by elliptic integrals.

Source
------
R. Frisch-Fay is the textbook account; the closed form used here is that of K. E. Bisshopp and
D. C. Drucker, "Large deflection of cantilever beams", Quart. Appl. Math. 3 (1945), 272-275.

Problem: an inextensible, shear-rigid Euler-Bernoulli beam of length L and bending stiffness EI,
clamped at s = 0 along x, loaded at its free end s = L by a dead force P along y (perpendicular
to the undeformed axis, its direction fixed). With theta(s) the slope of the deformed axis,
the moment balance EI theta'(s) = P (x_tip - x(s)) gives EI theta'' = -P cos(theta),
theta(0) = 0, theta'(L) = 0, and one integration EI theta'^2 / 2 = P (sin theta_0 - sin theta),
theta_0 the tip rotation. With the load parameter alpha = P L^2 / (E I), the substitution
1 + sin theta = 2 k^2 sin^2 phi, k^2 = (1 + sin theta_0) / 2, turns the integrals for the length
and the tip coordinates into Legendre elliptic integrals (F, E incomplete; K, E complete):

    sqrt(alpha)  = K(k) - F(phi_1, k),                    sin phi_1 = 1 / (k sqrt 2)
    y_tip / L    = 1 - 2 [E(k) - E(phi_1, k)] / sqrt(alpha)   (deflection along the load)
    x_tip / L    = sqrt(2 sin(theta_0) / alpha)               (tip abscissa)

(Bisshopp & Drucker 1945, their eqs. for the vertical deflection and for L - the horizontal
displacement). For small alpha: y_tip / L -> alpha / 3 (delta = P L^3 / (3 E I)), theta_0 ->
alpha / 2. scipy's elliptic functions take the parameter m = k^2.

Small loads (alpha < ``SERIES_ALPHA``): the closed form cancels digits, so the regular
perturbation series of the same boundary-value problem is used, theta = alpha theta_1 +
alpha^3 theta_3 with theta_1'' = -1 and theta_3'' = theta_1^2 / 2 (s per L; derived here):

    theta_0     = alpha / 2  (1 - 11 alpha^2 / 120)
    y_tip / L   = alpha / 3  (1 - 4 alpha^2 / 35)
    1 - x_tip/L = alpha^2/15 (1 - 4 alpha^2 / 21)

each exact to O(alpha^4) relative.

Units: the results are dimensionless (per L, radians); ``cantilever_tip`` scales them to m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc

__all__ = ["ElasticaTip", "elastica_tip", "cantilever_tip", "load_for_tip_rotation", "SERIES_ALPHA"]

#: below this alpha the small-load series replaces the closed form: both agree to ~1e-9 there
SERIES_ALPHA = 1e-2


@dataclass(frozen=True)
class ElasticaTip:
    """Tip of the loaded cantilever, per unit length (or in m from ``cantilever_tip``)."""

    alpha: float  # load parameter P L^2 / (E I)
    rotation_rad: float  # theta_0, slope of the deformed axis at the tip
    deflection: float  # y_tip: displacement along the load (per L, or m)
    horizontal_displacement: float  # L - x_tip: shortening of the projection on the axis (per L, or m)


def _length_integral(theta0: float) -> float:
    """K(k) - F(phi_1, k) = sqrt(alpha) for the tip rotation theta0 (rad)."""
    m = 0.5 * (1.0 + math.sin(theta0))
    phi1 = math.asin(min(1.0, 1.0 / math.sqrt(2.0 * m)))
    return float(ellipk(m) - ellipkinc(phi1, m))


def _tip_rotation(alpha: float) -> float:
    """theta_0 (rad) from sqrt(alpha) = K - F(phi_1): the left side grows monotonically from 0
    (theta_0 = 0) to infinity (theta_0 -> pi/2, k -> 1), so the root is bracketed."""
    target = math.sqrt(alpha)
    # the integral diverges only logarithmically at pi/2: K - F reaches ~19 at 1e-15 below it
    hi = 0.5 * math.pi - 1e-15
    if _length_integral(hi) < target:
        raise ValueError(f"alpha = {alpha:g} too large: the tip rotation is pi/2 to double precision")
    return float(brentq(lambda t: _length_integral(t) - target, 0.0, hi, xtol=1e-16, rtol=1e-15, maxiter=500))


def elastica_tip(alpha: float) -> ElasticaTip:
    """Tip rotation (rad), deflection along the load and horizontal displacement, both per L,
    of the cantilever at the load parameter alpha = P L^2 / (E I) >= 0 (Bisshopp & Drucker 1945)."""
    alpha = float(alpha)
    if alpha < 0 or not math.isfinite(alpha):
        raise ValueError("alpha must be finite and >= 0 (the sign of P only mirrors the solution)")
    if alpha == 0.0:
        return ElasticaTip(0.0, 0.0, 0.0, 0.0)
    if alpha < SERIES_ALPHA:
        # the closed form cancels digits as alpha -> 0 (1 - x_tip / L loses ~log10(1/alpha^2) of
        # them); the regular perturbation series is exact to O(alpha^4) relative there
        a2 = alpha * alpha
        return ElasticaTip(
            alpha,
            0.5 * alpha * (1.0 - a2 * 11.0 / 120.0),
            alpha / 3.0 * (1.0 - a2 * 4.0 / 35.0),
            a2 / 15.0 * (1.0 - a2 * 4.0 / 21.0),
        )
    theta0 = _tip_rotation(alpha)
    m = 0.5 * (1.0 + math.sin(theta0))
    phi1 = math.asin(min(1.0, 1.0 / math.sqrt(2.0 * m)))
    sa = math.sqrt(alpha)
    y = 1.0 - 2.0 * float(ellipe(m) - ellipeinc(phi1, m)) / sa
    x = math.sqrt(2.0 * math.sin(theta0) / alpha)
    return ElasticaTip(alpha, theta0, y, 1.0 - x)


def cantilever_tip(P_N: float, L_m: float, EI_Nm2: float) -> ElasticaTip:
    """``elastica_tip`` for a tip force P (N), length L (m) and bending stiffness EI (N m^2),
    with the displacements in m."""
    t = elastica_tip(abs(P_N) * L_m**2 / EI_Nm2)
    s = math.copysign(1.0, P_N)
    return ElasticaTip(t.alpha, s * t.rotation_rad, s * t.deflection * L_m, t.horizontal_displacement * L_m)


def load_for_tip_rotation(theta0_rad: float) -> float:
    """alpha = P L^2 / (E I) that rotates the tip by theta0 (0 <= theta0 < pi/2, rad)."""
    if not 0.0 <= theta0_rad < 0.5 * math.pi:
        raise ValueError("the tip rotation of a cantilever under a perpendicular dead load is below pi/2")
    return _length_integral(theta0_rad) ** 2
