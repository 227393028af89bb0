"""Beside the FE-based life: Feyrer's bending-over-sheave life and field lives of dragline ropes.

Feyrer K., *Wire Ropes: Tension, Endurance, Reliability*, 2nd ed., Springer 2015, Sec. 3.2
(life of ropes bent over sheaves).  Structure used here (his Eq. 3.55 with the exponent of
Eq. 3.93b; the arrangement of the strength term is NOT verified in this work):

    lg N = b0 + (b1 + b3 lg(D/d)) (lg(S/d^2) - 0.4 lg(R0/1770)) + b2 lg(D/d) + lg f_L + lg f_C

S in N, d in mm (S/d^2 in N/mm^2), R0 the wire grade in N/mm^2, f_C the core/strand-count
factor (his Table 3.14a) and f_L the bending-length factor (f_L = 1 at l/d = 60).  The
constants b0..b3 (his Table 3.x, per rope class) were not available to us; they are required
case inputs and the life is reported as 'not available' without them - never guessed.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["FIELD_LIVES", "feyrer_life", "field_comparison"]

#: Field lives of dragline ropes, as reported (units as published).
FIELD_LIVES: dict[str, list[dict[str, Any]]] = {
    "drag": [
        {
            "value": 55000.0,
            "unit": "cycles",
            "source": "Golosinski T.S. (1995), survey of dragline rope performance "
            "(average service life of drag ropes), as cited in the seed dissertation",
        },
        {
            "value": 10.0,
            "unit": "weeks",
            "source": "Dayawansa P. et al. (2006), dragline rope lives, Australian "
            "mines (average drag rope life), as cited in the seed dissertation",
        },
    ],
    "hoist": [
        {"value": 99000.0, "unit": "cycles", "source": "Golosinski T.S. (1995), average service life of hoist ropes"},
        {"value": 32.0, "unit": "weeks", "source": "Dayawansa P. et al. (2006), average hoist rope life"},
    ],
}


def _f_L(l_over_d: float) -> float:
    # Feyrer (2015) bending-length factor (transcription partly garbled in our notes: equals 1 at l/d = 60)
    return 1.49 / (0.49 + ((l_over_d - 2.5) / 57.5) ** 0.14)


def feyrer_life(params: dict[str, Any], rope: dict[str, Any], tension_N: np.ndarray) -> dict[str, Any]:
    """Feyrer life (bendings) at each rope tension, or 'not available' with the missing inputs."""
    need = ("b0", "b1", "b2", "b3", "sheave_diameter_m", "core_factor")
    missing = [k for k in need if params.get(k) is None]
    if missing:
        return {
            "available": False,
            "reason": "Feyrer's constants/inputs not given: "
            + ", ".join(f"fatigue.feyrer.{k}" for k in missing)
            + " (Feyrer 2015 Table 3.x, not shipped with ropefem)",
        }
    d_mm = rope["diameter_m"] * 1e3
    Dd = params["sheave_diameter_m"] / rope["diameter_m"]
    R0 = rope["grade_Pa"] / 1e6
    fL = 1.0 if params.get("bending_length_m") is None else _f_L(params["bending_length_m"] / rope["diameter_m"])
    S = np.asarray(tension_N, dtype=float)
    with np.errstate(divide="ignore"):
        lgN = (
            params["b0"]
            + (params["b1"] + params["b3"] * math.log10(Dd)) * (np.log10(S / d_mm**2) - 0.4 * math.log10(R0 / 1770.0))
            + params["b2"] * math.log10(Dd)
            + math.log10(fL)
            + math.log10(params["core_factor"])
        )
    return {
        "available": True,
        "D_over_d": Dd,
        "f_L": fL,
        "bendings": (10.0**lgN).tolist(),
        "note": "equation structure from Feyrer (2015) Eq. 3.55/3.93b, arrangement not verified",
    }


def field_comparison(
    rope: str, life_cycles: float | None, cycle_time_s: float, hours_per_week: float
) -> list[dict[str, Any]]:
    """Field lives of the given rope and the ratio (our life / field life)."""
    out = []
    for entry in FIELD_LIVES[rope]:
        row = dict(entry)
        if entry["unit"] == "cycles":
            field_cycles = entry["value"]
        else:  # weeks -> cycles at our cycle time and operating hours
            field_cycles = entry["value"] * hours_per_week * 3600.0 / cycle_time_s
        row["field_cycles_equivalent"] = field_cycles
        row["ratio_ours_to_field"] = (
            None if life_cycles is None or not math.isfinite(life_cycles) else life_cycles / field_cycles
        )
        out.append(row)
    return out
