"""Geometrically nonlinear elasticity: total-Lagrangian St Venant-Kirchhoff (SVK) solid on
scikit-fem vector P1/P2 bases (``MeshTet``, and the isoparametric P2 on a curved ``MeshTet2``).

Kinematics and material (reference configuration X, displacement u, all per quadrature point):

    F = I + grad_X u,   E = (F^T F - I) / 2   (Green-Lagrange strain)
    S = lam tr(E) I + 2 mu E                  (second Piola-Kirchhoff stress, Pa)
    P = F S                                   (first Piola-Kirchhoff stress, Pa)
    W = int lam/2 tr(E)^2 + mu E : E dV       (stored energy, J)

(the SVK material: Hooke's law between S and E, valid for large rotations and small strains;
e.g. J. Bonet & R. D. Wood, *Nonlinear Continuum Mechanics for Finite Element Analysis*, 2nd ed.,
Cambridge 2008, sec. 6.4.3). The internal force is f_int[v] = int P : grad_X v dV (N), and the
consistent tangent K_T = d f_int / d u (N/m) has the material and geometric (initial-stress)
parts

    K_T[(a,i),(b,k)] = int G_a,J A_iJkL G_b,L dV,   A_iJkL = dP_iJ/dF_kL
                     = delta_ik S_JL + lam F_iJ F_kL + mu (F_iL F_kJ + (F F^T)_ik delta_JL)

(G_a = grad_X phi_a). At u = 0 it is the linear stiffness of
:func:`ropefem.fem.assembly.elasticity_matrix`. K_T is symmetric (hyperelastic material, dead
loads), stored in the same 3x3-blocked CSR pattern (:class:`~ropefem.fem.pattern.ElasticityPattern`),
so the pattern is built once and reused for every Newton step.

Quadrature: exact for polynomial integrands on affine tets by default - P2: order 4 (11 points;
E is quadratic, P cubic, the integrands of f_int and K_T have degree 4), P1: 1 point (all
constant); curved P2: order 4, as the linear curved assembly. ``intorder=`` overrides it.

Two implementations: compiled (numba, ``_nl_kernels.py``; the pattern's ``fast`` path) and a
numpy fallback (chunked ``einsum`` with the full tangent tensor A, a numpy pattern, also on
curved tets). They agree to round-off (tested). :meth:`SVKElasticity.energy` and :meth:`SVKElasticity.green_strain`
are numpy only (checks and post-processing).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from skfem import MeshTet2

from . import _nl_kernels as _nk
from .assembly import _affine, _check_basis, _elem_arrays, _finish, _ref_grads, lame, node_coordinates
from .pattern import ElasticityPattern, _tind, scalar_dofs

__all__ = ["SVKElasticity", "internal_force", "tangent", "strain_energy", "green_strain", "default_intorder"]

#: elements per numpy chunk (~25 kB of temporaries per P2 element at 11 points)
NUMPY_CHUNK = 2048


def default_intorder(basis) -> int:
    """Quadrature order exact for the SVK integrands on affine tets: 4 for P2, 1 for P1."""
    return 4 if int(basis.elem.elem.maxdeg) == 2 else 1


class SVKElasticity:
    """SVK internal force, tangent and energy on one basis with per-element E (Pa) and nu.

    Holds what every Newton step reuses: the pattern, the Lame parameters in element order, the
    reference rule. ``min_det_F`` is the smallest det F at the quadrature points of the last
    ``internal_force``/``tangent`` call (<= 0: an element is inverted at that state).
    """

    def __init__(
        self,
        basis,
        E_elem,
        nu_elem,
        pattern: ElasticityPattern | None = None,
        *,
        intorder: int | None = None,
        chunk: int = 8192,
    ):
        _check_basis(basis, curved_ok=True)
        self.basis = basis
        self.curved = isinstance(basis.mesh, MeshTet2)  # quadratic geometry: isoparametric map
        self.tind = _tind(basis)
        ne = self.tind.shape[0]
        self._pattern: ElasticityPattern | None = None
        self._lame_o: tuple[np.ndarray, np.ndarray] | None = None
        if pattern is not None:
            self._set_pattern(pattern)
        self.chunk = int(chunk)
        self.lam, self.mu = lame(_elem_arrays(E_elem, ne, "E_elem"), _elem_arrays(nu_elem, ne, "nu_elem"))
        self.intorder = default_intorder(basis) if intorder is None else int(intorder)
        _, dphi, _, W = _ref_grads(basis.elem.elem, self.intorder)
        self.dphi, self.W = np.ascontiguousarray(dphi), np.ascontiguousarray(W)
        self.X = np.ascontiguousarray(node_coordinates(basis).T) if self.curved else None  # (ns, 3)
        self.T = scalar_dofs(basis).T  # (ne, nb), basis element order (numpy paths)
        self.min_det_F = float("nan")

    def _set_pattern(self, pat: ElasticityPattern) -> None:
        b, ne = self.basis, self.tind.shape[0]
        if pat.n_elements != ne or pat.n_scalar != b.N // 3 or not np.array_equal(pat.tind, self.tind):
            raise ValueError("pattern was built for another basis")
        self._pattern = pat

    @property
    def pattern(self) -> ElasticityPattern:
        """The sparsity pattern (built on first use when none was given: energy and strain need none)."""
        if self._pattern is None:
            self._set_pattern(ElasticityPattern.from_basis(self.basis))
        assert self._pattern is not None
        return self._pattern

    def _ordered_lame(self) -> tuple[np.ndarray, np.ndarray]:
        """lam, mu in the compiled pattern's (Morton) element order."""
        if self._lame_o is None:
            o = self.pattern.order
            self._lame_o = (np.ascontiguousarray(self.lam[o]), np.ascontiguousarray(self.mu[o]))
        return self._lame_o

    @property
    def ndof(self) -> int:
        return int(self.basis.N)

    def _u(self, u) -> np.ndarray:
        u = np.ascontiguousarray(u, dtype=np.float64)
        if u.shape != (self.ndof,):
            raise ValueError(f"u must have shape ({self.ndof},), got {u.shape}")
        if not np.all(np.isfinite(u)):
            raise ValueError("u has non-finite entries")
        return u

    # ------------------------------------------------------------------ public operators

    def internal_force(self, u) -> np.ndarray:
        """f_int(u) = int P : grad v dV (N), shape (ndof,)."""
        u = self._u(u)
        pat = self.pattern
        if pat.fast:
            args = (pat.p, pat.tv, pat.T, self.dphi, self.W, *self._ordered_lame(), u)
            f, self.min_det_F = _nk.force_data(*args, X=self.X, chunk=self.chunk)
            return f
        f = np.zeros(self.ndof)
        dmin = np.inf
        for sl in self._chunks():
            G, w, F, S, _ = self._kinematics(sl, u)
            fe = np.einsum("eq,eqij,eqjm,eqam->eai", w, F, S, G, optimize=True)
            self._add_vector(f, sl, fe)
            dmin = min(dmin, float(np.linalg.det(F).min()))
        self.min_det_F = dmin
        return f

    def tangent(self, u, fmt: str = "csr") -> tuple[np.ndarray, sp.spmatrix]:
        """(f_int(u), K_T(u)): internal force (N) and the consistent tangent (N/m), CSR (or
        ``fmt="bsr"``) in the pattern's layout."""
        u = self._u(u)
        pat = self.pattern
        if pat.fast:
            args = (pat.p, pat.tv, pat.T, self.dphi, self.W, *self._ordered_lame(), u, pat.indptr, pat.indices)
            f, data, self.min_det_F = _nk.tangent_data(*args, X=self.X, chunk=self.chunk)
            return f, _finish(pat, data, fmt)
        return self._numpy_tangent(u, fmt)

    def energy(self, u) -> float:
        """Stored energy W(u) = int lam/2 tr(E)^2 + mu E : E dV (J)."""
        u = self._u(u)
        total = 0.0
        for sl in self._chunks():
            _, w, _, _, E = self._kinematics(sl, u)
            trE = np.einsum("eqii->eq", E)
            psi = 0.5 * self.lam[sl, None] * trE**2 + self.mu[sl, None] * np.einsum("eqij,eqij->eq", E, E)
            total += float(np.sum(w * psi))
        return total

    def green_strain(self, u) -> np.ndarray:
        """Green-Lagrange strain (ne, nq, 3, 3) at the rule's points, basis element order."""
        u = self._u(u)
        return np.concatenate([self._kinematics(sl, u)[4] for sl in self._chunks()], axis=0)

    # ------------------------------------------------------------------ numpy path

    def _chunks(self):
        ne = self.tind.shape[0]
        for s in range(0, ne, NUMPY_CHUNK):
            yield slice(s, min(s + NUMPY_CHUNK, ne))

    def _geometry(self, sl: slice) -> tuple[np.ndarray, np.ndarray]:
        """Gradients G (C, nq, nb, 3) of the basis functions in X and weights w (C, nq) (m^3)."""
        if not self.curved:
            invJ, detJ = _affine(self.basis.mesh, self.tind[sl])
            return np.einsum("qak,ekj->eqaj", self.dphi, invJ), detJ[:, None] * self.W[None, :]
        assert self.X is not None
        Xe = self.X[self.T[sl]]  # (C, nb, 3)
        J = np.einsum("eai,qak->eqik", Xe, self.dphi)
        invJ = np.linalg.inv(J)
        return np.einsum("qak,eqkj->eqaj", self.dphi, invJ), np.abs(np.linalg.det(J)) * self.W[None, :]

    def _kinematics(self, sl: slice, u: np.ndarray):
        """G, w, F, S and E (C, nq, 3, 3) on the elements ``sl``."""
        G, w = self._geometry(sl)
        ue = u.reshape(-1, 3)[self.T[sl]]  # (C, nb, 3)
        H = np.einsum("eai,eqaj->eqij", ue, G)
        E = _green(H)
        S = 2.0 * self.mu[sl, None, None, None] * E
        S += (self.lam[sl, None] * np.einsum("eqii->eq", E))[..., None, None] * np.eye(3)
        return G, w, H + np.eye(3), S, E

    def _add_vector(self, f: np.ndarray, sl: slice, fe: np.ndarray) -> None:
        for i in range(3):
            f[i::3] += np.bincount(self.T[sl].ravel(), weights=fe[:, :, i].ravel(), minlength=self.ndof // 3)

    def _numpy_tangent(self, u: np.ndarray, fmt: str):
        pat = self.pattern
        assert pat.pos is not None
        nb = self.T.shape[1]
        f = np.zeros(self.ndof)
        comp = np.zeros((3, pat.nnzb, 3))  # comp[i, p, k]: component (i, k) of block p
        dmin = np.inf
        d = np.eye(3)
        for sl in self._chunks():
            G, w, F, S, _ = self._kinematics(sl, u)
            lam, mu = self.lam[sl, None, None, None, None, None], self.mu[sl, None, None, None, None, None]
            b = np.einsum("eqim,eqkm->eqik", F, F)
            # A_iJkL = delta_ik S_JL + lam F_iJ F_kL + mu F_iL F_kJ + mu b_ik delta_JL
            A = np.einsum("ik,eqJL->eqiJkL", d, S)
            A += lam * np.einsum("eqiJ,eqkL->eqiJkL", F, F)
            A += mu * np.einsum("eqiL,eqkJ->eqiJkL", F, F)
            A += mu * np.einsum("eqik,JL->eqiJkL", b, d)
            Gw = G * w[:, :, None, None]
            Ke = np.einsum("eqaJ,eqiJkL,eqbL->eabik", Gw, A, G, optimize=True)
            idx = pat.pos[sl].ravel()
            for i in range(3):
                for k in range(3):
                    comp[i, :, k] += np.bincount(idx, weights=Ke[..., i, k].reshape(-1), minlength=pat.nnzb)
            self._add_vector(f, sl, np.einsum("eq,eqij,eqjm,eqam->eai", w, F, S, G, optimize=True))
            dmin = min(dmin, float(np.linalg.det(F).min()))
            del A, Ke
        assert nb * nb == pat.pos.shape[1]
        self.min_det_F = dmin
        return f, pat.to_matrix(comp, fmt)


def _green(H: np.ndarray) -> np.ndarray:
    """E = (H + H^T + H^T H) / 2 for H = grad u (..., 3, 3): the same as (F^T F - I) / 2 without
    its cancellation at small strains."""
    Ht = np.swapaxes(H, -1, -2)
    return 0.5 * (H + Ht + np.einsum("...mi,...mj->...ij", H, H))


def internal_force(basis, u, E_elem, nu_elem, pattern: ElasticityPattern | None = None, *, intorder=None):
    """SVK internal force f_int(u) (N), shape (ndof,); see :class:`SVKElasticity`."""
    return SVKElasticity(basis, E_elem, nu_elem, pattern, intorder=intorder).internal_force(u)


def tangent(basis, u, E_elem, nu_elem, pattern: ElasticityPattern | None = None, *, intorder=None, fmt="csr"):
    """(f_int(u), K_T(u)): SVK internal force (N) and consistent tangent (N/m) in the
    ``elasticity_matrix`` CSR pattern (pass the same ``pattern=`` every Newton step)."""
    return SVKElasticity(basis, E_elem, nu_elem, pattern, intorder=intorder).tangent(u, fmt)


def strain_energy(basis, u, E_elem, nu_elem, *, intorder=None) -> float:
    """SVK stored energy (J) of the displacement u (m)."""
    return SVKElasticity(basis, E_elem, nu_elem, intorder=intorder).energy(u)


def green_strain(basis, u, *, intorder=None) -> np.ndarray:
    """Green-Lagrange strain (ne, nq, 3, 3) of u at the quadrature points of the SVK rule."""
    return SVKElasticity(basis, 1.0, 0.0, intorder=intorder).green_strain(u)
