"""Load, ahead of time, what the first FE solve of a process would otherwise load on the way.

A fresh process pays about 1 s in its first solve for importing the FE stage (scikit-fem,
scipy, numba) and for reading numba's compiled kernels from their on-disk cache. A batch worker
calls :func:`warm_up` at start-up, while it waits for the meshes that the client pre-builds, so
its first case costs what the later ones do. Nothing here changes a result: it assembles the
stiffness of a one-cube mesh and throws it away.
"""

from __future__ import annotations

import numpy as np
from skfem import Basis, ElementTetP1, ElementTetP2, ElementVector, MeshTet

from .assembly import elasticity_matrix
from .build import build_problem  # noqa: F401 - imported for its side effect: the whole FE stage loads
from .post import stresses

__all__ = ["warm_up"]


def warm_up() -> None:
    """Import the FE stage's modules (this module's imports) and run its compiled kernels once
    on a tiny mesh."""
    mesh = MeshTet()
    for element in (ElementTetP1(), ElementTetP2()):
        basis = Basis(mesh, ElementVector(element), intorder=2)
        elasticity_matrix(basis, 200e9, 0.3)
        stresses(basis, np.zeros(basis.N), np.full(mesh.t.shape[1], 200e9), np.full(mesh.t.shape[1], 0.3), 2)
