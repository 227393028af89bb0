"""Rainflow cycle counting (ASTM E1049-85, Sec. 5.4.4) with the ``rainflow`` package.

Residue treatment (``residue``):

* ``"half"`` - the standard's rule for a finite record: ranges left in the residue are
  counted as half cycles.
* ``"repeat"`` (default for a duty cycle that repeats) - the history is rotated to start
  at its absolute maximum and closed by that maximum again, the practice for periodic
  histories (Downing & Socie 1982, Int. J. Fatigue 4(1) 31-40, "Simple rainflow counting
  algorithms", algorithm for repeating histories).  Every cycle then closes: the counts are
  exactly what each further repetition of the duty cycle adds to a long record (tested).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import rainflow

__all__ = ["Cycles", "reversals", "count_cycles"]


@dataclass(frozen=True)
class Cycles:
    """Counted cycles: range, mean, count (1.0 or 0.5), min and max of each, in the signal's unit."""

    range: np.ndarray
    mean: np.ndarray
    count: np.ndarray

    @property
    def amplitude(self) -> np.ndarray:
        return self.range / 2

    @property
    def max(self) -> np.ndarray:
        return self.mean + self.range / 2

    @property
    def min(self) -> np.ndarray:
        return self.mean - self.range / 2

    @property
    def total(self) -> float:
        return float(np.sum(self.count))


def reversals(x: np.ndarray) -> np.ndarray:
    """Turning points of ``x`` (plateaus collapsed, end points kept)."""
    x = np.asarray(x, dtype=float)
    if x.size < 2:
        return x.copy()
    keep = np.r_[True, np.diff(x) != 0]
    x = x[keep]
    if x.size < 3:
        return x
    d = np.diff(x)
    turn = np.sign(d[1:]) != np.sign(d[:-1])
    return np.r_[x[0], x[1:-1][turn], x[-1]]


def count_cycles(x: np.ndarray, residue: str = "repeat") -> Cycles:
    """Rainflow-count ``x``; see the module docstring for ``residue``."""
    if residue not in ("repeat", "half"):
        raise ValueError(f"residue must be 'repeat' or 'half', got {residue!r}")
    r = reversals(x)
    if residue == "repeat" and r.size >= 2:
        k = int(np.argmax(r))
        r = reversals(np.r_[r[k:], r[: k + 1]])  # one period, from the maximum back to it
    if r.size < 2:
        z = np.zeros(0)
        return Cycles(z, z, z)
    rows = np.array([(rng, mean, cnt) for rng, mean, cnt, _, _ in rainflow.extract_cycles(r)], dtype=float)
    if rows.size == 0:
        z = np.zeros(0)
        return Cycles(z, z, z)
    keep = rows[:, 0] > 0
    rows = rows[keep]
    return Cycles(range=rows[:, 0], mean=rows[:, 1], count=rows[:, 2])
