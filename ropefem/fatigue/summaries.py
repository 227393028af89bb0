"""From the wires up: per-layer table, governing wire, rope-level T-N cross-check, headline numbers."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .counting import Cycles, count_cycles
from .report_types import Governing, LayerSummary, RopeLevel, Summary, WireFatigue
from .similitude import Similitude
from .sn import get_tn_curve
from .wire import json_float

__all__ = ["layer_summaries", "governing_wire", "rope_level_check", "headline"]


def _life(w: WireFatigue) -> float:
    """Life for ranking: an infinite life is stored as None."""
    n = w.life.life_duty_cycles
    return n if n is not None else math.inf


def _safety_factor(w: WireFatigue) -> float:
    sf = w.life.safety_factor
    return sf if sf is not None else math.inf


def _damage(w: WireFatigue) -> float:
    d = w.life.miner_damage_per_duty_cycle
    return d if d is not None else math.inf  # a reported wire stores None only for an infinite damage


def layer_summaries(wires: list[WireFatigue]) -> list[LayerSummary]:
    """One row per layer (ascending); extremes over the wires with a reported life."""
    out = []
    for layer in sorted({w.layer for w in wires}):
        ws = [w for w in wires if w.layer == layer]
        rep = [w for w in ws if w.life.reported]
        gov = rep[int(np.argmin([_life(w) for w in rep]))] if rep else None
        out.append(
            LayerSummary(
                layer=layer,
                wires=[w.id for w in ws],
                wires_not_reported=[w.id for w in ws if not w.life.reported],
                min_life_duty_cycles=json_float(min(_life(w) for w in rep)) if rep else None,
                min_safety_factor=json_float(min(_safety_factor(w) for w in rep)) if rep else None,
                max_miner_damage_per_duty_cycle=json_float(max(_damage(w) for w in rep)) if rep else None,
                governing_wire=gov.name if gov else None,
            )
        )
    return out


def governing_wire(wires: list[WireFatigue]) -> Governing | None:
    """The wire of shortest life (ties: the first name in sort order); None if no wire has a life."""
    reported = [w for w in wires if w.life.reported]
    if not reported:
        return None
    name = min((_life(w), w.name) for w in reported)[1]
    gw = next(w for w in reported if w.name == name)
    return Governing(
        wire=gw.name,
        layer=gw.layer,
        life_duty_cycles=gw.life.life_duty_cycles,
        life_hours=gw.life_hours,
        min_safety_factor=json_float(min(_safety_factor(w) for w in reported)),
        wires_not_reported=len(wires) - len(reported),
    )


def rope_level_check(
    case: dict[str, Any], history: Any, sim: Similitude, t_rope: np.ndarray
) -> tuple[RopeLevel, Cycles]:
    """T-N Miner damage of the machine rope tension ``t_rope`` (N, slack clipped) and its rainflow
    counts per duty cycle (plotted as the load spectrum)."""
    fat = case["fatigue"]
    tn = get_tn_curve(fat["tn_curve"])
    rc = count_cycles(t_rope, fat["residue"])
    rc = Cycles(rc.range, rc.mean, rc.count / case["duty_cycle"]["cycles_in_history"])
    if tn.basis == "mbf":  # API RP 2SK: range and time-mean tension as fractions of the MBF
        R = rc.range / sim.rope_mbf_N
        ts = np.asarray(history.t_s, dtype=float)
        Lm = float(np.trapezoid(t_rope, ts) / (ts[-1] - ts[0])) / sim.rope_mbf_N
    else:  # stress range on the metallic area, MPa; no mean-load term
        R = rc.range / sim.rope_area_m2 / 1e6
        Lm = 0.0
    with np.errstate(divide="ignore"):
        D_tn = float(np.sum(rc.count / tn.life(R, Lm)))
    level = RopeLevel(
        curve=tn.as_dict(),
        mean_load_ratio=Lm,
        cycles_counted=rc.total,
        miner_damage_per_duty_cycle=D_tn,
        life_duty_cycles=json_float(1 / D_tn if D_tn > 0 else math.inf),
        note="cross-check only: offshore mooring curves (straight rope, tension-tension, no sheave bending)",
    )
    return level, rc


def headline(
    sim: Similitude,
    t_rope: np.ndarray,
    T_model: np.ndarray,
    wires: list[WireFatigue],
    governing: Governing | None,
    rope_level: RopeLevel,
) -> Summary:
    """fatigue.json ``summary``: the numbers a batch table or report needs first."""
    reported = [w for w in wires if w.life.reported]
    paris = [w.life.paris_life_duty_cycles for w in reported if w.life.paris_life_duty_cycles is not None]
    return Summary(
        peak_rope_tension_N=float(t_rope.max()),
        model_to_rope_tension_factor=sim.factor,
        peak_model_tension_N=float(T_model.max()),
        peak_nominal_wire_stress_Pa=float(sim.nominal_stress(T_model.max())),
        governing_life_duty_cycles=governing.life_duty_cycles if governing else None,
        governing_life_hours=governing.life_hours if governing else None,
        min_safety_factor=governing.min_safety_factor if governing else None,
        min_paris_life_duty_cycles=json_float(min(paris)) if paris else None,
        rope_level_tn_life_duty_cycles=rope_level.life_duty_cycles,
        wires_not_reported=len(wires) - len(reported),
    )
