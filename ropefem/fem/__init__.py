"""Stage 3: 3-D elasticity with penalty contact between wires and sheave (scikit-fem).

``build_problem(case, mesh) -> Problem``; ``Problem.solve(axial_force_N, start) -> Solution``
whose ``results`` are :class:`~ropefem.fem.results.FEResults`. These are imported lazily so that
``import ropefem.fem.spec`` (case validation) stays light.
"""

from __future__ import annotations

from typing import Any

__all__ = ["build_problem", "solve_case", "Problem", "Solution", "LevelStart", "NewtonError", "FEResults"]

_HOME = {
    "build_problem": "build",
    "solve_case": "build",
    "Problem": "problem",
    "Solution": "problem",
    "LevelStart": "problem",
    "NewtonError": "problem",
    "FEResults": "results",
}


def __getattr__(name: str) -> Any:
    if name in _HOME:
        from importlib import import_module

        return getattr(import_module(f"{__name__}.{_HOME[name]}"), name)
    raise AttributeError(name)
