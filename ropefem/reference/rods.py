"""Thin-rod bending stress of a wire bent over a sheave.

* Straight wire bent to a centreline diameter D (Reuleaux 1861, *Der Konstrukteur*; see
  K. Feyrer, *Wire Ropes: Tension, Endurance, Reliability*, 2nd ed., Springer 2015, ch. 3): sigma_b = E delta / D,
  delta the wire diameter, from the beam curvature change 1/rho = 2/D and the fibre distance
  delta/2.
* Helical wire of lay angle beta in a strand bent to a radius rho with the wires free to slip
  (full-slip bound): a helix wound on a bent cylinder changes its curvature in the bending
  plane by cos^2(beta)/rho (Love, *Treatise on the Mathematical Theory of Elasticity*, 4th ed.
  1927, thin-rod kinematics; used for ropes by Costello 1997, *Theory of Wire Rope*, and
  Feyrer 2015, ch. 3, for the wire bending stress in a stranded rope):
  sigma_b = E (delta/2) cos^2(beta) / rho = E delta cos^2(beta) / D.
"""
from __future__ import annotations

import math

__all__ = ["bending_stress_straight", "bending_stress_helical"]


def bending_stress_straight(E_Pa: float, wire_diameter_m: float, bend_diameter_m: float) -> float:
    """sigma_b = E delta / D (Pa); D is the diameter of the wire's own centreline bend (m)."""
    if bend_diameter_m <= 0:
        raise ValueError("bend diameter must be > 0")
    return E_Pa * wire_diameter_m / bend_diameter_m


def bending_stress_helical(E_Pa: float, wire_diameter_m: float, bend_diameter_m: float,
                           lay_angle_rad: float) -> float:
    """sigma_b = E delta cos^2(beta) / D (Pa), full-slip thin-rod form for a helical wire."""
    return bending_stress_straight(E_Pa, wire_diameter_m, bend_diameter_m) * math.cos(lay_angle_rad) ** 2
