"""Costello's linear theory of a simple straight strand (a core wire and one layer of m helical
wires), with fixed or free end rotation.

Source: G. A. Costello, *Theory of Wire Rope*, 2nd ed., Springer 1997, ch. 2 (thin-rod
equations of a helical wire, after A. E. H. Love, *A Treatise on the Mathematical Theory of
Elasticity*, 4th ed. 1927, §§253-270) and ch. 3 (axial response of a simple straight strand,
linearised for small strains).  This module is an independent re-implementation written from
those equations; it shares no code with the FE stage.

Notation (Costello): helix angle alpha measured from the plane normal to the strand axis
(lay angle beta = pi/2 - alpha); core radius R1, helical wire radius R2, helix radius
r2 = R1 + R2 (wires resting on the core); wire axial strain xi2; strand axial strain eps;
strand twist per unit length tau_s (rad/m, positive in the lay sense = tightening).

Kinematics (ch. 3, linearised):
    eps            = xi2 + d_alpha / tan(alpha)
    tau_s r2 tan(alpha) = xi2 - tan(alpha) d_alpha - d_r2 / r2
    d_r2           = -nu (R1 eps + R2 xi2)                      (Poisson contraction)
Change of wire curvature and twist (ch. 2, with kappa' = cos^2 alpha / r2, tau = sin alpha cos alpha / r2):
    d_kappa' = -(2 sin alpha cos alpha / r2) d_alpha - (cos^2 alpha / r2^2) d_r2
    d_tau    =  (cos 2 alpha / r2) d_alpha - (sin alpha cos alpha / r2^2) d_r2
Wire resultants: T2 = E pi R2^2 xi2, G'2 = E (pi R2^4/4) d_kappa', H2 = E (pi R2^4/4)/(1+nu) d_tau.
Equilibrium of a uniform helix without distributed moments (Love's equations):
    N'2 = H2 kappa' - G'2 tau,  X2 = N'2 tau - T2 kappa'  (line load on the wire from the core, N/m)
Strand resultants:
    F   = E pi R1^2 eps + m (T2 sin alpha + N'2 cos alpha)
    M_t = G J1 tau_s + m [H2 sin alpha + G'2 cos alpha + r2 (T2 cos alpha - N'2 sin alpha)]
The response is linear in (eps, tau_s): F = k_ee eps + k_et tau_s, M_t = k_te eps + k_tt tau_s.
Fixed ends: tau_s = 0.  Free ends (torque-free): tau_s = -k_te eps / k_tt.

Section properties of a discretised model (``core_area_scale``, ``helical_area_scale``): an FE
mesh of straight-sided elements has polygonal wire sections inscribed in the circles (a few %
less area).  To compare like with like, the areas A = s pi R^2 and, for similar sections,
I = s^2 pi R^4 / 4, J = s^2 pi R^4 / 2 are scaled, while the radii that set the geometry (helix
radius r2 = R1 + R2, Poisson contraction of the contact points on the true circles) are kept.
Scaling F/eps by the total area ratio instead is exact only for fixed ends: with free ends the
wire bending and torsion terms (~ s^2) and the core/helix ratio enter k_tt and k_te (2.3 % on
the U&J strand at 2.5 elements per diameter, see docs/verification.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SimpleStrand", "StrandResponse", "lay_angle_from_lay_length"]


def lay_angle_from_lay_length(helix_radius_m: float, lay_length_m: float) -> float:
    """Lay angle beta (rad) of a helix of radius r and pitch p: tan(beta) = 2 pi r / p."""
    return math.atan2(2 * math.pi * helix_radius_m, lay_length_m)


@dataclass(frozen=True)
class StrandResponse:
    axial_force_N: float
    axial_strain: float
    twist_rad_per_m: float
    torque_Nm: float
    core_force_N: float
    helical_wire_force_N: float  # T2: axial force in one helical wire
    helical_wire_strain: float  # xi2
    core_stress_Pa: float
    helical_wire_stress_Pa: float  # T2 / (pi R2^2)
    contact_line_load_N_per_m: float  # |X2| between core and one helical wire
    core_share: float  # core force / strand force


@dataclass(frozen=True)
class SimpleStrand:
    """Core radius R1, helical wire radius R2 (m), m helical wires, lay angle beta (rad),
    E (Pa), nu; the helix radius defaults to R1 + R2."""

    R1: float
    R2: float
    m: int
    lay_angle_rad: float
    E: float = 200e9
    nu: float = 0.3
    helix_radius_m: float | None = None
    core_area_scale: float = 1.0  # model section area / pi R1^2 (1 = exact round wire)
    helical_area_scale: float = 1.0  # model section area / pi R2^2

    @property
    def r2(self) -> float:
        return self.R1 + self.R2 if self.helix_radius_m is None else self.helix_radius_m

    @property
    def alpha(self) -> float:
        return math.pi / 2 - self.lay_angle_rad

    def _state(self, eps: float, tau_s: float) -> dict[str, float]:
        a, r2, nu = self.alpha, self.r2, self.nu
        ta = math.tan(a)
        # unknowns (xi2, d_alpha): two linear kinematic equations
        #   xi2 + d_alpha/ta = eps
        #   xi2 - ta d_alpha + nu (R1 eps + R2 xi2)/r2 = tau_s r2 ta
        A = np.array([[1.0, 1.0 / ta], [1.0 + nu * self.R2 / r2, -ta]])
        rhs = np.array([eps, tau_s * r2 * ta - nu * self.R1 * eps / r2])
        xi2, da = np.linalg.solve(A, rhs)
        dr2 = -nu * (self.R1 * eps + self.R2 * xi2)
        s, c = math.sin(a), math.cos(a)
        kap, tau = c * c / r2, s * c / r2
        dkap = -(2 * s * c / r2) * da - (c * c / r2**2) * dr2
        dtau = (math.cos(2 * a) / r2) * da - (s * c / r2**2) * dr2
        E, R1, R2 = self.E, self.R1, self.R2
        s1, s2 = self.core_area_scale, self.helical_area_scale
        I2 = s2**2 * math.pi * R2**4 / 4
        T2 = E * s2 * math.pi * R2**2 * xi2
        G2 = E * I2 * dkap
        H2 = E * I2 / (1 + nu) * dtau
        N2 = H2 * kap - G2 * tau
        X2 = N2 * tau - T2 * kap
        Fc = E * s1 * math.pi * R1**2 * eps
        F = Fc + self.m * (T2 * s + N2 * c)
        GJ1 = E / (2 * (1 + nu)) * s1**2 * math.pi * R1**4 / 2
        M = GJ1 * tau_s + self.m * (H2 * s + G2 * c + r2 * (T2 * c - N2 * s))
        return dict(F=F, M=M, Fc=Fc, T2=T2, xi2=xi2, X2=X2)

    def stiffness(self) -> np.ndarray:
        """[[k_ee (N), k_et (N m)], [k_te (N m), k_tt (N m^2)]] with F = k_ee eps + k_et tau_s,
        M_t = k_te eps + k_tt tau_s (not exactly symmetric in the linearised theory)."""
        a = self._state(1.0, 0.0)
        b = self._state(0.0, 1.0)
        return np.array([[a["F"], b["F"]], [a["M"], b["M"]]])

    def response(self, axial_force_N: float, end_rotation: str = "fixed") -> StrandResponse:
        """Strand response to an axial force (N) with the end rotation 'fixed' or 'free'."""
        k = self.stiffness()
        if end_rotation == "fixed":
            ratio = 0.0
        elif end_rotation == "free":
            ratio = -k[1, 0] / k[1, 1]
        else:
            raise ValueError("end_rotation must be 'fixed' or 'free'")
        eps = axial_force_N / (k[0, 0] + k[0, 1] * ratio)
        st = self._state(eps, ratio * eps)
        A1 = self.core_area_scale * math.pi * self.R1**2
        A2 = self.helical_area_scale * math.pi * self.R2**2
        return StrandResponse(
            axial_force_N=float(st["F"]),
            axial_strain=float(eps),
            twist_rad_per_m=float(ratio * eps),
            torque_Nm=float(st["M"]),
            core_force_N=float(st["Fc"]),
            helical_wire_force_N=float(st["T2"]),
            helical_wire_strain=float(st["xi2"]),
            core_stress_Pa=float(st["Fc"] / A1),
            helical_wire_stress_Pa=float(st["T2"] / A2),
            contact_line_load_N_per_m=float(abs(st["X2"])),
            core_share=float(st["Fc"] / st["F"]),
        )

    def axial_stiffness_N(self, end_rotation: str = "fixed") -> float:
        """F / eps (N)."""
        r = self.response(1.0, end_rotation)
        return 1.0 / r.axial_strain
