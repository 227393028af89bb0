"""Content-hash keys of the pipeline's artifacts (load history, mesh, solution, case) and the
wall-clock keys kept out of deterministic files."""

from __future__ import annotations

from typing import Any

from geometry.spec import GEOMETRY_VERSION

from ..cache import content_hash
from .stages import has_duty_cycle

#: keys that carry wall-clock time; kept out of deterministic result files
_TIMING_KEYS = {"time_s", "timings", "wall_s", "elapsed_s"}


def _public(d: Any) -> Any:
    """``d`` without private keys (``_path`` ...) at any depth: hashes must not see file paths."""
    if isinstance(d, dict):
        return {k: _public(v) for k, v in d.items() if not k.startswith("_")}
    if isinstance(d, list):
        return [_public(v) for v in d]
    return d


def loads_key(source: dict[str, Any]) -> str:
    """Key of a load history from its source (see :func:`load_source`)."""
    return content_hash("loads", _public(source))


def mesh_key(case: dict[str, Any]) -> str:
    """Key of the case's mesh: its geometry tables and the geometry stage's version (a change of
    the meshing code must not reuse solutions on the old meshes)."""
    payload = {k: case[k] for k in ("strand", "placement", "mesh")}
    return content_hash("mesh", {**payload, "geometry_version": GEOMETRY_VERSION})


def solution_key(case: dict[str, Any], axial_force_N: float | None) -> str:
    load = dict(case["load"])
    if axial_force_N is not None:
        load["axial_force_N"], load["axial_displacement_m"] = float(axial_force_N), None
    payload = {"mesh": mesh_key(case), "load": load, **{k: case[k] for k in ("material", "contact", "solver")}}
    return content_hash("solution", payload)


def case_key(case: dict[str, Any], source: dict[str, Any] | None = None, stages: str = "full") -> str:
    """Content id of a whole case: its physics tables, its load source (machine case content
    or load-history file content, not their paths), the stages run."""
    body = {k: v for k, v in _public(case).items() if k not in ("name", "description")}
    if stages == "full" and has_duty_cycle(case):
        body["duty_cycle"] = dict(
            body["duty_cycle"], machine_case=None, loads_csv=None, source=_public(source) if source else None
        )
    else:
        body.pop("duty_cycle", None)
    return content_hash("case", {"case": body, "stages": stages})


def _is_timing(key: str) -> bool:
    return key in _TIMING_KEYS or key.startswith(("time_", "timing", "wall_")) or key.endswith(("_time_s", "_wall_s"))


def strip_timings(obj: Any) -> Any:
    """``obj`` without wall-clock keys (``time_s``, ``time_phases_s``, ``timings``, ``wall_s``...),
    for deterministic files."""
    if isinstance(obj, dict):
        return {k: strip_timings(v) for k, v in obj.items() if not _is_timing(k)}
    if isinstance(obj, (list, tuple)):
        return [strip_timings(v) for v in obj]
    return obj
