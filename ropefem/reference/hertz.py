"""Hertz contact of elastic cylinders: line contact (parallel axes) and the subsurface field.

Sources
-------
* H. Hertz (1882), "Über die Berührung fester elastischer Körper", J. reine angew. Math. 92.
* K. L. Johnson, *Contact Mechanics*, Cambridge University Press 1985, ch. 4 (Hertz theory:
  two-dimensional contact of cylinders, the subsurface stresses along the axis of symmetry after
  E. McEwen (1949), "Stresses in elastic cylinders in contact along a generatrix",
  Phil. Mag. 40, 454-459, and the elliptical contact of general profiles for crossed cylinders).

All quantities SI: forces N, line loads N/m, lengths m, stresses Pa (compression negative in
the stress field; pressures positive).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "effective_modulus",
    "effective_radius",
    "LineContact",
    "line_contact",
    "line_subsurface_stresses",
    "line_max_von_mises",
    "PointContact",
    "crossed_cylinders",
]


def effective_modulus(E1: float, nu1: float, E2: float, nu2: float) -> float:
    """Contact modulus E* (Pa): 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2 (Johnson 1985, ch. 4)."""
    return 1.0 / ((1.0 - nu1**2) / E1 + (1.0 - nu2**2) / E2)


def effective_radius(R1: float, R2: float) -> float:
    """Relative radius R (m) of two convex cylinders: 1/R = 1/R1 + 1/R2; a concave one (groove)
    is passed with a negative radius (Johnson 1985, ch. 4)."""
    inv = 1.0 / R1 + 1.0 / R2
    if inv <= 0:
        raise ValueError("non-conforming contact required: 1/R1 + 1/R2 must be > 0")
    return 1.0 / inv


@dataclass(frozen=True)
class LineContact:
    line_load_N_per_m: float
    half_width_m: float  # b
    peak_pressure_Pa: float  # p0
    max_von_mises_Pa: float  # maximum subsurface von Mises stress (plane strain)
    depth_max_von_mises_m: float
    max_shear_Pa: float  # maximum principal shear stress tau_1 on the axis

    def pressure(self, x_m: np.ndarray) -> np.ndarray:
        """Hertz pressure p(x) = p0 sqrt(1 - x^2/b^2) (Hertz; Johnson 1985, ch. 4)."""
        x = np.asarray(x_m, dtype=float)
        return self.peak_pressure_Pa * np.sqrt(np.clip(1.0 - (x / self.half_width_m) ** 2, 0.0, None))


def line_subsurface_stresses(p0: float, b: float, z_m: np.ndarray, nu: float) -> tuple[np.ndarray, ...]:
    """Principal stresses (sigma_x, sigma_y, sigma_z) (Pa) on the symmetry axis below a Hertz line
    contact at depths z (m) (McEwen 1949; Johnson 1985, ch. 4); sigma_y = nu (sigma_x + sigma_z)
    along the cylinder axis (plane strain)."""
    z = np.asarray(z_m, dtype=float)
    root = np.sqrt(b * b + z * z)
    sz = -p0 * b / root
    sx = -p0 / b * ((b * b + 2 * z * z) / root - 2 * z)
    sy = nu * (sx + sz)
    return sx, sy, sz


def _vm(sx: np.ndarray, sy: np.ndarray, sz: np.ndarray) -> np.ndarray:
    return np.sqrt(0.5 * ((sx - sy) ** 2 + (sy - sz) ** 2 + (sz - sx) ** 2))


def line_max_von_mises(p0: float, b: float, nu: float) -> tuple[float, float]:
    """(max von Mises (Pa), its depth (m)) below a Hertz line contact, by dense sampling of z in
    [0, 3b] refined with a golden-section search (the maximum lies near z = 0.7 b for nu = 0.3)."""
    z = np.linspace(0.0, 3.0 * b, 3001)
    vm = _vm(*line_subsurface_stresses(p0, b, z, nu))
    i = int(np.argmax(vm))
    lo, hi = z[max(i - 1, 0)], z[min(i + 1, len(z) - 1)]
    g = (math.sqrt(5) - 1) / 2
    f = lambda zz: float(_vm(*line_subsurface_stresses(p0, b, np.array([zz]), nu))[0])
    for _ in range(60):
        a, c = hi - g * (hi - lo), lo + g * (hi - lo)
        if f(a) > f(c):
            hi = c
        else:
            lo = a
    zm = 0.5 * (lo + hi)
    return f(zm), float(zm)


def line_contact(
    line_load_N_per_m: float,
    R1: float,
    R2: float,
    E1: float,
    nu1: float,
    E2: float | None = None,
    nu2: float | None = None,
) -> LineContact:
    """Hertz line contact of two parallel cylinders (radii R1, R2 in m; R2 < 0 for a concave
    groove) under a line load P' (N/m).

    b = sqrt(4 P' R / (pi E*)), p0 = 2 P' / (pi b)  (Hertz; Johnson 1985, ch. 4).
    The subsurface field uses the Poisson ratio of body 1.
    """
    E2 = E1 if E2 is None else E2
    nu2 = nu1 if nu2 is None else nu2
    P = float(line_load_N_per_m)
    if P < 0:
        raise ValueError("line load must be >= 0")
    Es = effective_modulus(E1, nu1, E2, nu2)
    R = effective_radius(R1, R2)
    if P == 0:
        return LineContact(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    b = math.sqrt(4.0 * P * R / (math.pi * Es))
    p0 = 2.0 * P / (math.pi * b)
    vm, zvm = line_max_von_mises(p0, b, nu1)
    # tau_1 = (sigma_x - sigma_z)/2 on the axis: max 0.300 p0 at z = 0.786 b (Johnson 1985, ch. 4)
    z = np.linspace(0.0, 3.0 * b, 3001)
    sx, _, sz = line_subsurface_stresses(p0, b, z, nu1)
    tau = float(np.max(0.5 * np.abs(sx - sz)))
    return LineContact(P, b, p0, vm, zvm, tau)


@dataclass(frozen=True)
class PointContact:
    force_N: float
    semi_axes_m: tuple[float, float]  # (a, b), a >= b
    peak_pressure_Pa: float  # p0 = 3 P / (2 pi a b)


def crossed_cylinders(
    force_N: float,
    R1: float,
    R2: float,
    theta_rad: float,
    E1: float,
    nu1: float,
    E2: float | None = None,
    nu2: float | None = None,
) -> PointContact:
    """Hertz point contact of two cylinders whose axes cross at angle theta (rad).

    Relative curvatures (Johnson 1985, ch. 4, with the cylinder curvatures 1/R1, 1/R2):
    A + B = (1/R1 + 1/R2)/2, B - A = 0.5 sqrt(1/R1^2 + 1/R2^2 + 2 cos(2 theta)/(R1 R2)).
    Equivalent radius Re = 1/(2 sqrt(A B)); c = sqrt(a b) = (3 P Re / (4 E*))^(1/3) F1 with the
    approximations F1 = 1 - ((R'/R'')^0.0602 - 1)^1.456 and b/a = (A/B)^(2/3) (Johnson 1985,
    ch. 4); p0 = 3 P / (2 pi a b).  Accuracy of the approximations:
    a few per cent for R'/R'' < 100.
    """
    E2 = E1 if E2 is None else E2
    nu2 = nu1 if nu2 is None else nu2
    Es = effective_modulus(E1, nu1, E2, nu2)
    s = 0.5 * (1 / R1 + 1 / R2)
    d = 0.5 * math.sqrt(1 / R1**2 + 1 / R2**2 + 2 * math.cos(2 * theta_rad) / (R1 * R2))
    A, B = 0.5 * (s - d), 0.5 * (s + d)
    if A <= 0:
        raise ValueError("parallel cylinders: use line_contact")
    Rp, Rpp = 1 / (2 * A), 1 / (2 * B)
    Re = math.sqrt(Rp * Rpp)
    ratio = Rp / Rpp
    F1 = 1.0 - (ratio**0.0602 - 1.0) ** 1.456
    c = (3 * force_N * Re / (4 * Es)) ** (1 / 3) * F1
    k = (A / B) ** (2 / 3)  # b/a
    a = c / math.sqrt(k)
    bb = c * math.sqrt(k)
    p0 = 3 * force_N / (2 * math.pi * a * bb)
    return PointContact(float(force_N), (a, bb), p0)
