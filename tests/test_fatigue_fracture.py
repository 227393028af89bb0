"""Geometry factors Y(a/d), critical crack depth, Paris-law integration."""

import math

import numpy as np
import pytest

from ropefem.fatigue.paris import paris_blocks, paris_blocks_constant_Y
from ropefem.fatigue.sif import critical_depth, get_crack_solution, stress_intensity

FS = get_crack_solution("forman-shivakumar-1986")


def test_forman_shivakumar_small_crack_limit_newman_raju():
    # A small semicircular surface crack sees a half-space: Newman & Raju (1981, Eng. Fract. Mech.
    # 15:185-192) deepest point F = M1 = 1.13 - 0.09 (a/c) = 1.04 and Q = 1 + 1.464 (a/c)^1.65,
    # so Y = F / sqrt(Q) = 0.6625 for a/c = 1.  Tolerance 1 %.
    y_nr = 1.04 / math.sqrt(1 + 1.464)
    assert float(FS.Y_tension(np.array(1e-4))) == pytest.approx(y_nr, rel=0.01)
    # and tension and bending coincide as a/d -> 0 (uniform stress over a vanishing crack)
    assert float(FS.Y_bending(np.array(1e-6))) == pytest.approx(float(FS.Y_tension(np.array(1e-6))), rel=1e-4)


@pytest.mark.parametrize("x", [0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
def test_forman_shivakumar_published_form(x):
    # Forman & Shivakumar (1986) in the form of an independent implementation (Easigrow,
    # src/beta.rs, 'scrbt-forman86' / 'scrbb-forman86'): bracket written with 1.286*beta.
    # The paper's own table could not be read (see docs/fatigue.md).  Tolerance 1 %.
    b = math.pi / 2 * x
    g = 0.92 * (2 / math.pi) / math.cos(b) * math.sqrt(math.tan(b) / b)
    yt = g * (0.752 + 1.286 * b + 0.37 * (1 - math.sin(b)) ** 3)
    yb = g * (0.923 + 0.199 * (1 - math.sin(b)) ** 4)
    assert float(FS.Y_tension(np.array(x))) == pytest.approx(yt, rel=0.01)
    assert float(FS.Y_bending(np.array(x))) == pytest.approx(yb, rel=0.01)


@pytest.mark.parametrize("x", [0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
def test_forman_shivakumar_bs7910_transcription(x):
    # Second independent transcription: a public MATLAB implementation of BS 7910:2013 Annex M,
    # clause M.10.2 'semi-circular surface flaws in round bars' (validity a/D <= 0.6), written with
    # g = (1.84/pi) sqrt(tan(pi a/4r)/(pi a/4r)) / cos(pi a/4r), r the bar radius.  This checks the
    # transcription of the equation, not its accuracy against FE (the paper's table was not readable,
    # docs/fatigue.md Sec. 5).  Tolerance 1e-12 (round-off).
    r = 0.5
    a = x * 2 * r
    pir = math.pi * a / (4 * r)
    g = (1.84 / math.pi) * math.sqrt(math.tan(pir) / pir) / math.cos(pir)
    mm = g * (0.752 + 2.02 * (a / (2 * r)) + 0.37 * (1 - math.sin(pir)) ** 3)
    mb = g * (0.923 + 0.199 * (1 - math.sin(pir)) ** 4)
    assert float(FS.Y_tension(np.array(x))) == pytest.approx(mm, rel=1e-12)
    assert float(FS.Y_bending(np.array(x))) == pytest.approx(mb, rel=1e-12)


def test_critical_depth_reaches_K_IC():
    d, s, kic = 3.7e-3, 900e6, 137e6
    a_c, ok = critical_depth(FS, d, s, kic)
    assert ok and 0 < a_c < 0.6 * d
    assert float(stress_intensity(FS, a_c, d, s)) == pytest.approx(kic, rel=1e-9)


def test_critical_depth_capped_when_toughness_not_reached():
    a_c, ok = critical_depth(FS, 3.7e-3, 50e6, 137e6)
    assert not ok and a_c == pytest.approx(0.6 * 3.7e-3)


@pytest.mark.parametrize("m", [3.0, 2.0, 4.2])
def test_paris_integration_matches_closed_form_constant_Y(m):
    # closed form N = (a_c^(1-m/2) - a0^(1-m/2)) / (C (Y sqrt(pi) ds)^m (1-m/2)); tolerance 0.5 %
    Y, a0, ac, C = 0.72, 1e-4, 1.5e-3, 4.1e-12
    S_m = 2.0 * 400.0**m + 5.0 * 100.0**m  # two cycle types per block, MPa^m
    num = paris_blocks(lambda a: np.full_like(a, Y), a0, ac, S_m, C, m)
    e = 1 - m / 2
    ref = (math.log(ac / a0) if abs(e) < 1e-12 else (ac**e - a0**e) / e) / (C * (Y * math.sqrt(math.pi)) ** m * S_m)
    assert num == pytest.approx(ref, rel=0.005)
    assert paris_blocks_constant_Y(Y, a0, ac, S_m, C, m) == pytest.approx(ref, rel=1e-12)
