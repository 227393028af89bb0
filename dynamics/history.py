"""The rope-load history: the typed artifact passed from the dynamics stage to fatigue.

Columns are SI: time in s, tensions in N, torque in N·m, lengths in m, angles in rad.
``loads.csv`` is its on-disk form; :meth:`LoadHistory.read_csv` reads it back exactly.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ropefem.io import write_text

__all__ = ["LoadHistory"]

#: Columns every history carries (others may follow in ``extra``).
REQUIRED_COLUMNS = ("t_s", "drag_tension_N", "hoist_tension_N")


@dataclass
class LoadHistory:
    """Time series of rope loads over one duty cycle (or several, back to back)."""

    t_s: np.ndarray
    phase: np.ndarray  # str per sample: 'dig', 'hoist_swing', 'dump', 'return', ...
    drag_tension_N: np.ndarray
    hoist_tension_N: np.ndarray
    extra: dict[str, np.ndarray] = field(default_factory=dict)  # swing_torque_Nm, rope lengths, ...
    meta: dict = field(default_factory=dict)  # machine name, case hash, limits

    def __post_init__(self) -> None:
        n = len(self.t_s)
        for name in ("phase", "drag_tension_N", "hoist_tension_N", *self.extra):
            col = getattr(self, name) if name in ("phase", "drag_tension_N", "hoist_tension_N") else self.extra[name]
            if len(col) != n:
                raise ValueError(f"LoadHistory column {name} has {len(col)} samples, t_s has {n}")
        if n < 2 or np.any(np.diff(self.t_s) <= 0):
            raise ValueError("LoadHistory.t_s must have >= 2 strictly increasing samples")

    def tension(self, rope: str) -> np.ndarray:
        """Tension history (N) of ``rope`` ('drag' or 'hoist')."""
        if rope not in ("drag", "hoist"):
            raise ValueError(f"rope must be 'drag' or 'hoist', got {rope!r}")
        return self.drag_tension_N if rope == "drag" else self.hoist_tension_N

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    def columns(self) -> dict[str, np.ndarray]:
        return {
            "t_s": self.t_s,
            "phase": self.phase,
            "drag_tension_N": self.drag_tension_N,
            "hoist_tension_N": self.hoist_tension_N,
            **self.extra,
        }

    def to_csv_text(self) -> str:
        cols = self.columns()
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(cols)
        for i in range(len(self.t_s)):
            w.writerow([c[i] if name == "phase" else repr(float(c[i])) for name, c in cols.items()])
        return buf.getvalue()

    def write_csv(self, path: str | Path) -> Path:
        return write_text(path, self.to_csv_text())

    @classmethod
    def read_csv(cls, path: str | Path, meta: dict | None = None) -> LoadHistory:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
        header, body = rows[0], rows[1:]
        missing = [c for c in REQUIRED_COLUMNS if c not in header]
        if missing:
            raise ValueError(f"{path}: load history lacks columns {missing}")
        data = {h: [r[i] for r in body] for i, h in enumerate(header)}
        phase = np.array(data.pop("phase", ["-"] * len(body)), dtype=object)
        num = {k: np.array(v, dtype=float) for k, v in data.items()}
        return cls(
            t_s=num.pop("t_s"),
            phase=phase,
            drag_tension_N=num.pop("drag_tension_N"),
            hoist_tension_N=num.pop("hoist_tension_N"),
            extra=num,
            meta=dict(meta or {}),
        )
