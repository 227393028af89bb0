"""Paris-law crack growth (Paris & Erdogan 1963, J. Basic Eng. 85:528-534): da/dN = C dK^m.

Variable amplitude without sequence effects: per duty cycle (block) the growth is
da/dB = C (Y(a) sqrt(pi a))^m  sum_i n_i ds_i^m,  so the life in blocks from a0 to a_c is

    B = integral_{a0}^{a_c} da / [C (Y(a) sqrt(pi a))^m S_m],   S_m = sum_i n_i ds_i^m,

with ds_i the tensile part of each cycle's range (max - max(min, 0)).  The integral is taken
with Simpson's rule on a logarithmic grid in a.  Units: C in m/cycle for dK in MPa sqrt(m)
(the usual data convention); stresses in Pa.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.integrate import simpson

__all__ = ["effective_ranges", "equivalent_range_sum", "paris_blocks", "paris_blocks_constant_Y"]


def effective_ranges(smax: np.ndarray, smin: np.ndarray) -> np.ndarray:
    """Tensile part of each cycle's range (Pa): the crack is closed below zero stress."""
    smax = np.asarray(smax, dtype=float)
    return np.clip(smax - np.clip(np.asarray(smin, dtype=float), 0.0, None), 0.0, None)


def equivalent_range_sum(ds_Pa: np.ndarray, count: np.ndarray, m: float) -> float:
    """S_m = sum n_i (ds_i / 1 MPa)^m, in MPa^m."""
    return float(np.sum(np.asarray(count, dtype=float) * (np.asarray(ds_Pa, dtype=float) / 1e6) ** m))


def paris_blocks(
    Y: Callable[[np.ndarray], np.ndarray], a0_m: float, ac_m: float, S_m: float, C: float, m: float, n: int = 801
) -> float:
    """Blocks (duty cycles) to grow from a0 to a_c; ``Y(a_m)`` the geometry factor as a function of depth."""
    if ac_m <= a0_m:
        return 0.0
    if S_m <= 0:
        return math.inf
    a = np.geomspace(a0_m, ac_m, n)
    rate = C * (Y(a) * np.sqrt(np.pi * a)) ** m * S_m  # m per block (dK in MPa sqrt(m): S_m in MPa^m)
    # integrate in u = ln a: da = a du, smooth integrand for power-law rates
    return float(simpson(a / rate, x=np.log(a)))


def paris_blocks_constant_Y(Y: float, a0_m: float, ac_m: float, S_m: float, C: float, m: float) -> float:
    """Closed form of :func:`paris_blocks` for constant Y."""
    k = C * (Y * math.sqrt(math.pi)) ** m * S_m
    if abs(m - 2.0) < 1e-12:
        return math.log(ac_m / a0_m) / k
    e = 1.0 - m / 2.0
    return (ac_m**e - a0_m**e) / (k * e)
