"""A load sweep on one mesh (what ``ropefem run`` does for the fatigue load levels): the levels
share one problem (mesh, K, contact operator, solver: ``build_problem``) and each starts from the
previous level's converged active set and load-scaled field (``Problem.solve(start=...)``).

Reference: the same level solved from scratch on a fresh problem.  With the plain penalty both
are converged solutions of the same problem (Newton rtol 1e-6 on the equilibrium residual,
SuperLU), so they may differ only at solver-tolerance level: 1e-6 relative on the plate
reaction, strain, end torque and every wire's section force.  With the augmented Lagrangian the
sweep also starts from the last level's (scaled) contact pressures; both solves stop at the same
5 % RMS pressure change from different starts, so they agree to 1e-4 relative (a residual
penetration of a few nanometres), and the swept level needs fewer Uzawa updates."""

from __future__ import annotations

import pytest

from ropefem.verification.cases import TINY_1X6_TOML


@pytest.mark.parametrize("formulation, tol", [("penalty", 1e-6), ("augmented-lagrangian", 1e-4)])
def test_warm_sweep_matches_cold_solves(tmp_path, formulation, tol):
    from geometry import build_mesh
    from ropefem.case import load_case
    from ropefem.fem import build_problem, solve_case

    p = tmp_path / "c.toml"
    p.write_text(TINY_1X6_TOML.replace('name = "tiny-1x6"', 'name = "tiny-1x6-sweep"'))
    case = load_case(p)
    case["contact"]["formulation"] = formulation
    mesh = build_mesh(case, cache_dir=tmp_path / "cache", progress=False)
    problem = build_problem(case, mesh)
    hot = problem.solve(20e3)
    swept = problem.solve(8e3, start=hot.start)
    cold = solve_case(case, mesh, axial_force_N=8e3, progress=False)
    assert "reused_from_previous_level" in swept.timings and "reused_from_previous_level" not in hot.timings
    assert swept.results.newton_iterations < cold.results.newton_iterations  # the start is used
    a, b = swept.results, cold.results
    assert a.converged and b.converged
    for key in ("reaction_force_N", "axial_strain", "end_torque_Nm"):
        assert getattr(a, key) == pytest.approx(getattr(b, key), rel=tol), key
    for wa, wb in zip(a.wires, b.wires):
        assert wa.axial_force_N == pytest.approx(wb.axial_force_N, rel=tol, abs=tol * 8e3)
    if formulation == "augmented-lagrangian":
        aug = lambda r: len(r.contact.augmented_lagrangian) - 1
        assert aug(swept.results) <= aug(cold.results)
    # the first level of the sweep is an ordinary cold solve
    assert hot.results.reaction_force_N == pytest.approx(20e3, rel=1e-9)
