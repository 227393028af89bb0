"""Rainflow counting (ASTM E1049-85) and the residue treatment for a repeating duty cycle."""

import numpy as np
import pytest

from ropefem.fatigue.counting import count_cycles, reversals

# ASTM E1049-85 (R2017), Sec. 5.4.4 and Fig. 6: the example history and its rainflow table
# (range: cycles) 3: 0.5, 4: 1.5, 6: 0.5, 8: 1.0, 9: 0.5 ; zero counts at 10, 7, 5.
ASTM_SEQUENCE = [-2, 1, -3, 5, -1, 3, -4, 4, -2]
ASTM_TABLE = {3.0: 0.5, 4.0: 1.5, 6.0: 0.5, 8.0: 1.0, 9.0: 0.5}


def _by_range(c):
    out = {}
    for r, n in zip(c.range, c.count):
        out[float(r)] = out.get(float(r), 0.0) + float(n)
    return out


def test_astm_e1049_example_exact():
    # tolerance: exact (counts are multiples of 0.5)
    assert _by_range(count_cycles(ASTM_SEQUENCE, residue="half")) == ASTM_TABLE


def test_reversals_drop_plateaus_and_ramps():
    assert reversals([0, 1, 1, 2, 1, 0, 0, 3]).tolist() == [0, 2, 0, 3]


def test_repeat_residue_counts_one_period_of_a_periodic_history():
    # Independent property of a periodic load: once the record is long, each further period adds
    # exactly the closed cycles of one period.  Tolerance: exact equality of (range, mean, count).
    rng = np.random.default_rng(7)
    h = rng.normal(size=150)

    def agg(c):
        d = {}
        for r, m, n in zip(c.range, c.mean, c.count):
            key = (round(float(r), 9), round(float(m), 9))
            d[key] = d.get(key, 0.0) + float(n)
        return d

    closed = agg(count_cycles(h, residue="repeat"))
    a, b = agg(count_cycles(np.tile(h, 4), "half")), agg(count_cycles(np.tile(h, 3), "half"))
    added = {k: a.get(k, 0.0) - b.get(k, 0.0) for k in set(a) | set(b)}
    added = {k: v for k, v in added.items() if abs(v) > 1e-12}
    assert added == closed


def test_repeat_residue_one_cycle_per_peak():
    # a periodic signal closes exactly one cycle per peak per period (ASTM example: peaks 1, 5, 3, 4)
    assert count_cycles(ASTM_SEQUENCE, residue="repeat").total == pytest.approx(4.0, abs=0)


def test_bad_residue_rejected():
    with pytest.raises(ValueError, match="residue"):
        count_cycles([0, 1, 0], residue="closed")
