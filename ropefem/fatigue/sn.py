"""Stress-life: S-N curves for wire, mean-stress corrections, Miner damage, safety factors,
and rope-level tension-range (T-N) curves as a cross-check.

All stresses in Pa, lives in cycles.  Each curve carries its source and which of its numbers
were read in a source and which are assumptions (copied into fatigue.json).

Safety factor at a target life (definition used throughout ropefem): the factor ``s`` on
the *alternating* stress of every counted cycle, mean stresses held fixed, for which the
Miner damage of ``target`` duty cycles equals 1, i.e. the smallest ``s`` with
``target * D(s) >= 1``; found by bisection on log s (D(s) is non-decreasing; with an
endurance limit it can jump, so a root bracket, not a derivative, is used).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "SNCurve",
    "SN_CURVES",
    "get_sn_curve",
    "equivalent_amplitude",
    "MEAN_STRESS",
    "miner_damage",
    "safety_factor",
    "TNCurve",
    "TN_CURVES",
    "get_tn_curve",
]


# --------------------------------------------------------------------------- S-N curves
@dataclass(frozen=True)
class SNCurve:
    """Basquin curve S = A N^b between N_low and the endurance limit S_e (at N_e).

    ``quantity`` is 'amplitude' (fully reversed stress amplitude, to be used after a
    mean-stress correction) or 'range' (stress range at the curve's own mean-stress level).
    Below S_e the life is infinite (``cutoff=True``) or follows the second slope ``b2``.
    """

    name: str
    quantity: str
    A_Pa: float  # Basquin coefficient: S = A N^b
    b: float  # Basquin exponent (< 0)
    N_e: float  # knee
    b2: float | None = None  # slope beyond the knee (None: endurance limit, infinite life)
    source: str = ""
    read_in_source: tuple[str, ...] = ()
    assumptions: tuple[str, ...] = ()

    @property
    def S_e(self) -> float:
        return self.A_Pa * self.N_e**self.b

    def life(self, S: np.ndarray) -> np.ndarray:
        """Cycles to failure at stress ``S`` (amplitude or range, Pa); inf below the endurance limit."""
        S = np.asarray(S, dtype=float)
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
            n1 = (S / self.A_Pa) ** (1.0 / self.b)
            if self.b2 is None:
                n = np.where(S >= self.S_e, n1, np.inf)
            else:
                n = np.where(S >= self.S_e, n1, self.N_e * (S / self.S_e) ** (1.0 / self.b2))
            n = np.where(S > 0, n, np.inf)
        return n

    def strength(self, N: np.ndarray) -> np.ndarray:
        """Inverse: stress (Pa) for a life of N cycles (on the finite-life branch)."""
        N = np.asarray(N, dtype=float)
        s1 = self.A_Pa * N**self.b
        if self.b2 is None:
            return np.where(N <= self.N_e, s1, self.S_e)
        return np.where(N <= self.N_e, s1, self.S_e * (N / self.N_e) ** self.b2)

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "quantity": self.quantity,
            "A_Pa": self.A_Pa,
            "b": self.b,
            "N_e": self.N_e,
            "S_e_Pa": self.S_e,
            "b2": self.b2,
            "source": self.source,
            "read_in_source": list(self.read_in_source),
            "assumptions": list(self.assumptions),
        }


def _shigley_cold_drawn(uts_Pa: float) -> SNCurve:
    """Textbook estimate for cold-drawn steel under axial load (Budynas & Nisbett 2015).

    Budynas R.G., Nisbett J.K., *Shigley's Mechanical Engineering Design*, 10th ed., McGraw-Hill
    2015, Sec. 6-7 to 6-9: rotating-beam endurance limit S'e = 0.5 Sut for Sut <= 1400 MPa,
    else 700 MPa (Eq. 6-8); Marin surface factor k_a = a Sut^b, cold-drawn a = 4.51 MPa,
    b = -0.265 (Table 6-2); load factor k_c = 0.85 axial (Eq. 6-26); no size effect in axial
    loading (k_b = 1); the 10^3-cycle strength f Sut with f = (sigma'_F / Sut)(2e3)^b',
    sigma'_F = Sut + 345 MPa, b' = -log(sigma'_F / S'e) / log(2 N_e) (Eqs. 6-10..6-12);
    S-N line through (10^3, f Sut) and (N_e = 10^6, S_e) (Eqs. 6-13..6-15).
    """
    sut = uts_Pa / 1e6
    se_prime = 0.5 * sut if sut <= 1400.0 else 700.0
    ka = 4.51 * sut**-0.265
    se = ka * 0.85 * se_prime
    sigma_f = sut + 345.0
    bp = -math.log10(sigma_f / se_prime) / math.log10(2e6)
    f = sigma_f / sut * (2e3) ** bp
    s1000 = f * sut
    b = -math.log10(s1000 / se) / 3.0
    A = s1000 / (1e3**b)
    return SNCurve(
        name="shigley-cold-drawn",
        quantity="amplitude",
        A_Pa=A * 1e6,
        b=b,
        N_e=1e6,
        source="Budynas & Nisbett (2015) Shigley's Mechanical Engineering Design, 10th ed., Sec. 6-7..6-9, "
        "Eqs. 6-8, 6-10..6-15, 6-26, Table 6-2",
        read_in_source=(
            "S'e = 0.5 Sut (Sut <= 1400 MPa) else 700 MPa",
            "k_a = 4.51 Sut^-0.265 (cold-drawn)",
            "k_c = 0.85 (axial)",
            "sigma'_F = Sut + 345 MPa",
            "knee at 10^6 cycles",
        ),
        assumptions=(
            "a textbook estimate for cold-drawn steel, not a rope-wire test curve: no rope-wire S-N "
            "curve with readable constants was found (docs/fatigue.md Sec. 4)",
            "endurance limit below the knee (infinite life); real wires show none in corrosion",
            "checked only as a lower bound: with K_f = 1 it does not predict failure of stay-cable "
            "qualification levels (2e6 cycles at 159-200 MPa range, sigma_max 0.45 GUTS)",
        ),
    )


def _en1992_prestressing(uts_Pa: float) -> SNCurve:
    """EN 1992-1-1:2004 Table 6.4N, prestressing steel (pre-tensioning): characteristic stress
    *range* 185 MPa at N* = 10^6, slopes k1 = 5 (N < N*) and k2 = 9 (N > N*).  Cold-drawn
    prestressing wire is the nearest standardised material to rope wire; the curve already
    holds the high mean stress of prestressing, so no mean-stress correction is applied."""
    k1, k2, n_star, ds = 5.0, 9.0, 1e6, 185e6
    b = -1.0 / k1
    A = ds / n_star**b
    return SNCurve(
        name="en1992-prestressing",
        quantity="range",
        A_Pa=A,
        b=b,
        N_e=n_star,
        b2=-1.0 / k2,
        source="EN 1992-1-1:2004 Eurocode 2, Table 6.4N (prestressing steel, pre-tensioning)",
        read_in_source=("dsigma_Rsk = 185 MPa at N* = 1e6", "k1 = 5", "k2 = 9"),
        assumptions=(
            "values recalled from the standard, not re-read in this work",
            "a range curve: mean_stress must be 'none'",
        ),
    )


#: name -> factory(uts_Pa) -> SNCurve
SN_CURVES: dict[str, Callable[[float], SNCurve]] = {
    "shigley-cold-drawn": _shigley_cold_drawn,
    "en1992-prestressing": _en1992_prestressing,
}


def get_sn_curve(name: str, uts_Pa: float) -> SNCurve:
    try:
        return SN_CURVES[name](uts_Pa)
    except KeyError:
        raise ValueError(f"unknown S-N curve {name!r}; choices: {', '.join(SN_CURVES)}") from None


# ------------------------------------------------------------------ mean-stress correction
def _goodman(sa: np.ndarray, sm: np.ndarray, uts: float) -> np.ndarray:
    r = np.clip(sm, 0.0, None) / uts  # compressive mean: no benefit taken
    with np.errstate(divide="ignore"):
        return np.where(r < 1.0, sa / (1.0 - r), np.inf)


def _gerber(sa: np.ndarray, sm: np.ndarray, uts: float) -> np.ndarray:
    r = np.clip(sm, 0.0, None) / uts
    with np.errstate(divide="ignore"):
        return np.where(r < 1.0, sa / (1.0 - r**2), np.inf)


MEAN_STRESS: dict[str, Callable[[np.ndarray, np.ndarray, float], np.ndarray]] = {
    "goodman": _goodman,  # Goodman (1899): sa/sar + sm/Su = 1
    "gerber": _gerber,  # Gerber (1874): sa/sar + (sm/Su)^2 = 1
    "none": lambda sa, sm, uts: np.asarray(sa, dtype=float),
}


def equivalent_amplitude(sa: np.ndarray, sm: np.ndarray, uts_Pa: float, method: str = "goodman") -> np.ndarray:
    """Fully reversed amplitude equivalent to (sa, sm), Pa."""
    try:
        fn = MEAN_STRESS[method]
    except KeyError:
        raise ValueError(f"unknown mean-stress correction {method!r}; choices: {', '.join(MEAN_STRESS)}") from None
    return fn(np.asarray(sa, dtype=float), np.asarray(sm, dtype=float), uts_Pa)


# ---------------------------------------------------------------------------- damage
def miner_damage(
    curve: SNCurve,
    sa: np.ndarray,
    sm: np.ndarray,
    count: np.ndarray,
    uts_Pa: float,
    mean_stress: str = "goodman",
    knockdown: float = 1.0,
) -> float:
    """Palmgren-Miner damage sum_i n_i / N_i of one block of cycles.

    ``sa``/``sm``: amplitude and mean (Pa) of each counted cycle.  The knock-down factor K_f
    divides the fatigue strength, i.e. multiplies the stress entering the curve.
    """
    sa = np.asarray(sa, dtype=float)
    if curve.quantity == "range":
        s = 2.0 * sa
    else:
        s = equivalent_amplitude(sa, sm, uts_Pa, mean_stress)
    n_f = curve.life(knockdown * s)
    with np.errstate(divide="ignore"):
        return float(np.sum(np.asarray(count, dtype=float) / n_f))


def safety_factor(
    curve: SNCurve,
    sa: np.ndarray,
    sm: np.ndarray,
    count: np.ndarray,
    uts_Pa: float,
    target_blocks: float,
    mean_stress: str = "goodman",
    knockdown: float = 1.0,
    lo: float = 1e-3,
    hi: float = 1e3,
    rtol: float = 1e-10,
) -> float:
    """Factor on the alternating stresses that brings the life to ``target_blocks`` (see module doc).

    Returns ``inf`` if even ``hi`` times the amplitudes leaves target_blocks * D < 1 and 0 if
    ``lo`` times them already fails.
    """

    def over(s: float) -> bool:
        return target_blocks * miner_damage(curve, s * np.asarray(sa), sm, count, uts_Pa, mean_stress, knockdown) >= 1.0

    if not np.any(np.asarray(sa) > 0):
        return math.inf
    if not over(hi):
        return math.inf
    if over(lo):
        return 0.0
    a, b = math.log(lo), math.log(hi)
    while b - a > rtol:
        m = 0.5 * (a + b)
        if over(math.exp(m)):
            b = m
        else:
            a = m
    return math.exp(b)


# ---------------------------------------------------------------------- rope T-N curves
@dataclass(frozen=True)
class TNCurve:
    """Rope-level curve N = K R^-M.

    ``basis='mbf'``: R = tension range / minimum breaking force, K = 10^(a - b L_m) with L_m the
    mean tension / MBF (API RP 2SK).  ``basis='stress_MPa'``: R = tension range / metallic area
    in MPa, K = a_D (DNV-OS-E301).
    """

    name: str
    M: float
    log10_a: float
    b_mean: float
    basis: str
    source: str
    verification: str

    def K(self, mean_ratio: float) -> float:
        return 10.0 ** (self.log10_a - self.b_mean * mean_ratio)

    def life(self, R: np.ndarray, mean_ratio: float = 0.0) -> np.ndarray:
        R = np.asarray(R, dtype=float)
        with np.errstate(divide="ignore"):
            return np.where(R > 0, self.K(mean_ratio) * R ** (-self.M), np.inf)

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "M": self.M,
            "log10_a": self.log10_a,
            "b_mean": self.b_mean,
            "basis": self.basis,
            "source": self.source,
            "verification": self.verification,
        }


_API = "API RP 2SK, 3rd ed. (2005), fatigue T-N curves (N R^M = K)"
_DNV = "DNV-OS-E301 Position mooring, Ch.2 Sec.2, fatigue design curves n_c(s) = a_D s^-m"
_CHECKED = "not read in the standard here; the same M and K appear in two independent public mooring codes"
TN_CURVES: dict[str, TNCurve] = {
    "api-rp-2sk-six-strand": TNCurve("api-rp-2sk-six-strand", 4.09, 3.20, 2.79, "mbf", _API, _CHECKED),
    "api-rp-2sk-spiral-strand": TNCurve("api-rp-2sk-spiral-strand", 5.05, 3.25, 3.43, "mbf", _API, _CHECKED),
    "dnv-os-e301-six-strand": TNCurve(
        "dnv-os-e301-six-strand",
        4.0,
        math.log10(3.4e14),
        0.0,
        "stress_MPa",
        _DNV,
        "not read in the standard here; matches one public mooring code",
    ),
    "dnv-os-e301-spiral-strand": TNCurve(
        "dnv-os-e301-spiral-strand",
        4.8,
        math.log10(1.7e17),
        0.0,
        "stress_MPa",
        _DNV,
        "not read in the standard here; matches one public mooring code",
    ),
}


def get_tn_curve(name: str) -> TNCurve:
    try:
        return TN_CURVES[name]
    except KeyError:
        raise ValueError(f"unknown T-N curve {name!r}; choices: {', '.join(TN_CURVES)}") from None
