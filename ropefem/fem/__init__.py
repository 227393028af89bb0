"""Stage 3: 3-D elasticity with penalty contact between wires and sheave (scikit-fem).

``solve_case`` and ``FieldSolution`` are imported lazily so that ``import ropefem.fem.spec``
(case validation) stays light.
"""

from __future__ import annotations

from typing import Any

__all__ = ["solve_case", "FieldSolution"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from . import problem

        return getattr(problem, name)
    raise AttributeError(name)
