"""Machine case (``cases/marion7800.toml``) spec for the dynamics stage."""
from __future__ import annotations

from ropefem.schema import Section, Str

MACHINE_CASE = Section({
    "name": Str(doc="machine case name"),
    "description": Str(default="", doc="free text"),
}, doc="machine case")
