"""Stage 4: load similitude, load-to-stress transfer, rainflow, S-N, SIF, Paris, rope life.

Public API (docs/architecture.md)::

    load_levels(case, history) -> list[float]                 # model-strand tensions (N) to solve at
    assess(case, history, solutions, progress=True) -> FatigueReport
    FatigueReport.to_json() / FatigueReport.from_json(d) / .data / .write(out_dir)
"""

from .report import assess
from .report_types import FatigueReport
from .transfer import StressTransfer, load_levels, model_tension_history

__all__ = ["load_levels", "assess", "FatigueReport", "StressTransfer", "model_tension_history"]
