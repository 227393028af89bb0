"""No import cycles among ropefem's modules (function-local imports included: grimp reads them
all), so no cycle can hide behind an import inside a function. Imports under ``TYPE_CHECKING``
never run and are left out."""

from __future__ import annotations

import pytest

grimp = pytest.importorskip("grimp")


def test_no_import_cycles():
    graph = grimp.build_graph("ropefem", "geometry", "dynamics", exclude_type_checking_imports=True)
    cycles = sorted(
        {
            tuple(sorted((a, b)))
            for a in graph.modules
            for b in graph.find_modules_directly_imported_by(a)
            if graph.find_shortest_chain(importer=b, imported=a)
        }
    )
    assert cycles == [], cycles
