"""Progress bars for long work (meshing, Newton iterations, batch cases).

A thin wrapper over tqdm so every stage looks the same; ``ROPEFEM_QUIET=1`` (CI, tests,
``--quiet``) or a non-terminal stderr silences them.
"""
from __future__ import annotations

import os
import sys
from typing import Any, Iterable

from tqdm.auto import tqdm

__all__ = ["quiet", "set_quiet", "progress", "status"]


def quiet() -> bool:
    return os.environ.get("ROPEFEM_QUIET", "") not in ("", "0", "false")


def set_quiet(flag: bool = True) -> None:
    os.environ["ROPEFEM_QUIET"] = "1" if flag else "0"


def progress(iterable: Iterable | None = None, total: int | None = None, desc: str = "",
             unit: str = "it", **kw: Any) -> tqdm:
    """A tqdm bar on stderr, disabled in quiet mode."""
    return tqdm(iterable, total=total, desc=desc, unit=unit, disable=quiet(), file=sys.stderr,
                dynamic_ncols=True, leave=False, **kw)


def status(message: str) -> None:
    """One line of status on stderr (silent in quiet mode)."""
    if not quiet():
        print(message, file=sys.stderr, flush=True)
