"""The FE results the fatigue stage reads, as typed :class:`~ropefem.fem.results.FEResults`.

A solve hands over ``FEResults``; a results.json read back (the pipeline, older callers) is a
plain dict: both are accepted here, and everything past this boundary reads attributes.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeAlias

from ropefem.fem.results import FEResults, Flag, WireResult
from ropefem.flags import flag_text

__all__ = ["FESolution", "fe_results", "fe_solutions", "strand_wires", "fe_flag_text"]

#: one level's FE results: typed, or the results.json dict
FESolution: TypeAlias = FEResults | Mapping[str, Any]


def fe_results(sol: FESolution) -> FEResults:
    """``sol`` as FEResults (a results.json dict through ``FEResults.from_json``)."""
    return sol if isinstance(sol, FEResults) else FEResults.from_json(dict(sol))


def fe_solutions(solutions: Mapping[float, FESolution]) -> dict[float, FEResults]:
    """Every level as FEResults; the keys (model tensions, N) are kept as given: flags quote them.

    A dict that is not a results.json (a key missing or unknown) raises ValueError naming the level."""
    out = {}
    for k, sol in solutions.items():
        try:
            out[k] = fe_results(sol)
        except (TypeError, ValueError) as e:  # from_json: TypeError for a missing key, ValueError for an unknown one
            raise ValueError(f"FE results at {k} N are not a results.json: {e}") from e
    return out


def strand_wires(res: FEResults) -> list[WireResult]:
    """The wires of the strand: results list every body, and a sheave (group 'sheave') is not a wire."""
    return [w for w in res.wires if not w.name.startswith("sheave")]


def fe_flag_text(flag: Flag) -> str:
    """One line for an FE flag; a plain sentence (what ``Flag.parse`` makes of a string) as it was."""
    if flag == Flag(where="", reason=flag.reason):
        return flag.reason
    return flag_text(flag.to_json())
