"""Numeric equations of one duty cycle: index-1 constrained equations, Baumgarte stabilisation, projection.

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

import numpy as np
from scipy.linalg.lapack import dgesv as _dgesv

from . import codegen
from .params import IDX, machine_from_case
from .schedule import Schedule

__all__ = ["Model", "PHASES", "ROWS", "LENGTH_ROWS"]

PHASES = ("dig", "hoist_swing", "dump", "return")
ROWS = {"dig": (0, 1, 3, 4, 5, 6), "hoist_swing": (0, 1, 2, 3, 4), "dump": (0, 2, 3, 4), "return": (0, 1, 2, 3, 4)}

LENGTH_ROWS = (1, 2, 3, 4, 5)  # rows measured in metres (for the residual)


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
