"""Flags: results the physics cannot support (a stress above yield, a load outside a model's
validity), as dicts with ``where``, ``quantity``, ``reason`` and optionally ``level``, or plain
strings.  One text form for all of them, used by the FE, fatigue and report layers."""

from __future__ import annotations

import json
from typing import Any

__all__ = ["flag_text"]


def flag_text(flag: Any) -> str:
    """One line: ``where (level N): reason``."""
    if not isinstance(flag, dict):
        return str(flag)
    where = flag.get("where") or flag.get("wire") or flag.get("stage") or ""
    lv = flag.get("level", flag.get("levels"))
    lv = f" (level {lv})" if lv is not None else ""
    return f"{where}{lv}: {flag.get('reason') or flag.get('quantity') or json.dumps(flag, sort_keys=True)}"
