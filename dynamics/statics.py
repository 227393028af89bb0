"""Static equilibrium of the front end: an independent code path (plain numpy, no sympy, no Kane).

The geometry is written out again by hand, the potential energy is summed over the bodies'
centres (a uniform rope's weight acts at its midpoint), and generalized forces are finite
differences.  At rest the equations of motion reduce to

    grad V(q) - Q_applied(q) = J_A(q)^T lam ,       C_A(q) = r_A ,

so the rope tensions ``-lam`` follow from a least-squares solve; when a free angle remains
(hanging bucket) it is found from the condition that the residual force has no component
along the free motion (the null space of ``J_A``).
"""

from __future__ import annotations

import math

import numpy as np

from .params import IDX, Machine

__all__ = ["geometry", "potential", "constraints", "equilibrium_multipliers", "hanging_equilibrium"]


def _pv(p, k):
    return p[IDX[k]]


def geometry(q: np.ndarray, p: np.ndarray) -> dict[str, np.ndarray]:
    """Key points in the house plane (x outward, y up) for coordinates q."""
    _, ld, sh, thd, thh, phi = q
    B1 = np.array([_pv(p, "xB1"), _pv(p, "yB1")])
    g = np.array([math.cos(thd), -math.sin(thd)])
    rope_end = B1 + ld * g
    F1 = B1 + (ld + _pv(p, "lc")) * g
    f1 = np.array([math.cos(phi), math.sin(phi)])
    f2 = np.array([-math.sin(phi), math.cos(phi)])
    Fs = F1 + 0.5 * _pv(p, "LR") * f1
    E1 = F1 + _pv(p, "LR") * f1
    H1 = Fs + _pv(p, "hx") * f1 + _pv(p, "hy") * f2
    P = H1 + _pv(p, "px") * f1 + _pv(p, "py") * f2
    Dc = np.array([_pv(p, "xD"), _pv(p, "yD")])
    D1 = Dc + _pv(p, "Rs") * np.array([math.cos(thh), math.sin(thh)])
    E1h = D1 + sh * np.array([math.sin(thh), -math.cos(thh)])
    return dict(B1=B1, rope_end=rope_end, F1=F1, Fs=Fs, E1=E1, H1=H1, P=P, D1=D1, E1h=E1h)


def potential(q: np.ndarray, p: np.ndarray) -> float:
    """Gravitational potential energy (J) of the moving parts (house, boom, sheave do not move vertically)."""
    G = geometry(q, p)
    y = {k: v[1] for k, v in G.items()}
    grav = _pv(p, "g")
    V = _pv(p, "mG") * 0.5 * (G["B1"][1] + y["rope_end"])  # drag rope (uniform rod)
    V += _pv(p, "mCh") * 0.5 * (y["rope_end"] + y["F1"])  # drag chain
    V += _pv(p, "mR") * y["Fs"] + _pv(p, "mH") * y["H1"]  # rigging, bucket
    V += _pv(p, "mE") * 0.5 * (y["D1"] + y["E1h"])  # hoist rope
    return grav * V


def constraints(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The seven constraint rows of dynamics.derive, written independently."""
    G = geometry(q, p)
    n = np.array([_pv(p, "nbx"), _pv(p, "nby")])
    A = np.array([_pv(p, "xA"), _pv(p, "yA")])
    d = G["E1"] - G["E1h"]
    return np.array([q[0], q[1], q[2] - _pv(p, "Rs") * q[4], d[0], d[1], (G["P"] - A) @ n, q[5]])


def _fd(fun, q, h=1e-6):
    f0 = np.atleast_1d(fun(q))
    out = np.zeros((f0.size, q.size))
    for k in range(q.size):
        dq = np.zeros_like(q)
        dq[k] = h
        out[:, k] = (np.atleast_1d(fun(q + dq)) - np.atleast_1d(fun(q - dq))) / (2 * h)
    return out


def generalized_load(q: np.ndarray, p: np.ndarray, F_bucket: np.ndarray | None = None) -> np.ndarray:
    """grad V - Q_applied: the generalized force the constraints must balance at rest."""
    gV = _fd(lambda x: potential(x, p), q)[0]
    if F_bucket is not None:
        JH = _fd(lambda x: geometry(x, p)["H1"], q)
        gV = gV - JH.T @ F_bucket
    return gV


def equilibrium_multipliers(q, p, rows, F_bucket=None) -> tuple[np.ndarray, float]:
    """Multipliers (7,) of the active rows at rest, and the relative residual of the balance."""
    rows = list(rows)
    J = _fd(lambda x: constraints(x, p), q)[rows]
    b = generalized_load(q, p, F_bucket)
    lam_a, *_ = np.linalg.lstsq(J.T, b, rcond=None)
    lam = np.zeros(7)
    lam[rows] = lam_a
    res = np.linalg.norm(J.T @ lam_a - b) / max(np.linalg.norm(b), 1e-30)
    return lam, float(res)


def hanging_equilibrium(q_guess, p, r, rows=(0, 1, 2, 3, 4), tol=1e-11, iters=50):
    """Coordinates of static equilibrium with ``rows`` held at ``r`` (one free angle left)."""
    rows = list(rows)
    q = np.asarray(q_guess, float).copy()

    def F(x):
        C = constraints(x, p)[rows] - np.asarray(r)[rows]
        J = _fd(lambda y: constraints(y, p), x)[rows]
        _, _, Vt = np.linalg.svd(J)
        nvec = Vt[-1]
        nvec = nvec if nvec[5] >= 0 else -nvec
        return np.concatenate([C, [nvec @ generalized_load(x, p) / 1e6]])

    for _ in range(iters):
        f = F(q)
        if np.max(np.abs(f)) < tol:
            break
        Jf = _fd(F, q, h=1e-7)
        q = q - np.linalg.solve(Jf, f)
    return q


def machine_params(m: Machine, q: np.ndarray, m_bucket: float) -> np.ndarray:
    return m.with_masses(q[1], q[2], m_bucket)
