"""S-N curves, mean-stress corrections, Miner damage, safety factor, rope T-N curves."""

import math

import numpy as np
import pytest

from ropefem.fatigue.sn import get_sn_curve, get_tn_curve, miner_damage, safety_factor

UTS = 1770e6


def _shigley_points(sut_MPa):
    """Budynas & Nisbett (2015) Shigley 10th ed., Eqs. 6-8, 6-10..6-12, 6-19, Table 6-2, Eq. 6-26 -
    re-derived here independently of ropefem: (S at 1e3 cycles, S_e at 1e6) in MPa."""
    se_p = 0.5 * sut_MPa if sut_MPa <= 1400 else 700.0
    se = 4.51 * sut_MPa**-0.265 * 0.85 * se_p  # k_a (cold-drawn) * k_c (axial) * S'e
    sigma_f = sut_MPa + 345.0
    b = -math.log10(sigma_f / se_p) / math.log10(2 * 1e6)
    f = sigma_f / sut_MPa * (2 * 1e3) ** b
    return f * sut_MPa, se


def test_shigley_curve_passes_through_textbook_points():
    s3, se = _shigley_points(1770.0)
    c = get_sn_curve("shigley-cold-drawn", UTS)
    assert c.strength(1e3) == pytest.approx(s3 * 1e6, rel=1e-12)
    assert c.S_e == pytest.approx(se * 1e6, rel=1e-12)
    assert c.life(0.99 * c.S_e) == math.inf  # endurance limit


def test_constant_amplitude_miner_equals_n_over_Nf_exactly():
    c = get_sn_curve("shigley-cold-drawn", UTS)
    s3, se = _shigley_points(1770.0)
    b = -math.log10(s3 / se) / 3.0  # Basquin through (1e3, s3) and (1e6, se)
    sa, sm, n, kf = 150e6, 400e6, 7.0, 2.0
    sar = sa / (1 - sm / UTS)  # Goodman
    Nf = 1e3 * (kf * sar / 1e6 / s3) ** (1 / b)
    D = miner_damage(c, np.full(3, sa), np.full(3, sm), np.full(3, n / 3), UTS, "goodman", kf)
    assert D == pytest.approx(n / Nf, rel=1e-12)  # tolerance: round-off only


@pytest.mark.parametrize("method", ["goodman", "gerber"])
def test_safety_factor_closed_form_constant_amplitude(method):
    # SF = S_a,allow(N) / S_a with the allowable amplitude from the inverted curve and correction
    c = get_sn_curve("shigley-cold-drawn", UTS)
    sa, sm, n, kf, target = 120e6, 500e6, 3.0, 2.0, 19772.0
    s_allow_ar = c.strength(target * n) / kf
    corr = (1 - sm / UTS) if method == "goodman" else (1 - (sm / UTS) ** 2)
    expected = s_allow_ar * corr / sa
    sf = safety_factor(c, [sa], [sm], [n], UTS, target, method, kf)
    assert sf == pytest.approx(expected, rel=1e-8)  # tolerance: bisection to 1e-10 in log s


def test_endurance_limit_gives_no_damage():
    c = get_sn_curve("shigley-cold-drawn", UTS)
    sa = 0.5 * c.S_e
    assert miner_damage(c, [sa], [0.0], [10.0], UTS, "none", 1.0) == 0.0
    assert safety_factor(c, [sa], [0.0], [10.0], UTS, 1e9, "none", 1.0) == pytest.approx(2.0, rel=1e-8)


@pytest.mark.parametrize("ds_MPa", [200.0, 159.0])
def test_wire_curve_not_below_stay_cable_qualification_level(ds_MPa):
    # Independent lower bound on plain (un-fretted) wire strength: stay-cable systems of cold-drawn
    # prestressing wire/strand must survive 2e6 cycles at stress range 200 MPa (fib Bulletin 30, 2005)
    # or 159 MPa (PTI DC45.1) with sigma_max = 0.45 GUTS, GUTS = 1860 MPa - values as summarised in a
    # public review of stay-cable test specifications (not read in fib/PTI themselves).  The wire S-N
    # curve without knock-down must therefore not predict failure before 2e6 cycles there.
    # (A consistency check, not a calibration: it bounds the curve from below only.)
    uts = 1860e6
    c = get_sn_curve("shigley-cold-drawn", uts)
    smax, sa = 0.45 * uts, ds_MPa * 1e6 / 2
    D = miner_damage(c, [sa], [smax - sa], [2e6], uts, "goodman", 1.0)
    assert D < 1.0


def test_en1992_prestressing_curve():
    # EN 1992-1-1 Table 6.4N: 185 MPa range at N* = 1e6, k1 = 5 above, k2 = 9 below the knee
    c = get_sn_curve("en1992-prestressing", UTS)
    assert c.strength(1e6) == pytest.approx(185e6, rel=1e-12)
    assert c.life(370e6) / c.life(740e6) == pytest.approx(2**5, rel=1e-12)
    assert c.life(92.5e6) / c.life(185e6) == pytest.approx(2**9, rel=1e-12)


def test_api_rp_2sk_six_strand_tn():
    # API RP 2SK: N R^M = K, M = 4.09, K = 10^(3.20 - 2.79 Lm)
    c = get_tn_curve("api-rp-2sk-six-strand")
    R, Lm = 0.15, 0.2
    assert float(c.life(R, Lm)) == pytest.approx(10 ** (3.20 - 2.79 * Lm) * R**-4.09, rel=1e-12)


def test_dnv_spiral_tn():
    # DNV-OS-E301: n = a_D s^-m, spiral rope a_D = 1.7e17, m = 4.8 (s in MPa)
    c = get_tn_curve("dnv-os-e301-spiral-strand")
    assert float(c.life(100.0)) == pytest.approx(1.7e17 * 100.0**-4.8, rel=1e-12)


def test_unknown_names_list_choices():
    with pytest.raises(ValueError, match="shigley-cold-drawn"):
        get_sn_curve("basquin", UTS)
    with pytest.raises(ValueError, match="api-rp-2sk-six-strand"):
        get_tn_curve("chain")
