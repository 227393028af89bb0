"""Compiled (numba) kernels of total-Lagrangian St Venant-Kirchhoff elasticity on P1/P2 tets:
internal force and consistent tangent, scattered into the 3x3-blocked CSR layout of
:class:`ropefem.fem.pattern.ElasticityPattern` (the linear kernels' layout, ``_kernels.py``).

Per quadrature point (reference configuration X; G_a = grad_X phi_a, w = weight x |det J|):

    F = I + sum_a u_a (x) G_a,   E = (F^T F - I) / 2,   S = lam tr(E) I + 2 mu E,   P = F S
    f_int[a, i] = sum_q w (P G_a)_i
    K[(a,i),(b,k)] = sum_q w [ lam g_a,i g_b,k + mu g_a,k g_b,i + mu b_ik (G_a . G_b) + delta_ik G_a . S G_b ]

with g_a = F G_a and b = F F^T: the material part G_aJ F_iM C_MJNL F_kN G_bL with the isotropic
C = lam I (x) I + 2 mu I_sym, written in these vectors (no 81-entry tensor per point), plus the
geometric (initial-stress) part delta_ik G_a S G_b. At F = I it is the linear kernel
``lam S_ik + mu S_ki + mu delta_ik tr S``. K is symmetric (hyperelastic, dead loads): the a <= b
blocks are computed and mirrored. Elements are processed in the pattern's (Morton) order; the
matrix scatter is the linear one (``_kernels._scatter_chunk``: rows split over threads,
bit-identical for any thread count); the force vector is summed serially in element order.

Units: coordinates m, u m, lam/mu Pa -> f N, K N/m.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._kernels import _grads_affine, _grads_iso, _scatter_chunk, njit, num_threads, prange, row_partition

__all__ = ["force_data", "tangent_data"]

_opts: dict[str, Any] = dict(cache=True, nogil=True)


@njit(inline="always")
def _svk_point(ue, G, q, la, mu, F, S, P):
    """F, second Piola-Kirchhoff S and first Piola-Kirchhoff P = F S at point q; returns det F.

    E = (H + H^T + H^T H) / 2 from H = grad u, not (F^T F - I) / 2: no cancellation at small strains."""
    nb = G.shape[1]
    for i in range(3):
        for j in range(3):
            s = 0.0
            for a in range(nb):
                s += ue[a, i] * G[q, a, j]
            F[i, j] = s  # H for now
    trE = 0.0
    for i in range(3):
        for j in range(i, 3):
            c = F[i, j] + F[j, i] + F[0, i] * F[0, j] + F[1, i] * F[1, j] + F[2, i] * F[2, j]  # 2 E_ij
            S[i, j] = mu * c
            S[j, i] = S[i, j]
            if i == j:
                trE += 0.5 * c
    for i in range(3):
        F[i, i] += 1.0
    for i in range(3):
        S[i, i] += la * trE
    for i in range(3):
        for j in range(3):
            P[i, j] = F[i, 0] * S[0, j] + F[i, 1] * S[1, j] + F[i, 2] * S[2, j]
    return (
        F[0, 0] * (F[1, 1] * F[2, 2] - F[1, 2] * F[2, 1])
        - F[0, 1] * (F[1, 0] * F[2, 2] - F[1, 2] * F[2, 0])
        + F[0, 2] * (F[1, 0] * F[2, 1] - F[1, 1] * F[2, 0])
    )


@njit(inline="always")
def _gather(u, T, e, ue):
    for a in range(T.shape[1]):
        r = 3 * T[e, a]
        ue[a, 0] = u[r]
        ue[a, 1] = u[r + 1]
        ue[a, 2] = u[r + 2]


@njit(parallel=True, **_opts)
def _force_chunk(p, tv, X, curved, T, e0, e1, dphi, W, lam, mu, u, fe, detmin):
    """Element internal forces fe[e - e0, a, i] (N) of elements e0..e1 and min det F per element."""
    nq, nb = dphi.shape[0], dphi.shape[1]
    for e in prange(e0, e1):
        le = e - e0
        G = np.empty((nq, nb, 3))
        w = np.empty(nq)
        if curved:
            _grads_iso(X, T, e, dphi, W, G, w)
        else:
            _grads_affine(p, tv, e, dphi, W, G, w)
        ue = np.empty((nb, 3))
        _gather(u, T, e, ue)
        F = np.empty((3, 3))
        S = np.empty((3, 3))
        P = np.empty((3, 3))
        for a in range(nb):
            for i in range(3):
                fe[le, a, i] = 0.0
        dmin = np.inf
        for q in range(nq):
            d = _svk_point(ue, G, q, lam[e], mu[e], F, S, P)
            dmin = min(dmin, d)
            wq = w[q]
            for a in range(nb):
                g0, g1, g2 = G[q, a, 0], G[q, a, 1], G[q, a, 2]
                for i in range(3):
                    fe[le, a, i] += wq * (P[i, 0] * g0 + P[i, 1] * g1 + P[i, 2] * g2)
        detmin[e] = dmin


@njit(parallel=True, **_opts)
def _tangent_chunk(p, tv, X, curved, T, e0, e1, dphi, W, lam, mu, u, fe, Ke, detmin):
    """Element internal forces fe and consistent tangents Ke[e - e0, a, b, i, k] (N/m) of
    elements e0..e1 (see the module docstring), both triangles of Ke from the a <= b pairs.

    Point data are stored [a, i, q] so that the pair sums run over contiguous q."""
    nq, nb = dphi.shape[0], dphi.shape[1]
    for e in prange(e0, e1):
        le = e - e0
        la, m_ = lam[e], mu[e]
        G = np.empty((nq, nb, 3))
        w = np.empty(nq)
        if curved:
            _grads_iso(X, T, e, dphi, W, G, w)
        else:
            _grads_affine(p, tv, e, dphi, W, G, w)
        ue = np.empty((nb, 3))
        _gather(u, T, e, ue)
        F = np.empty((3, 3))
        S = np.empty((3, 3))
        P = np.empty((3, 3))
        Gt = np.empty((nb, 3, nq))  # G_a
        g = np.empty((nb, 3, nq))  # F G_a
        gw = np.empty((nb, 3, nq))  # w F G_a
        sg = np.empty((nb, 3, nq))  # w S G_a
        bw = np.empty((6, nq))  # w mu b, b = F F^T: 00 11 22 01 02 12
        for a in range(nb):
            for i in range(3):
                fe[le, a, i] = 0.0
        dmin = np.inf
        for q in range(nq):
            d = _svk_point(ue, G, q, la, m_, F, S, P)
            dmin = min(dmin, d)
            wq = w[q]
            for a in range(nb):
                g0, g1, g2 = G[q, a, 0], G[q, a, 1], G[q, a, 2]
                for i in range(3):
                    fe[le, a, i] += wq * (P[i, 0] * g0 + P[i, 1] * g1 + P[i, 2] * g2)
                    Gt[a, i, q] = G[q, a, i]
                    fg = F[i, 0] * g0 + F[i, 1] * g1 + F[i, 2] * g2
                    g[a, i, q] = fg
                    gw[a, i, q] = wq * fg
                    sg[a, i, q] = wq * (S[i, 0] * g0 + S[i, 1] * g1 + S[i, 2] * g2)
            wm = wq * m_
            bw[0, q] = wm * (F[0, 0] * F[0, 0] + F[0, 1] * F[0, 1] + F[0, 2] * F[0, 2])
            bw[1, q] = wm * (F[1, 0] * F[1, 0] + F[1, 1] * F[1, 1] + F[1, 2] * F[1, 2])
            bw[2, q] = wm * (F[2, 0] * F[2, 0] + F[2, 1] * F[2, 1] + F[2, 2] * F[2, 2])
            bw[3, q] = wm * (F[0, 0] * F[1, 0] + F[0, 1] * F[1, 1] + F[0, 2] * F[1, 2])
            bw[4, q] = wm * (F[0, 0] * F[2, 0] + F[0, 1] * F[2, 1] + F[0, 2] * F[2, 2])
            bw[5, q] = wm * (F[1, 0] * F[2, 0] + F[1, 1] * F[2, 1] + F[1, 2] * F[2, 2])
        detmin[e] = dmin
        M = np.empty((3, 3))
        for a in range(nb):
            for b in range(a, nb):
                for i in range(3):
                    for k in range(3):
                        s = 0.0
                        for q in range(nq):
                            s += gw[a, i, q] * g[b, k, q]
                        M[i, k] = s
                geo = 0.0
                t0 = t1 = t2 = t3 = t4 = t5 = 0.0
                for q in range(nq):
                    geo += Gt[a, 0, q] * sg[b, 0, q] + Gt[a, 1, q] * sg[b, 1, q] + Gt[a, 2, q] * sg[b, 2, q]
                    gg = Gt[a, 0, q] * Gt[b, 0, q] + Gt[a, 1, q] * Gt[b, 1, q] + Gt[a, 2, q] * Gt[b, 2, q]
                    t0 += bw[0, q] * gg
                    t1 += bw[1, q] * gg
                    t2 += bw[2, q] * gg
                    t3 += bw[3, q] * gg
                    t4 += bw[4, q] * gg
                    t5 += bw[5, q] * gg
                for i in range(3):
                    for k in range(3):
                        v = la * M[i, k] + m_ * M[k, i]
                        Ke[le, a, b, i, k] = v
                Ke[le, a, b, 0, 0] += t0 + geo
                Ke[le, a, b, 1, 1] += t1 + geo
                Ke[le, a, b, 2, 2] += t2 + geo
                Ke[le, a, b, 0, 1] += t3
                Ke[le, a, b, 1, 0] += t3
                Ke[le, a, b, 0, 2] += t4
                Ke[le, a, b, 2, 0] += t4
                Ke[le, a, b, 1, 2] += t5
                Ke[le, a, b, 2, 1] += t5
                if b != a:
                    for i in range(3):
                        for k in range(3):
                            Ke[le, b, a, k, i] = Ke[le, a, b, i, k]


@njit(**_opts)
def _scatter_vector(T, e0, e1, fe, f):
    """f[3 T[e, a] + i] += fe[e - e0, a, i], serially in element order (deterministic)."""
    nb = T.shape[1]
    for e in range(e0, e1):
        le = e - e0
        for a in range(nb):
            r = 3 * T[e, a]
            f[r] += fe[le, a, 0]
            f[r + 1] += fe[le, a, 1]
            f[r + 2] += fe[le, a, 2]


def _geometry_args(X):
    return (np.zeros((1, 3)), False) if X is None else (np.ascontiguousarray(X, dtype=np.float64), True)


def force_data(p, tv, T, dphi, W, lam, mu, u, X=None, chunk: int = 8192) -> tuple[np.ndarray, float]:
    """Internal force vector (3 ns,) (N) and the smallest det F at the quadrature points.

    p (nv, 3) vertices (m), tv (ne, 4) element vertices, T (ne, nb) element nodes (int32), all in
    the pattern's element order; dphi (nq, nb, 3), W (nq) reference rule; lam/mu (ne) Pa in the
    same order; u (3 ns,) displacement (m); X (ns, 3) node coordinates of a curved mesh, or None."""
    num_threads()
    Xa, curved = _geometry_args(X)
    ne, nb = T.shape
    u = np.ascontiguousarray(u, dtype=np.float64)
    f = np.zeros(u.shape[0])
    detmin = np.empty(ne)
    fe = np.empty((min(chunk, ne), nb, 3))
    for e0 in range(0, ne, chunk):
        e1 = min(e0 + chunk, ne)
        _force_chunk(p, tv, Xa, curved, T, e0, e1, dphi, W, lam, mu, u, fe, detmin)
        _scatter_vector(T, e0, e1, fe, f)
    return f, float(detmin.min()) if ne else 1.0


def tangent_data(
    p, tv, T, dphi, W, lam, mu, u, indptr, indices, X=None, chunk: int = 8192
) -> tuple[np.ndarray, np.ndarray, float]:
    """Internal force (3 ns,), the CSR data array of the tangent in the pattern's layout
    (``_kernels.block_csr_layout`` of ``indptr``/``indices``) and the smallest det F."""
    nt = num_threads()
    starts = row_partition(indptr, nt)
    Xa, curved = _geometry_args(X)
    ne, nb = T.shape
    u = np.ascontiguousarray(u, dtype=np.float64)
    f = np.zeros(u.shape[0])
    data = np.zeros(9 * int(indptr[-1]))
    detmin = np.empty(ne)
    c = min(chunk, ne)
    fe = np.empty((c, nb, 3))
    Ke = np.empty((c, nb, nb, 3, 3))
    for e0 in range(0, ne, chunk):
        e1 = min(e0 + chunk, ne)
        _tangent_chunk(p, tv, Xa, curved, T, e0, e1, dphi, W, lam, mu, u, fe, Ke, detmin)
        _scatter_chunk(T, e0, e1, Ke, indptr, indices, starts, data)
        _scatter_vector(T, e0, e1, fe, f)
    return f, data, float(detmin.min()) if ne else 1.0
