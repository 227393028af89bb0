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
    O = me.Point("O")
    O.set_vel(N, 0)

    def at(name, x, y):
        pt = O.locatenew(name, x * B.x + y * B.y)
        pt.set_vel(N, pt.pos_from(O).dt(N))
        return pt

    def vec(x, y):
        return x * B.x + y * B.y

    parts = []  # (name, object) with potential energy set
    loads = []

    def particle(name, point, mass):
        pa = me.Particle(name, point, mass)
        pa.potential_energy = mass * p["g"] * point.pos_from(O).dot(B.y)
        parts.append(pa)
        loads.append((point, -mass * p["g"] * B.y))
        return pa

    def body(name, point, frame, mass, inertia):
        rb = me.RigidBody(name, point, frame, mass, (inertia, point))
        rb.potential_energy = mass * p["g"] * point.pos_from(O).dot(B.y)
        parts.append(rb)
        loads.append((point, -mass * p["g"] * B.y))
        return rb

    # house
    Bs = at("Bs", p["xBs"], p["yBs"])
    body("house", Bs, B, p["mB"], me.inertia(B, p["B11"], p["B22"], p["B33"], 0, 0, p["B13"]))
    # boom (fixed in the house)
    C = B.orientnew("C", "Axis", (p["boom_ang"], B.z))
    Cs = at("Cs", p["xCs"], p["yCs"])
    body("boom", Cs, C, p["mC"], me.inertia(C, p["C11"], p["C22"], p["C33"], p["C12"], p["C23"], p["C13"]))
    # sheave: spins about its axle (B.z) with the rope speed; rope paid out = sh - Rs*thh
    psi = (sh - p["Rs"] * thh) / p["Rs"]
    D = B.orientnew("D", "Axis", (psi, B.z))
    Ds = at("Ds", p["xD"], p["yD"])
    body("sheave", Ds, D, p["mD"], me.inertia(D, p["Ddi"], p["Ddi"], p["Dax"]))

    # drag rope and chain
    gx, gy = sp.cos(thd), -sp.sin(thd)
    B1 = (p["xB1"], p["yB1"])
    for k, xi in enumerate(_GAUSS):
        particle(f"drag{k}", at(f"G{k}", B1[0] + xi * ld * gx, B1[1] + xi * ld * gy), p["mG"] / 2)
        r = ld + xi * p["lc"]
        particle(f"chain{k}", at(f"K{k}", B1[0] + r * gx, B1[1] + r * gy), p["mCh"] / 2)
    F1x, F1y = B1[0] + (ld + p["lc"]) * gx, B1[1] + (ld + p["lc"]) * gy

    # rigging body and bucket
    R = B.orientnew("R", "Axis", (phi, B.z))
    f1 = (sp.cos(phi), sp.sin(phi))
    f2 = (-sp.sin(phi), sp.cos(phi))
    Fsx, Fsy = F1x + p["LR"] / 2 * f1[0], F1y + p["LR"] / 2 * f1[1]
    Fs = at("Fs", Fsx, Fsy)
    body("rigging", Fs, R, p["mR"], me.inertia(R, p["IRa"], p["IRt"], p["IRt"]))
    E1x, E1y = F1x + p["LR"] * f1[0], F1y + p["LR"] * f1[1]
    H1x = Fsx + p["hx"] * f1[0] + p["hy"] * f2[0]
    H1y = Fsy + p["hx"] * f1[1] + p["hy"] * f2[1]
    H1 = at("H1", H1x, H1y)
    particle("bucket", H1, p["mH"])
    loads.append((H1, vec(p["Fbx"], p["Fby"])))
    Px = H1x + p["px"] * f1[0] + p["py"] * f2[0]
    Py = H1y + p["px"] * f1[1] + p["py"] * f2[1]

    # hoist rope: from the tangent point D1 on the sheave down to E1
    nhx, nhy = sp.cos(thh), sp.sin(thh)
    ex, ey = sp.sin(thh), -sp.cos(thh)
    D1x, D1y = p["xD"] + p["Rs"] * nhx, p["yD"] + p["Rs"] * nhy
    for k, xi in enumerate(_GAUSS):
        particle(f"hoist{k}", at(f"E{k}", D1x + xi * sh * ex, D1y + xi * sh * ey), p["mE"] / 2)
    E1hx, E1hy = D1x + sh * ex, D1y + sh * ey

    # ground friction on the drag rope: acts on the rope material at distance s3 from B1,
    # which slides along the rope at ld' and turns with it
    P3 = O.locatenew("P3", vec(B1[0] + p["s3"] * gx, B1[1] + p["s3"] * gy))
    P3.set_vel(N, P3.pos_from(O).dt(N) + qd[1] * vec(gx, gy))
    loads.append((P3, vec(p["Ffx"], p["Ffy"])))

    geo = [
        q1,
        ld,
        sh - p["Rs"] * thh,
        E1x - E1hx,
        E1y - E1hy,
        (Px - p["xA"]) * p["nbx"] + (Py - p["yA"]) * p["nby"],
        phi,
    ]
    points = {
        "H1": (H1x, H1y),
        "E1": (E1x, E1y),
        "F1": (F1x, F1y),
        "P": (Px, Py),
        "D1": (D1x, D1y),
        "P3v": (P3.vel(N).dot(B.x), P3.vel(N).dot(B.y)),
        "H1v": (H1.vel(N).dot(B.x), H1.vel(N).dot(B.y)),
    }
    return dict(t=t, q=q, qd=qd, P=P, N=N, B=B, parts=parts, loads=loads, geo=geo, points=points)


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
