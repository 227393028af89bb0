"""gmsh meshes of small strands: groups round-trip through scikit-fem, volumes, no overlaps, cache, CLI.

References: the analytic helical-wire volume pi R^2 x arc length (tube formula; Cavalieri for
the flat ends); the inscribed-polygon volume deficit of a linear mesh whose boundary nodes
lie on a cylinder of radius R, about (h / R)^2 / 6 for facets of size h; exact geometry of the
groove (a circle of the groove radius) and the bore (a cylinder).
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gmsh")

from geometry import build_mesh  # noqa: E402 - after importorskip("gmsh")
from geometry.construction import Construction  # noqa: E402 - after importorskip("gmsh")
from ropefem.case import load_case  # noqa: E402 - after importorskip("gmsh")
from ropefem.cli import main as cli_main  # noqa: E402 - after importorskip("gmsh")
from ropefem.verification.cases import UJ_1X6_STRAND_TOML  # noqa: E402 - after importorskip("gmsh")

STRAND = UJ_1X6_STRAND_TOML


def _case(tmp: Path, name: str, placement: str, mesh: str) -> dict:
    p = tmp / f"{name}.toml"
    p.write_text(f'name = "{name}"\n{STRAND}\n[placement]\n{placement}\n[mesh]\n{mesh}\n')
    return load_case(p)


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    return tmp_path_factory.mktemp("geom")


@pytest.fixture(scope="module")
def straight(tmp):
    case = _case(tmp, "s", 'kind = "straight"\nlength_m = 0.008', "elements_per_diameter = 3")
    return case, build_mesh(case, cache_dir=tmp / "cache", progress=False)


@pytest.fixture(scope="module")
def sheave(tmp):
    case = _case(
        tmp,
        "b",
        'kind = "sheave"\nsheave_pitch_diameter_m = 0.12\nwrap_angle_rad = 0.1\n'
        "tangent_length_m = 0.002\nsheave_margin_rad = 0.03",
        "elements_per_diameter = 2.5",
    )
    return case, build_mesh(case, cache_dir=tmp / "cache", progress=False)


def _names(cons: Construction, sheave: bool):
    vols = [w.name for w in cons.wires] + (["sheave"] if sheave else [])
    faces = [f"{w.name}_{p}" for w in cons.wires for p in ("end0", "end1", "lateral")]
    return vols, faces + (["sheave_groove", "sheave_bore"] if sheave else [])


def test_straight_mesh_round_trips_through_skfem_with_all_groups(straight):
    case, sm = straight
    cons = Construction.from_strand(case["strand"])
    m = sm.load_skfem()
    vols, faces = _names(cons, False)
    assert set(vols) <= set(m.subdomains) and set(faces) <= set(m.boundaries)
    assert sum(len(m.subdomains[v]) for v in vols) == m.t.shape[1] == sm.info["n_elements"]
    assert m.p.shape[1] == sm.info["n_nodes"]
    assert np.unique(m.t).size == m.p.shape[1]  # no node outside the tetrahedra
    L = case["placement"]["length_m"]
    for w in cons.wires:
        for end, z in (("end0", 0.0), ("end1", L)):
            pts = m.p[:, m.facets[:, m.boundaries[f"{w.name}_{end}"]].ravel()]
            assert np.abs(pts[2] - z).max() < 1e-9  # flat, normal to the strand axis
        lat = np.unique(m.facets[:, m.boundaries[f"{w.name}_lateral"]].ravel())
        P = m.p[:, lat].T
        # lateral nodes lie on the wire's tube: 3-D distance to the helix centreline = R
        off = np.linspace(-1.5, 1.5, 601) * w.radius_m
        S = P[:, 2:3] + off[None, :]
        phi = w.phase_rad + w.sign * 2 * math.pi * S / w.lay_length_m if w.lay_length_m else 0 * S
        C = np.stack([w.helix_radius_m * np.cos(phi), w.helix_radius_m * np.sin(phi), S], axis=2)
        d = np.linalg.norm(C - P[:, None, :], axis=2).min(axis=1)
        assert np.abs(d - w.radius_m).max() < 1e-4 * w.radius_m
    assert sm.info["ends"]["end0"]["axis"] == [0.0, 0.0, -1.0]
    assert sm.info["ends"]["end1"]["point_m"] == pytest.approx([0.0, 0.0, L])


def test_straight_mesh_volumes(straight):
    """CAD volume = analytic to 1e-5; tet volume deficit of the order of the polygon estimate."""
    case, sm = straight
    h = sm.info["element_size_m"]["wire_m"]
    for w in sm.info["wires"]:
        assert w["analytic_volume_m3"] == pytest.approx(
            math.pi
            * (w["diameter_m"] / 2) ** 2
            * case["placement"]["length_m"]
            * (math.hypot(1, 2 * math.pi * w["helix_radius_m"] / w["lay_length_m"]) if w["lay_length_m"] else 1),
            rel=1e-9,
        )
        assert abs(w["cad_volume_rel_error"]) < 1e-5
        deficit = -w["volume_rel_error"]
        R = w["diameter_m"] / 2
        assert 0 < deficit < (h / R) ** 2 / 6 * 1.5  # inscribed facets: always a deficit, O(h^2)
    assert sm.info["min_clearance_m"] == pytest.approx(
        4.31e-5, abs=5e-7
    )  # exact check, tests/test_geometry_construction


def test_quadratic_geometry_mesh(straight):
    """Curved mid-edge nodes: same tets and groups, mid-nodes on the tube, volumes within 0.5 %."""
    case, sm = straight
    m1, m2 = sm.load_skfem(), sm.load_skfem(order=2)
    assert type(m2).__name__ == "MeshTet2" and m2.t.shape == m1.t.shape
    assert set(m2.subdomains) == set(m1.subdomains) and set(m2.boundaries) == set(m1.boundaries)
    cons = Construction.from_strand(case["strand"])
    w = cons.wires[3]
    e = np.unique(m1.f2e[:, m1.boundaries[f"{w.name}_lateral"]])
    P = m2.doflocs[:, m1.nvertices + e].T
    off = np.linspace(-1.5, 1.5, 601) * w.radius_m
    S = P[:, 2:3] + off[None, :]
    phi = w.phase_rad + w.sign * 2 * math.pi * S / w.lay_length_m
    C = np.stack([w.helix_radius_m * np.cos(phi), w.helix_radius_m * np.sin(phi), S], axis=2)
    d = np.linalg.norm(C - P[:, None, :], axis=2).min(axis=1)
    assert np.abs(d - w.radius_m).max() < 1e-5 * w.radius_m
    # at 3 elements per diameter the linear mesh misses ~5 %; the curved one is within 0.5 %
    assert sm.info["max_volume_rel_error"] > 0.02
    assert sm.info["quadratic_geometry"]["max_volume_rel_error"] < 5e-3
    assert sm.info["quadratic_geometry"]["n_inverted"] == 0
    assert sm.info["min_interlayer_clearance_m"] == pytest.approx(0.0, abs=1e-12)  # layer rests on the core


def test_fine_mesh_volume_within_half_a_percent(tmp):
    """The 0.5 % volume check, at 10 elements per wire diameter (short strand)."""
    case = _case(tmp, "f", 'kind = "straight"\nlength_m = 0.003', "elements_per_diameter = 10")
    sm = build_mesh(case, cache_dir=tmp / "cache", progress=False)
    assert sm.info["max_volume_rel_error"] < 5e-3


def test_sheave_mesh_groups_and_no_penetration(sheave):
    case, sm = sheave
    cons = Construction.from_strand(case["strand"])
    m = sm.load_skfem()
    vols, faces = _names(cons, True)
    assert set(vols) <= set(m.subdomains) and set(faces) <= set(m.boundaries)
    pl = sm.info["placement"]
    assert pl["groove_radius_m"] == pytest.approx(1.08 * cons.strand_radius_m)  # default: 1.08 x strand radius
    bore = m.p[:, m.facets[:, m.boundaries["sheave_bore"]].ravel()]
    assert np.hypot(bore[0], bore[2]) == pytest.approx(pl["sheave_bore_diameter_m"] / 2, rel=1e-6)
    g = m.p[:, m.facets[:, m.boundaries["sheave_groove"]].ravel()]
    dist = np.hypot(np.hypot(g[0], g[2]) - pl["groove_centre_radius_m"], g[1])
    assert dist == pytest.approx(pl["groove_radius_m"], rel=1e-6)
    # every wire node stays inside the groove circle (no wire penetrates the sheave)
    wn = np.unique(m.t[:, np.concatenate([m.subdomains[w.name] for w in cons.wires])])
    P = m.p[:, wn]
    rho = np.hypot(P[0], P[2])
    psi = np.arctan2(P[0], P[2])
    inside = np.abs(psi) <= pl["sector_angle_rad"] / 2
    d = np.hypot(rho[inside] - pl["groove_centre_radius_m"], P[1, inside])
    assert d.max() <= pl["groove_radius_m"] * (1 + 1e-9)
    for w in sm.info["wires"]:
        assert abs(w["cad_volume_rel_error"]) < 1e-4  # bent tube: pi R^2 x arc length
        assert abs(w["volume_p2_rel_error"]) < 5e-3
    assert abs(sm.info["min_interlayer_clearance_m"]) < 1e-9
    # ends: unit axes, pointing away from each other along the end tangents
    e0, e1 = sm.info["ends"]["end0"], sm.info["ends"]["end1"]
    assert np.linalg.norm(e0["axis"]) == pytest.approx(1.0)
    assert np.dot(e0["axis"], e1["axis"]) == pytest.approx(-math.cos(case["placement"]["wrap_angle_rad"]))
    assert sm.info["min_clearance_m"] < sm.info["layers"][0]["clearance_straight_m"]


def test_cache_is_reused(straight, tmp):
    case, sm = straight
    mtime = os.stat(sm.msh_path).st_mtime_ns
    t0 = time.perf_counter()
    again = build_mesh(case, cache_dir=tmp / "cache", progress=False)
    assert time.perf_counter() - t0 < 1.0
    assert again.msh_path == sm.msh_path and os.stat(again.msh_path).st_mtime_ns == mtime
    assert again.info == json.loads(json.dumps(sm.info))


def test_cli_writes_files_and_rejects_bad_case(straight, tmp, capsys):
    import meshio

    case, sm = straight
    out = tmp / "out"
    assert cli_main(["mesh", case["_path"], "--out", str(out), "--cache", str(tmp / "cache"), "--quiet"]) == 0
    for f in ("mesh.msh", "mesh.vtu", "mesh.json", "mesh_p2.npz"):
        assert (out / f).is_file()
    v = meshio.read(out / "mesh.vtu")
    wid = v.cell_data["wire_id"][0]
    assert set(np.unique(wid)) == set(range(7)) and len(wid) == sm.info["n_elements"]
    assert json.loads((out / "mesh.json").read_text())["n_wires"] == 7
    bad = tmp / "bad.toml"
    bad.write_text(Path(case["_path"]).read_text().replace("lay_length_m = 0.11534", "lay_length_m = 0.02"))
    out2 = tmp / "out2"
    capsys.readouterr()
    assert cli_main(["mesh", str(bad), "--out", str(out2), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert not out2.exists() and "strand.layers[0]" in err and len(err.splitlines()) == 1


def test_same_case_gives_identical_files(straight, tmp):
    """General.NumThreads = 1: two builds of one case give byte-identical mesh files."""
    import hashlib

    case, sm = straight
    again = build_mesh(case, cache_dir=tmp / "cache-2", progress=False)
    for name in ("mesh.msh", "mesh.vtu", "mesh_p2.npz"):
        a, b = (hashlib.sha256((p.msh_path.parent / name).read_bytes()).hexdigest() for p in (sm, again))
        assert a == b, name


def _dofs(mesh, order: int) -> int:
    m = mesh.load_skfem(1)
    return 3 * (m.p.shape[1] + (m.edges.shape[1] if order == 2 else 0))


@pytest.mark.parametrize("fixture", ["straight", "sheave"])
def test_dof_estimate_before_meshing_is_within_30_percent(fixture, request):
    """Tolerance 30 %: the estimate only guards the memory limit (refuse a model far too large
    for the machine); it is counted against the real mesh, P1 and P2, straight and bent."""
    from geometry.spec import estimated_dofs

    case, mesh = request.getfixturevalue(fixture)
    for order in (1, 2):
        est, real = estimated_dofs(case, order), _dofs(mesh, order)
        assert abs(est / real - 1) < 0.30, (fixture, order, est, real)


def test_model_too_large_for_the_machine_is_refused_at_validation(tmp, monkeypatch):
    from ropefem.schema import CaseError

    monkeypatch.setenv("ROPEFEM_MEMORY_BYTES", "1e6")
    with pytest.raises(CaseError) as err:
        _case(tmp, "big", 'kind = "straight"\nlength_m = 0.008', "elements_per_diameter = 3")
    msg = str(err.value)
    assert msg.startswith("mesh.elements_per_diameter: model too large: about ") and "GiB estimated" in msg, msg
