"""Load, ahead of time, what the first FE solve of a process would otherwise load on the way.

A fresh process pays about 1 s in its first solve for lazily imported modules (the FE stage
imports its parts inside ``solve_case``) and for reading numba's compiled kernels from their
on-disk cache.  A batch worker calls :func:`warm_up` at start-up, while it waits for the meshes
that the client pre-builds, so its first case costs what the later ones do.  Nothing here
changes a result: it assembles the stiffness of a one-cube mesh and throws it away.
"""

from __future__ import annotations

import numpy as np

__all__ = ["warm_up"]


def warm_up() -> None:
    """Import the FE stage's modules and run its compiled kernels once on a tiny mesh."""
    from skfem import Basis, ElementTetP1, ElementTetP2, ElementVector, MeshTet

    from . import bcs, contact, newton, post, solvers  # noqa: F401 - the imports are the point

    del bcs, contact, newton, post, solvers
    from .assembly import elasticity_matrix
    from .post import stresses

    mesh = MeshTet()
    for element in (ElementTetP1(), ElementTetP2()):
        basis = Basis(mesh, ElementVector(element), intorder=2)
        elasticity_matrix(basis, 200e9, 0.3)
        stresses(basis, np.zeros(basis.N), np.full(mesh.t.shape[1], 200e9), np.full(mesh.t.shape[1], 0.3), 2)
