"""The first-contact rule of the Newton active-set update (ropefem.fem.newton.next_active_set).

Reference: Hertz theory of a point contact (Johnson 1985, *Contact Mechanics*, ch. 4). Two
bodies pressed to the approach delta have the rigid overlap delta - r^2 / (2 R) and the contact
radius a with delta = a^2 / R, so the patch is where the overlap is at least delta / 2. The
contact radius comes from the independent reference module (crossed cylinders at a right
angle = a sphere of radius R on a flat).  Tolerance: one grid spacing of the sampled surface.
"""

import math

import numpy as np
import pytest

from ropefem.fem.newton import next_active_set
from ropefem.reference.hertz import crossed_cylinders

R, E, NU, P = 1.06e-3, 200e9, 0.3, 500.0  # a 2.12 mm wire crossing another, 500 N


def _overlap_grid(step_m: float):
    a = crossed_cylinders(P, R, R, math.pi / 2, E, NU).semi_axes_m[0]
    delta = a * a / R  # Hertz approach (Johnson 1985, ch. 4)
    x = np.arange(-3 * a, 3 * a + step_m / 2, step_m)
    X, Y = np.meshgrid(x, x)
    r = np.hypot(X, Y).ravel()
    g = -(delta - r**2 / (2 * R))  # gap of the bodies passing through each other
    return a, r, g


def test_first_contact_takes_the_hertz_patch_of_the_rigid_overlap():
    step = 2e-6
    a, r, g = _overlap_grid(step)
    pair = np.zeros(r.size, dtype=np.int64)
    new, held = next_active_set(g, np.zeros(r.size, dtype=bool), pair, 1)
    assert r[new].max() == pytest.approx(a, abs=step)  # the Hertz contact radius
    assert r[~new].min() == pytest.approx(a, abs=step)
    plain = g < 0  # the whole overlap: radius sqrt(2) a
    assert r[plain].max() == pytest.approx(math.sqrt(2) * a, abs=step)
    assert held == int(plain.sum() - new.sum()) > 0


def test_rule_only_acts_on_pairs_without_contact_and_keeps_the_deepest_point():
    _, r, g = _overlap_grid(4e-6)
    n = r.size
    g2 = np.concatenate([g, g + 0.3 * abs(g.min()), np.full(n, 1e-6)])  # 3 pairs: fresh, touching, open
    pair = np.repeat(np.arange(3), n)
    touched = np.zeros(3 * n, dtype=bool)
    touched[n + int(np.argmin(g))] = True  # pair 1 has been active at one point
    new, held = next_active_set(g2, touched, pair, 3)
    assert np.array_equal(new[n : 2 * n], g2[n : 2 * n] < 0)  # touching pair: every penetrating point
    assert not new[2 * n :].any()  # open pair: nothing
    assert new[int(np.argmin(g))]  # fresh pair: its deepest point is taken
    assert held == int((g < 0).sum() - new[:n].sum()) > 0
    off, held_off = next_active_set(g2, touched, pair, 3, None)  # switched off: plain g < 0
    assert np.array_equal(off, g2 < 0) and held_off == 0
