"""The frictional load path: full Newton per load increment on the regularised Coulomb law of
:mod:`ropefem.fem.friction`, slip history advanced at converged increments (backward-Euler return
map), SuperLU for the unsymmetric tangent; and the per-pair friction summary of the result."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .contact import ContactOperator
from .controls import Controls, constrained_system, with_dirichlet
from .friction import SLIP, STICK, FrictionOperator, contact_tangent, friction_jacobian, return_map, touchdown
from .newton import NewtonOptions
from .results import PairFriction
from .solvers import SolverError

__all__ = ["load_path", "FrictionResult", "solve_frictional", "pair_friction_summary"]


def load_path(ctl: Controls, steps: int) -> list[tuple[float, dict[str, float]]]:
    """Proportional loading in ``steps`` equal increments: (load factor on f, control values)."""
    return [(k / steps, {nm: k / steps * v for nm, v in zip(ctl.names, ctl.value)}) for k in range(1, steps + 1)]


@dataclass
class FrictionResult:
    """Fields of ``newton.NewtonResult`` plus the friction state at the end of the path."""

    u: np.ndarray
    amplitudes: dict[str, float]
    reactions: dict[str, float]
    active: np.ndarray  # points with p_N > 0
    iterations: int  # Newton iterations over all increments
    converged: bool
    history: list[dict[str, Any]]
    timings: dict[str, float]
    linear_info: list[dict[str, Any]]
    columns: list[np.ndarray] | None = None
    pressure: np.ndarray | None = None  # (nrows,) Pa
    traction: np.ndarray | None = None  # (nrows, 2) Pa in (t1, t2)
    status: np.ndarray | None = None  # (nrows,) OPEN / STICK / SLIP
    slip: np.ndarray | None = None  # (nrows, 2) slip history g_p (m)
    increments: list[dict[str, Any]] = field(default_factory=list)


def solve_frictional(
    K: sp.spmatrix,
    f: np.ndarray,
    op: ContactOperator,
    fr: FrictionOperator,
    ctl: Controls,
    *,
    steps: int = 4,
    path: Sequence[tuple[float, dict[str, float]]] | None = None,
    options: NewtonOptions | None = None,
    progress: Callable[[dict], None] | None = None,
) -> FrictionResult:
    """Frictional penalty contact by full Newton per load increment.

    ``path``: increments (load factor on ``f``, {control name: value}); a name left out takes
    its ``ctl`` value times the factor.  Default: ``load_path(ctl, steps)``.  Each increment is
    converged (relative residual of the free-DOF equilibrium and of the force controls below
    ``options.rtol``, scale ||K u|| + ||f|| as in ``newton.solve_contact``) before the slip
    history is updated; ``options.max_iter`` steps per increment, ``options.init_active_tol_m``
    as there. Linear solves: SuperLU (the tangent is unsymmetric).  A non-converged increment
    stops the path (``converged = False``; the caller must not report its numbers).
    """
    opt = options or NewtonOptions()
    run = _FrictionalNewton(K, f, op, fr, ctl, opt)
    for k, (fs, vals) in enumerate(path if path is not None else load_path(ctl, steps), start=1):
        if not run.increment(k, fs, vals, progress):
            break
    return run.result()


class _FrictionalNewton:
    """State of one frictional load path: displacement, control amplitudes, slip history."""

    def __init__(self, K, f, op: ContactOperator, fr: FrictionOperator, ctl: Controls, opt: NewtonOptions):
        self.K, self.n, self.fixed, self.free, self.d = constrained_system(K, ctl)
        self.f, self.op, self.fr, self.ctl, self.opt = f, op, fr, ctl, opt
        self.tol0 = opt.init_active_tol_m
        if self.tol0 is None:
            self.tol0 = 0.025 * min((p.h_m for p in op.pairs), default=0.0)
        nr = op.nrows
        self.gp = np.zeros((nr, 2))
        self.gt_old, self.gn_old = np.zeros((nr, 2)), op.g0.copy()  # state at the start of the increment (u = 0)
        nm = len(ctl.modes)
        self.fc = [j for j, kd in enumerate(ctl.kind) if kd == "force"]
        self.dc = [j for j, kd in enumerate(ctl.kind) if kd == "displacement"]
        self.M = np.stack(ctl.modes) if nm else np.zeros((0, self.n))
        self.u = np.zeros(self.n)
        self.q = np.zeros(nm)
        self.hist: list[dict[str, Any]] = []
        self.incs: list[dict[str, Any]] = []
        self.lin: list[dict[str, Any]] = []
        self.t_asm = self.t_sol = 0.0
        self.total_it = 0
        self.converged = True
        self.first = True
        self.state: dict[str, Any] = {}

    def evaluate(self, u_: np.ndarray, fk: np.ndarray) -> dict[str, Any]:
        """Gaps, return-mapped tractions and the residual at ``u_`` under the load ``fk``."""
        op, fr = self.op, self.fr
        gn = op.gap(u_)
        pn = op.eps * np.maximum(-gn, 0.0)
        gt = fr.tangential_gap(u_)
        gpe, a, c = touchdown(gt, gn, self.gp, self.gt_old, self.gn_old)
        t, st, gpn, nt = return_map(gt, gpe, pn, fr.mu, fr.eps_t)
        F = fr.GT @ (np.concatenate([op.w * pn, op.w * t[:, 0], op.w * t[:, 1]]))
        R = self.K @ u_ - fk - F
        return dict(gn=gn, pn=pn, gt=gt, t=t, st=st, gp=gpn, nt=nt, R=R, a=a, c=c)

    def _norm(self, R: np.ndarray, target: np.ndarray) -> float:
        """Residual norm: free-DOF equilibrium and the force controls' errors."""
        Qerr = np.array([self.M[j] @ R - target[j] for j in self.fc])
        return float(np.sqrt(np.linalg.norm(R[self.free]) ** 2 + float(Qerr @ Qerr)))

    def increment(self, k: int, fs: float, vals: dict[str, float], progress: Callable | None) -> bool:
        """Converge load increment ``k`` (factor ``fs`` on the loads); True when it converged."""
        ctl, nr, opt = self.ctl, self.op.nrows, self.opt
        fk = fs * self.f
        target = np.array([vals.get(nm_, fs * v) for nm_, v in zip(ctl.names, ctl.value)], dtype=float)
        conv_k = False
        for it in range(1, opt.max_iter + 1):
            t0 = time.perf_counter()
            ev = self.evaluate(self.u, fk)
            scale = float(np.linalg.norm(self.K @ self.u)) + float(np.linalg.norm(fk)) or 1.0
            r_abs = self._norm(ev["R"], target)
            rel = r_abs / scale
            at_target = all(abs(self.q[j] - target[j]) <= 1e-14 * max(1.0, abs(target[j])) for j in self.dc)
            rec = {
                "increment": k,
                "iteration": it,
                "residual": rel,
                "active": int(np.sum(ev["pn"] > 0)),
                "stick": int(np.sum(ev["st"] == STICK)),
                "slip": int(np.sum(ev["st"] == SLIP)),
                "changed": int(np.sum(ev["st"] != self.state["st"])) if "st" in self.state else -1,
                "penetration_max_m": float(max(0.0, -ev["gn"].min())) if nr else 0.0,
            }
            self.state = ev
            if at_target and rel < opt.rtol and it > 1 or (at_target and rel < 0.01 * opt.rtol):
                conv_k = True
                self.hist.append(rec | {"converged": True})
                if progress is not None:
                    progress(rec)
                break
            self.hist.append(rec)
            if progress is not None:
                progress(rec)
            t1, t2 = self.newton_step(ev, fk, target, r_abs, at_target, rec)
            self.t_asm += t1 - t0
            self.t_sol += t2 - t1
            self.lin.append({"solver": "superlu-unsymmetric", "dofs": int(self.n), "solve_s": t2 - t1})
        self.total_it += it
        st_ = self.state["st"]
        self.incs.append(
            {
                "increment": k,
                "load_factor": fs,
                "iterations": it,
                "converged": conv_k,
                "stick": int(np.sum(st_ == STICK)),
                "slip": int(np.sum(st_ == SLIP)),
                "active": int(np.sum(self.state["pn"] > 0)),
            }
        )
        if not conv_k:
            self.converged = False
            return False
        self.gp = self.state["gp"]  # slip history advances only at converged increments
        self.gt_old, self.gn_old = self.state["gt"], self.state["gn"]
        return True

    def newton_step(
        self, ev: dict[str, Any], fk: np.ndarray, target: np.ndarray, r_abs: float, at_target: bool, rec: dict
    ) -> tuple[float, float]:
        """Consistent tangent, SuperLU solve, line search, update; returns the two phase times."""
        op, fr, M, fc, dc, n, free = self.op, self.fr, self.M, self.fc, self.dc, self.n, self.free
        R = ev["R"]
        act = ev["pn"] > 0
        st, nt = ev["st"], ev["nt"]
        if self.first:  # start: points touching within the tolerance are taken active and sticking
            init = (op.g0 <= self.tol0) & ~act
            act = act | init
            st = np.where(init & (fr.mu > 0), STICK, st).astype(np.int8)
            self.first = False
        Dtt, Dtn = friction_jacobian(ev["t"], st, nt, ev["pn"], fr.mu, fr.eps_t, op.eps, ev["a"], ev["c"])
        Kt = (self.K + contact_tangent(fr, op.w, op.eps, act, Dtt, Dtn)).tocsr() if op.nrows else self.K
        KD = with_dirichlet(Kt, self.fixed, self.d)
        t1 = time.perf_counter()
        try:
            lu = spla.splu(sp.csc_matrix(KD))
        except RuntimeError as exc:
            raise SolverError(f"frictional Newton: SuperLU failed ({exc}); is every body supported?") from exc
        lift = np.zeros(n)
        for j in dc:
            lift += (target[j] - self.q[j]) * M[j]
        b0 = np.where(free, -(R + Kt @ lift), 0.0)
        y0 = lu.solve(b0) + lift
        ys = [M[j] + lu.solve(np.where(free, -(Kt @ M[j]), 0.0)) for j in fc]
        dq = np.zeros(0)
        if fc:
            KY = [Kt @ y for y in ys]
            A = np.array([[M[i] @ KY[c] for c in range(len(fc))] for i in fc])
            r0 = R + Kt @ y0
            bq = np.array([target[i] - M[i] @ r0 for i in fc])
            dq = np.linalg.solve(A, bq)
            du = y0 + sum(dq[c] * ys[c] for c in range(len(fc)))
        else:
            du = y0
        alpha = self.line_search(du, fk, target, r_abs, at_target)
        rec["step_length"] = alpha
        self.u = self.u + alpha * du
        if fc:
            self.q[fc] += alpha * dq
        for j in dc:
            self.q[j] += alpha * (target[j] - self.q[j])
        return t1, time.perf_counter()

    def line_search(self, du: np.ndarray, fk: np.ndarray, target: np.ndarray, r_abs: float, at_target: bool) -> float:
        """Backtracking on the residual norm: the semi-smooth Newton step can overshoot where many
        points change between stick, slip and open at once. A step that applies a prescribed-
        displacement increment is taken in full (the residual does not measure the control it
        satisfies)."""
        alpha, best = 1.0, None
        for _ls in range(6 if at_target else 0):
            ra = self._norm(self.evaluate(self.u + alpha * du, fk)["R"], target)
            if best is None or ra < best[1]:
                best = (alpha, ra)
            if ra < (1.0 - 1e-4 * alpha) * r_abs:
                return alpha
            alpha *= 0.5
        return best[0] if best is not None else 1.0

    def result(self) -> FrictionResult:
        ctl, state, nr = self.ctl, self.state, self.op.nrows
        R = state["R"] if state else self.K @ self.u - self.f
        Q = np.array([m @ R for m in ctl.modes])
        return FrictionResult(
            u=self.u,
            amplitudes={nm_: float(v) for nm_, v in zip(ctl.names, self.q)},
            reactions={nm_: float(v) for nm_, v in zip(ctl.names, Q)},
            active=(state["pn"] > 0) if state else np.zeros(nr, bool),
            iterations=self.total_it,
            converged=self.converged,
            history=self.hist,
            timings={"assembly_s": self.t_asm, "solve_s": self.t_sol},
            linear_info=self.lin,
            columns=None,
            pressure=state.get("pn"),
            traction=state.get("t"),
            status=state.get("st"),
            slip=self.gp,
            increments=self.incs,
        )


def pair_friction_summary(op: ContactOperator, fr: FrictionOperator, res: FrictionResult) -> list[PairFriction]:
    """Per contact pair: tangential force (sum of w |t|, N), its resultant vector (N), the
    area fraction of the pressed points that stick, mu and eps_T."""
    out = []
    assert res.traction is not None and res.pressure is not None and res.status is not None
    tvec = res.traction[:, :1] * fr.t1 + res.traction[:, 1:] * fr.t2  # (nr, 3) Pa
    tmag = np.linalg.norm(res.traction, axis=1)
    for k, rows in enumerate(op.pairs):
        sel = op.row_pair == k
        w, pn, st = op.w[sel], res.pressure[sel], res.status[sel]
        on = pn > 0
        a_on = float(np.sum(w[on]))
        fn = float(np.sum(w * pn))
        ft = float(np.sum(w * tmag[sel]))
        ratio = tmag[sel][on] / (fr.mu[sel][on] * pn[on]) if np.any(on & (fr.mu[sel] > 0)) else np.zeros(0)
        out.append(
            PairFriction(
                mu=float(fr.mu[sel][0]) if sel.any() else None,
                tangential_penalty_Pa_per_m=float(fr.eps_t[sel][0]) if sel.any() else None,
                tangential_force_N=ft,
                tangential_resultant_N=(w[:, None] * tvec[sel]).sum(axis=0).tolist(),
                tangential_to_normal_ratio=ft / fn if fn > 0 else None,
                stick_fraction=float(np.sum(w[on & (st == STICK)])) / a_on if a_on > 0 else None,
                max_traction_to_coulomb_limit=float(ratio.max()) if ratio.size else None,
            )
        )
    return out
