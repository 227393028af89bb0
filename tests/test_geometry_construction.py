"""Helix and clearance maths of geometry.construction / geometry.centreline (no gmsh).

References: brute-force minimum distance between densely sampled centreline points
(independent of the 1-D screw-symmetry minimisation); Costello (1997), Theory of Wire Rope,
2nd ed., Ch. 1, the normal-section ellipse touching condition; elementary helix geometry.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy.spatial import cKDTree

from geometry.centreline import Centreline, sampled_layer_clearances, wire_arc_length, wire_points
from geometry.construction import (
    Construction,
    costello_touch_radius,
    lay_angle,
    layer_clearance,
    neighbour_distance,
    wire_length_ratio,
)
from ropefem.case import load_case
from ropefem.schema import CaseError


def _layer(n, d, lay, direction="Z", gap=0.0):
    return {
        "n_wires": n,
        "wire_diameter_m": d,
        "lay_length_m": lay,
        "direction": direction,
        "radial_gap_m": gap,
        "phase_rad": 0.0,
    }


def _brute_min_distance(cl, w, v, n=8001):
    """Min distance between two sampled centrelines (KD-tree), plus the sampling spacing."""
    s = np.linspace(0.0, cl.length_m, n)
    a, b = wire_points(cl, w, s), wire_points(cl, v, s)
    d, _ = cKDTree(b).query(a)
    spacing = np.linalg.norm(np.diff(b, axis=0), axis=1).max()
    return float(d.min()), float(spacing)


@pytest.mark.parametrize(
    "n, R, alpha_deg", [(6, 1.0e-3, 12.0), (12, 1.0e-3, 18.0), (18, 1.0e-3, 30.0), (3, 2e-3, 20.0)]
)
def test_neighbour_distance_matches_brute_force(n, R, alpha_deg):
    r = R / math.sin(math.pi / n) * 1.05
    lay = 2 * math.pi * r / math.tan(math.radians(alpha_deg))
    cons = Construction.from_strand({"core_diameter_m": 2 * (r - R), "layers": [_layer(n, 2 * R, lay)]}, check=False)
    cl = Centreline("straight", lay)
    w, v = cons.wires[1], cons.wires[2]
    exact, _ = neighbour_distance(r, lay, n)
    brute, h = _brute_min_distance(cl, w, v)
    # sampled distance >= true minimum; near the minimum the distance is quadratic in the
    # offset along the curve, so sampling at spacing h overshoots by at most ~ (h/2)^2 / d
    assert exact <= brute + 1e-12
    assert brute - exact < (h / 2) ** 2 / exact * 2 + 1e-12


def test_lay_angle_and_wire_length():
    r, lay = 3.835e-3, 0.11534
    assert math.degrees(lay_angle(r, lay)) == pytest.approx(11.8, abs=1e-3)  # Utting & Jones strand
    # arc length of one turn of a helix = sqrt((2 pi r)^2 + p^2)
    assert wire_length_ratio(r, lay) * lay == pytest.approx(math.hypot(2 * math.pi * r, lay), rel=1e-14)
    cons = Construction.from_strand({"core_diameter_m": 3.94e-3, "layers": [_layer(6, 3.73e-3, lay)]})
    cl = Centreline("straight", 0.05)
    assert wire_arc_length(cl, cons.wires[3]) == pytest.approx(0.05 * wire_length_ratio(r, lay), rel=1e-10)


def test_costello_ellipse_condition_is_close_but_slightly_unconservative():
    """At Costello's touching radius the exact clearance is a tiny overlap (< 0.2 % of R)."""
    for n, alpha in ((6, 12.0), (12, 15.0), (18, 20.0)):
        R = 1e-3
        # lay length that gives lay angle alpha at the Costello radius (fixed point)
        r = R / math.sin(math.pi / n)
        for _ in range(100):
            lay = 2 * math.pi * r / math.tan(math.radians(alpha))
            r = costello_touch_radius(R, lay, n)
        gap = layer_clearance(r, lay, n, 2 * R)
        assert -2e-3 * R < gap <= 0.0


def test_radial_stacking_tube_spans_r_plus_minus_R():
    """Points of the wire's normal disks never come closer to the axis than r - R (= core radius)."""
    Rc, R, lay = 2.6e-3, 2.45e-3, 0.05  # short lay: large lay angle (~57 deg) as a hard case
    cons = Construction.from_strand({"core_diameter_m": 2 * Rc, "layers": [_layer(6, 2 * R, lay)]}, check=False)
    w = cons.wires[1]
    t = np.linspace(0, lay, 2001)
    cl = Centreline("straight", lay)
    p = wire_points(cl, w, t)
    tan = np.gradient(p, t, axis=0)
    tan /= np.linalg.norm(tan, axis=1)[:, None]
    e1 = np.cross(tan, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = np.cross(tan, e1)
    psi = np.linspace(0, 2 * np.pi, 721)
    pts = p[:, None, :] + R * (
        np.cos(psi)[None, :, None] * e1[:, None, :] + np.sin(psi)[None, :, None] * e2[:, None, :]
    )
    rho = np.hypot(pts[..., 0], pts[..., 1])
    assert rho.min() == pytest.approx(Rc, abs=1e-9)
    assert rho.max() == pytest.approx(w.helix_radius_m + R, abs=1e-9)


def test_overlapping_layer_rejected_with_numbers_and_a_fix_that_fits():
    strand = {"core_diameter_m": 5e-3, "layers": [_layer(6, 5e-3, 0.40462)]}  # equal wires: overlap
    with pytest.raises(CaseError) as exc:
        Construction.from_strand(strand)
    msg = str(exc.value)
    assert "\n" not in msg and exc.value.path == "strand.layers[0]"
    overlap_mm = -layer_clearance(5e-3, 0.40462, 6, 5e-3) * 1e3
    assert f"{overlap_mm:.4f} mm" in msg
    gap = float(re.search(r"radial_gap_m >= ([0-9.eE+-]+)", msg).group(1))
    ok = {"core_diameter_m": 5e-3, "layers": [_layer(6, 5e-3, 0.40462, gap=gap * 1.001)]}
    assert Construction.from_strand(ok).layers[0].clearance_m > 0
    bad = {"core_diameter_m": 5e-3, "layers": [_layer(6, 5e-3, 0.40462, gap=gap * 0.99)]}
    with pytest.raises(CaseError):
        Construction.from_strand(bad)


def test_overlap_in_a_middle_layer_names_that_layer_and_lay_fix():
    # 12 wires of 2.12 mm on a 2.28 mm core + 6 x 2.12: fine at 109 mm, overlapping at 40 mm lay
    strand = {"core_diameter_m": 2.28e-3, "layers": [_layer(6, 2.12e-3, 0.065), _layer(12, 2.12e-3, 0.040, "S")]}
    with pytest.raises(CaseError) as exc:
        Construction.from_strand(strand)
    assert exc.value.path == "strand.layers[1]"
    lay = float(re.search(r"lay_length_m >= ([0-9.eE+-]+)", str(exc.value)).group(1))
    r = Construction.from_strand(strand, check=False).layers[1].helix_radius_m
    assert layer_clearance(r, lay * 1.001, 12, 2.12e-3) > 0 > layer_clearance(r, lay * 0.999, 12, 2.12e-3)


def test_bent_strand_clearance_matches_brute_force_and_shrinks():
    cons = Construction.from_strand(
        {
            "core_diameter_m": 2.28e-3,
            "layers": [_layer(6, 2.12e-3, 0.065), _layer(12, 2.12e-3, 0.109, "S"), _layer(18, 2.12e-3, 0.141)],
        }
    )
    straight = sampled_layer_clearances(cons, Centreline("straight", 0.06))
    for c, L in zip(straight, cons.layers):
        assert c["clearance_m"] == pytest.approx(L.clearance_m, abs=1e-9)
    cl = Centreline.from_placement(
        {"kind": "sheave", "sheave_pitch_diameter_m": 0.1, "wrap_angle_rad": 0.6, "tangent_length_m": 0.005}
    )
    bent = sampled_layer_clearances(cons, cl)
    for c, L in zip(bent, cons.layers):
        assert c["clearance_m"] < L.clearance_m  # the inside of the bend closes the gap
    # brute force for every layer: all neighbour pairs, dense samples
    for L, c in zip(cons.layers, bent):
        wires = [w for w in cons.wires if w.layer == L.number]
        res = [_brute_min_distance(cl, wires[i], wires[(i + 1) % L.n_wires], n=4001) for i in range(L.n_wires)]
        brute = min(d for d, _ in res) - 2.12e-3
        h = max(sp for _, sp in res)
        assert c["clearance_m"] <= brute + 1e-12
        assert brute - c["clearance_m"] < (h / 2) ** 2 / 2e-3 * 2 + 1e-10  # second-order sampling error


@pytest.mark.parametrize(
    "edit, path",
    [
        (("[strand]", "[strand]\ncolour = 'red'"), "strand.colour"),
        (("n_wires = 6", "n_wires = 6.5"), "strand.layers[0].n_wires"),
        (("wire_diameter_m = 3.73e-3", "wire_diameter_m = -3.73e-3"), "strand.layers[0].wire_diameter_m"),
        (('direction = "Z"', 'direction = "X"'), "strand.layers[0].direction"),
        (("length_m = 0.06", ""), "placement.length_m"),
        (('kind = "straight"', 'kind = "sheave"'), "placement.sheave_pitch_diameter_m"),
        (("elements_per_diameter = 6.0", "elements_per_diameter = 0.5"), "mesh.elements_per_diameter"),
    ],
)
def test_malformed_geometry_tables_rejected(tmp_path, edit, path):
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "cases" / "utting-jones.toml").read_text()
    assert edit[0] in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(CaseError) as exc:
        load_case(bad)
    assert exc.value.path == path
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("name", ["1x6", "1x6-sheave", "1x36", "utting-jones"])
def test_shipped_cases_pass_the_clearance_check(name):
    from pathlib import Path

    case = load_case(Path(__file__).resolve().parents[1] / "cases" / f"{name}.toml")
    cons = Construction.from_strand(case["strand"])
    assert all(g > 0 for g in cons.clearances_m())
    if name != "utting-jones":
        assert 2 * cons.strand_radius_m == pytest.approx(15e-3, abs=1e-9)  # the seed's 15 mm strands
