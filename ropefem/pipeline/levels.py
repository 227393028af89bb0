"""The run summary's view of the FE solves: one :class:`LevelSummary` per load level, the layer
table of the top level, and the flags of all levels."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..fem.results import FEResults, Flag, WireResult

__all__ = ["HotSpot", "LevelSummary", "strand_wires", "layer_table", "level_flags"]


def strand_wires(res: FEResults) -> list[WireResult]:
    """The wires of a solve (the FE stage lists the sheave too, with layer < 0)."""
    return [w for w in res.wires if int(w.layer) >= 0 and w.name != "sheave"]


@dataclass
class HotSpot:
    wire: str
    layer: int
    location_m: list[float] | None


@dataclass
class LevelSummary:
    """One load level: its solve (cache key, folder relative to the run), convergence, reactions
    and the peak stresses with the hot spot (N, Pa, m)."""

    axial_force_N: float | None
    solution_key: str
    dir: str
    converged: bool | None
    newton_iterations: int | None
    dofs: int | None
    reaction_force_N: float | None
    axial_strain: float | None
    end_torque_Nm: float | None
    max_von_mises_Pa: float | None
    max_principal_Pa: float | None
    hot_spot: HotSpot | None
    flags: list[Flag] = field(default_factory=list)

    @classmethod
    def of(cls, res: FEResults, force_N: float | None, key: str, rel: str) -> LevelSummary:
        wires = strand_wires(res)
        stressed = [w for w in wires if w.max_von_mises_Pa is not None]
        hot = max(stressed, key=lambda w: w.max_von_mises_Pa or 0.0, default=None)
        return cls(
            axial_force_N=force_N if force_N is not None else res.applied_axial_force_N,
            solution_key=key,
            dir=rel,
            converged=res.converged,
            newton_iterations=res.newton_iterations,
            dofs=res.dofs,
            reaction_force_N=res.reaction_force_N,
            axial_strain=res.axial_strain,
            end_torque_Nm=res.end_torque_Nm,
            max_von_mises_Pa=hot.max_von_mises_Pa if hot else None,
            max_principal_Pa=max((w.max_principal_Pa for w in wires if w.max_principal_Pa is not None), default=None),
            hot_spot=HotSpot(hot.name, hot.layer, hot.location_m) if hot else None,
            flags=list(res.flags),
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "axial_force_N": self.axial_force_N,
            "solution_key": self.solution_key,
            "dir": self.dir,
            "converged": self.converged,
            "newton_iterations": self.newton_iterations,
            "dofs": self.dofs,
            "reaction_force_N": self.reaction_force_N,
            "axial_strain": self.axial_strain,
            "end_torque_Nm": self.end_torque_Nm,
            "max_von_mises_Pa": self.max_von_mises_Pa,
            "max_principal_Pa": self.max_principal_Pa,
            "hot_spot": None if self.hot_spot is None else vars(self.hot_spot).copy(),
            "flags": [f.to_json() for f in self.flags],
        }


def layer_table(res: FEResults) -> list[dict[str, Any]]:
    """Per layer: wire count, mean wire axial force (N), max von Mises and principal (Pa)."""
    layers: dict[int, list[WireResult]] = {}
    for w in strand_wires(res):
        layers.setdefault(int(w.layer), []).append(w)
    rows = []
    for layer in sorted(layers):
        ws = layers[layer]
        forces = [w.axial_force_N for w in ws if w.axial_force_N is not None]
        rows.append(
            {
                "layer": layer,
                "n_wires": len(ws),
                "mean_axial_force_N": sum(forces) / len(forces) if forces else None,
                "max_von_mises_Pa": max(
                    (w.max_von_mises_Pa for w in ws if w.max_von_mises_Pa is not None), default=None
                ),
                "max_principal_Pa": max(
                    (w.max_principal_Pa for w in ws if w.max_principal_Pa is not None), default=None
                ),
            }
        )
    return rows


def _max_of(values: Any) -> float | None:
    return max((v for v in values if v is not None), default=None)


def level_flags(levels: list[LevelSummary], yield_Pa: float) -> list[dict[str, Any]]:
    """The FE flags of every level (with its index), and one for levels whose peak von Mises is
    above yield (linear elasticity is not valid there: said next to the numbers)."""
    flags = [f.to_json() | {"level": i} for i, lv in enumerate(levels) for f in lv.flags]
    above = [i for i, lv in enumerate(levels) if (lv.max_von_mises_Pa or 0.0) > yield_Pa]
    if above:
        flags.append(
            {
                "where": "strand",
                "quantity": "max_von_mises_Pa",
                "levels": above,
                "yield_strength_Pa": yield_Pa,
                "reason": "von Mises above the yield strength: linear elasticity not valid there",
            }
        )
    return flags
