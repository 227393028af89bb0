"""Thin-rod bending stress of a wire bent over a sheave.

* Straight wire bent to a centreline diameter D (Reuleaux 1861, *Der Konstrukteur*; see
  K. Feyrer, *Wire Ropes: Tension, Endurance, Reliability*, 2nd ed., Springer 2015, ch. 3):
  sigma_b = E delta / D, delta the wire diameter, from the beam curvature change 1/rho = 2/D
  and the fibre distance delta/2.
* Wire crossing the bend at an angle beta (the lay angle of a helical wire where it lies on
  the sheave), free to slip (no friction): the wire lies on the bent surface along a helix,
  which is a geodesic of the cylinder, so it needs no lateral bending, and its curvature is
  the surface's normal curvature in its direction, 1/rho_beta = cos^2(beta)/rho + sin^2(beta)/inf
  (L. Euler, "Recherches sur la courbure des surfaces", Mém. Acad. Sci. Berlin 16 (1760),
  publ. 1767; the principal curvatures of the bent cylinder are 1/rho along the bend and 0
  across it):  sigma_b = E (delta/2) cos^2(beta) / rho = E delta cos^2(beta) / D.
  The factor is derived here from that theorem; it is the leading term of the full-slip
  change of curvature of a helical wire in a bent strand in the thin-rod literature (Love,
  *Treatise on the Mathematical Theory of Elasticity*, 4th ed. 1927, thin-rod kinematics;
  Costello 1997 and Feyrer 2015 treat bent strands and rope wire bending stresses), but we
  could not check the printed form in those books.  Not included: the wire's position around
  the strand (its angle to the bending plane), the restraint by the core and neighbouring
  wires, and friction (stick), which can raise the wire stress well above this full-slip value.
"""

from __future__ import annotations

import math

__all__ = ["bending_stress_straight", "bending_stress_helical"]


def bending_stress_straight(E_Pa: float, wire_diameter_m: float, bend_diameter_m: float) -> float:
    """sigma_b = E delta / D (Pa); D is the diameter of the wire's own centreline bend (m)."""
    if bend_diameter_m <= 0:
        raise ValueError("bend diameter must be > 0")
    return E_Pa * wire_diameter_m / bend_diameter_m


def bending_stress_helical(E_Pa: float, wire_diameter_m: float, bend_diameter_m: float, lay_angle_rad: float) -> float:
    """sigma_b = E delta cos^2(beta) / D (Pa): a wire crossing a bend of diameter D (of the
    surface through the wire's centreline, m) at the angle beta (rad), free to slip."""
    return bending_stress_straight(E_Pa, wire_diameter_m, bend_diameter_m) * math.cos(lay_angle_rad) ** 2
