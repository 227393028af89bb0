"""Symbolic model of the dragline front end and its equations of motion (sympy.physics.mechanics).

Coordinates (all measured in the house frame B: ``x`` outward along the boom, ``y`` up, ``z``
normal to the boom plane; the house swings about the vertical ``y`` axis through the origin):

====  ========  ==================================================================
 i    name      meaning
====  ========  ==================================================================
 0    q1        swing angle of the house about the vertical (rad), prescribed
 1    ld        drag rope length, fairlead B1 to the rope end (m), prescribed
 2    sh        free (hanging) hoist rope length, sheave tangent point D1 to E1 (m)
 3    thd       drag rope depression angle below the horizontal (rad)
 4    thh       hoist rope angle from the downward vertical, + outward (rad)
 5    phi       rigging angle: direction F1->E1 from the horizontal (rad)
====  ========  ==================================================================

Bodies: house B (off-axis centre of mass), boom C, boom-point sheave D (spins at the rope speed
ld_h/Rs, ld_h = sh - Rs*thh + const is the rope paid off the hoist drum), drag rope G and hoist
rope E (uniform slender rods whose length changes; each represented by two particles at the
2-point Gauss stations, which reproduce mass, centre and central moment of a rod exactly),
drag chain (a rod collinear with the drag rope), the rigging R (dump rope, spreader and hoist
chains: a rigid body E1-F1) and the bucket H1 (point mass fixed in R).

Constraint rows (the time-dependent reference r(t) is subtracted at run time):
  0 swing  q1 = q1p(t)            -> multiplier = swing torque (N m)
  1 drag   ld = ldp(t)            -> multiplier = -drag tension (N)
  2 hoist  sh - Rs*thh = lhp(t)   -> multiplier = -hoist tension (N)   (inactive when slack)
  3,4 loop E1 reached through the drag rope + rigging = E1 at the end of the hoist rope (m)
  5 bank   bucket base point on the bank line (m)                       (digging only)
  6 pitch  phi = phi_dig, the bucket base flat on the bank (rad)        (digging only)

The Kane equations are derived with all six coordinates independent (``M(q) u' = f(q,u,t)``);
the constraint forces enter as ``J^T lambda``: rope tensions are the generalized forces that
enforce the prescribed rope lengths.
"""

from __future__ import annotations

import sympy as sp
import sympy.physics.mechanics as me

__all__ = ["PARAMS", "COORDS", "build_model", "kane_equations", "lagrange_equations", "outputs"]

COORDS = ("q1", "ld", "sh", "thd", "thh", "phi")

#: numeric parameters, in the order of the parameter vector (see dynamics.params)
PARAMS = (
    "g",
    # house B (centre of mass position in B, inertia about its centre, Table 4.3)
    "mB",
    "xBs",
    "yBs",
    "B11",
    "B22",
    "B33",
    "B13",
    # boom C (centre, inclination q2, inertia in the boom frame, Table 4.2)
    "mC",
    "xCs",
    "yCs",
    "boom_ang",
    "C11",
    "C22",
    "C33",
    "C12",
    "C13",
    "C23",
    # sheave D (centre, radius, axial / diametral inertia, Table 4.4)
    "mD",
    "xD",
    "yD",
    "Rs",
    "Dax",
    "Ddi",
    # drag fairlead, drag rope mass (current), drag chain
    "xB1",
    "yB1",
    "mG",
    "lc",
    "mCh",
    # hoist rope mass (current)
    "mE",
    # rigging body: length E1F1, mass, axial and transverse inertia about its centre
    "LR",
    "mR",
    "IRa",
    "IRt",
    # bucket point in the rigging frame (from the rigging centre F*), bucket mass (current)
    "hx",
    "hy",
    "mH",
    # bucket base point in the rigging frame, bank line (point A, unit outward normal n)
    "px",
    "py",
    "xA",
    "yA",
    "nbx",
    "nby",
    # applied forces in the boom plane: on the bucket (cutting + soil pick-up), on the drag
    # rope (ground friction) at distance s3 from the fairlead
    "Fbx",
    "Fby",
    "Ffx",
    "Ffy",
    "s3",
)

_GAUSS = (sp.Rational(1, 2) - sp.sqrt(3) / 6, sp.Rational(1, 2) + sp.sqrt(3) / 6)


def build_model():
    """Frames, points, bodies and loads of the model (shared by the Kane and Lagrange paths)."""
    t = me.dynamicsymbols._t
    q = me.dynamicsymbols(" ".join(COORDS))
    q1, ld, sh, thd, thh, phi = q
    qd = [qi.diff(t) for qi in q]
    P = dict(zip(PARAMS, sp.symbols(" ".join(PARAMS), real=True)))
    p = P

    N = me.ReferenceFrame("N")
    B = N.orientnew("B", "Axis", (q1, N.y))
    sc = _Scene(N, B, p)
    # the order bodies and loads are added in is the order of the generated equations' terms
    _house_boom_sheave(sc, sh, thh)
    B1, g, F1 = _drag_rope_and_chain(sc, ld, thd)
    E1, H1, P_base = _rigging_and_bucket(sc, F1, phi)
    D1, E1h = _hoist_rope(sc, sh, thh)
    P3 = _ground_friction_point(sc, B1, g, qd[1])

    geo = [
        q1,
        ld,
        sh - p["Rs"] * thh,
        E1[0] - E1h[0],
        E1[1] - E1h[1],
        (P_base[0] - p["xA"]) * p["nbx"] + (P_base[1] - p["yA"]) * p["nby"],
        phi,
    ]
    points = {
        "H1": H1[1:],
        "E1": E1,
        "F1": F1,
        "P": P_base,
        "D1": D1,
        "P3v": (P3.vel(N).dot(B.x), P3.vel(N).dot(B.y)),
        "H1v": (H1[0].vel(N).dot(B.x), H1[0].vel(N).dot(B.y)),
    }
    return dict(t=t, q=q, qd=qd, P=P, N=N, B=B, parts=sc.parts, loads=sc.loads, geo=geo, points=points)


class _Scene:
    """The house frame ``B`` (swinging in ``N``), the fixed origin, and the bodies and loads so far."""

    def __init__(self, N, B, p):
        self.N, self.B, self.p = N, B, p
        self.O = me.Point("O")
        self.O.set_vel(N, 0)
        self.parts: list = []  # particles and rigid bodies, with potential energy set
        self.loads: list = []  # (point, force): gravity of each part, then the applied forces

    def at(self, name, x, y):
        """A point at (x, y) in the boom plane, moving with its coordinates."""
        pt = self.O.locatenew(name, x * self.B.x + y * self.B.y)
        pt.set_vel(self.N, pt.pos_from(self.O).dt(self.N))
        return pt

    def vec(self, x, y):
        return x * self.B.x + y * self.B.y

    def particle(self, name, point, mass):
        pa = me.Particle(name, point, mass)
        self._weigh(pa, point, mass)
        return pa

    def body(self, name, point, frame, mass, inertia):
        rb = me.RigidBody(name, point, frame, mass, (inertia, point))
        self._weigh(rb, point, mass)
        return rb

    def _weigh(self, part, point, mass) -> None:
        part.potential_energy = mass * self.p["g"] * point.pos_from(self.O).dot(self.B.y)
        self.parts.append(part)
        self.loads.append((point, -mass * self.p["g"] * self.B.y))


def _house_boom_sheave(sc: _Scene, sh, thh) -> None:
    """House and boom (fixed in the house), and the boom-point sheave spinning with the rope."""
    p, B = sc.p, sc.B
    Bs = sc.at("Bs", p["xBs"], p["yBs"])
    sc.body("house", Bs, B, p["mB"], me.inertia(B, p["B11"], p["B22"], p["B33"], 0, 0, p["B13"]))
    C = B.orientnew("C", "Axis", (p["boom_ang"], B.z))
    Cs = sc.at("Cs", p["xCs"], p["yCs"])
    sc.body("boom", Cs, C, p["mC"], me.inertia(C, p["C11"], p["C22"], p["C33"], p["C12"], p["C23"], p["C13"]))
    # sheave: spins about its axle (B.z) with the rope speed; rope paid out = sh - Rs*thh
    psi = (sh - p["Rs"] * thh) / p["Rs"]
    D = B.orientnew("D", "Axis", (psi, B.z))
    Ds = sc.at("Ds", p["xD"], p["yD"])
    sc.body("sheave", Ds, D, p["mD"], me.inertia(D, p["Ddi"], p["Ddi"], p["Dax"]))


def _drag_rope_and_chain(sc: _Scene, ld, thd):
    """Drag rope and chain (Gauss-station particles); returns fairlead B1, rope direction, hitch F1."""
    p = sc.p
    gx, gy = sp.cos(thd), -sp.sin(thd)
    B1 = (p["xB1"], p["yB1"])
    for k, xi in enumerate(_GAUSS):
        sc.particle(f"drag{k}", sc.at(f"G{k}", B1[0] + xi * ld * gx, B1[1] + xi * ld * gy), p["mG"] / 2)
        r = ld + xi * p["lc"]
        sc.particle(f"chain{k}", sc.at(f"K{k}", B1[0] + r * gx, B1[1] + r * gy), p["mCh"] / 2)
    F1 = (B1[0] + (ld + p["lc"]) * gx, B1[1] + (ld + p["lc"]) * gy)
    return B1, (gx, gy), F1


def _rigging_and_bucket(sc: _Scene, F1, phi):
    """Rigging body E1-F1 and the bucket with its applied force; returns E1, (H1 point, x, y), base P."""
    p, B = sc.p, sc.B
    F1x, F1y = F1
    R = B.orientnew("R", "Axis", (phi, B.z))
    f1 = (sp.cos(phi), sp.sin(phi))
    f2 = (-sp.sin(phi), sp.cos(phi))
    Fsx, Fsy = F1x + p["LR"] / 2 * f1[0], F1y + p["LR"] / 2 * f1[1]
    Fs = sc.at("Fs", Fsx, Fsy)
    sc.body("rigging", Fs, R, p["mR"], me.inertia(R, p["IRa"], p["IRt"], p["IRt"]))
    E1x, E1y = F1x + p["LR"] * f1[0], F1y + p["LR"] * f1[1]
    H1x = Fsx + p["hx"] * f1[0] + p["hy"] * f2[0]
    H1y = Fsy + p["hx"] * f1[1] + p["hy"] * f2[1]
    H1 = sc.at("H1", H1x, H1y)
    sc.particle("bucket", H1, p["mH"])
    sc.loads.append((H1, sc.vec(p["Fbx"], p["Fby"])))
    Px = H1x + p["px"] * f1[0] + p["py"] * f2[0]
    Py = H1y + p["px"] * f1[1] + p["py"] * f2[1]
    return (E1x, E1y), (H1, H1x, H1y), (Px, Py)


def _hoist_rope(sc: _Scene, sh, thh):
    """Hoist rope from the tangent point D1 on the sheave down to E1; returns D1 and its end E1."""
    p = sc.p
    nhx, nhy = sp.cos(thh), sp.sin(thh)
    ex, ey = sp.sin(thh), -sp.cos(thh)
    D1x, D1y = p["xD"] + p["Rs"] * nhx, p["yD"] + p["Rs"] * nhy
    for k, xi in enumerate(_GAUSS):
        sc.particle(f"hoist{k}", sc.at(f"E{k}", D1x + xi * sh * ex, D1y + xi * sh * ey), p["mE"] / 2)
    return (D1x, D1y), (D1x + sh * ex, D1y + sh * ey)


def _ground_friction_point(sc: _Scene, B1, g, ld_rate):
    """Ground friction on the drag rope: it acts on the rope material at distance s3 from B1,
    which slides along the rope at ld' and turns with it; returns that point P3."""
    p, N = sc.p, sc.N
    gx, gy = g
    P3 = sc.O.locatenew("P3", sc.vec(B1[0] + p["s3"] * gx, B1[1] + p["s3"] * gy))
    P3.set_vel(N, P3.pos_from(sc.O).dt(N) + ld_rate * sc.vec(gx, gy))
    sc.loads.append((P3, sc.vec(p["Ffx"], p["Ffy"])))
    return P3


def kane_equations(model):
    """Mass matrix and forcing from Kane's method with u_i = q_i'."""
    q, qd = model["q"], model["qd"]
    u = me.dynamicsymbols(" ".join(f"u_{c}" for c in COORDS))
    kd = [qdi - ui for qdi, ui in zip(qd, u)]
    bodies = [pa for pa in model["parts"]]
    km = me.KanesMethod(model["N"], q_ind=list(q), u_ind=list(u), kd_eqs=kd)
    km.kanes_equations(bodies, model["loads"])
    sub = dict(zip(u, qd))
    Mk = km.mass_matrix.xreplace(sub)
    fk = km.forcing.xreplace(sub)
    return Mk, fk


def lagrange_equations(model):
    """Mass matrix and forcing from Lagrange's equations (independent verification path)."""
    q = model["q"]
    Lag = me.Lagrangian(model["N"], *model["parts"])
    nonconservative = [ld for ld in model["loads"] if not _is_gravity(ld, model)]
    lm = me.LagrangesMethod(Lag, list(q), forcelist=nonconservative, frame=model["N"])
    lm.form_lagranges_equations()
    return lm.mass_matrix, lm.forcing


def _is_gravity(load, model):
    g = model["P"]["g"]
    vecc = load[1]
    return vecc.dot(model["B"].y).has(g)


def outputs(model):
    """Energies and their partial derivatives w.r.t. the time-varying masses (for the energy balance)."""
    N = model["N"]
    T = sum(pa.kinetic_energy(N) for pa in model["parts"])
    V = sum(pa.potential_energy for pa in model["parts"])
    p = model["P"]
    E = T + V
    dE = [sp.diff(E, p[k]) for k in ("mG", "mE", "mH")]
    return T, V, dE
