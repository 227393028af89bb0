"""The stage registry: stage functions looked up by name when used (``$ROPEFEM_STAGES`` may override
them), the stages a case needs, and a failing stage named in one line."""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from ..progress import stage as stage_timer
from ..schema import CaseError, Refused

#: stage function -> "module:attribute" (see docs/architecture.md)
STAGES: dict[str, str] = {
    "load_machine_case": "ropefem.case:load_machine_case",
    "simulate": "dynamics:simulate",
    "build_mesh": "geometry:build_mesh",
    "build_problem": "ropefem.fem:build_problem",
    "write_solution": "ropefem.solution_io:write_solution",
    "load_levels": "ropefem.fatigue:load_levels",
    "assess": "ropefem.fatigue:assess",
}


#: which stage (for messages) each function belongs to
_STAGE_OF = {
    "load_machine_case": "dynamics",
    "simulate": "dynamics",
    "build_mesh": "geometry",
    "build_problem": "FE",
    "write_solution": "FE",
    "load_levels": "fatigue",
    "assess": "fatigue",
}


class StageFailed(RuntimeError):
    """A stage raised while running (solver divergence, gmsh failure, ...): names the stage."""


@contextmanager
def _step(name: str, index: int, total: int) -> Iterator[Any]:
    """Timed pipeline step; an unexpected exception becomes :class:`StageFailed` naming it."""
    try:
        with stage_timer(name, index, total) as t:
            yield t
    except (CaseError, Refused, StageUnavailable, StageFailed, KeyboardInterrupt):
        raise
    except Exception as exc:  # noqa: BLE001 - re-raised with the stage named, cause chained
        first = str(exc).splitlines()[0] if str(exc) else ""
        raise StageFailed(f"{name} failed: {type(exc).__name__}: {first}") from exc


class StageUnavailable(RuntimeError):
    """A stage this case needs is not part of this build (not written yet, or failed to import)."""

    def __init__(self, name: str, ref: str, reason: str):
        self.name, self.ref, self.reason = name, ref, reason
        super().__init__(f"the {_STAGE_OF.get(name, name)} stage is not available in this build ({ref}: {reason})")


def _overrides() -> dict[str, Any]:
    mod = os.environ.get("ROPEFEM_STAGES", "")
    if not mod:
        return {}
    return dict(getattr(importlib.import_module(mod), "STAGES", {}))


def get_stage(name: str) -> Callable[..., Any]:
    """The callable for stage function ``name`` (a key of :data:`STAGES`)."""
    over = _overrides()
    if name in over and callable(over[name]):
        return over[name]
    ref = over.get(name, STAGES[name])
    module, _, attr = ref.partition(":")
    try:
        fn = getattr(importlib.import_module(module), attr)
    except ModuleNotFoundError as exc:
        raise StageUnavailable(name, ref, f"module {exc.name} not found") from None
    except AttributeError:
        raise StageUnavailable(name, ref, f"{module} has no {attr!r} yet") from None
    except ImportError as exc:  # a stage that exists but cannot load (missing system library, ...)
        raise StageUnavailable(name, ref, str(exc).splitlines()[0]) from None
    return fn


def has_duty_cycle(case: dict[str, Any]) -> bool:
    dc = case["duty_cycle"]
    return bool(dc["machine_case"] or dc.get("loads_csv"))


def required_stages(case: dict[str, Any], stages: str = "full") -> list[str]:
    """Stage functions ``case`` needs: mesh + solve always; dynamics + fatigue with a duty cycle.

    ``stages="solve"`` runs only mesh + one solve at ``load.axial_force_N`` (batch load sweeps).
    """
    names = ["build_mesh", "build_problem", "write_solution"]
    if stages == "full" and has_duty_cycle(case):
        dyn = [] if case["duty_cycle"].get("loads_csv") else ["load_machine_case", "simulate"]
        names = [*dyn, *names, "load_levels", "assess"]
    return names


def check_stages(case: dict[str, Any], stages: str = "full") -> None:
    """Raise :class:`StageUnavailable` for the first stage the case needs that is missing."""
    for name in required_stages(case, stages):
        get_stage(name)
