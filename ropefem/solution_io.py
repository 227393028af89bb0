"""Files of one FE solve: ``results.json`` (deterministic), ``timings.json``, ``solution.vtu``
(volume fields) and ``contact.vtu`` (slave contact facets: pressure, gap). The FE stage returns a
:class:`ropefem.fem.problem.Solution`; the pipeline and the CLI decide where it is written."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ropefem.io import write_json

__all__ = ["write_solution", "SOLUTION_FILES"]

SOLUTION_FILES = ("solution.vtu", "contact.vtu", "results.json", "timings.json")


def write_solution(sol: Any, folder: str | Path, vtu: bool = True) -> None:
    """Write ``sol`` (a ``Solution``) into ``folder``; ``vtu=False``: the JSON files only."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    fld = sol.fields
    if vtu and fld is not None:
        from ropefem.fem.vtu import contact_vtu, solution_vtu  # meshio: only when VTU is written

        solution_vtu(
            out / "solution.vtu",
            fld.basis,
            fld.u,
            fld.body_elem,
            fld.E_elem,
            fld.nu_elem,
            cell_data={"wire_id": fld.body_elem.astype(np.int32), "layer_id": fld.layer_elem.astype(np.int32)},
            sigma=fld.sigma,
        )
        if fld.contact is not None and fld.contact.nrows:
            contact_vtu(out / "contact.vtu", fld.basis.mesh, fld.contact, fld.u)
    write_json(out / "results.json", sol.results.to_json())
    write_json(out / "timings.json", sol.timings)
