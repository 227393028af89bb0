"""A built strand problem and its solution: ``Problem.solve(axial_force_N, start) -> Solution``.

:func:`ropefem.fem.build.build_problem` makes the :class:`Problem` (bodies, basis, stiffness,
contact operator, linear solver: everything independent of the load magnitude). ``solve`` adds
the supports and the end-plate load (``bcs``), runs the active-set Newton (``newton``; the
frictional path of ``friction`` when the case has friction) and evaluates the result
(``strand_results``, ``pair_results``) into typed :class:`~ropefem.fem.results.FEResults`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ropefem.progress import NewtonBar, status

from . import bcs
from .augmented import AugmentedOptions, solve_augmented
from .contact import ContactOperator
from .friction import FrictionOperator
from .frictional import pair_friction_summary, solve_frictional
from .newton import NewtonOptions, NewtonResult, WarmStart, solve_contact
from .pair_results import pair_results
from .results import ContactSummary, FEResults, FrictionSummary
from .stations import is_straight, mid_station, strand_length
from .strand_results import StressField, end_band, mid_strand_rates, stress_field, wire_results

__all__ = ["Problem", "Solution", "SolutionFields", "NewtonError", "LevelStart"]

_FORMULATION = "Gauss-point-to-surface penalty, one pass (slave = higher body id; sheave master), {law}, small sliding"


class NewtonError(RuntimeError):
    """The contact iteration did not converge (active set or residual); carries the history."""

    def __init__(self, message: str, history: list[dict]):
        self.history = history
        tail = "; ".join(
            f"it {h['iteration']}: active {h['active']} changed {h['changed']} res {h['residual']:.2e}"
            for h in history[-4:]
        )
        super().__init__(f"{message} | {tail}")


@dataclass
class LevelStart:
    """Where a solve may start: the converged active set and field of an earlier solve of the same
    problem at ``load`` (N, or m for a displacement load); scaled by the load ratio (linear
    predictor)."""

    warm: WarmStart
    load: float
    multipliers: np.ndarray | None = None  # augmented Lagrangian: the converged contact pressures (Pa)


@dataclass
class SolutionFields:
    """The fields of a solve, for VTU output: basis, displacement (m), body/material/layer per
    element, the contact operator and the stress at the quadrature points (Pa)."""

    basis: Any
    u: np.ndarray
    body_elem: np.ndarray
    E_elem: np.ndarray
    nu_elem: np.ndarray
    layer_elem: np.ndarray
    contact: ContactOperator
    sigma: np.ndarray


@dataclass
class Solution:
    """Typed results, per-phase timings (s; kept out of results.json so that it is byte-identical
    run to run), the fields, and the start for the next level of a sweep (None unless converged)."""

    results: FEResults
    timings: dict[str, float]
    fields: SolutionFields | None = field(repr=False, default=None)
    start: LevelStart | None = field(repr=False, default=None)


@dataclass
class Problem:
    """The load-independent part of a strand solve (see :func:`ropefem.fem.build.build_problem`)."""

    case: dict[str, Any]
    info: dict[str, Any]
    mesh_id: str
    skm: Any
    bodies: list[dict[str, Any]]
    body_elem: np.ndarray
    duplicated_vertices: int
    order: int
    basis: Any
    E_elem: np.ndarray
    nu_elem: np.ndarray
    K: Any
    f: np.ndarray
    h: float  # mean edge length of the contact surfaces (m)
    search_m: float
    pairs_found: int
    op: ContactOperator
    friction: FrictionOperator | None
    held_dofs: np.ndarray | None  # DOFs held at zero besides the supports (a rigid sheave)
    solver: Any
    newton: NewtonOptions
    build_timings: dict[str, float]
    augmented: AugmentedOptions | None = None  # None: plain penalty
    solves: int = 0

    def load_of(self, axial_force_N: float | None) -> float:
        """The load magnitude of a solve: the force given, or the case's force or displacement."""
        ld = self.case["load"]
        if axial_force_N is not None:
            return float(axial_force_N)
        return float(ld["axial_force_N"] if ld["axial_force_N"] is not None else ld["axial_displacement_m"])

    def solve(
        self, axial_force_N: float | None = None, start: LevelStart | None = None, progress: bool = False
    ) -> Solution:
        """Solve at ``axial_force_N`` (N; None: the case's load) from ``start`` (an earlier
        solution's ``start``; the converged answer is the same within the solver tolerances, only
        the iteration count drops). Raises ``NewtonError`` when the contact iteration does not
        converge and ``SolverError`` when a linear solve fails."""
        say = status if progress else (lambda *_a, **_k: None)
        t0 = time.perf_counter()
        T = dict(self.build_timings) if self.solves == 0 else _reused_timings()
        self.solves += 1
        sv, ld = self.case["solver"], self.case["load"]
        ctl, bc_meta = bcs.strand_controls(self.basis, self.info, ld, axial_force_N)
        if self.held_dofs is not None:
            ctl.fixed = np.unique(np.concatenate([ctl.fixed, self.held_dofs]))
        load = self.load_of(axial_force_N)
        op, updates = self.op, None  # the operator whose pressures are the answer (with multipliers: AL)
        warm, lam0 = None, None
        if start is not None and len(start.warm.active) == self.op.nrows:
            ratio = load / start.load if load and start.load else 1.0
            cols = [None if c is None else c * ratio for c in start.warm.columns] if start.warm.columns else None
            warm = WarmStart(active=start.warm.active, columns=cols)
            if start.multipliers is not None:  # the pressures scaled like the field: the Uzawa start
                lam0 = start.multipliers * ratio
        bar = NewtonBar(sv["max_newton_iterations"], enabled=progress)
        try:
            if self.friction is not None:
                steps = int(self.case["contact"].get("friction_load_steps", 4))
                res: Any = solve_frictional(
                    self.K, self.f, self.op, self.friction, ctl, steps=steps, options=self.newton, progress=bar
                )
            elif self.augmented is not None and self.op.nrows:
                ar = solve_augmented(
                    self.K,
                    self.f,
                    self.op,
                    ctl,
                    self.solver,
                    self.newton,
                    self.augmented,
                    start=warm,
                    lam=lam0,
                    progress=bar,
                )
                res, op, updates = ar.result, ar.op, ar.updates
            else:
                res = solve_contact(self.K, self.f, self.op, ctl, self.solver, self.newton, start=warm, progress=bar)
        finally:
            bar.close()
        T |= _newton_timings(res)
        say(
            f"solve: {getattr(self.solver, 'name', sv['linear_solver'])}, {res.iterations} Newton steps, "
            f"{T['linear_solves']} linear solves, {T['cg_iterations']} CG iterations"
        )
        if not res.converged:
            raise NewtonError(f"contact Newton did not converge in {res.iterations} iterations", res.history)
        if updates is not None and not ar.converged:
            assert self.augmented is not None
            raise NewtonError(
                f"augmented Lagrangian: pressures still changing after {len(updates) - 1} updates "
                f"(RMS change {updates[-1]['pressure_change_rel']:.2e} > {self.augmented.pressure_rtol:g})",
                res.history,
            )
        t = time.perf_counter()
        fld = stress_field(self.basis, res.u, self.E_elem, self.nu_elem, self.info)
        results = self._results(res, fld, ctl, bc_meta, op, updates)
        T["post_s"] = time.perf_counter() - t
        T["total_s"] = time.perf_counter() - t0
        layer_of = np.array([b["layer"] for b in self.bodies])
        fields = SolutionFields(
            self.basis, res.u, self.body_elem, self.E_elem, self.nu_elem, layer_of[self.body_elem], op, fld.sigma
        )
        nxt = None
        if self.friction is None:
            nxt = LevelStart(WarmStart(res.active, res.columns), load, op.lam if updates is not None else None)
        return Solution(results, {k: round(v, 3) for k, v in T.items()}, fields, nxt)

    def _results(
        self,
        res: Any,
        fld: StressField,
        ctl: Any,
        bc_meta: dict[str, Any],
        op: ContactOperator,
        updates: list[dict[str, Any]] | None,
    ) -> FEResults:
        info, ld, sv = self.info, self.case["load"], self.case["solver"]
        ys = self.case["material"]["yield_strength_Pa"]
        L, band = strand_length(info), end_band(info)
        wires, flags = wire_results(fld, self.bodies, self.body_elem, info, self.h, band, ys)
        pairs, pflags = pair_results(op, res.u, info, band, ys, 2 * self.h)
        if self.friction is not None:
            for rec, fx in zip(pairs, pair_friction_summary(self.op, self.friction, res)):
                ratio = fx.tangential_to_normal_ratio
                q = rec.line_load_N_per_m
                fx.tangential_line_load_N_per_m = q * ratio if q is not None and ratio is not None else None
                rec.friction = fx
        U = res.amplitudes.get("axial", 0.0)
        out = FEResults(
            case=self.case.get("name"),
            dofs=int(self.basis.N),
            order=self.order,
            elements=int(self.skm.t.shape[1]),
            bodies=len(self.bodies),
            duplicated_shared_vertices=self.duplicated_vertices,
            newton_iterations=res.iterations,
            converged=res.converged,
            newton_history=[dict(h_) for h_ in res.history],
            applied_axial_force_N=ctl.value[0] if ctl.kind[0] == "force" else res.reactions["axial"],
            reaction_force_N=res.reactions["axial"],
            axial_displacement_m=U,
            strand_length_m=L,
            axial_strain=U / L,
            end_torque_Nm=res.reactions.get("twist", 0.0),
            end_rotation_rad=res.amplitudes.get("twist", 0.0),
            end_rotation=ld["end_rotation"],
            wires=wires,
            contact_pairs=pairs,
            flags=flags + pflags,
            contact=self._contact_summary(res, op, updates),
            evaluation={"end_band_m": band, "section_station_m": mid_station(info), "element_size_m": self.h},
            supports=bc_meta,
            linear_solver=sv["linear_solver"],
        )
        if is_straight(info):
            for k, v in mid_strand_rates(self.skm, self.basis, res.u, self.bodies, self.body_elem, info).items():
                setattr(out, k, v)
        return out

    def _contact_summary(self, res: Any, op: ContactOperator, updates: list[dict[str, Any]] | None) -> ContactSummary:
        ct = self.case["contact"]
        law = "frictionless" if self.friction is None else "Coulomb friction (regularised stick-slip, return map)"
        if updates is not None:
            law += ", augmented Lagrangian (Uzawa)"
        out = ContactSummary(
            pairs_found=self.pairs_found,
            pairs_built=len(op.pairs),
            points=op.nrows,
            search_distance_m=self.search_m,
            penalty_factor=ct["penalty_factor"],
            penalty_Pa_per_m=sorted({r.penalty_Pa_per_m for r in op.pairs}),
            total_normal_force_N=float(np.sum(op.pressure(res.u) * op.w)) if op.nrows else 0.0,
            formulation=_FORMULATION.format(law=law),
            penetration_max_m=float(max(0.0, -op.gap(res.u).min())) if op.nrows else 0.0,
            augmented_lagrangian=updates,
        )
        if self.friction is not None:
            out.friction = FrictionSummary(
                mu_wire_wire=ct["mu_wire_wire"],
                mu_wire_sheave=ct["mu_wire_sheave"],
                load_increments=int(ct.get("friction_load_steps", 4)),
                tangential_penalty_ratio=ct.get("tangential_penalty_ratio", 1.0),
                tangential_penalty_Pa_per_m=sorted({float(x) for x in np.unique(self.friction.eps_t)}),
                linear_solver="SuperLU (unsymmetric frictional tangent)",
                increments=res.increments,
                stick_points=int(np.sum(res.status == 1)),
                slip_points=int(np.sum(res.status == 2)),
            )
        return out


def _reused_timings() -> dict[str, float]:
    return {"setup_s": 0.0, "assembly_s": 0.0, "contact_search_s": 0.0, "reused_from_previous_level": 1.0}


def _newton_timings(res: NewtonResult) -> dict[str, float]:
    return {
        "newton_assembly_s": res.timings["assembly_s"],
        "solve_s": res.timings["solve_s"],
        "linear_solves": len(res.linear_info),
        "cg_iterations": int(sum(int(i.get("iterations", 0)) for i in res.linear_info)),
        "linear_setup_s": float(sum(float(i.get("setup_s", 0.0)) for i in res.linear_info)),
    }
