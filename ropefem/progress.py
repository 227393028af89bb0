"""Progress bars for long work (meshing, Newton iterations, batch cases).

A thin wrapper over tqdm so every stage looks the same; ``ROPEFEM_QUIET=1`` (CI, tests,
``--quiet``) or a non-terminal stderr silences them.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterable
from typing import Any

from tqdm.auto import tqdm

__all__ = ["quiet", "set_quiet", "progress", "status", "stage", "NewtonBar"]


def quiet() -> bool:
    return os.environ.get("ROPEFEM_QUIET", "") not in ("", "0", "false")


def set_quiet(flag: bool = True) -> None:
    os.environ["ROPEFEM_QUIET"] = "1" if flag else "0"


def progress(
    iterable: Iterable | None = None, total: int | None = None, desc: str = "", unit: str = "it", **kw: Any
) -> tqdm:
    """A tqdm bar on stderr, disabled in quiet mode and when stderr is not a terminal."""
    return tqdm(
        iterable,
        total=total,
        desc=desc,
        unit=unit,
        disable=True if quiet() else None,
        file=sys.stderr,
        dynamic_ncols=True,
        leave=False,
        **kw,
    )


def status(message: str) -> None:
    """One line of status on stderr (silent in quiet mode)."""
    if not quiet():
        print(message, file=sys.stderr, flush=True)


class stage:
    """Context manager timing one pipeline stage: ``with stage("mesh", 2, 5) as s: ...``.

    Prints ``[2/5] mesh ...`` on entry and ``[2/5] mesh done in 1.2 s`` on exit (silent in
    quiet mode); ``s.seconds`` holds the wall time (s) afterwards.
    """

    def __init__(self, name: str, index: int | None = None, total: int | None = None) -> None:
        self.name = name
        self.prefix = f"[{index}/{total}] " if index is not None and total is not None else ""
        self.seconds = 0.0

    def __enter__(self) -> stage:

        self._t0 = time.perf_counter()
        status(f"{self.prefix}{self.name} ...")
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:

        self.seconds = time.perf_counter() - self._t0
        if exc_type is None:
            status(f"{self.prefix}{self.name} done in {self.seconds:.1f} s")


class NewtonBar:
    """Progress of a contact Newton iteration: ``bar = NewtonBar(max_iter); bar(rec) ...; bar.close()``.

    A tqdm bar (on a terminal) with one tick per Newton step and the state of the last step as
    postfix - active contact points, how many changed, the relative equilibrium residual and the
    CG iterations of the step; stage (P1 / P2) in the description when given. Where stderr is not
    a terminal (logs) one status line per step instead; nothing at all in quiet mode or with
    ``enabled=False``. ``rec`` is a ``newton.solve_contact`` history record.
    """

    def __init__(self, total: int, desc: str = "newton", enabled: bool = True) -> None:
        self.enabled = bool(enabled) and not quiet()
        self.desc = desc
        self.bar = progress(total=total, desc=desc, unit="step") if self.enabled else None
        self.lines = self.enabled and bool(getattr(self.bar, "disable", True))

    @staticmethod
    def describe(rec: dict) -> str:
        txt = (
            f"active {rec.get('active', '?')} (changed {rec.get('changed', '?')}), "
            f"residual {rec.get('residual', float('nan')):.2e}"
        )
        if "increment" in rec:  # frictional load increments (ropefem.fem.friction)
            txt = f"increment {rec['increment']}: " + txt
        if rec.get("cg_iterations"):
            txt += f", CG {'+'.join(str(i) for i in rec['cg_iterations'])}"
        if rec.get("linear_rtol") is not None:
            txt += f" @ {rec['linear_rtol']:.0e}"
        return txt

    def __call__(self, rec: dict) -> None:
        if not self.enabled:
            return
        stage_ = f" {rec['stage']}" if rec.get("stage") else ""
        if self.lines:
            status(f"{self.desc}{stage_} {rec.get('iteration', '?')}: {self.describe(rec)}")
            return
        assert self.bar is not None
        self.bar.set_description_str(self.desc + stage_, refresh=False)
        self.bar.set_postfix_str(self.describe(rec), refresh=False)
        self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
