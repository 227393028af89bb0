"""``assess``: load history + FE results at load levels -> per-wire fatigue report.

Pure computation on arrays; the FE enters only through ``solutions`` (tension N ->
FieldSolution.results).  Output: :class:`FatigueReport` (fatigue.json + PNG plots).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from geometry.spec import strand_wire_diameters
from ropefem.flags import flag_text
from ropefem.io import atomic_path, write_json
from ropefem.progress import progress as _bar
from ropefem.schema import CaseError

from . import feyrer as fey
from .counting import Cycles, count_cycles
from .paris import effective_ranges, equivalent_range_sum, paris_blocks
from .sif import A_OVER_D_MAX, critical_depth, get_crack_solution, stress_intensity
from .similitude import similitude
from .sn import get_sn_curve, get_tn_curve, miner_damage, safety_factor
from .transfer import StressTransfer, model_tension_history

__all__ = ["assess", "FatigueReport", "wire_assessment"]

SCHEMA_VERSION = 1


def _num(x: Any) -> float | None:
    """JSON-safe float: None for inf/nan."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _life_status(life: float) -> str:
    return "finite" if math.isfinite(life) else "infinite: every cycle below the endurance limit"


def wire_assessment(stress_Pa: np.ndarray, d_m: float, case: dict[str, Any], blocks_target: float) -> dict[str, Any]:
    """Fatigue of one wire from its stress history over one duty cycle (pure; no yield logic)."""
    fat, mat = case["fatigue"], case["material"]
    uts = mat["tensile_strength_Pa"]
    curve = get_sn_curve(fat["sn_curve"], uts)
    k = case["duty_cycle"]["cycles_in_history"]
    cyc = count_cycles(stress_Pa, fat["residue"])
    cyc = Cycles(cyc.range, cyc.mean, cyc.count / k)  # counts per duty cycle
    args = (cyc.amplitude, cyc.mean, cyc.count, uts)
    D = miner_damage(curve, *args, mean_stress=fat["mean_stress"], knockdown=fat["knockdown_factor"])
    life = 1.0 / D if D > 0 else math.inf
    sf = safety_factor(
        curve, *args, target_blocks=blocks_target, mean_stress=fat["mean_stress"], knockdown=fat["knockdown_factor"]
    )
    # fracture mechanics at the hot spot
    sol = get_crack_solution(fat["crack_solution"])
    bf, a0, kic = fat["bending_fraction"], fat["initial_crack_depth_m"], fat["fracture_toughness_Pa_sqrt_m"]
    s_max = float(np.max(stress_Pa))
    K0 = float(stress_intensity(sol, a0, d_m, s_max, bf))
    ds = effective_ranges(cyc.max, cyc.min)
    dK0 = float(stress_intensity(sol, a0, d_m, float(np.max(ds)) if ds.size else 0.0, bf))
    a_c, valid = critical_depth(sol, d_m, s_max, kic, bf)
    S_m = equivalent_range_sum(ds, cyc.count, fat["paris_m"])
    blocks = paris_blocks(lambda a: sol.Y(a / d_m, bf), a0, a_c, S_m, fat["paris_C"], fat["paris_m"])
    k = int(np.argmax(cyc.range)) if cyc.range.size else -1
    return {
        "cycles_counted": cyc.total,
        "largest_cycle": None if k < 0 else {"range_Pa": float(cyc.range[k]), "mean_Pa": float(cyc.mean[k])},
        "miner_damage_per_duty_cycle": D,
        "life_duty_cycles": life,
        "life_status": _life_status(life),
        "safety_factor": sf,
        "K_I_at_a0_Pa_sqrt_m": K0,
        "delta_K_at_a0_Pa_sqrt_m": dK0,
        "critical_crack_depth_m": a_c,
        "critical_depth_within_fit": valid,
        "paris_life_duty_cycles": blocks if a_c > a0 else 0.0,
        "_cycles": cyc,
    }


_WIRE_KEYS = (
    "cycles_counted",
    "largest_cycle",
    "miner_damage_per_duty_cycle",
    "life_duty_cycles",
    "life_status",
    "safety_factor",
    "K_I_at_a0_Pa_sqrt_m",
    "delta_K_at_a0_Pa_sqrt_m",
    "critical_crack_depth_m",
    "critical_depth_within_fit",
    "paris_life_duty_cycles",
)


def _mean_alt(prefix: str, s: np.ndarray | None) -> dict[str, float | None]:
    """Mean and alternating part of one duty cycle's hot-spot stress envelope, (max +- min) / 2 (Pa).

    The per-cycle split that enters S-N and Paris is the rainflow count (``largest_cycle``); this
    is the duty-cycle summary, for both stress measures."""
    if s is None or not np.isfinite(s).all():
        return {f"{prefix}_mean_Pa": None, f"{prefix}_alternating_Pa": None}
    hi, lo = float(np.max(s)), float(np.min(s))
    return {f"{prefix}_mean_Pa": 0.5 * (hi + lo), f"{prefix}_alternating_Pa": 0.5 * (hi - lo)}


class FatigueReport:
    """fatigue.json content plus what the plots need."""

    def __init__(self, data: dict[str, Any], plot: dict[str, Any]):
        self.data = data
        self._plot = plot

    def write(self, out_dir: str | Path) -> None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_json(out / "fatigue.json", self.data)
        _plots(self.data, self._plot, out)


def _history_cycle_time(case: dict[str, Any], history: Any) -> float:
    ct = case["duty_cycle"]["cycle_time_s"]
    return float(ct) if ct is not None else float(history.duration_s) / case["duty_cycle"]["cycles_in_history"]


def assess(
    case: dict[str, Any], history: Any, solutions: Mapping[float, Mapping[str, Any]], progress: bool = True
) -> FatigueReport:
    """Fatigue assessment of every wire from the load history and FE results at load levels.

    ``solutions`` maps model-strand tension (N) -> FieldSolution.results at that tension.
    Raises CaseError (one line) if the scaled load breaks or nominally yields the strand, or
    if the levels do not span the history.  See docs/fatigue.md.
    """
    fat, mat, rope_case = case["fatigue"], case["material"], case["rope"]
    rope = case["duty_cycle"]["rope"]
    sim = similitude(case)
    T = model_tension_history(case, history)  # stops on break / nominal yield
    bad = [float(k) for k, sol in solutions.items() if sol.get("converged", True) is False]
    if bad:
        raise ValueError(
            f"FE did not converge at model tension(s) {bad} N: no fatigue assessment from unconverged stresses"
        )
    transfer = StressTransfer.from_solutions(solutions)
    if T.max() > transfer.tensions_N[-1] * (1 + 1e-6):
        raise CaseError(
            "solutions",
            f"top level {transfer.tensions_N[-1]:.6g} N",
            f">= peak model tension {T.max():.6g} N",
            "FE levels do not span the history:",
        )
    d = strand_wire_diameters(case["strand"])
    nw = len(transfer.wires)
    if d.size != nw:
        raise CaseError(
            "solutions", f"{nw} wires", f"{d.size} wires as in [strand]", "FE results do not match the case:"
        )
    area_w = np.pi / 4 * d**2

    # max principal is required only when it is the fatigue stress; von Mises (yield check) always
    sp = (
        transfer("max_principal_Pa", T)
        if (fat["stress_measure"] == "max_principal" or transfer.finite_wires("max_principal_Pa").any())
        else None
    )
    vm = transfer("max_von_mises_Pa", T)
    nominal = transfer("axial_force_N", T) / area_w
    stress = sp if fat["stress_measure"] == "max_principal" else nominal
    assert stress is not None  # max principal is transferred whenever it is the fatigue stress
    cycle_time = _history_cycle_time(case, history)
    target = fat["target_cycles"]
    fy = mat["yield_strength_Pa"]
    curve = get_sn_curve(fat["sn_curve"], mat["tensile_strength_Pa"])

    top = [
        w
        for w in solutions[max(solutions, key=float)]["wires"]  # hot-spot locations, top level
        if not str(w.get("name", "wire")).startswith("sheave")
    ]
    wires_out: list[dict[str, Any]] = []
    plot_cycles: list[Cycles | None] = []
    flags: list[str] = [
        f"FE at {k} N: {flag_text(f)}"
        for k, sol in sorted(solutions.items(), key=lambda kv: float(kv[0]))
        for f in sol.get("flags", [])
    ]
    for w in _bar(range(nw), desc="fatigue: wires", unit="wire") if progress else range(nw):
        info = transfer.wires[w]
        wflags = []
        vm_missing = transfer.levels_missing("max_von_mises_Pa", w)
        vm_max = float(np.nanmax(vm[:, w])) if np.isfinite(vm[:, w]).any() else math.nan
        if vm_missing:  # the FE withholds von Mises above yield: treat as above yield
            above = True
            wflags.append(
                f"FE reports the hot-spot von Mises above yield at {vm_missing} N (value withheld): "
                "life, safety factor and fracture results not reported"
            )
        elif fat["stress_measure"] == "max_principal":
            above = vm_max > fy
        else:
            above = bool(np.nanmax(nominal[:, w]) > fy)
        if above and not vm_missing:
            wflags.append(
                f"linear-elastic hot-spot von Mises {vm_max:.4g} Pa above yield {fy:.4g} Pa: "
                "life, safety factor and fracture results not reported"
            )
        missing_stress = not np.all(np.isfinite(stress[:, w]))
        if missing_stress and not above:
            wflags.append(f"FE gives no {fat['stress_measure']} stress for this wire: not assessed")
        res: dict[str, Any]
        if above or missing_stress:
            res = {k: None for k in _WIRE_KEYS}
            res["life_status"] = "not reported: elastic stress above yield" if above else "not reported: no FE stress"
            plot_cycles.append(None)
        else:
            res = wire_assessment(stress[:, w], float(d[w]), case, target)
            plot_cycles.append(res.pop("_cycles"))
        if np.all(np.isfinite(nominal[:, w])):
            nom = wire_assessment(nominal[:, w], float(d[w]), case, target)
            nom.pop("_cycles")
        else:
            nom = {k: None for k in _WIRE_KEYS}
            nom["life_status"] = "not reported: no FE axial force"
        if not above and vm_max > fy:
            wflags.append(
                f"hot-spot von Mises {vm_max:.4g} Pa above yield (local plasticity); the life above is "
                "from the nominal wire stress"
            )
        if res.get("critical_depth_within_fit") is False and not above:
            wflags.append(f"K_IC not reached up to a/d = {A_OVER_D_MAX}: critical depth capped there")
        life = res["life_duty_cycles"]
        entry = {
            "id": info["id"],
            "name": info["name"],
            "layer": info["layer"],
            "diameter_m": float(d[w]),
            "hot_spot": {
                "max_principal_max_Pa": None if sp is None else _num(np.max(sp[:, w])),
                "max_principal_min_Pa": None if sp is None else _num(np.min(sp[:, w])),
                **_mean_alt("max_principal", None if sp is None else sp[:, w]),
                **_mean_alt("von_mises", vm[:, w]),
                "location_m_at_top_level": top[w].get("location_m"),
                "von_mises_max_Pa": _num(vm_max),
                "nominal_axial_max_Pa": _num(np.max(nominal[:, w])),
                "nominal_axial_min_Pa": _num(np.min(nominal[:, w])),
            },
            **{k: (_num(v) if isinstance(v, float) else v) for k, v in res.items()},
            "life_hours": _num(life * cycle_time / 3600.0) if life is not None else None,
            "life_status": res["life_status"],
            "nominal_stress_basis": {
                k: _num(nom[k]) for k in ("miner_damage_per_duty_cycle", "life_duty_cycles", "safety_factor")
            },
            "flags": wflags,
        }
        entry["nominal_stress_basis"]["life_status"] = nom["life_status"]
        wires_out.append(entry)
        flags += [f"{info['name']}: {f}" for f in wflags]

    layers_out = []
    for layer in sorted({w["layer"] for w in wires_out}):
        ws = [w for w in wires_out if w["layer"] == layer]
        rep = [w for w in ws if not w["life_status"].startswith("not reported")]
        lives = [(w["life_duty_cycles"] if w["life_duty_cycles"] is not None else math.inf) for w in rep]
        sfs = [(w["safety_factor"] if w["safety_factor"] is not None else math.inf) for w in rep]
        gov = rep[int(np.argmin(lives))] if rep else None
        layers_out.append(
            {
                "layer": layer,
                "wires": [w["id"] for w in ws],
                "wires_not_reported": [w["id"] for w in ws if w not in rep],
                "min_life_duty_cycles": _num(min(lives)) if rep else None,
                "min_safety_factor": _num(min(sfs)) if rep else None,
                "max_miner_damage_per_duty_cycle": _num(max(w["miner_damage_per_duty_cycle"] for w in rep))
                if rep
                else None,
                "governing_wire": gov["name"] if gov else None,
            }
        )

    reported = [w for w in wires_out if not w["life_status"].startswith("not reported")]
    gov_life = (
        min(((w["life_duty_cycles"] if w["life_duty_cycles"] is not None else math.inf), w["name"]) for w in reported)
        if reported
        else (None, None)
    )
    governing = None
    if reported:
        gw = next(w for w in reported if w["name"] == gov_life[1])
        governing = {
            "wire": gw["name"],
            "layer": gw["layer"],
            "life_duty_cycles": gw["life_duty_cycles"],
            "life_hours": gw["life_hours"],
            "min_safety_factor": _num(
                min((w["safety_factor"] if w["safety_factor"] is not None else math.inf) for w in reported)
            ),
            "wires_not_reported": len(wires_out) - len(reported),
        }
    else:
        flags.append("no wire life reported (elastic hot-spot stress above yield or no FE stress in every wire)")

    # rope-level T-N cross-check on the machine rope tension
    t_rope = np.clip(np.asarray(history.tension(rope), dtype=float), 0.0, None)
    tn = get_tn_curve(fat["tn_curve"])
    rc = count_cycles(t_rope, fat["residue"])
    rc = Cycles(rc.range, rc.mean, rc.count / case["duty_cycle"]["cycles_in_history"])
    if tn.basis == "mbf":
        R = rc.range / sim.rope_mbf_N
        ts = np.asarray(history.t_s, dtype=float)
        Lm = float(np.trapezoid(t_rope, ts) / (ts[-1] - ts[0])) / sim.rope_mbf_N
    else:
        R = rc.range / sim.rope_area_m2 / 1e6
        Lm = 0.0
    with np.errstate(divide="ignore"):
        D_tn = float(np.sum(rc.count / tn.life(R, Lm)))
    rope_level = {
        "curve": tn.as_dict(),
        "mean_load_ratio": Lm,
        "cycles_counted": rc.total,
        "miner_damage_per_duty_cycle": D_tn,
        "life_duty_cycles": _num(1 / D_tn if D_tn > 0 else math.inf),
        "note": "cross-check only: offshore mooring curves (straight rope, tension-tension, no sheave bending)",
    }

    life_for_field = (
        governing["life_duty_cycles"]
        if governing and governing["life_duty_cycles"] is not None
        else (math.inf if governing else None)
    )
    data = {
        "schema_version": SCHEMA_VERSION,
        "case": case.get("name", ""),
        "rope": rope,
        "similitude": {
            **sim.as_dict(),
            "peak_rope_tension_N": float(t_rope.max()),
            "peak_model_tension_N": float(T.max()),
            "peak_nominal_stress_Pa": float(sim.nominal_stress(T.max())),
            "rope_construction": rope_case["construction"],
            "rope_diameter_m": rope_case["diameter_m"],
            "rope_source": rope_case["source"],
        },
        "load_levels_N": [float(x) for x in transfer.tensions_N],
        "transfer": {
            "method": "PCHIP per wire in model tension (Fritsch & Carlson 1980)",
            "zero_tension_anchored_at_zero_stress": transfer.anchored_zero,
        },
        "cycle_time_s": cycle_time,
        "duty_cycles_per_hour": 3600.0 / cycle_time,
        "target_duty_cycles": target,
        "method": {
            "stress_measure": fat["stress_measure"],
            "residue": fat["residue"],
            "mean_stress_correction": fat["mean_stress"],
            "knockdown_factor": fat["knockdown_factor"],
            "sn_curve": curve.as_dict(),
            "crack_solution": get_crack_solution(fat["crack_solution"]).as_dict(),
            "bending_fraction": fat["bending_fraction"],
            "initial_crack_depth_m": fat["initial_crack_depth_m"],
            "fracture_toughness_Pa_sqrt_m": fat["fracture_toughness_Pa_sqrt_m"],
            "paris_C_m_per_cycle_MPa_sqrt_m": fat["paris_C"],
            "paris_m": fat["paris_m"],
            "safety_factor_definition": "factor on every cycle's alternating stress (means fixed) that makes "
            "the Miner life equal the target; bisection",
        },
        "wires": wires_out,
        "layers": layers_out,
        "governing": governing,
        "rope_level": rope_level,
        "feyrer": fey.feyrer_life(fat["feyrer"], rope_case, np.array([t_rope.max()])),
        "field_lives": fey.field_comparison(rope, life_for_field, cycle_time, fat["operating_hours_per_week"]),
        "flags": flags,
        "assumptions": ASSUMPTIONS
        + [
            f"knock-down factor K_f = {fat['knockdown_factor']:g} on fatigue strength",
            f"initial flaw a0 = {fat['initial_crack_depth_m']:g} m",
            f"operating {fat['operating_hours_per_week']:g} h per week for week-based field lives",
        ],
        "sources": SOURCES,
    }
    paris = [w["paris_life_duty_cycles"] for w in reported if w["paris_life_duty_cycles"] is not None]
    data["summary"] = {
        k: v
        for k, v in {
            "peak_rope_tension_N": float(t_rope.max()),
            "model_to_rope_tension_factor": sim.factor,
            "peak_model_tension_N": float(T.max()),
            "peak_nominal_wire_stress_Pa": float(sim.nominal_stress(T.max())),
            "governing_life_duty_cycles": governing["life_duty_cycles"] if governing else None,
            "governing_life_hours": governing["life_hours"] if governing else None,
            "min_safety_factor": governing["min_safety_factor"] if governing else None,
            "min_paris_life_duty_cycles": _num(min(paris)) if paris else None,
            "rope_level_tn_life_duty_cycles": rope_level["life_duty_cycles"],
            "wires_not_reported": len(wires_out) - len(reported),
        }.items()
        if v is not None
    }
    plot = {
        "t_s": np.asarray(history.t_s, dtype=float),
        "T_model": T,
        "t_rope": t_rope,
        "rope_cycles": rc,
        "cycles": plot_cycles,
        "curve": curve,
        "fat": fat,
        "uts": mat["tensile_strength_Pa"],
    }
    return FatigueReport(data, plot)


ASSUMPTIONS = [
    "equal nominal wire stress in model strand and machine rope (metallic-area ratio), unless the full rope is "
    "modelled; inter-strand contact of the machine rope is not represented",
    "zero tension gives zero stress (no residual stresses from stranding)",
    "stress vs tension interpolated monotonically (PCHIP) between FE levels",
    "the duty cycle repeats: rainflow residue closed by starting the history at its maximum (unless residue='half')",
    "compressive mean stress gives no benefit in the mean-stress correction",
    "Palmgren-Miner linear damage, no sequence effects; Paris growth without threshold or closure below zero stress",
    "crack at the hot spot, growing under the hot-spot stress history, Y from the chosen round-bar solution",
    "slack rope carries 0 N (negative tensions clipped)",
]

SOURCES = [
    "ASTM E1049-85 (reapproved 2017) Standard practices for cycle counting in fatigue analysis, Sec. 5.4.4",
    "Downing S.D., Socie D.F. (1982) Simple rainflow counting algorithms, Int. J. Fatigue 4(1) 31-40",
    "Miner M.A. (1945) Cumulative damage in fatigue, J. Appl. Mech. 12 A159-A164",
    "Goodman J. (1899) Mechanics Applied to Engineering; Gerber W. (1874) Z. Bayer. Arch. Ing.-Ver. 6",
    "Budynas R.G., Nisbett J.K. (2015) Shigley's Mechanical Engineering Design, 10th ed., Ch. 6",
    "Forman R.G., Shivakumar V. (1986) ASTM STP 905, 59-74",
    "James L.A., Mills W.J. (1988) Eng. Fract. Mech. 30(5) 641-654",
    "Toribio J. et al. (2013) ICF13 Beijing: K_IC 137 MPa m^0.5 and Paris C ~ 4.1e-12, m ~ 3 for cold-drawn "
    "eutectoid (prestressing) wire",
    "Paris P.C., Erdogan F. (1963) J. Basic Eng. 85 528-534",
    "EN 12385-4:2002+A1:2008 Steel wire ropes - Part 4: Stranded ropes for general lifting (F_min = K d^2 R_r)",
    "Feyrer K. (2015) Wire Ropes: Tension, Endurance, Reliability, 2nd ed., Springer: Table 1.9 (K, C), "
    "Sec. 3.2 (bending life), Table 3.14a (f_C)",
    "API RP 2SK 3rd ed. (2005) T-N curves; DNV-OS-E301 Position mooring, fatigue curves",
    "Golosinski T.S. (1995) and Dayawansa P. et al. (2006), dragline rope field lives (as cited in the seed)",
    "Fritsch F.N., Carlson R.E. (1980) Monotone piecewise cubic interpolation, SIAM J. Numer. Anal. 17 238-246",
]


def _plots(data: dict[str, Any], p: dict[str, Any], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fat, curve = p["fat"], p["curve"]
    # 1) S-N curve with operating points (equivalent amplitudes vs applications in the target life)
    from .sn import equivalent_amplitude

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    N = np.geomspace(1e3, 1e9, 200)
    S = curve.strength(N) / fat["knockdown_factor"]
    ax.loglog(N, S / 1e6, "k-", label=f"{curve.name} / K_f={fat['knockdown_factor']:g}")
    ax.loglog(N, curve.strength(N) / 1e6, "k:", lw=0.8, label=f"{curve.name} (no knock-down)")
    target = data["target_duty_cycles"]
    worst = None
    for w, cyc in zip(data["wires"], p["cycles"]):
        if cyc is None or cyc.range.size == 0:
            continue
        s = (
            2 * cyc.amplitude
            if curve.quantity == "range"
            else equivalent_amplitude(cyc.amplitude, cyc.mean, p["uts"], fat["mean_stress"])
        )
        k = int(np.argmax(s))
        if worst is None or s[k] > worst[0]:
            worst = (s[k], w["name"], s, cyc)
        ax.plot(target * cyc.count[k], s[k] / 1e6, "o", ms=3, color=f"C{w['layer'] % 10}")
    if worst is not None:
        _, name, s, cyc = worst
        ax.plot(target * cyc.count, s / 1e6, "x", ms=4, color="r", label=f"all cycles, {name}")
    ax.axvline(target, color="0.5", lw=0.8, ls="--", label=f"target {target:g} duty cycles")
    ax.set_xlabel("cycles (applications in the target life)")
    ax.set_ylabel(("stress range" if curve.quantity == "range" else "equivalent amplitude") + " (MPa)")
    ax.set_title("S-N curve and operating points (dots: largest cycle per wire, colour = layer)", fontsize=8)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", lw=0.3)
    _save(fig, out / "sn_curve.png")
    # 2) damage by wire
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ids = np.arange(len(data["wires"]))
    dmg = [w["miner_damage_per_duty_cycle"] for w in data["wires"]]
    vals = np.array([v if v is not None else np.nan for v in dmg], dtype=float)
    colors = [f"C{w['layer'] % 10}" for w in data["wires"]]
    pos = np.where(np.isfinite(vals) & (vals > 0), vals, np.nan)
    ax.bar(ids, np.nan_to_num(pos, nan=0.0), color=colors)
    for i in ids[~np.isfinite(vals)]:
        ax.text(i, 0, "x", ha="center", va="bottom", color="r", fontsize=7)
    ax.axhline(
        1.0 / data["target_duty_cycles"],
        color="k",
        lw=0.8,
        ls="--",
        label=f"1 / target ({data['target_duty_cycles']:g} duty cycles)",
    )
    ax.legend(fontsize=7)
    if np.any(np.isfinite(pos)):
        ax.set_yscale("log")
    ax.set_xlabel("wire (FE order; colour = layer; red x = above yield, not reported)")
    ax.set_ylabel("Miner damage per duty cycle")
    _save(fig, out / "damage_by_wire.png")
    # 3) load spectrum: history and rainflow exceedance of the rope tension
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9.0, 3.6))
    a1.plot(p["t_s"], p["t_rope"] / 1e3, lw=0.8)
    a1.set_xlabel("t (s)")
    a1.set_ylabel(f"{data['rope']} rope tension (kN)")
    sec = a1.secondary_yaxis(
        "right", functions=(lambda x: x * data["similitude"]["factor"], lambda x: x / data["similitude"]["factor"])
    )
    sec.set_ylabel("model strand tension (kN)")
    rc = p["rope_cycles"]
    if rc.range.size:
        order = np.argsort(rc.range)[::-1]
        a2.step(np.cumsum(rc.count[order]), rc.range[order] / 1e3, where="post")
        a2.set_xscale("log")
    a2.set_xlabel("cumulative cycles per duty cycle (exceedance)")
    a2.set_ylabel("tension range (kN)")
    a2.set_title("rainflow spectrum", fontsize=8)
    _save(fig, out / "load_spectrum.png")


def _save(fig: Any, path: Path) -> None:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, metadata={"Software": None})
    plt.close(fig)
