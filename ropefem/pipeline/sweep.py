"""A load sweep: the solves of one case at several loads on one mesh.

The problem (mesh, stiffness, contact operator, linear solver) is built once and every level
starts from the previous level's converged active set and load-scaled field; the answer is the
same within the solver tolerances, only the iteration count drops. The pipeline runs the levels
from the highest load down: contact zones then shrink rather than grow, which takes fewer Newton
steps (docs/benchmarks.md)."""

from __future__ import annotations

from typing import Any

from ..progress import status
from .stages import get_stage

__all__ = ["LoadSweep"]


class LoadSweep:
    """``sweep.solve(force_N) -> Solution``; build the problem on the first call."""

    def __init__(self, case: dict[str, Any], mesh: Any, progress: bool = True):
        self.case, self.mesh, self.progress = case, mesh, progress
        self.problem: Any = None
        self.start: Any = None

    def solve(self, force_N: float | None) -> Any:
        if self.problem is None:
            self.problem = get_stage("build_problem")(self.case, self.mesh, progress=self.progress)
        elif self.progress:
            status("solve: mesh, stiffness, contact operator and solver reused from the previous level")
        sol = self.problem.solve(force_N, start=self.start, progress=self.progress)
        if sol.start is not None:
            self.start = sol.start
        return sol
