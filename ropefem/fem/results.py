"""Typed results of one FE solve: what ``results.json`` holds, as dataclasses.

``FEResults.to_json()`` is the results.json content (floats rounded to 7 significant digits so
that files are byte-identical run to run); ``FEResults.from_json(d)`` reads it back and raises
``ValueError`` naming any key it does not know. Fields that only some solves have (a crossing
contact's patches, friction, the mid-strand strain of a straight strand) are ``None`` when absent
and then left out of the JSON.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

from ropefem.io import round_significant

__all__ = [
    "Flag",
    "WireResult",
    "PairFriction",
    "ContactPair",
    "FrictionSummary",
    "ContactSummary",
    "FEResults",
]

_T = TypeVar("_T", bound="_Record")


class _Record:
    """Flat JSON record: one key per field; fields named in ``_optional`` are omitted when None."""

    _optional: ClassVar[tuple[str, ...]] = ()

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            v = getattr(self, f.name)
            if v is None and f.name in self._optional:
                continue
            out[f.name] = v.to_json() if isinstance(v, _Record) else v
        return out

    @classmethod
    def from_json(cls: type[_T], data: dict[str, Any]) -> _T:
        names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"{cls.__name__}: unknown keys {unknown}; known: {sorted(names)}")
        return cls(**data)


@dataclass
class Flag(_Record):
    """A result the physics cannot support (a stress above yield): where, which quantity, why."""

    where: str
    reason: str
    quantity: str | None = None
    yield_strength_Pa: float | None = None
    location_m: list[float] | None = None
    level: Any = None
    _optional: ClassVar[tuple[str, ...]] = ("quantity", "yield_strength_Pa", "location_m", "level")

    @classmethod
    def parse(cls, item: Any) -> Flag:
        """A flag from results.json: a record, or a plain sentence (older or external results)."""
        return cls.from_json(item) if isinstance(item, dict) else cls(where="", reason=str(item))


@dataclass
class WireResult(_Record):
    """Peak stresses of one wire away from the end zones (Pa, m) and its axial force at mid-strand (N).

    A stress above the yield strength is withheld (None) and flagged."""

    id: int
    name: str
    layer: int
    axial_force_N: float | None = None
    max_von_mises_Pa: float | None = None
    location_m: list[float] | None = None
    max_principal_Pa: float | None = None
    max_principal_location_m: list[float] | None = None
    fe_volume_m3: float | None = None  # the volume the FE integrates (curved P2: the true wire's)
    _optional: ClassVar[tuple[str, ...]] = ("location_m", "max_principal_location_m", "fe_volume_m3")


@dataclass
class PairFriction(_Record):
    """Tangential (Coulomb) side of one contact pair."""

    mu: float | None
    tangential_penalty_Pa_per_m: float | None
    tangential_force_N: float
    tangential_resultant_N: list[float]
    tangential_to_normal_ratio: float | None
    stick_fraction: float | None
    max_traction_to_coulomb_limit: float | None
    tangential_line_load_N_per_m: float | None = None


@dataclass
class ContactPair(_Record):
    """One contact pair: force, line load along the strand, FE peak pressure and the Hertz
    estimate from the FE load (line contact of parallel wires, point contact of crossed ones)."""

    pair: list[int]
    names: list[str]
    contact_force_N: float
    penalty_Pa_per_m: float
    candidate_points: int
    active_points: int
    max_initial_overlap_adjusted_m: float
    line_load_N_per_m: float | None
    line_load_max_N_per_m: float | None
    peak_pressure_Pa: float | None
    hertz_peak_pressure_Pa: float | None
    hertz_half_width_m: float | None
    hertz_max_von_mises_Pa: float | None
    contact_type: str | None = None  # "line" | "crossing"; None for a pair carrying no force
    hertz_max_von_mises_depth_m: float | None = None
    patches: int | None = None  # crossing contacts: separate contact patches
    max_patch_force_N: float | None = None
    crossing_angle_rad: float | None = None
    hertz_semi_axes_m: list[float] | None = None
    friction: PairFriction | None = None
    _optional: ClassVar[tuple[str, ...]] = (
        "contact_type",
        "hertz_max_von_mises_depth_m",
        "patches",
        "max_patch_force_N",
        "crossing_angle_rad",
        "hertz_semi_axes_m",
        "friction",
    )

    def to_json(self) -> dict[str, Any]:  # friction keys sit beside the normal ones in results.json
        out = super().to_json()
        fr = out.pop("friction", None)
        return out | fr if fr else out

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> ContactPair:
        fkeys = {f.name for f in dataclasses.fields(PairFriction)}
        fr = {k: v for k, v in data.items() if k in fkeys}
        rest = {k: v for k, v in data.items() if k not in fkeys}
        pair = _Record.from_json.__func__(cls, rest)  # type: ignore[attr-defined]
        pair.friction = PairFriction.from_json(fr) if fr else None
        return pair


@dataclass
class FrictionSummary(_Record):
    mu_wire_wire: float
    mu_wire_sheave: float
    load_increments: int
    tangential_penalty_ratio: float
    tangential_penalty_Pa_per_m: list[float]
    linear_solver: str
    increments: list[dict[str, Any]]
    stick_points: int
    slip_points: int


@dataclass
class ContactSummary(_Record):
    pairs_found: int
    pairs_built: int
    points: int
    search_distance_m: float
    penalty_factor: float
    penalty_Pa_per_m: list[float]
    total_normal_force_N: float
    formulation: str
    penetration_max_m: float | None = None  # of the true gap (m): what the penalty leaves
    augmented_lagrangian: list[dict[str, Any]] | None = None  # one record per Uzawa solve
    friction: FrictionSummary | None = None
    _optional: ClassVar[tuple[str, ...]] = ("friction", "penetration_max_m", "augmented_lagrangian")

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> ContactSummary:
        fr = data.get("friction")
        rest = {k: v for k, v in data.items() if k != "friction"}
        out = _Record.from_json.__func__(cls, rest)  # type: ignore[attr-defined]
        out.friction = FrictionSummary.from_json(fr) if fr else None
        return out


@dataclass
class FEResults(_Record):
    """results.json of one solve: model size, Newton record, end reactions, per-wire and per-pair
    results, flags, and what was evaluated where (m, N, N m, rad, Pa)."""

    wires: list[WireResult] = field(default_factory=list)
    case: str | None = None
    contact_pairs: list[ContactPair] = field(default_factory=list)
    flags: list[Flag] = field(default_factory=list)
    dofs: int | None = None
    order: int | None = None
    elements: int | None = None
    bodies: int | None = None
    duplicated_shared_vertices: int | None = None
    newton_iterations: int | None = None
    converged: bool | None = None
    newton_history: list[dict[str, Any]] = field(default_factory=list)
    applied_axial_force_N: float | None = None
    reaction_force_N: float | None = None
    axial_displacement_m: float | None = None
    strand_length_m: float | None = None
    axial_strain: float | None = None
    end_torque_Nm: float | None = None
    end_rotation_rad: float | None = None
    end_rotation: str | None = None
    contact: ContactSummary | None = None
    evaluation: dict[str, float] = field(default_factory=dict)
    supports: dict[str, Any] = field(default_factory=dict)
    linear_solver: str | None = None
    axial_strain_mid: float | None = None  # straight strands: from the core between L/4 and 3L/4
    twist_mid_rad_per_m: float | None = None
    core_twist_mid_rad_per_m: float | None = None
    _optional: ClassVar[tuple[str, ...]] = (
        "axial_strain_mid",
        "twist_mid_rad_per_m",
        "core_twist_mid_rad_per_m",
        "contact",
    )

    def to_json(self) -> dict[str, Any]:
        out = super().to_json()
        out["wires"] = [w.to_json() for w in self.wires]
        out["contact_pairs"] = [p.to_json() for p in self.contact_pairs]
        out["flags"] = [f.to_json() for f in self.flags]
        return round_significant(out)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> FEResults:
        rest = {k: v for k, v in data.items() if k not in ("wires", "contact_pairs", "flags", "contact")}
        out = _Record.from_json.__func__(cls, rest)  # type: ignore[attr-defined]
        out.wires = [WireResult.from_json(w) for w in data.get("wires", [])]
        out.contact_pairs = [ContactPair.from_json(p) for p in data.get("contact_pairs", [])]
        out.flags = [Flag.parse(f) for f in data.get("flags", [])]
        out.contact = ContactSummary.from_json(data["contact"]) if data.get("contact") else None
        return out

    def wire(self, name: str) -> WireResult:
        for w in self.wires:
            if w.name == name:
                return w
        raise KeyError(f"no wire {name!r}; wires: {[w.name for w in self.wires]}")
