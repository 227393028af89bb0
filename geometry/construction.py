"""Strand construction: core + helical layers, helix radii, lay angles, exact in-layer clearance.

Pure geometry (no gmsh).  All lengths in metres, angles in radians.

Conventions
-----------
* Layer numbers: the core is layer 0; ``strand.layers[i]`` of the case file is layer ``i + 1``.
* A wire of layer ``k`` with helix radius ``r`` and lay length ``p`` follows, around a straight
  axis ``z``, ``x = r cos(phi), y = r sin(phi)`` with ``phi = phase + 2 pi z / p * sign``;
  ``sign = +1`` for a Z (right-hand) lay and ``-1`` for an S (left-hand) lay.
* Radial stacking: ``r_k = r_{k-1} + R_{k-1} + R_k + radial_gap_k`` (``R`` = wire radius,
  ``r_0 = 0``).  The principal normal of a helix is radial, so the tube of radius ``R`` around it
  spans exactly ``[r - R, r + R]`` radially: layers stacked this way touch but never overlap.
* In-layer clearance (exact): by the screw symmetry of a layer the squared distance between a
  point of wire ``i`` and a point of wire ``i + k`` depends only on the difference ``u`` of their
  helix angles, ``f(u) = 2 r^2 (1 - cos(u + 2 pi k / n)) + c^2 u^2`` with ``c = p / (2 pi)``.  The
  surface gap is ``sqrt(min_u f) - 2 R`` (tubes of radius ``R`` smaller than the helix's radius
  of curvature).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from ropefem.schema import CaseError

__all__ = [
    "Layer",
    "Wire",
    "Construction",
    "neighbour_distance",
    "layer_clearance",
    "costello_touch_radius",
    "lay_angle",
    "wire_length_ratio",
]

SIGN = {"Z": 1, "S": -1}


def lay_angle(helix_radius_m: float, lay_length_m: float) -> float:
    """Lay angle (rad) between the wire and the strand axis: ``tan(alpha) = 2 pi r / p``."""
    return math.atan2(2 * math.pi * helix_radius_m, lay_length_m)


def wire_length_ratio(helix_radius_m: float, lay_length_m: float) -> float:
    """Wire centreline length per unit strand length, ``1 / cos(alpha)`` (straight strand)."""
    return math.hypot(1.0, 2 * math.pi * helix_radius_m / lay_length_m)


def neighbour_distance(helix_radius_m: float, lay_length_m: float, n_wires: int, k: int = 1) -> tuple[float, float]:
    """Exact minimum distance (m) between the centrelines of wires ``i`` and ``i + k`` of a layer.

    Returns ``(distance_m, u_rad)``: ``u`` is the helix-angle difference of the closest points.
    """
    r, c = helix_radius_m, lay_length_m / (2 * math.pi)
    phi = 2 * math.pi * k / n_wires

    def f(u: float) -> float:
        return 2 * r * r * (1 - math.cos(u + phi)) + c * c * u * u

    # f >= c^2 u^2 > f(-phi) for u < -phi, and f(u) > f(0) for u > 0 unless one wraps a full
    # turn, which gives a larger c^2 u^2; so the minimum lies in [-phi, 0].  Sample, then refine.
    us = np.linspace(-phi, 0.0, 257)
    fs = 2 * r * r * (1 - np.cos(us + phi)) + c * c * us * us
    j = int(np.argmin(fs))
    lo, hi = us[max(j - 1, 0)], us[min(j + 1, len(us) - 1)]
    if hi > lo:
        res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-14})
        u = float(res.x) if res.fun <= fs[j] else float(us[j])
    else:
        u = float(us[j])
    return math.sqrt(max(f(u), 0.0)), u


def layer_clearance(helix_radius_m: float, lay_length_m: float, n_wires: int, wire_diameter_m: float) -> float:
    """Smallest surface gap (m) between distinct wires of one layer (negative = overlap)."""
    if n_wires < 2:
        return math.inf
    dmin = min(neighbour_distance(helix_radius_m, lay_length_m, n_wires, k)[0] for k in range(1, n_wires // 2 + 1))
    return dmin - wire_diameter_m


def costello_touch_radius(wire_radius_m: float, lay_length_m: float, n_wires: int) -> float:
    """Helix radius (m) at which neighbours touch by the normal-section ellipse condition.

    Costello (1997), *Theory of Wire Rope*, 2nd ed., Ch. 1: the wire section in the plane normal
    to the strand axis is approximated by an ellipse of semi-axes ``R`` and ``R / cos(alpha)``;
    neighbours touch when ``r = R sqrt(1 + tan^2(pi/2 - pi/n) / cos^2(alpha))`` with
    ``tan(alpha) = 2 pi r / p`` (solved here by fixed-point iteration).  Used in the docs and
    tests as a comparison; the exact condition is :func:`layer_clearance`.
    """
    R, n = wire_radius_m, n_wires
    r = R / math.sin(math.pi / n)
    for _ in range(200):
        ca = math.cos(lay_angle(r, lay_length_m))
        r_new = R * math.sqrt(1 + math.tan(math.pi / 2 - math.pi / n) ** 2 / ca**2)
        if abs(r_new - r) < 1e-15:
            break
        r = r_new
    return r


@dataclass(frozen=True)
class Layer:
    """One helical layer (``number`` >= 1; the case file's ``strand.layers[number - 1]``)."""

    number: int
    n_wires: int
    wire_diameter_m: float
    lay_length_m: float
    direction: str
    radial_gap_m: float
    phase_rad: float
    helix_radius_m: float

    @property
    def wire_radius_m(self) -> float:
        return self.wire_diameter_m / 2

    @property
    def sign(self) -> int:
        return SIGN[self.direction]

    @property
    def lay_angle_rad(self) -> float:
        return lay_angle(self.helix_radius_m, self.lay_length_m)

    @property
    def wire_length_ratio(self) -> float:
        return wire_length_ratio(self.helix_radius_m, self.lay_length_m)

    @property
    def clearance_m(self) -> float:
        """Exact smallest surface gap between neighbouring wires of this layer (straight strand)."""
        return layer_clearance(self.helix_radius_m, self.lay_length_m, self.n_wires, self.wire_diameter_m)

    @property
    def path(self) -> str:
        return f"strand.layers[{self.number - 1}]"


@dataclass(frozen=True)
class Wire:
    """One wire of the strand; ``id`` is the body id (core 0, then layer by layer)."""

    id: int
    layer: int
    index: int
    diameter_m: float
    helix_radius_m: float
    lay_length_m: float | None
    direction: str | None
    phase_rad: float

    @property
    def name(self) -> str:
        return f"wire_{self.layer}_{self.index}"

    @property
    def radius_m(self) -> float:
        return self.diameter_m / 2

    @property
    def sign(self) -> int:
        return SIGN[self.direction] if self.direction else 0

    @property
    def lay_angle_rad(self) -> float:
        return 0.0 if self.lay_length_m is None else lay_angle(self.helix_radius_m, self.lay_length_m)

    def straight_volume_m3(self, strand_length_m: float) -> float:
        """Analytic volume (m^3) of the wire in a straight strand of the given length.

        ``pi R^2 x arc length``: exact for a helical tube trimmed by planes normal to the strand
        axis (the horizontal section area is constant by screw symmetry, Cavalieri's principle).
        """
        ratio = 1.0 if self.lay_length_m is None else wire_length_ratio(self.helix_radius_m, self.lay_length_m)
        return math.pi * self.radius_m**2 * strand_length_m * ratio


@dataclass(frozen=True)
class Construction:
    """A strand: a straight core wire plus helical layers stacked radially."""

    core_diameter_m: float
    layers: tuple[Layer, ...]
    label: str = ""
    source: str = ""
    wires: tuple[Wire, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        wires = [Wire(0, 0, 0, self.core_diameter_m, 0.0, None, None, 0.0)]
        for L in self.layers:
            for i in range(L.n_wires):
                wires.append(
                    Wire(
                        len(wires),
                        L.number,
                        i,
                        L.wire_diameter_m,
                        L.helix_radius_m,
                        L.lay_length_m,
                        L.direction,
                        L.phase_rad + 2 * math.pi * i / L.n_wires,
                    )
                )
        object.__setattr__(self, "wires", tuple(wires))

    @classmethod
    def from_strand(cls, strand: dict[str, Any], check: bool = True) -> Construction:
        """Build from a validated ``[strand]`` table; ``check`` rejects overlapping layers."""
        layers: list[Layer] = []
        r_prev, R_prev = 0.0, strand["core_diameter_m"] / 2
        for i, t in enumerate(strand["layers"]):
            R = t["wire_diameter_m"] / 2
            r = r_prev + R_prev + R + t["radial_gap_m"]
            layers.append(
                Layer(
                    i + 1,
                    t["n_wires"],
                    t["wire_diameter_m"],
                    t["lay_length_m"],
                    t["direction"],
                    t["radial_gap_m"],
                    t["phase_rad"],
                    r,
                )
            )
            r_prev, R_prev = r, R
        c = cls(strand["core_diameter_m"], tuple(layers), strand.get("construction", ""), strand.get("source", ""))
        if check:
            c.check()
        return c

    @property
    def n_wires(self) -> int:
        return len(self.wires)

    @property
    def strand_radius_m(self) -> float:
        if not self.layers:
            return self.core_diameter_m / 2
        last = self.layers[-1]
        return last.helix_radius_m + last.wire_radius_m

    @property
    def min_wire_diameter_m(self) -> float:
        return min(w.diameter_m for w in self.wires)

    def clearances_m(self) -> list[float]:
        """Exact in-layer clearance of each layer (straight strand), m."""
        return [L.clearance_m for L in self.layers]

    def check(self) -> None:
        """Raise a one-line :class:`CaseError` for the first layer whose wires overlap."""
        for L in self.layers:
            gap = L.clearance_m
            if gap >= 0:
                continue
            advice = []
            r_fit = _fit_radius(L)
            if r_fit is not None:
                advice.append(
                    f"helix radius >= {r_fit * 1e3:.4f} mm (radial_gap_m >= "
                    f"{L.radial_gap_m + r_fit - L.helix_radius_m:.4g})"
                )
            lay_fit = _fit_lay(L)
            if lay_fit is not None:
                advice.append(f"lay_length_m >= {lay_fit:.5g}")
            if not advice:
                advice.append("fewer or thinner wires")
            raise CaseError(
                L.path,
                f"{L.n_wires} x {L.wire_diameter_m * 1e3:g} mm at lay {L.lay_length_m:g} m",
                " or ".join(advice),
                f"neighbouring wires overlap by {-gap * 1e3:.4f} mm:",
            )


def _fit_radius(L: Layer) -> float | None:
    """Smallest helix radius (m) at which the layer's wires clear (lay length fixed), or None."""

    def g(r: float) -> float:
        return layer_clearance(r, L.lay_length_m, L.n_wires, L.wire_diameter_m)

    lo, hi = L.helix_radius_m, L.helix_radius_m
    for _ in range(60):
        hi *= 1.5
        if g(hi) > 0:
            return brentq(g, lo, hi, xtol=1e-12)
    return None  # the axial spacing p / n between wires is below the diameter: no radius fits


def _fit_lay(L: Layer) -> float | None:
    """Smallest lay length (m) at which the layer's wires clear (helix radius fixed), or None."""

    def g(p: float) -> float:
        return layer_clearance(L.helix_radius_m, p, L.n_wires, L.wire_diameter_m)

    if g(1e6 * L.lay_length_m) <= 0:  # even parallel wires overlap: 2 r sin(pi / n) < d
        return None
    lo, hi = L.lay_length_m, L.lay_length_m
    while g(hi) <= 0:
        hi *= 2
    return brentq(g, lo, hi, xtol=1e-12)
