"""Stress intensity of a surface crack in a wire: K_I = (Y_t s_t + Y_b s_b) sqrt(pi a).

``a`` is the crack depth, ``d`` the wire diameter, s_t/s_b the tension and (outer-fibre)
bending stresses.  A small registry of geometry factors Y(a/d):

* ``forman-shivakumar-1986`` (default): semicircular (circular-arc) front in a round bar,
  deepest point.  Forman R.G., Shivakumar V., "Growth behavior of surface cracks in the
  circumferential plane of solid and hollow cylinders", Fracture Mechanics: 17th Vol.,
  ASTM STP 905 (1986) 59-74.  With beta = pi a / (2 d),
  G = 0.92 (2/pi) sec(beta) sqrt(tan(beta)/beta),
  Y_t = G [0.752 + 2.02 (a/d) + 0.37 (1 - sin beta)^3],  Y_b = G [0.923 + 0.199 (1 - sin beta)^4].
  (2.02 a/d = 1.286 beta.)
* ``james-mills-1988``: straight-fronted crack.  James L.A., Mills W.J., "Review and synthesis
  of stress intensity factor solutions applicable to cracks in bolts", Eng. Fract. Mech. 30(5)
  (1988) 641-654: Y_t = 0.926 - 1.771 x + 26.421 x^2 - 78.481 x^3 + 87.911 x^4,
  Y_b = 1.04 - 3.64 x + 16.86 x^2 - 32.59 x^3 + 28.41 x^4, x = a/d.  The coefficients were
  NOT checked against the paper in this work (see docs/fatigue.md).

Both fits are used for a/d <= 0.6 (``A_OVER_D_MAX``; beyond it they are extrapolations; the
same limit is attached to the F&S equation in BS 7910:2013 Annex M.10.2 as transcribed in a
public implementation).  The F&S expression is Tada's single-edge-crack-in-a-strip form with
strip width = d, scaled by 0.92 (2/pi).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

__all__ = [
    "CrackSolution",
    "CRACK_SOLUTIONS",
    "get_crack_solution",
    "stress_intensity",
    "critical_depth",
    "A_OVER_D_MAX",
]

A_OVER_D_MAX = 0.6


def _fs_G(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    beta = np.pi / 2 * x
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(beta > 0, np.tan(beta) / np.where(beta > 0, beta, 1.0), 1.0)
    return 0.92 * (2 / np.pi) / np.cos(beta) * np.sqrt(ratio), beta


def _fs_tension(x: np.ndarray) -> np.ndarray:
    g, beta = _fs_G(x)
    return g * (0.752 + 2.02 * x + 0.37 * (1 - np.sin(beta)) ** 3)


def _fs_bending(x: np.ndarray) -> np.ndarray:
    g, beta = _fs_G(x)
    return g * (0.923 + 0.199 * (1 - np.sin(beta)) ** 4)


def _jm_tension(x: np.ndarray) -> np.ndarray:
    return 0.926 - 1.771 * x + 26.421 * x**2 - 78.481 * x**3 + 87.911 * x**4


def _jm_bending(x: np.ndarray) -> np.ndarray:
    return 1.04 - 3.64 * x + 16.86 * x**2 - 32.59 * x**3 + 28.41 * x**4


@dataclass(frozen=True)
class CrackSolution:
    name: str
    Y_tension: Callable[[np.ndarray], np.ndarray]
    Y_bending: Callable[[np.ndarray], np.ndarray]
    source: str
    verification: str

    def Y(self, a_over_d: np.ndarray, bending_fraction: float = 0.0) -> np.ndarray:
        """Effective Y for a stress split into (1 - f) tension and f bending."""
        x = np.asarray(a_over_d, dtype=float)
        return (1 - bending_fraction) * self.Y_tension(x) + bending_fraction * self.Y_bending(x)

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "source": self.source,
            "verification": self.verification,
            "a_over_d_max": A_OVER_D_MAX,
        }


CRACK_SOLUTIONS: dict[str, CrackSolution] = {
    "forman-shivakumar-1986": CrackSolution(
        "forman-shivakumar-1986",
        _fs_tension,
        _fs_bending,
        "Forman & Shivakumar (1986) ASTM STP 905, 59-74: semicircular surface crack in a round bar, deepest point",
        "equation checked against two independent public transcriptions (Easigrow beta.rs; a BS 7910:2013 "
        "Annex M.10.2 implementation); a/d -> 0 limit within 1 % of Newman & Raju's (1981) semicircular "
        "surface crack (tested, -0.81 %); neither Forman & Shivakumar's table nor the Raju & Newman (1986) FE "
        "values it fits could be read, so the fit's accuracy against its FE data is not verified here",
    ),
    "james-mills-1988": CrackSolution(
        "james-mills-1988",
        _jm_tension,
        _jm_bending,
        "James & Mills (1988) Eng. Fract. Mech. 30(5) 641-654: straight-fronted crack in a round bar",
        "coefficients NOT verified against the paper; the straight-front (a/c = 0) deepest-point bending values "
        "attributed to Shin & Cai (2004) in a public transcription lie 3-14 % above the bending fit "
        "(docs/fatigue.md Sec. 5)",
    ),
}


def get_crack_solution(name: str) -> CrackSolution:
    try:
        return CRACK_SOLUTIONS[name]
    except KeyError:
        raise ValueError(f"unknown crack solution {name!r}; choices: {', '.join(CRACK_SOLUTIONS)}") from None


def stress_intensity(
    sol: CrackSolution,
    a_m: np.ndarray | float,
    d_m: float,
    stress_Pa: np.ndarray | float,
    bending_fraction: float = 0.0,
) -> np.ndarray:
    """K_I (Pa sqrt(m)) for crack depth ``a_m`` in a wire of diameter ``d_m`` under ``stress_Pa``."""
    a = np.asarray(a_m, dtype=float)
    return sol.Y(a / d_m, bending_fraction) * np.asarray(stress_Pa, dtype=float) * np.sqrt(np.pi * a)


def critical_depth(
    sol: CrackSolution, d_m: float, stress_Pa: float, K_IC: float, bending_fraction: float = 0.0
) -> tuple[float, bool]:
    """Depth a_c (m) at which K_I = K_IC under ``stress_Pa``; (a_c, within_validity).

    If K_I stays below K_IC up to a/d = A_OVER_D_MAX, returns (A_OVER_D_MAX d, False): the
    fracture criterion is not reached within the fit's range (net-section failure governs).
    """
    if stress_Pa <= 0:
        return A_OVER_D_MAX * d_m, False
    f = lambda a: float(stress_intensity(sol, a, d_m, stress_Pa, bending_fraction)) - K_IC
    a_hi = A_OVER_D_MAX * d_m
    a_lo = 1e-9 * d_m
    if f(a_hi) < 0:
        return a_hi, False
    if f(a_lo) >= 0:
        return a_lo, True
    return float(brentq(f, a_lo, a_hi, xtol=1e-12 * d_m, rtol=1e-12)), True
