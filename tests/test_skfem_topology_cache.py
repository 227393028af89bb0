"""``prepare_topology`` fills scikit-fem's private topology caches (``_edges``/``_t2e``,
``_facets``/``_t2f``; see ``ropefem.fem.assembly.SKFEM_TOPOLOGY_CACHES``). These checks fail if
a scikit-fem release renames those attributes or stops reading them in the public ``edges`` /
``t2e`` / ``facets`` / ``t2f`` properties - prepare_topology would then silently do nothing
useful (or leave stale tables next to scikit-fem's own)."""

import numpy as np
import pytest
from skfem import MeshTet, MeshTet2

from ropefem.fem.assembly import SKFEM_TOPOLOGY_CACHES, prepare_topology

PUBLIC = {"edges": ("edges", "t2e"), "facets": ("facets", "t2f")}


def _mesh():
    return MeshTet.init_tensor(np.linspace(0, 1, 4), np.linspace(0, 2, 3), np.linspace(0, 1, 5))


@pytest.mark.parametrize("kind", sorted(SKFEM_TOPOLOGY_CACHES))
def test_skfem_caches_its_tables_in_the_attributes_we_fill(kind):
    m = _mesh()
    private = SKFEM_TOPOLOGY_CACHES[kind]
    assert not any(hasattr(m, a) for a in private)  # built lazily, not in the constructor
    getattr(m, PUBLIC[kind][0])  # scikit-fem builds the tables on first access ...
    assert all(hasattr(m, a) for a in private)  # ... into exactly these attributes


@pytest.mark.parametrize("mesh_type", [MeshTet, MeshTet2])
def test_public_properties_return_what_prepare_topology_filled(mesh_type):
    m = _mesh() if mesh_type is MeshTet else MeshTet2.from_mesh(_mesh())
    fresh = _mesh() if mesh_type is MeshTet else MeshTet2.from_mesh(_mesh())
    prepare_topology(m)
    for kind, private in SKFEM_TOPOLOGY_CACHES.items():
        for pub, priv in zip(PUBLIC[kind], private):
            assert getattr(m, pub) is getattr(m, priv)  # the property reads our array, no rebuild
            ref = getattr(fresh, pub)  # scikit-fem's own build_entities
            assert getattr(m, pub).dtype == ref.dtype and np.array_equal(getattr(m, pub), ref)
    # tables derived from them by scikit-fem agree too
    assert np.array_equal(m.f2t, fresh.f2t) and np.array_equal(m.f2e, fresh.f2e)
    assert np.array_equal(m.boundary_facets(), fresh.boundary_facets())


def test_prepare_topology_keeps_tables_scikit_fem_built():
    m = _mesh()
    edges, facets = m.edges, m.facets
    prepare_topology(m)
    assert m.edges is edges and m.facets is facets
