"""Feyrer's bending life (structure only: constants are case inputs) and field-life comparison."""

import math

import numpy as np
import pytest

from ropefem.fatigue.feyrer import FIELD_LIVES, feyrer_life, field_comparison

ROPE = {"diameter_m": 0.06985, "grade_Pa": 1.96e9}


def test_not_available_without_constants():
    out = feyrer_life(
        {
            "b0": None,
            "b1": None,
            "b2": None,
            "b3": None,
            "sheave_diameter_m": 3.43,
            "core_factor": 0.81,
            "bending_length_m": None,
        },
        ROPE,
        np.array([1e6]),
    )
    assert (
        out["available"] is False and "fatigue.feyrer.b0" in out["reason"] and "sheave_diameter_m" not in out["reason"]
    )


def test_equation_structure_with_given_constants():
    # arbitrary test constants (NOT Feyrer's): checks the algebra of the documented structure
    p = {
        "b0": 1.5,
        "b1": -2.0,
        "b2": 1.0,
        "b3": 0.2,
        "sheave_diameter_m": 2.0,
        "core_factor": 0.81,
        "bending_length_m": None,
    }
    S = 4e5
    Dd = 2.0 / 0.06985
    lgN = (
        1.5
        + (-2.0 + 0.2 * math.log10(Dd)) * (math.log10(S / 69.85**2) - 0.4 * math.log10(1960 / 1770))
        + 1.0 * math.log10(Dd)
        + math.log10(0.81)
    )
    out = feyrer_life(p, ROPE, np.array([S]))
    assert out["available"] and out["bendings"][0] == pytest.approx(10**lgN, rel=1e-12)


def test_field_lives_as_cited_and_week_conversion():
    # Golosinski (1995): drag 55,000 / hoist 99,000 cycles; Dayawansa et al. (2006): 10 / 32 weeks
    assert [r["value"] for r in FIELD_LIVES["drag"]] == [55000.0, 10.0]
    assert [r["value"] for r in FIELD_LIVES["hoist"]] == [99000.0, 32.0]
    rows = field_comparison("drag", 27500.0, cycle_time_s=60.0, hours_per_week=126.0)
    assert rows[0]["ratio_ours_to_field"] == pytest.approx(0.5)
    assert rows[1]["field_cycles_equivalent"] == pytest.approx(10 * 126 * 60)  # 75,600 cycles
    assert field_comparison("hoist", None, 60.0, 126.0)[0]["ratio_ours_to_field"] is None
