"""The two-cylinder Hertz problem of the contact verification: two parallel elastic cylinders
pressed together in plane strain (half model, one element layer), P2, direct solver, against
Hertz line contact (Johnson, *Contact Mechanics*, 1985, ch. 4): b = sqrt(4 P' R / (pi E*)),
p0 = 2 P' / (pi b). b from the pressure's second moment, p0 from an ellipse fit of p^2 to the
facet-averaged pressures above 0.2 p_max."""

from __future__ import annotations

import math
import time

import numpy as np
from skfem import Basis, ElementTetP2, ElementVector

from ropefem.fem.assembly import elasticity_matrix
from ropefem.fem.augmented import AugmentedOptions, solve_augmented
from ropefem.fem.contact import Surface, assemble_operator, build_pair
from ropefem.fem.newton import Controls, NewtonOptions, solve_contact
from ropefem.fem.solvers import get_solver
from ropefem.reference.hertz import line_contact

from .meshes import curved_cylinders_mesh, hertz_boundaries, hertz_cylinders_mesh

__all__ = ["solve_hertz_cylinders"]

R, E, NU, T, B, GAP = 10e-3, 200e9, 0.3, 0.05e-3, 0.2e-3, 1e-9
DIVISIONS = (4, 8, 16)


def solve_hertz_cylinders(
    div: int, curved: bool, augmented: bool, penalty_factor: float = 10.0, pressure_rtol: float | None = None
) -> dict:
    """One solve of the two-cylinder problem; errors of b and p0 against Hertz (fractions)."""
    Es = E / (2 * (1 - NU**2))
    P = np.pi * Es * B**2 / (4 * (R / 2))
    m = hertz_cylinders_mesh(R, T, B / div, 1e-3, 2 * B, 0.25, gap_m=GAP)
    bd = hertz_boundaries(m, R, T, GAP)
    if curved:
        m = curved_cylinders_mesh(m, R, GAP)
    basis = Basis(m, ElementVector(ElementTetP2()))
    K = elasticity_matrix(basis, E, NU)
    top, bottom = Surface("top", 1, bd["tcurv"], E, NU, R), Surface("bottom", 0, bd["bcurv"], E, NU, R)
    rows = build_pair(m, basis, top, bottom, search_m=0.05e-3, penalty_factor=penalty_factor, order=2)
    assert rows is not None  # the cylinders touch along a line: the pair always has rows
    op = assemble_operator([rows], basis.N)
    dofs = lambda f, c=None: basis.get_dofs(f).all() if c is None else basis.get_dofs(f).all(c)
    fixed = [dofs(bd["bflat"]), dofs(bd["tflat"]), dofs(bd["ends"], "u^3"), dofs(bd["sym"], "u^1")]
    ctl = Controls(fixed=np.concatenate(fixed))
    mode = np.zeros(basis.N)
    mode[dofs(bd["tflat"], "u^2")] = -1.0
    ctl.add("press", mode, "force", P * T / 2)
    opts = NewtonOptions(max_iter=40, rtol=1e-10)
    t0 = time.perf_counter()
    updates = None
    if augmented:
        ar = solve_augmented(
            K,
            np.zeros(basis.N),
            op,
            ctl,
            get_solver("direct"),
            opts,
            AugmentedOptions() if pressure_rtol is None else AugmentedOptions(pressure_rtol=pressure_rtol),
        )
        res, op, updates = ar.result, ar.op, len(ar.updates) - 1
    else:
        res = solve_contact(K, np.zeros(basis.N), op, ctl, get_solver("direct"), opts)
    wall = time.perf_counter() - t0
    ref = line_contact(P, R, R, E, NU)
    p, w, x = op.pressure(res.u), op.w, rows.x[:, 0]
    b_moment = math.sqrt(4 * np.sum(p * w * x**2) / np.sum(p * w))
    _, inv = np.unique(rows.slave_facet, return_inverse=True)
    pf = np.bincount(inv, weights=p * w) / np.bincount(inv, weights=w)
    xf = np.bincount(inv, weights=x * w) / np.bincount(inv, weights=w)
    sel = pf > 0.2 * pf.max()
    c = np.linalg.lstsq(np.c_[np.ones(sel.sum()), xf[sel] ** 2], pf[sel] ** 2, rcond=None)[0]
    return {
        "h_over_b": 1.0 / div,
        "geometry": "curved" if curved else "linear",
        "contact": "augmented Lagrangian" if augmented else "penalty",
        "penalty_factor": penalty_factor,
        "dofs": int(basis.N),
        "newton_iterations": int(res.iterations),
        "augmentations": updates,
        "err_b": float(b_moment / ref.half_width_m - 1),
        "err_p0": float(math.sqrt(c[0]) / ref.peak_pressure_Pa - 1),
        "penetration_max_m": float(max(0.0, -op.gap(res.u).min())),
        "newton_s": wall,
    }
