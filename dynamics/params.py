"""Machine case -> numeric model: parameter vector, geometry, bank, initial pose.

All positions are in the house frame (x outward along the boom, y up, origin on the swing axis
at bench level).  Angles in rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .derive import PARAMS

__all__ = ["Machine", "machine_from_case", "IDX"]

IDX = {name: i for i, name in enumerate(PARAMS)}


def _rot(phi: float) -> tuple[np.ndarray, np.ndarray]:
    return np.array([math.cos(phi), math.sin(phi)]), np.array([-math.sin(phi), math.cos(phi)])


@dataclass
class Machine:
    """Numeric model of one machine case (everything the simulation needs, SI)."""

    p: np.ndarray  # parameter vector in derive.PARAMS order (variable masses at t=0)
    lam_rope: float  # rope mass per metre (kg/m)
    tare_kg: float
    fill_rate: float  # kg/s
    rated_total_kg: float
    bank_slope: float  # rad
    bank_t: np.ndarray  # unit tangent of the bank, toward the machine (up the face)
    bank_n: np.ndarray  # unit outward normal
    phi_dig: float  # rigging angle while the bucket sits on the bank
    q0: np.ndarray  # initial coordinates (bucket on the bank)
    cut_force_N: float  # |Fct| (3.70), 0 if disabled
    carry_angle: float
    friction: dict
    limits: dict
    info: dict = field(default_factory=dict)

    def with_masses(self, ld: float, sh: float, m_bucket: float) -> np.ndarray:
        p = self.p.copy()
        p[IDX["mG"]] = self.lam_rope * ld
        p[IDX["mE"]] = self.lam_rope * sh
        p[IDX["mH"]] = m_bucket
        return p


def cutting_force(case: dict) -> float:
    """Poderni's digging resistance (3.70), first printed form E(1+l0)kF/(k_nym l kp) (N).

    The other two printed forms ((3.84) and the appendix) multiply by l*kp instead of dividing;
    they have units N*m^2 and are 45.7x larger, so the dimensionally consistent form is used.
    """
    c, b = case["cutting"], case["bucket"]
    if not c["enabled"]:
        return 0.0
    return b["capacity_m3"] * (1.0 + c["lambda0"]) * c["kF_Pa"] / (c["k_nym"] * c["bucket_length_m"] * c["kp"])


def machine_from_case(case: dict) -> Machine:
    """The numeric model of a validated machine case: parameters at t = 0, bank, initial pose."""
    H, Bm, S, R, Bk, D = case["house"], case["boom"], case["sheave"], case["rigging"], case["bucket"], case["drag"]
    p = np.zeros(len(PARAMS))
    _put(p, g=case["gravity_m_s2"])
    house_com, B1 = _put_house(p, H)
    B2, C1, Dc = _put_boom_and_sheave(p, Bm, S, B1)
    _put(p, xB1=B1[0], yB1=B1[1], lc=D["chain_length_m"], mCh=D["chain_mass_kg"])
    phil = _put_rigging_and_bucket(p, R, Bk)
    # digging: bucket base flat on the bank; the bank rises toward the machine at slope beta
    beta = math.radians(case["bank"]["slope_deg"])
    phi_dig = phil - beta
    bank_t = np.array([-math.cos(beta), math.sin(beta)])
    bank_n = np.array([math.sin(beta), math.cos(beta)])
    q0, P0 = _digging_pose(p, D, R, S, B1, Dc, phi_dig)
    _put(p, xA=P0[0], yA=P0[1], nbx=bank_n[0], nby=bank_n[1])
    lam = case["ropes"]["mass_per_m_kg"]
    _put(p, mG=lam * D["initial_length_m"], mE=lam * q0[2], mH=Bk["tare_kg"])
    fr = dict(case["friction"])
    fr["d_r"] = fr["d_c"] = case["ropes"]["diameter_m"]
    info = {
        "fairlead_B1_m": list(B1),
        "boom_foot_B2_m": B2.tolist(),
        "boom_point_C1_m": C1.tolist(),
        "sheave_centre_m": Dc.tolist(),
        "house_com_m": list(house_com),
        "bank_point_m": P0.tolist(),
    }
    return Machine(
        p=p,
        lam_rope=lam,
        tare_kg=Bk["tare_kg"],
        fill_rate=Bk["fill_rate_kg_per_s"],
        rated_total_kg=Bk["rated_total_kg"],
        bank_slope=beta,
        bank_t=bank_t,
        bank_n=bank_n,
        phi_dig=phi_dig,
        q0=q0,
        cut_force_N=cutting_force(case),
        carry_angle=math.radians(case["cutting"]["carry_angle_deg"]),
        friction=fr,
        limits=dict(case["limits"]),
        info=info,
    )


def _put(p: np.ndarray, **values: float) -> None:
    """Set entries of the parameter vector by their names in ``derive.PARAMS``."""
    for name, value in values.items():
        p[IDX[name]] = value


def _put_house(p: np.ndarray, H: dict) -> tuple[tuple[float, float], tuple[float, float]]:
    """House mass and inertia; returns its centre B* and the fairlead B1."""
    # centre B* at L11 from the swing axis; fairlead B1 = B* + (L1, -L2)
    xBs = H["com_offset_m"]
    yB1 = H["fairlead_height_m"]
    xB1 = xBs + H["fairlead_forward_m"]
    yBs = yB1 + H["fairlead_below_com_m"]
    _put(p, mB=H["mass_kg"], xBs=xBs, yBs=yBs)
    _put(p, B11=H["I11_kgm2"], B22=H["I22_kgm2"], B33=H["I33_kgm2"], B13=H["I13_kgm2"])
    return (xBs, yBs), (xB1, yB1)


def _put_boom_and_sheave(p: np.ndarray, Bm: dict, S: dict, B1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Boom and boom-point sheave; returns the boom foot B2, the boom point C1 and the sheave centre D*."""
    # foot B2 = B1 + L0 b2; tip C1 = B2 + (L5+L6) c1; sheave centre D* = C1 - L7 c2
    xB1, yB1 = B1
    q2 = math.radians(Bm["angle_deg"])
    c1 = np.array([math.cos(q2), math.sin(q2)])
    c2 = np.array([-math.sin(q2), math.cos(q2)])
    B2 = np.array([xB1, yB1 + Bm["foot_above_fairlead_m"]])
    Cs = B2 + Bm["com_from_foot_m"] * c1
    C1 = B2 + Bm["length_m"] * c1
    Dc = C1 - Bm["point_to_sheave_m"] * c2
    _put(p, mC=Bm["mass_kg"], xCs=Cs[0], yCs=Cs[1], boom_ang=q2)
    _put(p, **{"C" + k: Bm[f"I{k}_kgm2"] for k in ("11", "22", "33", "12", "13", "23")})
    _put(p, mD=S["mass_kg"], xD=Dc[0], yD=Dc[1], Rs=S["radius_m"], Dax=S["I_axle_kgm2"], Ddi=S["I_diametral_kgm2"])
    return B2, C1, Dc


def _put_rigging_and_bucket(p: np.ndarray, R: dict, Bk: dict) -> float:
    """Rigging body E1F1 and the bucket points in its frame; returns the level angle (rad)."""
    # a slender body E1F1; bucket hangs hoist_chain_m below E1 at the level angle
    LR, mR = R["length_m"], R["mass_kg"]
    _put(p, LR=LR, mR=mR, IRt=mR * LR**2 / 12.0, IRa=mR * 0.5**2 / 2.0)
    phil = math.radians(R["level_angle_deg"])
    f1, f2 = _rot(phil)
    h = LR / 2 * f1 + np.array([0.0, -R["hoist_chain_m"]])  # F* -> H1 at the level pose
    pb = np.array([0.0, -Bk["base_height_m"]])  # H1 -> base point at the level pose
    _put(p, hx=h @ f1, hy=h @ f2, px=pb @ f1, py=pb @ f2)
    return phil


def _digging_pose(p: np.ndarray, D: dict, R: dict, S: dict, B1, Dc: np.ndarray, phi_dig: float):
    """Initial coordinates q0 (drag rope as the case sets it, bucket base flat on the bank) and
    the bank point P0 under the bucket base."""
    LR = R["length_m"]
    thd0 = math.radians(D["initial_angle_deg"])
    ld0 = D["initial_length_m"]
    g0 = np.array([math.cos(thd0), -math.sin(thd0)])
    F1 = np.array(B1) + (ld0 + D["chain_length_m"]) * g0
    f1d, f2d = _rot(phi_dig)
    Fs = F1 + LR / 2 * f1d
    H1 = Fs + p[IDX["hx"]] * f1d + p[IDX["hy"]] * f2d
    P0 = H1 + p[IDX["px"]] * f1d + p[IDX["py"]] * f2d
    # hoist rope from the sheave tangent point to E1 (E1 - D* = R(thh) (Rs, -sh))
    E1 = F1 + LR * f1d
    d = E1 - Dc
    Rs = S["radius_m"]
    sh0 = math.sqrt(max(d @ d - Rs**2, 1e-12))
    thh0 = math.atan2(d[1], d[0]) - math.atan2(-sh0, Rs)
    thh0 = (thh0 + math.pi) % (2 * math.pi) - math.pi
    return np.array([0.0, ld0, sh0, thd0, thh0, phi_dig]), P0
