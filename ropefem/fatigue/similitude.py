"""Load similitude: machine-rope tension -> tension on the modelled strand.

The FE model is one strand (7 or 37 wires); the machine rope is a multi-strand rope with a
far larger metallic area.  Unless the model *is* the whole rope, the model carries the
machine tension scaled by the metallic-area ratio, so both see the same nominal (mean axial)
wire stress  sigma_nom = T_rope / A_rope = T_model / A_strand.  Loading a 15 mm strand with the
full tension of a 70 mm rope (the seed's 1,375 kN) is several times the strand's breaking
force, which this module refuses (a one-line :class:`~ropefem.schema.CaseError`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from geometry.spec import strand_metallic_area
from ropefem.schema import CaseError

from .spec import rope_properties

__all__ = ["Similitude", "similitude"]


def strand_wire_layers(strand: dict[str, Any]) -> np.ndarray:
    """Layer index per wire (0 = core) in FE body order."""
    out = [0]
    for i, layer in enumerate(strand["layers"], start=1):
        out += [i] * layer["n_wires"]
    return np.asarray(out, dtype=int)


@dataclass(frozen=True)
class Similitude:
    """The mapping between machine-rope and model-strand tension (all SI)."""

    mapping: str  # area_ratio | full_rope | direct
    factor: float  # T_model = factor * T_rope
    rope_mbf_N: float
    rope_area_m2: float
    strand_area_m2: float
    strand_breaking_force_N: float  # aggregate wire breaking force A_strand * R_m (upper bound)
    yield_strength_Pa: float

    def model_tension(self, rope_tension_N: np.ndarray) -> np.ndarray:
        return self.factor * np.asarray(rope_tension_N, dtype=float)

    def nominal_stress(self, model_tension_N: np.ndarray) -> np.ndarray:
        """Nominal wire stress (Pa) of the model strand."""
        return np.asarray(model_tension_N, dtype=float) / self.strand_area_m2

    def check(self, rope_tension_N: np.ndarray, where: str = "duty_cycle") -> None:
        """Stop (CaseError) if the peak model load breaks the strand or yields it nominally."""
        t_max = float(np.max(rope_tension_N))
        tm = self.factor * t_max
        if tm > self.strand_breaking_force_N:
            hint = "" if self.mapping == "area_ratio" else f" (rope.load_mapping = {self.mapping!r}; use 'area_ratio')"
            raise CaseError(
                where,
                f"peak rope tension {t_max:.4g} N -> model {tm:.4g} N",
                f"<= strand breaking force {self.strand_breaking_force_N:.4g} N{hint}",
                f"model load {tm / self.strand_breaking_force_N:.2f}x the strand's breaking force:",
            )
        s = tm / self.strand_area_m2
        if s > self.yield_strength_Pa:
            raise CaseError(
                where,
                f"peak nominal stress {s:.4g} Pa",
                f"<= wire yield strength {self.yield_strength_Pa:.4g} Pa",
                "nominal wire stress above yield:",
            )

    def as_dict(self) -> dict[str, Any]:
        return {
            "mapping": self.mapping,
            "factor": self.factor,
            "rope_minimum_breaking_force_N": self.rope_mbf_N,
            "rope_metallic_area_m2": self.rope_area_m2,
            "strand_metallic_area_m2": self.strand_area_m2,
            "strand_aggregate_breaking_force_N": self.strand_breaking_force_N,
            "yield_strength_Pa": self.yield_strength_Pa,
        }


def similitude(case: dict[str, Any]) -> Similitude:
    """Build the mapping from a validated case."""
    mbf, area = rope_properties(case["rope"])
    a_s = strand_metallic_area(case["strand"])
    mapping = case["rope"]["load_mapping"]
    factor = {"area_ratio": a_s / area, "full_rope": 1.0, "direct": 1.0}[mapping]
    mat = case["material"]
    return Similitude(
        mapping=mapping,
        factor=float(factor),
        rope_mbf_N=mbf,
        rope_area_m2=area,
        strand_area_m2=a_s,
        strand_breaking_force_N=a_s * mat["tensile_strength_Pa"],
        yield_strength_Pa=mat["yield_strength_Pa"],
    )
