"""Integrate one duty cycle: index-1 constrained equations, Baumgarte stabilisation, projection.

At every instant the active constraint rows ``A`` (see :mod:`dynamics.derive`) are enforced at
acceleration level,

    [ M   -J_A^T ] [ q'' ]   [ f                                              ]
    [ J_A   0    ] [ lam ] = [ r'' - (J q')' q' - alpha (J q' - r') - beta (C - r) ]_A

(``C'' + alpha C' + beta C = 0``, Baumgarte 1972), so the multipliers ``lam`` are the generalized
constraint forces: swing torque, minus the drag and hoist rope tensions, the bank reaction.
With ``stabilisation = "projection"`` the state is also projected back onto ``C = r`` and
``J q' = r'`` after every output step (the residual reported is the one *before* projection).

Which constraints fix the one free angle of the planar loop, phase by phase:

* ``dig``: the bucket base slides flat on the bank (rows 5, 6) and the drag length is prescribed;
  the hoist rope is slack (paid out at 2.54 m/s faster than the bucket moves away, NOTES D8):
  its tension is zero and its length only a geometric chord, checked for slackness.
* ``hoist_swing``, ``dump``, ``return``: both rope lengths prescribed (rows 1, 2); the remaining
  angle (the rigging pitch) is free and follows the rigging's own dynamics.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg.lapack import dgesv as _dgesv

from . import codegen
from .params import IDX, Machine, machine_from_case
from .profiles import Profile, trapezoid_knots

__all__ = ["Run", "run_cycle", "PHASES", "ROWS"]

PHASES = ("dig", "hoist_swing", "dump", "return")
ROWS = {"dig": (0, 1, 3, 4, 5, 6), "hoist_swing": (0, 1, 2, 3, 4), "dump": (0, 2, 3, 4), "return": (0, 1, 2, 3, 4)}

LENGTH_ROWS = (1, 2, 3, 4, 5)  # rows measured in metres (for the residual)
_DEBUG = bool(os.environ.get("ROPEFEM_DYNAMICS_DEBUG"))


@dataclass
class Schedule:
    """Prescribed motions and phase boundaries of one cycle (possibly time-scaled)."""

    bounds: list[tuple[str, float, float]]
    swing: Profile
    drag: Profile
    hoist: Profile | None
    scale: float
    drag_return: Profile | None = None  # drag profile after the slack dump (built at its start)
    t_return: float = math.inf

    def phase_at(self, t: float) -> str:
        for name, a, b in self.bounds:
            if t < b:
                return name
        return self.bounds[-1][0]


@dataclass
class Run:
    """Raw result of :func:`run_cycle` (arrays sampled at ``t``)."""

    t: np.ndarray
    phase: np.ndarray
    q: np.ndarray
    u: np.ndarray
    lam: np.ndarray  # (n, 7) multipliers, 0 where a row is inactive
    data: dict = field(default_factory=dict)
    machine: Machine | None = None
    schedule: Schedule | None = None


class Model:
    """Numeric model: generated functions + one machine + solver options."""

    def __init__(self, case: dict, fns=None):
        self.case = case
        self.m = machine_from_case(case)
        self.f = fns if fns is not None else codegen.load_functions()
        s = case["solver"]
        self.alpha, self.beta = s["alpha"], s["beta"]
        self.cyc = case["cycle"]
        self.c_hitch = case["rigging"]["hitch_damping_Nms"]
        self._K: dict[int, np.ndarray] = {}
        self._bt, self._bn = self.m.bank_t.tolist(), self.m.bank_n.tolist()
        self.sched: Schedule | None = None

    # ---- loads ----------------------------------------------------------------------------
    def bucket_mass(self, t: float) -> tuple[float, float]:
        """(mass, mass rate) of bucket + payload, (3.72) capped at the rated mass."""
        m, sc, cyc = self.m, self.sched, self.cyc
        ts = t / sc.scale
        T1 = cyc["dig_s"]
        T2 = T1 + cyc["hoist_swing_s"]
        T3 = T2 + cyc["dump_s"]
        full = min(m.tare_kg + m.fill_rate * T1, m.rated_total_kg)
        if ts < T1:
            mm = m.tare_kg + m.fill_rate * ts
            return (mm, m.fill_rate / sc.scale) if mm < m.rated_total_kg else (m.rated_total_kg, 0.0)
        if ts < T2:
            return full, 0.0
        if ts < T3:
            rate = (full - m.tare_kg) / cyc["dump_s"]
            return full - rate * (ts - T2), -rate / sc.scale
        return m.tare_kg, 0.0

    def applied(self, q, u, p, G, mdot, phase) -> tuple[np.ndarray, np.ndarray]:
        """In-plane applied forces (N): on the bucket (cutting + soil pick-up) and on the drag rope."""
        Fb = np.zeros(2)
        Ff = np.zeros(2)
        if phase != "dig":
            return Fb, Ff
        vH = G[:, 0:2].T @ u
        Fb = -mdot * vH  # soil picked up from rest (momentum)
        F = self.m.cut_force_N
        if F > 0.0:
            # D2 fix: the resistance opposes the bucket's travel up the bank, inclined by ca
            ca = self.m.carry_angle
            Fb = Fb - F * (math.cos(ca) * self.m.bank_t + math.sin(ca) * self.m.bank_n)
        if self.m.friction["enabled"]:
            Ff = self._friction(q, u, p)
        return Fb, Ff

    def _friction(self, q, u, p) -> np.ndarray:
        """Rope-ground friction (3.75)-(3.78) on the part of the drag rope below the bank surface.

        The seed's depth (3.73), y = q7(0) sin q6(0) - q7 sin q6, is the rise of the rope end
        above its start, not a penetration; here y is the depth of the rope end (chain start)
        below the bank line, measured normal to it, and the submerged length is y / sin(delta)
        with delta the angle between rope and bank ((3.74) with q6 -> delta).  Each component
        opposes the velocity of the rope material (sign(v) smoothed over 1 cm/s).  Sets p['s3'].
        """
        fr, m = self.m.friction, self.m
        ld, thd = q[1], q[3]
        g_ = np.array([math.cos(thd), -math.sin(thd)])
        B1 = m.p[[IDX["xB1"], IDX["yB1"]]]
        A = m.p[[IDX["xA"], IDX["yA"]]]
        y = -float((B1 + ld * g_ - A) @ m.bank_n)
        sd = -float(g_ @ m.bank_n)  # sin of the rope-bank angle (rope going in)
        if y <= 0.0 or sd <= 1e-6:
            return np.zeros(2)
        lsub = min(y / sd, ld)
        p[IDX["s3"]] = ld - 0.5 * lsub
        # velocity of the rope material at s3: sliding ld' along g plus the turn of the rope
        v3 = u[1] * g_ + p[IDX["s3"]] * u[3] * np.array([-math.sin(thd), -math.cos(thd)])
        vh, vv = v3
        Ac = fr["d_r"] * lsub  # (3.74)
        grav, rho, dc = p[IDX["g"]], fr["soil_density_kg_m3"], fr["d_c"]
        sgh, sgv = math.tanh(vh / 0.01), math.tanh(vv / 0.01)
        Fdh = -sgh * fr["beta"] * Ac * vh * vh  # (3.75)
        Fdv = -sgv * fr["beta"] * Ac * vv * vv  # (3.76)
        Vol = lsub * math.pi * dc * dc / 4.0
        Fsv = -sgv * (y / dc) ** fr["exponent"] * fr["eta_v"] * grav * rho * Vol  # (3.77)
        Fsh = -sgh * y * y * fr["eta_h"] * grav * rho * dc  # (3.78)
        return np.array([Fdh + Fsh, Fdv + Fsv])

    # ---- prescribed motion ------------------------------------------------------------------
    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Prescribed values r(t), r'(t), r''(t) of the seven constraint rows."""
        sc = self.sched
        s0 = sc.swing(t)
        dp = sc.drag_return if (sc.drag_return is not None and t >= sc.t_return) else sc.drag
        s1 = dp(t)
        s2 = sc.hoist(t) if sc.hoist is not None else (0.0, 0.0, 0.0)
        z = (0.0, 0.0, 0.0)
        R = np.array([s0, s1, s2, z, z, z, (self.m.phi_dig, 0.0, 0.0)])
        return R[:, 0], R[:, 1], R[:, 2]

    # ---- equations ------------------------------------------------------------------------
    def evaluate(self, t, q, u, phase, t_ref=None):
        """Everything at one state: q'', multipliers (7,), applied forces, powers, residuals."""
        tr = t if t_ref is None else t_ref
        mH, mdot = self.bucket_mass(tr)
        p = self.m.with_masses(q[1], q[2], mH)
        ql, ul = list(map(float, q)), list(map(float, u))  # floats: ~4x faster than numpy scalars
        M, f0, G, C, J, Jdq, dE = self.f.terms(ql, ul, p.tolist())
        G = np.array(G).reshape(6, 4)
        Fb, Ff = self.applied(q, u, p, G, mdot, phase)
        if Ff[0] or Ff[1]:  # friction moved the application point s3: re-evaluate its partials
            M, f0, G, C, J, Jdq, dE = self.f.terms(ql, ul, p.tolist())
            G = np.array(G).reshape(6, 4)
        F = np.concatenate([Fb, Ff])
        fv = np.array(f0) + G @ F
        # viscous damping in the rigging hitches F1 (drag chain) and E1 (hoist rope): torques
        # -c w on the rigging and +c w on the rope, w = relative rotation rate (dissipative)
        c = self.c_hitch
        w1 = u[5] + u[3]  # rigging angle minus drag rope angle (-thd)
        w2 = u[5] - u[4]  # rigging angle minus hoist rope angle (thh - pi/2)
        Qd = np.array([0.0, 0.0, 0.0, -c * w1, c * w2, -c * (w1 + w2)])
        fv += Qd
        A = ROWS[phase]
        n = len(A)
        J = np.array(J).reshape(7, 6)
        r, rd, rdd = self.reference(tr)
        Ju = J @ u
        C = np.array(C)
        gam = (rdd - np.array(Jdq) - self.alpha * (Ju - rd) - self.beta * (C - r))[list(A)]
        K = self._K.get(n)
        if K is None:
            K = self._K[n] = np.zeros((6 + n, 6 + n))
        JA = J[list(A)]
        K[:6, :6] = np.reshape(M, (6, 6))
        K[:6, 6:] = -JA.T
        K[6:, :6] = JA
        sol = np.linalg.solve(K, np.concatenate([fv, gam]))
        lam = np.zeros(7)
        lam[list(A)] = sol[6:]
        v = G.T @ u  # in-plane velocities of H1 and P3
        P_act = float(lam @ Ju)  # only prescribed rows do work (others scleronomic)
        P_app = float(F @ v) + float(Qd @ u)
        lr = self.m.lam_rope
        P_m = dE[0] * lr * u[1] + dE[1] * lr * u[2] + dE[2] * mdot
        return dict(qdd=sol[:6], lam=lam, p=p, F=F, P=(P_act, P_app, P_m), C=C, r=r, Ju=Ju, rd=rd, A=A)

    def rhs(self, t, x, phase):
        """State derivative (q', u', energy-balance powers); a lean copy of :meth:`evaluate`."""
        if phase == "dig" and self.m.friction["enabled"]:
            e = self.evaluate(t, x[:6], x[6:12], phase)
            return np.concatenate([x[6:12], e["qdd"], e["P"]])
        return self._lean(t, x, phase, t)[0]

    def sample_terms(self, t, x, phase, t_ref):
        """Multipliers and the pieces stored per sample (lean path unless friction is on)."""
        if phase == "dig" and self.m.friction["enabled"]:
            e = self.evaluate(t, x[:6], x[6:12], phase, t_ref=t_ref)
            return e["lam"], e["p"], e["F"], e["C"], e["r"]
        return self._lean(t, x, phase, t_ref, full=True)[1]

    def _lean(self, t, x, phase, t_ref, full=False):
        # pure-Python assembly: for a 11x11 system the small numpy operations cost more than
        # the arithmetic, so only the final solve goes through numpy
        q, u = x[:6].tolist(), x[6:12].tolist()
        mH, mdot = self.bucket_mass(t_ref)
        pa = self.m.with_masses(q[1], q[2], mH)
        p = pa.tolist()
        t = t_ref
        M, f0, G, C, J, Jdq, dE = self.f.terms(q, u, p)
        b = list(f0)
        P_app = 0.0
        Fx = Fy = 0.0
        if phase == "dig":  # cutting resistance + soil pick-up on the bucket (see applied())
            vx = sum(G[4 * i] * u[i] for i in range(6))
            vy = sum(G[4 * i + 1] * u[i] for i in range(6))
            Fx, Fy = -mdot * vx, -mdot * vy
            if self.m.cut_force_N > 0.0:
                ca = self.m.carry_angle
                cx = math.cos(ca) * self._bt[0] + math.sin(ca) * self._bn[0]
                cy = math.cos(ca) * self._bt[1] + math.sin(ca) * self._bn[1]
                Fx -= self.m.cut_force_N * cx
                Fy -= self.m.cut_force_N * cy
            for i in range(6):
                b[i] += G[4 * i] * Fx + G[4 * i + 1] * Fy
            P_app = Fx * vx + Fy * vy
        c = self.c_hitch
        w1 = u[5] + u[3]
        w2 = u[5] - u[4]
        A = ROWS[phase]
        sc = self.sched
        s0 = sc.swing(t)
        s1 = (sc.drag_return if (sc.drag_return is not None and t >= sc.t_return) else sc.drag)(t)
        s2 = sc.hoist(t) if sc.hoist is not None else (0.0, 0.0, 0.0)
        ref = {0: s0, 1: s1, 2: s2, 6: (self.m.phi_dig, 0.0, 0.0)}
        K = [M[6 * i : 6 * i + 6] + [-J[6 * k + i] for k in A] for i in range(6)]
        b[3] -= c * w1
        b[4] += c * w2
        b[5] -= c * (w1 + w2)
        al, be = self.alpha, self.beta
        Jus = []
        for k in A:
            row = J[6 * k : 6 * k + 6]
            K.append(row + [0.0] * len(A))
            Ju = row[0] * u[0] + row[1] * u[1] + row[2] * u[2] + row[3] * u[3] + row[4] * u[4] + row[5] * u[5]
            Jus.append(Ju)
            rr, rrd, rrdd = ref.get(k, (0.0, 0.0, 0.0))
            b.append(rrdd - Jdq[k] - al * (Ju - rrd) - be * (C[k] - rr))
        _lu, _piv, sol, info = _dgesv(np.array(K), np.array(b))
        if info != 0:
            raise np.linalg.LinAlgError(f"singular constraint system at t = {t:.4f} s ({phase})")
        lr = self.m.lam_rope
        out = np.empty(15)
        out[:6] = u
        out[6:12] = sol[:6]
        out[12] = sum(l * j for l, j in zip(sol[6:].tolist(), Jus))
        out[13] = P_app - c * (w1 * w1 + w2 * w2)
        out[14] = dE[0] * lr * u[1] + dE[1] * lr * u[2] + dE[2] * mdot
        if not full:
            return out, None
        lam = np.zeros(7)
        lam[list(A)] = sol[6:]
        r = np.array([s0[0], s1[0], s2[0], 0.0, 0.0, 0.0, self.m.phi_dig])
        return out, (lam, pa, np.array([Fx, Fy, 0.0, 0.0]), np.array(C), r)

    def _CJ(self, t, q, u):
        p = self.m.with_masses(q[1], q[2], self.bucket_mass(t)[0])
        out = self.f.terms(list(map(float, q)), list(map(float, u)), p.tolist())
        return np.array(out[3]), np.array(out[4]).reshape(7, 6)

    def project(self, t, x, phase, iters: int = 4) -> np.ndarray:
        """Newton projection of q onto C = r and of u onto J u = r' (active rows)."""
        A = list(ROWS[phase])
        q, u = x[:6].copy(), x[6:12].copy()
        r, rd, _ = self.reference(t)
        for _ in range(iters):
            C, J = self._CJ(t, q, u)
            res = (C - r)[A]
            if np.max(np.abs(res)) < 1e-13:
                break
            q -= np.linalg.lstsq(J[A], res, rcond=None)[0]
        C, J = self._CJ(t, q, u)
        u -= np.linalg.lstsq(J[A], J[A] @ u - rd[A], rcond=None)[0]
        out = x.copy()
        out[:6], out[6:12] = q, u
        return out

    def residual(self, C, r, phase) -> float:
        """Largest violation of the active length constraints (m)."""
        rows = [i for i in ROWS[phase] if i in LENGTH_ROWS]
        return float(np.max(np.abs((C - r)[rows])))

    def consistent_velocity(self, t, q, phase) -> np.ndarray:
        A = list(ROWS[phase])
        _, J = self._CJ(t, q, np.zeros(6))
        _, rd, _ = self.reference(t)
        return np.linalg.lstsq(J[A], rd[A], rcond=None)[0]


def build_schedule(model: Model, scale: float = 1.0) -> Schedule:
    """Phase bounds and the swing/drag profiles (the hoist profile is fixed at the end of digging)."""
    cyc, m = model.cyc, model.m
    T1 = cyc["dig_s"]
    T2 = T1 + cyc["hoist_swing_s"]
    T3 = T2 + cyc["dump_s"]
    T4 = T3 + cyc["return_s"]
    bounds = [("dig", 0.0, T1), ("hoist_swing", T1, T2), ("dump", T2, T3), ("return", T3, T4)]
    dq = math.radians(cyc["swing_angle_deg"])
    ta, td = cyc["swing_accel_s"], cyc["swing_delay_s"]
    vc = dq / (T2 - T1 - td - ta)
    vr = -dq / (T4 - T3 - ta)
    swing = Profile(
        [0.0, T1 + td, T1 + td + ta, T2 - ta, T2, T3, T3 + ta, T4 - ta, T4],
        [0.0, 0.0, vc, vc, 0.0, 0.0, vr, vr, 0.0],
        0.0,
    )
    vd, ramp = cyc["drag_speed_dig_m_s"], cyc["ramp_s"]
    tk, vk = [0.0, T1], [-vd, -vd]
    a, b = trapezoid_knots(T1, T2, -vd, cyc["drag_out_hoist_m"], ramp)
    tk += a
    vk += b
    a, b = trapezoid_knots(T2, T3, 0.0, cyc["drag_out_dump_m"], ramp)
    tk += a
    vk += b
    drag = Profile(tk, vk, m.q0[1])  # dig, hoist_swing, then the (slack) pay-out while dumping
    sc = Schedule(
        bounds=[(n, a_ * scale, b_ * scale) for n, a_, b_ in bounds],
        swing=swing.scaled(scale),
        drag=drag.scaled(scale),
        hoist=None,
        scale=scale,
        t_return=T3 * scale,
    )
    return sc


def drag_return_profile(model: Model, T3: float, ld3: float, v3: float, scale: float) -> Profile:
    """Drag taut again after dumping: from its chord (length, rate) back to the initial length."""
    cyc = model.cyc
    T4 = T3 + cyc["return_s"]
    a, b = trapezoid_knots(T3, T4, v3, model.m.q0[1] - ld3, cyc["ramp_s"])
    return Profile([T3] + a, [v3] + b, ld3).scaled(scale)


def hoist_profile(model: Model, T1: float, lh1: float, v1: float, lh0: float, scale: float) -> Profile:
    cyc = model.cyc
    T2 = T1 + cyc["hoist_swing_s"]
    T3 = T2 + cyc["dump_s"]
    T4 = T3 + cyc["return_s"]
    ramp = cyc["ramp_s"]
    tk, vk = [T1], [v1]
    a, b = trapezoid_knots(T1, T2, v1, -cyc["hoist_in_m"], ramp)
    tk += a
    vk += b
    a, b = trapezoid_knots(T2, T3, 0.0, 0.0, ramp)
    tk += a
    vk += b
    pr = Profile(tk, vk, lh1)
    a, b = trapezoid_knots(T3, T4, 0.0, lh0 - cyc["return_clearance_m"] - pr(T3)[0], ramp)
    return pr.extend(a, b).scaled(scale)


def run_cycle(
    case: dict,
    progress: bool = True,
    scale: float = 1.0,
    t_end: float | None = None,
    fns=None,
    x0: np.ndarray | None = None,
    t0: float = 0.0,
    hoist: Profile | None = None,
) -> Run:
    """Integrate the cycle (or [t0, t_end] of it, ``scale`` times slower) and sample it.

    ``x0`` (q, u) and ``hoist`` allow starting after digging (used by the verification tests).
    """
    from ropefem.progress import progress as bar

    model = Model(case, fns)
    sched = build_schedule(model, scale)
    sched.hoist = hoist
    model.sched = sched
    s = case["solver"]
    T_all = sched.bounds[-1][2]
    t_end = T_all if t_end is None else min(t_end, T_all)
    dt = s["output_dt_s"] * scale
    p0 = model.m.with_masses(model.m.q0[1], model.m.q0[2], model.m.tare_kg)
    lh_geo0 = float(model.f.terms(model.m.q0, np.zeros(6), p0)[3][2])
    if x0 is None:
        q = model.m.q0.copy()
        x = np.concatenate([q, model.consistent_velocity(t0, q, sched.phase_at(t0)), np.zeros(3)])
    else:
        x = np.concatenate([np.asarray(x0, float)[:12], np.zeros(3)])
    n_out = int(math.floor((t_end - t0) / dt + 1e-9)) + 1
    times = t0 + dt * np.arange(n_out)
    if times[-1] < t_end - 1e-9 * scale:
        times = np.append(times, t_end)
    # restart points: phase changes, profile knots (accelerations jump), projection points
    proj = s["stabilisation"] == "projection"
    method, rtol, atol = s["method"], s["rtol"], s["atol"]
    rows: list = []
    # the energy-balance states (J) get an absolute tolerance of 1e-2 J
    atol_v = np.concatenate([np.full(12, atol), np.full(3, 1e-2)])
    h_last = None

    def sample(t, x, phase, left):
        q, u = x[:6], x[6:12]
        t_ref = np.nextafter(t, -np.inf) if left else t
        lam, p, F, C, r = model.sample_terms(t, x, phase, t_ref)
        rows.append((t, phase, q.copy(), u.copy(), lam, x[12:15].copy(), p, F, model.residual(C, r, phase), C, r))

    def breakpoints():
        k = set([b for _, a, b in sched.bounds] + list(sched.swing.t) + list(sched.drag.t))
        if sched.hoist is not None:
            k.update(sched.hoist.t)
        if sched.drag_return is not None:
            k.update(sched.drag_return.t)
        m_ = model.m
        if m_.fill_rate > 0:  # the payload reaches the rated mass: the pick-up force stops
            k.add((m_.rated_total_kg - m_.tare_kg) / m_.fill_rate * scale)
        if proj:
            k.update(np.arange(t0, t_end, s["projection_dt_s"] * scale)[1:])
            # transients after a constraint switch drift fastest: project every 0.05 s there
            for _, a, _b in sched.bounds[1:]:
                k.update(a + 0.05 * scale * np.arange(1, 20))
        return sorted(v for v in k if t0 + 1e-12 < v < t_end - 1e-12) + [t_end]

    pb = bar(total=len(times), desc="dynamics", unit="sample") if progress else None
    ta = t0
    i_out = 0
    while ta < t_end - 1e-12:
        tb = next(b for b in breakpoints() if b > ta + 1e-12)
        phase = sched.phase_at(0.5 * (ta + tb))
        if phase != "dig" and sched.hoist is None:
            # end of digging: the hoist rope becomes taut at its current chord and chord rate
            C, J = model._CJ(ta, x[:6], x[6:12])
            sched.hoist = hoist_profile(model, ta / scale, float(C[2]), float(J[2] @ x[6:12]) * scale, lh_geo0, scale)
            continue
        if phase == "return" and sched.drag_return is None:
            C, J = model._CJ(ta, x[:6], x[6:12])
            sched.drag_return = drag_return_profile(
                model, ta / scale, float(C[1]), float(J[1] @ x[6:12]) * scale, scale
            )
            continue
        while i_out < len(times) and times[i_out] <= ta + 1e-12:
            i_out += 1  # pragma: no branch - first sample taken below
        sel = [tt for tt in times[i_out:] if tt <= tb + 1e-12]
        if ta == t0:
            sample(t0, x, sched.phase_at(t0), False)
        sol = solve_ivp(
            model.rhs,
            (ta, tb),
            x,
            method=method,
            rtol=rtol,
            atol=atol_v,
            args=(phase,),
            dense_output=bool(sel),
            first_step=min(h_last, tb - ta) if h_last else None,
        )
        if _DEBUG:
            print(f"  [{ta:8.3f}, {tb:8.3f}] {phase:12s} nfev={sol.nfev}", flush=True)
        if len(sol.t) > 2:
            h_last = float(sol.t[-2] - sol.t[-3])
        if not sol.success:
            raise RuntimeError(f"dynamics: integration failed at t = {ta:.3f} s ({phase}): {sol.message}")
        for tt in sel:
            xs = sol.sol(tt) if tt < tb - 1e-12 else sol.y[:, -1]
            sample(tt, xs, phase, left=abs(tt - tb) < 1e-12)
        i_out += len(sel)
        if pb is not None and sel:
            pb.update(len(sel))
        x = sol.y[:, -1]
        if proj:
            x = model.project(tb, x, phase)
        ta = tb
    if pb is not None:
        pb.close()
    run = Run(
        t=np.array([r[0] for r in rows]),
        phase=np.array([r[1] for r in rows], dtype=object),
        q=np.array([r[2] for r in rows]),
        u=np.array([r[3] for r in rows]),
        lam=np.array([r[4] for r in rows]),
        machine=model.m,
        schedule=sched,
    )
    names = model.f.AUX_NAMES
    aux = [model.f.aux(r[2].tolist(), r[3].tolist(), r[6].tolist()) for r in rows]
    col = lambda k: np.array([a[names.index(k)] for a in aux])
    run.data = {
        "W": np.array([r[5] for r in rows]),
        "T": col("T")[:, 0],
        "V": col("V")[:, 0],
        "residual_m": np.array([r[8] for r in rows]),
        "H1": col("H1"),
        "E1": col("E1"),
        "F1": col("F1"),
        "P": col("P"),
        "D1": col("D1"),
        "m_bucket": np.array([r[6][IDX["mH"]] for r in rows]),
        "F_bucket": np.array([r[7][:2] for r in rows]),
        "F_friction": np.array([r[7][2:] for r in rows]),
        "lh_geo": np.array([r[9][2] for r in rows]),
        "ref": np.array([r[10] for r in rows]),
        "lh_geo0": lh_geo0,
    }
    run.model = model
    return run
