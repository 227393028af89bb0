"""Case-file tables read by the fatigue stage: ``[rope]``, ``[fatigue]``, ``[duty_cycle]``."""
from __future__ import annotations

from typing import Any

from ropefem.schema import Num, Section, Str

ROPE = Section({
    "diameter_m": Num("m", default=None, gt=0.0, le=0.5, doc="machine rope nominal diameter"),
}, default={}, doc="the machine rope that the modelled strand stands for")

FATIGUE = Section({
    "target_cycles": Num("cycles", default=19772.0, gt=0.0, doc="target life for the safety factor"),
}, default={}, doc="fatigue assessment")

DUTY_CYCLE = Section({
    "machine_case": Str(default="", doc="machine (dynamics) case file, relative to this case"),
    "rope": Str(default="drag", choices=("drag", "hoist"), doc="which rope's tension history to use"),
}, default={}, doc="the duty cycle that loads the rope")


def check(case: dict[str, Any]) -> None:
    return None
