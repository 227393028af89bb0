"""The FE on the true curved geometry (isoparametric P2 on ``MeshTet2``) and contact that
converges (augmented Lagrangian).

* Post-processing on a curved mesh equals scikit-fem's own isoparametric interpolation:
  displacement gradients to 1e-10 relative, element volumes to 1e-12 relative.
* The volume the FE integrates per wire (``fe_volume_m3``) is within 0.2 % of the exact helical
  wire at the shipped mesh size of ``cases/1x6.toml`` (the straight-sided mesh is a few % short).
* Two parallel cylinders (Hertz line contact; Johnson 1985 ch. 4) on the curved mesh at
  h = b/8 with the augmented Lagrangian (default stopping test): p0 within 0.5 % and b within 1 %
  of Hertz; run to a 1 % RMS pressure change, the answer is independent of the penalty: p0 and b
  change by less than 0.2 % from a penalty factor of 10 to 30 (a plain penalty of 10 leaves p0
  2.4 % low at this mesh).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from skfem import Basis, ElementTetP2, ElementVector, MeshTet, MeshTet2

from ropefem.fem.post import displacement_gradient, quadrature
from ropefem.verification.hertz import solve_hertz_cylinders

ROOT = Path(__file__).resolve().parents[1]


def test_curved_post_processing_matches_scikit_fem():
    m = MeshTet.init_tensor(np.linspace(0, 1, 3), np.linspace(0, 1, 3), np.linspace(0, 1, 3))
    m2 = MeshTet2.from_mesh(m)
    d = m2.doflocs.copy()
    nv = m.nvertices
    d[:, nv:] += 0.05 * np.sin(3 * d[:, nv:])  # bend every edge: a genuinely curved map
    m2 = MeshTet2(d, m.t)
    basis = Basis(m2, ElementVector(ElementTetP2()))
    u = np.random.default_rng(1).normal(size=basis.N)
    G = displacement_gradient(basis, u, basis.quadrature[0])
    ref = np.transpose(basis.interpolate(u).grad, (2, 3, 0, 1))
    assert np.abs(G - ref).max() <= 1e-10 * np.abs(ref).max()
    q = quadrature(basis, 4)
    vol_ref = np.asarray(Basis(m2, ElementTetP2(), intorder=4).dx.sum(axis=1))
    assert np.allclose(q.dV.sum(axis=1), vol_ref, rtol=1e-12, atol=0)


def test_fe_volume_of_the_shipped_1x6_mesh(tmp_path):
    from geometry import build_mesh
    from ropefem.case import load_case

    case = load_case(ROOT / "cases" / "1x6.toml")
    mesh = build_mesh(case, cache_dir=tmp_path, progress=False)
    m2 = mesh.load_skfem(order=2)
    q = quadrature(Basis(m2, ElementVector(ElementTetP2()), intorder=2), 2)
    vol_elem = q.dV.sum(axis=1)
    for w in mesh.info["wires"]:
        fe = float(vol_elem[m2.subdomains[w["name"]]].sum())
        assert fe == pytest.approx(w["analytic_volume_m3"], rel=2e-3), w["name"]
        assert w["volume_m3"] < (1 - 5e-3) * w["analytic_volume_m3"]  # the straight-sided mesh is short


def _hertz(penalty_factor: float, augmented: bool, div: int = 8, pressure_rtol: float | None = None) -> dict:
    r = solve_hertz_cylinders(div, True, augmented, penalty_factor, pressure_rtol)
    return {"b": r["err_b"], "p0": r["err_p0"]}


def test_hertz_augmented_lagrangian_on_the_curved_mesh():
    r = _hertz(10.0, True)  # the default stopping test (5 % RMS pressure change)
    assert abs(r["p0"]) < 5e-3 and abs(r["b"]) < 1e-2, r


def test_hertz_pressure_independent_of_the_penalty():
    a, b = (_hertz(pf, True, pressure_rtol=1e-2) for pf in (10.0, 30.0))
    assert abs(a["p0"] - b["p0"]) < 2e-3 and abs(a["b"] - b["b"]) < 2e-3, (a, b)
    plain = _hertz(10.0, False)
    assert plain["p0"] < -0.015  # what the augmentation removes: the penalty's penetration
